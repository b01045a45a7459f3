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
    """Add a user model to the registry so the command line and sweeps find it by name."""
    MODELS[model.name] = model
    return model


def get_model(name: str | Model) -> Model:
    """The model called ``name`` (or ``name`` itself if it is already a :class:`Model`)."""
    if isinstance(name, Model):
        return name
    try:
        return MODELS[name]
    except KeyError:
        raise ModelError(f"unknown model {name!r}; available: {', '.join(MODELS)}") from None

from . import aero, guidance, heading  # noqa: E402,F401  (registers aero3d, turnlimited, deviated, pronav)
