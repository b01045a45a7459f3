"""One status vocabulary, ``throw=``, and every result as a table (``to_csv``,
``to_xarray``), checked against closed forms and against the result's own buffers."""

import csv
import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxpursuit as jp
from jaxpursuit import _status
from jaxpursuit.branch import FAILURES, BranchStatus
from jaxpursuit.cycles import CycleStatus

SQ5 = math.sqrt(5.0)
# a step bound far too small for the range: the branch uses all its points (max_steps);
# the settings are traced, so this is the program of every paper2d branch in k
CRAWL = jp.Settings(ds=1e-6, ds_min=1e-9, ds_max=1e-6)


def test_one_vocabulary_of_statuses():
    assert jp.STATUS == _status.names(BranchStatus) == (
        "not_run", "reached_end", "max_steps", "step_collapse", "boundary", "nonfinite",
        "closed_loop", "start_failed")
    assert jp.status_message(2) == "max_steps: used all max_steps points (raise max_steps)"
    # the cycles' statuses extend the branch's, with the same codes
    assert _status.names(CycleStatus) == jp.STATUS + ("period_unbounded", "period_vanished")
    assert _status.code(CycleStatus, "start_failed") == jp.STATUS.index("start_failed")
    from jaxpursuit import simulate as sim

    assert sim.STATUS == ("finished", "captured", "left_domain", "event", "max_steps",
                          "failed")
    assert sim.status_message(0) == "finished: reached the end time"
    with pytest.raises(ValueError, match="unknown status 'done'; known: not_run"):
        _status.code(BranchStatus, "done")


def test_throw_raises_on_failure_and_passes_the_rest(branch2d):
    ok = jp.continuation("paper2d", 0.05, 0.99, param="k", throw=True)
    for a, b in zip(np.asarray(ok.x), np.asarray(branch2d.x)):  # the same branch
        assert np.array_equal(a, b, equal_nan=True)
    crawl = jp.continuation("paper2d", 0.05, 0.99, param="k", settings=CRAWL)
    assert jp.STATUS[int(crawl.status)] == "max_steps" and int(crawl.status) in FAILURES
    with pytest.raises(jp.StatusError, match=r"^the branch ended with max_steps: used all "
                       r"max_steps points \(raise max_steps\); pass throw=False"):
        jp.continuation("paper2d", 0.05, 0.99, param="k", settings=CRAWL, throw=True)
    # a batch names its first failing lane; without throw every lane keeps its status
    starts, stops = jnp.array([0.1, 1.3, 0.4]), jnp.array([0.99, 0.99, 0.99])
    B = jp.continuation_batch("paper2d", starts, stops, param="k")
    assert [jp.STATUS[int(s)] for s in B.status] == ["reached_end", "start_failed",
                                                      "reached_end"]
    with pytest.raises(jp.StatusError, match=r"lane 1; 1 of 3 lanes failed\) ended with "
                       r"start_failed: the start point is not an equilibrium"):
        jp.continuation_batch("paper2d", starts, stops, param="k", throw=True)


def test_throw_under_jit_is_an_equinox_runtime_error():
    f = eqx.filter_jit(lambda s: jp.continuation("paper2d", s, 0.99, param="k",
                                                 throw=True).count)
    assert int(f(jnp.float64(0.1))) > 3
    with pytest.raises(eqx.EquinoxRuntimeError, match="the branch ended with start_failed"):
        f(jnp.float64(1.3))


def test_branch_as_dataset_and_csv(branch2d, tmp_path):
    ds = branch2d.to_xarray()
    n = int(branch2d.count)
    k = ds["k"].values
    assert ds.sizes["point"] == n and k[0] == 0.05 and k[-1] == pytest.approx(0.99, abs=1e-12)
    # the closed-form equilibrium r = sqrt(1 - k^2), phi = arcsin k
    assert np.max(np.abs(ds["r"].values - np.sqrt(1 - k**2))) < 1e-10
    assert np.max(np.abs(ds["phi"].values - np.arcsin(k))) < 1e-10
    assert ds["eigenvalues"].shape == (n, 2) and ds["eigenvalues"].dtype == complex
    assert ds.attrs["status"] == "reached_end" and ds.attrs["message"] == branch2d.message
    tc = np.flatnonzero(ds["event_kind"].values == "type_change")
    assert ds["event_param"].values[tc[0]] == pytest.approx(2 / SQ5, abs=1e-8)
    assert set(ds["type"].values[:3]) == {"stable focus"}
    # the CSV is the rows at full precision: read back, the floats are the same bits
    branch2d.to_csv(tmp_path / "b.csv")
    with open(tmp_path / "b.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == n and list(rows[0])[:3] == ["k", "r", "phi"]
    assert [float(r["r"]) for r in rows] == list(ds["r"].values)
    two = jax.tree.map(lambda z: jnp.stack([z, z]), branch2d)  # a batch of two lanes
    with pytest.raises(ValueError, match="single branch"):
        two.to_xarray()


def test_trajectories_throw_and_tables(tmp_path):
    from jaxpursuit import simulate as sim

    x0 = np.array([[1.0, 0.3], [0.5, 1.0]])
    with pytest.raises(jp.StatusError, match=r"lane 0; 2 of 2 lanes failed\) ended with "
                       "max_steps"):
        sim.ensemble("paper2d", x0, t1=50.0, max_steps=3, throw=True)
    ts = np.linspace(0.0, 40.0, 5)
    e = sim.ensemble("paper2d", x0, t1=40.0, save_ts=ts, params={"k": np.array([0.5, 0.6])},
                     rtol=1e-10, throw=True)
    ds = e.to_xarray()
    assert list(ds["status_name"].values) == ["finished", "finished"]
    assert np.array_equal(ds["r"].values, np.asarray(e.ys)[:, :, 0])
    assert list(ds["k"].values) == [0.5, 0.6] and list(ds["psi"].values) == list(ts)
    # every lane has settled on its stable focus: r = sqrt(1 - k^2)
    assert np.allclose(ds["r_final"].values, np.sqrt(1 - np.array([0.25, 0.36])), atol=1e-6)
    h = sim.simulate("paper2d", [1.0, 0.3], t1=40.0, n_save=9)
    hs = h.to_xarray()
    assert hs.attrs["status"] == "finished" and hs.attrs["k"] == 0.5
    assert hs["r"].values[-1] == pytest.approx(math.sqrt(0.75), abs=1e-6)
    # dr/dpsi = sin(phi) - k on the saved points
    assert np.allclose(hs["drdpsi"].values, np.sin(hs["phi"].values) - 0.5, atol=1e-12)
    h.to_csv(tmp_path / "h.csv")
    with open(tmp_path / "h.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert [float(r["psi"]) for r in rows] == list(hs["psi"].values)


def test_detectors_as_strategy_objects():
    from jaxpursuit.branch import Fold, LevelCrossing, LevelTouch, TypeChange

    prob = jp.ContinuationProblem("paper2d", "k", detect=(TypeChange(), "levels"))
    assert prob.detect == frozenset({"type", "levels"})
    # paper2d's level k = 1 is reached at an extremum (a touch): both level detectors run
    assert prob.detectors == (TypeChange(), LevelCrossing(), LevelTouch())
    assert jp.ContinuationProblem("paper2d", "k").detectors[0] == Fold()
    b = jp.continuation(prob, 0.05, 0.99)
    (tc,) = b.events_of("type_change")
    assert tc["param"] == pytest.approx(2 / SQ5, abs=1e-8)  # focus -> node at k = 2/sqrt(5)
    assert {e["kind"] for e in b.event_list()} == {"type_change"}
    with pytest.raises(jp.ModelError, match="unknown detector 'folds'; choose from"):
        jp.ContinuationProblem("paper2d", "k", detect=("folds",))
