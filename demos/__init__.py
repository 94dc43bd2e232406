"""The paper's scenes (installed as ``dolfinx_halo.demos``).

Each module ``demo_NAME.py`` defines ``SCENE``, the :class:`~dolfinx_halo.simulation.Case`
it runs, a docstring whose first line names it, optionally ``QUICK`` (overrides
for a coarse, fast run) and optionally ``run(case, out, comm)`` when the scene
does more than one steady or timed run (default: :func:`dolfinx_halo.scenes.run_scene`).
"""
