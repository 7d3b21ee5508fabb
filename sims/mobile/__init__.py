"""Simulation 1 of the paper (section VI-A): a unicycle among moving rectangles, pymunk as collision referee.

Run ``python -m sims.mobile [--no-cbf] [--scenario FILE] [--out DIR] [--gif]`` (see
:mod:`sims.mobile.__main__`). ``scenario.json`` is the paper-like scenario; ``headon.json`` is a stress case
that shows where the trigger of eq. 36 lets a collision through, and ``headon_latched.json`` extends it with
the latched trigger. The schema of the files is in :mod:`sims.mobile.scenario` and :mod:`sims.config`.
"""
