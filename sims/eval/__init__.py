"""Evaluation at scale for Simulation 1 (issue 11, 2D part): the DP-CBF against baselines on the random
scenes of :mod:`sims.suite`, with velocity noise, on Dask.

* :mod:`sims.eval.methods`: the methods (DP-CBF variants, distance HOCBF, C3BF, nominal) as suite variants;
* :mod:`sims.eval.noise`: noise levels and the barrier wrapper that perturbs the obstacle velocity;
* :mod:`sims.eval.run`: one scene under its runs (suite scenes, avoidability, records, extra metrics);
* :mod:`sims.eval.cache`: records cached per (scene, run, code hash);
* :mod:`sims.eval.report`, :mod:`sims.eval.figures`: ``report.json``, ``report.md`` and the figures.

``python -m sims.eval --quick`` (CI) and ``python -m sims.eval`` (full) run it (:mod:`sims.eval.__main__`).
"""
