"""``jaxpursuit reproduce --quick`` end to end, its summary against the closed forms of
docs/reference-values.md (1e-8) and the simulation-derived numbers against scipy's solve_ivp (1e-6).

One run serves the whole module (compilation dominates its cost)."""

from __future__ import annotations

import contextlib
import csv
import io
import json
import math
import os
import pathlib
import re
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from jaxpursuit.cli import main

from ..conftest import C1, C2, ETA_E, TABLE2_ETA

# Table 1 of the paper, written out independently of the package
TABLE1 = dict(a=100.0, omega=1.0, m=15118.35, Tm=49817.6, S=37.16, CD=0.1423, rho=1.225)
V_MAX = math.sqrt(2 * TABLE1["Tm"] / (TABLE1["rho"] * TABLE1["S"] * TABLE1["CD"]))
SQ5 = math.sqrt(5.0)
PNGS = ("fig5a", "fig5b", "fig6", "fig7", "fig8", "fig9a", "fig9b", "fig10")


# the whole paper recomputed (reproduce --quick, several minutes): a slow check
pytestmark = pytest.mark.slow


#: A finished ``jaxpursuit reproduce`` to check instead of running one: a folder with its
#: outputs and ``stdout.log``, ``stderr.log`` and ``rc`` (CI keeps those of the README's
#: first command, so the run a newcomer gets is the one checked).
RUN_DIR = os.environ.get("JAXPURSUIT_TEST_REPRODUCE_RUN")


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    if RUN_DIR:
        d = pathlib.Path(RUN_DIR)
        return SimpleNamespace(rc=int((d / "rc").read_text()), out=d,
                               S=json.loads((d / "summary.json").read_text()),
                               log=(d / "stderr.log").read_text(),
                               stdout=(d / "stdout.log").read_text())
    out = tmp_path_factory.mktemp("paper")
    err, std = io.StringIO(), io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(std):
        rc = main(["reproduce", "--out", str(out), "--quick"])
    summary = json.loads((out / "summary.json").read_text())
    return SimpleNamespace(rc=rc, out=out, S=summary, log=err.getvalue(), stdout=std.getvalue())


def f3d_rt(t, x, eta):
    R, phi, V = x
    p = TABLE1
    aw = p["a"] * p["omega"]
    return [aw * math.sin(phi) - V, aw * math.cos(phi) / R - p["omega"],
            (eta * p["Tm"] - 0.5 * p["rho"] * V**2 * p["S"] * p["CD"]) / p["m"]]


def dop853(t0, t1, eta, **kw):
    return solve_ivp(f3d_rt, (t0, t1), [TABLE1["a"], 0.0, 0.0], method="DOP853", rtol=1e-12,
                     atol=1e-12, args=(eta,), **kw)


def test_files_and_exit_code(run):
    assert run.rc == 0
    for name in PNGS:
        assert (run.out / f"{name}.png").stat().st_size > 20_000, name
    assert (run.out / "reachable.png").exists()
    assert (run.out / "reachable_set.png").exists()
    assert run.S["reachable_real_aircraft"]["status"] == "ok"
    rows = list(csv.DictReader(open(run.out / "table2.csv")))
    assert len(rows) == 6 * 4 and {r["quantity"] for r in rows} == {
        "k", "lambda1", "lambda2", "lambda3"}
    assert "wrote" in run.stdout


def test_progress_one_line_per_stage(run):
    lines = [ln for ln in run.log.splitlines() if re.match(r"\[\d/8\]", ln)]
    assert [ln.split()[1] for ln in lines] == [
        "fig5", "fig6", "fig7-8", "table2", "fig9-10", "reachable", "reachable-aircraft",
        "report"]
    assert all(re.search(r"\d+\.\d s .*elapsed +\d+\.\d s", ln) for ln in lines)
    assert run.log.strip().splitlines()[-1].startswith("done in")


def test_summary_keys(run):
    need = {"C1", "C2", "eta_engage", "k_focus_node", "eta_focus_node", "V_max",
            "equilibria_fig5", "table2", "capture_time_fig9", "versions"}
    assert need <= set(run.S)
    assert {"jaxpursuit", "jax", "diffrax"} <= set(run.S["versions"])
    assert all(run.S["versions"][k] for k in ("jaxpursuit", "jax", "diffrax"))


def test_constants_closed_form(run):
    S = run.S
    assert S["C1"] == pytest.approx(C1, abs=1e-8)
    assert S["C2"] == pytest.approx(C2, abs=1e-8)
    assert S["V_max"] == pytest.approx(V_MAX, abs=1e-8)
    assert S["V_max"] == pytest.approx(124.02180604770, abs=1e-8)
    assert S["eta_engage"] == pytest.approx(ETA_E, abs=1e-8)
    assert S["eta_focus_node"] == pytest.approx(0.8 * ETA_E, abs=1e-8)
    assert S["k_focus_node"] == pytest.approx(2 / SQ5, abs=1e-8)
    assert len(S["k_focus_node_2d"]) == 4
    assert S["k_focus_node_2d"] == pytest.approx([2 / SQ5] * 4, abs=1e-8)
    eng = S["engagement_point"]
    assert eng["r"] == pytest.approx(0, abs=1e-8) and eng["k"] == pytest.approx(1, abs=1e-8)
    assert eng["phi"] == pytest.approx(math.pi / 2, abs=1e-8)


def test_fig5_equilibria(run):
    eqs = run.S["equilibria_fig5"]
    assert [(e["k"], e["type"]) for e in eqs] == [(0.5, "stable focus"), (0.95, "stable node")]
    for e in eqs:
        assert e["r"] == pytest.approx(math.sqrt(1 - e["k"] ** 2), abs=1e-8)
        assert e["phi"] == pytest.approx(math.asin(e["k"]), abs=1e-8)
        lam = [complex(*z) for z in e["eigenvalues"]]
        assert abs(np.prod(lam) - 1) < 1e-8  # det J = 1
    assert eqs[0]["r"] == pytest.approx(0.8660254038, abs=1e-9)
    assert eqs[1]["phi"] == pytest.approx(1.2532358975, abs=1e-9)


def closed_eigs(k):
    r = math.sqrt(1 - k * k)
    tau = -k / r
    s = np.sqrt(complex(tau * tau - 4))
    return [-2 * C2 * k, (tau + s) / 2, (tau - s) / 2]


def test_table2_closed_form(run):
    rows = run.S["table2"]
    assert [r["paper"]["eta"] for r in rows] == list(TABLE2_ETA)
    for row in rows:
        eta = row["paper"]["eta"]
        assert row["eta"] == pytest.approx(eta, abs=1e-12)
        k = math.sqrt(eta * C1 / C2)
        assert row["k"] == pytest.approx(k, abs=1e-8)
        got = [complex(*z) for z in row["eigenvalues"]]
        ref = closed_eigs(k)
        # speed eigenvalue first, then the (r, phi) pair (+i first, or less negative first)
        assert abs(got[0] - ref[0]) < 1e-8
        pair = sorted(ref[1:], key=lambda z: (-z.imag, -z.real))
        assert max(abs(g - p) for g, p in zip(got[1:], pair)) < 1e-8
        assert row["det_rphi_block"] == pytest.approx(1.0, abs=1e-8)
    # the exact row for 0.649 (docs/reference-values.md) and the paper's inconsistency there
    last = rows[-1]
    assert last["k"] == pytest.approx(0.999126320121, abs=1e-11)
    assert sorted(z[0] for z in last["eigenvalues"]) == pytest.approx(
        [-23.865044470, -0.0428087650, -0.0419022894], abs=1e-8)
    assert not last["paper"]["consistent"]
    assert last["paper"]["det_rphi_pair"] == pytest.approx(0.02910 * 30.435, abs=1e-12)
    assert all(r["paper"]["consistent"] for r in rows[:-1])
    assert "inconsistent" in last["note"] and "0.886" in last["note"]
    # where a row is off its printed throttle, ours at the paper's trace agree much better
    for row in rows[:-1]:
        t = row.get("at_paper_trace")
        assert t is not None and abs(t["eta"] - row["paper"]["eta"]) < 1e-3
        # the paper's speed eigenvalue -2 C2 k points to the same throttle
        k1 = -row["paper"]["eigenvalues"][0][0] / (2 * C2)
        assert abs(k1**2 * ETA_E - t["eta"]) < 2e-4


def test_capture_time_fig9_against_solve_ivp(run):
    f9 = run.S["fig9"]
    assert f9["status"] == "captured" and f9["eta"] == 0.66 and f9["step_time"] == 10.0

    def hit(t, x, eta):
        return x[0] - 1.0

    hit.terminal, hit.direction = True, -1
    sol = dop853(10.0, 400.0, 0.66, events=hit)
    t_ref = sol.t_events[0][0] - 10.0
    assert run.S["capture_time_fig9"] == pytest.approx(t_ref, abs=1e-6)
    # docs/reference-values.md
    assert run.S["capture_time_fig9"] == pytest.approx(148.9627, abs=1e-4)
    assert f9["at_capture"]["R"] == pytest.approx(1.0, abs=1e-9)
    assert f9["at_capture"]["k"] > 1.0
    assert f9["max_acceleration"] == pytest.approx(0.66 * TABLE1["Tm"] / TABLE1["m"], rel=1e-9)


def test_fig10_against_solve_ivp(run):
    f10, f10p = run.S["fig10"], run.S["fig10_paper_eta"]
    assert f10["eta"] == pytest.approx(ETA_E, abs=1e-15) and f10["status"] == "finished"
    times = [100.0, 200.0, 600.0]
    for eta, res in ((ETA_E, f10), (0.65, f10p)):
        sol = dop853(0.0, 600.0, eta, t_eval=times)
        for t, R in zip(times, sol.y[0]):
            assert res[f"R_{t:g}s"] == pytest.approx(R, abs=1e-6, rel=1e-6)
    # docs/reference-values.md: eta = 0.65 < eta_e: R(100 s), R(200 s), and
    # R -> R* = a sqrt(1 - eta/eta_e)
    assert f10p["R_100s"] == pytest.approx(24.98256605, abs=2e-8)
    assert f10p["R_200s"] == pytest.approx(4.67755923, abs=2e-8)
    assert f10p["R_star"] == pytest.approx(100 * math.sqrt(1 - 0.65 / ETA_E), abs=1e-8)
    assert f10["R_600s"] < f10p["R_star"] < f10p["R_600s"]


def test_stability_of_the_four_branches(run):
    f = run.S["fig7_8"]
    assert all(s.startswith("reached_end") for s in f["status"])
    assert f["n_unstable_by_quadrant"] == {"A (r > 0), k < 0": [3], "A (r > 0), k > 0": [0],
                                           "B (r < 0), k < 0": [1], "B (r < 0), k > 0": [2]}
    folds = [e for e in f["events"] if e["kind"] == "fold"]
    assert sorted(round(e["k"]) for e in folds) == [-1, 1]
    for e in folds:
        assert e["eta"] == pytest.approx(ETA_E, abs=1e-8) and e["r"] == pytest.approx(0, abs=1e-8)


def test_reachable_closed_form(run):
    r = run.S["reachable"]
    assert r["status"] == "ok"
    assert r["eta_min_max_abs_error"] < 1e-8 and r["engagement_found_where_expected"]
    tp = r["table1_point"]
    assert (tp["a"], tp["omega"]) == (100.0, 1.0)
    assert tp["eta_min"] == pytest.approx(ETA_E, abs=1e-8) and tp["feasible"] == 1
    assert 0.3 < r["feasible_fraction"] < 0.7


def test_report_and_table_text(run):
    text = (run.out / "report.md").read_text()
    for name in PNGS + ("reachable", "reachable_set"):
        assert f"]({name}.png)" in text, name
    assert "det J = 1" in text and "0.886" in text
    assert "0.6501355243" in text and "0.894427190999916" in text
    md = (run.out / "table2.md").read_text()
    assert "-30.435" in md and "-0.8645 + 0.5025i" in md and "-23.86504447" in md
