"""AUTO-07p on the reachable-set grid: found or built, then run in two forms.

AUTO-07p (E. J. Doedel et al., BSD licence) is the long-standing Fortran continuation
code. The benchmark runs it on the same grid as our sweep, in the same process, so that
every ratio it reports is measured, not quoted. Where AUTO-07p comes from, first match:

1. ``JAXPURSUIT_AUTO07P``: a built AUTO-07p tree (one holding ``lib/main.o`` and the other
   objects of its library), used as it is;
2. ``--auto-src PATH`` (``python -m benchmarks``) or ``JAXPURSUIT_AUTO07P_SRC``: AUTO-07p's
   source, a ``.tar.gz`` (as ``git archive`` of its repository makes it) or an unpacked
   tree; built once (``./configure --disable-plaut04 --disable-plaut --disable-gui &&
   make``, serial: about 30-60 s on 2 cores) into ``~/.cache/jaxpursuit/auto07p``
   (``$XDG_CACHE_HOME`` respected) and reused by later runs;
3. a tree built there by an earlier run.

It needs ``gfortran`` (Debian: ``apt-get install gfortran``). Without it, or without a
source, :func:`locate` raises :class:`Unavailable` with the reason, which the benchmark
prints instead of the AUTO-07p rows.

The model (``MODEL_F90``) is the paper's 3-D model with the Table 1 aircraft, written as
an AUTO user would write it: ``PAR(1) = eta``, ``PAR(2) = a``, ``PAR(3) = omega``, analytic
Jacobian and parameter derivatives, and the phi equation multiplied by ``r``
(``phi' = cos(phi) - r``: the same equilibria for ``r > 0``), so that the engagement
``r -> 0, k = 1`` is a regular fold (LP) of the equilibria in ``eta`` at
``eta_min = C2 / C1``, which AUTO detects and locates itself. ``STPNT`` starts each run at
the closed-form equilibrium at ``eta = 0.05 C2 / C1`` of the run's circle (the start of
our sweep), reading the circles one per run from a file ``points``.

The two forms run the model's executable, linked against AUTO's library as its own
makefiles do, with the old numeric constants file ``fort.2``, which holds one block per
run and lets one process do many runs (no process start per grid point):

- :func:`branch_per_point`: one branch per grid point, all in one process (or split over
  several at once), ``eta`` from the start to the first LP (``ILP = -1`` stops there),
  ``DSMAX = 0.05``;
- :func:`fold_per_row`: per omega row, the branch at the row's first ``a`` locates the
  fold (one process for all rows), then AUTO's two-parameter fold continuation
  (``ISW = 2`` restarted at that LP, free parameters ``a`` and ``eta``) runs along the
  row with a user point (UZ) at each of the grid's ``a`` and a stop at the last one
  (second process, restarting from the first one's solutions relabelled one per row).

``fort.7`` (every step) and ``fort.9`` (diagnostics) go to ``/dev/null``: at 256 x 256
they would be several hundred MB; the answers are read from ``fort.8`` (labelled points, 11
significant digits). Wall time is the processes' time from start to exit; the input files
are written and ``fort.8`` parsed outside it. CPU time is the children's user + system
time over the same span.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tarfile
import tempfile
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

ENV_TREE = "JAXPURSUIT_AUTO07P"
ENV_SRC = "JAXPURSUIT_AUTO07P_SRC"

# Table 1 aircraft, as in jaxpursuit.models.paper
TABLE1 = {"m": 15118.35, "Tm": 49817.6, "S": 37.16, "CD": 0.1423, "rho": 1.225}

# the user routines AUTO-07p links against that these models leave empty
STUBS_F90 = """
SUBROUTINE BCND
END SUBROUTINE BCND

SUBROUTINE ICND
END SUBROUTINE ICND

SUBROUTINE FOPT
END SUBROUTINE FOPT

SUBROUTINE PVLS
END SUBROUTINE PVLS
"""

MODEL_F90 = """\
! The paper's 3-D pursuit model (Table 1 aircraft), desingularised: phi' times r, so the
! engagement r -> 0, k = 1 is a regular fold of the equilibria in eta.
! U = (r, phi, k); PAR(1) = eta, PAR(2) = a [m], PAR(3) = omega [rad/s].
MODULE PAPER3D
  IMPLICIT NONE
  DOUBLE PRECISION, PARAMETER :: XM={m}D0, TM={Tm}D0, S={S}D0, CD={CD}D0, RHO={rho}D0
  INTEGER :: NREAD = 0
CONTAINS
  SUBROUTINE COEFFS(A, W, C1, C2)
    DOUBLE PRECISION, INTENT(IN) :: A, W
    DOUBLE PRECISION, INTENT(OUT) :: C1, C2
    C1 = TM / (XM * A * W * W)
    C2 = RHO * A * S * CD / (2 * XM)
  END SUBROUTINE COEFFS
END MODULE PAPER3D

SUBROUTINE FUNC(NDIM, U, ICP, PAR, IJAC, F, DFDU, DFDP)
  USE PAPER3D
  IMPLICIT NONE
  INTEGER, INTENT(IN) :: NDIM, ICP(*), IJAC
  DOUBLE PRECISION, INTENT(IN) :: U(NDIM), PAR(*)
  DOUBLE PRECISION, INTENT(OUT) :: F(NDIM)
  DOUBLE PRECISION, INTENT(INOUT) :: DFDU(NDIM, NDIM), DFDP(NDIM, *)
  DOUBLE PRECISION R, PHI, K, ETA, A, W, C1, C2
  R = U(1)
  PHI = U(2)
  K = U(3)
  ETA = PAR(1)
  A = PAR(2)
  W = PAR(3)
  CALL COEFFS(A, W, C1, C2)
  F(1) = SIN(PHI) - K
  F(2) = COS(PHI) - R
  F(3) = ETA * C1 - C2 * K * K
  IF (IJAC == 0) RETURN
  DFDU(:, :) = 0
  DFDU(1, 2) = COS(PHI)
  DFDU(1, 3) = -1
  DFDU(2, 1) = -1
  DFDU(2, 2) = -SIN(PHI)
  DFDU(3, 3) = -2 * C2 * K
  IF (IJAC == 1) RETURN
  DFDP(:, 1:3) = 0
  DFDP(3, 1) = C1
  DFDP(3, 2) = -(ETA * C1 + C2 * K * K) / A
  DFDP(3, 3) = -2 * ETA * C1 / W
END SUBROUTINE FUNC

SUBROUTINE STPNT(NDIM, U, PAR, T)
  USE PAPER3D
  IMPLICIT NONE
  INTEGER, INTENT(IN) :: NDIM
  DOUBLE PRECISION, INTENT(INOUT) :: U(NDIM), PAR(*)
  DOUBLE PRECISION, INTENT(IN) :: T
  DOUBLE PRECISION A, W, ETA0, C1, C2, K
  ! one circle (a, omega, start eta) per run, in the order of the runs in fort.2
  IF (NREAD == 0) OPEN(31, FILE='points', STATUS='old')
  NREAD = NREAD + 1
  READ(31, *) A, W, ETA0
  CALL COEFFS(A, W, C1, C2)
  K = SQRT(ETA0 * C1 / C2)
  PAR(1) = ETA0
  PAR(2) = A
  PAR(3) = W
  U(3) = K
  U(2) = ASIN(K)
  U(1) = COS(U(2))
END SUBROUTINE STPNT
""".format(**{k: repr(v) for k, v in TABLE1.items()}) + STUBS_F90


@dataclass
class Settings:
    """AUTO constants of the two forms (the old numeric ``fort.2`` format)."""

    ds: float = 0.01          # branch: first step
    dsmax: float = 0.05       # branch: largest step
    dsmin: float = 1e-6
    epsl: float = 1e-10       # Newton tolerances (parameters, states)
    epsu: float = 1e-10
    epss: float = 1e-7        # location of special points (LP, UZ)
    itmx: int = 8
    itnw: int = 7
    nwtn: int = 3
    isp: int = 1              # AUTO's stability (eigenvalues) and HB test on, as in ours
    nmx: int = 1000
    fold_ds: float = 0.01     # fold locus: steps in a [m] (AUTO tests no UZ in the first)
    fold_dsmax: float = 5.0
    fold_epss: float = 1e-9   # location of the UZ points at the grid's a (to 1e-11 in a)
    eta_start: float = 0.05   # start at eta = eta_start * C2 / C1, as our sweep

    def describe(self):
        return (f"analytic Jacobian, EPSL = EPSU = {self.epsl:g}, ISP = {self.isp}; "
                f"branch DS = {self.ds:g}, DSMAX = {self.dsmax:g}, EPSS = {self.epss:g}; "
                f"fold locus DS = {self.fold_ds:g} m, DSMAX = {self.fold_dsmax:g} m, "
                f"EPSS = {self.fold_epss:g}")


class Unavailable(Exception):
    """AUTO-07p cannot be run here; ``str(e)`` says why."""


def cache_dir():
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"),
                                                             ".cache")
    return Path(base) / "jaxpursuit" / "auto07p"


def _is_built(tree):
    return (Path(tree) / "lib" / "main.o").is_file()


def _library(tree):
    objs = sorted(str(p) for p in (Path(tree) / "lib").glob("*.o"))
    if not objs:
        raise Unavailable(f"{tree}: no lib/*.o (not a built AUTO-07p tree)")
    return objs


def _gfortran():
    fc = shutil.which("gfortran")
    if fc is None:
        raise Unavailable("gfortran not found (Debian: apt-get install gfortran)")
    return fc


def _source_key(src):
    src = Path(src)
    if src.is_file():
        h = hashlib.sha256()
        with open(src, "rb") as fh:
            for blk in iter(lambda: fh.read(1 << 20), b""):
                h.update(blk)
        return "src-" + h.hexdigest()[:12]
    return "tree-" + hashlib.sha256(str(src.resolve()).encode()).hexdigest()[:12]


def _unpack(src, dest):
    """AUTO-07p's source (tarball or tree) into dest/auto-07p."""
    src = Path(src)
    if src.is_dir():
        shutil.copytree(src, dest / "auto-07p", symlinks=True)
        return dest / "auto-07p"
    if not tarfile.is_tarfile(src):
        raise Unavailable(f"{src}: neither a tarball nor a directory")
    with tarfile.open(src) as tf:
        names = tf.getnames()
        kw = {"filter": "data"} if hasattr(tarfile, "data_filter") else {}
        tf.extractall(dest, **kw)
    tops = {n.split("/", 1)[0] for n in names if n and not n.startswith(".")}
    for top in sorted(tops):
        if (dest / top / "configure").is_file():
            if top != "auto-07p":
                (dest / top).rename(dest / "auto-07p")
            return dest / "auto-07p"
    raise Unavailable(f"{src}: no AUTO-07p tree (configure script) inside")


def build(src, log=print):
    """Build AUTO-07p from ``src`` into the cache (once) and return the built tree."""
    _gfortran()
    src = Path(src).expanduser()
    if not src.exists():
        raise Unavailable(f"AUTO-07p source {src} does not exist")
    if src.is_dir() and _is_built(src):
        return src
    final = cache_dir() / _source_key(src)
    tree = final / "auto-07p"
    if _is_built(tree):
        return tree
    final.parent.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix="build-", dir=final.parent))
    try:
        t0 = time.perf_counter()
        log(f"  building AUTO-07p from {src} into {final} (once; about a minute)")
        top = _unpack(src, work)
        with open(work / "build.log", "w") as fh:
            for cmd in (["./configure", "--disable-plaut04", "--disable-plaut",
                         "--disable-gui"], ["make"]):  # serial: -j2 races on support.mod
                r = subprocess.run(cmd, cwd=top, stdout=fh, stderr=subprocess.STDOUT)
                if r.returncode != 0:
                    tail = (work / "build.log").read_text().splitlines()[-5:]
                    raise Unavailable(f"AUTO-07p build failed ({' '.join(cmd)}: exit "
                                      f"{r.returncode}; {' | '.join(tail)})")
        if not _is_built(top):
            raise Unavailable("AUTO-07p build produced no lib/main.o")
        shutil.move(str(work / "build.log"), str(top / "build.log"))
        if final.exists():  # built meanwhile by another process
            shutil.rmtree(work, ignore_errors=True)
        else:
            work.rename(final)
        log(f"  built in {time.perf_counter() - t0:.0f} s")
        return tree
    finally:
        if work.exists() and work != final:
            shutil.rmtree(work, ignore_errors=True)


def locate(src=None, log=print):
    """The built AUTO-07p tree to use (see the module docstring), or :class:`Unavailable`."""
    env_tree = os.environ.get(ENV_TREE)
    if env_tree:
        tree = Path(env_tree).expanduser()
        if not _is_built(tree):
            raise Unavailable(f"{ENV_TREE}={env_tree}: no lib/main.o there (not a built "
                              "AUTO-07p tree)")
        _gfortran()
        return tree
    src = src or os.environ.get(ENV_SRC)
    if src:
        return build(src, log)
    _gfortran()
    root = cache_dir()
    built = sorted(p / "auto-07p" for p in root.glob("*") if _is_built(p / "auto-07p"))
    if built:
        return built[0]
    raise Unavailable(f"no AUTO-07p: pass --auto-src PATH or set {ENV_SRC} (its source: "
                      f"a tarball or an unpacked tree), or {ENV_TREE} (a built tree)")


def model_exe(tree, source=MODEL_F90, name="paper3d"):
    """A model (Fortran ``source``) linked against AUTO-07p's library (compiled once per
    tree and model)."""
    fc = _gfortran()
    key = hashlib.sha256((str(Path(tree).resolve()) + source).encode()).hexdigest()[:12]
    d = cache_dir() / "models" / key
    exe = d / f"{name}.exe"
    if exe.is_file():
        return exe
    d.mkdir(parents=True, exist_ok=True)
    (d / f"{name}.f90").write_text(source)
    for cmd in ([fc, "-O", "-fopenmp", "-c", f"{name}.f90"],
                [fc, "-fopenmp", f"{name}.o", "-o", f"{name}.exe.tmp", *_library(tree)]):
        r = subprocess.run(cmd, cwd=d, capture_output=True, text=True)
        if r.returncode != 0:
            raise Unavailable(f"model build failed: {' '.join(cmd[:3])}: {r.stderr[-400:]}")
    os.replace(d / f"{name}.exe.tmp", exe)
    return exe


# --- constants files --------------------------------------------------------------------

def _block(irs, ilp, icp, isw, nmx, ds, dsmax, st, uzr=()):
    """One run of the old numeric constants format (AUTO-07p reads several in a row)."""
    lines = [f"3 1 {irs} {ilp}",
             f"{len(icp)} " + " ".join(str(i) for i in icp),
             f"15 4 3 {st.isp} {isw} 0 0 0",
             f"{nmx} -1e30 1e30 -1e30 1e30",
             f"1000000 0 0 {st.itmx} {st.itnw} {st.nwtn} 1",
             f"{st.epsl!r} {st.epsu!r} {st.epss!r}",
             f"{ds!r} {st.dsmin!r} {dsmax!r} 1",
             "0", "0", str(len(uzr))]
    lines += [f"{i} {float(v)!r}" for i, v in uzr]
    return "\n".join(lines) + "\n"


def closed(a, w):
    """eta_min = C2 / C1 = rho S CD (a w)^2 / (2 Tm)."""
    t = TABLE1
    return t["rho"] * t["S"] * t["CD"] * (a * w) ** 2 / (2 * t["Tm"])


def _points_file(path, A, W, st):
    with open(path, "w") as fh:
        for a, w in zip(A, W):
            fh.write(f"{float(a)!r} {float(w)!r} {float(st.eta_start * closed(a, w))!r}\n")


# --- fort.8 -------------------------------------------------------------------------------

def read_fort8(path):
    """The labelled solutions of a fort.8 in file order: dicts with the header fields
    ``ibr, pt, itp, lab, nfpr, isw``, the record's text lines and ``par`` (all NPAR)."""
    out = []
    with open(path) as fh:
        lines = fh.readlines()
    i = 0
    while i < len(lines):
        h = lines[i].split()
        if not h:
            i += 1
            continue
        hdr = [int(x) for x in h]
        nrow, npar = hdr[8], hdr[11]
        body = lines[i + 1:i + 1 + nrow]
        vals = " ".join(body).split()
        out.append({"ibr": hdr[0], "pt": hdr[1], "itp": hdr[2], "lab": hdr[3],
                    "nfpr": hdr[4], "isw": hdr[5], "ndim": hdr[7] - 1,
                    "u": [float(x) for x in vals[1:hdr[7]]],
                    "par": [float(x) for x in vals[-npar:]],
                    "text": lines[i:i + 1 + nrow]})
        i += 1 + nrow
    return out


def _runs(recs, restarts=False):
    """fort.8 records split into runs: a run from STPNT starts with its start point
    (pt 1); restarted runs (which do not write their start) each get a new branch number."""
    runs = []
    for r in recs:
        new = r["ibr"] != runs[-1][-1]["ibr"] if restarts and runs else r["pt"] == 1
        if new or not runs:
            runs.append([])
        runs[-1].append(r)
    return runs


def _type(itp):
    """AUTO's point type (ITP without the ITPST tens): 2 LP, -4 UZ, 9 EP, ..."""
    return int(np.sign(itp)) * (abs(itp) % 10)


def _exec(exe, *dirs):
    """Run the model in each folder (fort.2, points, fort.3 there), all at once; wall
    seconds from the first start to the last exit, and the children's CPU seconds."""
    outs, procs = [], []
    for d in dirs:
        for name in ("fort.7", "fort.9"):
            if not (d / name).exists():
                os.symlink(os.devnull, d / name)
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    c0 = os.times()
    t0 = time.perf_counter()
    try:
        for d in dirs:
            outs.append(open(d / "stdout.txt", "w"))
            procs.append(subprocess.Popen([str(exe)], cwd=d, stdout=outs[-1],
                                          stderr=subprocess.STDOUT, env=env))
        codes = [p.wait() for p in procs]
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
                p.wait()
        for fh in outs:
            fh.close()
    wall = time.perf_counter() - t0
    c1 = os.times()
    for d, rc in zip(dirs, codes):
        if rc != 0:
            tail = (d / "stdout.txt").read_text().splitlines()[-4:]
            raise RuntimeError(f"AUTO-07p run in {d} exited {rc}: {' | '.join(tail)}")
    cpu = (c1.children_user - c0.children_user) + (c1.children_system - c0.children_system)
    return wall, cpu


def _lp_of_runs(recs, A, W, what):
    """eta at the LP of each run, steps to it; checks that run i is circle i."""
    runs = _runs(recs)
    if len(runs) != len(A):
        raise RuntimeError(f"{what}: {len(runs)} runs in fort.8 for {len(A)} circles")
    eta = np.full(len(A), np.nan)
    steps = np.zeros(len(A), int)
    lp = []
    for i, run in enumerate(runs):
        p = run[0]["par"]
        if not (np.isclose(p[1], A[i], rtol=1e-9) and np.isclose(p[2], W[i], rtol=1e-9)):
            raise RuntimeError(f"{what}: run {i} is at a = {p[1]}, omega = {p[2]}, not "
                               f"{A[i]}, {W[i]}")
        found = [r for r in run if _type(r["itp"]) == 2]
        if found:
            eta[i] = found[0]["par"][0]
            steps[i] = found[0]["pt"]
            lp.append(found[0])
        else:
            lp.append(None)
    return eta, steps, lp


def branch_per_point(exe, a, omega, st=None, processes=1, workdir=None):
    """One AUTO branch per grid point: one run per point, all in one process (or the
    grid split into ``processes`` contiguous parts run at the same time). Returns
    ``{"wall_s", "cpu_s", "eta" (len(a) x len(omega)), "steps"}``."""
    st = st or Settings()
    A, W = (x.ravel() for x in np.meshgrid(a, omega, indexing="ij"))
    parts = [p for p in np.array_split(np.arange(A.size), processes) if p.size]
    blk = _block(0, -1, [1], 1, st.nmx, st.ds, st.dsmax, st)
    with tempfile.TemporaryDirectory(prefix="auto07p-", dir=workdir) as tmp:
        dirs = []
        for k, idx in enumerate(parts):
            d = Path(tmp) / f"part{k}"
            d.mkdir()
            _points_file(d / "points", A[idx], W[idx], st)
            (d / "fort.2").write_text(blk * idx.size)
            dirs.append(d)
        wall, cpu = _exec(exe, *dirs)
        eta, steps = np.empty(A.size), np.empty(A.size, int)
        for d, idx in zip(dirs, parts):
            eta[idx], steps[idx], _ = _lp_of_runs(read_fort8(d / "fort.8"), A[idx], W[idx],
                                                  "branch per point")
    shape = (len(a), len(omega))
    return {"wall_s": wall, "cpu_s": cpu, "eta": eta.reshape(shape),
            "steps": steps.reshape(shape), "runs": len(A), "processes": len(parts)}


def fold_per_row(exe, a, omega, st=None, workdir=None):
    """Per omega row: the fold at the row's first a (a branch, as above; one process for
    all rows), then the fold continued in (a, eta) along the row with a UZ point at every
    grid a (one process for all rows). Returns ``{"wall_s", "cpu_s", "eta", ...}``."""
    st = st or Settings()
    a = np.asarray(a, float)
    omega = np.asarray(omega, float)
    n_a, n_w = len(a), len(omega)
    A0 = np.full(n_w, a[0])
    with tempfile.TemporaryDirectory(prefix="auto07p-", dir=workdir) as tmp:
        d1, d2 = Path(tmp) / "locate", Path(tmp) / "locus"
        d1.mkdir()
        d2.mkdir()
        _points_file(d1 / "points", A0, omega, st)
        (d1 / "fort.2").write_text(_block(0, -1, [1], 1, st.nmx, st.ds, st.dsmax, st) * n_w)
        uzr = [(2, x) for x in a[1:-1]] + [(-2, a[-1])]  # UZ at each a, stop at the last
        st2 = replace(st, epss=st.fold_epss)
        (d2 / "fort.2").write_text("".join(
            _block(j + 1, 0, [2, 1], 2, st.nmx, st.fold_ds, st.fold_dsmax, st2, uzr)
            for j in range(n_w)))
        wall1, cpu1 = _exec(exe, d1)
        t0 = time.perf_counter()
        eta0, steps0, lp = _lp_of_runs(read_fort8(d1 / "fort.8"), A0, omega,
                                       "fold locus (locate)")
        if any(x is None for x in lp):
            missing = [float(omega[j]) for j, x in enumerate(lp) if x is None]
            raise RuntimeError(f"fold locus: no LP at a = {a[0]} for omega = {missing}")
        with open(d2 / "fort.3", "w") as fh:  # the LPs, labelled 1..n_w (one per row)
            for j, rec in enumerate(lp):
                h = rec["text"][0].split()
                h[3] = str(j + 1)
                fh.write("".join(f"{x:>6}" for x in h[:6]) + f"{h[6]:>8}{h[7]:>6}"
                         f"{h[8]:>8}" + "".join(f"{x:>5}" for x in h[9:]) + "\n")
                fh.writelines(rec["text"][1:])
        relabel = time.perf_counter() - t0
        wall2, cpu2 = _exec(exe, d2)
        runs = _runs(read_fort8(d2 / "fort.8"), restarts=True)
    if len(runs) != n_w:
        raise RuntimeError(f"fold locus: {len(runs)} runs in fort.8 for {n_w} rows")
    eta = np.full((n_a, n_w), np.nan)
    a_at = np.full((n_a, n_w), np.nan)  # where AUTO located each UZ point
    eta[0] = eta0
    a_at[0] = a[0]
    steps = np.zeros(n_w, int)
    for j, run in enumerate(runs):
        uz = [r for r in run if _type(r["itp"]) == -4]
        steps[j] = run[-1]["pt"]
        if abs(run[0]["par"][2] - omega[j]) > 1e-9 * omega[j]:
            raise RuntimeError(f"fold locus: run {j} at omega = {run[0]['par'][2]}")
        for r in uz:
            i = int(np.argmin(np.abs(a - r["par"][1])))
            if abs(a[i] - r["par"][1]) <= 1e-6 * a[i] and i > 0:
                eta[i, j] = r["par"][0]
                a_at[i, j] = r["par"][1]
    return {"wall_s": wall1 + relabel + wall2, "cpu_s": cpu1 + cpu2, "eta": eta, "a_at": a_at,
            "locate_wall_s": wall1, "locus_wall_s": wall2, "steps_locate": steps0,
            "steps_locus": steps, "runs": 2 * n_w, "processes": 2}
