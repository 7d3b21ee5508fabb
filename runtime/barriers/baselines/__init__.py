"""Baseline barriers of issue 11 behind the DP-CBF's ``evaluate`` / ``distance`` interface (NumPy only).

* :class:`~runtime.barriers.baselines.distance_hocbf.DistanceHocbf2D`: distance on covering circles as a
  second-order HOCBF ψ1 = ḣ + γ1 h (Xiao & Belta);
* :class:`~runtime.barriers.baselines.collision_cone.CollisionConeCbf2D`: the collision-cone CBF C3BF
  (Thontepu et al. 2023) on bounding circles;
* :class:`~runtime.barriers.baselines.min_scaling_hocbf.MinScalingHocbf2D`: the minimum scaling factor α*
  of the full polygons (problem 8, no projection) as a second-order HOCBF, the robot's heading rate an
  extended state (reports α̃, α0 ≥ 1 and ∂ψ/∂ω_A through ``alpha0_dot_omega_a``; its module docstring);
* in 3D (Simulation 2, every guarded body): :class:`~runtime.barriers.baselines.distance_hocbf3d.
  DistanceHocbf3D`, the distance of bounding spheres as a second-order HOCBF, and
  :class:`~runtime.barriers.baselines.collision_cone3d.CollisionConeCbf3D`, the C3BF on the same spheres.

Each returns a :class:`runtime.barriers.barrier.CbfEvaluation` (h, gradients of both bodies' position,
heading and velocity, ``active`` always True, α̇0 = 0; α0 = 0 except for the min-scaling HOCBF) that
the CBF-QP of :mod:`runtime.control.controller` consumes unchanged (L_f h, L_g h by eq. 40).
"""
