"""Markers on the model: world position, velocity and bias acceleration, Jacobian rows, and the
whitened task rows the controller builds from them.

Generic over the scalar type; needs the poses and velocities of ``algorithms.dynamics_terms``
(or forward kinematics and the bias pass of rnea).
"""

# no `from __future__ import annotations`: Warp reads the annotations as types
from typing import Any

import warp as wp

from .factor import whiten_rows3

__all__ = ["marker_kinematics", "marker_position", "marker_jacobian", "marker_rows"]


@wp.func
def marker_kinematics(mdl: Any, v: int, t: int, m: int, w: Any):
    """World position [m], velocity [m/s] and bias acceleration Jdot qdot [m/s^2] of marker m.

    Needs forward_kinematics and the bias pass of rnea (use_qdd = 0, gravity_on = 1).
    """
    b = mdl.marker_link[m]
    off = mdl.marker_offset[v, m]
    x = off
    xd = type(off)()
    xdd = type(off)()
    if b >= 0:
        x = w.p[t, b] + w.R[t, b] * off
        om = w.vw[t, b]
        xd = w.vv[t, b] + wp.cross(om, x)
        xdd = (w.av[t, b] + mdl.gravity) + wp.cross(w.aw[t, b], x) + wp.cross(om, xd)
    return x, xd, xdd


@wp.func
def marker_position(mdl: Any, v: int, t: int, m: int, w: Any):
    b = mdl.marker_link[m]
    off = mdl.marker_offset[v, m]
    x = off
    if b >= 0:
        x = w.p[t, b] + w.R[t, b] * off
    return x


@wp.func
def marker_jacobian(mdl: Any, t: int, m: int, x: Any, w: Any, J: wp.array2d(dtype=Any), row: int):
    """Write the 3 x n Jacobian of marker m (at world point x) into rows row..row+2 of J."""
    zero = type(J).dtype(0.0)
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
def marker_rows(mdl: Any, t: int, m: int, x: Any, w: Any, Lt: wp.array2d(dtype=Any),
                J: wp.array2d(dtype=Any), row: int, z: wp.array(dtype=Any), zq: wp.array(dtype=Any),
                dz: wp.array(dtype=Any), dzq: wp.array(dtype=Any), nrm: wp.array(dtype=Any)):
    """A marker's three task rows: Jacobian (marker_jacobian) whitened in place (whiten_rows3),
    and their products with the whitened vectors z and zq and their squared norms, summed
    along the marker's path (the rows vanish elsewhere), into dz, dzq, nrm [row..row+2]."""
    marker_jacobian(mdl, t, m, x, w, J, row)
    leaf = mdl.marker_link[m]
    whiten_rows3(mdl, Lt, leaf, J, row)
    a = type(x)()
    b = type(x)()
    n2 = type(x)()
    k = int(leaf)
    while k >= 0:
        jk = wp.vector(J[row, k], J[row + 1, k], J[row + 2, k])
        a = a + jk * z[k]
        b = b + jk * zq[k]
        n2 = n2 + wp.cw_mul(jk, jk)
        k = mdl.parent[k]
    for c in range(3):
        dz[row + c] = a[c]
        dzq[row + c] = b[c]
        nrm[row + c] = n2[c]
