"""Iterative solves of the coupled Jacobian J of w = (V, A, e) on meshes: GMRES
preconditioned by PETSc's fieldsplit over the three fields (block Gauss-Seidel,
V first, then A, then e; each block one V-cycle of hypre's BoomerAMG: on the
square at alpha 0.1, 23.7 and 25.0 iterations a solve at 16 and 64 cells, against
28.7 and 45.8 with block-Jacobi ILU for A and e, and 65 and 275 with GAMG for V),
convergence asserted like every solve. Radial (banded) and small systems keep the direct solve
(:func:`.linear.direct`); above COUPLED_ITERATIVE unknowns (by dimension) a mesh takes this one.
Options under the solver's prefix win, e.g. ``-halo_snes_pc_type lu`` for LU at
any size, or this one at any size with ``-halo_snes_ksp_type gmres -halo_snes_pc_type
fieldsplit -halo_snes_pc_fieldsplit_type multiplicative`` (the pc alone leaves the direct
default's preonly KSP: one sweep of the split as the Newton step).
"""

from typing import Any

import numpy as np
from petsc4py import PETSc

from .linear import direct

#: unknowns of a mesh's coupled system above which it is solved iteratively, by the mesh's
#: dimension (2 ranks, steady Newton from the coarse meshes' states, alpha 0.1, 2026-12-18: the
#: square at 329k unknowns 15 s with MUMPS, 24 s with this (30.3 GMRES iterations a solve); at
#: 1.31M 77 s and 4.3 GB a rank with MUMPS, 126 s and 3.4 GB with this (36.0 iterations; 29.0 at
#: 83k). BoomerAMG with AIR restriction on the A and e blocks: 35.0 iterations at 329k, 27 s;
#: block-Jacobi ILU there: 206, 103 s. The ball at 55k 27.5 s and 1.67 GB a rank with MUMPS,
#: 21.9 s and 1.05 GB with this)
COUPLED_ITERATIVE = {2: 1_500_000, 3: 50_000}
#: the split's fields, in the order of the mixed space
FIELDS = ("V", "A", "e")
ITERATIVE = {"ksp_type": "gmres", "ksp_gmres_restart": 200, "ksp_rtol": 1e-10, "ksp_atol": 1e-14,
             "ksp_max_it": 1000, "pc_type": "fieldsplit", "pc_fieldsplit_type": "multiplicative"}
#: each field's block: one V-cycle of BoomerAMG
BLOCKS = {name: {"ksp_type": "preonly", "pc_type": "hypre", "pc_hypre_type": "boomeramg"} for name in FIELDS}


def coupled(comm, size, banded=False, dim=2) -> dict[str, Any]:
    """The coupled solve's default options for ``size`` unknowns on a mesh of dimension ``dim``."""
    if banded or size <= COUPLED_ITERATIVE.get(dim, COUPLED_ITERATIVE[2]):
        return direct(comm, size, banded)
    return dict(ITERATIVE)


def block_defaults(prefix) -> None:
    """The blocks' options under ``prefix`` (left in the options database: the blocks are
    built when the preconditioner is first set up, after the solver's own defaults are gone)."""
    opts = PETSc.Options()
    for name, block in BLOCKS.items():
        for key, value in block.items():
            full = f"{prefix}fieldsplit_{name}_{key}"
            if not opts.hasName(full):
                opts[full] = value
                # queried once, so that a solver whose split is never set up (a residual check
                # only: demo_ball's steady system) leaves no "Option left" lines at exit (PETSc 3.22)
                opts.getString(full)


def set_fields(ksp, Z) -> bool:
    """Give a fieldsplit preconditioner of ``ksp`` the index sets of the mixed space Z's
    fields (owned dofs, global numbering)."""
    pc = ksp.getPC()
    if pc.getType() != "fieldsplit":
        return False
    imap, bs = Z.dofmap.index_map, Z.dofmap.index_map_bs
    owned, first = imap.size_local * bs, imap.local_range[0] * bs
    splits = []
    for i, name in enumerate(FIELDS[:Z.num_sub_spaces]):
        _, dofs = Z.sub(i).collapse()
        dofs = np.asarray(dofs, dtype=np.int64)
        mine = np.sort(dofs[dofs < owned]) + first
        splits.append((name, PETSc.IS().createGeneral(mine.astype(PETSc.IntType), comm=Z.mesh.comm)))
    pc.setFieldSplitIS(*splits)
    return True
