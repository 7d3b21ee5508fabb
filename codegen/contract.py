"""The one C↔Python contract of the hand-written drivers: argument and result structs, the status enum, the
flag bits and the driver signatures, as plain data.

:mod:`codegen.contract_emit` turns this into ``<model>_contract.h`` (what the drivers in ``csrc/`` include),
``<model>_contract.c`` (the layout table the library reports as compiled) and the manifest's ``contract``
section, from which :mod:`runtime.native.contract` builds its ctypes structures and checks them at load.
Adding a driver touches this file and its C source only.

Units and frames of each field are documented here once; the C headers and the manifest repeat the docs.
"""

from __future__ import annotations

from dataclasses import dataclass, field

#: Scalar C types a field or an argument may have. Pointers are passed as addresses (``c_void_p``).
SCALARS = ("double", "int")
POINTERS = ("const double *", "double *", "const int *", "int *", "const char *", "long long *")


@dataclass(frozen=True)
class Field:
    """One struct member: ``ctype name[count]``; ``target`` names the contract struct a pointer points to."""

    name: str
    ctype: str
    count: int = 1
    doc: str = ""
    target: str | None = None


@dataclass(frozen=True)
class Struct:
    """A driver struct. ``packed_doubles``: every field is a double, so the struct is also a view of a
    ``double[n]`` buffer (the packed legacy entry points write through it; C checks this at compile time)."""

    name: str
    doc: str
    fields: tuple[Field, ...]
    packed_doubles: bool = False


@dataclass(frozen=True)
class Status:
    """One return code. ``error`` names the class in :mod:`runtime.errors` the runtime raises for it;
    ``subcodes`` marks a range base: the code returned is ``code - subcode`` for a :data:`SHAPE_CODES`
    entry."""

    name: str
    code: int
    error: str
    message: str
    subcodes: bool = False


@dataclass(frozen=True)
class Flag:
    name: str
    bit: int
    doc: str


@dataclass(frozen=True)
class Driver:
    """A hand-written entry point ``<model>_<name>`` (exported): return type and (name, C type) arguments."""

    name: str
    restype: str
    args: tuple[tuple[str, str], ...] = field(default_factory=tuple)
    doc: str = ""


def _d(name: str, doc: str, count: int = 1) -> Field:
    return Field(name, "double", count, doc)


def _i(name: str, doc: str) -> Field:
    return Field(name, "int", 1, doc)


def _p(name: str, ctype: str, doc: str, target: str | None = None) -> Field:
    return Field(name, ctype, 1, doc, target)


_MS_SOLUTION = (
    _d("alpha", "alpha* (dimensionless, eq. 8)"),
    _d("z", "optimal point z* [m], common frame", 2),
    _d("lam", "multiplier lambda_A* in (0, 1) (eq. 10a)"),
    _d("iterations", "Newton iterations, all phases (integral value)"),
    _d("residual", "final scaled KKT residual"),
    _d("flags", "FLAG_* bits (integral value)"),
)

STRUCTS: tuple[Struct, ...] = (
    Struct("ms_result", "One alpha* solve (paper problem 8); alpha, z, lam contiguous: a warm start may "
           "alias z.",
           _MS_SOLUTION, packed_doubles=True),
    Struct("ms_args", "min_scaling_pp with every argument in one struct: one pointer to marshal.", (
        _p("va", "const double *", "polygon A, (na, 2) row-major [m]"),
        _p("vb", "const double *", "polygon B, (nb, 2) row-major [m]"),
        _p("warm", "const double *", "(z_x, z_y, lambda_A) of a previous solve, or NULL"),
        _p("out", "double *", "the result", target="ms_result"),
        _p("grad_a", "double *", "d alpha / d va, (na, 2), or NULL"),
        _p("grad_b", "double *", "d alpha / d vb, (nb, 2), or NULL"),
        _p("dz_a", "double *", "d z / d va, (2, na, 2) row-major, or NULL"),
        _p("dz_b", "double *", "d z / d vb, (2, nb, 2) row-major, or NULL"),
        _p("dlam_a", "double *", "d lambda_A / d va (eq. 12), (na, 2), or NULL: with dz_a/dz_b, the "
           "first-order prediction of the next solve's warm start"),
        _p("dlam_b", "double *", "d lambda_A / d vb (eq. 12), (nb, 2), or NULL"),
        _d("kappa", "LogSumExp sharpness of eq. 23 (> 0)"),
        _d("tol", "scaled KKT tolerance"),
        _i("na", "vertex count of A, 3 <= na <= N_MAX"),
        _i("nb", "vertex count of B, 3 <= nb <= N_MAX"),
        _i("max_iter", "Newton iteration cap per phase"),
    )),
    Struct("dp3d_result", "One 3D pipeline evaluation: the alpha* solve of the projected hulls and their "
           "sizes (z in the projection-plane coordinates of W_R_P(v_rel)).",
           (*_MS_SOLUTION, _d("n_hull_a", "hull size of A (integral value)"),
            _d("n_hull_b", "hull size of B (integral value)")), packed_doubles=True),
    Struct("dp3d_args", "3D directional projection pipeline (eqs. 32-36, 46) in one call.", (
        _p("qa", "const double *", "body-frame vertices of A about its centroid, (ka, 3) row-major [m]"),
        _p("qb", "const double *", "body-frame vertices of B about its centroid, (kb, 3) row-major [m]"),
        _p("state", "const double *", "(27): r_a (3), rot_a (9, row-major), r_b (3), rot_b (9), v_rel (3)"),
        _p("warm", "const double *", "(z_x, z_y, lambda_A) or NULL; may alias &out->z"),
        _p("out", "double *", "the result (written after the solve)", target="dp3d_result"),
        _p("grad", "double *", "(18) d alpha / d (r_a, omega_a, v_a, r_b, omega_b, v_b), or NULL"),
        _p("hull_a", "int *", "exact hull vertex indices into qa, CCW (ka ints), or NULL"),
        _p("hull_b", "int *", "exact hull vertex indices into qb, CCW (kb ints), or NULL"),
        _d("kappa", "LogSumExp sharpness (> 0)"),
        _d("tol", "scaled KKT tolerance"),
        _d("hull_tol", "merge tolerance of the hull2d outline (>= 0)"),
        _i("ka", "vertex count of A, 4 <= ka <= K_MAX"),
        _i("kb", "vertex count of B, 4 <= kb <= K_MAX"),
        _i("max_iter", "Newton iteration cap per phase"),
        _i("padding", "LogSumExp padding: 0 uniform (paper eq. 23), 1 edge-length-weighted"),
    )),
    Struct("distance2d_result", "Exact distance between two convex polygons (world frame).", (
        _d("d_min", "minimum distance [m], 0 when overlapping"),
        _d("witness_a", "closest point on A [m], 0 when overlapping", 2),
        _d("witness_b", "closest point on B [m], 0 when overlapping", 2),
        _d("overlap", "1.0 iff the closed polygons intersect"),
    ), packed_doubles=True),
    Struct("dp2d_result", "One 2D pipeline evaluation (eqs. 36-38, 42).", (
        _d("h", "alpha - alpha0 (eq. 36)"),
        _d("alpha", "alpha of eq. 42 (smoothed centre distance)"),
        _d("alpha0", "eq. 37 or the constant"),
        _d("alpha0_dot", "analytic (witness points) or eq. 38 [1/s]"),
        _d("d_min", "exact polygon distance [m]"),
        _d("active", "1.0 iff <x_rel, v_rel> <= 0 and |v_rel| >= v_floor"),
        _d("overlap", "1.0 iff the closed polygons intersect"),
        _d("speed", "|v_rel| [m/s]"),
        _d("witness_a", "witness point on A [m], 0 when overlapping", 2),
        _d("witness_b", "witness point on B [m], 0 when overlapping", 2),
        _d("grad_a", "d alpha / d (p, theta, v) of A, 0 when inactive", 5),
        _d("grad_b", "d alpha / d (p, theta, v) of B, 0 when inactive", 5),
    ), packed_doubles=True),
    Struct("dp2d_args", "2D directional projection pipeline in one call.", (
        _p("va", "const double *", "body-frame vertices of A, (N_MAX, 2), CCW, padded by repeating the last"),
        _p("vb", "const double *", "body-frame vertices of B, (N_MAX, 2), CCW, padded by repeating the last"),
        _p("ma", "const double *", "(N_MAX) vertex mask of A: 1.0 real vertex, 0.0 padding"),
        _p("mb", "const double *", "(N_MAX) vertex mask of B"),
        _p("state", "const double *", "(12): p_A (2), theta_A, v_A (2), omega_A, p_B (2), theta_B, v_B (2), "
           "omega_B [m, rad, m/s, rad/s]"),
        _p("out", "double *", "the result", target="dp2d_result"),
        _d("v_floor", "minimum |v_rel| [m/s] for the constraint to be active (> 0)"),
        _d("eps", "smoothing of the centre distance in eq. 42 [m] (> 0)"),
        _d("tau", "alpha0 = exp(-tau d_min) + delta (alpha0_mode 0, eq. 37) [1/m]"),
        _d("delta", "offset of eq. 37"),
        _d("alpha0_const", "alpha0 (alpha0_mode 1; its rate is 0)"),
        _d("fd_step", "Delta [s] of eq. 38 (rate_mode 1)"),
        _i("na", "real vertex count of A, 3 <= na <= N_MAX"),
        _i("nb", "real vertex count of B, 3 <= nb <= N_MAX"),
        _i("alpha0_mode", "0 schedule of eq. 37, 1 constant"),
        _i("rate_mode", "0 analytic alpha0_dot from the witness points, 1 eq. 38"),
        _i("grad_mode", "0 gradients only when active, 1 also where eq. 36 is off (|v_rel| >= v_floor)"),
    )),
    Struct("step2d_result", "One control step of step2d_call (the whole CBF-QP step, issue 12 item 3).", (
        _d("u", "applied input (first m entries)", 4),
        _d("u_ref", "the reference input as received (first m entries)", 4),
        _d("link", "index into runtime.control.records.STATUSES of the link that delivered u"),
        _d("max_violation", "largest remaining violation of a sent row at u [1/s]"),
        _d("n_rows", "rows sent to the QP (integral value)"),
        _d("solves", "KKT systems solved by the exact QP (integral value)"),
        _d("hard_failure", "1.0 iff the hard QP did not deliver (relaxed or brake)"),
        _d("failed", "obstacle whose barrier or rates were rejected, -1 otherwise"),
        _d("t_barrier", "seconds in the barrier evaluations and Lie derivatives"),
        _d("t_qp", "seconds in the rows and the fallback chain"),
    ), packed_doubles=True),
    Struct("step2d_rows", "The obstacles' rows of a step2d_call, one array per StepRecord entry (first k "
           "entries; lg: (k, m) row-major in the first k*m).", (
        _d("h", "alpha - alpha0 (eq. 36); +inf below the speed floor", 6),
        _d("alpha", "alpha of eq. 42; +inf below the speed floor", 6),
        _d("alpha0", "eq. 37 or the constant", 6),
        _d("alpha0_dot", "[1/s]", 6),
        _d("d_min", "exact polygon distance [m]", 6),
        _d("active", "1.0 iff the row constrains u (eq. 36 trigger or the latch, and the speed floor)", 6),
        _d("lf", "L_f h (eq. 40, alpha0_dot included) [1/s], 0 when inactive", 6),
        _d("slack", "relaxation the applied u needs [1/s] (relaxed link only, else 0)", 6),
        _d("lg", "L_g h [1/s per input unit], 0 when inactive", 24),
    ), packed_doubles=True),
    Struct("step2d_args", "The whole CBF-QP control step of a planar body among k obstacles in one call "
           "(csrc/step2d.c: barriers, Lie derivatives, rows of eq. 41, fallback chain, exact dense QP).", (
        _p("bars", "const double *", "k dp2d_args, one per obstacle (their state and out are not used)",
           target="dp2d_args"),
        _p("x", "const double *", "inputs: u_ref (m), u_brake (m), A's p (2), theta, v (2), drift (5), input "
           "matrix (5 x m row-major), then 13 per obstacle: p_B (2), theta_B, v_B (2), omega_B, omega_A, "
           "drift of B (5), couple flag (csrc/step2d.c)"),
        _p("weights", "const double *", "W of |u - u_ref|^2_W, (m, m) row-major, SPD"),
        _p("lo", "const double *", "input lower bounds (m)"),
        _p("hi", "const double *", "input upper bounds (m)"),
        _p("out", "double *", "the step", target="step2d_result"),
        _p("rows", "double *", "the obstacles' rows", target="step2d_rows"),
        _p("imposed", "double *", "(k) or NULL: state of the trigger (runtime/barriers/trigger.py): in, "
           "nonzero where obstacle j's row was imposed at the previous step (read when latch = 1); out, "
           "0 not imposed, 1 imposed by eq. 36, 2 imposed by the latch alone"),
        _d("release_cosine", "latch release: the centroid cosine of eq. 36 must exceed this (latch = 1)"),
        _d("release_speed", "latch release: the d_min rate must exceed this [m/s] (latch = 1)"),
        _d("gamma", "linear class-K gain of eq. 41 [1/s] (> 0)"),
        _d("rho1", "linear slack weight of the relaxed QP (>= 0)"),
        _d("rho2", "quadratic slack weight of the relaxed QP (>= 0)"),
        _d("lg_floor", "|L_g h| below which a row has no control authority"),
        _d("accept_tol", "largest normalised row violation accepted from the hard QP [input units]"),
        _i("m", "inputs, 1 <= m <= 4"),
        _i("k", "obstacles, 1 <= k <= 6"),
        _i("has_brake", "1: u_brake is the last link; 0: an exhausted chain returns STEP2D_INFEASIBLE"),
        _i("shortcut", "1: u_ref is returned when it satisfies every row and the box"),
        _i("latch", "0: eq. 36 trigger; 1: the latched trigger (runtime/barriers/trigger.py)"),
    )),
    Struct("backup2d_result", "Outcome of a backup2d_call (csrc/backup2d.c).", (
        _d("phase", "1 or 2: a plan after u_qp certified, 3: a backup started now, 0: none certified"),
        _d("policy", "index into policies of the certified plan, -1 if none"),
        _d("candidates", "plans tried (integral value)"),
        _d("t_total", "seconds in the call"),
    ), packed_doubles=True),
    Struct("backup2d_args", "Certification of unicycle backup plans against predicted obstacle motion "
           "(csrc/backup2d.c; the kernel of sims/mobile/gatekeeper.py).", (
        _p("s", "const double *", "robot state (4): x, y [m], theta [rad], v [m/s], world frame W"),
        _p("u_qp", "const double *", "the CBF-QP input (2): turn rate [rad/s], acceleration [m/s^2]"),
        _p("lo", "const double *", "input lower bounds (2)"),
        _p("hi", "const double *", "input upper bounds (2)"),
        _p("half_a", "const double *", "robot half length and half width (2) [m]"),
        _p("policies", "const double *", "(n_policies, 3): turn rate c [rad/s], turn time [s], speed target "
           "[m/s] (sims/mobile/backup.py family)"),
        _p("order", "const int *", "(n_policies) policy indices in the order they are tried"),
        _p("obstacles", "const double *", "(k, 6): x, y [m], heading [rad], velocity (2) [m/s] to predict "
           "with, heading rate [rad/s]"),
        _p("obstacle_half", "const double *", "(k, 2) half length and half width [m]"),
        _p("pred", "double *", "scratch (k, T, 3): the predicted poses at the T checked samples"),
        _p("plan", "double *", "(n, 2) out: the certified plan's inputs (first = the next step's)"),
        _p("out", "double *", "the outcome", target="backup2d_result"),
        _d("dt", "control step [s] (> 0)"),
        _d("dt_check", "time between checked samples, stride * dt [s]"),
        _d("r_a", "robot circumradius |half_a| [m]"),
        _d("margin", "clearance a plan must keep [m] (>= 0)"),
        _d("velocity_uncertainty", "epsilon >= 0: prediction trusted within epsilon |v_B| t"),
        _i("n", "plan length in steps (>= 1)"),
        _i("stride", "samples between checked ones (>= 1)"),
        _i("k", "obstacles, 1 <= k <= 8"),
        _i("n_policies", "policies (>= 1)"),
        _i("n_quick", "policies of phase 1 (0 <= n_quick <= n_policies)"),
    )),
)

#: Shape input codes (name, code, error class, message); a driver returns SHAPE_A - code or SHAPE_B - code.
SHAPE_CODES: tuple[tuple[str, int, str, str], ...] = (
    ("TOO_FEW", 1, "DegeneratePolygonError", "fewer than 3 vertices"),
    ("TOO_MANY", 2, "TooManyVerticesError", "more vertices than the generated code supports (n_max)"),
    ("NONFINITE", 3, "NonFiniteInputError", "NaN or inf in the shape"),
    ("DEGENERATE", 4, "DegeneratePolygonError", "duplicate or collinear vertices, or zero area"),
    ("NONCONVEX", 5, "NonConvexPolygonError",
     "vertices do not form a convex polygon (in either orientation)"),
    ("NOT_PD", 6, "GeometryError", "ellipse matrix P is not symmetric positive definite"),
)

_STALE = "GeneratedCodeStale"
STATUSES: tuple[Status, ...] = (
    Status("OK", 0, "", "success"),
    # > 0: the alpha* solver did not converge (its result is still written)
    Status("MAX_ITER", 1, "NotConvergedError", "the alpha* solver did not converge: iteration cap"),
    Status("LINE_SEARCH_FAILED", 2, "NotConvergedError", "the alpha* solver did not converge: line search"),
    Status("NON_FINITE", 3, "NotConvergedError", "the alpha* solver did not converge: non-finite iterate"),
    # < 0: the input or the set-up was rejected before solving
    Status("BAD_KAPPA", -1, "InvalidParameterError", "kappa must be positive and finite"),
    Status("WORKSPACE", -2, _STALE, "generated work sizes exceed the compiled buffers; "
           "run `make generate && make build`"),
    Status("MISSING", -3, _STALE, "a generated function this driver needs was not generated; "
           "run `make generate && make build`"),
    Status("SHAPE_A", -10, "GeometryError", "shape A", subcodes=True),
    Status("SHAPE_B", -20, "GeometryError", "shape B", subcodes=True),
    Status("DP2D_BAD_COUNT", -30, _STALE, "2D pipeline: vertex count outside [3, N_MAX]; "
           "run `make generate && make build`"),
    Status("DP2D_NONFINITE", -31, "NonFiniteInputError", "CBF state holds NaN or inf"),
    Status("DP2D_BAD_MODE", -32, _STALE, "2D pipeline: alpha0_mode or rate_mode out of range; "
           "run `make generate && make build`"),
    Status("DP2D_SEG2D_STATUS", -33, "ProjectionError", "generated seg2d returned an error status"),
    Status("DP2D_ALPHA_NONFINITE", -34, "ProjectionError", "generated seg2d returned a non-finite alpha"),
    Status("DP3D_BAD_COUNT", -40, "GeometryError", "3D pipeline: vertex count outside [4, K_MAX]"),
    Status("DP3D_NONFINITE", -41, "NonFiniteInputError",
           "non-finite pose, vertex or velocity reached the C pipeline (or v_rel = 0)"),
    Status("DP3D_HULL_DEGENERATE", -42, "DegeneratePolygonError",
           "a projected hull has fewer than 3 vertices (flat polytope?)"),
    Status("DP3D_HULL_TOO_MANY", -43, "TooManyVerticesError",
           "a projected hull has more vertices than n_max; regenerate with `python -m codegen --n-max N` "
           "and rebuild"),
    Status("DP3D_BAD_ROTATION", -44, "InvalidParameterError",
           "rot_a or rot_b is not a proper rotation matrix to 1e-6 (RR^T = I, det R = +1)"),
    Status("DP3D_BAD_PADDING", -45, "InvalidParameterError", "3D pipeline: padding must be 0 (uniform) or "
           "1 (weighted)"),
    Status("HULL2D_BAD_COUNT", -50, "InvalidParameterError", "hull2d: point count outside [1, HULL2D_MAX]"),
    Status("HULL2D_NONFINITE", -51, "NonFiniteInputError", "hull2d: NaN or inf coordinate"),
    Status("HULL2D_BAD_TOL", -52, "InvalidParameterError", "hull2d: rel_tol must be finite and >= 0"),
    Status("STEP2D_BAD_SIZE", -60, "InvalidParameterError", "control step: m outside [1, 4] or k outside "
           "[1, 6], or the latch without its state array"),
    Status("STEP2D_NONFINITE", -61, "NonFiniteInputError", "control step: u_ref or a state rate or input "
           "matrix holds NaN or inf"),
    Status("STEP2D_ROW_NONFINITE", -62, "NonFiniteInputError", "non-finite CBF row (-Gamma(h) - L_f h or "
           "L_g h)"),
    Status("STEP2D_INFEASIBLE", -63, "QpInfeasibleError", "no input satisfies the CBF rows (QP and slack "
           "relaxation failed, or a violated row has no control authority) and no braking input was given; "
           "pass u_brake"),
    Status("STEP2D_BRAKE_NONFINITE", -64, "NonFiniteInputError", "u_brake must be finite (the last link of "
           "the fallback chain)"),
    Status("BACKUP2D_BAD_SIZE", -70, "InvalidParameterError", "backup certification: n, stride, k (1 to 8), "
           "the policy count, n_quick or an order entry out of range"),
    Status("BACKUP2D_NONFINITE", -71, "NonFiniteInputError", "backup certification: NaN or inf in the "
           "state, u_qp or an obstacle"),
    Status("STEP2D_STATE_TOO_LARGE", -65, "NonFiniteInputError", "the state is too large: d_min, alpha0 or "
           "its rate is not finite"),
)

FLAGS: tuple[Flag, ...] = (
    Flag("WARM", 1, "warm start used"),
    Flag("COLD_RESTART", 2, "warm start failed, restarted cold"),
    Flag("DUAL_FALLBACK", 4, "Newton failed, dual bracketing fallback taken"),
    Flag("BOUNDARY", 8, "dual fallback ended at a boundary lambda"),
    Flag("FALLBACK_NOT_PORTED", 16, "a reference port (bench/casadi_vm.py) stopped where the C driver takes "
         "its dual fallback; never set by C"),
    Flag("SEGMENT_RESTART", 32, "polygons: Newton from the hard-max start failed, restarted on the centre "
         "segment (with kappa continuation)"),
)

_P, _I, _D = "const double *", "int", "double"
_W = "double *"
DRIVERS: tuple[Driver, ...] = (
    Driver("min_scaling_pp", "int", (("va", _P), ("na", _I), ("vb", _P), ("nb", _I), ("kappa", _D),
           ("warm", _P), ("max_iter", _I), ("tol", _D), ("out", _W), ("grad_a", _W), ("grad_b", _W),
           ("dz_a", _W), ("dz_b", _W)), "alpha* of two LSE-padded polygons; out: ms_result as double[7]"),
    Driver("min_scaling_pp_call", "int", (("a", "const ms_args *"),), "min_scaling_pp on one struct"),
    Driver("min_scaling_pe", "int", (("va", _P), ("na", _I), ("ell_b", _P), ("kappa", _D), ("warm", _P),
           ("max_iter", _I), ("tol", _D), ("out", _W), ("grad_a", _W), ("grad_b", _W), ("dz_a", _W),
           ("dz_b", _W)), "alpha* of a polygon and an ellipse (c_x, c_y, P11, P12, P22)"),
    Driver("min_scaling_ee", "int", (("ell_a", _P), ("ell_b", _P), ("kappa", _D), ("warm", _P),
           ("max_iter", _I), ("tol", _D), ("out", _W), ("grad_a", _W), ("grad_b", _W), ("dz_a", _W),
           ("dz_b", _W)), "alpha* of two ellipses"),
    Driver("min_scaling_pp_batch", "int", (("n_pairs", _I), ("va", _P), ("na", "const int *"),
           ("stride_a", _I), ("vb", _P), ("nb", "const int *"), ("stride_b", _I), ("kappa", _D),
           ("max_iter", _I), ("tol", _D), ("out", _W), ("status", "int *"), ("grad_a", _W), ("grad_b", _W)),
           "many polygon pairs (cold starts); returns the failure count"),
    Driver("min_scaling_pp_kkt_sensitivity", "int", (("va", _P), ("na", _I), ("vb", _P), ("nb", _I),
           ("kappa", _D), ("zl", _P), ("grad_a", _W), ("grad_b", _W), ("dz_a", _W), ("dz_b", _W)),
           "gradients from the KKT system (eqs. 11-13) at a given (z, lambda): for tests"),
    Driver("check_polygon", "int", (("v", _P), ("n", _I)), "0 or a SHAPE code"),
    Driver("hull2d", "int", (("pts", _P), ("n", _I), ("rel_tol", _D), ("idx_out", "int *"),
           ("keep_out", "int *")),
           "exact convex hull size (>= 1) and the outline's kept edges (keep_out, or NULL), or "
           "HULL2D_BAD_COUNT / HULL2D_NONFINITE / HULL2D_BAD_TOL"),
    Driver("dp3d_call", "int", (("a", "const dp3d_args *"),), "3D pipeline on one struct"),
    Driver("dp2d_call", "int", (("a", "const dp2d_args *"),), "2D pipeline on one struct"),
    Driver("step2d_call", "int", (("a", "const step2d_args *"),), "the whole 2D CBF-QP control step on one "
           "struct"),
    Driver("backup2d_call", "int", (("a", "const backup2d_args *"),), "certify unicycle backup plans (the "
           "gatekeeper's three phases) on one struct"),
    Driver("poly_distance2d", "int", (("a", _P), ("na", _I), ("b", _P), ("nb", _I),
           ("out", "distance2d_result *")), "exact distance of two convex CCW polygons"),
    Driver("workspace_check", "int", (), "0, or WORKSPACE if a generated function needs more work memory "
           "than the compiled buffers: call once at load"),
)


def validate() -> None:
    """Names unique, codes unique (ranges included), flag bits distinct powers of two, types known."""
    seen: dict[int, str] = {}
    for s in STATUSES:
        codes = [s.code - c for _, c, _, _ in SHAPE_CODES] if s.subcodes else [s.code]
        for c in codes:
            if c in seen:
                raise ValueError(f"status code {c} of {s.name} collides with {seen[c]}")
            seen[c] = s.name
    if len({s.name for s in STATUSES}) != len(STATUSES):
        raise ValueError("duplicate status name")
    bits = [f.bit for f in FLAGS]
    if len(set(bits)) != len(bits) or any(b <= 0 or b & (b - 1) for b in bits):
        raise ValueError(f"flag bits must be distinct powers of two: {bits}")
    names = {s.name for s in STRUCTS}
    for s in STRUCTS:
        for f in s.fields:
            if f.ctype not in SCALARS + POINTERS or f.count < 1:
                raise ValueError(f"{s.name}.{f.name}: unsupported type {f.ctype!r}[{f.count}]")
            if f.target is not None and f.target not in names:
                raise ValueError(f"{s.name}.{f.name}: unknown target struct {f.target!r}")
            if s.packed_doubles and f.ctype != "double":
                raise ValueError(f"{s.name}.{f.name}: a packed_doubles struct holds doubles only")
    for d in DRIVERS:
        for _, t in ((None, d.restype), *d.args):
            base = t.replace("const ", "").rstrip(" *")
            if t not in SCALARS + POINTERS and base not in names:
                raise ValueError(f"driver {d.name}: unsupported type {t!r}")
