"""Command line: ``python -m dolfinx_halo {solve, resume, list, stress, bench, boundaries, demo_NAME} ...``.

PETSc options go after ``--``, e.g. ``... -- -halo_V_ksp_monitor``; every
solver has its own prefix (see dolfinx_halo.solvers). Scenes are imported
only when one is run (or listed), not to build the parser.

Exit status: 0 steady / completed (every check passed), 3 not steady,
unresolved (a check failed), diverged, or a solver that gave no solution
(e.g. a direct solve whose residual is wrong), 2 bad usage, 1 internal
error, 4 the disk filled (one line: the file that could not be written, the newest
whole checkpoint kept, the resume command), 128 + N when stopped by signal N
(Ctrl-C: 130; mpirun passes it on as SIGTERM: 143), with one line saying so: a
run that checkpoints writes a checkpoint after the step in progress first
(dolfinx_halo.io.signals), and says how to resume it. One run per folder:
dolfinx_halo.io.runfolder (a run or resume removes the temporary files a stopped
one left).
"""

from .entry import main  # noqa: F401
from .parser import build_parser  # noqa: F401
