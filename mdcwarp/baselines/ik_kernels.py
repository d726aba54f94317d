"""Batched per-frame inverse kinematics (the baseline direct marker control is compared with).

One thread per trial walks the frames in order; per frame it runs ``iters`` damped Gauss-Newton
(Levenberg-Marquardt) iterations on the weighted marker residuals, warm-started from the previous
frame, with a small pull toward that previous solution (keeps undetermined joints still) and the
hinge limits enforced by projection after every step (ball joints unbounded). Steps are taken in
the velocity coordinates and applied on the manifold (quaternions turned, not added). The normal equations are accumulated from
the marker Jacobian columns along each marker's ancestor path (tree sparsity) and solved by a
Cholesky factorisation, all inside the kernel.
"""

# no `from __future__ import annotations`: Warp reads the annotations as types
from types import SimpleNamespace
from typing import Any

import warp as wp

from .._warp import per_scalar
from ..control.linalg import cho_solve, cholesky
from ..dynamics.algorithms import forward_kinematics
from ..dynamics.joints import dof_difference, integrate_positions
from ..dynamics.markers import marker_position
from ..types import BALL, structs

__all__ = ["get", "ik_kernel"]


@wp.kernel(enable_backward=False, module="unique")
def ik_kernel(mdl: Any, model_id: wp.array(dtype=wp.int32), data_id: wp.array(dtype=wp.int32),
              targets: wp.array3d(dtype=Any), valid: wp.array3d(dtype=wp.uint8), weights: wp.array2d(dtype=Any),
              q: wp.array2d(dtype=Any), w: Any, ik: Any, f0: int, f1: int, iters: int,
              damping: Any, prior: Any, q_out: wp.array3d(dtype=Any), x_out: wp.array3d(dtype=Any), trial0: int):
    """Frames f0..f1-1 of trials trial0 .. trial0 + launch dim - 1; q holds the warm start and is
    left at the last frame."""
    zero = type(damping)(0.0)
    t = trial0 + wp.tid()
    v = model_id[t]
    d = data_id[t]
    n = mdl.n
    H = ik.H[t]
    Lc = ik.Lc[t]
    g = ik.g[t]
    qt = q[t]
    qprev = ik.qprev[t]
    for f in range(f0, f1):
        for i in range(mdl.nq):
            qprev[i] = qt[i]
        for it in range(iters):
            forward_kinematics(mdl, v, t, q, ik.qd0, w)
            for i in range(n):
                g[i] = prior * dof_difference(mdl, i, qt, qprev)
                for j in range(n):
                    H[i, j] = zero
            for m in range(mdl.nmarkers):
                wm = weights[t % weights.shape[0], m]
                if valid[d, f, m] != wp.uint8(0) and wm > zero:
                    x = marker_position(mdl, v, t, m, w)
                    r = x - targets[d, f, m]
                    j = mdl.marker_link[m]
                    while j >= 0:
                        cj = w.sv[t, j] + wp.cross(w.sw[t, j], x)
                        g[j] = g[j] + wm * wp.dot(cj, r)
                        k = int(j)
                        while k >= 0:
                            ck = w.sv[t, k] + wp.cross(w.sw[t, k], x)
                            H[j, k] = H[j, k] + wm * wp.dot(cj, ck)
                            k = mdl.parent[k]
                        j = mdl.parent[j]
            for i in range(n):
                for j in range(i):
                    H[j, i] = H[i, j]
                H[i, i] = H[i, i] * (type(damping)(1.0) + damping) + prior
            cholesky(H, Lc, n, zero, 0, 1)  # one thread per trial
            cho_solve(Lc, n, g)
            for i in range(n):
                g[i] = -g[i]
            integrate_positions(mdl, qt, g, type(damping)(1.0))  # the Gauss-Newton step, on the manifold
            for i in range(n):
                if mdl.jtype[i] != BALL:  # hinge and slide ranges by projection
                    a = mdl.qadr[i]
                    qt[a] = wp.min(wp.max(qt[a], mdl.q_lower[i]), mdl.q_upper[i])
        # record the frame
        forward_kinematics(mdl, v, t, q, ik.qd0, w)
        for m in range(mdl.nmarkers):
            x_out[t, f - f0, m] = marker_position(mdl, v, t, m, w)
        for i in range(mdl.nq):
            q_out[t, f - f0, i] = qt[i]


for _scalar in (wp.float32, wp.float64):  # both at import: the module's content is fixed
    _S = structs(_scalar)
    wp.overload(ik_kernel, {"mdl": _S.ModelArrays, "targets": wp.array3d(dtype=_S.vec3), "weights": wp.array2d(dtype=_scalar),
                            "q": wp.array2d(dtype=_scalar), "w": _S.Work, "ik": _S.IKWork, "damping": _scalar,
                            "prior": _scalar, "q_out": wp.array3d(dtype=_scalar), "x_out": wp.array3d(dtype=_S.vec3)})


def _build(scalar):
    """The IK kernel with the struct of its scratch for ``scalar``."""
    return SimpleNamespace(ik_kernel=ik_kernel, IKWork=structs(scalar).IKWork)


get = per_scalar(_build)
