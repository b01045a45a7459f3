"""AUTO-07p on a batch of cycle families: the model, its constants, a run, its answers.

The model is the Hopf normal form with a decaying third state,

    x' = (mu - r^2) x - w y,   y' = w x + (mu - r^2) y,   z' = -z,   r^2 = x^2 + y^2,

whose cycles are known in closed form: the circle ``r = sqrt(mu)`` in ``z = 0``, period
``2 pi / w``, Floquet multipliers ``(1, exp(-4 pi mu / w), exp(-2 pi / w))``. Each family
(one per ``w``) is continued in ``mu`` from a first cycle at ``mu0`` to ``mu = mu1`` by
AUTO's orthogonal collocation (``IPS = 2``), one run per family, all runs in one process
(one ``fort.2`` block each); the first cycle comes from ``STPNT`` (the exact orbit, which
it reads, one line per run, from the file ``points``).

AUTO-07p itself is found or built by :mod:`benchmarks._auto07p`.
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ._auto07p import STUBS_F90, _exec, _runs, _type, model_exe, read_fort8

CYCLES_F90 = """\
! Hopf normal form with a decaying third state; U = (x, y, z), PAR(1) = mu, PAR(2) = w,
! PAR(11) = the period. Cycles: r = sqrt(mu), z = 0, period 2 pi / w.
MODULE HOPF3
  IMPLICIT NONE
  INTEGER :: NREAD = 0
  DOUBLE PRECISION :: MU0 = 0, W0 = 1
END MODULE HOPF3

SUBROUTINE FUNC(NDIM, U, ICP, PAR, IJAC, F, DFDU, DFDP)
  IMPLICIT NONE
  INTEGER, INTENT(IN) :: NDIM, ICP(*), IJAC
  DOUBLE PRECISION, INTENT(IN) :: U(NDIM), PAR(*)
  DOUBLE PRECISION, INTENT(OUT) :: F(NDIM)
  DOUBLE PRECISION, INTENT(INOUT) :: DFDU(NDIM, NDIM), DFDP(NDIM, *)
  DOUBLE PRECISION X, Y, Z, MU, W, C
  X = U(1)
  Y = U(2)
  Z = U(3)
  MU = PAR(1)
  W = PAR(2)
  C = MU - X * X - Y * Y
  F(1) = C * X - W * Y
  F(2) = W * X + C * Y
  F(3) = -Z
  IF (IJAC == 0) RETURN
  DFDU(:, :) = 0
  DFDU(1, 1) = C - 2 * X * X
  DFDU(1, 2) = -2 * X * Y - W
  DFDU(2, 1) = W - 2 * X * Y
  DFDU(2, 2) = C - 2 * Y * Y
  DFDU(3, 3) = -1
  IF (IJAC == 1) RETURN
  DFDP(:, 1:2) = 0
  DFDP(1, 1) = X
  DFDP(2, 1) = Y
  DFDP(1, 2) = -Y
  DFDP(2, 2) = X
END SUBROUTINE FUNC

SUBROUTINE STPNT(NDIM, U, PAR, T)
  USE HOPF3
  IMPLICIT NONE
  INTEGER, INTENT(IN) :: NDIM
  DOUBLE PRECISION, INTENT(INOUT) :: U(NDIM), PAR(*)
  DOUBLE PRECISION, INTENT(IN) :: T
  DOUBLE PRECISION TWOPI
  TWOPI = 8 * ATAN(1D0)
  ! AUTO calls STPNT at each mesh time T = 0, ..., 1 of a run: a new family at T = 0
  IF (T == 0) THEN
    IF (NREAD == 0) OPEN(31, FILE='points', STATUS='old')
    NREAD = NREAD + 1
    READ(31, *) MU0, W0
  END IF
  PAR(1) = MU0
  PAR(2) = W0
  PAR(11) = TWOPI / W0
  U(1) = SQRT(MU0) * COS(TWOPI * T)
  U(2) = SQRT(MU0) * SIN(TWOPI * T)
  U(3) = 0
END SUBROUTINE STPNT
""" + STUBS_F90


@dataclass
class CycleSettings:
    """AUTO constants of a family of cycles (the old numeric ``fort.2`` format)."""

    ntst: int = 20            # mesh intervals
    ncol: int = 4             # collocation points per interval
    ds: float = 0.01
    dsmin: float = 1e-6
    dsmax: float = 0.01
    epsl: float = 1e-10
    epsu: float = 1e-10
    epss: float = 1e-7
    itmx: int = 8
    itnw: int = 7
    nwtn: int = 3
    isp: int = 2              # Floquet multipliers at every point (and PD, TR, LP tests)
    nmx: int = 1000

    def describe(self):
        return (f"collocation NTST = {self.ntst}, NCOL = {self.ncol}, adaptive mesh; "
                f"analytic Jacobian, EPSL = EPSU = {self.epsl:g}, ISP = {self.isp}; "
                f"DS = {self.ds:g}, DSMAX = {self.dsmax:g}")


def _block(st: CycleSettings, mu1: float) -> str:
    """One run: periodic orbits (IPS = 2) from STPNT, ICP = (mu, period), to mu = mu1."""
    lines = ["3 2 0 0",
             "2 1 11",
             f"{st.ntst} {st.ncol} 3 {st.isp} 1 0 0 0",
             f"{st.nmx} -1e30 1e30 -1e30 1e30",
             f"1000000 0 0 {st.itmx} {st.itnw} {st.nwtn} 1",
             f"{st.epsl!r} {st.epsu!r} {st.epss!r}",
             f"{st.ds!r} {st.dsmin!r} {st.dsmax!r} 1",
             "1", "11 0.0",   # the period out of the arclength, as AUTO's demos
             "0", "1", f"-1 {float(mu1)!r}"]
    return "\n".join(lines) + "\n"


def families(exe, mu0: float, mu1: float, ws, st: CycleSettings | None = None,
             workdir=None) -> dict:
    """One AUTO-07p run per family (one per ``w`` of ``ws``), all in one process: the
    cycles from ``mu0`` to ``mu1``. Returns ``{"wall_s", "cpu_s", "mu_end", "period_end",
    "radius_end", "steps"}`` (per family: the end point, the number of steps)."""
    st = st or CycleSettings()
    ws = np.asarray(ws, float)
    with tempfile.TemporaryDirectory(prefix="auto07p-cycles-", dir=workdir) as tmp:
        d = Path(tmp)
        with open(d / "points", "w") as fh:
            for w in ws:
                fh.write(f"{float(mu0)!r} {float(w)!r}\n")
        (d / "fort.2").write_text(_block(st, mu1) * len(ws))
        wall, cpu = _exec(exe, d)
        runs = _runs(read_fort8(d / "fort.8"))
    if len(runs) != len(ws):
        raise RuntimeError(f"AUTO cycles: {len(runs)} runs in fort.8 for {len(ws)} families")
    mu_end, T_end, r_end, steps = (np.full(len(ws), np.nan) for _ in range(4))
    for j, run in enumerate(runs):
        if abs(run[0]["par"][1] - ws[j]) > 1e-9 * ws[j]:  # (AUTO writes 11 digits)
            raise RuntimeError(f"AUTO cycles: run {j} is at w = {run[0]['par'][1]}")
        end = [r for r in run if _type(r["itp"]) == -4] or [run[-1]]
        rec = end[-1]
        mu_end[j], T_end[j], steps[j] = rec["par"][0], rec["par"][10], rec["pt"]
        r_end[j] = _radius(rec)
    return {"wall_s": wall, "cpu_s": cpu, "mu_end": mu_end, "period_end": T_end,
            "radius_end": r_end, "steps": steps}


def _radius(rec) -> float:
    """The largest distance from the z axis over the orbit of a fort.8 record (its rows:
    t, x, y, z at each mesh and collocation point, then the direction and parameters)."""
    body = rec["text"][1:]
    nrow = (len(body))
    vals = []
    for line in body[:nrow]:
        parts = line.split()
        if len(parts) == 4:  # t x y z (the orbit's rows come first, four numbers each)
            vals.append([float(v) for v in parts])
        else:
            break
    a = np.asarray(vals)
    return float(np.max(np.hypot(a[:, 1], a[:, 2]))) if a.size else float("nan")


def build(tree):
    """The cycles model linked against AUTO-07p."""
    return model_exe(tree, CYCLES_F90, "hopf3")
