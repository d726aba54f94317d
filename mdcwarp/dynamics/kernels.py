"""Warp building blocks of the batched articulated dynamics, generated per scalar type.

``get(scalar)`` returns a namespace of Warp structs, functions and kernels for ``wp.float32`` or
``wp.float64``. Every function works on one trial ``t`` (one thread per trial), so a kernel that
chains them does the whole step for a trial without synchronisation; on the CPU the threads run
one after another, on a GPU side by side.

Conventions (Featherstone's spatial algebra in world coordinates about the world origin):

- a motion vector is a pair (w, v): angular part w and linear velocity v of the body-fixed point
  that is at the world origin; a force is (n, f): moment about the origin and force.
- link ``i`` has motion subspace ``S_i = (z_i, o_i x z_i)`` (hinge about world axis z_i through
  point o_i) or ``(0, z_i)`` (slide). A point x on link i moves with ``v_x = Sv + Sw x x``.
- composite inertias are plain sums in this frame, so CRBA needs no frame transforms.
- gravity enters RNEA as a base acceleration ``a_0 = (0, -g)``.

Shapes use T trials, n DoFs (links), M markers, V model variants (``model_id[t]`` picks one).
"""

# no `from __future__ import annotations`: Warp resolves the closure types in annotations eagerly
from types import SimpleNamespace

import warp as wp

from .. import native
from .._warp import per_scalar
from ..types import HINGE, structs

__all__ = ["get", "get_tree"]


def _build(scalar):  # noqa: C901 - one closure per scalar type keeps the Warp code generic
    S = structs(scalar)
    vec3, mat33 = S.vec3, S.mat33
    ModelArrays, Work = S.ModelArrays, S.Work

    zero = scalar(0.0)
    one = scalar(1.0)

    @wp.func
    def rot_axis(a: vec3, angle: scalar):
        c = wp.cos(angle)
        s = wp.sin(angle)
        C = one - c
        x = a[0]
        y = a[1]
        z = a[2]
        return mat33(
            c + x * x * C, x * y * C - z * s, x * z * C + y * s,
            y * x * C + z * s, c + y * y * C, y * z * C - x * s,
            z * x * C - y * s, z * y * C + x * s, c + z * z * C,
        )

    @wp.func
    def skew_sq(c: vec3):
        """(|c|^2 I - c c^T): the parallel-axis term per unit mass."""
        d = wp.dot(c, c)
        return mat33(
            d - c[0] * c[0], -c[0] * c[1], -c[0] * c[2],
            -c[1] * c[0], d - c[1] * c[1], -c[1] * c[2],
            -c[2] * c[0], -c[2] * c[1], d - c[2] * c[2],
        )

    @wp.func
    def link_frame(mdl: ModelArrays, v: int, i: int, Rp: mat33, pp: vec3, qi: scalar):
        """Orientation, origin [m] and motion subspace (angular sw, linear sv) of link i, from its
        parent's orientation Rp and origin pp and its joint coordinate qi."""
        ax = mdl.axis[i]
        z = Rp * ax
        o = pp + Rp * mdl.pos0[v, i]
        Ri = Rp
        sw = vec3(zero)
        sv = z
        if mdl.jtype[i] == HINGE:
            Ri = Rp * rot_axis(ax, qi)
            sw = z
            sv = wp.cross(o, z)
        else:
            o = o + z * qi
        return Ri, o, sw, sv

    @wp.func
    def link_inertia(mdl: ModelArrays, v: int, i: int, Ri: mat33, o: vec3):
        """First moment m c [kg m] and rotational inertia about the world origin [kg m^2] of link i
        (zero for a massless link inside a multi-DoF joint)."""
        m = mdl.mass[v, i]
        hh = vec3(zero)
        Io = mat33(zero)
        if m != zero:
            c = o + Ri * mdl.com[v, i]
            hh = c * m
            Io = Ri * mdl.inertia[v, i] * wp.transpose(Ri) + skew_sq(c) * m
        return hh, Io

    @wp.func
    def bias_acc(apw: vec3, apv: vec3, vw: vec3, vv: vec3, sw: vec3, sv: vec3, qdi: scalar):
        """Spatial acceleration of a link with qdd = 0: the parent's plus (V x S) qd."""
        aw = apw + wp.cross(vw, sw) * qdi
        av = apv + (wp.cross(vw, sv) + wp.cross(vv, sw)) * qdi
        return aw, av

    @wp.func
    def link_force(m: scalar, hh: vec3, Io: mat33, aw: vec3, av: vec3, vw: vec3, vv: vec3):
        """Spatial force I a + V x* (I V) of a link (zero when massless)."""
        fw = vec3(zero)
        fv = vec3(zero)
        if m != zero:
            # I a  and  I V
            nw = Io * aw + wp.cross(hh, av)
            nf = av * m - wp.cross(hh, aw)
            pw = Io * vw + wp.cross(hh, vv)
            pf = vv * m - wp.cross(hh, vw)
            # V x* (I V)
            fw = nw + wp.cross(vw, pw) + wp.cross(vv, pf)
            fv = nf + wp.cross(vw, pf)
        return fw, fv

    @wp.func
    def mass_column(mdl: ModelArrays, t: int, w: Work, M: wp.array2d(dtype=scalar), i: int, cm: scalar, ch: vec3,
                    cI: mat33, full: int):
        """Column i of A from link i's composite inertia (mass cm, first moment ch, rotational cI):
        the lower tree entries M[i, j] (j = i and its ancestors), and M[j, i] too when ``full``."""
        sw = w.sw[t, i]
        sv = w.sv[t, i]
        Fw = cI * sw + wp.cross(ch, sv)
        Fv = sv * cm - wp.cross(ch, sw)
        j = int(i)
        while j >= 0:
            a = wp.dot(w.sw[t, j], Fw) + wp.dot(w.sv[t, j], Fv)
            M[i, j] = a
            if full != 0:
                M[j, i] = a
            j = mdl.parent[j]

    @wp.func
    def forward_kinematics(mdl: ModelArrays, v: int, t: int, q: wp.array2d(dtype=scalar),
                           qd: wp.array2d(dtype=scalar), w: Work):
        """Link poses, motion subspaces, spatial velocities and inertias of trial t."""
        ident = wp.identity(n=3, dtype=scalar)
        for i in range(mdl.n):
            par = mdl.parent[i]
            Rp = ident
            pp = vec3(zero)
            vwp = vec3(zero)
            vvp = vec3(zero)
            if par >= 0:
                Rp = w.R[t, par]
                pp = w.p[t, par]
                vwp = w.vw[t, par]
                vvp = w.vv[t, par]
            Ri, o, sw, sv = link_frame(mdl, v, i, Rp, pp, q[t, i])
            w.R[t, i] = Ri
            w.p[t, i] = o
            w.sw[t, i] = sw
            w.sv[t, i] = sv
            w.vw[t, i] = vwp + sw * qd[t, i]
            w.vv[t, i] = vvp + sv * qd[t, i]
            hh, Io = link_inertia(mdl, v, i, Ri, o)
            w.h[t, i] = hh
            w.Io[t, i] = Io

    @wp.func
    def rnea(mdl: ModelArrays, v: int, t: int, qd: wp.array2d(dtype=scalar), qdd: wp.array2d(dtype=scalar),
             use_qdd: int, gravity_on: int, w: Work, tau: wp.array2d(dtype=scalar)):
        """Inverse dynamics tau = A qdd + b + g (qdd taken as 0 unless use_qdd; g only if gravity_on).

        With use_qdd = 0 and gravity_on = 1 the accelerations left in w.aw/w.av are the bias
        accelerations used for the markers' Jdot qdot.
        """
        a0 = vec3(zero)
        if gravity_on != 0:
            a0 = -mdl.gravity
        for i in range(mdl.n):
            par = mdl.parent[i]
            apw = vec3(zero)
            apv = a0
            if par >= 0:
                apw = w.aw[t, par]
                apv = w.av[t, par]
            sw = w.sw[t, i]
            sv = w.sv[t, i]
            vw = w.vw[t, i]
            vv = w.vv[t, i]
            aw, av = bias_acc(apw, apv, vw, vv, sw, sv, qd[t, i])
            if use_qdd != 0:
                aw = aw + sw * qdd[t, i]
                av = av + sv * qdd[t, i]
            w.aw[t, i] = aw
            w.av[t, i] = av
            fw, fv = link_force(mdl.mass[v, i], w.h[t, i], w.Io[t, i], aw, av, vw, vv)
            w.fw[t, i] = fw
            w.fv[t, i] = fv
        for k in range(mdl.n):
            i = mdl.n - 1 - k
            fw = w.fw[t, i]
            fv = w.fv[t, i]
            tau[t, i] = wp.dot(w.sw[t, i], fw) + wp.dot(w.sv[t, i], fv)
            par = mdl.parent[i]
            if par >= 0:
                w.fw[t, par] = w.fw[t, par] + fw
                w.fv[t, par] = w.fv[t, par] + fv

    @wp.func
    def crba_into(mdl: ModelArrays, v: int, t: int, w: Work, M: wp.array2d(dtype=scalar), full: int):
        """Joint-space mass matrix by composite rigid bodies into M (n x n): the lower tree entries,
        and the upper ones too when ``full``. Entries off the tree are never written (zero)."""
        for i in range(mdl.n):
            w.cm[t, i] = mdl.mass[v, i]
            w.ch[t, i] = w.h[t, i]
            w.cI[t, i] = w.Io[t, i]
        for k in range(mdl.n):
            i = mdl.n - 1 - k
            par = mdl.parent[i]
            if par >= 0:
                w.cm[t, par] = w.cm[t, par] + w.cm[t, i]
                w.ch[t, par] = w.ch[t, par] + w.ch[t, i]
                w.cI[t, par] = w.cI[t, par] + w.cI[t, i]
        for i in range(mdl.n):
            mass_column(mdl, t, w, M, i, w.cm[t, i], w.ch[t, i], w.cI[t, i], full)

    @wp.func
    def dynamics_terms(mdl: ModelArrays, v: int, t: int, q: wp.array2d(dtype=scalar), qd: wp.array2d(dtype=scalar),
                       w: Work, M: wp.array2d(dtype=scalar)):
        """forward_kinematics, the bias pass of rnea (b + g into w.bias, bias accelerations in
        w.aw/w.av) and crba_into(M, lower tree entries) in two sweeps instead of five: one
        root-to-leaf (poses, velocities, bias accelerations, link forces, composite inertias
        seeded), one leaf-to-root (bias torques, forces and composites to the parent, then column
        i of A, whose composite is complete once every child has been added). Each link's pose,
        velocity and inertia are used while still in registers, and w.h / w.Io are not written.
        Poses and velocities (w.R, w.p, w.vw, w.vv, w.aw, w.av) are stored only where
        ``mdl.keep`` is set (what the markers and the branch points need); w.sw, w.sv for all.
        Massless links (``mdl.body`` 0) skip their inertia and force, which are zero."""
        ident = wp.identity(n=3, dtype=scalar)
        a0 = -mdl.gravity
        # link i-1's values stay in registers: a link whose parent is the previous one (most of
        # them: the DoFs of one joint, the links of a limb) takes them from there, not from memory
        Rc = ident
        pc = vec3(zero)
        vwc = vec3(zero)
        vvc = vec3(zero)
        awc = vec3(zero)
        avc = a0
        for i in range(mdl.n):
            par = mdl.parent[i]
            Rp = ident
            pp = vec3(zero)
            vwp = vec3(zero)
            vvp = vec3(zero)
            apw = vec3(zero)
            apv = a0
            if par >= 0 and par == i - 1:
                Rp = Rc
                pp = pc
                vwp = vwc
                vvp = vvc
                apw = awc
                apv = avc
            elif par >= 0:
                Rp = w.R[t, par]
                pp = w.p[t, par]
                vwp = w.vw[t, par]
                vvp = w.vv[t, par]
                apw = w.aw[t, par]
                apv = w.av[t, par]
            qdi = qd[t, i]
            Ri, o, sw, sv = link_frame(mdl, v, i, Rp, pp, q[t, i])
            vw = vwp + sw * qdi
            vv = vvp + sv * qdi
            aw, av = bias_acc(apw, apv, vw, vv, sw, sv, qdi)
            w.sw[t, i] = sw
            w.sv[t, i] = sv
            if mdl.keep[i] != 0:  # read later: by a child other than the next link, or for markers
                w.R[t, i] = Ri
                w.p[t, i] = o
                w.vw[t, i] = vw
                w.vv[t, i] = vv
                w.aw[t, i] = aw
                w.av[t, i] = av
            Rc = Ri
            pc = o
            vwc = vw
            vvc = vv
            awc = aw
            avc = av
            if mdl.body[i] != 0:  # massless links (the inner DoFs of a joint) add nothing
                m = mdl.mass[v, i]
                hh, Io = link_inertia(mdl, v, i, Ri, o)
                fw, fv = link_force(m, hh, Io, aw, av, vw, vv)
                w.fw[t, i] = fw
                w.fv[t, i] = fv
                w.cm[t, i] = m
                w.ch[t, i] = hh
                w.cI[t, i] = Io
        # leaf to root: what link i+1 passes to its parent i stays in registers (carry) when
        # that parent is i; other children add theirs in memory, read when i comes
        cfw = vec3(zero)
        cfv = vec3(zero)
        ccm = zero
        cch = vec3(zero)
        ccI = mat33(zero)
        for k in range(mdl.n):
            i = mdl.n - 1 - k
            par = mdl.parent[i]
            fw = cfw
            fv = cfv
            cm = ccm
            hh = cch
            cI = ccI
            if mdl.body[i] != 0:
                fw = w.fw[t, i] + cfw
                fv = w.fv[t, i] + cfv
                cm = w.cm[t, i] + ccm
                hh = w.ch[t, i] + cch
                cI = w.cI[t, i] + ccI
            w.bias[t, i] = wp.dot(w.sw[t, i], fw) + wp.dot(w.sv[t, i], fv)
            cfw = vec3(zero)
            cfv = vec3(zero)
            ccm = zero
            cch = vec3(zero)
            ccI = mat33(zero)
            if par >= 0 and par == i - 1:
                cfw = fw
                cfv = fv
                ccm = cm
                cch = hh
                ccI = cI
            elif par >= 0:
                w.fw[t, par] = w.fw[t, par] + fw
                w.fv[t, par] = w.fv[t, par] + fv
                w.cm[t, par] = w.cm[t, par] + cm
                w.ch[t, par] = w.ch[t, par] + hh
                w.cI[t, par] = w.cI[t, par] + cI
            mass_column(mdl, t, w, M, i, cm, hh, cI, 0)

    @wp.func
    def crba(mdl: ModelArrays, v: int, t: int, w: Work):
        """Joint-space mass matrix A (composite rigid bodies) into w.A[t] (symmetric, tree entries)."""
        crba_into(mdl, v, t, w, w.A[t], 1)

    @wp.func
    def ltdl_inplace(mdl: ModelArrays, Lt: wp.array2d(dtype=scalar)):
        """Factor the lower tree entries of A held in Lt into A = L^T D L in place (Featherstone's
        LTDL: no fill-in for a parent-before-child numbering). Returns the smallest pivot."""
        for kk in range(mdl.n):
            k = mdl.n - 1 - kk
            dk = Lt[k, k]
            i = mdl.parent[k]
            while i >= 0:
                a = Lt[k, i] / dk
                j = int(i)
                while j >= 0:
                    Lt[i, j] = Lt[i, j] - a * Lt[k, j]
                    j = mdl.parent[j]
                Lt[k, i] = a
                i = mdl.parent[i]
        dmin = Lt[0, 0]
        for i in range(mdl.n):
            dmin = wp.min(dmin, Lt[i, i])
        return dmin

    @wp.func
    def ltdl(mdl: ModelArrays, t: int, w: Work):
        """Factor w.A[t] into w.L[t] (copy of the tree entries, then in place). Returns min pivot."""
        for i in range(mdl.n):
            j = int(i)
            while j >= 0:
                w.L[t, i, j] = w.A[t, i, j]
                j = mdl.parent[j]
        return ltdl_inplace(mdl, w.L[t])

    @wp.func
    def ltdl_solve(mdl: ModelArrays, Lt: wp.array2d(dtype=scalar), x: wp.array(dtype=scalar)):
        """Solve A y = x in place, with Lt the (n, n) factor of one trial."""
        for kk in range(mdl.n):
            k = mdl.n - 1 - kk
            xk = x[k]
            i = mdl.parent[k]
            while i >= 0:
                x[i] = x[i] - Lt[k, i] * xk
                i = mdl.parent[i]
        for k in range(mdl.n):
            x[k] = x[k] / Lt[k, k]
        for k in range(mdl.n):
            s = x[k]
            i = mdl.parent[k]
            while i >= 0:
                s = s - Lt[k, i] * x[i]
                i = mdl.parent[i]
            x[k] = s

    @wp.func
    def whiten_rows3(mdl: ModelArrays, Lt: wp.array2d(dtype=scalar), leaf: int, J: wp.array2d(dtype=scalar), row: int):
        """Rows row..row+2 of J, non-zero only on the ancestors of link ``leaf``, become
        D^-1/2 L^-T J^T in place (only that ancestor path is touched), so that
        J A^-1 J^T = Jw Jw^T and J qdd = Jw z with z = D^1/2 L qdd."""
        k = int(leaf)
        while k >= 0:
            x0 = J[row, k]
            x1 = J[row + 1, k]
            x2 = J[row + 2, k]
            i = mdl.parent[k]
            while i >= 0:
                lk = Lt[k, i]
                J[row, i] = J[row, i] - lk * x0
                J[row + 1, i] = J[row + 1, i] - lk * x1
                J[row + 2, i] = J[row + 2, i] - lk * x2
                i = mdl.parent[i]
            s = one / wp.sqrt(Lt[k, k])
            J[row, k] = x0 * s
            J[row + 1, k] = x1 * s
            J[row + 2, k] = x2 * s
            k = mdl.parent[k]

    @wp.func
    def whiten_row1(mdl: ModelArrays, Lt: wp.array2d(dtype=scalar), leaf: int, J: wp.array2d(dtype=scalar), row: int):
        """Single-row version of whiten_rows3."""
        k = int(leaf)
        while k >= 0:
            x0 = J[row, k]
            i = mdl.parent[k]
            while i >= 0:
                J[row, i] = J[row, i] - Lt[k, i] * x0
                i = mdl.parent[i]
            J[row, k] = x0 / wp.sqrt(Lt[k, k])
            k = mdl.parent[k]

    @wp.func
    def unwhiten(mdl: ModelArrays, Lt: wp.array2d(dtype=scalar), z: wp.array(dtype=scalar), out: wp.array(dtype=scalar)):
        """out = L^-1 D^-1/2 z (joint space from whitened coordinates)."""
        for k in range(mdl.n):
            s = z[k] / wp.sqrt(Lt[k, k])
            i = mdl.parent[k]
            while i >= 0:
                s = s - Lt[k, i] * out[i]
                i = mdl.parent[i]
            out[k] = s

    @wp.func
    def whiten(mdl: ModelArrays, Lt: wp.array2d(dtype=scalar), x: wp.array(dtype=scalar), out: wp.array(dtype=scalar)):
        """out = D^1/2 L x (whitened coordinates of a joint-space vector)."""
        for k in range(mdl.n):
            s = x[k]
            i = mdl.parent[k]
            while i >= 0:
                s = s + Lt[k, i] * x[i]
                i = mdl.parent[i]
            out[k] = s * wp.sqrt(Lt[k, k])

    @wp.func
    def whitened_force(mdl: ModelArrays, Lt: wp.array2d(dtype=scalar), z: wp.array(dtype=scalar), out: wp.array(dtype=scalar)):
        """out += L^T D^1/2 z, i.e. A qdd for qdd = L^-1 D^-1/2 z."""
        for kk in range(mdl.n):
            k = mdl.n - 1 - kk
            y = z[k] * wp.sqrt(Lt[k, k])
            out[k] = out[k] + y
            i = mdl.parent[k]
            while i >= 0:
                out[i] = out[i] + Lt[k, i] * y
                i = mdl.parent[i]

    @wp.func
    def marker_kinematics(mdl: ModelArrays, v: int, t: int, m: int, w: Work):
        """World position [m], velocity [m/s] and bias acceleration Jdot qdot [m/s^2] of marker m.

        Needs forward_kinematics and the bias pass of rnea (use_qdd = 0, gravity_on = 1).
        """
        b = mdl.marker_link[m]
        off = mdl.marker_offset[v, m]
        x = off
        xd = vec3(zero)
        xdd = vec3(zero)
        if b >= 0:
            x = w.p[t, b] + w.R[t, b] * off
            om = w.vw[t, b]
            xd = w.vv[t, b] + wp.cross(om, x)
            xdd = (w.av[t, b] + mdl.gravity) + wp.cross(w.aw[t, b], x) + wp.cross(om, xd)
        return x, xd, xdd

    @wp.func
    def marker_position(mdl: ModelArrays, v: int, t: int, m: int, w: Work):
        b = mdl.marker_link[m]
        off = mdl.marker_offset[v, m]
        x = off
        if b >= 0:
            x = w.p[t, b] + w.R[t, b] * off
        return x

    @wp.func
    def marker_jacobian(mdl: ModelArrays, t: int, m: int, x: vec3, w: Work, J: wp.array2d(dtype=scalar), row: int):
        """Write the 3 x n Jacobian of marker m (at world point x) into rows row..row+2 of J."""
        for i in range(mdl.n):
            J[row, i] = zero
            J[row + 1, i] = zero
            J[row + 2, i] = zero
        j = mdl.marker_link[m]
        while j >= 0:
            col = w.sv[t, j] + wp.cross(w.sw[t, j], x)
            J[row, j] = col[0]
            J[row + 1, j] = col[1]
            J[row + 2, j] = col[2]
            j = mdl.parent[j]

    @wp.func
    def marker_rows(mdl: ModelArrays, t: int, m: int, x: vec3, w: Work, Lt: wp.array2d(dtype=scalar),
                    J: wp.array2d(dtype=scalar), row: int, z: wp.array(dtype=scalar), zq: wp.array(dtype=scalar),
                    dz: wp.array(dtype=scalar), dzq: wp.array(dtype=scalar), nrm: wp.array(dtype=scalar)):
        """A marker's three task rows: Jacobian (marker_jacobian) whitened in place (whiten_rows3),
        and their products with the whitened vectors z and zq and their squared norms, summed
        along the marker's path (the rows vanish elsewhere), into dz, dzq, nrm [row..row+2]."""
        marker_jacobian(mdl, t, m, x, w, J, row)
        leaf = mdl.marker_link[m]
        whiten_rows3(mdl, Lt, leaf, J, row)
        a = vec3(zero)
        b = vec3(zero)
        n2 = vec3(zero)
        k = int(leaf)
        while k >= 0:
            jk = vec3(J[row, k], J[row + 1, k], J[row + 2, k])
            a = a + jk * z[k]
            b = b + jk * zq[k]
            n2 = n2 + wp.cw_mul(jk, jk)
            k = mdl.parent[k]
        for c in range(3):
            dz[row + c] = a[c]
            dzq[row + c] = b[c]
            nrm[row + c] = n2[c]

    # ---------------------------------------------------------------- kernels (the Dynamics API and tests)

    @wp.kernel(enable_backward=False, module="unique")
    def kinematics_kernel(mdl: ModelArrays, model_id: wp.array(dtype=wp.int32), q: wp.array2d(dtype=scalar),
                          qd: wp.array2d(dtype=scalar), w: Work, markers: wp.array(dtype=wp.int32),
                          x_out: wp.array2d(dtype=vec3), xd_out: wp.array2d(dtype=vec3),
                          xdd_out: wp.array2d(dtype=vec3), J_out: wp.array3d(dtype=scalar)):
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
    def inverse_dynamics_kernel(mdl: ModelArrays, model_id: wp.array(dtype=wp.int32), q: wp.array2d(dtype=scalar),
                                qd: wp.array2d(dtype=scalar), qdd: wp.array2d(dtype=scalar), use_qdd: int,
                                gravity_on: int, w: Work, tau: wp.array2d(dtype=scalar)):
        t = wp.tid()
        v = model_id[t]
        forward_kinematics(mdl, v, t, q, qd, w)
        rnea(mdl, v, t, qd, qdd, use_qdd, gravity_on, w, tau)

    @wp.kernel(enable_backward=False, module="unique")
    def mass_matrix_kernel(mdl: ModelArrays, model_id: wp.array(dtype=wp.int32), q: wp.array2d(dtype=scalar),
                           qd: wp.array2d(dtype=scalar), w: Work):
        t = wp.tid()
        v = model_id[t]
        forward_kinematics(mdl, v, t, q, qd, w)
        crba(mdl, v, t, w)

    @wp.kernel(enable_backward=False, module="unique")
    def terms_kernel(mdl: ModelArrays, model_id: wp.array(dtype=wp.int32), q: wp.array2d(dtype=scalar),
                     qd: wp.array2d(dtype=scalar), w: Work):
        """The step's fused pass (dynamics_terms): bias into w.bias, A's lower tree entries into w.A."""
        t = wp.tid()
        dynamics_terms(mdl, model_id[t], t, q, qd, w, w.A[t])

    @wp.kernel(enable_backward=False, module="unique")
    def forward_dynamics_kernel(mdl: ModelArrays, model_id: wp.array(dtype=wp.int32), q: wp.array2d(dtype=scalar),
                                qd: wp.array2d(dtype=scalar), tau: wp.array2d(dtype=scalar), gravity_on: int,
                                w: Work, qdd: wp.array2d(dtype=scalar), pivot_out: wp.array(dtype=scalar)):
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
    def integrate_kernel(mdl: ModelArrays, model_id: wp.array(dtype=wp.int32), q: wp.array2d(dtype=scalar),
                         qd: wp.array2d(dtype=scalar), tau: wp.array2d(dtype=scalar), dt: scalar, nsteps: int,
                         gravity_on: int, w: Work, qdd: wp.array2d(dtype=scalar)):
        """nsteps of semi-implicit Euler under constant joint torques tau (per trial, no sync)."""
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
                q[t, i] = q[t, i] + dt * qd[t, i]

    return SimpleNamespace(**{k: v for k, v in locals().items() if not k.startswith("_")})


get = per_scalar(_build)


def _build_tree(scalar, parent: tuple, leaves: tuple = ()):
    """``get(scalar)`` with the tree solves replaced by native code compiled for the skeleton
    ``parent`` (tuple of parent indices, -1 = world) and, for the marker rows, the links in
    ``leaves`` (those that carry markers; another link takes the generic rows); structs and the
    other functions are shared with ``get(scalar)``, so arrays allocated for one work with the other."""
    D = get(scalar)
    N = native.tree_funcs(scalar, parent, leaves)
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
