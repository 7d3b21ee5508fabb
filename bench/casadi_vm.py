"""The generated α* solver's algorithm run in Python on the uncompiled CasADi SX functions (virtual machine).

What is measured: a line-by-line Python port of ``solve``/``newton``/``cold_start`` of
``codegen/csrc/ms_newton.c`` (the hard-max cold start of ``ms_start.c``; if Newton fails from there, the
regula-falsi start on the centre segment with κ continuation for saturated pairs; safeguarded Newton with the
full-step test, merit backtracking and the multiplier update after damped steps, the residual and Newton-step
accuracy tests, warm start with cold restart, envelope gradients), whose
every function evaluation calls the CasADi ``Function`` objects ``dpcbf_pp_merit``/``dpcbf_pp_kkt``/
``dpcbf_pp_envelope`` of :func:`codegen.min_scaling.pair_functions` (and ``dpcbf_poly_prep`` once per polygon
and solve, when the per-iteration functions take prepared constants) in CasADi's SX virtual machine. Inputs
are bound by name, so the port follows signature changes of the generated functions. The port has no dual
fallback (a solve that would need it counts as not converged). Per-solve wall time includes the Python loop;
the number of function evaluations per solve is reported alongside. The C driver's normalisation of the pair
by a power of two is exact in floating point, so the port, which skips it, follows the same iterates.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from bench.padding import PreparedPair, fold_gradient, prepare_pair
from runtime.native.contract import current

LAM_EPS = 1e-12
LAM_COLD = 1e-6  # cold-start λ bound (min_scaling.c)
KA_SMOOTH, KA_STEP = 5e3, 10.0  # κ continuation (min_scaling.c)
WARM_ITER = 8  # Newton steps from a warm start before the cold restart (ms_newton.c)
# The solver's flag bits (codegen/contract.py via the manifest); FALLBACK_NOT_PORTED is this port's own bit.
FLAG_WARM, FLAG_COLD_RESTART, FLAG_NOT_PORTED, FLAG_SEGMENT_RESTART = (
    current().flags[k] for k in ("WARM", "COLD_RESTART", "FALLBACK_NOT_PORTED", "SEGMENT_RESTART"))


@dataclass(slots=True)
class _Kkt:
    fa: float
    fb: float
    ga: tuple[float, float]
    gb: tuple[float, float]
    r: tuple[float, float, float]
    j: np.ndarray  # (3, 3)


@dataclass(frozen=True)
class VmResult:
    alpha: float
    z: np.ndarray
    lam: float
    grad_a: np.ndarray | None
    grad_b: np.ndarray | None
    iterations: int
    evaluations: int
    converged: bool
    flags: int


def _clamp(lam: float) -> float:
    return min(max(lam, LAM_EPS), 1 - LAM_EPS)


def _ls_multiplier(e: _Kkt) -> float:
    """λ minimising |λ∇F_A + (1 − λ)∇F_B|, within [LAM_COLD, 1 − LAM_COLD] (``ls_multiplier`` in C)."""
    c0, c1 = e.ga[0] - e.gb[0], e.ga[1] - e.gb[1]
    n2 = c0 * c0 + c1 * c1
    lam = -(e.gb[0] * c0 + e.gb[1] * c1) / n2 if n2 > 0 else 0.5
    return min(max(lam, LAM_COLD), 1 - LAM_COLD)


def _finite(*xs: float) -> bool:
    return all(math.isfinite(x) for x in xs)


def _hull(theta: np.ndarray, prep: np.ndarray, n_max: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Real vertices relative to the centroid, edge normals a_k (edge k: v_k → v_{k+1}) and the centroid
    from the padded layout and the prepared constants (``load_hull`` in ``ms_start.c``)."""
    n = int(np.sum(prep[2 * n_max + 2:] > 0.5))
    c = prep[2 * n_max:2 * n_max + 2]
    edges = [k if k < n - 1 else n_max - 1 for k in range(n)]
    w = theta.reshape(n_max, 2)[:n] - c
    a = np.column_stack([prep[edges], prep[[n_max + e for e in edges]]])
    return w, a, c


def _best_edge(ea: np.ndarray, wo: np.ndarray, d: np.ndarray) -> tuple[float, int, int]:
    best, edge, vertex = -math.inf, 0, 0
    for i, a in enumerate(ea):
        q, kq = -math.inf, 0
        for k, w in enumerate(wo):
            t = -(a[0] * w[0] + a[1] * w[1])
            if t > q:
                q, kq = t, k
        al = (a[0] * d[0] + a[1] * d[1]) / (1.0 + q)
        if al > best:
            best, edge, vertex = al, i, kq
    return best, edge, vertex


def _edge_multiplier(a: np.ndarray, u: np.ndarray, v: np.ndarray) -> float:
    uv = (u[0] - v[0], u[1] - v[1])
    den = uv[0] * a[1] - uv[1] * a[0]
    p = -(v[0] * a[1] - v[1] * a[0]) / den if den != 0 else 0.5
    p = min(max(p, 0.0), 1.0)
    g = math.hypot(p * u[0] + (1 - p) * v[0], p * u[1] + (1 - p) * v[1])
    return g / (g + math.hypot(a[0], a[1]))


def lp_start(tha: np.ndarray, prepa: np.ndarray, thb: np.ndarray, prepb: np.ndarray,
             n_max: int) -> tuple[list[float], float] | None:
    """The hard-max (κ → ∞) cold start of ``ms_start.c``: z at the contact of the scaled polygons and the
    LP multiplier, or None where it does not apply."""
    wa, aa, ca = _hull(tha, prepa, n_max)
    wb, ab, cb = _hull(thb, prepb, n_max)
    d = (cb[0] - ca[0], cb[1] - ca[1])
    al_a, ia, ka = _best_edge(aa, wb, d)
    al_b, ib, kb = _best_edge(ab, wa, (-d[0], -d[1]))
    al = max(al_a, al_b)
    if not (al > 0 and math.isfinite(al)):
        return None
    if al_a >= al_b:
        z = [cb[0] + al * wb[ka][0], cb[1] + al * wb[ka][1]]
        lam = _edge_multiplier(aa[ia], ab[(ka - 1) % len(ab)], ab[ka])
    else:
        z = [ca[0] + al * wa[kb][0], ca[1] + al * wa[kb][1]]
        lam = 1.0 - _edge_multiplier(ab[ib], aa[(kb - 1) % len(aa)], aa[kb])
    lam = min(max(lam, LAM_COLD), 1 - LAM_COLD) if lam == lam else LAM_COLD
    return (z, lam) if _finite(*z) else None


class CasadiVmSolver:
    """Port of the C driver over CasADi SX functions (see the module docstring)."""

    def __init__(self, n_max: int = 8, max_iter: int = 50, tol: float = 1e-11) -> None:
        from codegen import min_scaling as ms  # CasADi only here: the rest of the bench runs without it
        from codegen.config import CodegenConfig

        cfg = CodegenConfig(n_max=n_max)
        self.merit_fn, self.kkt_fn, _sens, self.env_fn = ms.pair_functions(cfg, "pp")
        for fn, suffix in ((self.merit_fn, "merit"), (self.kkt_fn, "kkt"), (self.env_fn, "envelope")):
            if not fn.name().endswith(f"pp_{suffix}"):
                raise RuntimeError(f"pair_functions order changed: {fn.name()} in place of pp_{suffix}")
        needs_prep = any(n.startswith("prep_") for fn in (self.merit_fn, self.kkt_fn, self.env_fn)
                         for n in fn.name_in())
        self.prep_fn = ms.prep_function(cfg) if needs_prep else None  # per-solve constants (poly_prep)
        self._start_prep_fn = ms.prep_function(cfg)  # the hard-max cold start reads the half-planes
        self.n_max, self.max_iter, self.tol = n_max, max_iter, tol
        self.evaluations = 0
        self._fixed: dict[str, list[Any]] = {}
        self._ell = 1.0
        self._prep: dict[str, np.ndarray] = {}
        self._pp: Any = None

    def _inputs(self, pp: PreparedPair, kappa: float) -> dict[str, Any]:
        """Every named input the pair functions may take, except z and λ."""
        vals: dict[str, Any] = {"theta_a": pp.a.theta, "aux_a": pp.a.mask, "theta_b": pp.b.theta,
                                "aux_b": pp.b.mask, "kappa": kappa}
        if self.prep_fn is not None:
            vals["prep_a"] = self.prep_fn(pp.a.theta, pp.a.mask).full().ravel()
            vals["prep_b"] = self.prep_fn(pp.b.theta, pp.b.mask).full().ravel()
            self._prep = {"a": vals["prep_a"], "b": vals["prep_b"]}
            self.evaluations += 2
        return vals

    def _bind(self, vals: dict[str, Any]) -> None:
        """Per function, its inputs after (z[, λ]) in its own order, looked up by name."""
        for key, fn in (("merit", self.merit_fn), ("kkt", self.kkt_fn), ("env", self.env_fn)):
            names = fn.name_in()
            lead = 2 if len(names) > 1 and names[1] == "lam" else 1
            self._fixed[key] = [vals[n] for n in names[lead:]]

    def _start_prep(self, p: Any) -> np.ndarray:
        """A polygon's prepared constants for the cold start (those of the solve if it uses them)."""
        key = "a" if p is self._pp.a else "b"
        if key in self._prep:
            return self._prep[key]
        self.evaluations += 1
        return np.asarray(self._start_prep_fn(p.theta, p.mask).full()).ravel()

    # --- function evaluations (the part that runs in the CasADi VM) --------------------------------------
    def _merit(self, z: tuple[float, float]) -> tuple[float, float]:
        self.evaluations += 1
        fa, fb = self.merit_fn(np.array(z), *self._fixed["merit"])
        return float(fa), float(fb)

    def _kkt(self, z: tuple[float, float], lam: float) -> _Kkt:
        self.evaluations += 1
        r, j, fa, fb, ga, gb = self.kkt_fn(np.array(z), lam, *self._fixed["kkt"])
        r, ga, gb = r.full().ravel(), ga.full().ravel(), gb.full().ravel()
        return _Kkt(float(fa), float(fb), (ga[0], ga[1]), (gb[0], gb[1]), (r[0], r[1], r[2]), j.full())

    # --- the driver, as in min_scaling.c ------------------------------------------------------------------
    def _norm(self, e: _Kkt) -> float:
        return self._ell * math.hypot(e.r[0], e.r[1]) + abs(e.r[2])

    def _converged(self, e: _Kkt, lam: float, tol: float) -> bool:
        ell = self._ell
        gscale = ell * (lam * math.hypot(*e.ga) + (1 - lam) * math.hypot(*e.gb))
        fscale = max(1.0, abs(e.fa), abs(e.fb))
        return (ell * math.hypot(e.r[0], e.r[1]) <= tol * max(gscale, 1e-300) + 1e-300
                and abs(e.r[2]) <= tol * fscale)

    def _step(self, e: _Kkt) -> tuple[float, float, float, float]:
        j, ell = e.j, self._ell
        a, b, d = j[0, 0], 0.5 * (j[1, 0] + j[0, 1]), j[1, 1]
        mean, rad = 0.5 * (a + d), math.hypot(0.5 * (a - d), b)
        lmax, lmin = mean + rad, mean - rad
        floor = 1e-10 * abs(lmax) + 1e-9 * (math.hypot(*e.ga) + math.hypot(*e.gb)) / ell + 1e-300
        if lmin < floor:
            a, d = a + floor - lmin, d + floor - lmin
        det = a * d - b * b
        i0, i1, i2 = d / det, -b / det, a / det
        r0, r1, c0, c1 = e.r[0], e.r[1], j[0, 2], j[1, 2]
        y1 = (i0 * r0 + i1 * r1, i1 * r0 + i2 * r1)
        y2 = (i0 * c0 + i1 * c1, i1 * c0 + i2 * c1)
        s = c0 * y2[0] + c1 * y2[1]
        dl = (e.r[2] - (c0 * y1[0] + c1 * y1[1])) / s if s > 1e-300 else 0.0
        dz0, dz1 = -y1[0] - y2[0] * dl, -y1[1] - y2[1] * dl
        nz = math.hypot(dz0, dz1)
        if nz > ell:
            f = ell / nz
            dz0, dz1, dl = dz0 * f, dz1 * f, dl * f
        pred = dz0 * (j[0, 0] * dz0 + j[0, 1] * dz1) + dz1 * (j[1, 0] * dz0 + j[1, 1] * dz1)
        return dz0, dz1, dl, pred

    def _step_converged(self, e: _Kkt, dz0: float, dz1: float, dl: float, tol: float) -> bool:
        da = abs(e.fa - e.fb) + max(abs(e.ga[0] * dz0 + e.ga[1] * dz1), abs(e.gb[0] * dz0 + e.gb[1] * dz1))
        small = math.sqrt(tol)
        return (da <= tol * max(1.0, abs(max(e.fa, e.fb))) and abs(dl) <= small
                and math.hypot(dz0, dz1) <= small * self._ell)

    def _newton(self, z: list[float], lam: float, tol: float | None = None, max_iter: int | None = None,
                warm: bool = False) -> tuple[bool, list[float], float, int, _Kkt]:
        tol = self.tol if tol is None else tol
        max_iter = self.max_iter if max_iter is None else max_iter
        e = self._kkt((z[0], z[1]), lam)
        iters = 0
        if not (_finite(*e.r) and np.isfinite(e.j).all()):
            return False, z, lam, iters, e
        at_bound = 0
        for _ in range(max_iter):
            if self._converged(e, lam, tol):
                return True, z, lam, iters, e
            at_bound = at_bound + 1 if (lam <= 2 * LAM_EPS or lam >= 1 - 2 * LAM_EPS) else 0
            if at_bound > 3:  # λ pinned at its clamp: the C driver tests for a boundary optimum
                return False, z, lam, iters, e
            iters += 1
            dz0, dz1, dl, pred = self._step(e)
            if not _finite(dz0, dz1, dl):
                return False, z, lam, iters, e
            if self._step_converged(e, dz0, dz1, dl, tol):
                z, lam = [z[0] + dz0, z[1] + dz1], _clamp(lam + dl)
                e = self._kkt((z[0], z[1]), lam)
                return _finite(*e.r), z, lam, iters, e
            if math.hypot(dz0, dz1) <= 1e-14 * (abs(z[0]) + abs(z[1]) + self._ell) and abs(dl) <= 1e-13:
                return False, z, lam, iters, e
            phi0, res0 = max(e.fa, e.fb), self._norm(e)
            zt, lt = [z[0] + dz0, z[1] + dz1], _clamp(lam + dl)
            et = self._kkt((zt[0], zt[1]), lt)
            ok = _finite(*et.r) and bool(np.isfinite(et.j).all()) and (
                self._norm(et) <= 0.5 * res0 or max(et.fa, et.fb) <= phi0 - 1e-4 * pred)
            if not ok and warm:  # a warm start outside Newton's basin: the C driver restarts cold
                return False, z, lam, iters, e
            if not ok:
                t, found = 1.0, False
                for _ls in range(50):
                    t *= 0.5
                    zt = [z[0] + t * dz0, z[1] + t * dz1]
                    fa, fb = self._merit((zt[0], zt[1]))
                    if _finite(fa, fb) and max(fa, fb) <= phi0 - 1e-4 * t * pred:
                        found = True
                        break
                if not found:
                    return False, z, lam, iters, e
                lt = _clamp(lam + t * dl)
                et = self._kkt((zt[0], zt[1]), lt)
                if not (_finite(*et.r) and np.isfinite(et.j).all()):
                    return False, z, lam, iters, e
                # after a damped step: the full λ step or the least-squares multiplier, if either is better
                for k, cand in enumerate((_clamp(lam + dl), _ls_multiplier(et))):
                    if k == 1 and not 1e-3 < cand < 1 - 1e-3:
                        continue
                    el = self._kkt((zt[0], zt[1]), cand)
                    if _finite(*el.r) and bool(np.isfinite(el.j).all()) and self._norm(el) < self._norm(et):
                        lt, et = cand, el
            z, lam, e = zt, lt, et
        return self._converged(e, lam, tol), z, lam, iters, e

    def _cold_start(self, ca: np.ndarray, cb: np.ndarray) -> tuple[list[float], float]:
        d = cb - ca
        s0, s1 = 0.0, 1.0
        fa, fb = self._merit((ca[0], ca[1]))
        p0 = fa - fb
        fa, fb = self._merit((cb[0], cb[1]))
        p1 = fa - fb
        s = 0.5
        if not p0 < 0:
            s = 0.0
        elif not p1 > 0:
            s = 1.0
        else:
            side = 0
            for _ in range(30):  # Illinois regula falsi
                s = (s0 * p1 - s1 * p0) / (p1 - p0)
                if not s0 < s < s1:
                    s = 0.5 * (s0 + s1)
                fa, fb = self._merit((ca[0] + s * d[0], ca[1] + s * d[1]))
                p = fa - fb
                if not math.isfinite(p):
                    s = 0.5 * (s0 + s1)
                    break
                if abs(p) <= 1e-6 * max(1.0, abs(fa)) or s1 - s0 < 1e-9:
                    break
                if p < 0:
                    s0, p0 = s, p
                    if side == -1:
                        p1 *= 0.5
                    side = -1
                else:
                    s1, p1 = s, p
                    if side == 1:
                        p0 *= 0.5
                    side = 1
        z = [ca[0] + s * d[0], ca[1] + s * d[1]]
        return z, _ls_multiplier(self._kkt((z[0], z[1]), 0.5))

    def _continuation(self, pp: PreparedPair, kappa: float, z: list[float], lam: float
                      ) -> tuple[list[float], float, int]:
        """κ continuation from KA_SMOOTH/α₀ up to κ when κ·α₀ > KA_SMOOTH (``continuation`` in C)."""
        fa, fb = self._merit((z[0], z[1]))
        alpha0, iters = max(fa, fb), 0
        if not (kappa * alpha0 > KA_SMOOTH and math.isfinite(alpha0)):
            return z, lam, 0
        k = KA_SMOOTH / alpha0
        self._bind(self._inputs(pp, k))
        z, lam = self._cold_start(pp.a.center, pp.b.center)
        while k < kappa:
            zs, ls = z, lam
            _ok, z, lam, it, e = self._newton(z, lam, max(self.tol, 1e-8))
            iters += it
            if not (_finite(*e.r) and np.isfinite(e.j).all()):
                z, lam = zs, ls
            k = min(kappa, k * KA_STEP)
            self._bind(self._inputs(pp, k))
        return z, lam, iters

    def solve(self, va: np.ndarray, vb: np.ndarray, kappa: float,
              warm: tuple[float, float, float] | None = None) -> VmResult:
        """α*, z*, λ* and dα*/d vertices; ``warm`` is (z_x, z_y, λ) in the caller's frame."""
        self.evaluations = 0
        pp: PreparedPair = prepare_pair(va, vb, self.n_max)
        self._pp, self._prep = pp, {}
        self._bind(self._inputs(pp, kappa))
        self._ell = pp.scale
        flags, iters, ok = 0, 0, False
        if warm is not None and _finite(*warm) and 0 < warm[2] < 1:
            flags |= FLAG_WARM
            ok, z, lam, it, e = self._newton([warm[0] - pp.origin[0], warm[1] - pp.origin[1]], warm[2],
                                             max_iter=min(self.max_iter, WARM_ITER), warm=True)
            iters += it
            if not ok:
                flags |= FLAG_COLD_RESTART
        start = None if ok else lp_start(pp.a.theta, self._start_prep(pp.a), pp.b.theta,
                                         self._start_prep(pp.b), self.n_max)
        if start is not None:
            ok, z, lam, it, e = self._newton(*start)
            iters += it
            if not ok:
                flags |= FLAG_SEGMENT_RESTART
        if not ok:
            z, lam = self._cold_start(pp.a.center, pp.b.center)
            z, lam, it = self._continuation(pp, kappa, z, lam)
            iters += it
            ok, z, lam, it, e = self._newton(z, lam)
            iters += it
        if not ok:
            flags |= FLAG_NOT_PORTED  # the C driver would take its dual fallback here
        ga = gb = None
        if ok:
            g_a, g_b = self.env_fn(np.array(z), lam, *self._fixed["env"])
            self.evaluations += 1
            ga, gb = fold_gradient(pp.a, g_a.full().ravel()), fold_gradient(pp.b, g_b.full().ravel())
        zg = np.array([z[0] + pp.origin[0], z[1] + pp.origin[1]])
        return VmResult(max(e.fa, e.fb), zg, lam, ga, gb, iters, self.evaluations, ok, flags)

    def kkt_inputs(self, va: np.ndarray, vb: np.ndarray, kappa: float,
                   zl: tuple[float, float, float]) -> tuple[list[str], list[np.ndarray]]:
        """Names and values of ``dpcbf_pp_kkt``'s inputs at (z, λ) (caller's frame), in its argument order."""
        pp = prepare_pair(va, vb, self.n_max)
        vals = self._inputs(pp, kappa) | {"z": np.array([zl[0] - pp.origin[0], zl[1] - pp.origin[1]]),
                                          "lam": zl[2]}
        names = self.kkt_fn.name_in()
        return names, [np.atleast_1d(np.asarray(vals[n], dtype=float)).ravel() for n in names]

    def kkt_eval_seconds(self, va: np.ndarray, vb: np.ndarray, kappa: float, zl: tuple[float, float, float],
                         batch: int) -> float:
        """Mean wall time of one ``dpcbf_pp_kkt`` VM evaluation at (z, λ) (DM outputs, not converted)."""
        import time

        _, args = self.kkt_inputs(va, vb, kappa, zl)
        fn = self.kkt_fn
        t0 = time.perf_counter()
        for _ in range(batch):
            fn(*args)
        return (time.perf_counter() - t0) / batch
