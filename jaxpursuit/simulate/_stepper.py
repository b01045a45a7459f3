"""One step of a Runge-Kutta solver as straight-line array code: diffrax's Butcher
tableaus (explicit, and the ESDIRK Kvaerno tableaus with simplified Newton stages) as static
data, with the embedded error estimate and the solver's dense interpolant."""

from __future__ import annotations

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..models import ModelError

__all__ = ["Stepper", "stepper"]

#: Simplified Newton iterations of an implicit stage (at most), and the convergence test: an
#: update below this fraction of the step's error tolerance (RMS, ``atol + rtol |z|``).
_NEWTON_ITERS = 10
_NEWTON_TOL = 1e-3


def _rms(x):
    """RMS norm over the state components (axis 0 of a lanes-last array)."""
    return jnp.sqrt(jnp.mean(x * x, axis=0))


class Stepper(eqx.Module):
    """A diffrax Runge-Kutta solver as static data for the unrolled step: an explicit one
    (``gamma`` None), or an ESDIRK one (explicit first stage, then implicit stages with one
    diagonal coefficient ``gamma``: the Kvaerno solvers, for stiff problems)."""

    solver: diffrax.AbstractSolver = eqx.field(static=True)
    a: tuple = eqx.field(static=True)
    b: tuple = eqx.field(static=True)
    e: tuple = eqx.field(static=True)
    c: tuple = eqx.field(static=True)
    fsal: bool = eqx.field(static=True)
    order: int = eqx.field(static=True)
    gamma: float | None = eqx.field(static=True, default=None)

    @property
    def stages(self) -> int:
        return len(self.b)

    @property
    def implicit(self) -> bool:
        return self.gamma is not None

    def step(self, F, t, y, h, f0, rtol, atol):
        """One step of size ``h`` (per slot) from ``(t, y)`` with first-stage field ``f0``.

        ``F(t, y)`` is the field of all slots (shapes ``(L,)``, ``(n, L)``: lanes last, so
        that a state component is one contiguous row). Returns ``(y1, y_error, k, f_last)``:
        ``k`` the stage increments ``(s, n, L)`` of the dense interpolant, ``f_last`` the
        field at the last stage (FSAL: at ``(t + h, y1)``). ``rtol``, ``atol`` set the
        convergence test of an implicit stage; a slot whose stage equations do not converge
        gets an infinite error, so its step is rejected and shrunk.
        """
        hc = h[None, :]
        ks = [hc * f0]
        fi = f0
        fail = jnp.zeros(h.shape, bool)
        if self.implicit:
            Minv = self._newton_matrix(F, t, y, h)
        for i, row in enumerate(self.a):
            z = y
            for j, aij in enumerate(row):
                if aij != 0.0:
                    z = z + aij * ks[j]
            ti = t + self.c[i] * h
            if self.implicit:
                ki, bad = self._stage(F, ti, z, hc, ks[-1], Minv, rtol, atol)
                ks.append(ki)
                fail = fail | bad
            else:
                fi = F(ti, z)
                ks.append(hc * fi)
        y1, err = y, 0.0
        for j in range(self.stages):
            if self.b[j] != 0.0:
                y1 = y1 + self.b[j] * ks[j]
            if self.e[j] != 0.0:
                err = err + self.e[j] * ks[j]
        err = err * jnp.ones_like(y)
        if self.implicit:
            # the last stage is y1 (stiffly accurate): its field, exactly, for FSAL
            fi = F(t + h, y1)
            err = jnp.where(fail[None, :], jnp.inf, err)
        return y1, err, jnp.stack(ks), fi

    def _newton_matrix(self, F, t, y, h):
        """``(I - gamma h J)^-1`` per slot, ``(n, n, L)``, with ``J`` the Jacobian of the
        field at the step's start (``n`` forward derivatives of the batched field): the
        simplified Newton iteration of every implicit stage of the step uses it."""
        n = y.shape[0]
        eye = jnp.eye(n, dtype=y.dtype)
        cols = [jax.jvp(lambda yy: F(t, yy), (y,), (jnp.broadcast_to(eye[:, j:j + 1], y.shape),))[1]
                for j in range(n)]
        J = jnp.stack(cols, axis=1)  # J[i, j, l] = dF_i / dy_j in slot l
        M = eye[:, :, None] - (self.gamma * h)[None, None, :] * J
        return jnp.moveaxis(jnp.linalg.inv(jnp.moveaxis(M, 2, 0)), 0, 2)

    def _stage(self, F, ti, base, hc, guess, Minv, rtol, atol):
        """Solve ``k = h F(ti, base + gamma k)`` for the stage increment ``k`` by simplified
        Newton from ``guess``, each slot until its update is below 1e-3 of the step's error
        tolerance (at most :data:`_NEWTON_ITERS` iterations). Returns ``(k, failed)``:
        ``failed`` where the iteration diverged or did not converge in time."""
        g = self.gamma

        def cond(c):
            return (c[1] < _NEWTON_ITERS) & jnp.any(~c[2])

        def body(c):
            k, it, done, prev, bad = c
            z = base + g * k
            dk = jnp.einsum("ijl,jl->il", Minv, k - hc * F(ti, z))
            size = _rms(dk / (atol + rtol * jnp.abs(z)))
            run = ~done
            k = jnp.where(run[None, :], k - dk, k)
            diverged = run & ((it > 0) & (size >= prev) | ~jnp.isfinite(size))
            conv = run & (size <= _NEWTON_TOL)
            return (k, it + 1, done | conv | diverged, jnp.where(run, size, prev),
                    bad | diverged)

        L = hc.shape[-1]
        c0 = (guess, jnp.int32(0), jnp.zeros((L,), bool), jnp.full((L,), jnp.inf, hc.dtype),
              jnp.zeros((L,), bool))
        k, _, done, _, bad = jax.lax.while_loop(cond, body, c0)
        return k, bad | ~done

    def interpolate(self, t0, t1, y0, y1, k, t):
        """The solver's dense output on one step ``[t0, t1]`` at ``t`` (one lane)."""
        interp = self.solver.interpolation_cls(t0=t0, t1=t1, y0=y0, y1=y1, k=k)
        return interp.evaluate(t)

    def interpolate_lanes(self, t0, t1, y0, y1, k, t):
        """:meth:`interpolate` for all lanes: ``y0, y1`` ``(n, L)``, ``k`` ``(s, n, L)``."""
        return jax.vmap(self.interpolate, in_axes=(0, 0, 1, 1, 2, 0), out_axes=1)(
            t0, t1, y0, y1, k, t)

    @property
    def saves_per_step(self) -> int:
        """The most save points one step may hold: a step is clipped to end at the next
        ``saves_per_step``-th save point, so saving costs that many interpolant evaluations
        per step, with no inner loop (high-order solvers take longer steps: 4, else 2)."""
        return 4 if self.order >= 7 else 2


def stepper(solver: diffrax.AbstractSolver) -> Stepper:
    """The :class:`Stepper` of a diffrax solver with an embedded error estimate: an explicit
    Runge-Kutta solver (Tsit5, Dopri5, Dopri8, Bosh3, Heun, Ralston, ...) or an ESDIRK one
    with one diagonal coefficient (Kvaerno3, Kvaerno4, Kvaerno5, for stiff problems)."""
    tab = getattr(solver, "tableau", None)
    name = type(solver).__name__
    gamma = None
    if isinstance(solver, diffrax.AbstractESDIRK) and tab is not None:
        diag = np.asarray(tab.a_diagonal, float)
        if not (diag[0] == 0 and np.all(diag[1:] == diag[1]) and diag[1] > 0
                and np.allclose(tab.b_sol, np.append(tab.a_lower[-1], diag[-1]))):
            raise ModelError(f"solver {name} is an ESDIRK solver without one diagonal "
                             "coefficient or not stiffly accurate; use kvaerno3/4/5")
        gamma = float(diag[1])
    elif not isinstance(solver, diffrax.AbstractERK) or tab is None or tab.implicit:
        raise ModelError(
            f"solver {name} is neither an explicit Runge-Kutta solver nor a Kvaerno (ESDIRK) "
            "solver; ensembles run tsit5, dopri5, dopri8, bosh3, kvaerno3/4/5 (stiff), or an "
            "instance such as diffrax.Heun()"
        )
    if not np.any(np.asarray(tab.b_error) != 0):
        raise ModelError(f"solver {name} has no embedded error estimate, so it "
                         "cannot adapt its step; use tsit5, dopri5, dopri8 or bosh3")
    c = tuple(float(v) for v in tab.c)
    return Stepper(
        solver=solver,
        a=tuple(tuple(float(v) for v in row) for row in tab.a_lower),
        b=tuple(float(v) for v in tab.b_sol),
        e=tuple(float(v) for v in tab.b_error),
        c=c,
        fsal=bool(tab.fsal),
        order=int(solver.order(None)),
        gamma=gamma,
    )
