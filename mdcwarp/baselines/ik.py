"""Per-frame inverse kinematics in the same harness as direct marker control (``solver=ik``).

Same models, data, trials and :class:`~mdcwarp.sim.reconstruct.Result` schema; every marker of a
trial's hierarchy is a weighted least-squares target (priorities play no role in IK). The first
frame gets ``cold_iters`` iterations from a rigid start, later frames ``iters`` warm-started ones.
"""

from __future__ import annotations

import logging
import time as _time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import warp as wp

from .._warp import TrialThreads, init, load_module, np_dtype, resolve_device, scalar_type
from ..data.markerdata import MarkerData, warn_unseen
from ..data.trajectory import goal_cutoffs, log_cutoffs, spline_goals
from ..dynamics import kernels as DK
from ..dynamics.batch import Dynamics, alloc, alloc_work, check_same_topology, upload_models
from ..fit.initial import least_squares_posture, rigid_yaw_start
from ..model.human import Model
from ..model.opensim_coordinates import opensim_angles
from ..result import Result, frame_metrics, trials_q_true
from ..sim.settings import Trial
from . import ik_kernels as IK

__all__ = ["IKSettings", "InverseKinematics"]

log = logging.getLogger("mdcwarp")


@dataclass
class IKSettings:
    """iters: Gauss-Newton iterations per frame (warm start); cold_iters: for the first frame;
    damping: Levenberg-Marquardt diagonal damping (relative); prior: pull toward the previous
    frame's posture; cutoff_hz: low-pass cut-off of the targets [Hz] (None: from the data's noise, 0: none; as
    ``SimSettings.cutoff_hz``); chunk: frames per launch; threads: CPU threads over the trial axis (as
    ``SimSettings.threads``; None: every available core)."""

    iters: int = 10
    cold_iters: int = 60
    damping: float = 1e-3
    prior: float = 1e-4
    cutoff_hz: float | None = None
    chunk: int = 256
    threads: int | None = None


class InverseKinematics:
    def __init__(self, models: Model | Sequence[Model], data: MarkerData | Sequence[MarkerData],
                 trials: Sequence[Trial], settings: IKSettings | None = None, device: str = "auto",
                 dtype: str = "float32"):
        init()
        self.models = [models] if isinstance(models, Model) else list(models)
        self.data = [data] if isinstance(data, MarkerData) else list(data)
        self.trials = list(trials)
        self.s = settings or IKSettings()
        self.device = resolve_device(device, trials=len(self.trials), cores=self.s.threads)
        self.scalar = scalar_type(dtype)
        self.dtype = np_dtype(self.scalar)
        check_same_topology(self.models)
        m0 = self.models[0]
        for i, tr in enumerate(self.trials):
            try:
                tr.tasks.validate([m for m in self.data[tr.data].labels if m in m0.marker_names])
            except ValueError as e:
                raise ValueError(f"trial {i}: {e}") from None
        if len({d.rate for d in self.data}) != 1:
            raise ValueError("all data items of a batch need one capture rate")
        for k, d in enumerate(self.data):
            warn_unseen(d, sorted({m for tr in self.trials if tr.data == k for lev in tr.tasks.levels for m in lev}))
        self.ns = IK.get(self.scalar)
        self.dns = DK.get(self.scalar)
        T, n, M = len(self.trials), m0.n, m0.nmarkers
        self.T, self.n, self.M = T, n, M
        self.F = max(d.nframes for d in self.data)
        dev = self.device
        tg = np.zeros((len(self.data), self.F, M, 3))
        va = np.zeros((len(self.data), self.F, M), np.uint8)
        self.cutoffs = goal_cutoffs(self.data, m0.marker_names, self.s.cutoff_hz)
        log_cutoffs(self.cutoffs)
        for i, d in enumerate(self.data):
            coef, valid = spline_goals(d, m0.marker_names, self.cutoffs[i][0], max_gap=0.1)
            tg[i, : d.nframes - 1] = coef[:, :, 0]
            h = 1.0 / d.rate
            tg[i, d.nframes - 1] = sum(coef[-1, :, k] * h ** k for k in range(4))
            va[i, : d.nframes] = valid
        self.targets_np, self.valid_np = tg, va.astype(bool)
        self.targets = wp.array(tg.astype(self.dtype), dtype=self.dns.vec3, device=dev)
        self.valid = wp.array(va, dtype=wp.uint8, device=dev)
        wts = np.zeros((T, M))
        for t, tr in enumerate(self.trials):
            wts[t, [m0.marker_names.index(m) for lev in tr.tasks.levels for m in lev]] = 1.0
        self.weights_np = wts
        self.weights = wp.array(wts.astype(self.dtype), dtype=self.scalar, device=dev)
        self.mdl = upload_models(self.dns, self.models, dev)
        self.work = alloc_work(self.dns, T, n, dev)
        ikw = self.ns.IKWork()
        ikw.H = alloc((T, n, n), self.scalar, dev)
        ikw.Lc = alloc((T, n, n), self.scalar, dev)
        for name in ("g", "qd0"):
            setattr(ikw, name, alloc((T, n), self.scalar, dev))
        ikw.qprev = alloc((T, m0.nq), self.scalar, dev)
        self.ikw = ikw
        self.trial_threads = TrialThreads(T, self.s.threads, dev)
        self.model_id = wp.array(np.array([tr.model for tr in self.trials], np.int32), dtype=wp.int32, device=dev)
        self.data_id = wp.array(np.array([tr.data for tr in self.trials], np.int32), dtype=wp.int32, device=dev)

    def _start(self) -> np.ndarray:
        dyn = Dynamics(self.models, trials=self.T, model_id=[tr.model for tr in self.trials], dtype="float64",
                       device=self.device)
        tgt = self.targets_np[[tr.data for tr in self.trials], 0]
        w = self.weights_np * self.valid_np[[tr.data for tr in self.trials], 0]
        # the same start as direct marker control: bounded least squares on the first frame
        q, _ = least_squares_posture(dyn, tgt, w, rigid_yaw_start(dyn, tgt, w))
        return q

    def run(self, progress: bool = True) -> Result:
        T, M, F = self.T, self.M, self.F
        dev = self.device
        nq = self.models[0].nq
        q = alloc((T, nq), self.scalar, dev)
        q.assign(self._start().astype(self.dtype))
        C = min(self.s.chunk, F)
        q_out = alloc((T, C, nq), self.scalar, dev)
        x_out = alloc((T, C, M), self.dns.vec3, dev)
        Q = np.full((T, F, nq), np.nan, self.dtype)
        X = np.full((T, F, M, 3), np.nan, self.dtype)
        load_module(self.ns.ik_kernel.module, dev)
        s = self.scalar
        t0 = _time.perf_counter()
        for f0 in range(0, F, C):
            f1 = min(F, f0 + C)
            if f0 == 0:  # cold start on the first frame
                self.trial_threads.launch(self.ns.ik_kernel, [
                    self.mdl, self.model_id, self.data_id, self.targets, self.valid, self.weights, q, self.work,
                    self.ikw, 0, 1, int(self.s.cold_iters), s(self.s.damping), s(0.0), q_out, x_out], dev)
            self.trial_threads.launch(self.ns.ik_kernel, [
                self.mdl, self.model_id, self.data_id, self.targets, self.valid, self.weights, q, self.work, self.ikw,
                f0, f1, int(self.s.iters), s(self.s.damping), s(self.s.prior), q_out, x_out], dev)
            Q[:, f0:f1] = q_out.numpy()[:, : f1 - f0]
            X[:, f0:f1] = x_out.numpy()[:, : f1 - f0]
            if progress:
                el = _time.perf_counter() - t0
                log.info("IK frames %d/%d of %d trial(s): %.0f frames/s, ETA %.1f s", f1, F, T, f1 / el,
                         (F - f1) * el / f1)
        wall = _time.perf_counter() - t0
        return self._result(Q, X, wall)

    def _result(self, Q, X, wall) -> Result:
        m0 = self.models[0]
        T, F = self.T, self.F
        rate = self.data[0].rate
        goal = np.where(self.valid_np[[tr.data for tr in self.trials]][..., None],
                        self.targets_np[[tr.data for tr in self.trials]], np.nan).astype(self.dtype)
        dq = np.full((T, F, m0.n), np.nan, self.dtype)
        derived = frame_metrics(X, goal, dq)
        err = derived["marker_error"]
        qd = np.zeros((T, F, m0.n), self.dtype)  # central differences on the manifold, one-sided at the ends
        if F > 1:
            Qd = Q.astype(np.float64)
            qd[:, 1:-1] = m0.difference(Qd[:, 2:], Qd[:, :-2]) * (0.5 * rate)
            qd[:, 0] = m0.difference(Qd[:, 1], Qd[:, 0]) * rate
            qd[:, -1] = m0.difference(Qd[:, -1], Qd[:, -2]) * rate
        with np.errstate(invalid="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            used = self.weights_np[:, None, :] > 0
            lev = np.sqrt(np.nanmean(np.where(used, err, np.nan) ** 2, axis=2))[..., None]
        controlled = (self.weights_np > 0).astype(np.int32)
        q_true = trials_q_true(self.data, self.trials, m0, F)
        status = ["ok" if np.all(np.isfinite(Q[t])) else "diverged" for t in range(T)]
        info = dict(wall_time=wall, solver="ik", iters=self.s.iters, device=self.device,
                    dtype=np.dtype(self.dtype).name, trials=T, frames_per_second=F * T / wall,
                    seconds_per_trial_step=wall / (F * T), realtime_factor=(F - 1) / rate / wall, compile_time=0.0)
        os_names, os_angles = opensim_angles(m0, Q.astype(np.float64))
        return Result(time=np.arange(F) / rate, q=Q, qd=qd, torque=np.full_like(dq, np.nan), dq=dq,
                      marker_tracked=X, marker_goal=goal, level_error=lev, level_cond=np.full_like(lev, np.nan),
                      dq_bound=np.full((T, F), np.nan, self.dtype), **derived,
                      rank=np.zeros((T, F), np.int32), status=status, controlled=controlled,
                      dof_names=list(m0.dof_names), marker_names=list(m0.marker_names), trials=self.trials,
                      q_true=q_true, info=info, q_names=list(m0.q_names), coord_names=list(m0.coord_names),
                      angles=m0.coordinates(Q.astype(np.float64)).astype(self.dtype),
                      opensim_names=os_names, opensim_angles=os_angles.astype(self.dtype),
                      angles_true=None if q_true is None else m0.coordinates(q_true), rate=np.full(T, float(rate)),
                      frames=np.array([self.data[tr.data].nframes for tr in self.trials]))
