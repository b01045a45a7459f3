"""The shared figure style: symbols with units, bifurcation diagrams labelled with their
unstable-eigenvalue counts and AUTO codes, reachable maps without contours through
undefined cells, legends outside the data, and PNG/PDF/SVG chosen by the suffix."""

import xml.etree.ElementTree as ET

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
import xarray as xr  # noqa: E402
from matplotlib.contour import ContourSet  # noqa: E402

import jaxpursuit as jp  # noqa: E402
from jaxpursuit.plot import bifurcation_diagram, style  # noqa: E402
from jaxpursuit.plot.diagram import unstable_segments  # noqa: E402
from jaxpursuit.plot.maps import reachable_heatmap  # noqa: E402

V_MAX = 124.0


def _texts(fig):
    return [t.get_text() for ax in fig.axes for t in ax.texts]


def _below_all_axes(fig, legend):
    fig.canvas.draw()
    r = fig.canvas.get_renderer()
    top = legend.get_window_extent(r).y1
    return all(top <= ax.get_window_extent(r).y0 + 1e-6 for ax in fig.axes)


def test_symbols_and_labels():
    assert style.label("eta", "-") == "\u03b7"
    assert style.label("phi", "rad") == "\u03c6 [rad]"
    assert style.label("omega", "rad/s") == "\u03c9 [rad/s]"
    assert style.label("dVdt", "m/s^2") == "dV/dt [m/s\u00b2]"
    assert style.label("r", None) == "r"
    sub = style.symbol("eta_min")
    assert sub.startswith("\u03b7") and "min" in sub and "$_" in sub
    assert style.figsize(1)[0] == style.ONE_COLUMN and style.figsize(2)[0] == style.TWO_COLUMN


def test_unstable_segments_fill_undefined_points():
    # an undefined count (-1, on the singular line) continues the run before it
    assert unstable_segments([0, 0, -1, 2, 2, 1]) == [(0, 4, 0), (3, 6, 2), (5, 6, 1)]
    assert unstable_segments([-1, 1, 1]) == [(0, 3, 1)]
    assert unstable_segments([]) == []


def test_diagram_labels_each_segment_with_its_unstable_count(circle2d):
    fig = bifurcation_diagram(circle2d, model=jp.paper2d)
    c = int(circle2d.count)
    want = {str(n) for _, _, n in unstable_segments(np.asarray(circle2d.n_unstable)[:c])}
    assert want == {"0", "2"}  # the paper's Fig. 6: stable, and two unstable eigenvalues
    counts = {t for t in _texts(fig) if t.isdigit()}
    assert counts == want
    # every count is written in the colour of its segment
    for ax in fig.axes:
        for t in ax.texts:
            if t.get_text().isdigit():
                assert t.get_color() == style.UNSTABLE_COLORS[int(t.get_text())]
    # Greek labels with units, no spelled-out names
    labels = [ax.get_xlabel() for ax in fig.axes] + [ax.get_ylabel() for ax in fig.axes]
    assert "\u03c6 [rad]" in labels and "k" in labels
    assert not any(w in lab for lab in labels for w in ("phi", "eta", "[-]"))
    # the special points carry AUTO codes; coinciding points share one marker and label
    codes = [t for t in _texts(fig) if not t.isdigit()]
    assert "HB" in codes and any("LP" in t and "EP" in t for t in codes)
    leg = fig.legends[0]
    assert any(t.get_text().startswith("LP: ") for t in leg.get_texts())
    assert _below_all_axes(fig, leg)
    plt.close(fig)


def test_diagram_relabels_the_degenerate_centre(circle2d):
    fig = bifurcation_diagram(circle2d, model=jp.paper2d, event_style={
        "hopf": {"code": "C", "label": "degenerate centre"}})
    codes = [t for t in _texts(fig) if not t.isdigit()]
    assert "C" in codes and not any("HB" in t for t in codes)
    assert any("degenerate centre" in t.get_text() for t in fig.legends[0].get_texts())
    plt.close(fig)


@pytest.mark.parametrize("suffix,magic", [(".png", b"\x89PNG"), (".pdf", b"%PDF"),
                                          (".svg", None)])
def test_suffix_picks_the_format(circle2d, tmp_path, suffix, magic):
    paths = [tmp_path / f"d{i}{suffix}" for i in (1, 2)]
    for p in paths:
        bifurcation_diagram(circle2d, model=jp.paper2d, path=p)
    data = paths[0].read_bytes()
    if magic is None:
        root = ET.fromstring(data)
        assert root.tag.endswith("svg")
        assert "\u03c6 [rad]" in data.decode()  # text kept as text
    else:
        assert data.startswith(magic)
    if suffix != ".png":  # vector files carry no date: the same figure, the same bytes
        assert paths[1].read_bytes() == data
    with pytest.raises(ValueError, match="cannot write a figure"):
        style.save(plt.figure(), tmp_path / "d.jpeg")


def _sweep_like(failed=False):
    a = np.geomspace(10.0, 3000.0, 12)
    w = np.geomspace(0.01, 3.0, 12)
    A, W = np.meshgrid(a, w, indexing="ij")
    eta = (A * W / V_MAX) ** 2
    status = np.where(eta <= 1.0, 4, 1)
    eta = np.where(eta <= 1.0, eta, np.nan)
    if failed:
        status[0, 0] = 7
        eta[0, 0] = np.nan
    return xr.Dataset(
        {"eta_min": (("a", "omega"), eta, {"units": "-"}),
         "status": (("a", "omega"), status)},
        coords={"a": ("a", a, {"units": "m"}), "omega": ("omega", w, {"units": "rad/s"})},
        attrs={"continuation_parameter": "eta", "available": 1.0, "log_axes": "a,omega",
               "model": "toy", "model_description": "eta_min = (a omega / 124)^2"})


def test_map_draws_the_given_boundary_and_no_contour(tmp_path):
    ds = _sweep_like(failed=True)
    a = ds["a"].values
    fig = reachable_heatmap(ds, None, curves=[(a, V_MAX / a, "traced: thrust")])
    ax = fig.axes[0]
    assert not any(isinstance(c, ContourSet) and c.levels.size == 1 for c in ax.collections)
    texts = [t.get_text() for t in ax.get_legend().get_texts()]
    assert any(t.startswith("traced boundary (thrust): a\u03c9 = 124 m/s") for t in texts)
    assert any(t.startswith("branch failed (1 point") for t in texts)
    assert "toy" in ax.get_title()
    assert ax.get_xlabel() == "a [m]" and ax.get_ylabel() == "\u03c9 [rad/s]"
    # the legend lies under the axes, not over the map
    fig.canvas.draw()
    r = fig.canvas.get_renderer()
    assert ax.get_legend().get_window_extent(r).y1 <= ax.get_window_extent(r).y0
    style.save(fig, tmp_path / "m.svg")
    assert ET.fromstring((tmp_path / "m.svg").read_bytes()).tag.endswith("svg")


def test_curve_plot_names_the_codimension_two_points_of_cycles():
    """A curve of cycle bifurcations marks its fold-flip, fold-Neimark-Sacker point and
    strong resonances under their names; only a level that is no such point (a
    constraint that starts to bind) is a corner of a limit."""
    from jaxpursuit.curves import Curve
    from jaxpursuit.plot.curves import curve_plot

    b = np.linspace(1.0, 3.0, 9)
    kinds = ["fold_flip", "fold_neimark_sacker", "resonance_1:3", "load_factor"]
    c = Curve("m", ("mu", "b"), {"mu": -b ** 2 / 4, "b": b}, "fold", {},
              events=[{"kind": k, "mu": -1.0, "b": 2.0} for k in kinds])
    fig = curve_plot(c)
    labels = [h.get_label() for h in fig.axes[0].get_lines()]
    assert {"fold flip", "fold neimark sacker", "resonance 1:3",
            "limit changes (corner)"} <= set(labels), labels
    plt.close(fig)
