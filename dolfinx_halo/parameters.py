"""The model's nondimensional parameters, and their fem.Constant counterparts."""

import dataclasses
import math
import numbers
from dataclasses import dataclass
from typing import Any

from dolfinx import fem
from petsc4py import PETSc

RELAXATION_LAWS = ("linear", "quadratic")
NUMBERS = ("alpha", "Gamma", "V0", "M", "B", "nu", "eta", "eta_prime", "e_b")
#: nondimensional parameters beyond this are outside the model's range (the rates of the
#: problem then differ by more than 1e6 and a step falls below the rounding of T)
MAX_MAGNITUDE = 1e6


@dataclass(frozen=True)
class Parameters:
    """Nondimensional parameters (lengths / droplet radius, times * lambda);
    frozen (vary them with dataclasses.replace).

    alpha   elastic / viscous stress, g / (eta lambda)
    Gamma   disassembly / strain relaxation rate, gamma / lambda
    V0      polymerisation speed at the boundary, v0 / (lambda r0)
    M       myosin contractility, m a0 / (eta lambda)
    B       bulk assembly, beta / (a0 lambda)
    nu      elastic modulus exponent, G ~ A^nu
    eta, eta_prime   shear and second viscosity over eta_bar = 2 eta + eta'
                     (the paper's 2D choice eta' = -eta gives 1 and -1)
    e_b     strain of newly assembled network at the boundary
    relaxation  strain relaxation law: 'linear' (1 - e) or 'quadratic' (1 - e)|1 - e|
    """

    alpha: float = 0.1
    Gamma: float = 2.5
    V0: float = 1.0
    M: float = 0.0
    B: float = 0.0
    nu: float = 1.0
    eta: float = 1.0
    eta_prime: float = -1.0
    e_b: float = 1.0
    relaxation: str = "linear"

    def __post_init__(self):
        self.validate()  # validated once, at construction (replace() constructs anew)

    def validate(self) -> "Parameters":
        """Raise ValueError for values the model is not defined for (each
        number finite and within MAX_MAGNITUDE, signs, a well-posed force balance)."""
        for name in NUMBERS:
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, numbers.Real):
                raise ValueError(f"{name} must be a number, got {value!r}")
            if not math.isfinite(value) or abs(float(value)) > MAX_MAGNITUDE:
                raise ValueError(f"{name} must be finite and at most {MAX_MAGNITUDE:g} in size, got {value}")
        if self.relaxation not in RELAXATION_LAWS:
            raise ValueError(f"relaxation must be one of {RELAXATION_LAWS}, not {self.relaxation!r}")
        for name in ("alpha", "Gamma", "B", "nu", "e_b"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")
        if self.V0 <= 0:
            raise ValueError(f"V0 must be > 0 (assembly drives the flow inward), got {self.V0}")
        if self.eta <= 0 or 2 * self.eta + self.eta_prime <= 0:
            raise ValueError("need eta > 0 and 2 eta + eta' > 0 for a well-posed force balance")
        return self

    def as_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


class Constants:
    """One fem.Constant per parameter: changing a value never recompiles a form."""

    names = NUMBERS

    def __init__(self, mesh, params):
        for name in self.names:
            setattr(self, name, fem.Constant(mesh, PETSc.ScalarType(0.0)))
        self.q = fem.Constant(mesh, PETSc.ScalarType(0.0))  # 0 linear, 1 quadratic law
        # the flow's exponent at a graded mesh's inner end, V ~ r^a: 1 (stagnation) or
        # 1 - d/2 (myosin); set by the steady solve from the centre's regime (dolfinx_halo.centre)
        self.inner_exponent = fem.Constant(mesh, PETSc.ScalarType(1.0))
        self.update(params)

    def update(self, params) -> None:
        for name in self.names:
            getattr(self, name).value = getattr(params, name)
        self.q.value = 1.0 if params.relaxation == "quadratic" else 0.0


#: the parameters continuation moves (geometrically where positive at both ends)
CONTINUED = ("alpha", "Gamma", "V0", "M", "B", "nu", "e_b")


def distance(p, q) -> float:
    """How far apart two parameter sets are (log scale, 1e-3 as the zero): a sweep
    continues from its nearest converged neighbours."""
    return sum(abs(math.log((getattr(p, n) + 1e-3) / (getattr(q, n) + 1e-3))) for n in CONTINUED)
