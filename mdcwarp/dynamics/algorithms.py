"""The recursive algorithms of one trial: forward kinematics, recursive Newton-Euler (bias
forces), composite rigid bodies (mass matrix), and the fused pass of the step that does all
three in two sweeps.

Generic over the scalar type; ``mdl`` is a ``types.ModelArrays``, ``w`` a ``types.Work``, t the
trial. Conventions: :mod:`mdcwarp.dynamics`.
"""

# no `from __future__ import annotations`: Warp reads the annotations as types
from typing import Any

import warp as wp

from .spatial import bias_acc, link_force, link_frame, link_inertia

__all__ = ["mass_column", "forward_kinematics", "rnea", "crba_into", "crba", "dynamics_terms"]


@wp.func
def mass_column(mdl: Any, t: int, w: Any, M: wp.array2d(dtype=Any), i: int, cm: Any, ch: Any,
                cI: Any, full: int):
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
def forward_kinematics(mdl: Any, v: int, t: int, q: wp.array2d(dtype=Any),
                       qd: wp.array2d(dtype=Any), w: Any):
    """Link poses, motion subspaces, spatial velocities and inertias of trial t."""
    ident = wp.identity(n=3, dtype=type(mdl.mass).dtype)
    vzero = type(mdl.com).dtype()
    qt = q[t]
    for i in range(mdl.n):
        par = mdl.parent[i]
        Rp = ident
        pp = vzero
        vwp = vzero
        vvp = vzero
        if par >= 0:
            Rp = w.R[t, par]
            pp = w.p[t, par]
            vwp = w.vw[t, par]
            vvp = w.vv[t, par]
        Ri, o, sw, sv = link_frame(mdl, v, i, Rp, pp, qt)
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
def rnea(mdl: Any, v: int, t: int, qd: wp.array2d(dtype=Any), qdd: wp.array2d(dtype=Any),
         use_qdd: int, gravity_on: int, w: Any, tau: wp.array2d(dtype=Any)):
    """Inverse dynamics tau = A qdd + b + g (qdd taken as 0 unless use_qdd; g only if gravity_on).

    With use_qdd = 0 and gravity_on = 1 the accelerations left in w.aw/w.av are the bias
    accelerations used for the markers' Jdot qdot.
    """
    vzero = type(mdl.com).dtype()
    a0 = vzero
    if gravity_on != 0:
        a0 = -mdl.gravity
    for i in range(mdl.n):
        par = mdl.parent[i]
        apw = vzero
        apv = a0
        if par >= 0:
            apw = w.aw[t, par]
            apv = w.av[t, par]
        sw = w.sw[t, i]
        sv = w.sv[t, i]
        vw = w.vw[t, i]
        vv = w.vv[t, i]
        jp = mdl.jparent[i]
        jvw = vzero
        jvv = vzero
        if jp >= 0:
            jvw = w.vw[t, jp]
            jvv = w.vv[t, jp]
        aw, av = bias_acc(apw, apv, jvw, jvv, sw, sv, qd[t, i])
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
def crba_into(mdl: Any, v: int, t: int, w: Any, M: wp.array2d(dtype=Any), full: int):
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
def crba(mdl: Any, v: int, t: int, w: Any):
    """Joint-space mass matrix A (composite rigid bodies) into w.A[t] (symmetric, tree entries)."""
    crba_into(mdl, v, t, w, w.A[t], 1)


@wp.func
def dynamics_terms(mdl: Any, v: int, t: int, q: wp.array2d(dtype=Any), qd: wp.array2d(dtype=Any),
                   w: Any, M: wp.array2d(dtype=Any)):
    """forward_kinematics, the bias pass of rnea (b + g into w.bias, bias accelerations in
    w.aw/w.av) and crba_into(M, lower tree entries) in two sweeps instead of five: one
    root-to-leaf (poses, velocities, bias accelerations, link forces, composite inertias
    seeded), one leaf-to-root (bias torques, forces and composites to the parent, then column
    i of A, whose composite is complete once every child has been added). Each link's pose,
    velocity and inertia are used while still in registers, and w.h / w.Io are not written.
    Poses and velocities (w.R, w.p, w.vw, w.vv, w.aw, w.av) are stored only where
    ``mdl.keep`` is set (what the markers and the branch points need); w.sw, w.sv for all.
    Massless links (``mdl.body`` 0) skip their inertia and force, which are zero."""
    ident = wp.identity(n=3, dtype=type(mdl.mass).dtype)
    zero = type(mdl.mass).dtype(0.0)
    vzero = type(mdl.com).dtype()
    mzero = type(mdl.inertia).dtype()
    a0 = -mdl.gravity
    # link i-1's values stay in registers: a link whose parent is the previous one (most of
    # them: the DoFs of one joint, the links of a limb) takes them from there, not from memory
    Rc = ident
    pc = vzero
    vwc = vzero
    vvc = vzero
    awc = vzero
    avc = a0
    jvw = vzero  # velocity of the link that turns the current DoF's axis (a ball's parent)
    jvv = vzero
    qt = q[t]
    for i in range(mdl.n):
        par = mdl.parent[i]
        Rp = ident
        pp = vzero
        vwp = vzero
        vvp = vzero
        apw = vzero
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
        Ri, o, sw, sv = link_frame(mdl, v, i, Rp, pp, qt)
        vw = vwp + sw * qdi
        vv = vvp + sv * qdi
        if mdl.jparent[i] == par:  # a joint's first DoF (inside a ball the ball's parent stays)
            jvw = vwp
            jvv = vvp
        aw, av = bias_acc(apw, apv, jvw, jvv, sw, sv, qdi)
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
    cfw = vzero
    cfv = vzero
    ccm = zero
    cch = vzero
    ccI = mzero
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
        cfw = vzero
        cfv = vzero
        ccm = zero
        cch = vzero
        ccI = mzero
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
