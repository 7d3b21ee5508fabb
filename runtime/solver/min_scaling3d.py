"""Minimum scaling factor α* of two convex polytopes in H-form, LogSumExp-padded, in NumPy (no casadi).

References
----------
Paper problem 8 (α* of two convex sets), the LogSumExp scaling function of eqs. 21–23 (here in 3D) and the
envelope sensitivity of eq. 11.

Problem (world frame W, SI units). Body X ∈ {A, B} is the polytope {z : a_i·(z − c) ≤ b_i, i = 1..N} with
its centroid c inside (b_i > 0). With the scaled face rows w_i = a_i / b_i [1/m] (world axes) and
s_i(z) = w_i·(z − c), the set scaled by α about c is {max_i s_i ≤ α}; eq. 23 generalised to 3D is

    F(z) = (1/κ) ln Σ_i exp(κ s_i(z)),    max_i s_i ≤ F ≤ max_i s_i + ln(N)/κ,

a smooth, strictly convex function (the rows positively span R³). The solver returns

    α* = min {α : F_A(z) ≤ α, F_B(z) ≤ α, z ∈ R³} = min_z max(F_A, F_B) = max_{λ∈[0,1]} φ(λ),
    φ(λ) = min_z G_λ(z),   G_λ = λ F_A + (1 − λ) F_B,

the last form by convex duality; λ is the multiplier of F_A ≤ α in the KKT system (z, α, λ)

    λ ∇F_A + (1 − λ) ∇F_B = 0,   λ (F_A − α) = 0,   (1 − λ)(F_B − α) = 0,   λ ∈ [0, 1].

The caller subtracts the containment offset δ = ln(N_max)/κ (:func:`lse_offset3d`), so that the α = 1 level
set of F − δ contains the polytope.

Method (globalised Newton), three parts.

* KKT Newton: Newton on R(z, λ) = (λ∇F_A + (1 − λ)∇F_B, F_A − F_B) = 0 (α = G_λ at the root), the 4 × 4
  system [∇²G_λ, d; dᵀ, 0], d = ∇F_A − ∇F_B, with a backtracking line search on |R| (stationarity scaled by
  the bodies' length L) and λ clipped to [0, 1]. It stays well conditioned where z(λ) is not (at large κ·s,
  G_λ is nearly piecewise linear and z(λ) jumps across a narrow λ interval). A warm start (the (z, λ) of a
  previous :class:`Scaling3D`) runs it alone.
* Bracketed outer iteration (cold start): φ'(λ) = F_A(z(λ)) − F_B(z(λ)) is decreasing (φ'' = −dᵀ∇²G⁻¹d), so
  λ is updated by Newton on φ' = 0 inside a bisection bracket [lo, hi] ⊂ [0, 1] (the endpoints tried exactly:
  λ* = 0 or 1 where one body's minimiser already lies in the other's level set), z moved by the predictor
  (dz/dλ)Δλ; z(λ) by Levenberg–Marquardt Newton on the strictly convex G_λ (μ = |∇G|/cap, a step cap, Armijo
  backtracking; the full step in the rounding regime). Once |φ'| ≤ ``LOOSE`` or the bracket is below 1e-9
  it hands over to the KKT Newton.
* Safe start by continuation in κ: the first stage at κ0 = min(κ, 2) (LogSumExp far from its max, well
  conditioned) from λ = ½ and the point of the centre segment dividing it in proportion to the bodies' sizes;
  then κ_(j+1) = 4κ_j up to κ (the ratio square-rooted where a stage fails), each stage warm-started from
  the previous one (KKT Newton, then the bracketed iteration).

Converged when |F_A − F_B| ≤ ``ftol`` and |∇G_λ|·L ≤ ``gtol`` (or at an endpoint λ ∈ {0, 1} with φ' of the
right sign); a warm start that fails is retried cold, and a cold failure raises
:class:`runtime.errors.NotConvergedError`.

Sensitivity (eq. 11, envelope theorem: ∂α*/∂θ = −λᵀ ∂g/∂θ for the constraints g = α − F ≥ 0). With body X's
pose (c, R) perturbed as c + dc, R ← exp([dω]×) R (world-frame rotation, the convention of
:mod:`runtime.barriers.barrier`), ∂F/∂c = −∇F and ∂F/∂ω = ∇F × (z − c), hence at the solution

    ∂α*/∂c_A = −λ ∇F_A,   ∂α*/∂ω_A = λ ∇F_A × (z* − c_A),   and likewise for B with 1 − λ.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray
from scipy.linalg.lapack import dgesv as _dgesv

from runtime.errors import InvalidParameterError, NonFiniteInputError, NotConvergedError
from runtime.solver.inputs import check_kappa

Array = NDArray[np.float64]

XTOL = 1e-13  # inner Newton step [m] below which z(λ) is converged (relative to the bodies' scale)
FTOL = 1e-12  # |F_A − F_B| [dimensionless] of a converged solve (with GTOL)
MAX_INNER = 60
MAX_OUTER = 80
MAX_KKT = 30
KAPPA_START = 2.0  # κ of the first continuation stage (LogSumExp far from its max: well conditioned)
KAPPA_RATIO = 4.0  # κ_(j+1)/κ_j of the continuation
LOOSE = 1e-6  # |F_A − F_B| at which the cold outer iteration hands over to the KKT Newton polish
GTOL = 1e-13  # |∇G_λ|·L [dimensionless] at which z(λ) is converged (L the bodies' length scale)
_ARMIJO = 1e-4
_ROUND = 1e-13  # relative decrease of G below which a step is taken in full (rounding regime)
_EYE = np.eye(3)


@dataclass(frozen=True)
class Scaling3D:
    """One α* solve (module docstring).

    Attributes
    ----------
    alpha : float
        α* of the padded shapes (dimensionless; subtract :func:`lse_offset3d` for α̃).
    z : (3,) array
        The minimiser z* in W [m].
    lam : float
        The multiplier λ of F_A ≤ α (that of F_B is 1 − λ).
    grad_pa, grad_wa, grad_pb, grad_wb : (3,) arrays
        ∂α*/∂c_A [1/m], ∂α*/∂ω_A (world-frame rotation) [1/rad], and the same for B.
    iterations : int
        Newton systems solved (inner iterations, summed).
    """

    alpha: float
    z: Array
    lam: float
    grad_pa: Array
    grad_wa: Array
    grad_pb: Array
    grad_wb: Array
    iterations: int


def lse_offset3d(n_faces: int, kappa: float) -> float:
    """δ = ln(N)/κ: {max_i s_i ≤ α} ⊂ {F − δ ≤ α} for a polytope of N faces (module docstring)."""
    if isinstance(n_faces, bool) or not isinstance(n_faces, int) or n_faces < 4:
        raise InvalidParameterError("a polytope has at least 4 faces", n_faces=n_faces)
    return math.log(n_faces) / check_kappa(kappa)


def face_rows(normals: Array, offsets: Array) -> Array:
    """Body-frame rows w_i = n_i / b_i (N, 3) [1/m] of {x : n_i·x ≤ b_i} (b_i > 0: centroid inside).

    Raises
    ------
    InvalidParameterError
        Shapes that do not match, or an offset not > 0.
    NonFiniteInputError
        NaN or inf in the data.
    """
    n, b = np.asarray(normals, dtype=float), np.asarray(offsets, dtype=float)
    if n.ndim != 2 or n.shape[1] != 3 or b.shape != (n.shape[0],) or n.shape[0] < 4:
        raise InvalidParameterError("normals must be (N, 3) and offsets (N,), N >= 4",
                                    normals=n.shape, offsets=b.shape)
    if not (np.isfinite(n).all() and np.isfinite(b).all()):
        raise NonFiniteInputError("polytope normals or offsets hold NaN or inf")
    if not (b > 0).all():
        raise InvalidParameterError("every face offset must be > 0 (the centroid inside)", offsets=b.tolist())
    rows: Array = n / b[:, None]
    return rows


class _Lse:
    """F, ∇F and ∇²F of one body at z (world rows W = w_i in W, centre c)."""

    def __init__(self, rows: Array, centre: Array, kappa: float) -> None:
        self.w, self.c, self.k = rows, centre, kappa
        self._wc = rows @ centre
        self._wt = rows.T.copy()

    def eval(self, z: Array) -> tuple[float, Array, Array]:
        s = self.w @ z - self._wc
        m = float(s.max())
        e = np.exp(self.k * (s - m))
        tot = float(e.sum())
        p = e * (1.0 / tot)
        g = p @ self.w
        d = self.w - g
        hess = (self._wt * (p * self.k)) @ d  # κ Σ p_i (w_i − ∇F)(w_i − ∇F)ᵀ (Σ p_i (w_i − ∇F) = 0)
        return m + math.log(tot) / self.k, g, hess

    def value(self, z: Array) -> float:
        s = self.w @ z - self._wc
        m = float(s.max())
        return m + math.log(float(np.exp(self.k * (s - m)).sum())) / self.k


class MinScaling3D:
    """α* of two LogSumExp-padded polytopes and its pose gradient (module docstring).

    Parameters
    ----------
    xtol, ftol, gtol : float
        Tolerances, > 0: of the inner step (relative to the bodies' length scale L), of |F_A − F_B|, and of
        |∇G_λ|·L.
    """

    def __init__(self, xtol: float = XTOL, ftol: float = FTOL, gtol: float = GTOL) -> None:
        if not (xtol > 0 and ftol > 0 and gtol > 0):
            raise InvalidParameterError("tolerances must be > 0", xtol=xtol, ftol=ftol, gtol=gtol)
        self.xtol, self.ftol, self.gtol = float(xtol), float(ftol), float(gtol)

    def solve(self, rows_a: Array, centre_a: Array, rows_b: Array, centre_b: Array, kappa: float,
              warm: Scaling3D | None = None) -> Scaling3D:
        """α* of bodies A and B given their world face rows (N, 3) [1/m] and centroids (3,) [m].

        Raises
        ------
        NonFiniteInputError
            NaN or inf in the input.
        NotConvergedError
            Neither the warm nor the cold start converged.
        """
        k = check_kappa(kappa)
        ca, cb = np.asarray(centre_a, dtype=float), np.asarray(centre_b, dtype=float)
        if not all(np.isfinite(x).all() for x in (rows_a, rows_b, ca, cb)):
            raise NonFiniteInputError("alpha* input holds NaN or inf")
        ra = 1.0 / float(np.abs(rows_a).sum(axis=1).max())  # a length scale of A (≤ its inradius) [m]
        rb = 1.0 / float(np.abs(rows_b).sum(axis=1).max())
        cap = 4.0 * (ra + rb) + float(np.linalg.norm(ca - cb))  # step cap [m]
        scale = ra + rb
        xtol = self.xtol * scale
        out = None
        if warm is not None:
            out = self._run(_Lse(rows_a, ca, k), _Lse(rows_b, cb, k), warm.z.copy(), warm.lam, cap, xtol,
                            scale, True)
        if out is None:  # safe start: κ continuation from a smooth κ0, each stage warm-started
            kj = min(k, KAPPA_START)
            out = self._run(_Lse(rows_a, ca, kj), _Lse(rows_b, cb, kj), ca + ra / scale * (cb - ca), 0.5,
                            cap, xtol, scale, False)
            ratio, count = KAPPA_RATIO, 0 if out is None else out.iterations
            while out is not None and kj < k:
                kn = min(k, kj * ratio)
                fa, fb = _Lse(rows_a, ca, kn), _Lse(rows_b, cb, kn)
                nxt = self._run(fa, fb, out.z.copy(), out.lam, cap, xtol, scale, True)
                if nxt is None:
                    nxt = self._run(fa, fb, out.z.copy(), out.lam, cap, xtol, scale, False)
                if nxt is None and ratio > 1.1:
                    ratio = math.sqrt(ratio)  # a smaller κ step from the same stage
                    continue
                out, kj = nxt, kn
                count += 0 if out is None else out.iterations
            if out is not None:
                out = replace(out, iterations=count)  # every stage's Newton systems
        if out is None:
            raise NotConvergedError("the 3D alpha* solve did not converge", centre_a=ca.tolist(),
                                    centre_b=cb.tolist(), kappa=k)
        return out

    def _inner(self, fa: _Lse, fb: _Lse, z: Array, lam: float, cap: float, xtol: float, scale: float
               ) -> tuple[Array, tuple[float, Array, Array], tuple[float, Array, Array], Array, int] | None:
        """z(λ) by damped Newton on G_λ; (z, F_A terms, F_B terms, ∇²G, iterations) or None."""
        for it in range(1, MAX_INNER + 1):
            ea, eb = fa.eval(z), fb.eval(z)
            g = lam * ea[1] + (1.0 - lam) * eb[1]
            gn = float(np.linalg.norm(g))
            # Levenberg–Marquardt: μ = |∇G|/cap bounds the step in LogSumExp's flat directions by the cap, and
            # vanishes at the solution (local quadratic convergence where ∇²G is well conditioned)
            hess = lam * ea[2] + (1.0 - lam) * eb[2] + (gn / cap) * _EYE
            if gn * scale <= self.gtol:
                return z, ea, eb, hess, it
            try:
                step = -np.linalg.solve(hess, g)
            except np.linalg.LinAlgError:
                return None
            size = float(np.linalg.norm(step))
            if not math.isfinite(size):
                return None
            if size <= xtol:
                return z + step, ea, eb, hess, it
            if size > cap:
                step *= cap / size
            g0 = lam * ea[0] + (1.0 - lam) * eb[0]
            slope = float(g @ step)
            t = 1.0
            # Armijo backtracking on the strictly convex G_λ, except where the predicted decrease is below
            # the rounding of G (the local regime: the full Newton step)
            while -slope > _ROUND * (1.0 + abs(g0)):
                gt = lam * fa.value(z + t * step) + (1.0 - lam) * fb.value(z + t * step)
                if gt <= g0 + _ARMIJO * t * slope:
                    break
                t *= 0.5
                if t < 1e-12:
                    return None
            z = z + t * step
        return None

    def _run(self, fa: _Lse, fb: _Lse, z: Array, lam: float, cap: float, xtol: float, scale: float,
             warm: bool) -> Scaling3D | None:
        """Warm: the joint KKT Newton alone; cold: the bracketed outer iteration, then the KKT polish."""
        if warm:
            return self._kkt(fa, fb, z, lam, scale, 0)
        lo, hi, tried = 0.0, 1.0, set()
        total, last = 0, None
        for _ in range(MAX_OUTER):
            res = self._inner(fa, fb, z, lam, cap, xtol, scale)
            if res is None:  # z(λ) not found (a flat valley of G_λ near λ*): polish from the last one
                return None if last is None else self._kkt(fa, fb, *last, scale, total)
            z, ea, eb, hess, it = res
            last = (z, lam)
            total += it
            r = ea[0] - eb[0]  # φ'(λ)
            if abs(r) <= self.ftol or (lam == 0.0 and r <= 0.0) or (lam == 1.0 and r >= 0.0):
                return _result(z, lam, ea, eb, fa, fb, total)
            if abs(r) <= LOOSE or hi - lo <= 1e-9:  # λ* is bracketed: z(λ) may be ill-conditioned here
                return self._kkt(fa, fb, z, lam, scale, total)
            if r > 0:
                lo = lam
            else:
                hi = lam
            d = ea[1] - eb[1]
            dz = _solve_or_none(hess, d)  # −dz/dλ; None where ∇²G_λ is singular (λ at a bound, one face
            q = float(d @ dz) if dz is not None else math.nan  # of a LogSumExp dominant): then bisect
            new = lam + r / q if q > 0 else math.nan  # q = −φ'' > 0
            if not lo < new < hi:
                if new <= lo and lo == 0.0 and 0.0 not in tried:
                    new = 0.0
                elif new >= hi and hi == 1.0 and 1.0 not in tried:
                    new = 1.0
                else:
                    new = 0.5 * (lo + hi)
            tried.add(new)
            if dz is not None:
                z = z - dz * (new - lam)
            lam = new
        return None

    def _kkt(self, fa: _Lse, fb: _Lse, z: Array, lam: float, scale: float, total: int) -> Scaling3D | None:
        """Newton on the KKT system R = (λ∇F_A + (1 − λ)∇F_B, F_A − F_B) = 0 in (z, λ), α = G_λ, with a
        backtracking line search on |R| (R's first part scaled by L) and λ kept in [0, 1]."""
        ea, eb = fa.eval(z), fb.eval(z)
        g = lam * ea[1] + (1.0 - lam) * eb[1]
        merit = _merit(g, ea[0] - eb[0], scale)
        kkt, rhs = np.zeros((4, 4)), np.zeros(4)
        for _ in range(MAX_KKT):
            r = ea[0] - eb[0]
            total += 1
            if abs(r) <= self.ftol and math.sqrt(float(g @ g)) * scale <= self.gtol:
                return _result(z, lam, ea, eb, fa, fb, total)
            d = ea[1] - eb[1]
            kkt[:3, :3] = lam * ea[2] + (1.0 - lam) * eb[2]
            kkt[:3, 3] = d
            kkt[3, :3] = d
            rhs[:3], rhs[3] = g, r
            _, _, step, info = _dgesv(kkt, rhs)
            if info != 0 or not np.isfinite(step).all():
                return None
            t = 1.0
            while t >= 1.0 / 64:
                lt = min(max(lam - t * step[3], 0.0), 1.0)
                zt = z - t * step[:3]
                ta, tb = fa.eval(zt), fb.eval(zt)
                gt = lt * ta[1] + (1.0 - lt) * tb[1]
                mt = _merit(gt, ta[0] - tb[0], scale)
                if mt < merit or mt <= self.gtol:
                    break
                t *= 0.5
            else:
                return None
            z, lam, ea, eb, g, merit = zt, lt, ta, tb, gt, mt
        return None


def _solve_or_none(a: Array, b: Array) -> Array | None:
    """a⁻¹b, or None where a is singular or the solution is not finite."""
    try:
        x = np.asarray(np.linalg.solve(a, b), dtype=np.float64)
    except np.linalg.LinAlgError:
        return None
    return x if np.isfinite(x).all() else None


def _merit(g: Array, r: float, scale: float) -> float:
    """|R|: the KKT residual (∇G_λ = g, F_A − F_B = r), stationarity scaled by L (dimensionless)."""
    return math.sqrt(float(g @ g) * scale * scale + r * r)


def _result(z: Array, lam: float, ea: tuple[float, Array, Array], eb: tuple[float, Array, Array],
            fa: _Lse, fb: _Lse, iterations: int) -> Scaling3D:
    ga, gb = lam * ea[1], (1.0 - lam) * eb[1]
    return Scaling3D(lam * ea[0] + (1.0 - lam) * eb[0], z, lam, -ga, _cross(ga, z - fa.c), -gb,
                     _cross(gb, z - fb.c), iterations)


def _cross(a: Array, b: Array) -> Array:
    """a × b of two 3-vectors (np.cross costs ~50 µs a call on this path)."""
    a0, a1, a2 = a.tolist()
    b0, b1, b2 = b.tolist()
    return np.array((a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0))
