"""The fused reconstruction step: goals, dynamics, prioritized control, recording, integration.

One thread per trial runs ``nsteps`` control steps back to back (trials never interact, so no
synchronisation is needed between steps), which removes launch overhead on the CPU and keeps
all intermediate values in the trial's own scratch on a GPU. The same step split into a few
kernels per control step serves the GPU (``SPLIT_KERNELS``); for a small batch its task levels
run as the lanes kernels (``LANES_KERNELS``), one trial per thread block whose lanes share each
level's rows (``lane``, ``lanes_of``, ``sync`` of the functions below; the one-thread kernels
pass ``0, one_lane, no_sync``).

The functions are module-level and generic; ``get(scalar, parent, marker_links, fast_math)``
assembles the kernels of one build, binding its tree solves, loops and small solves (generic, or
native code compiled for the skeleton) and passing them down as ``wp.Function`` arguments.

Time: step k of a trial is at time = (k - settle_steps) * dt [s]; during the settle phase
(time < 0) the goals hold the first frame with zero velocity and acceleration. Frame f of the
capture is recorded at the start of step settle_steps + f * spf (spf steps per capture period).
"""

# no `from __future__ import annotations`: Warp reads the annotations as types
from types import SimpleNamespace
from typing import Any

import warp as wp

from .._warp import per_scalar
from ..control import kernels as CK
from ..control.kernels import add_path, begin, error_estimate, finish, posture, resolve_level, servo
from ..control.linalg import block_lanes, block_sync, no_sync, one_lane
from ..control.ranges import joint_limit_level, range_rows
from ..dynamics import kernels as DK
from ..dynamics.algorithms import dynamics_terms
from ..dynamics.joints import integrate_positions
from ..dynamics.markers import marker_kinematics, marker_position
from ..types import STATUS_DIVERGED, STATUS_OK, structs

__all__ = ["get", "step_kernels", "SPLIT_KERNELS", "LANES_KERNELS", "RANGE_SOLVES", "goal_at", "clock", "step_dynamics",
           "advance", "record", "marker_levels", "task_levels"]

RANGE_SOLVES = 2
"""Solves of the levels with range rows per control step at most, after the one without: the
first takes the coordinates that the markers drive past a range, the second those that the first's
rows push past one (a joint's two coordinates sharing its markers). Most steps need none."""

SPLIT_KERNELS = ("split_dynamics_kernel", "split_levels_kernel", "split_check_kernel",
                 *("split_range_levels_kernel", "split_check_kernel") * RANGE_SOLVES, "split_finish_kernel",
                 "split_advance_kernel")
"""The step as kernels per control step, in launch order (see :mod:`mdcwarp.sim.plan`): the
range solves' kernels return at once for the trials that need none."""

LANES_KERNELS = {"split_levels_kernel": "split_levels_lanes_kernel",
                 "split_range_levels_kernel": "split_range_levels_lanes_kernel"}
"""The split kernels that have a variant with a block of lanes per trial (small batches)."""


def step_kernels(scalar, key: tuple = (), fast_math: bool = False):
    """The step kernels for ``scalar``: generic (``key`` empty) or compiled for one skeleton
    (``key`` = ``plan.native_key(model)``). ``fast_math`` builds them with CUDA fast math
    (single precision: denormals flushed to zero, approximate division and square root; meant for
    a GPU: the CPU build of such kernels is not IEEE either, so tests use the plain ones)."""
    if fast_math:
        return get(scalar, *(key or (None, ())), True)
    return get(scalar, *key)


@wp.func
def goal_at(g: Any, d: int, m: int, time: Any):
    """Desired position, velocity, acceleration of marker m at ``time`` [s], and whether it exists."""
    zero = type(time)(0.0)
    F = g.nframes[d]
    rate = g.rate[d]
    fi = int(0)
    s = zero
    held = time <= zero
    if not held:
        fi = int(wp.floor(time * rate))
        if fi > F - 2:
            fi = F - 2
        s = time - type(time)(fi) / rate
    c0 = g.coef[d, fi, m, 0]
    c1 = g.coef[d, fi, m, 1]
    c2 = g.coef[d, fi, m, 2]
    c3 = g.coef[d, fi, m, 3]
    x = c0 + s * (c1 + s * (c2 + s * c3))
    v = c1 + s * (type(time)(2.0) * c2 + type(time)(3.0) * s * c3)
    a = type(time)(2.0) * c2 + type(time)(6.0) * s * c3
    if held:
        v = type(x)()
        a = type(x)()
    ok = g.valid[d, fi, m] != wp.uint8(0) and g.valid[d, fi + 1, m] != wp.uint8(0)
    if held:
        ok = g.valid[d, 0, m] != wp.uint8(0)
    return x, v, a, ok


@wp.func
def clock(t: int, st: Any, g: Any, rec: Any, prm: Any):
    """Where trial t stands: (active, control time [s], record slot or -1, posture refresh)."""
    d = g.data_id[t]
    last = prm.settle_steps + (g.nframes[d] - 1) * prm.spf
    k = st.step[t]
    active = int(st.status[t] == STATUS_OK and k <= last and k < st.stop[t])
    time = type(prm.dt)(k - prm.settle_steps) * prm.dt
    slot = int(-1)
    kk = k - prm.settle_steps
    if kk >= 0 and kk % prm.spf == 0:
        slot = (kk / prm.spf) % rec.chunk
    refresh = int(k % prm.spf == 0)
    return active, time, slot, refresh


@wp.func
def step_dynamics(mdl: Any, v: int, t: int, st: Any, w: Any, ltdl_inplace: wp.Function):
    """FK (with marker kinematics data), bias forces b + g, and A assembled into its LTDL factor
    (``ltdl_inplace``: the build's factorisation)."""
    dynamics_terms(mdl, v, t, st.q, st.qd, w, w.L[t])  # A is only needed as its factor: assemble it in place
    ltdl_inplace(mdl, w.L[t])


@wp.func
def advance(mdl: Any, t: int, st: Any, w: Any, c: Any, g: Any, prm: Any, torque: wp.array(dtype=Any),
            ltdl_solve: wp.Function):
    """The simulated model: forward dynamics of the commanded torque (``ltdl_solve``: the build's
    solve), semi-implicit Euler, and the divergence test: a NaN, or a joint speed beyond its
    bound from the data's marker speeds (``Goals.qd_bound``), freezes the trial at its last
    finite state and names the DoF (``State.trip``)."""
    n = mdl.n
    qdd = c.qdd[t]
    d = g.data_id[t]
    for i in range(n):
        qdd[i] = torque[i] - w.bias[t, i]
    ltdl_solve(mdl, w.L[t], qdd)
    bad = int(-1)
    for i in range(n):
        nqd = st.qd[t, i] + prm.dt * qdd[i]
        if not wp.isfinite(nqd) or wp.abs(nqd) > g.qd_bound[d, i]:
            bad = i
    if bad >= 0:
        st.status[t] = STATUS_DIVERGED  # frozen at the last finite state
        st.trip[t] = bad
    else:
        for i in range(n):
            st.qd[t, i] = st.qd[t, i] + prm.dt * qdd[i]
        integrate_positions(mdl, st.q[t], st.qd[t], prm.dt)
        st.step[t] = st.step[t] + 1


@wp.func
def record(mdl: Any, v: int, t: int, d: int, time: Any, slot: int, st: Any, w: Any, c: Any, g: Any, rec: Any,
           torque: wp.array(dtype=Any), unwhiten: wp.Function):
    """Record slot ``slot`` of trial t: state, torque, joint-error estimate and bound, tracked and
    goal markers (NaN where the goal is missing), rank (``unwhiten``: the build's tree solve)."""
    n = mdl.n
    rec.bound[t, slot] = error_estimate(mdl, t, w, c, unwhiten)
    for i in range(mdl.nq):
        rec.q[t, slot, i] = st.q[t, i]
    for i in range(n):
        rec.qd[t, slot, i] = st.qd[t, i]
        rec.torque[t, slot, i] = torque[i]
        rec.dq[t, slot, i] = c.dq[t, i]
    for m in range(mdl.nmarkers):
        x = marker_position(mdl, v, t, m, w)
        xg, vg, ag, ok = goal_at(g, d, m, time)
        rec.x[t, slot, m] = x
        if ok:
            rec.goal[t, slot, m] = xg
        else:
            rec.goal[t, slot, m] = type(x)(type(time)(wp.nan))
    rec.rank[t, slot] = c.nb[t]


@wp.func
def marker_levels(mdl: Any, v: int, t: int, d: int, time: Any, slot: int, st: Any, w: Any, c: Any, tasks: Any, g: Any,
                  rec: Any, lane: int, lanes_of: wp.Function, sync: wp.Function, marker_rows: wp.Function, jacobi_tol: Any,
                  dot_sup: wp.Function, add2_sup: wp.Function, mgs_rows: wp.Function, cholesky: wp.Function,
                  cho_solve: wp.Function, gram_rhs: wp.Function, unwhiten: wp.Function):
    """All marker levels of trial t in priority order (rows of missing markers drop out); the
    marker rows, loops and solves are the build's (see ``resolve_level``). ``lanes_of()`` threads
    of a block may share a trial (``lane``, barrier ``sync``): each lane builds the rows of every
    lanes-th marker present, lane 0 grows the support, then the lanes resolve the level."""
    lanes = lanes_of()
    zero = type(time)(0.0)
    R = c.Jr.shape[1]
    Lt = w.L[t]
    lever = g.lever[d]
    Jr = c.Jr[t]
    nl = tasks.n_levels[t]
    for lev in range(nl):
        s0 = tasks.level_start[t, lev]
        s1 = tasks.level_start[t, lev + 1]
        kp = tasks.kp[t, lev]
        kv = tasks.kv[t, lev]
        r = int(0)
        ne = int(0)
        for s in range(s0, s1):
            if r + 3 <= R:
                m = tasks.slot_marker[t, s]
                xg, vg, ag, ok = goal_at(g, d, m, time)
                if ok:
                    if lane == 0:  # the support list grows in marker order
                        lo, hi = add_path(mdl, t, c, mdl.marker_link[m])
                        for k in range(3):
                            c.rlo[t, r + k] = lo
                            c.rhi[t, r + k] = hi
                    if ne % lanes == lane:
                        x, xd, xdd = marker_kinematics(mdl, v, t, m, w)
                        # rows, whitened, their products with the higher levels' z, zq (into
                        # eacc/epos) and their squared norms (into rn)
                        marker_rows(mdl, t, m, x, w, Lt, Jr, r, c.z[t], c.zq[t], c.eacc[t], c.epos[t], c.rn[t])
                        acc = servo(x, xd, xg, vg, ag, kp, kv, tasks.vmax, g.amax[d])
                        e = xg - x
                        c.err2[t, ne] = wp.dot(e, e)
                        for k in range(3):
                            c.eacc[t, r + k] = acc[k] - xdd[k] - c.eacc[t, r + k]
                            c.epos[t, r + k] = e[k] - c.epos[t, r + k]
                    ne += 1
                    r += 3
        if lanes > 1:
            sync()
        cond, added = resolve_level(mdl, t, r, c, tasks, int(slot >= 0), jacobi_tol, lane, lanes_of, sync, dot_sup,
                                    add2_sup, mgs_rows, cholesky, cho_solve, gram_rhs, lever * lever, kv, st.qd[t], Lt,
                                    unwhiten)
        if lane == 0 and slot >= 0 and lev < rec.level_err.shape[2]:
            rec.cond[t, slot, lev] = cond
            e2 = zero
            for i in range(ne):
                e2 += c.err2[t, i]
            if ne > 0:
                rec.level_err[t, slot, lev] = wp.sqrt(e2 / type(time)(ne))
            else:
                rec.level_err[t, slot, lev] = type(time)(wp.nan)
        if lanes > 1 and slot >= 0:
            sync()  # lane 0 has read the level's errors before the next level's lanes overwrite them


@wp.func
def task_levels(mdl: Any, v: int, t: int, d: int, time: Any, slot: int, st: Any, w: Any, c: Any, tasks: Any, g: Any,
                rec: Any, ranges: int, lane: int, lanes_of: wp.Function, sync: wp.Function, marker_rows: wp.Function,
                jacobi_tol: Any, dot_sup: wp.Function, add2_sup: wp.Function, mgs_rows: wp.Function, cholesky: wp.Function,
                cho_solve: wp.Function, gram_rhs: wp.Function, unwhiten: wp.Function):
    """The range level (``ranges`` set: the rows ``c.qdd``, the hierarchy's acceleration without
    them, calls for) and every marker level, in priority order (the build's marker rows, loops and
    solves; ``lanes_of()`` threads of a block per trial, see marker_levels)."""
    lanes = lanes_of()
    if lane == 0:
        begin(mdl, t, c)
    if lanes > 1:
        sync()
    if ranges != 0:
        joint_limit_level(mdl, t, st.q, st.qd, w, c, tasks, jacobi_tol, lane, lanes_of, sync, dot_sup, add2_sup, mgs_rows,
                          cholesky, cho_solve, gram_rhs, unwhiten)
    marker_levels(mdl, v, t, d, time, slot, st, w, c, tasks, g, rec, lane, lanes_of, sync, marker_rows, jacobi_tol, dot_sup,
                  add2_sup, mgs_rows, cholesky, cho_solve, gram_rhs, unwhiten)


def _build(scalar, parent=None, marker_links=(), fast_math=False):
    """The step kernels of one build: they bind the build's tree solves, loops and small solves
    (``parent``, a skeleton's parent tuple: native code compiled for it, :mod:`mdcwarp.native`;
    None: the generic run-time tree walks) and pass them to the module-level functions above;
    ``fast_math`` compiles them with CUDA fast math (see step_kernels)."""
    D = DK.get(scalar) if parent is None else DK.get_tree(scalar, parent, marker_links)
    C = CK.get(scalar, parent is not None)
    S = structs(scalar)
    Goals, State, Record, Params = S.Goals, S.State, S.Record, S.Params
    ModelArrays, Work, Tasks, CWork = S.ModelArrays, S.Work, S.Tasks, S.CWork
    # the build's tree solves, loops and small solves (generic or native), passed down to the
    # module-level functions as arguments
    ltdl_inplace, ltdl_solve, marker_rows = D.ltdl_inplace, D.ltdl_solve, D.marker_rows
    whiten, unwhiten, whitened_force = D.whiten, D.unwhiten, D.whitened_force
    L = C.loops
    dot_sup, sub_sup, add2_sup, mgs_rows, proj_off = L.dot_sup, L.sub_sup, L.add2_sup, L.mgs_rows, L.proj_off
    cholesky, cho_solve, gram_rhs = L.cholesky, L.cho_solve, L.gram_rhs
    jacobi_tol = C.jacobi_tol

    @wp.func
    def range_check(mdl: ModelArrays, t: int, use_posture: int, refresh: int, st: State, w: Work, c: CWork,
                    tasks: Tasks):
        """After solve c.range_solve[t] of the levels (0: without range rows): its posture, then
        whether another solve is due. An active set: the coordinates whose commanded acceleration
        breaks a range (range_rows) get rows on top of the hierarchy, and the levels are solved
        again, up to RANGE_SOLVES times (a row can push another coordinate past its range). The
        posture's joint-space basis built for range rows is rebuilt at the next step."""
        s = c.range_solve[t]
        if s >= 0:
            if use_posture != 0:
                posture(mdl, t, st.q, st.qd, w, c, tasks, wp.where(s == 0, refresh, 1), whiten, whitened_force, dot_sup,
                        sub_sup, proj_off)
                if s > 0:
                    c.nv[t] = -1
            due = int(-1)
            if tasks.jl_on != 0 and s < RANGE_SOLVES:
                if s == 0:
                    for i in range(mdl.n):
                        c.range_on[t, i] = 0
                unwhiten(mdl, w.L[t], c.z[t], c.qdd[t])
                if range_rows(mdl, t, st.q, st.qd, w, c, tasks, 0, dot_sup) > 0:
                    due = s + 1
            c.range_solve[t] = due

    @wp.func
    def control(mdl: ModelArrays, v: int, t: int, d: int, time: scalar, slot: int, use_posture: int, refresh: int,
                st: State, w: Work, c: CWork, tasks: Tasks, g: Goals, rec: Record, torque: wp.array(dtype=scalar)):
        """Dynamics terms, every level, posture: commanded qdd (c.qdd) and ``torque``; solved
        again with range rows while a solve breaks a range (range_check)."""
        step_dynamics(mdl, v, t, st, w, ltdl_inplace)
        solve = int(0)
        while solve >= 0:  # one call site: the levels' code is large
            task_levels(mdl, v, t, d, time, slot, st, w, c, tasks, g, rec, wp.where(solve > 0, 1, 0), 0, one_lane,
                        no_sync, marker_rows, jacobi_tol, dot_sup, add2_sup, mgs_rows, cholesky, cho_solve, gram_rhs,
                        unwhiten)
            c.range_solve[t] = solve
            range_check(mdl, t, use_posture, refresh, st, w, c, tasks)
            solve = c.range_solve[t]
        finish(mdl, t, w, c, torque, unwhiten, whitened_force)

    fast = {"fast_math": True} if fast_math else None

    @wp.kernel(enable_backward=False, module="unique", module_options=fast)
    def step_kernel(mdl: ModelArrays, st: State, w: Work, c: CWork, tasks: Tasks, g: Goals, rec: Record,
                    prm: Params, nsteps: int, trial0: int):
        """Advance trials trial0 .. trial0 + launch dim - 1 by up to nsteps control steps (each stops
        at its data's last frame). A launch over part of the batch lets CPU threads share it."""
        t = trial0 + wp.tid()
        v = st.model_id[t]
        d = g.data_id[t]
        for it in range(nsteps):
            active, time, slot, refresh = clock(t, st, g, rec, prm)
            if active != 0:
                torque = c.torque[t]
                control(mdl, v, t, d, time, slot, 1, refresh, st, w, c, tasks, g, rec, torque)
                if slot >= 0:
                    record(mdl, v, t, d, time, slot, st, w, c, g, rec, torque, unwhiten)
                advance(mdl, t, st, w, c, g, prm, torque, ltdl_solve)

    # The same step as kernels per control step (SPLIT_KERNELS): each stage gets its own register
    # allocation (fused, the native straight-line solves spill on a GPU).
    @wp.kernel(enable_backward=False, module="unique", module_options=fast)
    def split_dynamics_kernel(mdl: ModelArrays, st: State, w: Work, c: CWork, tasks: Tasks, g: Goals, rec: Record,
                              prm: Params):
        t = wp.tid()
        active, time, slot, refresh = clock(t, st, g, rec, prm)
        if active != 0:
            step_dynamics(mdl, st.model_id[t], t, st, w, ltdl_inplace)

    @wp.kernel(enable_backward=False, module="unique", module_options=fast)
    def split_levels_kernel(mdl: ModelArrays, st: State, w: Work, c: CWork, tasks: Tasks, g: Goals, rec: Record,
                            prm: Params):
        t = wp.tid()
        active, time, slot, refresh = clock(t, st, g, rec, prm)
        if active != 0:
            task_levels(mdl, st.model_id[t], t, g.data_id[t], time, slot, st, w, c, tasks, g, rec, 0, 0, one_lane,
                        no_sync, marker_rows, jacobi_tol, dot_sup, add2_sup, mgs_rows, cholesky, cho_solve, gram_rhs,
                        unwhiten)
            c.range_solve[t] = 0

    @wp.kernel(enable_backward=False, module="unique", module_options=fast)
    def split_levels_lanes_kernel(mdl: ModelArrays, st: State, w: Work, c: CWork, tasks: Tasks, g: Goals, rec: Record,
                                  prm: Params):
        """split_levels_kernel with one trial per thread block (launch dim (T, lanes), block_dim
        lanes): the lanes share each level's rows (small batches, where one thread per trial
        leaves most of a GPU idle). Bit-identical to it."""
        t, lane = wp.tid()
        lanes = wp.block_dim()
        if lane < lanes:  # a CPU without cooperative blocks runs one lane per block: lane 0 does it all
            active, time, slot, refresh = clock(t, st, g, rec, prm)
            if active != 0:
                task_levels(mdl, st.model_id[t], t, g.data_id[t], time, slot, st, w, c, tasks, g, rec, 0, lane,
                            block_lanes, block_sync, marker_rows, jacobi_tol, dot_sup, add2_sup, mgs_rows, cholesky,
                            cho_solve, gram_rhs, unwhiten)
                if lane == 0:
                    c.range_solve[t] = 0

    @wp.kernel(enable_backward=False, module="unique", module_options=fast)
    def split_check_kernel(mdl: ModelArrays, st: State, w: Work, c: CWork, tasks: Tasks, g: Goals, rec: Record,
                           prm: Params):
        t = wp.tid()
        active, time, slot, refresh = clock(t, st, g, rec, prm)
        if active != 0:
            range_check(mdl, t, 1, refresh, st, w, c, tasks)  # the solve's posture; another solve due?

    # The range solves' own kernels: with ``ranges`` a constant 0 the first solve's kernel is
    # compiled without the range level, and spills less (benchmarks/README.md, "active set").
    @wp.kernel(enable_backward=False, module="unique", module_options=fast)
    def split_range_levels_kernel(mdl: ModelArrays, st: State, w: Work, c: CWork, tasks: Tasks, g: Goals, rec: Record,
                                  prm: Params):
        """The levels solved again with the range rows, for the trials range_check marked."""
        t = wp.tid()
        active, time, slot, refresh = clock(t, st, g, rec, prm)
        if active != 0 and c.range_solve[t] > 0:
            task_levels(mdl, st.model_id[t], t, g.data_id[t], time, slot, st, w, c, tasks, g, rec, 1, 0, one_lane,
                        no_sync, marker_rows, jacobi_tol, dot_sup, add2_sup, mgs_rows, cholesky, cho_solve, gram_rhs,
                        unwhiten)

    @wp.kernel(enable_backward=False, module="unique", module_options=fast)
    def split_range_levels_lanes_kernel(mdl: ModelArrays, st: State, w: Work, c: CWork, tasks: Tasks, g: Goals,
                                        rec: Record, prm: Params):
        """split_range_levels_kernel with one trial per thread block (as split_levels_lanes_kernel)."""
        t, lane = wp.tid()
        lanes = wp.block_dim()
        if lane < lanes:
            active, time, slot, refresh = clock(t, st, g, rec, prm)
            if active != 0 and c.range_solve[t] > 0:
                task_levels(mdl, st.model_id[t], t, g.data_id[t], time, slot, st, w, c, tasks, g, rec, 1, lane,
                            block_lanes, block_sync, marker_rows, jacobi_tol, dot_sup, add2_sup, mgs_rows, cholesky,
                            cho_solve, gram_rhs, unwhiten)

    @wp.kernel(enable_backward=False, module="unique", module_options=fast)
    def split_finish_kernel(mdl: ModelArrays, st: State, w: Work, c: CWork, tasks: Tasks, g: Goals, rec: Record,
                            prm: Params):
        t = wp.tid()
        active, time, slot, refresh = clock(t, st, g, rec, prm)
        if active != 0:
            finish(mdl, t, w, c, c.torque[t], unwhiten, whitened_force)

    @wp.kernel(enable_backward=False, module="unique", module_options=fast)
    def split_advance_kernel(mdl: ModelArrays, st: State, w: Work, c: CWork, tasks: Tasks, g: Goals, rec: Record,
                             prm: Params):
        t = wp.tid()
        active, time, slot, refresh = clock(t, st, g, rec, prm)
        if active != 0:
            if slot >= 0:
                record(mdl, st.model_id[t], t, g.data_id[t], time, slot, st, w, c, g, rec, c.torque[t], unwhiten)
            advance(mdl, t, st, w, c, g, prm, c.torque[t], ltdl_solve)

    @wp.kernel(enable_backward=False, module="unique")
    def controller_kernel(mdl: ModelArrays, st: State, w: Work, c: CWork, tasks: Tasks, g: Goals, rec: Record,
                          time: scalar, use_posture: int, qdd_out: wp.array2d(dtype=scalar),
                          torque_out: wp.array2d(dtype=scalar)):
        """One controller evaluation without integration (for tests): commanded qdd and torque."""
        t = wp.tid()
        v = st.model_id[t]
        d = g.data_id[t]
        n = mdl.n
        control(mdl, v, t, d, time, 0, use_posture, 1, st, w, c, tasks, g, rec, torque_out[t])
        for i in range(n):
            qdd_out[t, i] = c.qdd[t, i]

    return SimpleNamespace(step_kernel=step_kernel, split_dynamics_kernel=split_dynamics_kernel,
                           split_levels_kernel=split_levels_kernel, split_levels_lanes_kernel=split_levels_lanes_kernel,
                           split_check_kernel=split_check_kernel, split_range_levels_kernel=split_range_levels_kernel,
                           split_range_levels_lanes_kernel=split_range_levels_lanes_kernel,
                           split_finish_kernel=split_finish_kernel,
                           split_advance_kernel=split_advance_kernel, controller_kernel=controller_kernel,
                           control=control)


get = per_scalar(_build)
