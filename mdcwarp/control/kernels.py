"""Warp functions of the prioritized operational-space controller (one trial per thread, or per block).

The hierarchy is resolved in acceleration form, equivalent to the torque form of the paper with
full model compensation (see ARCHITECTURE.md §1): for each level k, in priority order,

    qdd += Jbar_{k|<k} (xdd*_k - Jdot_k qdot - J_k qdd),     Gamma = A qdd + b + g.

It runs in *whitened* joint coordinates z = D^1/2 L qdd, where A = L^T D L is the tree-sparse
factor of the mass matrix: there the A-metric is Euclidean, a task row becomes
j~ = D^-1/2 L^-T j^T (computed along the marker's ancestor path only), Lambda^-1 = J~ J~^T and
the dynamically consistent null space of the higher levels is the orthogonal complement of an
orthonormal basis U~ (in joint space u = L^-1 D^-1/2 u~ is A-orthonormal, N_{<k} = I - U U^T A).

Per level: project the rows off U~ (prioritized Jacobian J_{k|<k}); a pivoted modified
Gram-Schmidt (rank revealing, cost r k n) gives the level's new orthonormal directions and the
coefficients R of its rows on them, so Lambda^-1_{k|<k} = R^T R; rows whose residual is below
``sr_eps`` times the level's largest raw Lambda^-1 diagonal add nothing (singularity robust: rank
loss, coincident or missing markers never blow up). The level's share of z is the damped
least-squares solution U~ (R R^T + lambda^2 I)^-1 R e: lambda = 0 (the exact dynamically
consistent inverse, and the least-squares one for overdetermined levels) while the level's
smallest pivot stays above ``sr_threshold`` (relative singular value), then lambda^2 grows
smoothly to ``sr_damp``^2 x that diagonal (``damping``; both in Lambda^-1 units, so the result
does not depend on the body mass). On noisy data a second damping weighs each direction by how far
it moves the level's markers per radian (``lever_gram``, ``ControllerSettings.lever``): the
A-metric cannot single out a light segment seen through a short lever (the forearm's twist), the
marker noise would spin it up, so such directions are held at the joints instead. Damping never
touches priority: the level's share stays in its own new directions, orthogonal to the higher levels'. On recorded frames the eigenvalues of R R^T (Jacobi) give the condition number of the
kept part of Lambda^-1, reported per level.

The same pass propagates the marker position errors through the hierarchy, which gives the
joint-error estimate of eq. 14-17, dq = Jbar_x Dx_x (Jbar_x the stacked dynamically consistent
inverse, Dx_x the errors not explained by higher levels), and the bound ||Jbar_x||_F ||Dx_x||
(Frobenius norm: an upper bound of the operator norm).

Sparsity. A whitened row is non-zero only on the ancestor path of its marker's link, so every
row, basis vector and z lives on the *support* (the union of those paths, ancestor-closed, kept
as an index list): the loops run over it only. When the basis taken so far spans every support
coordinate (rank = support size, e.g. a trunk level that determines root and lumbar), those
coordinates are *saturated*: projecting a lower row off that part of the basis is zeroing the
row there, so the lower levels skip the dot products (with 41 markers every level saturates and
the hierarchy decouples into its branches).

Builds. Every function here is generic over the scalar type. The tree solves (``dynamics``) and
the support loops and small solves (``control.linalg``) exist as generic code and as native code
compiled for one skeleton (:mod:`mdcwarp.native`); the functions that call them take them as
``wp.Function`` arguments (Warp specialises a function per target at code generation), so one
definition serves both builds. ``get(scalar, native_loops)`` names a build's loops.
"""

# no `from __future__ import annotations`: Warp reads the annotations as types
from types import SimpleNamespace
from typing import Any

import warp as wp

from .. import native
from .._warp import per_scalar
from ..dynamics.joints import dof_difference
from ..types import POSTURE_JOINT, structs
from . import linalg
from .linalg import GENERIC_LOOPS, dot_rows, jacobi_eigvals

__all__ = ["get", "FUNCTIONS", "JACOBI_TOL", "add_path", "begin", "servo", "finish", "error_estimate", "project_off_basis",
           "damping", "lever_gram", "resolve_level", "posture"]


@wp.func
def add_path(mdl: Any, t: int, c: Any, leaf: int):
    """Add DoF ``leaf`` and its ancestors to the support (those not in it yet: the support is
    ancestor-closed, so they are the leaf end of the path). Returns (lo, hi): the path's
    support positions lie in lo..hi-1."""
    lo = int(c.nsup[t])
    hi = int(0)
    j = int(leaf)
    while j >= 0:
        if c.insup[t, j] == 0:
            c.insup[t, j] = c.nsup[t] + 1
            c.sup[t, c.nsup[t]] = j
            c.nsup[t] = c.nsup[t] + 1
        pos = c.insup[t, j] - 1
        lo = wp.min(lo, pos)
        hi = wp.max(hi, pos + 1)
        j = mdl.parent[j]
    return lo, hi


@wp.func
def begin(mdl: Any, t: int, c: Any):
    zero = type(c.z).dtype(0.0)
    for i in range(mdl.n):
        c.z[t, i] = zero
        c.zq[t, i] = zero
        c.insup[t, i] = 0
    c.nb[t] = 0
    c.nsup[t] = 0
    c.nsat[t] = 0
    c.dx2[t] = zero


@wp.func
def servo(x: Any, xd: Any, xg: Any, vg: Any, ag: Any, kp: Any, kv: Any, vmax: Any, amax: Any):
    """xdd* = ag + kv (vg - xd) + kp (xg - x), with kp/kv (xg - x) saturated at vmax [m/s] and
    |xdd*| at amax [m/s^2] (direction kept)."""
    zero = type(kv)(0.0)
    e = xg - x
    out = ag + e * kp + (vg - xd) * kv
    if kv > zero:
        vc = e * (kp / kv)
        nv = wp.length(vc)
        if nv > vmax:
            vc = vc * (vmax / nv)
        out = ag + (vg + vc - xd) * kv
    na = wp.length(out)
    if na > amax:
        out = out * (amax / na)
    return out

@wp.func
def finish(mdl: Any, t: int, w: Any, c: Any, torque: wp.array(dtype=Any), unwhiten: wp.Function,
           whitened_force: wp.Function):
    """qdd = L^-1 D^-1/2 z and torque = A qdd + b + g (``unwhiten`` and ``whitened_force``: the
    build's tree solves, ``dynamics.get`` or ``get_tree``)."""
    Lt = w.L[t]
    unwhiten(mdl, Lt, c.z[t], c.qdd[t])
    for i in range(mdl.n):
        torque[i] = w.bias[t, i]
    whitened_force(mdl, Lt, c.z[t], torque)


@wp.func
def error_estimate(mdl: Any, t: int, w: Any, c: Any, unwhiten: wp.Function):
    """dq = Jbar_x Dx_x (into c.dq) and the bound ||Jbar_x||_F ||Dx_x||, where per level
    ||Jbar||_F^2 = trace((B U)^T (B U) (R R^T)^-1) with B = L^-1 D^-1/2 (needs report = 1);
    ``unwhiten``: the build's tree solve."""
    zero = type(c.dx2).dtype(0.0)
    Lt = w.L[t]
    n = mdl.n
    unwhiten(mdl, Lt, c.zq[t], c.dq[t])
    nb = c.nb[t]
    jb2 = zero
    b = int(0)
    while b < nb:
        s0 = c.lev_start[t, b]
        k = int(0)
        while b + k < nb and c.lev_start[t, b + k] == s0:
            k += 1
        for i in range(k):
            unwhiten(mdl, Lt, c.U[t, s0 + i], c.Bw[t, i])
        for i in range(k):  # symmetric: the diagonal once, the pairs i < j twice
            jb2 += dot_rows(c.Bw[t, i], c.Bw[t, i], n) * c.Minv[t, s0 + i, s0 + i]
            for j in range(i + 1, k):
                jb2 += type(jb2)(2.0) * dot_rows(c.Bw[t, i], c.Bw[t, j], n) * c.Minv[t, s0 + i, s0 + j]
        b = b + k
    return wp.sqrt(wp.max(jb2, zero)) * wp.sqrt(c.dx2[t])



@wp.func
def project_off_basis(y: wp.array(dtype=Any), U: wp.array2d(dtype=Any), nb: int,
                      sup: wp.array(dtype=wp.int32), k0: int, ns: int, proj_off: wp.Function):
    """y -= U[:nb]^T U[:nb] y for a support vector y: the saturated coordinates (U[:k0] spans
    them exactly) are zeroed, the rest is modified Gram-Schmidt against U[k0:nb] (``proj_off``:
    the build's, generic or native)."""
    for kk in range(k0):
        y[sup[kk]] = type(y).dtype(0.0)
    proj_off(y, U, k0, nb, sup, k0, ns)



@wp.func
def damping(piv2: Any, ref: Any, sr_damp: Any, sr_threshold: Any):
    """lambda^2 of a level's damped least-squares inverse, in the units of Lambda^-1 (so that the
    task accelerations do not change when the body mass does): 0 while the smallest squared pivot
    ``piv2`` of the projected rows is at least sr_threshold^2 x ``ref`` (the largest raw Lambda^-1
    diagonal; the level is well conditioned and solved exactly), then growing smoothly to
    sr_damp^2 x ``ref`` as the pivot goes to 0 (variable damping in the manner of Nakamura and
    Hanafusa, and Chiaverini's singularity-robust task priority)."""
    zero = type(ref)(0.0)
    eps2 = sr_threshold * sr_threshold * ref
    lam2 = zero
    if piv2 < eps2:
        u = piv2 / eps2
        lam2 = sr_damp * sr_damp * ref * (type(ref)(1.0) - u)
    return lam2


@wp.func
def lever_gram(mdl: Any, k: int, nb0: int, U: wp.array2d(dtype=Any), G: wp.array2d(dtype=Any), E: wp.array2d(dtype=Any),
               V: wp.array2d(dtype=Any), X: wp.array2d(dtype=Any), Bw: wp.array2d(dtype=Any), w: wp.array(dtype=Any),
               ya: wp.array(dtype=Any), qd: wp.array(dtype=Any), kv: Any, lever2: Any, Lt: Any, cho_solve: wp.Function,
               unwhiten: wp.Function):
    """Lower triangle of G + lever^4 Q G^-1 Q into V, and ya -= lever^4 Q G^-1 W^T kv qd, where
    W = B U~ are the joint accelerations of the level's k new directions (B = L^-1 D^-1/2,
    ``unwhiten``), Q = W^T W and G = R R^T (its Cholesky factor in E). In the directions that make
    G and Q both diagonal, G = s^2 Q (s [m/rad]: how far the markers move per radian), the level
    then follows its markers by s^4 / (s^4 + lever^4) and damps the joints (toward -kv qd) for the
    rest: directions moving the markers well over ``lever`` per radian are followed as before,
    those well under it are held, whatever the inertia behind them (independent of the body mass).
    Scratch: Bw rows 0..k-1 (W), X (k x k: G^-1 Q, column j in row j), w (k)."""
    n = mdl.n
    zero = type(lever2)(0.0)
    l4 = lever2 * lever2
    for i in range(k):
        unwhiten(mdl, Lt, U[nb0 + i], Bw[i])
    for i in range(k):  # Q into V's upper triangle
        for j in range(i, k):
            V[i, j] = dot_rows(Bw[i], Bw[j], n)
        w[i] = kv * dot_rows(Bw[i], qd, n)  # W^T kv qd
    for j in range(k):  # X = G^-1 Q
        for i in range(k):
            X[j, i] = V[wp.min(i, j), wp.max(i, j)]
        cho_solve(E, k, X[j])
    for i in range(k):  # X^T = Q G^-1 (G, Q symmetric)
        s = zero
        for p in range(k):
            s += X[i, p] * w[p]
        ya[i] = ya[i] - l4 * s
    # Q X below the diagonal, then on it (V's upper triangle holds Q until its diagonal is written)
    for i in range(k):
        for j in range(i):
            s = zero
            for p in range(k):
                s += V[wp.min(i, p), wp.max(i, p)] * X[j, p]
            V[i, j] = G[i, j] + l4 * s
    for i in range(k):
        s = zero
        for p in range(k):
            s += V[wp.min(i, p), wp.max(i, p)] * X[i, p]
        V[i, i] = G[i, i] + l4 * s


@wp.func
def resolve_level(mdl: Any, t: int, r: int, c: Any, tasks: Any, report: int, jacobi_tol: Any, lane: int,
                  lanes_of: wp.Function, sync: wp.Function, dot_sup: wp.Function, add2_sup: wp.Function, mgs_rows: wp.Function,
                  cholesky: wp.Function, cho_solve: wp.Function, gram_rhs: wp.Function, lever2: Any, kv: Any,
                  qd: wp.array(dtype=Any), Lt: Any, unwhiten: wp.Function):
    """Resolve one level whose r whitened rows, eacc, epos and rn (the rows' squared norms,
    raw Lambda^-1 diagonal) are in place.

    Rank-revealing step: modified Gram-Schmidt with pivoting on the rows projected off the
    higher levels gives k orthonormal basis vectors u~ and the coefficients R (k x r) of the
    rows on them (J~_{k|<k} = R^T U~^T); rows whose residual falls below sr_eps x the level's
    largest raw Lambda^-1 diagonal add no direction. The level's share of z is the damped
    least-squares solution U~ (R R^T + lambda^2)^-1 R e. Returns (condition number of the kept
    part of Lambda^-1_{k|<k} (only when ``report``, on lane 0), rank added). ``jacobi_tol``: the
    eigenvalue iteration's tolerance (``JACOBI_TOL``); the loops and solves: the build's
    (``control.linalg`` or ``native.loop_funcs``).

    ``lanes_of()`` threads of one block may resolve the level together (``lane`` = 0..lanes-1,
    all calling with the same arguments; ``sync`` is the block's barrier; a function, so that the
    one-thread build, ``linalg.one_lane``, compiles with the count known): the projections and the
    Gram-Schmidt updates (one row per lane at a time), the Gram matrix's entries and each column
    of its Cholesky factor are the level's parallel work; lane 0 takes the serial remainder (pivot
    vectors, triangular solves, the z update, the bookkeeping). Every row and entry is computed in
    the order one thread computes it, so the result does not depend on the lane count.

    ``lever2`` > 0 (the data item's lever squared [m^2/rad^2]) damps the level by lever instead
    (``lever_gram``, on lane 0, with the level's ``kv``, the joint speeds ``qd``, the factor ``Lt``
    and the build's ``unwhiten``); the A-metric damping then applies on top."""
    lanes = lanes_of()
    zero = type(tasks.sr_eps)(0.0)
    one = type(tasks.sr_eps)(1.0)
    tiny = type(tasks.sr_eps)(1e-30)
    n = mdl.n
    r_all = r
    Jr = c.Jr[t]
    U = c.U[t]
    rn = c.rn[t]
    sup = c.sup[t]
    ns = c.nsup[t]
    k0 = c.nsat[t]
    ref = zero
    for a in range(r):
        ref = wp.max(ref, rn[a])
    nb0 = c.nb[t]
    if nb0 >= n:  # the higher levels took every direction: nothing is left for this one
        r = 0
    # prioritized rows J~_{k|<k}: off the higher levels' basis (project_off_basis, one basis
    # vector at a time); rows and basis vectors carry the range of support positions outside
    # which they are zero, and only positions >= k0 remain
    rlo = c.rlo[t]
    rhi = c.rhi[t]
    ulo = c.ulo[t]
    uhi = c.uhi[t]
    for a in range(lane, r, lanes):
        for kk in range(rlo[a], wp.min(rhi[a], k0)):
            Jr[a, sup[kk]] = zero
        rlo[a] = wp.max(rlo[a], k0)
    for b in range(k0, nb0):
        mgs_rows(Jr, r, -1, rn, rn, U[b], sup, wp.max(ulo[b], k0), uhi[b], rlo, rhi, 0, lane, lanes)
    for a in range(lane, r, lanes):
        rn[a] = zero
        if rlo[a] < rhi[a]:
            rn[a] = dot_sup(Jr[a], Jr[a], sup, rlo[a], rhi[a])
    if lanes > 1:
        sync()
    cut = wp.max(tasks.sr_eps * ref, tiny)
    Rc = c.Rc[t]
    k = int(0)
    piv2 = ref  # smallest squared pivot taken: a cheap upper bound of the level's smallest eigenvalue
    for it in range(r):
        p = int(-1)
        best = cut
        for a in range(r):
            if rn[a] > best:
                best = rn[a]
                p = a
        if p < 0 or nb0 + k >= ns:  # no row left above the cut, or the support is spanned
            break
        plo = rlo[p]
        phi = rhi[p]
        sq = wp.sqrt(dot_sup(Jr[p], Jr[p], sup, plo, phi))  # exact norm of the pivot (rn is downdated)
        Un = U[nb0 + k]
        if lane == 0:
            for i in range(n):  # every entry (the consumers read all n): zero outside the row's range
                Un[i] = zero
            for kk in range(plo, phi):
                Un[sup[kk]] = Jr[p, sup[kk]] / sq
            ulo[nb0 + k] = plo
            uhi[nb0 + k] = phi
            Rc[k, p] = sq
        piv2 = wp.min(piv2, sq * sq)
        if lanes > 1:
            sync()
        mgs_rows(Jr, r, p, rn, Rc[k], Un, sup, plo, phi, rlo, rhi, 1, lane, lanes)
        if p % lanes == lane:
            rn[p] = zero  # the pivot row is not read again (the level clears its rows at the end)
        if lanes > 1:
            sync()
        k += 1
    cond = zero
    lam2 = zero
    damped = int(0)
    if k > 0:
        if lanes > 1:
            gram_rhs(Rc, k, r, c.G[t], c.eacc[t], c.epos[t], c.ya[t], c.yp[t], lane, lanes)
            sync()
        else:  # the one-thread build (lanes known at compile time) has only this call
            gram_rhs(Rc, k, r, c.G[t], c.eacc[t], c.epos[t], c.ya[t], c.yp[t], 0, 1)
        cholesky(c.G[t], c.E[t], k, zero, lane, lanes)
        lam2 = damping(piv2, ref, tasks.sr_damp, tasks.sr_threshold)
        if lever2 > zero:
            if lane == 0:
                lever_gram(mdl, k, nb0, U, c.G[t], c.E[t], c.V[t], Rc, c.Bw[t], rn, c.ya[t], qd, kv, lever2, Lt, cho_solve,
                           unwhiten)
            if lanes > 1:
                sync()
            cholesky(c.V[t], c.V[t], k, lam2, lane, lanes)
            damped = int(1)
        elif lam2 > zero:
            cholesky(c.G[t], c.V[t], k, lam2, lane, lanes)
            damped = int(1)
    if k > 0 and lane == 0:
        G = c.G[t]
        E = c.E[t]
        ya = c.ya[t]
        yp = c.yp[t]
        cho_solve(E, k, yp)
        if damped != 0:
            cho_solve(c.V[t], k, ya)
        else:
            cho_solve(E, k, ya)
        z = c.z[t]
        zq = c.zq[t]
        for i in range(k):
            add2_sup(z, ya[i], zq, yp[i], U[nb0 + i], sup, ulo[nb0 + i], uhi[nb0 + i])
        c.lev_start[t, nb0 + k] = nb0 + k
        for i in range(k):
            c.lev_start[t, nb0 + i] = nb0
        if report != 0:
            # (R R^T)^-1 block for the joint-error bound, then the eigenvalues of R R^T
            Mi = c.Minv[t]
            for j in range(k):
                for i in range(k):
                    ya[i] = zero
                ya[j] = one
                cho_solve(E, k, ya)
                for i in range(k):
                    Mi[nb0 + i, nb0 + j] = ya[i]
            for i in range(k):
                for j in range(k):
                    E[i, j] = G[i, j]
            jacobi_eigvals(E, k, 20, jacobi_tol)
            smax = zero
            smin = type(tasks.sr_eps)(1e30)
            for i in range(k):
                smax = wp.max(smax, E[i, i])
                smin = wp.min(smin, E[i, i])
            cond = smax / wp.max(smin, smax * type(tasks.sr_eps)(1e-16))
    # leave the rows all zero for the next level (every write to them was inside their
    # ranges): the marker rows are then built without clearing all n entries first
    for a in range(lane, r_all, lanes):
        for kk in range(c.rlo[t, a], c.rhi[t, a]):
            Jr[a, sup[kk]] = zero
    if lane == 0:
        c.nb[t] = nb0 + k
        if nb0 + k == ns:  # the tasks so far span every support coordinate
            c.nsat[t] = ns
        ep2 = zero
        for a in range(r_all):
            ep2 += c.epos[t, a] * c.epos[t, a]
        c.dx2[t] = c.dx2[t] + ep2
    if lanes > 1:
        sync()
    return cond, k


@wp.func
def posture(mdl: Any, t: int, q: wp.array2d(dtype=Any), qd: wp.array2d(dtype=Any), w: Any, c: Any, tasks: Any,
            refresh: int, whiten: wp.Function, whitened_force: wp.Function, dot_sup: wp.Function,
            sub_sup: wp.Function, proj_off: wp.Function):
    """z += the posture acceleration p = kp (q_n ⊖ q) - kv qd, restricted to the null space of
    every task level (q_n ⊖ q: the velocity taking q to q_n in unit time, dof_difference).

    ``post_metric`` 1 (joint): p is first projected Euclidean-orthogonally in joint space off
    the task rows (their joint-space span is L^T D^1/2 U~, orthonormalised into c.Vq), so the
    null-space motion is the one closest to p in radians (metres for root slides). 0 (mass):
    p is projected A-orthogonally only (dynamically consistent, U~ in whitened coordinates);
    that lets a posture error on a heavy joint drive light joints (forearm, hand) far off.
    Either way the result is finally projected off U~, so the higher levels stay untouched
    exactly; the joint-space basis is only a preference inside that null space, so it is
    rebuilt when ``refresh`` is set (once per capture frame) and reused in between. The tree
    solves and loops are the build's (``dynamics.get``/``get_tree``, ``control.linalg`` or
    ``native.loop_funcs``)."""
    zero = type(tasks.sr_eps)(0.0)
    one = type(tasks.sr_eps)(1.0)
    tiny = type(tasks.sr_eps)(1e-30)
    n = mdl.n
    qn = tasks.q_nominal[t % tasks.q_nominal.shape[0]]
    qt = q[t]
    kp = tasks.post_kp[t]
    kv = tasks.post_kv[t]
    p = c.post_acc[t]
    pw = c.post_acc_w[t]
    nb = c.nb[t]
    Lt = w.L[t]
    if c.nsat[t] >= n:  # the tasks take every direction: no null space is left
        return
    for i in range(n):
        p[i] = tasks.post_mask[i] * kp * dof_difference(mdl, i, qn, qt) - kv * qd[t, i]
    sup = c.sup[t]
    ns = c.nsup[t]
    if tasks.post_metric == POSTURE_JOINT:
        # L^T D^1/2 keeps the support (it is ancestor-closed), so V lives there too
        V = c.Vq[t]
        if refresh != 0 or c.nv[t] < 0:
            kept = int(0)
            for b in range(nb):
                Vb = V[kept]
                for i in range(n):
                    Vb[i] = zero
                whitened_force(mdl, Lt, c.U[t, b], Vb)  # joint-space direction of a task row
                nrm0 = dot_sup(Vb, Vb, sup, 0, ns)
                for a in range(kept):
                    sub_sup(Vb, dot_sup(V[a], Vb, sup, 0, ns), V[a], sup, 0, ns)
                nrm = dot_sup(Vb, Vb, sup, 0, ns)
                if nrm > tasks.sr_eps * nrm0 and nrm > tiny:
                    sc = one / wp.sqrt(nrm)
                    for kk in range(ns):
                        Vb[sup[kk]] = Vb[sup[kk]] * sc
                    kept += 1
            c.nv[t] = kept
        proj_off(p, V, 0, c.nv[t], sup, 0, ns)
    whiten(mdl, Lt, p, pw)
    project_off_basis(pw, c.U[t], nb, sup, c.nsat[t], ns, proj_off)
    for i in range(n):
        c.z[t, i] = c.z[t, i] + pw[i]


FUNCTIONS = tuple(getattr(linalg, n) for n in linalg.__all__ if n != "GENERIC_LOOPS") + (
    add_path, begin, servo, finish, error_estimate, project_off_basis, damping, lever_gram, resolve_level, posture)
"""Every controller function (``get`` returns them with the build's loops and solves)."""

JACOBI_TOL = {wp.float32: 1e-13, wp.float64: 1e-28}
"""Stopping tolerance of the Jacobi eigenvalue iteration per scalar type (off-diagonal sum of
squares against the diagonal's)."""


def _build(scalar, native_loops: bool = False):
    """The controller for ``scalar``: every module-level function, the loops and solves of the
    build (``native_loops``: the native ones of :mod:`mdcwarp.native`, which do not depend on the
    skeleton; else the generic ones of :mod:`.linalg`), the Jacobi tolerance and the structs, as
    one namespace."""
    S = structs(scalar)
    loops = native.loop_funcs(scalar) if native_loops else GENERIC_LOOPS  # native: unrolled by four
    return SimpleNamespace(**{f.key: f for f in FUNCTIONS}, Tasks=S.Tasks, CWork=S.CWork,
                           jacobi_tol=scalar(JACOBI_TOL[scalar]), loops=loops)


get = per_scalar(_build)
