"""The augmented model whose equilibrium branches are curves of events.

A curve of an event in parameters is an ordinary branch of the augmented system
``[f(x, p); g_1(x, p); ...]`` in the unknowns ``(x, p_free...)``, continued in one more
parameter. Writing it as a :class:`jaxpursuit.Model` lets the one compiled engine
(predictor, Newton, step control, refined events, statuses, lock-step batches) continue
it: nothing about continuation is written twice. Strictly positive parameters are
continued in ``log p`` (``log_a``), so a curve spanning decades is resampled evenly.
"""

from __future__ import annotations

import functools
import math

import jax.numpy as jnp

from ..branch import Level
from ..models import Model, Param
from ._conditions import EventSpec, codim2_tests, condition, field

__all__ = ["augmented_model", "is_log", "coord_name", "LIMIT"]

#: The augmented parameter that selects which of the ``switch`` conditions is imposed.
LIMIT = "limit_index"


def is_log(spec: Param) -> bool:
    """Continue this parameter in ``log p``: strictly positive with no finite upper bound."""
    return spec.lower == 0.0 and spec.lower_open and spec.upper == math.inf


def coord_name(name: str, log: bool) -> str:
    return f"log_{name}" if log else name


@functools.lru_cache(maxsize=128)
def augmented_model(model: Model, spec: EventSpec, frees: tuple, cont: str, logs: frozenset,
                    extra: tuple = (), switch: tuple = ()) -> tuple[Model, tuple]:
    """The augmented model and its codimension-two levels.

    Arguments:
        model: the model.
        spec: the event (its defining condition is the first extra equation).
        frees: parameters that become unknowns (one per extra equation).
        cont: the continuation parameter of the curve.
        logs: names (among ``frees`` and ``cont``) continued in ``log``.
        extra: further conditions (:class:`Level`), e.g. a constraint that binds.
        switch: alternative conditions (:class:`Level`), one of which is imposed: the one
            whose index is the value of the augmented parameter :data:`LIMIT`. The limits
            of a reachable set (the throttle held, each constraint) are one program this
            way, whichever binds. Each is also a level of the curve (where it starts to
            bind), constant while it is the one imposed.

    Returns:
        ``(augmented model, levels)``: levels are the codimension-two test functions of
        the event and the other declared constraints, as :class:`Level` on the augmented
        states.
    """
    n_cond = 1 + len(extra) + (1 if switch else 0)
    if len(frees) != n_cond:
        raise ValueError(f"{len(frees)} free parameters for {n_cond} conditions: give one "
                         "free parameter per condition (the event's, each of extra, the switch)")
    n = model.n
    F = field(model, spec)
    cname = coord_name(cont, cont in logs)

    def unpack(y, q):
        qq = dict(q)
        if cont in logs:
            qq[cont] = jnp.exp(qq.pop(cname))
        for j, name in enumerate(frees):
            v = y[n + j]
            qq[name] = jnp.exp(v) if name in logs else v
        return y[:n], qq

    def f_aug(y, q):
        x, qq = unpack(y, q)
        eqs = [jnp.asarray(F(x, qq), jnp.float64),
               jnp.asarray(condition(model, spec, x, qq), jnp.float64)[None]]
        eqs += [jnp.asarray(lev.fn(x, qq), jnp.float64)[None] for lev in extra]
        if switch:
            pick = [qq[LIMIT] == i for i in range(len(switch))]
            vals = [jnp.asarray(lev.fn(x, qq), jnp.float64) for lev in switch]
            eqs.append(jnp.select(pick, vals, jnp.nan)[None])
        return jnp.concatenate(eqs)

    domain = _domain(model, spec, frees, logs, unpack)
    params = _params(model, frees, cont, logs, switch)
    states = model.states + tuple(coord_name(k, k in logs) for k in frees)
    units = model.state_units + tuple(("log " if k in logs else "") + model.params[k].unit
                                      for k in frees)
    periodic = dict(model.periodic)
    aug = Model(
        f"{model.name}[{spec.label} in {','.join(frees)};{cont}]", f_aug, states, params,
        domain=domain,
        guess=tuple(model.guess) + (1.0,) * len(frees), state_units=units, time=model.time,
        description=f"curve of the {spec.label} of {model.name}", periodic=periodic,
    )

    def on_aug(fn):
        return lambda y, q: fn(*unpack(y, q))

    def on_aug_jac(jac_fn):  # the field's F_x is the curve Jacobian's leading n x n block
        return None if jac_fn is None else (lambda y, q, J: jac_fn(*unpack(y, q), J[:n, :n]))

    levels = [Level(name, on_aug(fn), touch=False, jac_fn=on_aug_jac(jfn))
              for name, fn, jfn in codim2_tests(model, spec)]
    # the other declared limits: where one starts to bind along the curve
    taken = {lev.expr for lev in extra} | {lev.expr for lev in switch}
    levels += [Level(c, on_aug(fn)) for c, fn in model.constraints.items() if c not in taken]

    def masked(i, fn):  # a switch condition as a level: constant where it is imposed
        return lambda x, q: jnp.where(q[LIMIT] == i, 1.0, fn(x, q))

    levels += [Level(lev.expr, on_aug(masked(i, lev.fn)), lev.touch)
               for i, lev in enumerate(switch)]
    return aug, tuple(levels)


def _domain(model: Model, spec: EventSpec, frees: tuple, logs: frozenset, unpack):
    """The augmented model's domain: the free parameters' bounds and, unless the event is
    located on the regular field, the model's own domain (``None`` where neither)."""
    n = model.n
    margins = []
    for name in frees:
        ps = model.params[name]
        lg = name in logs
        j = n + frees.index(name)
        if not lg and ps.lower > -math.inf:
            margins.append(lambda y, j=j, lo=ps.lower: y[j] - lo)
        if ps.upper < math.inf:
            margins.append(lambda y, j=j, hi=ps.upper, lg=lg:
                           hi - (jnp.exp(y[j]) if lg else y[j]))
    dom_model = None if spec.regular else model.domain
    if not margins and dom_model is None:
        return None

    def domain(y, q):
        vals = [m(y) for m in margins]
        if dom_model is not None:
            x, qq = unpack(y, q)
            vals.append(dom_model(x, qq))
        out = vals[0]
        for v in vals[1:]:
            out = jnp.minimum(out, v)
        return out

    return domain


def _params(model: Model, frees: tuple, cont: str, logs: frozenset, switch: tuple) -> dict:
    """The augmented model's parameters: the model's less the free ones, the continued
    one as its log where it is continued in log, and :data:`LIMIT` with a switch."""
    cname = coord_name(cont, cont in logs)
    params = {}
    for k, ps in model.params.items():
        if k in frees:
            continue
        if k == cont and cont in logs:
            params[cname] = Param(math.log(ps.default), "log " + ps.unit, f"log of {k}")
        else:
            params[k] = ps
    if switch:
        params[LIMIT] = Param(0.0, "-", "the index of the imposed limit", 0.0,
                              float(len(switch) - 1))
    return params
