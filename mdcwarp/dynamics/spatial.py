"""Per-link spatial algebra (Featherstone, world coordinates about the origin): joint rotations,
link frames and motion subspaces, link inertias, bias accelerations and link forces.

Generic over the scalar type (the argument types decide). Conventions: :mod:`mdcwarp.dynamics`.
"""

# no `from __future__ import annotations`: Warp reads the annotations as types
from typing import Any

import warp as wp

from ..types import BALL, HINGE
from .joints import ball_first, quat_rotation

__all__ = ["rot_axis", "skew_sq", "link_frame", "link_inertia", "bias_acc", "link_force"]


@wp.func
def rot_axis(a: Any, angle: Any):
    c = wp.cos(angle)
    s = wp.sin(angle)
    C = type(angle)(1.0) - c
    x = a[0]
    y = a[1]
    z = a[2]
    return wp.matrix(
        c + x * x * C, x * y * C - z * s, x * z * C + y * s,
        y * x * C + z * s, c + y * y * C, y * z * C - x * s,
        z * x * C - y * s, z * y * C + x * s, c + z * z * C, shape=(3, 3),
    )


@wp.func
def skew_sq(c: Any):
    """(|c|^2 I - c c^T): the parallel-axis term per unit mass."""
    d = wp.dot(c, c)
    return wp.matrix(
        d - c[0] * c[0], -c[0] * c[1], -c[0] * c[2],
        -c[1] * c[0], d - c[1] * c[1], -c[1] * c[2],
        -c[2] * c[0], -c[2] * c[1], d - c[2] * c[2], shape=(3, 3),
    )


@wp.func
def link_frame(mdl: Any, v: int, i: int, Rp: Any, pp: Any, qt: Any):
    """Orientation, origin [m] and motion subspace (angular sw, linear sv) of link i, from its
    parent's orientation Rp and origin pp and the trial's position state qt (nq,).

    A hinge turns its link about the axis (parent frame), a slide moves it along it; the first
    DoF of a ball turns its link by the joint's quaternion and the ball's other two share that
    frame, so a ball's axes are the segment's own x, y, z."""
    ax = mdl.axis[i]
    a = mdl.qadr[i]
    o = pp + Rp * mdl.pos0[v, i]
    Ri = Rp
    z = Rp * ax
    sw = type(ax)()
    sv = z
    if mdl.jtype[i] == HINGE:
        Ri = Rp * rot_axis(ax, qt[a])
        sw = z
        sv = wp.cross(o, z)
    elif mdl.jtype[i] == BALL:
        if ball_first(mdl, i):  # the ball's first DoF carries its rotation
            Ri = Rp * quat_rotation(qt[a], qt[a + 1], qt[a + 2], qt[a + 3])
        z = Ri * ax
        sw = z
        sv = wp.cross(o, z)
    else:
        o = o + z * qt[a]
    return Ri, o, sw, sv


@wp.func
def link_inertia(mdl: Any, v: int, i: int, Ri: Any, o: Any):
    """First moment m c [kg m] and rotational inertia about the world origin [kg m^2] of link i
    (zero for a massless link inside a multi-DoF joint)."""
    m = mdl.mass[v, i]
    hh = type(o)()
    Io = type(Ri)()
    if m != type(m)(0.0):
        c = o + Ri * mdl.com[v, i]
        hh = c * m
        Io = Ri * mdl.inertia[v, i] * wp.transpose(Ri) + skew_sq(c) * m
    return hh, Io


@wp.func
def bias_acc(apw: Any, apv: Any, vw: Any, vv: Any, sw: Any, sv: Any, qdi: Any):
    """Spatial acceleration of a link with qdd = 0: the parent's plus (V x S) qd, V the velocity
    of the link that turns S (``ModelArrays.jparent``: for one DoF its own or, the same product,
    its parent's; inside a ball the ball's parent, since the ball's axes turn with the segment)."""
    aw = apw + wp.cross(vw, sw) * qdi
    av = apv + (wp.cross(vw, sv) + wp.cross(vv, sw)) * qdi
    return aw, av


@wp.func
def link_force(m: Any, hh: Any, Io: Any, aw: Any, av: Any, vw: Any, vv: Any):
    """Spatial force I a + V x* (I V) of a link (zero when massless)."""
    fw = type(hh)()
    fv = type(hh)()
    if m != type(m)(0.0):
        # I a  and  I V
        nw = Io * aw + wp.cross(hh, av)
        nf = av * m - wp.cross(hh, aw)
        pw = Io * vw + wp.cross(hh, vv)
        pf = vv * m - wp.cross(hh, vw)
        # V x* (I V)
        fw = nw + wp.cross(vw, pw) + wp.cross(vv, pf)
        fv = nf + wp.cross(vw, pf)
    return fw, fv
