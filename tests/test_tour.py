"""The README's five-minute tour: a user's model file loaded as FILE.py:NAME."""

import importlib.util
import pathlib

import numpy as np
import pytest

import jaxpursuit as jp
from jaxpursuit.models import ModelError

TOUR = pathlib.Path(__file__).resolve().parents[1] / "docs" / "tour" / "dragrise.py"


@pytest.mark.slow
def test_user_model_file_engages_at_its_closed_form():
    model = jp.get_model(f"{TOUR}:MODEL")
    assert model.name == "dragrise" and jp.get_model(f"{TOUR}:MODEL") is model
    spec = importlib.util.spec_from_file_location("dragrise_check", TOUR)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    for a, w in ((100.0, 1.0), (900.0, 0.12)):
        b = jp.continuation(model, 1e-6, 1.0, param="eta", params={"a": a, "omega": w})
        eng = b.events_of("boundary")
        assert eng, b.message
        assert eng[0]["param"] == pytest.approx(mod.eta_min(a, w), rel=1e-10)
        # the closed-form start point is an equilibrium
        p = model.parameters({"a": a, "omega": w, "eta": 0.3})
        assert np.max(np.abs(np.asarray(model.f(model.equilibrium(p), p)))) < 1e-12


def test_bad_model_specs():
    with pytest.raises(ModelError, match="does not exist"):
        jp.get_model("no/such/file.py:MODEL")
    with pytest.raises(ModelError, match="no Model object named 'NOPE'"):
        jp.get_model(f"{TOUR}:NOPE")
    with pytest.raises(ModelError, match="cannot load the model module"):
        jp.get_model("no_such_package_xyz:MODEL")
