"""The anatomical ranges as inequalities on the coordinates' accelerations, held by a task level
on top of the hierarchy for the coordinates that need it (one trial per block of lanes; see
``control.kernels.resolve_level``).

Each bound has a critically damped brake, the acceleration that would stop the coordinate at the
bound less a margin (``range_brake``); the range is brake_lo <= c_dd <= brake_hi. The levels are
solved first without range rows; a coordinate whose acceleration breaks a brake then gets a row
holding that brake, and the levels are solved again (an active set, ``sim.kernels.range_check``).
So motion that keeps to the inequality, in the range or heading for a bound that the markers turn
round in time, is untouched, and the acceleration does not jump when a row comes or goes: it
comes where the markers' acceleration meets the brake. Hinges and slides are their own coordinate;
a ball's coordinates come from its quaternion (``dynamics.joints.ball_coordinates``).
"""

# no `from __future__ import annotations`: Warp reads the annotations as types
from typing import Any

import warp as wp

from ..dynamics.factor import whiten_row1
from ..dynamics.joints import ball_coordinates
from ..types import BALL
from .kernels import add_path, resolve_level

__all__ = ["FUNCTIONS", "range_brake", "range_side", "range_row", "range_rows", "joint_limit_level"]


@wp.func
def range_brake(value: Any, rate: Any, lo: Any, hi: Any, margin: Any, kp: Any, kv: Any):
    """The coordinate accelerations of the range's two brakes: kp (lo' - c) - kv c_d and
    kp (hi' - c) - kv c_d (lo', hi': the bounds ``margin`` inside; critically damped for
    kp = kv^2 / 4). The range is the inequality brake_lo <= c_dd <= brake_hi."""
    return kp * (lo + margin - value) - kv * rate, kp * (hi - margin - value) - kv * rate


@wp.func
def range_side(acc: Any, brake_lo: Any, brake_hi: Any):
    """Which brake an acceleration ``acc`` breaks: 1 (the lower), 2 (the upper), 0 (neither)."""
    side = int(0)
    if acc < brake_lo:
        side = 1
    if acc > brake_hi:
        side = 2
    return side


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
               build: int, dot_sup: wp.Function):
    """``build`` 0: mark (in c.range_on) the coordinates whose commanded acceleration c.qdd, from a
    solve without their rows, breaks a brake (``range_brake``), and return how many were newly
    marked. ``build`` 1: the rows of the marked coordinates (each holding the brake it broke);
    returns their count. A coordinate is indexed by its DoF (a ball's k-th by its k-th DoF)."""
    zero = type(tasks.sr_eps)(0.0)
    n = mdl.n
    R = c.Jr.shape[1]
    Lt = w.L[t]
    Jr = c.Jr[t]
    qt = q[t]
    acc = c.qdd[t]
    mark = c.range_on[t]
    r = int(0)
    for i in range(n):
        if mdl.jtype[i] == BALL:  # a ball's orientation has no interval per DoF
            continue
        qi = qt[mdl.qadr[i]]
        blo, bhi = range_brake(qi, qd[t, i], mdl.q_lower[i], mdl.q_upper[i], tasks.jl_margin, tasks.jl_kp, tasks.jl_kv)
        if build == 0:
            if mark[i] == 0:
                mark[i] = range_side(acc[i], blo, bhi)
                if mark[i] != 0:
                    r += 1
        elif mark[i] != 0 and r < R:
            for k in range(n):
                Jr[r, k] = zero
            Jr[r, i] = type(tasks.sr_eps)(1.0)
            range_row(mdl, t, c, Lt, Jr, r, i, wp.where(mark[i] == 1, blo, bhi), dot_sup)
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
            cacc = zero  # the rows' own rate of change left out: a bound is met at small speeds
            for j in range(3):
                rate += rows[k, j] * qd[t, d + j]
                cacc += rows[k, j] * acc[d + j]
            blo, bhi = range_brake(cv[k], rate, lo[k], hi[k], tasks.jl_margin, tasks.jl_kp, tasks.jl_kv)
            if build == 0:
                if mark[d + k] == 0:
                    mark[d + k] = range_side(cacc, blo, bhi)
                    if mark[d + k] != 0:
                        r += 1
            elif mark[d + k] != 0 and r < R:
                for j in range(n):
                    Jr[r, j] = zero
                for j in range(3):
                    Jr[r, d + j] = rows[k, j]
                range_row(mdl, t, c, Lt, Jr, r, d + 2, wp.where(mark[d + k] == 1, blo, bhi), dot_sup)
                r += 1
    return r


@wp.func
def joint_limit_level(mdl: Any, t: int, q: wp.array2d(dtype=Any), qd: wp.array2d(dtype=Any), w: Any, c: Any,
                      tasks: Any, jacobi_tol: Any, lane: int, lanes_of: wp.Function, sync: wp.Function, dot_sup: wp.Function,
                      add2_sup: wp.Function, mgs_rows: wp.Function, cholesky: wp.Function, cho_solve: wp.Function,
                      gram_rhs: wp.Function, unwhiten: wp.Function):
    """Top level, the anatomical ranges as inequalities: each coordinate marked in c.range_on (a
    solve without its row broke one of its brakes, ``range_rows``) gets a row asking for that
    brake, c_dd* = jl_kp (bound less the margin - c) - jl_kv c_d; the others have no row. Hinges
    and slides are their own coordinate; a ball's three coordinates
    (its sequence of axes) come from its quaternion, their rows from ball_coordinates; near the
    sequence's gimbal pose (|c2| > 75 degrees) the outer two are left free (undefined there),
    the middle one is kept.
    Lane 0 builds the rows (there are few), the block's lanes resolve them (``resolve_level``:
    lanes, barrier, loops and solves)."""
    lanes = lanes_of()
    if lane == 0:
        c.nr[t] = range_rows(mdl, t, q, qd, w, c, tasks, 1, dot_sup)
    if lanes > 1:
        sync()
    r = c.nr[t]
    if r > 0:
        resolve_level(mdl, t, r, c, tasks, 0, jacobi_tol, lane, lanes_of, sync, dot_sup, add2_sup, mgs_rows, cholesky,
                      cho_solve, gram_rhs, type(c.dx2).dtype(0.0), type(c.dx2).dtype(0.0), qd[t], w.L[t], unwhiten)


FUNCTIONS = (range_brake, range_side, range_row, range_rows, joint_limit_level)
