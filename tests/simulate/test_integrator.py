"""The lane-refilling integrator against diffrax's own diffeqsolve, and its invariances."""

from __future__ import annotations

import diffrax
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxpursuit import simulate as sim
from jaxpursuit.models import ModelError, get_model

STARTS = np.array([[0.3, 0.0], [1.7, 2.0], [0.9, -1.0], [1.2, 0.4], [0.6, 2.9], [1.9, -2.5]])


def test_same_steps_and_states_as_diffeqsolve():
    # a second implementation of the same method: diffrax's diffeqsolve with its default
    # PIDController, started with the same first step (Hairer's rule here; diffrax's own
    # starting rule differs), takes the same steps and ends at the same states
    m = get_model("paper2d")
    kw = dict(params={"k": 0.5}, t1=30.0, rtol=1e-9, atol=1e-11, workers=1)
    e = sim.ensemble(m, STARTS, lanes=4, **kw)
    first = sim.ensemble(m, STARTS, lanes=4, max_steps=1, **kw)
    assert e.status_names == ["finished"] * len(STARTS)
    assert np.all(np.asarray(first.num_accepted) == 1)

    @jax.jit
    def ref(x0, dt0):
        sol = diffrax.diffeqsolve(
            diffrax.ODETerm(lambda t, y, a: m.f(y, {"k": jnp.float64(0.5)})), diffrax.Tsit5(),
            0.0, 30.0, dt0, x0, stepsize_controller=diffrax.PIDController(rtol=1e-9,
                                                                            atol=1e-11),
            max_steps=100000)
        return sol.ys[-1], sol.stats["num_steps"], sol.stats["num_rejected_steps"]

    for i, x0 in enumerate(STARTS):
        y, n, nr = ref(jnp.asarray(x0), first.t_final[i])
        assert int(e.num_steps[i]) == int(n)
        assert int(e.num_rejected[i]) == int(nr)
        # (the ensemble's final phi is wrapped into (-pi, pi]; diffeqsolve's is not)
        np.testing.assert_allclose(np.asarray(e.x_final[i]), np.asarray(m.wrap(y)), rtol=0,
                                   atol=1e-13)


@pytest.mark.slow
def test_results_do_not_depend_on_lanes_or_refill_order():
    # 40 lanes: 20 distinct starts, each twice, so that many end in the same iteration and
    # some wait a turn to be retired (more than 8 per iteration)
    x0 = np.concatenate([STARTS, STARTS, STARTS[::-1], STARTS[:2]] * 2)
    kw = dict(params={"k": 0.8}, t1=12.0, save_ts=np.linspace(0, 12, 25), r_capture=1e-6,
              workers=1)
    one = sim.ensemble("paper2d", x0, lanes=1, **kw)
    many = sim.ensemble("paper2d", x0, lanes=40, **kw)
    some = sim.ensemble("paper2d", x0, lanes=7, **kw)
    # the same arithmetic per trajectory; only the vector width differs, which moves
    # sin/cos and fused multiply-adds by an ulp at most
    for e in (many, some):
        for name in ("status", "num_steps", "num_rejected"):
            np.testing.assert_array_equal(np.asarray(getattr(e, name)),
                                          np.asarray(getattr(one, name)), err_msg=name)
        for name in ("t_final", "x_final", "ys"):
            np.testing.assert_allclose(np.asarray(getattr(e, name)),
                                       np.asarray(getattr(one, name)), rtol=0, atol=1e-13,
                                       err_msg=name)
    # lanes are refilled: with 7 lanes for 40 trajectories almost no lane-step is idle
    assert some.lane_efficiency() > 0.8
    assert one.lane_efficiency() > 0.95  # idle only for the rest of 4 steps per trajectory


def test_backward_in_time_returns_to_the_start():
    fwd = sim.ensemble("paper2d", STARTS[:3], params={"k": 0.4}, t1=3.0, rtol=1e-11,
                       atol=1e-13, workers=1)
    back = sim.ensemble("paper2d", np.asarray(fwd.x_final), params={"k": 0.4}, t0=3.0, t1=0.0,
                        save_ts=[3.0, 1.5, 0.0], rtol=1e-11, atol=1e-13, workers=1)
    assert back.status_names == ["finished"] * 3
    np.testing.assert_allclose(np.asarray(back.x_final), STARTS[:3], atol=1e-8)
    np.testing.assert_allclose(np.asarray(back.ys[:, 0]), np.asarray(fwd.x_final), atol=0)
    np.testing.assert_allclose(np.asarray(back.t_final), 0.0)


def test_event_time_is_the_crossing_of_the_interpolant():
    # 2-D at k > 1 from the pond centre: capture time psi_c(2) = 0.580795421
    # (docs/reference-values.md);
    # a level crossing r = 0.5 downwards on the way, located to root_tol
    e = sim.ensemble("paper2d", [[1.0, 0.0]], params={"k": 2.0}, t1=5.0, r_capture=1e-12,
                     rtol=1e-12, atol=1e-14, solver="dopri8", workers=1)
    assert e.status_names == ["captured"]
    assert float(e.event_t[0]) == pytest.approx(0.580795421, abs=2e-9)
    half = sim.ensemble("paper2d", [[1.0, 0.0]], params={"k": 2.0}, t1=5.0,
                        conditions=[sim.condition("paper2d", "r=0.5", direction=False)],
                        rtol=1e-12, atol=1e-14, workers=1)
    assert half.status_names == ["event"]
    assert float(half.event_x[0, 0]) == pytest.approx(0.5, abs=1e-12)


def test_unsupported_solver_is_refused_with_a_clear_error():
    # implicit solvers other than the Kvaerno (ESDIRK) family have no place in the loop
    with pytest.raises(ModelError, match="neither an explicit Runge-Kutta solver nor a Kvaerno"):
        sim.ensemble("paper2d", STARTS[:1], t1=1.0, solver=diffrax.ImplicitEuler())
    with pytest.raises(ModelError, match="lanes must be >= 1"):
        sim.ensemble("paper2d", STARTS[:1], t1=1.0, lanes=0)
