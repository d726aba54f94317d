"""Batch assembly and the stepping loop of direct marker control.

:class:`Reconstruction` takes model variants, marker data items and a list of :class:`Trial`
(each names its model, its data and its task hierarchy with gains), uploads everything once, and
runs all trials in parallel: one kernel launch advances every trial by a whole chunk of capture
frames (trials are independent, so no per-step synchronisation and no per-step Python work).
Recorded frames come back chunk by chunk (memory on the device is bounded by the chunk size).

Start-up (documented choice): a one-off least-squares posture, inside the joint limits, on the first frame (all markers
present, see :mod:`mdcwarp.sim.initial`) starts the model, then a settle phase
(``SimSettings.settle`` seconds, goals held at the first frame with zero velocity) lets the
controller take over before t = 0. After that the motion comes from direct marker control alone.
"""

from __future__ import annotations

import logging
import time as _time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import warp as wp

from .._warp import init, np_dtype, resolve_device, scalar_type, trial_major
from ..control.tasks import ControllerSettings, TaskSpec, pack_tasks
from ..data.markerdata import MarkerData
from ..data.trajectory import spline_goals
from ..dynamics import kernels as DK
from ..dynamics.batch import alloc, alloc_work, check_same_topology, upload_models
from ..model.human import Model
from . import kernels as SK

__all__ = ["Trial", "SimSettings", "Result", "Reconstruction", "reconstruct"]

log = logging.getLogger("mdcwarp")


@dataclass
class Trial:
    """One trial of a batch: which model variant, which data item, which hierarchy and gains.
    ``params`` holds the sweep coordinates of the trial (written to the results)."""

    tasks: TaskSpec = field(default_factory=TaskSpec)
    model: int = 0
    data: int = 0
    params: dict = field(default_factory=dict)


@dataclass
class SimSettings:
    """Stepping settings.

    Attributes:
        dt: target control step [s]; the step used divides the capture period exactly
            (1/60 s -> 17 steps of 0.980 ms for dt = 1 ms).
        settle: settle phase before t = 0 [s].
        chunk: capture frames recorded per launch (device memory for records scales with it).
        qd_limit: a joint speed above this [rad/s or m/s] (or a NaN) flags the trial as diverged.
        cutoff_hz: low-pass cut-off for the goal trajectories (None: interpolate the samples).
        max_gap: gaps up to this long [s] are spline-filled; longer ones drop their task rows.
        gravity: [m/s^2].
        init: start posture: 'lsq' (one-off least squares on every marker of the first frame),
            'lsq_controlled' (only the controlled markers) or 'nominal' (zero pose, root moved
            onto the controlled markers' centroid).
        nominal: target of the posture task: 'initial' (the start posture; all coordinates) or
            'zero' (the upright zero pose; the floating root only damped).
        kernel_code: how the step walks the skeleton in its tree solves (mass-matrix factor and
            solve, whitening, marker rows): 'native' compiles them for this skeleton (and the
            links that carry markers) as straight-line code and unrolls the support loops (one
            kernel build per skeleton; on a GPU the step then runs as four kernels per control
            step, replayed from a CUDA graph); 'generic' walks the parent array at run time in one
            fused kernel (one build for every skeleton). 'auto' = 'native'. Same results to
            rounding (tests: 1e-9 in float64). Measured (paper subsets, float32): H100 at 32k
            trials 42 ns per trial-step native without fast math (generic: 83, measured with
            older kernels), 2-core CPU at 1k trials 10.1 vs 18.6 us.
        fast_math: on a GPU, compile the step with CUDA fast math (single precision: denormals
            flushed to zero, division and square root to about 2 ulp instead of exactly rounded).
            Measured on an H100 at 32k trials (native, float32, same run): 38.9 against 42.2 ns
            per trial-step with the paper's subsets, 104 against 118 with 41 markers; the motion
            differs by float32 rounding (tests/test_gpu.py). The CPU step never uses it.
    """

    dt: float = 1e-3
    settle: float = 1.0
    chunk: int = 256
    qd_limit: float = 100.0
    cutoff_hz: float | None = None
    max_gap: float = 0.1
    gravity: float = 9.81
    init: str = "lsq"
    nominal: str = "initial"
    kernel_code: str = "auto"
    fast_math: bool = True


_REC_FIELDS = (("q", "q"), ("qd", "qd"), ("tau", "torque"), ("dq", "dq"), ("x", "marker_tracked"),
               ("goal", "marker_goal"), ("level_err", "level_error"), ("cond", "level_cond"),
               ("bound", "dq_bound"), ("rank", "rank"))
"""(device record field, Result field) of the recorded frames."""


def trials_q_true(data: Sequence[MarkerData], trials: Sequence[Trial], model: Model, F: int) -> np.ndarray | None:
    """(T, F, n) ground-truth joint angles of each trial's data item (NaN where the item has none
    or other DoF names), or None when no item carries any."""
    if not any(d.q_true is not None for d in data):
        return None
    q_true = np.full((len(trials), F, model.n), np.nan)
    for t, tr in enumerate(trials):
        d = data[tr.data]
        if d.q_true is not None and d.dof_names == model.dof_names:
            q_true[t, : d.nframes] = d.q_true
    return q_true


def native_key(model: Model) -> tuple:
    """What the native step kernels are compiled for: (parent tuple, links that carry markers)."""
    return (tuple(int(p) for p in model.dof_parent), tuple(sorted({int(b) for b in model.marker_link if b >= 0})))


@dataclass
class Result:
    """Recorded reconstruction, trial axis first (T trials, F frames, n DoFs, M markers, L levels).

    q, qd, torque, dq: (T, F, n) [rad | m, rad/s | m/s, N m | N, rad | m]; marker_tracked,
    marker_goal: (T, F, M, 3) [m]; marker_error: (T, F, M) [m]; level_error, level_cond: (T, F, L);
    dq_bound, dq_max, dq_min: (T, F); rank: (T, F); status: (T,) strings; q_true: (T, F, n) or None;
    controlled: (T, M) level of each marker (0 = not controlled, 1 = highest).
    """

    time: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    torque: np.ndarray
    dq: np.ndarray
    marker_tracked: np.ndarray
    marker_goal: np.ndarray
    marker_error: np.ndarray
    level_error: np.ndarray
    level_cond: np.ndarray
    dq_bound: np.ndarray
    dq_max: np.ndarray
    dq_min: np.ndarray
    rank: np.ndarray
    status: list
    controlled: np.ndarray
    dof_names: list
    marker_names: list
    trials: list
    q_true: np.ndarray | None = None
    info: dict = field(default_factory=dict)

    def rms_error(self, t0: float = 0.5, markers=None) -> np.ndarray:
        """(T, M) RMS marker error [m] over frames with time >= t0 (NaN-aware)."""
        sel = self.time >= t0
        e = self.marker_error[:, sel]
        if markers is not None:
            e = e[..., [self.marker_names.index(m) for m in markers]]
        with np.errstate(invalid="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            return np.sqrt(np.nanmean(e * e, axis=1))


class Reconstruction:
    """A batch of direct-marker-control trials ready to run on one device.

    Args:
        models: model variants (same skeleton and marker set).
        data: marker data items (same capture rate); their labels are matched to model markers.
        trials: the trial list (T trials).
        controller: :class:`ControllerSettings`; sim: :class:`SimSettings`.
        device: 'cpu', 'cuda:N' or 'auto'; dtype: 'float32' or 'float64'.
    """

    def __init__(self, models: Model | Sequence[Model], data: MarkerData | Sequence[MarkerData],
                 trials: Sequence[Trial] | None = None, controller: ControllerSettings | None = None,
                 sim: SimSettings | None = None, device: str = "auto", dtype: str = "float32"):
        init()
        self.models = [models] if isinstance(models, Model) else list(models)
        self.data = [data] if isinstance(data, MarkerData) else list(data)
        self.trials = list(trials) if trials is not None else [Trial()]
        self.ctrl = controller or ControllerSettings()
        self.sim = sim or SimSettings()
        self.device = resolve_device(device)
        self.scalar = scalar_type(dtype)
        self.dtype = np_dtype(self.scalar)
        check_same_topology(self.models)
        self._validate()
        self._build()

    # ------------------------------------------------------------------ validation
    def _validate(self):
        if not self.trials:
            raise ValueError("no trials to run")
        m0 = self.models[0]
        rates = {d.rate for d in self.data}
        if len(rates) != 1:
            raise ValueError(f"all data items of a batch need one capture rate, got {sorted(rates)} Hz: resample or split the batch")
        s = self.sim
        if not (s.dt > 0 and np.isfinite(s.dt)):
            raise ValueError(f"sim.dt must be a positive step [s], got {s.dt!r}")
        if s.settle < 0:
            raise ValueError(f"sim.settle must be >= 0 [s], got {s.settle!r}")
        if s.init not in ("lsq", "lsq_controlled", "nominal"):
            raise ValueError(f"sim.init={s.init!r}: use 'lsq', 'lsq_controlled' or 'nominal'")
        if s.nominal not in ("initial", "zero"):
            raise ValueError(f"sim.nominal={s.nominal!r}: use 'initial' or 'zero'")
        if s.kernel_code not in ("auto", "native", "generic"):
            raise ValueError(f"sim.kernel_code={s.kernel_code!r}: use 'auto', 'native' or 'generic'")
        if not isinstance(s.fast_math, (bool, np.bool_)):
            raise ValueError(f"sim.fast_math={s.fast_math!r}: use true or false")
        if s.chunk < 1:
            raise ValueError(f"sim.chunk must be >= 1 frame, got {s.chunk!r}")
        c = self.ctrl
        if c.posture_metric not in ("joint", "mass"):
            raise ValueError(f"controller.posture_metric={c.posture_metric!r}: use 'joint' or 'mass'")
        for name in ("vmax", "sr_eps", "sr_damp", "jl_margin", "jl_kp", "jl_kv"):
            v = getattr(c, name)
            if not np.isfinite(v) or v < 0 or (name == "vmax" and v == 0):
                raise ValueError(f"controller.{name}={v!r} must be finite and {'> 0' if name == 'vmax' else '>= 0'}")
        for i, tr in enumerate(self.trials):
            if not 0 <= tr.model < len(self.models):
                raise ValueError(f"trial {i}: model index {tr.model} out of range ({len(self.models)} variant(s))")
            if not 0 <= tr.data < len(self.data):
                raise ValueError(f"trial {i}: data index {tr.data} out of range ({len(self.data)} item(s))")
            d = self.data[tr.data]
            both = [m for m in d.labels if m in set(m0.marker_names)]
            try:
                tr.tasks.validate(both, where=f"data item {tr.data} ({d.source or 'marker data'})" + ("" if set(d.labels) <= set(m0.marker_names) else " or the model"))
            except ValueError as e:
                raise ValueError(f"trial {i}: {e}") from None

    # ------------------------------------------------------------------ device arrays
    def _build(self):
        native = self.sim.kernel_code in ("native", "auto")
        self.fast_math = bool(self.sim.fast_math) and not trial_major(self.device)  # GPU only
        ns = SK.step_kernels(self.scalar, native_key(self.models[0]) if native else (), self.fast_math)
        self.ns = ns
        self.kernel_code = "native" if native else "generic"
        # the native kernels run as four per step: so split, each gets its own register budget
        # (fused, their straight-line solves spill; measured on an H100, see benchmarks/)
        self.split = native and not trial_major(self.device)
        # which split kernels (SK.SPLIT_MODES): "four" or "tail" (posture to integration in one)
        self.split_mode = SK.split_mode()
        self._frame_graphs = {}  # split mode -> CUDA graph of one capture frame
        dev = self.device
        m0 = self.models[0]
        T = len(self.trials)
        n = m0.n
        M = m0.nmarkers
        self.T, self.n, self.M = T, n, M
        rate = self.data[0].rate
        self.spf = max(1, int(round(1.0 / (rate * self.sim.dt))))
        self.dt = 1.0 / (rate * self.spf)
        self.settle_steps = int(round(self.sim.settle / self.dt))
        self.nframes = max(d.nframes for d in self.data)
        dns = DK.get(self.scalar)
        self.mdl = upload_models(dns, self.models, dev, self.sim.gravity)
        self.work = alloc_work(dns, T, n, dev, mass_matrix=False)

        packed = pack_tasks([tr.tasks for tr in self.trials], m0.marker_names)
        L = packed["L"]
        self.L = L
        R = 3 * packed["widest"]
        if self.ctrl.joint_limits:
            R = max(R, n)
        if self.ctrl.max_rows:
            R = max(R, int(self.ctrl.max_rows))
        s = self.scalar
        tk = ns.Tasks()
        tk.slot_marker = wp.array(packed["slot_marker"], dtype=wp.int32, device=dev)
        tk.level_start = wp.array(packed["level_start"], dtype=wp.int32, device=dev)
        tk.n_levels = wp.array(packed["n_levels"], dtype=wp.int32, device=dev)
        tk.kp = wp.array(packed["kp"].astype(self.dtype), dtype=s, device=dev)
        tk.kv = wp.array(packed["kv"].astype(self.dtype), dtype=s, device=dev)
        tk.post_kp = wp.array(packed["post_kp"].astype(self.dtype), dtype=s, device=dev)
        tk.post_kv = wp.array(packed["post_kv"].astype(self.dtype), dtype=s, device=dev)
        root = m0.root_dofs
        mask = np.ones(n) if self.sim.nominal == "initial" else (~root).astype(float)
        tk.post_mask = wp.array(mask.astype(self.dtype), dtype=s, device=dev)
        tk.q_nominal = wp.array(np.zeros((1, n), self.dtype), dtype=s, device=dev)
        c = self.ctrl
        tk.vmax, tk.sr_eps, tk.sr_damp = s(c.vmax), s(c.sr_eps), s(c.sr_damp)
        tk.post_metric = int(c.posture_metric == "joint")
        tk.jl_on, tk.jl_margin, tk.jl_kp, tk.jl_kv = int(c.joint_limits), s(c.jl_margin), s(c.jl_kp), s(c.jl_kv)
        self.tasks = tk

        cw = ns.CWork()
        cw.Jr = alloc((T, R, n), s, dev)
        cw.U = alloc((T, n, n), s, dev)
        cw.lev_start = alloc((T, n + 1), wp.int32, dev)
        cw.Minv = alloc((T, n, n), s, dev)
        for name in ("Rc", "G", "E", "V"):
            setattr(cw, name, alloc((T, R, R), s, dev))
        for name in ("rn", "eacc", "epos", "ya", "yp"):
            setattr(cw, name, alloc((T, R), s, dev))
        for name in ("z", "zq", "qdd", "dq", "tmp", "tmp2"):
            setattr(cw, name, alloc((T, n), s, dev))
        cw.Bw = alloc((T, max(R, n), n), s, dev)
        cw.nb = wp.zeros(T, dtype=wp.int32, device=dev)
        joint_posture = c.posture_metric == "joint"
        cw.Vq = alloc((T, n, n) if joint_posture else (T, 1, 1), s, dev)
        cw.nv = wp.full(T, -1, dtype=wp.int32, device=dev)
        cw.sup = alloc((T, n), wp.int32, dev)
        cw.insup = alloc((T, n), wp.int32, dev)
        cw.rlo = alloc((T, R), wp.int32, dev)
        cw.rhi = alloc((T, R), wp.int32, dev)
        cw.ulo = alloc((T, n), wp.int32, dev)
        cw.uhi = alloc((T, n), wp.int32, dev)
        cw.nsup = wp.zeros(T, dtype=wp.int32, device=dev)
        cw.nsat = wp.zeros(T, dtype=wp.int32, device=dev)
        cw.dx2 = alloc((T,), s, dev)
        self.cwork = cw

        # goals: every data item splined onto the model's marker list
        F = self.nframes
        coef = np.zeros((len(self.data), F - 1, M, 4, 3), self.dtype)
        valid = np.zeros((len(self.data), F, M), np.uint8)
        for i, d in enumerate(self.data):
            cf, v = spline_goals(d, m0.marker_names, self.sim.cutoff_hz, self.sim.max_gap)
            coef[i, : d.nframes - 1] = cf
            valid[i, : d.nframes] = v
        self.goal_valid = valid.astype(bool)
        g = ns.Goals()
        g.coef = wp.array(coef, dtype=ns.vec3, device=dev)
        g.valid = wp.array(valid, dtype=wp.uint8, device=dev)
        g.nframes = wp.array(np.array([d.nframes for d in self.data], np.int32), dtype=wp.int32, device=dev)
        g.rate = wp.array(np.full(len(self.data), rate, self.dtype), dtype=s, device=dev)
        g.data_id = wp.array(np.array([tr.data for tr in self.trials], np.int32), dtype=wp.int32, device=dev)
        self.goals = g
        self._coef0 = coef[:, 0, :, 0, :]  # (D, M, 3) first-frame positions

        C = min(self.sim.chunk, F)
        rec = ns.Record()
        rec.q = alloc((T, C, n), s, dev)
        rec.qd = alloc((T, C, n), s, dev)
        rec.tau = alloc((T, C, n), s, dev)
        rec.dq = alloc((T, C, n), s, dev)
        rec.x = alloc((T, C, M), ns.vec3, dev)
        rec.goal = alloc((T, C, M), ns.vec3, dev)
        rec.level_err = alloc((T, C, max(L, 1)), s, dev)
        rec.cond = alloc((T, C, max(L, 1)), s, dev)
        rec.bound = alloc((T, C), s, dev)
        rec.rank = alloc((T, C), wp.int32, dev)
        rec.chunk = C
        self.rec = rec
        self.C = C

        prm = ns.Params()
        prm.dt = s(self.dt)
        prm.spf = self.spf
        prm.settle_steps = self.settle_steps
        prm.qd_limit = s(self.sim.qd_limit)
        prm.profile = 0
        self.prm = prm

        st = ns.State()
        st.q = alloc((T, n), s, dev)
        st.qd = alloc((T, n), s, dev)
        st.step = wp.zeros(T, dtype=wp.int32, device=dev)
        st.status = wp.zeros(T, dtype=wp.int32, device=dev)
        st.model_id = wp.array(np.array([tr.model for tr in self.trials], np.int32), dtype=wp.int32, device=dev)
        self.state = st
        self.reset()

    def initial_q(self) -> np.ndarray:
        """(T, n) start posture (see ``SimSettings.init``), computed once per distinct
        (model variant, data item, controlled markers) and shared by the trials that have it."""
        m0 = self.models[0]
        T = self.T
        keys = []
        for tr in self.trials:
            used = tuple(sorted(m for lev in tr.tasks.levels for m in lev)) if self.sim.init != "lsq" else ()
            keys.append((tr.model, tr.data, used))
        uniq = list(dict.fromkeys(keys))
        first = [keys.index(k) for k in uniq]
        q = np.zeros((len(uniq), m0.n))
        if not (self.sim.init == "nominal" and m0.root != "floating"):
            from ..dynamics.batch import Dynamics
            from .initial import least_squares_posture, rigid_yaw_start

            dyn = Dynamics(self.models, trials=len(uniq), model_id=[k[0] for k in uniq], dtype="float64", device=self.device)
            targets = self._coef0[[k[1] for k in uniq]]  # (U, M, 3) first-frame goals
            valid0 = self.goal_valid[[k[1] for k in uniq], 0]  # (U, M)
            use = valid0.copy()
            if self.sim.init in ("nominal", "lsq_controlled"):
                controlled = np.zeros_like(valid0)
                for u, t in enumerate(first):
                    tr = self.trials[t]
                    controlled[u, [m0.marker_names.index(m) for lev in tr.tasks.levels for m in lev]] = True
                use &= controlled
            if m0.root == "floating":  # turn and move the root onto the markers used (rigid, about the vertical)
                q = rigid_yaw_start(dyn, targets, use.astype(float))
            if self.sim.init != "nominal":
                q, rms = least_squares_posture(dyn, targets, use.astype(float), q)
                self.init_rms = rms
                log.info("start posture: least squares on the first frame (%s markers), RMS residual %.2f mm (median over "
                         "%d distinct start(s))", "controlled" if self.sim.init == "lsq_controlled" else "all present",
                         1e3 * float(np.median(rms)), len(uniq))
        return q[[uniq.index(k) for k in keys]]

    def reset(self, q0: np.ndarray | None = None):
        """Put every trial back at its start posture, step 0, status ok. The nominal posture of the
        posture task is the start posture (``SimSettings.nominal == 'initial'``) or the zero pose."""
        q0 = self.initial_q() if q0 is None else np.asarray(q0, float)
        self.q_start = q0
        nominal = q0 if self.sim.nominal == "initial" else np.zeros_like(q0)
        self.tasks.q_nominal = wp.array(nominal.astype(self.dtype), dtype=self.scalar, device=self.device)
        self.state.q.assign(q0.astype(self.dtype))
        self.state.qd.zero_()
        self.state.step.zero_()
        self.state.status.zero_()

    # ------------------------------------------------------------------ running
    def run(self, progress: bool = True, sink: Callable[[int, int, dict], None] | None = None,
            keep: bool = True) -> Result:
        """Run every trial to the end of its data. Returns the :class:`Result`; ``sink(f0, f1,
        arrays)``, if given, receives each chunk of frames as it arrives (e.g. a
        :class:`mdcwarp.io.ResultWriter`). With ``keep=False`` the host keeps no frames (memory
        bounded by one chunk) and the returned Result carries only the per-trial fields."""
        T, n, M, L, F, C = self.T, self.n, self.M, max(self.L, 1), self.nframes, self.C
        dt = self.dtype
        out = None
        if keep:
            out = dict(
                q=np.full((T, F, n), np.nan, dt), qd=np.full((T, F, n), np.nan, dt),
                torque=np.full((T, F, n), np.nan, dt), dq=np.full((T, F, n), np.nan, dt),
                marker_tracked=np.full((T, F, M, 3), np.nan, dt), marker_goal=np.full((T, F, M, 3), np.nan, dt),
                level_error=np.full((T, F, L), np.nan, dt), level_cond=np.full((T, F, L), np.nan, dt),
                dq_bound=np.full((T, F), np.nan, dt), rank=np.zeros((T, F), np.int32),
            )
        t_compile = _time.perf_counter()
        for kern in self._kernels():  # compile (or load from the cache) the kernels run() launches first
            wp.load_module(kern.module, device=self.device)
        t_compile = _time.perf_counter() - t_compile
        t_start = _time.perf_counter()
        if self.settle_steps:
            self._advance(self.settle_steps)
        nchunks = (F + C - 1) // C
        for ci in range(nchunks):
            f0, f1 = ci * C, min(F, (ci + 1) * C)
            for name, _ in _REC_FIELDS:
                a = getattr(self.rec, name)
                a.fill_(0 if name == "rank" else float("nan"))
            self._advance(C * self.spf)
            chunk = {}
            for name, key in _REC_FIELDS:
                a = getattr(self.rec, name).numpy()[:, : f1 - f0]
                if out is not None:
                    out[key][:, f0:f1] = a
                chunk[key] = a
            if sink is not None:
                sink(f0, f1, chunk)
            if progress:
                el = _time.perf_counter() - t_start
                rate = f1 / max(el, 1e-9)
                log.info("frames %d/%d (%.0f%%) of %d trial(s): %.0f frames/s, %.1f s elapsed, ETA %.1f s",
                         f1, F, 100.0 * f1 / F, T, rate, el, (F - f1) / max(rate, 1e-9))
        wall = _time.perf_counter() - t_start
        status_code = self.state.status.numpy()
        res = self._result(out, status_code, wall)
        res.info["compile_time"] = t_compile
        return res

    def _result(self, out: dict, status_code: np.ndarray, wall: float) -> Result:
        m0 = self.models[0]
        F = self.nframes
        err = dq_max = dq_min = None
        if out is None:
            out = {key: None for _, key in _REC_FIELDS}
        else:
            with np.errstate(invalid="ignore"):
                err = np.linalg.norm(out["marker_tracked"] - out["marker_goal"], axis=-1)
                dqm = out["dq"]
                dq_max = np.where(np.all(np.isnan(dqm), -1), np.nan, np.nanmax(np.where(np.isnan(dqm), -np.inf, dqm), -1))
                dq_min = np.where(np.all(np.isnan(dqm), -1), np.nan, np.nanmin(np.where(np.isnan(dqm), np.inf, dqm), -1))
        controlled = np.zeros((self.T, self.M), np.int32)
        for t, tr in enumerate(self.trials):
            for k, lev in enumerate(tr.tasks.levels, 1):
                for m in lev:
                    controlled[t, m0.marker_names.index(m)] = k
        q_true = trials_q_true(self.data, self.trials, m0, F)
        status = [SK.STATUS_NAMES.get(int(s), "unknown") for s in status_code]
        steps = self.settle_steps + (F - 1) * self.spf + 1
        info = dict(wall_time=wall, dt=self.dt, steps_per_frame=self.spf, settle_steps=self.settle_steps, steps=steps,
                    device=self.device, dtype=np.dtype(self.dtype).name, trials=self.T,
                    seconds_per_trial_step=wall / (steps * self.T), realtime_factor=(F - 1) / self.data[0].rate / wall)
        return Result(time=np.arange(F) / self.data[0].rate, dq_max=dq_max, dq_min=dq_min, marker_error=err,
                      status=status, controlled=controlled, dof_names=list(m0.dof_names),
                      marker_names=list(m0.marker_names), trials=self.trials, q_true=q_true, info=info, **out)

    def _kernels(self, split: bool | None = None, profile: int = 0) -> list:
        """The step kernels in launch order: the split ones (``split_mode``), or the fused one;
        split timing stages 5 and 6 (inside the levels) launch their own levels kernel and nothing
        after it."""
        split = self.split if split is None else split
        if not split:
            return [self.ns.step_kernel]
        if profile in (5, 6):
            return [self.ns.split_dynamics_kernel, self.ns.split_levels_stage_kernel]
        return [getattr(self.ns, k) for k in SK.SPLIT_MODES[self.split_mode]]

    def _advance(self, nsteps: int) -> None:
        """``nsteps`` control steps the way :meth:`run` takes them: one fused launch, or (native
        kernels) four kernels per step, on a GPU replayed from a CUDA graph of one capture frame."""
        if not self.split:
            self.step(nsteps)
            return
        reps, rest = divmod(int(nsteps), self.spf)
        if reps and not trial_major(self.device):
            graph = self._frame_graphs.get(self.split_mode)
            if graph is None:
                with wp.ScopedCapture(device=self.device) as cap:
                    self.step(self.spf, split=True)
                graph = self._frame_graphs[self.split_mode] = cap.graph
            for _ in range(reps):
                wp.capture_launch(graph)
        elif reps:
            self.step(reps * self.spf, split=True)
        if rest:
            self.step(rest, split=True)

    def step(self, nsteps: int, block_dim: int = 256, profile: int = 0, split: bool | None = None) -> None:
        """Advance every trial by ``nsteps`` control steps (one launch; recording as in :meth:`run`).
        For benchmarks and custom loops; :meth:`run` is the normal entry point.

        ``split`` runs each control step as four kernels (dynamics terms, task levels, posture and
        torque, recording and integration; ``split_mode`` "tail": the last two as one) instead of
        one launch for all ``nsteps``: the same arithmetic, in more launches, each kernel with its
        own register allocation (None: as :meth:`run` does, i.e. split with the native kernels,
        fused with the generic ones).

        ``profile`` (timing only) 1, 2 or 3 repeats the step's first stages ``nsteps`` times on the
        current state and stops after the dynamics terms (FK, RNEA, CRBA, LTDL), after the
        marker levels, or after posture and torque; nothing is recorded or integrated. ``profile``
        4 is the whole step, integration included, without recording (the recording's share).
        5 and 6 stop inside the marker levels, after their task rows are built (not resolved) and
        after their Gram-Schmidt (without the small dense solves)."""
        if profile not in (0, 1, 2, 3, 4, 5, 6):
            raise ValueError(f"profile={profile!r}: use 0 (normal step) or 1-6 (timing stages)")
        split = self.split if split is None else bool(split)
        self.prm.profile = int(profile)
        args = [self.mdl, self.state, self.work, self.cwork, self.tasks, self.goals, self.rec, self.prm]
        try:
            if not split:
                wp.launch(self.ns.step_kernel, dim=self.T, inputs=args + [int(nsteps)], device=self.device,
                          block_dim=block_dim)
                return
            kernels = self._kernels(split=True, profile=profile)
            for it in range(int(nsteps)):
                for kern in kernels:
                    wp.launch(kern, dim=self.T, inputs=args + [it], device=self.device, block_dim=block_dim)
        finally:
            self.prm.profile = 0

    def evaluate_controller(self, q, qd, time: float, posture: bool = True):
        """One controller evaluation at state (q, qd) (T, n) and data time [s], without stepping.
        Returns (qdd (T, n), torque (T, n)) as float64 numpy arrays."""
        self.state.q.assign(np.asarray(q, self.dtype))
        self.state.qd.assign(np.asarray(qd, self.dtype))
        qdd = alloc((self.T, self.n), self.scalar, self.device)
        gam = alloc((self.T, self.n), self.scalar, self.device)
        wp.launch(self.ns.controller_kernel, dim=self.T,
                  inputs=[self.mdl, self.state, self.work, self.cwork, self.tasks, self.goals, self.rec,
                          self.scalar(time), int(posture), qdd, gam], device=self.device)
        return qdd.numpy().astype(np.float64), gam.numpy().astype(np.float64)


def reconstruct(model: Model, data: MarkerData, tasks: TaskSpec | None = None, **kw) -> Result:
    """Reconstruct one trial (convenience wrapper of :class:`Reconstruction`)."""
    progress = kw.pop("progress", False)
    rec = Reconstruction(model, data, [Trial(tasks or TaskSpec())], **kw)
    return rec.run(progress=progress)
