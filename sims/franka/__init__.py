"""Simulation 2 of the paper (section VI-B): a 7-DOF Franka Panda carries a block past a cube.

Modules: ``scenario`` (the schema of scenario.json, on :mod:`sims.config`), ``world`` (Pinocchio forward
dynamics and the coal referee), ``reference`` (arc and differential IK), ``controller`` (eqs. 43–45 with
the 3D DP-CBF), ``trigger`` (where the constraint is imposed), ``simulate``, ``metrics``, ``plots``;
``python -m sims.franka``.
"""
