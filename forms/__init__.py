"""The model's physics as pure UFL (installed as ``dolfinx_halo.forms``).

Where a term of the model lives:

* force balance, viscous / elastic / myosin stress: :mod:`.force_balance`
* density and strain transport, SUPG, relaxation law: :mod:`.transport`
* how div V answers a change of stress (the implicit stress-compression
  feedback of the transport steps): :func:`.force_balance.compression_response`
* grad, div and the volume element of each geometry: :mod:`.operators`

Nothing here knows about meshes beyond UFL, solvers, files or the command line.
"""

from .force_balance import (compression_response, effective_viscous_stress, elastic_stress, force_balance,
                            isotropic_stress, myosin_stress, viscous_stress)
from .operators import SPHERE_AREA, Axisymmetric, Cartesian, Radial
from .transport import (advection_reaction, boundary_influx, boundary_outflux, integral, rate_l1,
                        strain_relaxation, supg_tau)

__all__ = ["Axisymmetric", "Cartesian", "Radial", "SPHERE_AREA", "advection_reaction", "boundary_influx", "boundary_outflux",
           "compression_response",
           "effective_viscous_stress", "elastic_stress", "force_balance", "integral",
           "isotropic_stress", "myosin_stress", "rate_l1", "strain_relaxation", "supg_tau",
           "viscous_stress"]
