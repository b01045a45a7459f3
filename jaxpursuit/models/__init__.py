"""Vector fields ``f(x, p)`` and their metadata; the registry of built-in models."""

from __future__ import annotations

from ._base import Model, ModelError, Param, positive
from .paper import TABLE1, constants, paper2d, paper2d_rt, paper3d, paper3d_rt

__all__ = [
    "Model",
    "ModelError",
    "Param",
    "positive",
    "TABLE1",
    "constants",
    "paper2d",
    "paper3d",
    "paper2d_rt",
    "paper3d_rt",
    "MODELS",
    "get_model",
    "register",
]

MODELS: dict[str, Model] = {m.name: m for m in (paper2d, paper3d, paper2d_rt, paper3d_rt)}


def register(model: Model) -> Model:
    """Add a user model to the registry so the command line and sweeps find it by name.

    Arguments:
        model: a :class:`Model`; it is stored under ``model.name`` (replacing a model of
            that name already registered).

    Returns:
        ``model`` itself (so ``register`` can wrap the definition: ``m = register(Model(...))``).
    """
    MODELS[model.name] = model
    return model


def get_model(name: str | Model) -> Model:
    """The model called ``name`` (or ``name`` itself if it is already a :class:`Model`).

    Arguments:
        name: a registered model name (``"paper3d"``, see :data:`MODELS` or
            ``jaxpursuit models``), ``"FILE.py:NAME"`` or ``"package.module:NAME"`` for a
            :class:`Model` object in the user's code (loaded and registered), or a
            :class:`Model`.

    Returns:
        the :class:`Model`. Raises :class:`ModelError` for an unknown name or a file or
        module without that Model object.
    """
    if isinstance(name, Model):
        return name
    if name not in MODELS and ":" in str(name):
        return _load_model(str(name))
    try:
        return MODELS[name]
    except KeyError:
        raise ModelError(f"unknown model {name!r}; available: {', '.join(MODELS)}, or "
                         "FILE.py:NAME / package.module:NAME for a model of your own") from None


def _load_model(spec: str) -> Model:
    """``FILE.py:NAME`` or ``package.module:NAME``: a user's :class:`Model` object, loaded
    and registered (so the command line runs models that live in the user's files)."""
    import importlib
    import importlib.util
    import pathlib

    where, _, attr = spec.rpartition(":")
    try:
        if where.endswith(".py"):
            path = pathlib.Path(where)
            if not path.exists():
                raise ModelError(f"model file {where!r} does not exist (give FILE.py:NAME)")
            mspec = importlib.util.spec_from_file_location(f"_jaxpursuit_user_{path.stem}", path)
            mod = importlib.util.module_from_spec(mspec)
            mspec.loader.exec_module(mod)
        else:
            mod = importlib.import_module(where)
    except ModelError:
        raise
    except Exception as e:
        raise ModelError(f"cannot load the model module {where!r}: {e} (give FILE.py:NAME "
                         "with an existing file, or an importable package.module:NAME)"
                         ) from None
    obj = getattr(mod, attr, None)
    if not isinstance(obj, Model):
        found = ", ".join(k for k, v in vars(mod).items() if isinstance(v, Model)) or "none"
        raise ModelError(f"{spec!r}: {where} has no Model object named {attr!r} "
                         f"(Model objects there: {found})")
    MODELS.setdefault(obj.name, obj)
    MODELS[spec] = obj
    return obj

from . import aero, guidance, heading  # noqa: E402,F401  (registers aero3d, turnlimited, deviated, pronav)
