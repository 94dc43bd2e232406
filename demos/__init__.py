"""The paper's scenes (installed as ``dolfinx_halo.demos``).

Each module ``demo_NAME.py`` has a docstring whose first line names it,
``SCENE``, the :class:`~dolfinx_halo.Case` it runs (a scene of scenes, like
demo_all, has none), optionally ``QUICK`` (overrides for a coarse, fast run)
and optionally ``run(case, out, comm, log)`` when the scene does more than one
run (default: :func:`dolfinx_halo.scenes.run_scene`), and ``summary_in_words(summary)``
for its closing sentence.
"""
