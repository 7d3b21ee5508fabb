/* 3D directional projection CBF pipeline in one call (paper eqs. 32-36, 46): projection of two convex
 * polyhedra along the relative velocity, their 2D hulls, alpha* of the hulls and its gradient with respect to
 * both bodies' states. Hand-written driver over the generated <model>_proj3d and <model>_min_scaling_pp.
 * The argument and result structs (<model>_dp3d_args, <model>_dp3d_result, fields documented there) and the
 * status codes are in <model>_contract.h, generated from codegen/contract.py.
 *
 * omega is a world-frame rotation perturbation R <- exp([omega]x) R; gradients are computed with the hulls
 * held fixed; v_rel must be nonzero (the caller applies its speed floor); warm may alias &out->z: out is
 * written only after the solve.
 * Return: 0 ok; > 0 solver status; DPCBF_BAD_KAPPA or a shape code of the solver; DPCBF_DP3D_*; DPCBF_MISSING. */
#ifndef DPCBF_DP3D_H
#define DPCBF_DP3D_H

#include "common.h"

#endif
