"""Physical (SI) parameters and the nondimensional ones of the model.

Scales: length r0 (droplet radius), time 1/lambda (strain relaxation time),
density a0 (boundary density), stress eta lambda (eta the effective viscosity
2 eta + eta'). Then (Table 1 of the paper, with G(a) = g a / a0, g in Pa):

    alpha = g / (eta lambda)        Gamma = gamma / lambda
    V0    = v0 / (lambda r0)        M     = m a0 / (eta lambda)
    B     = beta / (a0 lambda)

(The supplement's Eq. 24 writes alpha = g / (eta lambda a0), which only has
units when g is a modulus per density; with Eq. 4 of the main text, g is a
modulus and alpha = g / (eta lambda) is dimensionless.)
"""

from dataclasses import dataclass

from .parameters import Parameters


@dataclass
class PhysicalParameters:
    """SI values: rates in 1/s, eta in Pa s, g in Pa, m in Pa per density unit,
    beta in density units per s, a0 in density units (e.g. uM), r0 in m, v0 in m/s."""

    lam: float  # strain relaxation rate lambda
    gamma: float  # disassembly rate
    eta: float  # effective viscosity
    g: float  # elastic modulus at density a0
    m: float = 0.0  # myosin stress per density
    beta: float = 0.0  # bulk assembly rate
    a0: float = 1.0  # boundary density
    r0: float = 25e-6  # droplet radius
    v0: float = 250e-9  # polymerisation speed

    def scales(self) -> dict[str, float]:
        """Units of the scaled variables in SI."""
        return {"length_m": self.r0, "time_s": 1.0 / self.lam, "velocity_m_per_s": self.lam * self.r0,
                "stress_Pa": self.eta * self.lam, "density": self.a0}

    def nondimensional(self, **model_options) -> Parameters:
        """The model's Parameters (nu, eta split, e_b, relaxation from model_options)."""
        return Parameters(alpha=self.g / (self.eta * self.lam), Gamma=self.gamma / self.lam,
                          V0=self.v0 / (self.lam * self.r0), M=self.m * self.a0 / (self.eta * self.lam),
                          B=self.beta / (self.a0 * self.lam), **model_options)

    @classmethod
    def from_nondimensional(cls, p, lam, eta, a0=1.0, r0=25e-6) -> "PhysicalParameters":
        """Physical values of nondimensional ``p`` for the given scales."""
        return cls(lam=lam, gamma=p.Gamma * lam, eta=eta, g=p.alpha * eta * lam, m=p.M * eta * lam / a0,
                   beta=p.B * a0 * lam, a0=a0, r0=r0, v0=p.V0 * lam * r0)


#: the paper's Discussion: lambda ~ 0.1/s, gamma ~ 1/s, eta ~ 1e3 Pa s, G ~ 10 Pa at
#: the boundary, R0 = 25 um, v0 = 250 nm/s
DISCUSSION = PhysicalParameters(lam=0.1, gamma=1.0, eta=1e3, g=10.0, r0=25e-6, v0=250e-9)


def V0_at_radius(V0, radius, reference) -> float:
    """V0 = v0 / (lambda r0) of a droplet of ``radius`` that shares v0 / lambda with
    a droplet of radius ``reference`` whose V0 is ``V0`` (same units for both radii)."""
    return V0 * reference / radius
