"""Joint coordinates on the device: a link's rotation from the position state, integration of
the position state on its manifold, and the velocity that takes one posture to another.

A ball joint's three DoFs (``BALL``) share one unit quaternion (w, x, y, z) at ``mdl.qadr``;
its velocity is the angular velocity in the segment frame, so the quaternion advances by
``q ⊗ exp(ω dt / 2)`` (MuJoCo's ball and free joints). Hinges and slides have one coordinate
each. Generic over the scalar type (the argument types decide).
"""

# no `from __future__ import annotations`: Warp reads the annotations as types
from typing import Any

import warp as wp

from ..types import BALL

__all__ = ["quat_rotation", "quat_mul", "quat_exp_step", "ball_first", "integrate_positions", "dof_difference",
           "ball_coordinates"]


@wp.func
def quat_rotation(qw: Any, qx: Any, qy: Any, qz: Any):
    """Rotation matrix of the quaternion (w, x, y, z), normalised here (integration keeps it
    unit to rounding; this keeps the frame orthonormal whatever the caller passes)."""
    one = type(qw)(1.0)
    two = type(qw)(2.0)
    s = one / wp.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
    w = qw * s
    x = qx * s
    y = qy * s
    z = qz * s
    return wp.matrix(
        one - two * (y * y + z * z), two * (x * y - w * z), two * (x * z + w * y),
        two * (x * y + w * z), one - two * (x * x + z * z), two * (y * z - w * x),
        two * (x * z - w * y), two * (y * z + w * x), one - two * (x * x + y * y), shape=(3, 3),
    )


@wp.func
def quat_mul(a: Any, b: Any):
    """Hamilton product of quaternions stored as 4-vectors (w, x, y, z)."""
    return wp.vector(
        a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
        a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
        a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
        a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
    )


@wp.func
def quat_exp_step(wx: Any, wy: Any, wz: Any, dt: Any):
    """exp of the rotation vector ω dt as a quaternion 4-vector (w, x, y, z)."""
    half = type(dt)(0.5) * dt
    th = wp.sqrt(wx * wx + wy * wy + wz * wz) * dt
    k = half * (type(dt)(1.0) - th * th / type(dt)(24.0))  # sin(th/2) / |ω|, its series at tiny angles
    if th > type(dt)(1e-4):
        k = wp.sin(type(dt)(0.5) * th) * dt / th
    return wp.vector(wp.cos(type(dt)(0.5) * th), k * wx, k * wy, k * wz)


@wp.func
def ball_first(mdl: Any, i: int):
    """True for the first DoF of a ball (the link whose frame takes the quaternion's rotation)."""
    return mdl.jtype[i] == BALL and mdl.jparent[i] == mdl.parent[i]


@wp.func
def integrate_positions(mdl: Any, q: Any, qd: Any, dt: Any):
    """q += dt qd on the manifold (q, qd: one trial's rows): hinges and slides add, each ball's
    quaternion turns by exp(ω dt) in the segment frame and is renormalised."""
    for i in range(mdl.n):
        a = mdl.qadr[i]
        if mdl.jtype[i] != BALL:
            q[a] = q[a] + dt * qd[i]
        elif ball_first(mdl, i):
            e = quat_exp_step(qd[i], qd[i + 1], qd[i + 2], dt)
            r = quat_mul(wp.vector(q[a], q[a + 1], q[a + 2], q[a + 3]), e)
            s = type(dt)(1.0) / wp.length(r)
            q[a] = r[0] * s
            q[a + 1] = r[1] * s
            q[a + 2] = r[2] * s
            q[a + 3] = r[3] * s


@wp.func
def dof_difference(mdl: Any, i: int, q1: Any, q0: Any):
    """Component i of the velocity that takes q0 to q1 in unit time: q1 - q0 for a hinge or
    slide; for a ball, component ``mdl.jsub[i]`` of log(q0^-1 ⊗ q1) (segment frame of q0,
    the short way round)."""
    a = mdl.qadr[i]
    d = q1[a] - q0[a]
    if mdl.jtype[i] == BALL:
        c0 = wp.vector(q0[a], -q0[a + 1], -q0[a + 2], -q0[a + 3])
        r = quat_mul(c0, wp.vector(q1[a], q1[a + 1], q1[a + 2], q1[a + 3]))
        if r[0] < type(d)(0.0):
            r = -r
        s = wp.sqrt(r[1] * r[1] + r[2] * r[2] + r[3] * r[3])
        k = type(d)(2.0) / wp.max(r[0], type(d)(1e-30))
        if s > type(d)(1e-12):
            k = type(d)(2.0) * wp.atan2(s, r[0]) / s
        d = k * r[1 + mdl.jsub[i]]
    return d


@wp.func
def wrap_angle(a: Any):
    """a wrapped into [-pi, pi)."""
    pi = type(a)(3.141592653589793)
    return a - type(a)(2.0) * pi * wp.floor((a + pi) / (type(a)(2.0) * pi))


@wp.func
def ball_coordinates(mdl: Any, b: int, qt: Any):
    """Anatomical coordinates (c1, c2, c3) [rad] of ball b (its intrinsic sequence of coordinate
    axes, ``mdl.ball_axes``), the 3 x 3 matrix whose row k is dc_k / dω (ω in the segment frame,
    the ball's three DoFs), and cos(c2): the rows grow as 1 / cos(c2) toward the sequence's
    gimbal pose, where c1 and c3 stop being defined. Of the orientation's two triples, (c1, c2,
    c3) and (c1 + pi, pi - c2, c3 + pi), the one nearer the ball's ranges (``ball_lower``,
    ``ball_upper``) is returned, as ``mdcwarp.model.joints.coordinates`` reports it."""
    one = type(mdl.ball_flip).dtype(1.0)
    a = mdl.qadr[mdl.ball_dof[b]]
    R = quat_rotation(qt[a], qt[a + 1], qt[a + 2], qt[a + 3])
    P = mdl.ball_axes[b]
    Rp = wp.transpose(P) * R * P  # in the basis of the axes: Rx(c1) Ry(c2) Rz(c3)
    c1 = wp.atan2(-Rp[1, 2], Rp[2, 2])
    s2 = wp.clamp(Rp[0, 2], -one, one)
    c2 = wp.asin(s2)
    c3 = wp.atan2(-Rp[0, 1], Rp[0, 0])
    cb = wp.cos(c2)
    sc = wp.sin(c3)
    cc = wp.cos(c3)
    inv = one / wp.max(cb, type(cb)(1e-6))
    zero = one - one
    f = mdl.ball_flip[b]
    # rates of the coordinates from the angular velocity in the axes' basis
    M = wp.matrix(cc * inv, -sc * inv, zero,
                  sc, cc, zero,
                  -f * s2 * cc * inv, f * s2 * sc * inv, f, shape=(3, 3))
    rows = M * wp.transpose(P)
    c = wp.vector(c1, c2, f * c3)
    pi = type(cb)(3.141592653589793)
    alt = wp.vector(wrap_angle(c1 + pi), wrap_angle(pi - c2), wrap_angle(f * c3 + pi))
    lo = mdl.ball_lower[b]
    hi = mdl.ball_upper[b]
    v0 = zero
    v1 = zero
    for k in range(3):
        v0 += wp.max(lo[k] - c[k], zero) + wp.max(c[k] - hi[k], zero)
        v1 += wp.max(lo[k] - alt[k], zero) + wp.max(alt[k] - hi[k], zero)
    if v1 < v0:  # the other triple: c2 runs the other way, c1 and c3 the same
        c = alt
        rows = wp.matrix(rows[0, 0], rows[0, 1], rows[0, 2], -rows[1, 0], -rows[1, 1], -rows[1, 2],
                         rows[2, 0], rows[2, 1], rows[2, 2], shape=(3, 3))
    return c, rows, cb
