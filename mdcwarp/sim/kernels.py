"""The fused reconstruction step: goals, dynamics, prioritized control, recording, integration.

One thread per trial runs ``nsteps`` control steps back to back (trials never interact, so no
synchronisation is needed between steps), which removes launch overhead on the CPU and keeps
all intermediate values in the trial's own scratch on a GPU.

Time: step k of a trial is at tau = (k - settle_steps) * dt [s]; during the settle phase
(tau < 0) the goals hold the first frame with zero velocity and acceleration. Frame f of the
capture is recorded at the start of step settle_steps + f * spf (spf steps per capture period).
"""

import os
from types import SimpleNamespace

import warp as wp

from .._warp import per_scalar
from ..control import kernels as CK
from ..dynamics import kernels as DK

__all__ = ["get", "step_kernels", "STATUS_OK", "STATUS_DIVERGED", "STATUS_NAMES", "SPLIT_KERNELS", "TAIL_KERNELS",
           "SPLIT_MODES", "split_mode"]

STATUS_OK = 0
STATUS_DIVERGED = 1
STATUS_NAMES = {STATUS_OK: "ok", STATUS_DIVERGED: "diverged"}
SPLIT_KERNELS = ("split_dynamics_kernel", "split_levels_kernel", "split_finish_kernel", "split_advance_kernel")
"""The step as four kernels per control step, in launch order (``Reconstruction.step(split=True)``)."""
TAIL_KERNELS = ("split_dynamics_kernel", "split_levels_kernel", "split_tail_kernel")
"""The same step as three kernels: posture, torque, recording and integration in one."""
SPLIT_MODES = {"four": SPLIT_KERNELS, "tail": TAIL_KERNELS}
"""Split launch modes (``Reconstruction.split_mode``, environment ``MDCWARP_SPLIT_MODE``)."""


def step_kernels(scalar, key: tuple = (), fast_math: bool = False):
    """The step kernels for ``scalar``: generic (``key`` empty) or compiled for one skeleton
    (``key`` = ``reconstruct.native_key(model)``). ``fast_math`` builds them with CUDA fast math
    (single precision: denormals flushed to zero, approximate division and square root; meant for
    a GPU: the CPU build of such kernels is not IEEE either, so tests use the plain ones)."""
    if fast_math:
        return get(scalar, *(key or (None, ())), True)
    return get(scalar, *key)


def split_mode() -> str:
    """The split launch mode set by ``MDCWARP_SPLIT_MODE`` (default "four"), checked."""
    mode = os.environ.get("MDCWARP_SPLIT_MODE", "four")
    if mode not in SPLIT_MODES:
        raise ValueError(f"MDCWARP_SPLIT_MODE={mode!r}: use one of {sorted(SPLIT_MODES)}")
    return mode

def _structs(scalar):
    """Step structs of one scalar type (shared by every tree-specialised build)."""
    vec3 = DK.get(scalar).vec3

    @wp.struct
    class Goals:
        """Desired marker trajectories as cubic pieces between capture frames (D data items)."""

        coef: wp.array4d(dtype=vec3)  # (D, F - 1, M, 4) coefficients c0..c3 of c0 + c1 s + c2 s^2 + c3 s^3, s [s]
        valid: wp.array3d(dtype=wp.uint8)  # (D, F, M) 1 where the sample exists (after gap filling)
        nframes: wp.array(dtype=wp.int32)  # (D,)
        rate: wp.array(dtype=scalar)  # (D,) [Hz]
        data_id: wp.array(dtype=wp.int32)  # (T,) data item of each trial

    @wp.struct
    class State:
        q: wp.array2d(dtype=scalar)  # (T, n)
        qd: wp.array2d(dtype=scalar)  # (T, n)
        step: wp.array(dtype=wp.int32)  # (T,)
        status: wp.array(dtype=wp.int32)  # (T,)
        model_id: wp.array(dtype=wp.int32)  # (T,)

    @wp.struct
    class Record:
        """Ring of C recorded frames (slot = frame % C), trial first."""

        q: wp.array3d(dtype=scalar)  # (T, C, n)
        qd: wp.array3d(dtype=scalar)  # (T, C, n)
        tau: wp.array3d(dtype=scalar)  # (T, C, n) [N m | N]
        dq: wp.array3d(dtype=scalar)  # (T, C, n) joint-error estimate Jbar_x Dx_x
        x: wp.array3d(dtype=vec3)  # (T, C, M) tracked marker positions [m]
        goal: wp.array3d(dtype=vec3)  # (T, C, M) desired marker positions [m] (NaN where missing)
        level_err: wp.array3d(dtype=scalar)  # (T, C, L) RMS marker error per level [m]
        cond: wp.array3d(dtype=scalar)  # (T, C, L) condition number of Lambda^-1 per level
        bound: wp.array2d(dtype=scalar)  # (T, C) ||Jbar_x|| ||Dx_x||
        rank: wp.array2d(dtype=wp.int32)  # (T, C) task rank taken by the marker levels
        chunk: int  # C

    @wp.struct
    class Params:
        dt: scalar  # [s] control step
        spf: int  # control steps per capture frame
        settle_steps: int
        qd_limit: scalar  # [rad/s | m/s] |qd| above this flags the trial as diverged
        profile: int  # 0: normal. For timing only, 1/2/3 stop after the dynamics terms / the marker
        # levels / posture and torque, with no recording and no integration (the state stays put);
        # 4 is the whole step (integration included) without recording; 5 and 6 stop inside the
        # marker levels: after their rows (levels unresolved) / after their Gram-Schmidt (no
        # small dense solves)

    return SimpleNamespace(Goals=Goals, State=State, Record=Record, Params=Params)


structs = per_scalar(_structs)


def _build(scalar, parent=None, leaves=(), fast_math=False):  # noqa: C901
    """Step kernels; ``parent`` (a skeleton's parent tuple) selects tree solves compiled for that
    skeleton (native straight-line code, see :mod:`mdcwarp.dynamics.treecode`), None the generic
    run-time tree walks; ``fast_math`` compiles them with CUDA fast math (see step_kernels)."""
    D = DK.get(scalar) if parent is None else DK.get_tree(scalar, parent, leaves)
    C = CK.get(scalar) if parent is None else CK.get(scalar, parent, leaves)
    S = structs(scalar)
    Goals, State, Record, Params = S.Goals, S.State, S.Record, S.Params
    vec3 = D.vec3
    ModelArrays, Work, Tasks, CWork = D.ModelArrays, D.Work, C.Tasks, C.CWork
    zero = scalar(0.0)
    two = scalar(2.0)
    three = scalar(3.0)
    six = scalar(6.0)
    nan = scalar(float("nan"))

    @wp.func
    def goal_at(g: Goals, d: int, m: int, tau: scalar):
        """Desired position, velocity, acceleration of marker m at time tau, and whether it exists."""
        F = g.nframes[d]
        rate = g.rate[d]
        fi = int(0)
        s = zero
        held = tau <= zero
        if not held:
            fi = int(wp.floor(tau * rate))
            if fi > F - 2:
                fi = F - 2
            s = tau - scalar(fi) / rate
        c0 = g.coef[d, fi, m, 0]
        c1 = g.coef[d, fi, m, 1]
        c2 = g.coef[d, fi, m, 2]
        c3 = g.coef[d, fi, m, 3]
        x = c0 + s * (c1 + s * (c2 + s * c3))
        v = c1 + s * (two * c2 + three * s * c3)
        a = two * c2 + six * s * c3
        if held:
            v = vec3(zero)
            a = vec3(zero)
        ok = g.valid[d, fi, m] != wp.uint8(0) and g.valid[d, fi + 1, m] != wp.uint8(0)
        if held:
            ok = g.valid[d, 0, m] != wp.uint8(0)
        return x, v, a, ok

    @wp.func
    def marker_levels(mdl: ModelArrays, v: int, t: int, d: int, tau: scalar, slot: int,
                      st: State, w: Work, c: CWork, tasks: Tasks, g: Goals, rec: Record, cut: int):
        """All marker levels of trial t in priority order (rows of missing markers drop out);
        ``cut`` is ``resolve_level``'s ``stage_cut`` (timing stages)."""
        n = mdl.n
        R = c.Jr.shape[1]
        Lt = w.L[t]
        Jr = c.Jr[t]
        nl = tasks.n_levels[t]
        for lev in range(nl):
            s0 = tasks.level_start[t, lev]
            s1 = tasks.level_start[t, lev + 1]
            kp = tasks.kp[t, lev]
            kv = tasks.kv[t, lev]
            r = int(0)
            e2 = zero
            ne = int(0)
            for s in range(s0, s1):
                if r + 3 <= R:
                    m = tasks.slot_marker[t, s]
                    x, xd, xdd = D.marker_kinematics(mdl, v, t, m, w)
                    xg, vg, ag, ok = goal_at(g, d, m, tau)
                    if ok:
                        # rows, whitened, their products with the higher levels' z, zq (into eacc/epos)
                        # and their squared norms (into rn)
                        D.marker_rows(mdl, t, m, x, w, Lt, Jr, r, c.z[t], c.zq[t], c.eacc[t], c.epos[t], c.rn[t])
                        lo, hi = C.add_path(mdl, t, c, mdl.marker_link[m])
                        for k in range(3):
                            c.rlo[t, r + k] = lo
                            c.rhi[t, r + k] = hi
                        acc = C.servo(x, xd, xg, vg, ag, kp, kv, tasks.vmax)
                        e = xg - x
                        e2 += wp.dot(e, e)
                        ne += 1
                        for k in range(3):
                            c.eacc[t, r + k] = acc[k] - xdd[k] - c.eacc[t, r + k]
                            c.epos[t, r + k] = e[k] - c.epos[t, r + k]
                        r += 3
            cond, added = C.resolve_level(mdl, t, r, c, tasks, int(slot >= 0), cut)
            if slot >= 0 and lev < rec.level_err.shape[2]:
                rec.cond[t, slot, lev] = cond
                if ne > 0:
                    rec.level_err[t, slot, lev] = wp.sqrt(e2 / scalar(ne))
                else:
                    rec.level_err[t, slot, lev] = nan

    @wp.func
    def record(mdl: ModelArrays, v: int, t: int, d: int, tau: scalar, slot: int,
               st: State, w: Work, c: CWork, g: Goals, rec: Record, torque: wp.array(dtype=scalar)):
        n = mdl.n
        rec.bound[t, slot] = C.error_estimate(mdl, t, w, c)
        for i in range(n):
            rec.q[t, slot, i] = st.q[t, i]
            rec.qd[t, slot, i] = st.qd[t, i]
            rec.tau[t, slot, i] = torque[i]
            rec.dq[t, slot, i] = c.dq[t, i]
        for m in range(mdl.nmarkers):
            x = D.marker_position(mdl, v, t, m, w)
            xg, vg, ag, ok = goal_at(g, d, m, tau)
            rec.x[t, slot, m] = x
            if ok:
                rec.goal[t, slot, m] = xg
            else:
                rec.goal[t, slot, m] = vec3(nan)
        rec.rank[t, slot] = c.nb[t]

    @wp.func
    def dynamics_terms(mdl: ModelArrays, v: int, t: int, st: State, w: Work):
        """FK (with marker kinematics data), bias forces b + g, and A assembled into its LTDL factor."""
        D.dynamics_terms(mdl, v, t, st.q, st.qd, w, w.L[t])  # A is only needed as its factor: assemble it in place
        D.ltdl_inplace(mdl, w.L[t])

    @wp.func
    def level_cut(profile: int):
        """What a timing stage leaves out of the marker levels (``resolve_level``'s ``stage_cut``)."""
        cut = int(0)
        if profile == 5:
            cut = 1
        if profile == 6:
            cut = 2
        return cut

    @wp.func
    def task_levels(mdl: ModelArrays, v: int, t: int, d: int, tau: scalar, slot: int, st: State, w: Work,
                    c: CWork, tasks: Tasks, g: Goals, rec: Record, cut: int):
        """The joint-limit level (when on) and every marker level, in priority order (``cut``:
        ``level_cut``, 0 outside the timing stages)."""
        C.begin(mdl, t, c)
        if tasks.jl_on != 0:
            C.joint_limit_level(mdl, t, st.q, st.qd, w, c, tasks)
        marker_levels(mdl, v, t, d, tau, slot, st, w, c, tasks, g, rec, cut)

    @wp.func
    def control(mdl: ModelArrays, v: int, t: int, d: int, tau: scalar, slot: int, use_posture: int, refresh: int,
                stop: int, st: State, w: Work, c: CWork, tasks: Tasks, g: Goals, rec: Record,
                torque: wp.array(dtype=scalar)):
        """Dynamics terms, every level, posture: commanded qdd (c.qdd) and torque (``stop``: a
        timing stage, ``Params.profile``; 1 ends after the dynamics terms, 2, 5, 6 in or after the
        marker levels)."""
        dynamics_terms(mdl, v, t, st, w)
        if stop != 1:
            task_levels(mdl, v, t, d, tau, slot, st, w, c, tasks, g, rec, level_cut(stop))
            if stop != 2 and stop < 5:
                if use_posture != 0:
                    C.posture(mdl, t, st.q, st.qd, w, c, tasks, refresh)
                C.finish(mdl, t, w, c, torque)

    @wp.func
    def clock(t: int, it: int, st: State, g: Goals, rec: Record, prm: Params):
        """Where trial t stands: (active, control time tau [s], record slot or -1, posture refresh)."""
        d = g.data_id[t]
        last = prm.settle_steps + (g.nframes[d] - 1) * prm.spf
        k = st.step[t]
        active = int(st.status[t] == 0 and k <= last)
        tau = scalar(k - prm.settle_steps) * prm.dt
        slot = int(-1)
        kk = k - prm.settle_steps
        if kk >= 0 and kk % prm.spf == 0 and prm.profile == 0:
            slot = (kk / prm.spf) % rec.chunk
        refresh = int(k % prm.spf == 0)
        if prm.profile != 0 and prm.profile != 4:
            refresh = int(it % prm.spf == 0)
        return active, tau, slot, refresh

    @wp.func
    def advance(mdl: ModelArrays, t: int, st: State, w: Work, c: CWork, prm: Params, gam: wp.array(dtype=scalar)):
        """The simulated model: forward dynamics of the commanded torque, semi-implicit Euler, and
        the divergence check (a trial with a NaN or a runaway speed is frozen)."""
        n = mdl.n
        qdd = c.qdd[t]
        for i in range(n):
            qdd[i] = gam[i] - w.bias[t, i]
        D.ltdl_solve(mdl, w.L[t], qdd)
        bad = int(0)
        for i in range(n):
            nqd = st.qd[t, i] + prm.dt * qdd[i]
            if not wp.isfinite(nqd) or wp.abs(nqd) > prm.qd_limit:
                bad = 1
        if bad != 0:
            st.status[t] = 1  # frozen at the last finite state
        else:
            for i in range(n):
                st.qd[t, i] = st.qd[t, i] + prm.dt * qdd[i]
                st.q[t, i] = st.q[t, i] + prm.dt * st.qd[t, i]
            st.step[t] = st.step[t] + 1

    # Read when the kernels are first built (throughput experiment): MDCWARP_MAX_REGISTERS=N caps
    # the fused step's registers per thread (uncapped it takes 224 on sm_90).
    fast = {"fast_math": True} if fast_math else None
    max_reg = int(os.environ.get("MDCWARP_MAX_REGISTERS", "0")) or None

    @wp.kernel(enable_backward=False, module="unique", module_options=fast, cuda_max_registers=max_reg)
    def step_kernel(mdl: ModelArrays, st: State, w: Work, c: CWork, tasks: Tasks, g: Goals, rec: Record,
                    prm: Params, nsteps: int):
        """Advance every trial by up to nsteps control steps (stops at its data's last frame)."""
        t = wp.tid()
        v = st.model_id[t]
        d = g.data_id[t]
        for it in range(nsteps):
            active, tau, slot, refresh = clock(t, it, st, g, rec, prm)
            if active != 0:
                gam = c.tmp[t]
                control(mdl, v, t, d, tau, slot, 1, refresh, prm.profile, st, w, c, tasks, g, rec, gam)
                if slot >= 0:
                    record(mdl, v, t, d, tau, slot, st, w, c, g, rec, gam)
                if prm.profile == 0 or prm.profile == 4:
                    advance(mdl, t, st, w, c, prm, gam)

    # The same step as four kernels per control step (SPLIT_KERNELS): each stage gets its own
    # register allocation (fused, the native straight-line solves spill).
    @wp.kernel(enable_backward=False, module="unique", module_options=fast)
    def split_dynamics_kernel(mdl: ModelArrays, st: State, w: Work, c: CWork, tasks: Tasks, g: Goals, rec: Record,
                              prm: Params, it: int):
        t = wp.tid()
        active, tau, slot, refresh = clock(t, it, st, g, rec, prm)
        if active != 0:
            dynamics_terms(mdl, st.model_id[t], t, st, w)

    @wp.kernel(enable_backward=False, module="unique", module_options=fast)
    def split_levels_kernel(mdl: ModelArrays, st: State, w: Work, c: CWork, tasks: Tasks, g: Goals, rec: Record,
                            prm: Params, it: int):
        t = wp.tid()
        active, tau, slot, refresh = clock(t, it, st, g, rec, prm)
        if active != 0 and prm.profile != 1:
            task_levels(mdl, st.model_id[t], t, g.data_id[t], tau, slot, st, w, c, tasks, g, rec, 0)

    # Timing stages 5 and 6 (inside the marker levels) launch this kernel after the dynamics
    # terms instead of the levels kernel, which keeps the levels kernel free of their cuts.
    @wp.kernel(enable_backward=False, module="unique", module_options=fast)
    def split_levels_stage_kernel(mdl: ModelArrays, st: State, w: Work, c: CWork, tasks: Tasks, g: Goals,
                                  rec: Record, prm: Params, it: int):
        t = wp.tid()
        active, tau, slot, refresh = clock(t, it, st, g, rec, prm)
        if active != 0:
            task_levels(mdl, st.model_id[t], t, g.data_id[t], tau, slot, st, w, c, tasks, g, rec,
                        level_cut(prm.profile))

    @wp.kernel(enable_backward=False, module="unique", module_options=fast)
    def split_finish_kernel(mdl: ModelArrays, st: State, w: Work, c: CWork, tasks: Tasks, g: Goals, rec: Record,
                            prm: Params, it: int):
        t = wp.tid()
        active, tau, slot, refresh = clock(t, it, st, g, rec, prm)
        if active != 0 and (prm.profile == 0 or prm.profile >= 3):
            C.posture(mdl, t, st.q, st.qd, w, c, tasks, refresh)
            C.finish(mdl, t, w, c, c.tmp[t])

    @wp.kernel(enable_backward=False, module="unique", module_options=fast)
    def split_advance_kernel(mdl: ModelArrays, st: State, w: Work, c: CWork, tasks: Tasks, g: Goals, rec: Record,
                             prm: Params, it: int):
        t = wp.tid()
        active, tau, slot, refresh = clock(t, it, st, g, rec, prm)
        if active != 0 and (prm.profile == 0 or prm.profile == 4):
            if slot >= 0:
                record(mdl, st.model_id[t], t, g.data_id[t], tau, slot, st, w, c, g, rec, c.tmp[t])
            advance(mdl, t, st, w, c, prm, c.tmp[t])

    @wp.kernel(enable_backward=False, module="unique", module_options=fast)
    def split_tail_kernel(mdl: ModelArrays, st: State, w: Work, c: CWork, tasks: Tasks, g: Goals, rec: Record,
                          prm: Params, it: int):
        """split_finish_kernel and split_advance_kernel as one (TAIL_KERNELS): z, torque and the
        factor are used again while cached instead of across a kernel boundary."""
        t = wp.tid()
        active, tau, slot, refresh = clock(t, it, st, g, rec, prm)
        if active != 0 and (prm.profile == 0 or prm.profile >= 3):
            C.posture(mdl, t, st.q, st.qd, w, c, tasks, refresh)
            C.finish(mdl, t, w, c, c.tmp[t])
            if prm.profile != 3:
                if slot >= 0:
                    record(mdl, st.model_id[t], t, g.data_id[t], tau, slot, st, w, c, g, rec, c.tmp[t])
                advance(mdl, t, st, w, c, prm, c.tmp[t])

    @wp.kernel(enable_backward=False, module="unique")
    def controller_kernel(mdl: ModelArrays, st: State, w: Work, c: CWork, tasks: Tasks, g: Goals, rec: Record,
                          tau_time: scalar, use_posture: int, qdd_out: wp.array2d(dtype=scalar),
                          gamma_out: wp.array2d(dtype=scalar)):
        """One controller evaluation without integration (for tests): commanded qdd and torque."""
        t = wp.tid()
        v = st.model_id[t]
        d = g.data_id[t]
        n = mdl.n
        control(mdl, v, t, d, tau_time, 0, use_posture, 1, 0, st, w, c, tasks, g, rec, gamma_out[t])
        for i in range(n):
            qdd_out[t, i] = c.qdd[t, i]

    return SimpleNamespace(**{k: v for k, v in locals().items() if not k.startswith("_")})


get = per_scalar(_build)
