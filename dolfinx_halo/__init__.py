"""dolfinx_halo: F-actin networks in droplets as a compressible, viscoelastic
material that keeps assembling and disassembling (Biophys. J. 2014), with FEniCSx.

The public API, for scripts and notebooks::

    from dolfinx_halo import Case, Parameters, run
    result = run(Case(geometry="sphere", cells=200, steady=True, params=Parameters(alpha=0.1, Gamma=2.5)))
    result.status, result.summary["peak_A"], result.profile["r"], result.profile["A"]

The house, from the top floor down (each layer imports only from those below):

  cli/, scenes.py, demos/   what a user types
  studies/        many runs: sweep, phase, family, stress, bench, merge
  simulation.py   one run of a Case: model, strategy, refinement, files (run, resume)
  case.py, report.py   what defines a run; what it reports (summary, profile, words)
  driver/         strategies (transient, bdf2, pseudo-time, newton, continuation),
                  checks and judge, trackers, refinement, Result
  model/          spaces and state, the time step, functionals, the steady system
  io/             field series, frames, checkpoints, files, run folders, signals, progress
  geometry/       radial (strip, cylinder, sphere), box, gmsh (disk, ball), ellipse
  solvers/        linear (KSP), newton (SNES, PTC), stability (SLEPc)
  forms/ (dolfinx_halo.forms)   the physics as pure UFL
  evaluation.py, convergence.py, parameters.py, units.py, exact.py, compat.py
"""

import os as _os

# One BLAS/OpenMP thread per process unless the user says otherwise: MUMPS and
# numpy call OpenBLAS, whose threads oversubscribe the cores under mpirun
# (demo_merge on 2 ranks of 2 cores: 34 s with one thread, 71-104 s without).
# Set before numpy, PETSc or MUMPS load OpenBLAS (this package is imported first
# by `python -m dolfinx_halo`).
for _name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    _os.environ.setdefault(_name, "1")

from .version import __version__  # noqa: E402, F401

from .case import Case  # noqa: E402  (after the thread settings above)
from .driver import Result  # noqa: E402
from .geometry import GEOMETRIES  # noqa: E402
from .parameters import Parameters  # noqa: E402
from .simulation import resume, run  # noqa: E402

__all__ = ["GEOMETRIES", "Case", "Parameters", "Result", "__version__", "resume", "run"]
