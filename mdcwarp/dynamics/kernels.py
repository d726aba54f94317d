"""The dynamics kernels (behind :class:`~mdcwarp.dynamics.Dynamics` and the tests) and the
namespace of functions the controller and the step call.

The functions live in :mod:`.spatial` (per-link algebra), :mod:`.algorithms` (forward kinematics,
RNEA, CRBA, the step's fused pass), :mod:`.factor` (LTDL factor, solve, whitening) and
:mod:`.markers`; each is generic over the scalar type. The kernels here are overloaded for
``wp.float32`` and ``wp.float64``. ``get(scalar)`` returns every function and kernel with the
structs of that type; ``get_tree(scalar, parent, marker_links)`` the same with the tree solves replaced
by native code compiled for one skeleton (:mod:`mdcwarp.native`): the step's kernel assembly
takes the tree solves of its build from that namespace and passes them to the controller and
step functions as ``wp.Function`` arguments.
"""

# no `from __future__ import annotations`: Warp reads the annotations as types
from types import SimpleNamespace
from typing import Any

import warp as wp

from .. import native
from .._warp import per_scalar
from ..types import structs
from .algorithms import crba, crba_into, dynamics_terms, forward_kinematics, mass_column, rnea
from .factor import (
    ltdl,
    ltdl_inplace,
    ltdl_solve,
    unwhiten,
    whiten,
    whiten_row1,
    whiten_rows3,
    whitened_force,
)
from .joints import dof_difference, integrate_positions, quat_exp_step, quat_mul, quat_rotation
from .markers import marker_jacobian, marker_kinematics, marker_position, marker_rows
from .spatial import bias_acc, link_force, link_frame, link_inertia, rot_axis, skew_sq

__all__ = ["get", "get_tree", "FUNCTIONS", "KERNELS", "kinematics_kernel", "inverse_dynamics_kernel",
           "mass_matrix_kernel", "terms_kernel", "forward_dynamics_kernel", "integrate_kernel"]


# ---------------------------------------------------------------- kernels (the Dynamics API and tests)

@wp.kernel(enable_backward=False, module="unique")
def kinematics_kernel(mdl: Any, model_id: wp.array(dtype=wp.int32), q: wp.array2d(dtype=Any),
                      qd: wp.array2d(dtype=Any), w: Any, markers: wp.array(dtype=wp.int32),
                      x_out: wp.array2d(dtype=Any), xd_out: wp.array2d(dtype=Any),
                      xdd_out: wp.array2d(dtype=Any), J_out: wp.array3d(dtype=Any)):
    """FK, bias pass, and for each listed marker: position, velocity, Jdot qdot, Jacobian (T, 3K, n)."""
    t = wp.tid()
    v = model_id[t]
    forward_kinematics(mdl, v, t, q, qd, w)
    rnea(mdl, v, t, qd, qd, 0, 1, w, w.bias)
    Jt = J_out[t]
    for k in range(markers.shape[0]):
        m = markers[k]
        x, xd, xdd = marker_kinematics(mdl, v, t, m, w)
        x_out[t, k] = x
        xd_out[t, k] = xd
        xdd_out[t, k] = xdd
        marker_jacobian(mdl, t, m, x, w, Jt, 3 * k)


@wp.kernel(enable_backward=False, module="unique")
def inverse_dynamics_kernel(mdl: Any, model_id: wp.array(dtype=wp.int32), q: wp.array2d(dtype=Any),
                            qd: wp.array2d(dtype=Any), qdd: wp.array2d(dtype=Any), use_qdd: int,
                            gravity_on: int, w: Any, tau: wp.array2d(dtype=Any)):
    t = wp.tid()
    v = model_id[t]
    forward_kinematics(mdl, v, t, q, qd, w)
    rnea(mdl, v, t, qd, qdd, use_qdd, gravity_on, w, tau)


@wp.kernel(enable_backward=False, module="unique")
def mass_matrix_kernel(mdl: Any, model_id: wp.array(dtype=wp.int32), q: wp.array2d(dtype=Any),
                       qd: wp.array2d(dtype=Any), w: Any):
    t = wp.tid()
    v = model_id[t]
    forward_kinematics(mdl, v, t, q, qd, w)
    crba(mdl, v, t, w)


@wp.kernel(enable_backward=False, module="unique")
def terms_kernel(mdl: Any, model_id: wp.array(dtype=wp.int32), q: wp.array2d(dtype=Any),
                 qd: wp.array2d(dtype=Any), w: Any):
    """The step's fused pass (dynamics_terms): bias into w.bias, A's lower tree entries into w.A."""
    t = wp.tid()
    dynamics_terms(mdl, model_id[t], t, q, qd, w, w.A[t])


@wp.kernel(enable_backward=False, module="unique")
def forward_dynamics_kernel(mdl: Any, model_id: wp.array(dtype=wp.int32), q: wp.array2d(dtype=Any),
                            qd: wp.array2d(dtype=Any), tau: wp.array2d(dtype=Any), gravity_on: int,
                            w: Any, qdd: wp.array2d(dtype=Any), pivot_out: wp.array(dtype=Any)):
    """qdd = A^-1 (tau - b - g): FK, RNEA bias, CRBA, LTDL factor and solve."""
    t = wp.tid()
    v = model_id[t]
    forward_kinematics(mdl, v, t, q, qd, w)
    rnea(mdl, v, t, qd, qd, 0, gravity_on, w, w.bias)
    crba(mdl, v, t, w)
    pivot_out[t] = ltdl(mdl, t, w)
    for i in range(mdl.n):
        qdd[t, i] = tau[t, i] - w.bias[t, i]
    ltdl_solve(mdl, w.L[t], qdd[t])


@wp.kernel(enable_backward=False, module="unique")
def integrate_kernel(mdl: Any, model_id: wp.array(dtype=wp.int32), q: wp.array2d(dtype=Any),
                     qd: wp.array2d(dtype=Any), tau: wp.array2d(dtype=Any), dt: Any, nsteps: int,
                     gravity_on: int, w: Any, qdd: wp.array2d(dtype=Any)):
    """nsteps of semi-implicit Euler under constant joint torques tau (per trial, no sync); the
    positions advance on their manifold (integrate_positions)."""
    t = wp.tid()
    v = model_id[t]
    for s in range(nsteps):
        forward_kinematics(mdl, v, t, q, qd, w)
        rnea(mdl, v, t, qd, qd, 0, gravity_on, w, w.bias)
        crba(mdl, v, t, w)
        ltdl(mdl, t, w)
        for i in range(mdl.n):
            qdd[t, i] = tau[t, i] - w.bias[t, i]
        ltdl_solve(mdl, w.L[t], qdd[t])
        for i in range(mdl.n):
            qd[t, i] = qd[t, i] + dt * qdd[t, i]
        integrate_positions(mdl, q[t], qd[t], dt)


FUNCTIONS = (quat_rotation, quat_mul, quat_exp_step, integrate_positions, dof_difference, rot_axis, skew_sq, link_frame, link_inertia, bias_acc, link_force, mass_column, forward_kinematics, rnea, crba_into, dynamics_terms, crba, ltdl_inplace, ltdl, ltdl_solve, whiten_rows3, whiten_row1, unwhiten, whiten, whitened_force, marker_kinematics, marker_position, marker_jacobian, marker_rows)
KERNELS = (kinematics_kernel, inverse_dynamics_kernel, mass_matrix_kernel, terms_kernel, forward_dynamics_kernel, integrate_kernel)


def _overload_kernels(scalar) -> None:
    """Overloads of the kernels for one scalar type (both are made at import, so a kernel module's
    content, and so its cache key, does not depend on which type a process used first)."""
    S = structs(scalar)
    a1, a2, a3, v2 = wp.array(dtype=scalar), wp.array2d(dtype=scalar), wp.array3d(dtype=scalar), wp.array2d(dtype=S.vec3)
    mdl, w = S.ModelArrays, S.Work
    wp.overload(kinematics_kernel, {"mdl": mdl, "q": a2, "qd": a2, "w": w, "x_out": v2, "xd_out": v2, "xdd_out": v2,
                                    "J_out": a3})
    wp.overload(inverse_dynamics_kernel, {"mdl": mdl, "q": a2, "qd": a2, "qdd": a2, "w": w, "tau": a2})
    wp.overload(mass_matrix_kernel, {"mdl": mdl, "q": a2, "qd": a2, "w": w})
    wp.overload(terms_kernel, {"mdl": mdl, "q": a2, "qd": a2, "w": w})
    wp.overload(forward_dynamics_kernel, {"mdl": mdl, "q": a2, "qd": a2, "tau": a2, "w": w, "qdd": a2,
                                          "pivot_out": a1})
    wp.overload(integrate_kernel, {"mdl": mdl, "q": a2, "qd": a2, "tau": a2, "dt": scalar, "w": w, "qdd": a2})


for _scalar in (wp.float32, wp.float64):
    _overload_kernels(_scalar)


def _build(scalar):
    """The structs of ``scalar`` with every function and kernel of this module, as one namespace
    (the controller and the step call the tree functions through it, so a native build can swap
    them, see ``get_tree``)."""
    S = structs(scalar)
    return SimpleNamespace(scalar=scalar, vec3=S.vec3, mat33=S.mat33, ModelArrays=S.ModelArrays, Work=S.Work,
                           **{f.key: f for f in FUNCTIONS + KERNELS})


get = per_scalar(_build)



def _build_tree(scalar, parent: tuple, marker_links: tuple = ()):
    """``get(scalar)`` with the tree solves replaced by native code compiled for the skeleton
    ``parent`` (tuple of parent indices, -1 = world) and, for the marker rows, the links in
    ``marker_links`` (those that carry markers; another link takes the generic rows); structs and the
    other functions are shared with ``get(scalar)``, so arrays allocated for one work with the other."""
    D = get(scalar)
    N = native.tree_funcs(scalar, parent, marker_links)
    S = structs(scalar)
    ModelArrays, Work, vec3 = S.ModelArrays, S.Work, S.vec3
    generic_marker_rows = D.marker_rows

    @wp.func
    def marker_rows(mdl: ModelArrays, t: int, m: int, x: vec3, w: Work, Lt: wp.array2d(dtype=scalar),
                    J: wp.array2d(dtype=scalar), row: int, z: wp.array(dtype=scalar), zq: wp.array(dtype=scalar),
                    dz: wp.array(dtype=scalar), dzq: wp.array(dtype=scalar), nrm: wp.array(dtype=scalar)):
        if N.marker_rows(w.sw[t], w.sv[t], x, Lt, mdl.marker_link[m], J, row, z, zq, dz, dzq, nrm) == 0:
            generic_marker_rows(mdl, t, m, x, w, Lt, J, row, z, zq, dz, dzq, nrm)

    @wp.func
    def ltdl_inplace(mdl: ModelArrays, Lt: wp.array2d(dtype=scalar)):
        return N.ltdl_inplace(Lt)

    @wp.func
    def ltdl_solve(mdl: ModelArrays, Lt: wp.array2d(dtype=scalar), x: wp.array(dtype=scalar)):
        N.ltdl_solve(Lt, x)

    @wp.func
    def whiten(mdl: ModelArrays, Lt: wp.array2d(dtype=scalar), x: wp.array(dtype=scalar), out: wp.array(dtype=scalar)):
        N.whiten(Lt, x, out)

    @wp.func
    def unwhiten(mdl: ModelArrays, Lt: wp.array2d(dtype=scalar), z: wp.array(dtype=scalar), out: wp.array(dtype=scalar)):
        N.unwhiten(Lt, z, out)

    @wp.func
    def whitened_force(mdl: ModelArrays, Lt: wp.array2d(dtype=scalar), z: wp.array(dtype=scalar),
                       out: wp.array(dtype=scalar)):
        N.whitened_force(Lt, z, out)

    return SimpleNamespace(**{**vars(D), "parent": parent, "ltdl_inplace": ltdl_inplace, "ltdl_solve": ltdl_solve,
                              "whiten": whiten, "unwhiten": unwhiten, "whitened_force": whitened_force,
                              "marker_rows": marker_rows})


get_tree = per_scalar(_build_tree)
