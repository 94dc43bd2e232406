"""dolfinx_halo: F-actin networks in droplets as a compressible, viscoelastic
material that keeps assembling and disassembling (Biophys. J. 2014), with FEniCSx.

Where things live:
  forms/ (dolfinx_halo.forms)  the physics as UFL: force balance, transport,
                 the coupled steady equations
  model.py       spaces, unknowns, boundary data, one time step, the steady system
  meshes.py      geometries and what differs between them
  driver.py      run(model, strategy) -> Result: transient, pseudo-time, newton
  solvers/       linear (KSP), newton (SNES + PTC), stability (SLEPc / dense)
  steady.py      the newton strategy: globalisation, fallbacks, stability
  timestepping.py  step-size rule, the transient and pseudo-time strategies
  bdf.py         the bdf2 strategy: adaptive second-order coupled steps (--rtol)
  output.py      XDMF series, JSON/CSV, output schedules
  evaluation.py  collective gathers and point values
  simulation.py  one run: Case -> files
  sweep.py       many steady states on one model (continuation), split across ranks
  phase.py       phase diagrams (Fig. 3)
  family.py      a few runs side by side (a parameter varied)
  exact.py       closed forms: the alpha = 0 solution, exact means
  units.py       physical (SI) <-> nondimensional parameters
  plotting.py    figures (rank 0)
  scenes.py      the scenes in demos/
  cli.py         the command line
  compat.py      every dolfinx 0.5 / 0.9 difference
"""

import os as _os

# One BLAS/OpenMP thread per process unless the user says otherwise: MUMPS and
# numpy call OpenBLAS, whose threads oversubscribe the cores under mpirun
# (demo_merge on 2 ranks of 2 cores: 34 s with one thread, 71-104 s without).
# Set before numpy, PETSc or MUMPS load OpenBLAS (this package is imported first
# by `python -m dolfinx_halo`).
for _name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    _os.environ.setdefault(_name, "1")

__version__ = "0.1.0"
