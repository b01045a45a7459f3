"""Table 2 of the paper beside ours: ``table2.csv`` (long form) and ``table2.md``."""

from __future__ import annotations

from .. import _tables

__all__ = ["fmt", "write_csv", "markdown", "verdict", "summary_rows"]

_QUANT = ("k", "lambda1", "lambda2", "lambda3")


def fmt(z, digits: int = 6) -> str:
    """A real or complex number as text: ``-0.8639 + 0.5037i``."""
    z = complex(z)
    re = f"{z.real:.{digits}g}"
    if abs(z.imag) < 1e-12:
        return re
    return f"{re} {'+' if z.imag >= 0 else '-'} {abs(z.imag):.{digits}g}i"


def _values(item: dict, which: str):
    """``(k, lambda1, lambda2, lambda3)`` of the paper, ours, or ours at the implied eta."""
    if which == "paper":
        return [item["paper"]["k"], *item["paper"]["eigenvalues"]]
    src = item if which == "ours" else item["implied"]
    return [src["k"], *src["columns"]]


def max_diff(item: dict, which: str = "ours") -> float:
    """The largest ``|ours - paper|`` over the row's eigenvalues."""
    src = item if which == "ours" else item["implied"]
    return max(abs(d) for d in src["diff"])


def verdict(item: dict) -> str:
    """Which kind of difference the row has, in a few words: the paper's row is at the
    printed throttle, at a nearby one (rounded or approximate ``eta``), or inconsistent."""
    p = item["paper"]
    if not p["consistent"]:
        return (f"inconsistent: its (r, phi) pair must multiply to det J = 1, the printed "
                f"values multiply to {p['det_pair']:.3f}")
    imp = item.get("implied")
    if imp is None or max_diff(item, "implied") > 0.5 * max_diff(item):
        return (f"at the printed eta: agrees to {max_diff(item):.1e} (the paper's pair "
                f"multiplies to {p['det_pair']:.4f})")
    d_eta = imp["eta"] - p["eta"]
    kind = "rounded" if abs(d_eta) <= 5e-4 else "approximate"
    return (f"printed eta {kind}: the values are ours at eta = {imp['eta']:.5f} "
            f"({d_eta:+.5f}), agreeing to {max_diff(item, 'implied'):.1e}")


def write_csv(path, items: list[dict]) -> None:
    """One line per row and quantity: paper, ours at the printed eta, ours at the eta that
    the paper's trace implies, and the differences."""
    fields = ["eta_paper", "quantity", "paper_re", "paper_im", "ours_re", "ours_im",
              "abs_diff", "eta_implied", "implied_re", "implied_im", "abs_diff_implied",
              "note"]
    rows = []
    for it in items:
        paper, ours = _values(it, "paper"), _values(it, "ours")
        imp = _values(it, "implied") if "implied" in it else [None] * 4
        for q, pv, ov, iv in zip(_QUANT, paper, ours, imp):
            pv, ov = complex(pv), complex(ov)
            row = {"eta_paper": it["paper"]["eta"], "quantity": q,
                   "paper_re": pv.real, "paper_im": pv.imag,
                   "ours_re": ov.real, "ours_im": ov.imag,
                   "abs_diff": f"{abs(ov - pv):.3e}", "note": verdict(it)}
            if iv is not None:
                iv = complex(iv)
                row.update(eta_implied=float(it["implied"]["eta"]), implied_re=iv.real,
                           implied_im=iv.imag, abs_diff_implied=f"{abs(iv - pv):.3e}")
            rows.append(row)
    _tables.write_csv(path, rows, columns=fields)


def markdown(items: list[dict]) -> str:
    """``table2.md``: for each of the paper's rows, the paper, ours and the differences."""
    head = ("| eta | source | k | lambda1 | lambda2 | lambda3 |\n"
            "|---|---|---|---|---|---|\n")
    lines = []
    for it in items:
        p = it["paper"]
        paper, ours = _values(it, "paper"), _values(it, "ours")
        lines.append(f"| **{p['eta']:.3f}** | paper | " + " | ".join(
            fmt(v, 5) for v in paper) + " |")
        lines.append(f"| | ours at eta = {it['eta']:.3f} | " + " | ".join(
            fmt(v, 10) for v in ours) + " |")
        lines.append("| | abs. difference | " + " | ".join(
            f"{abs(complex(o) - complex(q)):.1e}" for o, q in zip(ours, paper)) + " |")
        if "implied" in it:
            imp = _values(it, "implied")
            lines.append(f"| | ours at eta = {it['implied']['eta']:.5f} (paper's trace) | "
                         + " | ".join(fmt(v, 6) for v in imp) + " |")
            lines.append("| | abs. difference | " + " | ".join(
                f"{abs(complex(o) - complex(q)):.1e}" for o, q in zip(imp, paper)) + " |")
    notes = ["", "Notes:", ""]
    for it in items:
        notes.append(f"- eta = {it['paper']['eta']:.3f}: {verdict(it)}.")
    notes += [
        "",
        "Columns are the paper's (lambda1 is the speed eigenvalue -2 C2 k except in its last "
        "row); ours are matched to them. *Ours at eta* are refined level events on the "
        "continuation branch at the printed throttle; *ours at the paper's trace* is the "
        "level event `k = T r` with `T = -(lambda2 + lambda3)` of the paper's row, i.e. the "
        "throttle at which our branch has the paper's trace (`tr = -k/r` on the branch).",
    ]
    return ("# Table 2: eigenvalues along the 3-D branch, paper and jaxpursuit\n\n"
            "Table 1 aircraft, a = 100 m, omega = 1 rad/s.\n\n" + head + "\n".join(lines)
            + "\n" + "\n".join(notes) + "\n")


def summary_rows(items: list[dict]) -> list[dict]:
    """``summary.json`` rows: ``eta, k, eigenvalues [[re, im], ...]`` (speed eigenvalue
    first, then the ``(r, phi)`` pair), with the paper's values and the differences."""
    out = []
    for it in items:
        lam = [it["speed"], *it["pair"]]
        row = {
            "eta": it["eta"], "k": it["k"], "r": it["r"], "phi": it["phi"],
            "eigenvalues": [[z.real, z.imag] for z in lam],
            "det_rphi_block": it["det_pair"], "converged": bool(it["converged"]),
            "paper": {"eta": it["paper"]["eta"], "k": it["paper"]["k"],
                      "eigenvalues": [[complex(z).real, complex(z).imag]
                                      for z in it["paper"]["eigenvalues"]],
                      "det_rphi_pair": it["paper"]["det_pair"],
                      "consistent": it["paper"]["consistent"]},
            "max_abs_diff": max_diff(it), "note": verdict(it),
        }
        if "implied" in it:
            imp = it["implied"]
            row["at_paper_trace"] = {"level": imp["expr"], "eta": imp["eta"], "k": imp["k"],
                                     "eigenvalues": [[complex(z).real, complex(z).imag]
                                                     for z in imp["columns"]],
                                     "max_abs_diff": max_diff(it, "implied")}
        out.append(row)
    return out
