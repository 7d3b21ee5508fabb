"""Franka Panda dynamics, end-effector kinematics and operational-space terms from the compiled library.

Thin wrapper over the three functions emitted by ``codegen/franka.py`` (its docstring defines the model,
the frames and every output) into their own artifact (``generated/franka/`` → ``build/libdpcbf_franka.so``,
loaded with ``load_library("franka")``): no CasADi, only ctypes calls on preallocated buffers (one call per
function, inputs copied in, outputs read back as column-major views).

Frames and units: W = the robot base ``panda_link0`` (z up); E = ``panda_hand_tcp``, the centroid and axes
of the grasped block; q [rad], q̇ [rad/s]; twists and Jacobians LOCAL_WORLD_ALIGNED, linear rows first.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from runtime.errors import GeneratedCodeStale
from runtime.native.library import GeneratedFunction, Library, load_library

Array = NDArray[np.float64]
NQ = 7
NX = 6
FUNCTIONS = ("dynamics", "kinematics", "opspace")  # names without the artifact's model prefix


@dataclass(frozen=True)
class FrankaTerms:
    """Everything the Simulation 2 controller needs at one state (copies, safe to keep).

    Attributes
    ----------
    mass, nle, gravity : (7, 7), (7,), (7,)
        M(q) [kg m²], C(q, q̇)q̇ + G(q) and G(q) [N m] (eq. 43).
    pos, rot : (3,), (3, 3)
        Pose of E in W [m].
    jac, jdot_dq : (6, 7), (6,)
        J and J̇q̇ of E (LOCAL_WORLD_ALIGNED).
    twist : (6,)
        ẋ = J q̇ = (v [m/s], ω [rad/s]) of E in W.
    lam, lam_inv : (6, 6)
        M_x = Λ = (J M⁻¹ Jᵀ)⁻¹ and Λ⁻¹ (eq. 44).
    mu, p : (6,)
        C_x [N, N m] and G_x (eq. 44).
    jbar : (7, 6)
        Dynamically consistent inverse J̄ = M⁻¹ Jᵀ Λ.
    null : (7, 7)
        Torque null-space projector N = I − Jᵀ J̄ᵀ (eq. 45).
    acc_drift : (6,)
        Task acceleration at F = 0, −Λ⁻¹(μ + p) = J̇q̇ − J M⁻¹(C q̇ + G) [m/s², rad/s²]; with it
        ẍ = Λ⁻¹F + acc_drift (eq. 44).
    """

    mass: Array
    nle: Array
    gravity: Array
    pos: Array
    rot: Array
    jac: Array
    jdot_dq: Array
    twist: Array
    lam: Array
    lam_inv: Array
    mu: Array
    p: Array
    jbar: Array
    null: Array
    acc_drift: Array


class FrankaModel:
    """The generated Franka functions, bound once.

    Parameters
    ----------
    library : Library, optional
        The Franka artifact; defaults to ``load_library("franka")``.

    Raises
    ------
    GeneratedCodeStale
        If the library lacks the Franka functions (not the Franka artifact, or generated from other code).

    Notes
    -----
    Not thread-safe (shared buffers).
    """

    def __init__(self, library: Library | None = None) -> None:
        lib = library or load_library("franka")
        missing = [n for n in FUNCTIONS if f"{lib.model}_{n}" not in lib.manifest["functions"]]
        if missing:
            raise GeneratedCodeStale(
                "the library lacks the Franka model: pass the 'franka' artifact (load_library('franka')); "
                "if that is it, run `make generate && make build`", missing=missing, library=str(lib.path))
        self._dyn, self._kin, self._osp = (lib.function(f"{lib.model}_{n}") for n in FUNCTIONS)
        self._dyn_out = _views(self._dyn)
        self._kin_out = _views(self._kin)
        self._osp_out = _views(self._osp)

    def dynamics(self, q: ArrayLike, dq: ArrayLike) -> tuple[Array, Array, Array]:
        """(M, C q̇ + G, G) at (q, q̇): copies."""
        self._call_dyn(q, dq)
        return tuple(x.copy() for x in self._dyn_out)  # type: ignore[return-value]

    def kinematics(self, q: ArrayLike, dq: ArrayLike) -> tuple[Array, Array, Array, Array]:
        """(ᵂp_E, ᵂR_E, J, J̇q̇) at (q, q̇): copies."""
        self._call_kin(q, dq)
        return tuple(x.copy() for x in self._kin_out)  # type: ignore[return-value]

    def pose(self, q: ArrayLike) -> tuple[Array, Array, Array]:
        """(ᵂp_E, ᵂR_E, J) at q (the J̇q̇ output is computed with q̇ = 0): copies."""
        self._call_kin(q, np.zeros(NQ))
        return self._kin_out[0].copy(), self._kin_out[1].copy(), self._kin_out[2].copy()

    def evaluate(self, q: ArrayLike, dq: ArrayLike) -> FrankaTerms:
        """All terms at (q, q̇): three library calls."""
        self._call_dyn(q, dq)
        self._call_kin(q, dq)
        self._osp.inputs[0][:] = self._dyn.inputs[0]  # already checked finite
        self._osp.inputs[1][:] = self._dyn.inputs[1]
        self._check(self._osp.call_buffers(), self._osp)
        mass, nle, grav = (x.copy() for x in self._dyn_out)
        pos, rot, jac, jdq = (x.copy() for x in self._kin_out)
        lam, lam_inv, mu, p, jbar, null = (x.copy() for x in self._osp_out)
        twist = jac @ np.asarray(dq, dtype=float)
        return FrankaTerms(mass, nle, grav, pos, rot, jac, jdq, twist, lam, lam_inv, mu, p, jbar, null,
                           -(lam_inv @ (mu + p)))

    # --- internals --------------------------------------------------------------------------------------
    def _call_dyn(self, q: ArrayLike, dq: ArrayLike) -> None:
        self._set(self._dyn, q, dq)
        self._check(self._dyn.call_buffers(), self._dyn)

    def _call_kin(self, q: ArrayLike, dq: ArrayLike) -> None:
        self._set(self._kin, q, dq)
        self._check(self._kin.call_buffers(), self._kin)

    @staticmethod
    def _set(fn: GeneratedFunction, q: ArrayLike, dq: ArrayLike) -> None:
        fn.inputs[0][:] = q
        fn.inputs[1][:] = dq
        if not (np.all(np.isfinite(fn.inputs[0])) and np.all(np.isfinite(fn.inputs[1]))):
            raise ValueError(f"{fn.name}: q and dq must be finite")

    @staticmethod
    def _check(status: int, fn: GeneratedFunction) -> None:
        if status != 0:
            raise RuntimeError(f"{fn.name} returned status {status}")


def _views(fn: GeneratedFunction) -> list[Array]:
    """Column-major views of a function's output buffers in their (nrow, ncol) shapes (vectors 1-D)."""
    return [buf if nc == 1 else buf.reshape((nr, nc), order="F")
            for buf, (nr, nc) in zip(fn.outputs, fn.out_shapes, strict=True)]
