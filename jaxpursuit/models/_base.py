"""The model API: a vector field ``f(x, p)`` with names, defaults, units and a domain."""

from __future__ import annotations

import hashlib
import inspect
import math
import pathlib
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import jax
import jax.numpy as jnp
import numpy as np

from .._compile import require_x64

__all__ = ["Param", "Model", "ModelError"]


class ModelError(ValueError):
    """Bad input to a model: an unknown name, a non-finite value or one out of range."""


@dataclass(frozen=True)
class Param:
    """A model parameter: its default value, unit, meaning and allowed range.

    Arguments:
        default: the value used when none is given.
        unit: the unit as text (``"m"``, ``"rad/s"``, ``"-"`` for nondimensional).
        description: what the parameter means, in a few words.
        lower, upper: the allowed range.
        lower_open, upper_open: whether the bounds themselves are excluded
            (``lower=0, lower_open=True`` means strictly positive).
    """

    default: float
    unit: str = "-"
    description: str = ""
    lower: float = -math.inf
    upper: float = math.inf
    lower_open: bool = False
    upper_open: bool = False

    def range_text(self) -> str:
        lo = "(" if self.lower_open or self.lower == -math.inf else "["
        hi = ")" if self.upper_open or self.upper == math.inf else "]"
        return f"{lo}{self.lower:g}, {self.upper:g}{hi}"

    def admits(self, value: float) -> bool:
        if self.lower_open and not value > self.lower:
            return False
        if not self.lower_open and not value >= self.lower:
            return False
        if self.upper_open and not value < self.upper:
            return False
        if not self.upper_open and not value <= self.upper:
            return False
        return True


def positive(default: float, unit: str, description: str) -> Param:
    """A strictly positive parameter.

    Arguments:
        default: the value used when none is given (> 0).
        unit: the unit as text (``"m"``, ``"-"`` for nondimensional).
        description: what the parameter means, in a few words.

    Returns:
        a :class:`Param` with the open range ``(0, inf)``.
    """
    return Param(default, unit, description, lower=0.0, lower_open=True)


def _sha(text: str) -> str:
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def jaxpr_fingerprint(fn: Callable, *args) -> str:
    """A hash of what ``fn(*args)`` computes: its jaxpr as text (memory addresses removed,
    so it is the same in every process) and the values of the constants it closes over.
    ``"untraceable:<error>"`` when ``fn`` cannot be traced.

    Arguments:
        fn: a JAX function.
        args: example arguments (only their shapes and dtypes matter).

    Returns:
        16 hexadecimal digits (or the ``untraceable:`` text).
    """
    try:
        closed = jax.make_jaxpr(fn)(*args)
    except Exception as e:
        return f"untraceable:{type(e).__name__}"
    h = hashlib.sha256(_ADDRESS.sub("", str(closed.jaxpr)).encode())
    for c in closed.consts:
        a = np.asarray(c)
        h.update(f"{a.dtype.str}{a.shape}".encode())
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()[:16]


_ADDRESS = re.compile(r" at 0x[0-9a-fA-F]+")
_PACKAGE = pathlib.Path(__file__).resolve().parent.parent


def _source_fingerprint(fns) -> str | None:
    """A hash of the contents of the files (outside this package) that define ``fns``;
    ``None`` when all of them are the package's own (its version covers them)."""
    files = set()
    for fn in fns:
        try:
            src = inspect.getsourcefile(inspect.unwrap(fn))
        except TypeError:
            src = None
        if src is None:
            continue
        path = pathlib.Path(src).resolve()
        if path.is_file() and _PACKAGE not in path.parents:
            files.add(path)
    if not files:
        return None
    blobs = sorted(hashlib.sha256(f.read_bytes()).hexdigest() for f in files)
    return _sha("".join(blobs))


def _traced_once(fn: Callable | None) -> Callable | None:
    """``fn`` as a jitted function. A continuation or integration program evaluates and
    differentiates a model's functions at many call sites (predictor, corrector, tests,
    refinement, every stage of a step); as one jitted function each is traced to a jaxpr
    once per argument shape and its call sites share that jaxpr (and its derivatives),
    instead of running the model's Python code again at every site. XLA inlines it, so
    the compiled program is the same; only tracing and lowering get shorter."""
    if fn is None:
        return None
    return jax.jit(fn)


def _field(name, f, f_regular, domain, states, singular) -> Callable:
    """The vector field: ``f`` as given, or (``singular=``) ``f_regular`` with the rates of
    the ``singular`` states divided by ``domain``."""
    if not singular:
        if f is None:
            raise ModelError(f"model {name!r} has no vector field: give f (or f_regular "
                             "with domain and singular=, the states whose rate has the "
                             "factor 1/domain)")
        return f
    unknown = [s for s in singular if s not in states]
    if unknown:
        raise ModelError(f"model {name!r}: singular= names {unknown}, which are not states; "
                         f"its states are: {', '.join(states)}")
    if f is not None or f_regular is None or domain is None:
        raise ModelError(
            f"model {name!r}: singular={tuple(singular)} derives f from f_regular and "
            "domain; give f_regular and domain, and f=None (or drop singular= and give f)")
    divided = np.array([s in singular for s in states])

    def f_derived(x, p):
        # one elementwise division by (1, ..., domain, ..., 1): dividing by 1 is exact
        return jnp.asarray(f_regular(x, p)) / jnp.where(divided, domain(x, p), 1.0)

    return f_derived


def _is_concrete(value) -> bool:
    return not isinstance(value, jax.core.Tracer)


class Model:
    """A vector field ``dx/dt = f(x, p)`` and what is known about it.

    Arguments:
        name: short name used on the command line (``paper3d``).
        f: the vector field, a pure JAX function ``f(x, p) -> dx`` of the state vector ``x``
            (shape ``(n,)``) and the parameter dictionary ``p`` (name -> float64 scalar);
            ``None`` with ``singular=``, where it is derived from ``f_regular``.
        states: the state names, in the order of ``x``.
        params: parameter name -> :class:`Param` (or a plain default value).
        domain: optional ``domain(x, p) -> scalar``, positive where ``f`` is defined
            (``r`` for pure pursuit, whose field is singular at ``r = 0``).
        f_regular: optional desingularized field with the same zero set as ``f`` where
            ``domain > 0`` and smooth across ``domain = 0`` (for pure pursuit: the singular
            component multiplied by ``r``). Used by ``through_singular`` continuation and
            to refine the end point at the singular boundary.
        singular: the states whose rate is singular through one factor ``1 / domain``
            (``("phi",)`` for pure pursuit: ``phi' = cos(phi) / r - 1``). Give
            ``f_regular`` (the field with those rates multiplied by ``domain``, smooth
            across ``domain = 0``) and ``domain``, and no ``f``: the field is derived,
            ``f = f_regular`` with those components divided by ``domain``, so the two
            forms cannot disagree. A model whose regular form is more than such a factor
            (``aero3d``: the turn rate elsewhere in the field takes its value on the zero
            set) gives both ``f`` and ``f_regular``.
        equilibrium: optional closed form ``equilibrium(p) -> x`` of one equilibrium, used
            to start continuation; it may return NaN where none exists.
        guess: a default initial guess for Newton when there is no closed form.
        state_units: the unit of each state.
        time: the independent variable (``"psi"`` for the rotating nondimensional frame,
            ``"t"`` in seconds for the real-time forms).
        description: one line on what the model is.
        derived: optional ``derived(p) -> dict`` of named derived constants (C1, C2, ...).
        levels: level expressions of interest by default (e.g. ``("k=1",)``).
        periodic: state name -> period for angle-like states (``{"phi": 2 pi}``): a branch
            that comes back to its start modulo the period is a closed curve.
        constraints: name -> ``margin(x, p)``, satisfied where the margin is >= 0 (stall:
            ``CLmax - CL``; structure: ``n_max - n``). Continuation reports where a branch
            crosses each (level events named after the constraint); sweeps label grid
            points by the constraint that binds at engagement.
        parameter_sets: named sets of parameter values (``{"textbook": {"CD0": ...}}``),
            applied with :meth:`parameters` ``(set_name=...)``.
        codim2: event kind (``"fold"``, ``"hopf"``) -> the levels
            (:class:`jaxpursuit.Level`) watched along a two-parameter curve of that event,
            in place of the built-in tests, which are those of an equilibrium of a vector
            field (Bogdanov-Takens, zero-Hopf, generalized Hopf). A model whose zeros are
            not such equilibria names its own: a shooting residual's fold is a fold of
            cycles (:func:`jaxpursuit.cycles.shooting_model`).
        check: trace the functions once here (shapes only, no computation), so that one
            of the wrong shape is a :class:`ModelError` at construction. The built-in
            models, whose shapes the tests check, skip it (it costs tens of
            milliseconds a model at import).

    The attributes ``f``, ``f_regular``, ``domain`` and ``constraints`` hold the given
    functions jitted (``jax.jit``): a program that evaluates them at many places traces
    each once; called directly they compile on first use. The fingerprint of
    :meth:`fingerprint` is taken of the functions as given.
    """

    def __init__(
        self,
        name: str,
        f: Callable | None,
        states: tuple[str, ...],
        params: Mapping[str, Param | float],
        *,
        domain: Callable | None = None,
        f_regular: Callable | None = None,
        singular: tuple[str, ...] = (),
        equilibrium: Callable | None = None,
        guess: tuple[float, ...] | None = None,
        state_units: tuple[str, ...] | None = None,
        time: str = "t",
        description: str = "",
        derived: Callable | None = None,
        levels: tuple[str, ...] = (),
        periodic: Mapping[str, float] | None = None,
        constraints: Mapping[str, Callable] | None = None,
        parameter_sets: Mapping[str, Mapping[str, float]] | None = None,
        codim2: Mapping[str, tuple] | None = None,
        check: bool = True,
    ):
        if not states:
            raise ModelError("a model needs at least one state")
        if len(set(states)) != len(states):
            raise ModelError(f"state names must be unique, got {states}")
        self.name = name
        self.singular = tuple(singular)
        f = _field(name, f, f_regular, domain, tuple(states), self.singular)
        # the user's functions, as given (fingerprints hash their jaxprs and constants)
        self._given = {"f": f, "f_regular": f_regular, "domain": domain,
                       **{f"constraint:{c}": fn for c, fn in (constraints or {}).items()}}
        self.f = _traced_once(f)
        self.states = tuple(states)
        self.params = {k: v if isinstance(v, Param) else Param(float(v)) for k, v in params.items()}
        clash = set(self.states) & set(self.params)
        if clash:
            raise ModelError(f"names used both as state and parameter: {sorted(clash)}; "
                             "rename one of them")
        self.domain = _traced_once(domain)
        self.f_regular = _traced_once(f_regular)
        self.equilibrium = equilibrium
        self.guess = tuple(guess) if guess is not None else (1.0,) * len(self.states)
        if len(self.guess) != len(self.states):
            raise ModelError(f"guess has {len(self.guess)} values for {len(self.states)} states "
                             f"{self.states}: give one value per state")
        self.state_units = tuple(state_units) if state_units else ("-",) * len(self.states)
        self.time = time
        self.description = description
        self.derived = derived
        self.levels = tuple(levels)
        self.periodic = dict(periodic or {})
        self.constraints = {c: _traced_once(fn) for c, fn in (constraints or {}).items()}
        self.parameter_sets = {k: dict(v) for k, v in (parameter_sets or {}).items()}
        self.codim2 = {k: tuple(v) for k, v in (codim2 or {}).items()}
        for sname, vals in self.parameter_sets.items():
            for k in vals:
                if k not in self.params:
                    raise ModelError(f"parameter set {sname!r} names unknown parameter {k!r}; "
                                     f"the parameters are: {', '.join(self.params)}")
        for s in self.periodic:
            if s not in self.states:
                raise ModelError(f"periodic state {s!r} is not a state of model {name!r}; "
                                 f"its states are: {', '.join(self.states)}")
        if check:
            self._check_shapes()

    def _check_shapes(self) -> None:
        """Trace the model's functions once (shapes only, no computation) at the guess and
        the default parameters: a field of the wrong shape is a :class:`ModelError` here,
        naming the returned and the expected shape, not an error deep inside a solver."""
        n = self.n
        x = jax.ShapeDtypeStruct((n,), jnp.float64)
        p = {k: jax.ShapeDtypeStruct((), jnp.float64) for k in self.params}
        vec = (n,)
        checks = [("f", self.f, (x, p), vec, f"one derivative per state: {', '.join(self.states)}"),
                  ("f_regular", self.f_regular, (x, p), vec, "the same shape as f"),
                  ("equilibrium", self.equilibrium, (p,), vec, "one value per state"),
                  ("domain", self.domain, (x, p), (), "a scalar, positive where f is defined")]
        checks += [(f"constraint {c!r}", fn, (x, p), (), "a scalar margin, >= 0 where it holds")
                   for c, fn in self.constraints.items()]
        for what, fn, args, want, meaning in checks:
            if fn is None:
                continue
            try:
                got = jax.eval_shape(lambda *a, fn=fn: jnp.asarray(fn(*a)), *args).shape
            except ModelError:
                raise
            except Exception as e:
                first = (str(e).strip().splitlines() or [""])[0].rstrip(".")
                raise ModelError(
                    f"model {self.name!r}: {what} fails on a state of shape {vec} and the "
                    f"parameters ({', '.join(self.params) or 'none'}): "
                    f"{type(e).__name__}: {first}; check that it indexes only x[0] .. "
                    f"x[{n - 1}] and names only these parameters") from None
            if tuple(got) != want:
                raise ModelError(
                    f"model {self.name!r}: {what} returned shape {tuple(got)}, expected "
                    f"{want} ({meaning}); make it return "
                    + ("a scalar" if want == () else f"jnp.stack([...]) of {n} values"))

    def fingerprint(self) -> dict:
        """What the model computes, as short hashes that are the same in every process:
        the jaxpr of each of its functions (``f``, ``f_regular``, ``domain``,
        ``equilibrium``, ``derived``, the constraints; traced once at the guess and the
        default parameters, constants included), its parameters (defaults and ranges), its
        states, guess and levels, and the source files those functions are defined in
        (outside this package). A checkpoint store keeps it, so a resume after the model
        was edited is refused.

        Returns:
            a JSON-serializable dict: ``name``, ``defaults`` (name -> value) and hashes.
        """
        x = jnp.asarray(self.guess, jnp.float64)
        p = {k: jnp.asarray(v.default, jnp.float64) for k, v in self.params.items()}
        g = self._given
        fns = {"f": (g["f"], (x, p)), "f_regular": (g["f_regular"], (x, p)),
               "domain": (g["domain"], (x, p)), "equilibrium": (self.equilibrium, (p,)),
               "derived": (self.derived, (p,)),
               **{c: (g[c], (x, p)) for c in g if c.startswith("constraint:")}}
        out = {"name": self.name, "defaults": self.defaults()}
        for key, (fn, args) in fns.items():
            out[key] = None if fn is None else jaxpr_fingerprint(fn, *args)
        out["params"] = _sha(repr([(k, v.unit, v.lower, v.upper, v.lower_open, v.upper_open)
                                   for k, v in self.params.items()]))
        out["structure"] = _sha(repr((self.states, self.guess, self.levels, self.time,
                                      self.singular,
                                      sorted(self.periodic.items()),
                                      sorted((k, sorted(v.items()))
                                             for k, v in self.parameter_sets.items()))))
        out["source"] = _source_fingerprint([fn for fn, _ in fns.values() if fn is not None])
        return out

    # -- parameters ---------------------------------------------------------------------
    @property
    def n(self) -> int:
        return len(self.states)

    def defaults(self) -> dict[str, float]:
        return {k: v.default for k, v in self.params.items()}

    def check_name(self, name: str, what: str = "parameter") -> None:
        if name not in self.params:
            raise ModelError(
                f"unknown {what} {name!r} for model {self.name!r}; "
                f"its parameters are: {', '.join(self.params)}"
            )

    def check_value(self, name: str, value) -> None:
        """Raise :class:`ModelError` if a concrete value is non-finite or out of range."""
        self.check_name(name)
        if not _is_concrete(value):
            return
        arr = np.asarray(value, dtype=float)
        spec = self.params[name]
        bad = ~np.isfinite(arr)
        if bad.any():
            raise ModelError(
                f"parameter {name!r} of model {self.name!r} must be finite, got {arr[bad].flat[0]}"
                f"; allowed range {spec.range_text()}"
            )
        ok = np.vectorize(spec.admits)(arr) if arr.ndim else spec.admits(float(arr))
        if not np.all(ok):
            badv = arr[~np.asarray(ok)].flat[0] if arr.ndim else float(arr)
            raise ModelError(
                f"parameter {name!r} of model {self.name!r} is {badv:g}; "
                f"allowed range {spec.range_text()} ({spec.unit}: {spec.description})"
            )

    def parameter_set(self, set_name: str) -> dict:
        """The values of the named parameter set ``set_name`` (a copy), or a
        :class:`ModelError` listing the model's sets."""
        if set_name not in self.parameter_sets:
            raise ModelError(f"unknown parameter set {set_name!r} for model {self.name!r}; "
                             f"its sets are: {', '.join(self.parameter_sets) or 'none'}")
        return dict(self.parameter_sets[set_name])

    def parameters(self, overrides: Mapping | None = None, set_name: str | None = None,
                   **kw) -> dict:
        """The full parameter dictionary: defaults, then the named parameter set
        ``set_name`` (see ``parameter_sets``), then ``overrides``, as float64.

        Unknown names, NaN/inf and out-of-range values raise :class:`ModelError` naming
        the parameter and its allowed range. Arrays are allowed (for batches); they are
        checked element by element where they are concrete. Without JAX's 64-bit mode
        :class:`jaxpursuit.Float64Required` says how to switch it on.
        """
        require_x64()
        given = self.parameter_set(set_name) if set_name is not None else {}
        given.update(overrides or {})
        given.update(kw)
        for k, v in given.items():
            self.check_value(k, v)
        out = {}
        for k, spec in self.params.items():
            v = given.get(k, spec.default)
            out[k] = jnp.asarray(v, dtype=jnp.float64)
        return out

    def wrap(self, x) -> jnp.ndarray:
        """States ``x`` (shape ``(..., n)``) with each periodic state brought into
        ``(-P/2, P/2]`` of its period ``P`` (``phi`` into ``(-pi, pi]``); others unchanged."""
        x = jnp.asarray(x)
        if not self.periodic:
            return x
        P = jnp.array([self.periodic.get(s, 0.0) for s in self.states], dtype=x.dtype)
        safe = jnp.where(P > 0, P, 1.0)
        wrapped = x - safe * jnp.ceil(x / safe - 0.5)
        return jnp.where(P > 0, wrapped, x)

    def continue_from(self, x, ref) -> jnp.ndarray:
        """``x`` with each periodic state moved by whole periods to lie within half a
        period of ``ref``: a wrapped end state joined continuously onto a trajectory
        whose last point is ``ref``."""
        x, ref = jnp.asarray(x), jnp.asarray(ref)
        return ref + self.wrap(x - ref) if self.periodic else x

    def state_vector(self, x) -> jnp.ndarray:
        """A state given as a sequence or a name -> value mapping, as a float64 vector
        (a mapping of arrays broadcasts to a batch of shape ``(..., n)``)."""
        if isinstance(x, Mapping):
            unknown = set(x) - set(self.states)
            if unknown:
                raise ModelError(
                    f"unknown state(s) {sorted(unknown)} for model {self.name!r}; "
                    f"its states are: {', '.join(self.states)}"
                )
            missing = [s for s in self.states if s not in x]
            if missing:
                raise ModelError(f"missing state value(s) {missing} for model {self.name!r}: "
                                 f"give a value for every state ({', '.join(self.states)})")
            x = jnp.stack(jnp.broadcast_arrays(*[jnp.asarray(x[s], dtype=jnp.float64)
                                                 for s in self.states]), axis=-1)
        arr = jnp.asarray(x, dtype=jnp.float64)
        if arr.shape[-1:] != (self.n,):
            raise ModelError(
                f"model {self.name!r} has {self.n} states {self.states}, got shape {arr.shape}"
            )
        return arr

    # -- evaluation ---------------------------------------------------------------------
    def rhs(self, x, p) -> jnp.ndarray:
        return jnp.asarray(self.f(x, p))

    def jacobian(self, x, p) -> jnp.ndarray:
        """The Jacobian ``df/dx`` by forward-mode autodiff."""
        return jax.jacfwd(self.f)(x, p)

    def derived_values(self, p) -> dict:
        return dict(self.derived(p)) if self.derived is not None else {}

    def __repr__(self) -> str:
        return f"Model({self.name!r}, states={self.states}, params={tuple(self.params)})"

    def describe(self) -> str:
        """A human-readable listing of states and parameters with defaults and units."""
        lines = [f"{self.name}: {self.description}"]
        lines.append(
            "  states: "
            + ", ".join(f"{s} [{u}]" for s, u in zip(self.states, self.state_units))
            + f"   (time: {self.time})"
        )
        for k, spec in self.params.items():
            lines.append(
                f"  {k:>6} = {spec.default:<12g} [{spec.unit}]  {spec.description}"
                f"  range {spec.range_text()}"
            )
        for sname, vals in self.parameter_sets.items():
            lines.append(f"  set {sname}: " + ", ".join(f"{k}={v:g}" for k, v in vals.items()))
        if self.constraints:
            lines.append("  constraints (margin >= 0): " + ", ".join(self.constraints))
        return "\n".join(lines)
