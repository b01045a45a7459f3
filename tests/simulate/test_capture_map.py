"""Capture-time maps over parameters and initial conditions (xarray) and their heatmap."""

from __future__ import annotations

import numpy as np
import pytest

from jaxpursuit import simulate as sim
from jaxpursuit.models import ModelError


@pytest.fixture(scope="module")
def eta_omega_map():
    return sim.capture_time_map("paper3d_rt", {"eta": [0.6, 0.66, 0.9], "omega": [0.8, 1.0]},
                                r_capture=1.0, t1=300.0, rtol=1e-10, atol=1e-10, chunk_size=4)


def test_map_coordinates_and_values(eta_omega_map, ref):
    ds = eta_omega_map
    assert ds.capture_time.dims == ("eta", "omega")
    np.testing.assert_allclose(ds.eta.values, [0.6, 0.66, 0.9])
    np.testing.assert_allclose(ds.omega.values, [0.8, 1.0])
    t = ds.capture_time
    # from the centre at rest with eta constant from t = 0: the oracle's 148.9627 s
    assert float(t.sel(eta=0.66, omega=1.0)) == pytest.approx(148.9627, abs=1e-4)
    # eta = 0.6 < eta_e(omega = 1) = 0.6501: no capture
    assert np.isnan(float(t.sel(eta=0.6, omega=1.0)))
    assert int(ds.status.sel(eta=0.6, omega=1.0)) == sim.STATUS.index("finished")
    # eta_e(omega = 0.8) = 0.6501 * 0.64 = 0.416: every eta captures, faster with more thrust
    col = t.sel(omega=0.8).values
    assert np.all(np.isfinite(col)) and np.all(np.diff(col) < 0)
    # one point against scipy
    p = dict(ref.TABLE1, omega=0.8)
    ev = lambda t, x, e: x[0] - 1.0  # noqa: E731
    ev.terminal = True
    sol = ref.dop853(lambda t, x, e: ref.f3d_rt(t, x, lambda s: e, p), (0.0, 300.0),
                     [100.0, 0.0, 0.0], args=(0.9,), events=[ev])
    assert float(t.sel(eta=0.9, omega=0.8)) == pytest.approx(sol.t_events[0][0], abs=1e-5)
    assert ds.attrs["model"] == "paper3d_rt" and "1: captured" in ds.attrs["status_names"]
    np.testing.assert_allclose(ds.final_R.values[np.isfinite(t.values)], 1.0, atol=1e-9)


def test_heatmap(eta_omega_map, tmp_path):
    from jaxpursuit.plot.history import capture_map_plot

    out = tmp_path / "map.png"
    capture_map_plot(eta_omega_map, x="eta", y="omega", path=out)
    assert out.stat().st_size > 5_000
    fig = capture_map_plot(eta_omega_map, x="eta", sel={"omega": 1.0}, path=tmp_path / "l.png")
    assert "omega = 1" in fig.axes[0].get_title() or "\u03c9 = 1" in fig.axes[0].get_title()
    with pytest.raises(ValueError, match="axes must be among"):
        capture_map_plot(eta_omega_map, x="a")


def test_map_over_initial_conditions_and_parameter():
    # 2-D, k > 1 from r = 1 and two headings: capture times; phi = 0 gives the oracle value
    ds = sim.capture_time_map("paper2d", {"k": [1.5, 2.0], "phi": [0.0, 1.0]}, x0={"r": 1.0},
                              r_capture=1e-9, t1=20.0, rtol=1e-11, atol=1e-13, solver="dopri8")
    assert ds.capture_time.dims == ("k", "phi")
    np.testing.assert_allclose(ds.capture_time.sel(phi=0.0).values, [0.917491204, 0.580795421],
                               atol=1e-6)
    assert np.all(np.isfinite(ds.capture_time.values))


@pytest.mark.parametrize(
    "grid, kwargs, match",
    [
        ({}, {}, "empty grid"),
        ({"eta": []}, {}, "empty grid: axis 'eta'"),
        ({"eta": (0.5, 0.7, 0)}, {}, "empty grid: axis 'eta' has 0 points"),
        ({"zeta": [1.0]}, {}, "unknown grid axis 'zeta'"),
        ({"eta": [0.7]}, {"schedules": {"eta": sim.step(1.0, 0.7)}}, "also scheduled"),
        ({"eta": [-0.7]}, {}, "parameter 'eta'"),
        ({"eta": [0.7]}, {"r_capture": -1.0}, "r_capture"),
    ],
)
def test_map_bad_input(grid, kwargs, match):
    kwargs = {"r_capture": 1.0, **kwargs}
    with pytest.raises(ModelError, match=match):
        sim.capture_time_map("paper3d_rt", grid, **kwargs)


def test_map_checkpoint_resume(eta_omega_map, tmp_path):
    """The map runs through the shared chunk store: killed after one chunk, resumed, equal."""
    import xarray as xr

    from jaxpursuit.batch import GridError

    out = tmp_path / "map.nc"

    class Stop(Exception):
        pass

    def kill(done, total, seconds):
        raise Stop

    args = ("paper3d_rt", {"eta": [0.6, 0.66, 0.9], "omega": [0.8, 1.0]})
    kw = dict(r_capture=1.0, t1=300.0, rtol=1e-10, atol=1e-10, chunk_size=4, out=str(out))
    with pytest.raises(Stop):
        sim.capture_time_map(*args, progress=kill, **kw)
    with pytest.raises(GridError, match="resume"):
        sim.capture_time_map(*args, **kw)
    ds = sim.capture_time_map(*args, resume=True, **kw)
    disk = xr.load_dataset(out, engine="scipy")
    for d in (ds, disk):
        assert np.array_equal(d.capture_time.values, eta_omega_map.capture_time.values,
                              equal_nan=True)
