"""Benchmarks of dpcbf (``python -m bench --out DIR [--quick]``, ``make bench``).

Everything is measured in one process run and written side by side to ``DIR/bench.json`` and
``DIR/bench.md``:

* :mod:`bench.min_scaling_bench`: α* + gradients of polygon pairs through the runtime (Python → ctypes → C),
  a C harness calling the generated solver directly (:mod:`bench.c_harness`, ``bench/c/``), the same Newton
  iterations on CasADi SX functions in CasADi's virtual machine (:mod:`bench.casadi_vm`), IPOPT
  (:func:`codegen.reference.ipopt_min_scaling`) and the exponential-cone form with Clarabel and SCS
  (:mod:`bench.conic`);
* :mod:`bench.cbf_bench`: per-call time of the 2D and 3D directional projection CBFs;
* :mod:`bench.controller_bench`: per-step time of the full controller in the mobile-robot scenario.

Timing statistics are medians and 99th percentiles of per-call wall times (:mod:`bench.stats`); targets are
reported as met / not met, never asserted.
"""
