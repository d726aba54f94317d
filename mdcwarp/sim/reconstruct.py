"""The batch of direct-marker-control trials on one device and its run loop.

:class:`Reconstruction` takes model variants, marker data items and a list of :class:`Trial`
(each names its model, its data and its task hierarchy with gains), uploads everything once, and
runs all trials in parallel: one launch (or one CUDA graph) advances every trial by a whole chunk
of capture frames (trials are independent, so no per-step synchronisation and no per-step Python
work). Recorded frames come back chunk by chunk (device memory is bounded by the chunk size).

Start-up (documented choice): a one-off least-squares posture, inside the joint limits, on the
first frame (all markers present, :func:`mdcwarp.fit.initial.start_postures`) starts the model,
then a settle phase (``SimSettings.settle`` seconds, goals held at the first frame with zero
velocity) lets the controller take over before t = 0. After that the motion comes from direct
marker control alone.
"""

from __future__ import annotations

import dataclasses
import logging
import time as _time
from collections.abc import Callable, Sequence

import numpy as np
import warp as wp

from .._warp import TrialThreads, init, np_dtype, resolve_device, scalar_type
from ..control.tasks import (
    ControllerSettings,
    TaskSpec,
    acceleration_bounds,
    marker_levers,
    pack_tasks,
    range_choice,
    range_dofs,
)
from ..data.markerdata import MarkerData, warn_unseen
from ..data.trajectory import goal_cutoffs, log_cutoffs, noise_estimates
from ..dynamics import kernels as DK
from ..dynamics.batch import alloc, alloc_work, check_same_topology, upload_models
from ..fit.initial import start_postures
from ..model.human import Model
from ..model.opensim_coordinates import opensim_angles, opensim_names
from ..model.skeleton import SLIDE
from ..result import Result, frame_metrics, trials_q_true
from ..types import STATUS_DIVERGED, STATUS_NAMES, STATUS_OK, STATUS_RECOVERED, structs
from . import allocate
from .plan import LaunchPlan
from .recovery import FLAG_LOST, FLAG_RESEATED, RESEAT_SETTLE, reseat, speed_bounds
from .settings import SimSettings, Trial

__all__ = ["Reconstruction", "reconstruct"]

log = logging.getLogger("mdcwarp")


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
        self.device = resolve_device(device, trials=len(self.trials), cores=self.sim.threads)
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
        self.sim.validate()
        self.ctrl.validate()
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
        if m0.unplaced_markers:
            raise ValueError(f"marker(s) {m0.unplaced_markers} have no offset on the model: fit the subject to a static trial first "
                             "(mdcwarp.fit.fit_subject, or data.scale=true in the job)")
        for k, d in enumerate(self.data):
            warn_unseen(d, sorted({m for tr in self.trials if tr.data == k for lev in tr.tasks.levels for m in lev}))

    # ------------------------------------------------------------------ device arrays
    def _build(self):
        m0 = self.models[0]
        self.plan = LaunchPlan.of(self.scalar, self.device, m0, self.sim.kernel_code, self.sim.fast_math,
                                  trials=len(self.trials))
        self.ns = self.plan.namespace
        self._frame_graph = None  # CUDA graph of one capture frame (split kernels on a GPU)
        dev, pad, S = self.device, int(self.sim.trial_pad), structs(self.scalar)
        T, n, M = len(self.trials), m0.n, m0.nmarkers
        self.T, self.n, self.M = T, n, M
        rate = self.data[0].rate
        self.spf = max(1, int(round(1.0 / (rate * self.sim.dt))))
        self.dt = 1.0 / (rate * self.spf)
        if abs(self.dt - self.sim.dt) > 0.05 * self.sim.dt:  # a few per cent are the rounding every rate needs
            log.info("control step %.4g ms instead of solver.dt=%.4g ms: a whole number of steps (%d) must fill one "
                     "capture frame (%g Hz)", 1e3 * self.dt, 1e3 * self.sim.dt, self.spf, rate)
        self.settle_steps = int(round(self.sim.settle / self.dt))
        self.nframes = F = max(d.nframes for d in self.data)
        self.mdl = upload_models(DK.get(self.scalar), self.models, dev, self.sim.gravity,
                                 ranges=range_dofs(m0.dof_names, self.ctrl.joint_limits))
        self.work = alloc_work(DK.get(self.scalar), T, n, dev, mass_matrix=False, pad=pad)

        packed = pack_tasks([tr.tasks for tr in self.trials], m0.marker_names)
        self.L = packed["L"]
        R = 3 * packed["widest"]  # task rows of the widest level
        if range_choice(self.ctrl.joint_limits) != "none":
            R = max(R, n)
        if self.ctrl.max_rows:
            R = max(R, int(self.ctrl.max_rows))
        self.tasks = allocate.upload_tasks(S, packed, m0, self.ctrl, self.sim.nominal, dev)
        self.cwork = allocate.alloc_controller_work(S, T, R, n, self.ctrl.posture_metric == "joint", dev, pad)
        data_id = np.array([tr.data for tr in self.trials], np.int32)
        self.cutoffs = goal_cutoffs(self.data, m0.marker_names, self.sim.cutoff_hz)
        log_cutoffs(self.cutoffs)
        self.goals, self.goal_valid, self.goal_coef = allocate.upload_goals(
            S, self.data, data_id, m0.marker_names, [fc for fc, _ in self.cutoffs], self.sim.max_gap, dev)
        self.amax = acceleration_bounds(self.goal_coef, self.goal_valid, self.ctrl.amax)
        self.goals.amax = wp.array(self.amax.astype(self.dtype), dtype=self.scalar, device=dev)  # qd_bound: reset()
        noise = noise_estimates(self.data, m0.marker_names, self.cutoffs) if self.ctrl.lever is None else [None] * len(self.data)
        self.lever = marker_levers(noise, self.ctrl.lever)
        for d, lever in enumerate(self.lever):
            if lever > 0:
                log.info("data item %d: directions its markers move by less than %.1f mm per radian are held, not followed "
                         "(solver.lever%s)", d, 1e3 * lever, "" if self.ctrl.lever is not None else ": its noise over 0.5 rad")
        self.goals.lever = wp.array(self.lever.astype(self.dtype), dtype=self.scalar, device=dev)
        self._first_goals = self.goal_coef[:, 0, :, 0, :]
        self.C = min(self.sim.chunk, F)
        self.nq = m0.nq
        self.opensim_names = opensim_names(m0)
        self.rec = allocate.alloc_record(S, T, self.C, n, m0.nq, M, self.L, dev, pad)
        self.prm = allocate.make_params(S, self.dt, self.spf, self.settle_steps)
        self.state = allocate.alloc_state(S, T, n, m0.nq, [tr.model for tr in self.trials], dev, pad)
        self.trial_threads = TrialThreads(T, self.sim.threads, dev)
        self.reset()

    @property
    def threads(self) -> int:
        """CPU threads the trial axis is stepped on (1 on a GPU)."""
        return self.trial_threads.count

    @property
    def kernel_code(self) -> str:
        return self.plan.kernel_code

    @property
    def fast_math(self) -> bool:
        return self.plan.fast_math

    @property
    def split(self) -> bool:
        return self.plan.split

    def initial_q(self) -> np.ndarray:
        """(T, nq) start posture (see ``SimSettings.init``), shared by trials with the same start."""
        q, rms = start_postures(self.models, self.trials, self._first_goals, self.goal_valid[:, 0], self.sim.init,
                                self.device, log)
        if rms is not None:
            self.init_rms = rms
        return q

    def reset(self, q0: np.ndarray | None = None):
        """Put every trial back at its start posture, step 0, status ok. The nominal posture of the
        posture task is the start posture (``SimSettings.nominal == 'initial'``) or the zero pose."""
        q0 = self.initial_q() if q0 is None else np.asarray(q0, float)
        self.q_start = q0
        nominal = q0 if self.sim.nominal == "initial" else np.broadcast_to(self.models[0].neutral_q(), q0.shape)
        self.tasks.q_nominal = wp.array(nominal.astype(self.dtype), dtype=self.scalar, device=self.device)
        self.state.q.assign(q0.astype(self.dtype))
        self.state.qd.zero_()
        self.state.step.zero_()
        self.state.status.zero_()
        self.state.stop.fill_(np.iinfo(np.int32).max)  # run() sets it chunk by chunk
        self.state.trip.fill_(-1)
        owner = {tr.data: t for t, tr in reversed(list(enumerate(self.trials)))}  # each data item's first trial
        first = [owner.get(d, 0) for d in range(len(self.data))]
        self.qd_bound = speed_bounds(self.models, [self.trials[t].model for t in first], q0[first], self.goal_coef,
                                     self.goal_valid, self.sim.divergence_factor, self.sim.qd_limit)
        self.goals.qd_bound = wp.array(self.qd_bound.astype(self.dtype), dtype=self.scalar, device=self.device)
        self._frame_graph = None  # a captured graph holds the arrays of its capture: capture again
        self.frame_flag = np.zeros((self.T, self.nframes), np.uint8)  # per frame: sim.recovery's FLAG_*
        self.reseats = np.zeros(self.T, np.int32)
        self._frozen = np.zeros(self.T, bool)  # diverged and not re-seated: left frozen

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
                q=np.full((T, F, self.nq), np.nan, dt), qd=np.full((T, F, n), np.nan, dt),
                angles=np.full((T, F, len(self.models[0].coord_names)), np.nan, dt),
                opensim_angles=np.full((T, F, len(self.opensim_names)), np.nan, dt),
                torque=np.full((T, F, n), np.nan, dt), dq=np.full((T, F, n), np.nan, dt),
                marker_tracked=np.full((T, F, M, 3), np.nan, dt), marker_goal=np.full((T, F, M, 3), np.nan, dt),
                level_error=np.full((T, F, L), np.nan, dt), level_cond=np.full((T, F, L), np.nan, dt),
                dq_bound=np.full((T, F), np.nan, dt), rank=np.zeros((T, F), np.int32),
            )
        t_compile = _time.perf_counter()
        self.plan.load()  # compile (or load from the cache) what run() launches, before the clock starts
        t_compile = _time.perf_counter() - t_compile
        if self.threads > 1:
            log.info("stepping %d trials on %d CPU threads (solver.threads)", T, self.threads)
        t_start = _time.perf_counter()
        if self.settle_steps:
            self.run_until(self.settle_steps)
        nchunks = (F + C - 1) // C
        for ci in range(nchunks):
            f0, f1 = ci * C, min(F, (ci + 1) * C)
            for name, _ in allocate.RECORD_FIELDS:
                getattr(self.rec, name).fill_(0 if name == "rank" else float("nan"))
            self.run_until(self.settle_steps + f1 * self.spf)
            chunk = {"frame_flag": self.frame_flag[:, f0:f1].copy()}
            for name, key in allocate.RECORD_FIELDS:
                a = getattr(self.rec, name).numpy()[:, : f1 - f0]
                if out is not None:
                    out[key][:, f0:f1] = a
                chunk[key] = a
            q64 = chunk["q"].astype(np.float64)
            chunk["angles"] = self.models[0].coordinates(q64).astype(dt)
            chunk["opensim_angles"] = opensim_angles(self.models[0], q64)[1].astype(dt)
            if out is not None:
                out["angles"][:, f0:f1] = chunk["angles"]
                out["opensim_angles"][:, f0:f1] = chunk["opensim_angles"]
            if sink is not None:
                sink(f0, f1, chunk)
            if progress:
                el = _time.perf_counter() - t_start
                rate = f1 / max(el, 1e-9)
                log.info("frames %d/%d (%.0f%%) of %d trial(s): %.0f frames/s, %.1f s elapsed, ETA %.1f s",
                         f1, F, 100.0 * f1 / F, T, rate, el, (F - f1) / max(rate, 1e-9))
        wall = _time.perf_counter() - t_start
        for t in np.flatnonzero(self.reseats):
            log.warning("trial %d%s: re-seated %d time(s); %d of %d frames flagged (excluded from its metrics)", t,
                        _params(self.trials[t]), self.reseats[t], int((self.frame_flag[t] != 0).sum()), F)
        res = self._result(out, self.state.status.numpy(), wall)
        res.info["compile_time"] = t_compile
        return res

    def _result(self, out: dict | None, status_code: np.ndarray, wall: float) -> Result:
        m0 = self.models[0]
        F = self.nframes
        derived = {"marker_error": None, "dq_max": None, "dq_min": None}
        if out is None:
            out = {key: None for _, key in allocate.RECORD_FIELDS}
            out["angles"] = None
            out["opensim_angles"] = None
        else:
            derived = frame_metrics(out["marker_tracked"], out["marker_goal"], out["dq"])
        controlled = np.zeros((self.T, self.M), np.int32)
        for t, tr in enumerate(self.trials):
            for k, lev in enumerate(tr.tasks.levels, 1):
                for m in lev:
                    controlled[t, m0.marker_names.index(m)] = k
        q_true = trials_q_true(self.data, self.trials, m0, F)
        status = [STATUS_NAMES.get(int(s), "unknown") for s in status_code]
        status = [STATUS_RECOVERED if st == "ok" and self.reseats[t] else st for t, st in enumerate(status)]
        steps = self.settle_steps + (F - 1) * self.spf + 1
        info = dict(cutoff_hz=[fc for fc, _ in self.cutoffs], lever=self.lever.tolist(), wall_time=wall, dt=self.dt, steps_per_frame=self.spf, settle_steps=self.settle_steps, steps=steps,
                    device=self.device, dtype=np.dtype(self.dtype).name, trials=self.T,
                    kernel_code=self.plan.kernel_code, fast_math=self.plan.fast_math, split=self.plan.split,
                    trial_pad=int(self.sim.trial_pad), threads=self.threads,
                    seconds_per_trial_step=wall / (steps * self.T), realtime_factor=(F - 1) / self.data[0].rate / wall)
        return Result(time=np.arange(F) / self.data[0].rate, status=status, controlled=controlled,
                      dof_names=list(m0.dof_names), marker_names=list(m0.marker_names), trials=self.trials,
                      q_true=q_true, info=info, q_names=list(m0.q_names), coord_names=list(m0.coord_names),
                      opensim_names=list(self.opensim_names), frame_flag=self.frame_flag.copy(),
                      reseats=self.reseats.copy(), rate=np.full(self.T, float(self.data[0].rate)),
                      frames=np.array([self.data[tr.data].nframes for tr in self.trials]),
                      angles_true=None if q_true is None else m0.coordinates(q_true), **out, **derived)

    def run_until(self, stop: int) -> None:
        """Advance every running trial to control step ``stop`` (``advance``), re-seating those that
        diverge on the way (``sim.recovery``) and running them on to ``stop`` too."""
        self.state.stop.fill_(int(stop))
        F = self.nframes
        last = self.settle_steps + (F - 1) * self.spf
        while True:
            step, status = self.state.step.numpy(), self.state.status.numpy()
            runnable = (status == STATUS_OK) & (step < min(stop, last + 1))
            if runnable.any():
                self.advance(int(min(stop, last + 1) - step[runnable].min()))
                step, status = self.state.step.numpy(), self.state.status.numpy()
            diverged = np.flatnonzero((status == STATUS_DIVERGED) & ~self._frozen)
            if len(diverged) == 0:
                return
            self._reseat(diverged, step[diverged])

    def _reseat(self, trials: np.ndarray, step: np.ndarray) -> None:
        """Put the diverged ``trials`` (frozen at control ``step``) back on the markers of their next
        capture frame, or freeze them for good; flag the frames and log each event."""
        F, spf, settle, m0 = self.nframes, self.spf, self.settle_steps, self.models[0]
        trip = self.state.trip.numpy()
        rate = self.data[0].rate
        f_div = np.maximum((step - settle) // spf, 0)
        f_new = np.where(step < settle, 0, f_div + 1)
        q_all, qd_all = self.state.q.numpy(), self.state.qd.numpy()
        data_id = np.array([self.trials[t].data for t in trials])
        can = (f_new < F) & (self.reseats[trials] < self.sim.max_reseats)
        ok = np.zeros(len(trials), bool)
        q_new = qd_new = None
        idx = np.flatnonzero(can)
        fit_row = {int(k): j for j, k in enumerate(idx)}  # position in trials -> row of the fit
        if len(idx):
            fr = np.minimum(f_new[idx], F - 2)
            dd = data_id[idx]
            s = (f_new[idx] - fr) / rate  # the last frame: the end of the last piece
            c = self.goal_coef[dd, fr]  # (K, M, 4, 3)
            targets = c[:, :, 0] + s[:, None, None] * (c[:, :, 1] + s[:, None, None] * (c[:, :, 2] + s[:, None, None] * c[:, :, 3]))
            vel = c[:, :, 1] + s[:, None, None] * (2 * c[:, :, 2] + 3 * s[:, None, None] * c[:, :, 3])
            weights = self.goal_valid[dd, f_new[idx]].astype(float)
            model_id = np.array([self.trials[t].model for t in trials[idx]])
            q_new, qd_new, good = reseat(self.models, model_id, q_all[trials[idx]].astype(np.float64), targets, vel, weights)
            ok[idx] = good
        window = max(1, int(np.ceil(RESEAT_SETTLE * rate)))
        for k, t in enumerate(trials):
            i = int(trip[t])
            if 0 <= i < m0.n:
                units = "m/s" if m0.dof_type[i] == SLIDE else "rad/s"
                what = f"{m0.dof_names[i]} beyond its bound {self.qd_bound[self.trials[t].data, i]:.3g} {units}"
            else:
                what = "a non-finite value"
            when = "during the settle phase" if step[k] < settle else f"at {f_div[k] / rate:.3f} s"
            if ok[k]:
                j = fit_row[k]
                q_all[t], qd_all[t] = q_new[j], qd_new[j]
                self.frame_flag[t, f_div[k]:f_new[k]] = FLAG_LOST
                self.frame_flag[t, f_new[k]:f_new[k] + window] = FLAG_RESEATED
                self.reseats[t] += 1
                log.warning("trial %d%s: diverged %s (%s); re-seated on the markers at %.3f s", t, _params(self.trials[t]),
                            when, what, f_new[k] / rate)
            else:
                self._frozen[t] = True
                self.frame_flag[t, f_div[k]:] = FLAG_LOST
                why = ("re-seats used up" if self.reseats[t] >= self.sim.max_reseats else
                       "no frame left" if f_new[k] >= F else "the markers could not be fitted")
                log.warning("trial %d%s: diverged %s (%s); frozen for the rest of the recording (%s)", t,
                            _params(self.trials[t]), when, what, why)
        if ok.any():
            good = trials[ok]
            step_all, status_all, trip_all = self.state.step.numpy(), self.state.status.numpy(), trip.copy()
            step_all[good] = settle + f_new[ok] * spf
            status_all[good] = STATUS_OK
            trip_all[good] = -1
            self.state.q.assign(q_all)
            self.state.qd.assign(qd_all)
            self.state.step.assign(step_all)
            self.state.status.assign(status_all)
            self.state.trip.assign(trip_all)

    def advance(self, nsteps: int) -> None:
        """``nsteps`` control steps the way :meth:`run` takes them (recording included): one fused
        launch, or the split kernels of each step, on a GPU replayed from a CUDA graph of one capture frame."""
        if not self.plan.split:  # the fused kernel: one launch
            self.step(nsteps)
            return
        reps, rest = divmod(int(nsteps), self.spf)  # split kernels run on a GPU only (the launch plan)
        if reps:
            if self._frame_graph is None:
                with wp.ScopedCapture(device=self.device) as cap:
                    self.step(self.spf)
                self._frame_graph = cap.graph
            for _ in range(reps):
                wp.capture_launch(self._frame_graph)
        if rest:
            self.step(rest)

    def step(self, nsteps: int, block_dim: int | None = None, split: bool | None = None) -> None:
        """Advance every trial by ``nsteps`` control steps, recording as :meth:`run` does, without a
        graph (:meth:`advance` is what :meth:`run` calls). ``split`` runs each control step as the
        split kernels (``SPLIT_KERNELS``), or (False) all ``nsteps`` in one fused launch; None: as the plan runs.
        ``block_dim``: threads per block on a GPU (None: the plan's, sized to the batch)."""
        split = self.plan.split if split is None else bool(split)
        block_dim = self.plan.block_dim if block_dim is None else int(block_dim)
        args = [self.mdl, self.state, self.work, self.cwork, self.tasks, self.goals, self.rec, self.prm]
        if not split:
            self.trial_threads.launch(self.ns.step_kernel, args + [int(nsteps)], self.device, block_dim)
            return
        plan = self.plan if block_dim == self.plan.block_dim else dataclasses.replace(self.plan, block_dim=block_dim)
        launches = plan.launches(split=True)
        for _ in range(int(nsteps)):
            for kern, bd in launches:
                plan.launch(kern, bd, self.T, args)

    def evaluate_controller(self, q, qd, time: float, posture: bool = True):
        """One controller evaluation at state q (T, nq), qd (T, n) and data time [s], without stepping.
        Returns (qdd (T, n), torque (T, n)) as float64 numpy arrays."""
        self.state.q.assign(np.asarray(q, self.dtype))
        self.state.qd.assign(np.asarray(qd, self.dtype))
        qdd = alloc((self.T, self.n), self.scalar, self.device, pad=self.sim.trial_pad)
        torque = alloc((self.T, self.n), self.scalar, self.device, pad=self.sim.trial_pad)
        wp.launch(self.ns.controller_kernel, dim=self.T,
                  inputs=[self.mdl, self.state, self.work, self.cwork, self.tasks, self.goals, self.rec,
                          self.scalar(time), int(posture), qdd, torque], device=self.device)
        return qdd.numpy().astype(np.float64), torque.numpy().astype(np.float64)


def _params(trial: Trial) -> str:
    return f" {trial.params}" if trial.params else ""


def reconstruct(model: Model, data: MarkerData, tasks: TaskSpec | None = None, **kw) -> Result:
    """Reconstruct one trial (convenience wrapper of :class:`Reconstruction`)."""
    progress = kw.pop("progress", False)
    rec = Reconstruction(model, data, [Trial(tasks or TaskSpec())], **kw)
    return rec.run(progress=progress)
