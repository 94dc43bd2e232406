"""dolfinx_halo: F-actin networks in droplets as a compressible, viscoelastic
material that keeps assembling and disassembling (Biophys. J. 2014), with FEniCSx.

The public API, for scripts and notebooks::

    from dolfinx_halo import Case, Parameters, run
    result = run(Case(geometry="sphere", cells=200, steady=True, params=Parameters(alpha=0.1, Gamma=2.5)))
    result.status, result.summary["peak_A"], result.profile["r"], result.profile["A"]
    open_run("results/halo")        # a run folder read back into a Result
    sweep(case, Gamma=[2, 2.5, 3])  # the studies: sweep, phase, boundaries, merge, stress, bench
    fit(["droplet.csv"], "sphere", ["Gamma", "V0", "alpha"])   # parameters from measured profiles

Case and Parameters are frozen (vary them with dataclasses.replace).

The map of the code, top floor first, is README.md's 'Where things are'; the
layers it follows are tests/test_architecture.py's LAYERS (each imports only
from those below), and a test holds the map to them.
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

#: the functions of dolfinx_halo.api, imported when first used (the studies load more than a run needs)
STUDIES = ("open_run", "sweep", "phase", "boundaries", "merge", "stress", "bench", "fit", "fit_coverage")

__all__ = ["GEOMETRIES", "Case", "Parameters", "Result", "__version__", "resume", "run", *STUDIES]


def __getattr__(name):
    if name in STUDIES:
        from . import api

        return getattr(api, name)
    raise AttributeError(f"module 'dolfinx_halo' has no attribute {name!r}")
