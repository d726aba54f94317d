"""Joint coordinates on the host (numpy, float64): unit quaternions, the position state q (nq)
against the velocity state (n DoFs), and the anatomical coordinates people report.

Quaternions are stored (w, x, y, z), MuJoCo's order; a ball joint's velocity is its angular
velocity in the segment (child) frame, so q advances by ``q ⊗ exp(ω dt / 2)`` (MuJoCo's
convention for ball and free joints). Every function takes leading batch axes.
"""

from __future__ import annotations

import numpy as np

__all__ = ["quat_mul", "quat_conj", "quat_exp", "quat_log", "quat_to_matrix",
           "quat_axis_angle", "euler_to_quat", "matrix_to_euler", "integrate", "difference", "neutral_q",
           "q_from_coordinates", "coordinates", "ball_branches", "range_violation"]


def quat_mul(a, b):
    """Hamilton product a ⊗ b, (..., 4) (w, x, y, z)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack([aw * bw - ax * bx - ay * by - az * bz,
                     aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw], -1)


def quat_conj(a):
    a = np.asarray(a, float)
    return a * np.array([1.0, -1.0, -1.0, -1.0])


def quat_exp(v):
    """Unit quaternion of the rotation vector v [rad] (..., 3)."""
    v = np.asarray(v, float)
    th = np.linalg.norm(v, axis=-1, keepdims=True)
    half = 0.5 * th
    # sin(th/2)/th, with its series where th is tiny
    k = np.where(th > 1e-8, np.sin(half) / np.where(th > 1e-8, th, 1.0), 0.5 - th * th / 48.0)
    return np.concatenate([np.cos(half), k * v], -1)


def quat_log(q):
    """Rotation vector [rad] (..., 3) of a unit quaternion, angle in [0, pi] (the short way)."""
    q = np.asarray(q, float)
    q = np.where(q[..., :1] < 0, -q, q)
    s = np.linalg.norm(q[..., 1:], axis=-1, keepdims=True)
    th = 2.0 * np.arctan2(s, q[..., :1])
    k = np.where(s > 1e-12, th / np.where(s > 1e-12, s, 1.0), 2.0 / np.maximum(q[..., :1], 1e-300))
    return k * q[..., 1:]


def quat_axis_angle(axis, angle):
    axis = np.asarray(axis, float)
    angle = np.asarray(angle, float)[..., None]
    return np.concatenate([np.cos(0.5 * angle), np.sin(0.5 * angle) * axis], -1)


def quat_to_matrix(q):
    q = np.asarray(q, float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = np.moveaxis(q, -1, 0)
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1)], -2)


def euler_to_quat(axes, angles):
    """Quaternion of the intrinsic sequence R(axes[0], a0) R(axes[1], a1) R(axes[2], a2); axes (3, 3)."""
    angles = np.asarray(angles, float)
    q = quat_axis_angle(axes[0], angles[..., 0])
    for k in (1, 2):
        q = quat_mul(q, quat_axis_angle(axes[k], angles[..., k]))
    return q


def matrix_to_euler(R, axes):
    """Angles (..., 3) [rad] of the intrinsic sequence of three mutually perpendicular signed
    coordinate axes ``axes`` (3, 3) that gives R; the middle angle in [-pi/2, pi/2] (its gimbal
    pose, where the outer two align, is a property of the reported angles, not of the joint)."""
    axes = np.asarray(axes, float)
    flip = 1.0
    if np.linalg.det(axes.T) < 0:  # left-handed: turn the last axis round and the last angle with it
        axes = axes.copy()
        axes[2] = -axes[2]
        flip = -1.0
    P = axes.T  # columns: the axes; P^T R(a_k, t) P = R(e_k, t)
    Rp = np.einsum("ji,...jk,kl->...il", P, np.asarray(R, float), P)
    a = np.arctan2(-Rp[..., 1, 2], Rp[..., 2, 2])
    b = np.arcsin(np.clip(Rp[..., 0, 2], -1.0, 1.0))
    c = np.arctan2(-Rp[..., 0, 1], Rp[..., 0, 0])
    return np.stack([a, b, flip * c], -1)


def neutral_q(model) -> np.ndarray:
    """(nq,) the zero pose: upright, identity quaternions, the floating root at its rest height."""
    q = np.zeros(model.nq)
    for b in range(len(model.ball_names)):
        q[model.ball_qadr[b]] = 1.0
    if model.root == "floating":
        q[2] = model.root_height
    return q


def integrate(model, q, v, dt: float = 1.0) -> np.ndarray:
    """q advanced by velocity v (..., n) over dt [s]: slides and hinges add, quaternions turn by
    exp(ω dt) in the segment frame (and are renormalised)."""
    q = np.array(q, float)
    v = np.asarray(v, float)
    lin = model.dof_type != 2
    q[..., model.dof_qadr[lin]] += dt * v[..., lin]
    for a, d in zip(model.ball_qadr, model.ball_dof):
        qq = quat_mul(q[..., a:a + 4], quat_exp(dt * v[..., d:d + 3]))
        q[..., a:a + 4] = qq / np.linalg.norm(qq, axis=-1, keepdims=True)
    return q


def difference(model, q1, q0) -> np.ndarray:
    """(..., n) velocity that takes q0 to q1 in unit time (integrate(q0, difference(q1, q0)) = q1):
    q1 - q0 for hinges and slides, log(q0^-1 ⊗ q1) in the segment frame of q0 for ball joints."""
    q1, q0 = np.asarray(q1, float), np.asarray(q0, float)
    shp = np.broadcast_shapes(q1.shape, q0.shape)[:-1]
    out = np.zeros(shp + (model.n,))
    lin = model.dof_type != 2
    out[..., lin] = q1[..., model.dof_qadr[lin]] - q0[..., model.dof_qadr[lin]]
    for a, d in zip(model.ball_qadr, model.ball_dof):
        out[..., d:d + 3] = quat_log(quat_mul(quat_conj(q0[..., a:a + 4]), q1[..., a:a + 4]))
    return out


def q_from_coordinates(model, c) -> np.ndarray:
    """Position state (..., nq) from anatomical coordinates (..., ncoord) [rad | m] in the order of
    ``model.coord_names`` (ball joints: the intrinsic sequence of their coordinate axes)."""
    c = np.asarray(c, float)
    q = np.zeros(c.shape[:-1] + (model.nq,))
    direct = model.coord_qadr >= 0
    q[..., model.coord_qadr[direct]] = c[..., direct]
    for b in range(len(model.ball_names)):
        a = model.ball_qadr[b]
        q[..., a:a + 4] = euler_to_quat(model.ball_axes[b], c[..., model.ball_coords[b]])
    if model.root == "floating":
        q[..., 2] += model.root_height
    return q


def _wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


def range_violation(c, lo, hi):
    """Sum over the last axis of how far c lies outside [lo, hi] (0 inside)."""
    return (np.maximum(lo - c, 0.0) + np.maximum(c - hi, 0.0)).sum(-1)


def ball_branches(c):
    """The two coordinate triples of one orientation: c and (c1 + pi, pi - c2, c3 + pi), wrapped."""
    alt = _wrap(c + np.array([np.pi, 0.0, np.pi]))
    alt[..., 1] = _wrap(np.pi - c[..., 1])
    return c, alt


def coordinates(model, q) -> np.ndarray:
    """Anatomical coordinates (..., ncoord) [rad | m] of q (..., nq): the inverse of
    q_from_coordinates. A ball's orientation has two coordinate triples, (c1, c2, c3) and
    (c1 + pi, pi - c2, c3 + pi); the one nearer its ranges is reported (the other where it is
    strictly nearer: a shoulder abducted beyond 90 degrees reads as such, not as flexion 180
    with abduction below 90 and rotation 180)."""
    q = np.asarray(q, float)
    c = np.zeros(q.shape[:-1] + (len(model.coord_names),))
    direct = model.coord_qadr >= 0
    c[..., direct] = q[..., model.coord_qadr[direct]]
    for b in range(len(model.ball_names)):
        a = model.ball_qadr[b]
        idx = model.ball_coords[b]
        c0, c1 = ball_branches(matrix_to_euler(quat_to_matrix(q[..., a:a + 4]), model.ball_axes[b]))
        lo, hi = model.coord_lower[idx], model.coord_upper[idx]
        use_alt = range_violation(c1, lo, hi) < range_violation(c0, lo, hi)
        c[..., idx] = np.where(use_alt[..., None], c1, c0)
    if model.root == "floating":
        c[..., 2] -= model.root_height
    return c
