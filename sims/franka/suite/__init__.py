"""Random variants of Simulation 2 as a suite (issue 15 item 4; the Franka suite of issue 11).

* :mod:`~sims.franka.suite.scenes`: one scene per seed (cube pose ±5 cm, edge 0.08–0.16 m; static,
  constant velocity, arc, or two obstacles), as scenario keys over ``sims/franka/scenario.json``;
* :mod:`~sims.franka.suite.avoid`: the avoidability witness (the arm held at rest at q0, refereed on every
  body against every obstacle's motion);
* :mod:`~sims.franka.suite.task`: one seed under each variant (shipped, the paper's settings, no CBF), one
  record per run, on Dask through :func:`sims.suite.runner.run_suite`;
* :mod:`~sims.franka.suite.summary`: collision rates over avoidable scenes with Wilson intervals, per-body
  minimum distances, Markdown.

``python -m sims.franka.suite --seeds 0-119 --out DIR`` runs it.
"""
