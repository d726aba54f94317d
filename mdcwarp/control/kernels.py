"""Warp functions of the prioritized operational-space controller (one trial per thread).

The hierarchy is resolved in acceleration form, equivalent to the torque form of the paper with
full model compensation (see ARCHITECTURE.md §1): for each level k, in priority order,

    qdd += Jbar_{k|<k} (xdd*_k - Jdot_k qdot - J_k qdd),     Gamma = A qdd + b + g.

It runs in *whitened* joint coordinates z = D^1/2 L qdd, where A = L^T D L is the tree-sparse
factor of the mass matrix: there the A-metric is Euclidean, a task row becomes
j~ = D^-1/2 L^-T j^T (computed along the marker's ancestor path only), Lambda^-1 = J~ J~^T and
the dynamically consistent null space of the higher levels is the orthogonal complement of an
orthonormal basis U~ (in joint space u = L^-1 D^-1/2 u~ is A-orthonormal, N_{<k} = I - U U^T A).

Per level: project the rows off U~ (prioritized Jacobian J_{k|<k}), form
Lambda^-1_{k|<k} = J~ J~^T, eigen-decompose it (cyclic Jacobi), drop eigenvalues below ``sr_eps``
times the level's largest raw Lambda^-1 diagonal (singularity robust: rank loss never blows up),
optionally damp the others (sigma / (sigma^2 + lambda^2)), add one basis vector per kept
eigenvector, and add the level's share of z. The condition number of Lambda^-1 is reported.

The same pass propagates the marker position errors through the hierarchy, which gives the
joint-error estimate of eq. 14-17, dq = Jbar_x Dx_x (Jbar_x the stacked dynamically consistent
inverse, Dx_x the errors not explained by higher levels), and the bound ||Jbar_x||_F ||Dx_x||
(Frobenius norm: an upper bound of the operator norm).
"""

from types import SimpleNamespace

import warp as wp

from ..dynamics import kernels as DK

__all__ = ["get"]

_CACHE: dict = {}


def get(scalar):
    key = wp.types.type_repr(scalar)
    if key not in _CACHE:
        _CACHE[key] = _build(scalar)
    return _CACHE[key]


def _build(scalar):  # noqa: C901
    D = DK.get(scalar)
    vec3 = D.vec3
    ModelArrays = D.ModelArrays
    Work = D.Work
    zero = scalar(0.0)
    one = scalar(1.0)
    half = scalar(0.5)
    two = scalar(2.0)
    tiny = scalar(1e-30)
    jacobi_tol = scalar(1e-28) if scalar == wp.float64 else scalar(1e-13)

    @wp.struct
    class Tasks:
        """Marker tasks and gains, per trial (T trials, S slots, L levels, n DoFs)."""

        slot_marker: wp.array2d(dtype=wp.int32)  # (T, S) model marker of each slot, slots grouped by level
        level_start: wp.array2d(dtype=wp.int32)  # (T, L + 1) first slot of each level
        n_levels: wp.array(dtype=wp.int32)  # (T,)
        kp: wp.array2d(dtype=scalar)  # (T, L) [1/s^2]
        kv: wp.array2d(dtype=scalar)  # (T, L) [1/s]
        post_kp: wp.array(dtype=scalar)  # (T,) [1/s^2] posture stiffness (mass-weighted)
        post_kv: wp.array(dtype=scalar)  # (T,) [1/s] posture damping
        post_mask: wp.array(dtype=scalar)  # (n,) 1: pulled to the nominal posture, 0: only damped
        q_nominal: wp.array2d(dtype=scalar)  # (T or 1, n) nominal posture
        vmax: scalar  # [m/s] saturation of the position-error velocity (Kp/Kv) e
        sr_eps: scalar  # relative eigenvalue cut-off of Lambda^-1
        sr_damp: scalar  # relative damping of the task-space inverse
        jl_on: int  # joint-limit task at the top of the hierarchy
        jl_margin: scalar  # [rad] activation margin inside the limits
        jl_kp: scalar
        jl_kv: scalar

    @wp.struct
    class CWork:
        """Controller scratch (R rows per level at most, n DoFs), whitened coordinates."""

        Jr: wp.array3d(dtype=scalar)  # (T, R, n) whitened rows of the level, projected in place
        U: wp.array3d(dtype=scalar)  # (T, n, n) orthonormal basis of the higher levels (whitened)
        sig: wp.array2d(dtype=scalar)  # (T, n) eigenvalue that produced each basis vector
        G: wp.array3d(dtype=scalar)  # (T, R, R) Lambda^-1 of the level, diagonalised in place
        V: wp.array3d(dtype=scalar)  # (T, R, R) its eigenvectors
        eacc: wp.array2d(dtype=scalar)  # (T, R) xdd* - Jdot qdot - J qdd
        epos: wp.array2d(dtype=scalar)  # (T, R) marker error not explained by higher levels [m]
        z: wp.array2d(dtype=scalar)  # (T, n) whitened commanded acceleration
        zq: wp.array2d(dtype=scalar)  # (T, n) whitened joint-error estimate
        qdd: wp.array2d(dtype=scalar)  # (T, n) commanded acceleration (joint space)
        dq: wp.array2d(dtype=scalar)  # (T, n) joint-error estimate Jbar_x Dx_x (joint space)
        tmp: wp.array2d(dtype=scalar)  # (T, n)
        tmp2: wp.array2d(dtype=scalar)  # (T, n)
        nb: wp.array(dtype=wp.int32)  # (T,) basis size (rank taken by the tasks)
        dx2: wp.array(dtype=scalar)  # (T,) ||Dx_x||^2 [m^2]

    @wp.func
    def dot_rows(a: wp.array(dtype=scalar), b: wp.array(dtype=scalar), n: int):
        s = zero
        for i in range(n):
            s += a[i] * b[i]
        return s

    @wp.func
    def jacobi_eig(G: wp.array2d(dtype=scalar), V: wp.array2d(dtype=scalar), r: int, max_sweeps: int):
        """Cyclic Jacobi: on return diag(G) holds the eigenvalues of the symmetric r x r G, V the vectors."""
        for i in range(r):
            for j in range(r):
                V[i, j] = zero
            V[i, i] = one
        for sweep in range(max_sweeps):
            off = zero
            dia = zero
            for i in range(r):
                dia += G[i, i] * G[i, i]
                for j in range(i + 1, r):
                    off += G[i, j] * G[i, j]
            if off <= jacobi_tol * dia or off < tiny:
                break
            for p in range(r):
                for q in range(p + 1, r):
                    apq = G[p, q]
                    if wp.abs(apq) > tiny:
                        app = G[p, p]
                        aqq = G[q, q]
                        theta = (aqq - app) / (two * apq)
                        tt = one / (wp.abs(theta) + wp.sqrt(theta * theta + one))
                        if theta < zero:
                            tt = -tt
                        c = one / wp.sqrt(tt * tt + one)
                        s = tt * c
                        for k in range(r):
                            if k != p and k != q:
                                akp = G[k, p]
                                akq = G[k, q]
                                G[k, p] = c * akp - s * akq
                                G[p, k] = G[k, p]
                                G[k, q] = c * akq + s * akp
                                G[q, k] = G[k, q]
                        G[p, p] = app - tt * apq
                        G[q, q] = aqq + tt * apq
                        G[p, q] = zero
                        G[q, p] = zero
                        for k in range(r):
                            vkp = V[k, p]
                            vkq = V[k, q]
                            V[k, p] = c * vkp - s * vkq
                            V[k, q] = s * vkp + c * vkq

    @wp.func
    def begin(mdl: ModelArrays, t: int, c: CWork):
        for i in range(mdl.n):
            c.z[t, i] = zero
            c.zq[t, i] = zero
        c.nb[t] = 0
        c.dx2[t] = zero

    @wp.func
    def resolve_level(mdl: ModelArrays, t: int, r: int, c: CWork, tasks: Tasks):
        """Resolve one level whose r whitened rows, eacc and epos are in place.
        Returns (condition number of Lambda^-1_{k|<k}, rank added)."""
        n = mdl.n
        Jr = c.Jr[t]
        U = c.U[t]
        ref = zero
        for a in range(r):
            ref = wp.max(ref, dot_rows(Jr[a], Jr[a], n))
        nb = c.nb[t]
        for b in range(nb):
            Ub = U[b]
            for a in range(r):
                cf = dot_rows(Jr[a], Ub, n)
                if cf != zero:
                    for i in range(n):
                        Jr[a, i] = Jr[a, i] - cf * Ub[i]
        G = c.G[t]
        Vm = c.V[t]
        for a in range(r):
            for b2 in range(a, r):
                g = dot_rows(Jr[a], Jr[b2], n)
                G[a, b2] = g
                G[b2, a] = g
        jacobi_eig(G, Vm, r, 20)
        cut = tasks.sr_eps * ref
        lam2 = tasks.sr_damp * ref
        lam2 = lam2 * lam2
        smax = zero
        smin = scalar(1e30)
        added = int(0)
        z = c.z[t]
        zq = c.zq[t]
        for i in range(r):
            sig = G[i, i]
            smax = wp.max(smax, sig)
            smin = wp.min(smin, sig)
            if sig > cut and sig > tiny and nb < n:
                sq = wp.sqrt(sig)
                ve = zero
                vp = zero
                for a in range(r):
                    ve += Vm[a, i] * c.eacc[t, a]
                    vp += Vm[a, i] * c.epos[t, a]
                ga = ve * sig / (sig * sig + lam2)  # exact (lam = 0): ve / sig
                gp = vp / sig
                Un = U[nb]
                for k in range(n):
                    s = zero
                    for a in range(r):
                        s += Jr[a, k] * Vm[a, i]
                    # s = sqrt(sig) u~ ; z += u~ ve / sqrt(sig) = s ve / sig
                    Un[k] = s / sq
                    z[k] = z[k] + s * ga
                    zq[k] = zq[k] + s * gp
                c.sig[t, nb] = sig
                nb += 1
                added += 1
        c.nb[t] = nb
        ep2 = zero
        for a in range(r):
            ep2 += c.epos[t, a] * c.epos[t, a]
        c.dx2[t] = c.dx2[t] + ep2
        cond = zero
        if smax > tiny:
            cond = smax / wp.max(smin, smax * scalar(1e-16))
        return cond, added

    @wp.func
    def row_dot(Jr: wp.array2d(dtype=scalar), a: int, x: wp.array(dtype=scalar), n: int):
        s = zero
        for i in range(n):
            s += Jr[a, i] * x[i]
        return s

    @wp.func
    def joint_limit_level(mdl: ModelArrays, t: int, q: wp.array2d(dtype=scalar), qd: wp.array2d(dtype=scalar),
                          w: Work, c: CWork, tasks: Tasks):
        """Top level: joints inside ``jl_margin`` of a limit get a row pushing them back out
        (qdd_i* = jl_kp (limit - q_i) - jl_kv qd_i)."""
        n = mdl.n
        R = c.Jr.shape[1]
        Lt = w.L[t]
        Jr = c.Jr[t]
        r = int(0)
        for i in range(n):
            lo = mdl.q_lower[i] + tasks.jl_margin
            hi = mdl.q_upper[i] - tasks.jl_margin
            qi = q[t, i]
            target = qi
            if qi < lo:
                target = lo
            if qi > hi:
                target = hi
            if target != qi and r < R:
                for k in range(n):
                    Jr[r, k] = zero
                Jr[r, i] = one
                D.whiten_row1(mdl, Lt, i, Jr, r)
                c.eacc[t, r] = tasks.jl_kp * (target - qi) - tasks.jl_kv * qd[t, i] - row_dot(Jr, r, c.z[t], n)
                c.epos[t, r] = zero
                r += 1
        if r > 0:
            resolve_level(mdl, t, r, c, tasks)

    @wp.func
    def posture(mdl: ModelArrays, t: int, q: wp.array2d(dtype=scalar), qd: wp.array2d(dtype=scalar),
                w: Work, c: CWork, tasks: Tasks):
        """z += projection of D^1/2 L qdd_posture off the task basis (joint PD in the null space)."""
        n = mdl.n
        qn = tasks.q_nominal[t % tasks.q_nominal.shape[0]]
        kp = tasks.post_kp[t]
        kv = tasks.post_kv[t]
        p = c.tmp[t]
        pw = c.tmp2[t]
        for i in range(n):
            p[i] = tasks.post_mask[i] * kp * (qn[i] - q[t, i]) - kv * qd[t, i]
        D.whiten(mdl, w.L[t], p, pw)
        for b in range(c.nb[t]):
            Ub = c.U[t, b]
            cf = dot_rows(Ub, pw, n)
            for i in range(n):
                pw[i] = pw[i] - cf * Ub[i]
        for i in range(n):
            c.z[t, i] = c.z[t, i] + pw[i]

    @wp.func
    def finish(mdl: ModelArrays, t: int, w: Work, c: CWork, torque: wp.array(dtype=scalar)):
        """qdd = L^-1 D^-1/2 z and torque = A qdd + b + g."""
        Lt = w.L[t]
        D.unwhiten(mdl, Lt, c.z[t], c.qdd[t])
        for i in range(mdl.n):
            torque[i] = w.bias[t, i]
        D.whitened_force(mdl, Lt, c.z[t], torque)

    @wp.func
    def error_estimate(mdl: ModelArrays, t: int, w: Work, c: CWork):
        """dq = Jbar_x Dx_x (into c.dq) and the bound ||Jbar_x||_F ||Dx_x||."""
        Lt = w.L[t]
        D.unwhiten(mdl, Lt, c.zq[t], c.dq[t])
        jb2 = zero
        u = c.tmp2[t]
        for b in range(c.nb[t]):
            D.unwhiten(mdl, Lt, c.U[t, b], u)
            jb2 += dot_rows(u, u, mdl.n) / c.sig[t, b]
        return wp.sqrt(jb2) * wp.sqrt(c.dx2[t])

    @wp.func
    def servo(x: vec3, xd: vec3, xg: vec3, vg: vec3, ag: vec3, kp: scalar, kv: scalar, vmax: scalar):
        """xdd* = ag + kv (vg - xd) + kp (xg - x), with kp/kv (xg - x) saturated at vmax [m/s]."""
        e = xg - x
        out = ag + e * kp + (vg - xd) * kv
        if kv > zero:
            vc = e * (kp / kv)
            nv = wp.length(vc)
            if nv > vmax:
                vc = vc * (vmax / nv)
            out = ag + (vg + vc - xd) * kv
        return out

    return SimpleNamespace(**{k: v for k, v in locals().items() if not k.startswith("_")})
