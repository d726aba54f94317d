"""The anatomical ranges as a task level that acts only near a bound (one trial per block of
lanes; see ``control.kernels.resolve_level``).

A coordinate inside its range, and not heading for a bound within the lookahead, has no row, so
motion inside the range is untouched; one beyond a bound or due at it gets a row braking it onto
the bound less a margin. Hinges and slides are their own coordinate; a ball's coordinates come
from its quaternion (``dynamics.joints.ball_coordinates``).
"""

# no `from __future__ import annotations`: Warp reads the annotations as types
from typing import Any

import warp as wp

from ..dynamics.factor import whiten_row1
from ..dynamics.joints import ball_coordinates
from ..types import BALL
from .kernels import add_path, resolve_level

__all__ = ["FUNCTIONS", "range_target", "range_row", "range_rows", "joint_limit_level"]


@wp.func
def range_target(value: Any, rate: Any, lo: Any, hi: Any, margin: Any, lookahead: Any):
    """The bound ``value`` is held at (``margin`` inside it) when the coordinate is beyond it, or
    heading for it and due within the margin of it in ``lookahead`` [s] at its ``rate``; else
    ``value`` (no row: motion inside the range is untouched). The lookahead is the time constant
    of the row's critically damped brake, which then stops it at the bound instead of past it."""
    target = value
    ahead = value + rate * lookahead
    if (rate < type(rate)(0.0) and ahead < lo + margin) or value < lo:
        target = lo + margin
    if (rate > type(rate)(0.0) and ahead > hi - margin) or value > hi:
        target = hi - margin
    return target


@wp.func
def range_row(mdl: Any, t: int, c: Any, Lt: Any, Jr: Any, r: int, leaf: int, acc: Any, dot_sup: wp.Function):
    """Finish range row r, whose joint-space entries lie on the path of DoF ``leaf``, asking for
    the coordinate acceleration ``acc``: whiten it, add its path to the support and scale it to
    unit norm (its target with it), so that the level's relative rank cut-off and damping treat
    a light hand's row and a heavy thigh's alike."""
    whiten_row1(mdl, Lt, leaf, Jr, r)
    plo, phi = add_path(mdl, t, c, leaf)
    c.rlo[t, r] = plo
    c.rhi[t, r] = phi
    nrm2 = dot_sup(Jr[r], Jr[r], c.sup[t], 0, c.nsup[t])
    s = type(acc)(1.0) / wp.sqrt(wp.max(nrm2, type(acc)(1e-30)))
    for kk in range(plo, phi):
        j = c.sup[t, kk]
        Jr[r, j] = Jr[r, j] * s
    c.eacc[t, r] = acc * s - dot_sup(Jr[r], c.z[t], c.sup[t], 0, c.nsup[t])
    c.epos[t, r] = type(acc)(0.0)
    c.rn[t, r] = dot_sup(Jr[r], Jr[r], c.sup[t], 0, c.nsup[t])


@wp.func
def range_rows(mdl: Any, t: int, q: wp.array2d(dtype=Any), qd: wp.array2d(dtype=Any), w: Any, c: Any, tasks: Any,
               dot_sup: wp.Function):
    """The range level's rows (see joint_limit_level); returns their count."""
    zero = type(tasks.sr_eps)(0.0)
    n = mdl.n
    R = c.Jr.shape[1]
    Lt = w.L[t]
    Jr = c.Jr[t]
    qt = q[t]
    r = int(0)
    look = zero  # the brake's time constant 1/omega = 2/kv (kp = kv^2/4: critically damped)
    if tasks.jl_kv > zero:
        look = type(zero)(2.0) / tasks.jl_kv
    for i in range(n):
        if mdl.jtype[i] == BALL:  # a ball's orientation has no interval per DoF
            continue
        qi = qt[mdl.qadr[i]]
        target = range_target(qi, qd[t, i], mdl.q_lower[i], mdl.q_upper[i], tasks.jl_margin, look)
        if target != qi and r < R:
            for k in range(n):
                Jr[r, k] = zero
            Jr[r, i] = type(tasks.sr_eps)(1.0)
            range_row(mdl, t, c, Lt, Jr, r, i, tasks.jl_kp * (target - qi) - tasks.jl_kv * qd[t, i], dot_sup)
            r += 1
    unbounded = type(zero)(1e30)  # below the bounds upload_models gives a coordinate it leaves free
    for b in range(mdl.nball):
        d = mdl.ball_dof[b]
        lo = mdl.ball_lower[b]
        hi = mdl.ball_upper[b]
        if wp.max(wp.max(lo[0], lo[1]), lo[2]) < -unbounded and wp.min(wp.min(hi[0], hi[1]), hi[2]) > unbounded:
            continue  # a ball the range task leaves free (``ControllerSettings.joint_limits``)
        cv, rows, cb = ball_coordinates(mdl, b, qt)
        for k in range(3):
            if k != 1 and cb < type(cb)(0.25):
                continue
            rate = zero
            for j in range(3):
                rate += rows[k, j] * qd[t, d + j]
            target = range_target(cv[k], rate, lo[k], hi[k], tasks.jl_margin, look)
            if target != cv[k] and r < R:
                for j in range(n):
                    Jr[r, j] = zero
                for j in range(3):
                    Jr[r, d + j] = rows[k, j]
                range_row(mdl, t, c, Lt, Jr, r, d + 2, tasks.jl_kp * (target - cv[k]) - tasks.jl_kv * rate, dot_sup)
                r += 1
    return r


@wp.func
def joint_limit_level(mdl: Any, t: int, q: wp.array2d(dtype=Any), qd: wp.array2d(dtype=Any), w: Any, c: Any,
                      tasks: Any, jacobi_tol: Any, lane: int, lanes_of: wp.Function, sync: wp.Function, dot_sup: wp.Function,
                      add2_sup: wp.Function, mgs_rows: wp.Function, cholesky: wp.Function, cho_solve: wp.Function,
                      gram_rhs: wp.Function):
    """Top level, the anatomical ranges as inequalities: a coordinate beyond a bound, or heading
    for it within ``jl_margin`` or 2 / jl_kv seconds of it (``range_target``), gets a row braking
    it onto the bound less the margin
    (c_dd* = jl_kp (bound - c) - jl_kv c_d); elsewhere it has no row, so motion inside the
    range is untouched. Hinges and slides are their own coordinate; a ball's three coordinates
    (its sequence of axes) come from its quaternion, their rows from ball_coordinates; near the
    sequence's gimbal pose (|c2| > 75 degrees) the outer two are left free (undefined there),
    the middle one is kept.
    Lane 0 builds the rows (there are few), the block's lanes resolve them (``resolve_level``:
    lanes, barrier, loops and solves)."""
    lanes = lanes_of()
    if lane == 0:
        c.nr[t] = range_rows(mdl, t, q, qd, w, c, tasks, dot_sup)
    if lanes > 1:
        sync()
    r = c.nr[t]
    if r > 0:
        resolve_level(mdl, t, r, c, tasks, 0, jacobi_tol, lane, lanes_of, sync, dot_sup, add2_sup, mgs_rows, cholesky,
                      cho_solve, gram_rhs)


FUNCTIONS = (range_target, range_row, range_rows, joint_limit_level)
