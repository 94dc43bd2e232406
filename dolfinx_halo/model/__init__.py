"""The discrete model: :class:`Model` (spaces, unknowns, boundary data, state),
its time step, functionals and coupled steady system."""

from .model import Model

__all__ = ["Model"]
