"""Random-scene suite for Simulation 1 (issue 14): seeded scenes, an avoidability check, a Dask runner.

* :mod:`sims.suite.scenes`: deterministic scene generator in the shipped scenario format (1–3 rectangles,
  constant velocity or circular arcs, aimed at the nominal robot, labelled by encounter type).
* :mod:`sims.suite.escape`: avoidability check independent of the controller under test (a search over
  simple input programs within the input limits, refereed by exact rectangle separation, shapely and pymunk).
* :mod:`sims.suite.record`: per-run record (referee outcome, QP statuses, realized vs predicted CBF
  condition, conservatism, heuristic failure cause).
* :mod:`sims.suite.runner`: the suite over seeds × variants, in-process or on a Dask LocalCluster.
* :mod:`sims.suite.summary`: collision rates with Wilson 95 % intervals, Markdown tables.

``python -m sims.suite --seeds 1000 --out out/suite`` runs it (see :mod:`sims.suite.__main__`).
"""
