"""The dynamics chain timed by the benchmarks, as a kernel composed of the product's functions:
FK + marker Jacobians and Jdot qdot + A + bias + LTDL factor + solve (the dynamics a DMC step
needs, without the controller). Benchmark-side: the product never launches it."""

# no `from __future__ import annotations`: Warp reads the kernel annotations as types
import functools

import warp as wp

from mdcwarp.dynamics import kernels as DK
from mdcwarp.types import structs


@functools.cache
def chain_kernel(scalar):
    """The chain kernel for ``scalar`` (generic tree walks), built once."""
    D = DK.get(scalar)
    S = structs(scalar)
    vec3 = S.vec3

    @wp.kernel(enable_backward=False, module="unique")
    def dynamics_chain_kernel(mdl: S.ModelArrays, model_id: wp.array(dtype=wp.int32), q: wp.array2d(dtype=scalar),
                              qd: wp.array2d(dtype=scalar), tau: wp.array2d(dtype=scalar), w: S.Work,
                              markers: wp.array(dtype=wp.int32), x_out: wp.array2d(dtype=vec3),
                              xdd_out: wp.array2d(dtype=vec3), J_out: wp.array3d(dtype=scalar),
                              qdd: wp.array2d(dtype=scalar)):
        t = wp.tid()
        v = model_id[t]
        D.dynamics_terms(mdl, v, t, q, qd, w, w.L[t])  # A's lower tree entries straight into the factor's storage
        Jt = J_out[t]
        for k in range(markers.shape[0]):
            m = markers[k]
            x, xd, xdd = D.marker_kinematics(mdl, v, t, m, w)
            x_out[t, k] = x
            xdd_out[t, k] = xdd
            D.marker_jacobian(mdl, t, m, x, w, Jt, 3 * k)
        D.ltdl_inplace(mdl, w.L[t])
        for i in range(mdl.n):
            qdd[t, i] = tau[t, i] - w.bias[t, i]
        D.ltdl_solve(mdl, w.L[t], qdd[t])

    return dynamics_chain_kernel
