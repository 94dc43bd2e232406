"""Run time against error (`python -m dolfinx_halo bench`): work-precision of
the solvers on the model's own references:

* 'alpha0 GEOMETRY': the closed-form inelastic steady state (alpha = 0, M = 0;
  dolfinx_halo.exact) in the strip, cylinder and sphere;
* 'halo sphere': the paper's halo (alpha 0.1, Gamma 2.5, V0 1, nu 1) against a
  self-converged reference (Newton, P2 transport, REFERENCE_CELLS cells; its own
  error estimated by Richardson from half the cells, in summary.json), with the
  factorisation as a method too (PETSc's LU, the default on radial meshes, and
  MUMPS);
* 'fit sphere': the fit of a noise-free synthetic profile over the mesh it is
  fitted on (dolfinx_halo.studies.bench.fit; the fit's targets on noisy data
  in summary.json's 'fit_targets' unless --quick);
* 'merge h', 'merge rtol', 'merge backward Euler': demo_merge's merge time
  (the relaxation time on the quarter square, dolfinx_halo.studies.merge) over
  h (the scene's three resolutions), over BDF2's rtol and over backward
  Euler's dT, each against its own Richardson extrapolation (the observed
  order of the three).

For each case, method and number of cells: the relative, volume-weighted L2
error of A against the exact A, the wall time of the solve and of the whole
run (model set-up included: the forms are compiled once per process, so the
first run of a method carries the JIT cache lookup), and the observed order
between successive resolutions. Only states the driver certifies (status
'steady': Newton's or the loop's residual and every check of
dolfinx_halo.driver.checks passed) are counted; any other is listed with its
status and failed checks and left out of orders and times. Methods: Newton with P1 or P2 transport
(`newton P1`, `newton P2`) and the pseudo-time loop (`pseudo-time P1`).
The relative L2 error against a reference on a nested finer mesh is exact:
the coarse Lagrange field is evaluated at the fine mesh's Gauss points.
Timings are measurements, never test assertions; the quick run's observed
orders are tested.
"""

from .study import TARGETS, run_bench, time_to_error  # noqa: F401
