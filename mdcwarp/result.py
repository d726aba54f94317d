"""What a reconstruction (or the IK baseline) returns: the recorded frames, trial axis first,
and the metrics derived from them (computed here only, for results held in memory and for
frames streamed to a file alike). Host data only (numpy)."""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field, fields

import numpy as np

__all__ = ["Result", "frame_metrics", "trials_q_true", "merge_results"]


def frame_metrics(marker_tracked: np.ndarray, marker_goal: np.ndarray, dq: np.ndarray) -> dict:
    """Per-frame metrics of recorded frames: ``marker_error`` (..., M) [m], the distance tracked
    to goal (NaN where the goal is missing), and ``dq_max``, ``dq_min`` (...) [rad | m], the
    largest and smallest joint-error estimate over the DoFs (NaN where every DoF is NaN)."""
    with np.errstate(invalid="ignore"):
        err = np.linalg.norm(marker_tracked - marker_goal, axis=-1)
        none = np.all(np.isnan(dq), -1)
        dq_max = np.where(none, np.nan, np.nanmax(np.where(np.isnan(dq), -np.inf, dq), -1))
        dq_min = np.where(none, np.nan, np.nanmin(np.where(np.isnan(dq), np.inf, dq), -1))
    return {"marker_error": err, "dq_max": dq_max, "dq_min": dq_min}


def trials_q_true(data: Sequence, trials: Sequence, model, F: int) -> np.ndarray | None:
    """(T, F, nq) ground-truth position state of each trial's data item (NaN where the item has
    none or other coordinate names), or None when no item carries any. ``trials[t].data`` indexes
    ``data`` (MarkerData items); ``model`` is the reconstruction's Model."""
    if not any(d.q_true is not None for d in data):
        return None
    q_true = np.full((len(trials), F, model.nq), np.nan)
    for t, tr in enumerate(trials):
        d = data[tr.data]
        if d.q_true is not None and d.q_names == model.q_names:
            q_true[t, : d.nframes] = d.q_true
    return q_true


@dataclass
class Result:
    """Recorded reconstruction, trial axis first (T trials, F frames, nq position coordinates, n
    DoFs, nc anatomical coordinates, M markers, L levels).

    q: (T, F, nq) [m | 1] position state (``q_names``; ball joints as quaternions w, x, y, z);
    angles: (T, F, nc) [rad | m] anatomical coordinates (``coord_names``) of q; angles_true: the
    same of q_true (or None); opensim_angles: (T, F, k) [rad | m] the angles in OpenSim's gait-model
    conventions (``opensim_names``, ``mdcwarp.model.opensim_coordinates``);
    qd, torque, dq: (T, F, n) [rad/s | m/s, N m | N, rad | m] over the DoFs (``dof_names``); marker_tracked,
    marker_goal: (T, F, M, 3) [m]; marker_error: (T, F, M) [m]; level_error, level_cond: (T, F, L);
    dq_bound, dq_max, dq_min: (T, F); rank: (T, F); status: (T,) strings ('ok', 'recovered': re-seated
    at least once, 'diverged': frozen before its end); q_true: (T, F, nq) or None; controlled: (T, M)
    level of each marker (0 = not controlled, 1 = highest); frame_flag: (T, F) uint8
    (``sim.recovery``: 0 tracked, 1 re-seated or settling after it, 2 diverged); reseats: (T,) int.
    The metrics (``rms_error``, the job's summary) count only frames flagged 0.

    Trials of different recordings keep their own time axis: ``rate`` (T,) [Hz] and ``frames``
    (T,) say each trial's capture rate and how many of the F frames are its own (the rest are
    padding: NaN, flag 0); ``time`` (F,) [s] is the common time when every trial has one rate,
    else the frame number (``trial_time`` gives each trial's seconds). None: one rate, all F
    frames.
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
    q_names: list = field(default_factory=list)
    coord_names: list = field(default_factory=list)
    angles: np.ndarray | None = None
    angles_true: np.ndarray | None = None
    opensim_names: list = field(default_factory=list)
    opensim_angles: np.ndarray | None = None
    frame_flag: np.ndarray | None = None
    reseats: np.ndarray | None = None
    rate: np.ndarray | None = None
    frames: np.ndarray | None = None

    @property
    def one_rate(self) -> bool:
        """Whether every trial has the same capture rate (``time`` is then in seconds)."""
        return self.rate is None or _one_rate(self.rate)

    def trial_time(self, t: int) -> np.ndarray:
        """(F,) [s] the time of trial t's frames (its own rate; past its own frames too)."""
        if self.rate is None or self.one_rate:
            return np.asarray(self.time, float)
        return np.arange(len(self.time)) / float(self.rate[t])

    def trial_frames(self, t: int) -> int:
        """How many of the F frames belong to trial t (the others are padding)."""
        return len(self.time) if self.frames is None else int(self.frames[t])

    def subset(self, index) -> Result:
        """The trials ``index`` (sharing one rate) as a Result of their own: their frames only,
        their time in seconds."""
        idx = [int(i) for i in np.atleast_1d(index)]
        rates = {float(self.rate[i]) for i in idx} if self.rate is not None else set()
        if len(rates) > 1:
            raise ValueError(f"trials {idx} have different capture rates {sorted(rates)} Hz: take a subset of one rate")
        F = max(self.trial_frames(i) for i in idx)
        out = {}
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == "time":
                v = self.trial_time(idx[0])[:F]
            elif f.name == "trials":
                v = [self.trials[i] for i in idx]
            elif f.name == "status":
                v = [self.status[i] for i in idx]
            elif isinstance(v, np.ndarray) and v.ndim >= 1 and v.shape[0] == len(self.status):
                v = v[idx]
                if v.ndim >= 2 and v.shape[1] == len(self.time) and f.name not in ("controlled",):
                    v = v[:, :F]
            out[f.name] = v
        return Result(**out)

    def tracked(self) -> np.ndarray:
        """(T, F) bool: frames the controller tracked (flag 0; all frames where no flags exist)."""
        if self.frame_flag is None:
            return np.ones(self.marker_error.shape[:2], bool)
        return np.asarray(self.frame_flag) == 0

    def rms_error(self, t0: float = 0.5, markers=None) -> np.ndarray:
        """(T, M) RMS marker error [m] over the tracked frames (``tracked``) with time >= t0 (NaN-aware)."""
        late = np.stack([self.trial_time(t) >= t0 for t in range(len(self.status))])
        e = np.where((self.tracked() & late)[:, :, None], self.marker_error, np.nan)
        if markers is not None:
            e = e[..., [self.marker_names.index(m) for m in markers]]
        with np.errstate(invalid="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            return np.sqrt(np.nanmean(e * e, axis=1))


def _one_rate(rate) -> bool:
    return len(set(np.asarray(rate, float).tolist())) <= 1


def merge_results(results: Sequence[Result]) -> Result:
    """One Result with the trials of several (batches of one job that differ in marker set or
    capture rate): trials in order; the marker axis is the union of the marker names in order of
    appearance, the level axis the deepest hierarchy, the frame axis the longest recording,
    everything a trial lacks NaN (its ``controlled`` level 0, its flags 0). The DoF, position and
    angle names must agree (one skeleton)."""
    results = list(results)
    if len(results) == 1:
        return results[0]
    r0 = results[0]
    for r in results[1:]:
        if r.dof_names != r0.dof_names or r.q_names != r0.q_names or r.coord_names != r0.coord_names:
            raise ValueError("results of different skeletons cannot share one file: run one job per skeleton")
    markers = list(dict.fromkeys(m for r in results for m in r.marker_names))
    F = max(len(r.time) for r in results)
    L = max(r.level_error.shape[2] for r in results)
    T = sum(len(r.status) for r in results)
    rate = np.concatenate([np.full(len(r.status), np.nan) if r.rate is None else np.asarray(r.rate, float)
                           for r in results])
    frames = np.concatenate([np.array([r.trial_frames(t) for t in range(len(r.status))]) for r in results])
    out = dict(status=[s for r in results for s in r.status], trials=[tr for r in results for tr in r.trials],
               dof_names=r0.dof_names, q_names=r0.q_names, coord_names=r0.coord_names,
               opensim_names=r0.opensim_names, marker_names=markers, rate=rate, frames=frames)
    one_rate = _one_rate(rate)
    out["time"] = np.asarray(max((r.time for r in results), key=len), float) if one_rate else np.arange(F, dtype=float)

    def stack(name, fill=np.nan, dtype=None):
        parts = [getattr(r, name) for r in results]
        if all(p is None for p in parts):
            return None
        ref = next(p for p in parts if p is not None)
        shape = list(ref.shape)
        shape[0] = T
        if len(shape) >= 2 and name not in ("controlled",):
            shape[1] = F
        marker_axis = {"marker_tracked": 2, "marker_goal": 2, "marker_error": 2, "controlled": 1}.get(name)
        level_axis = 2 if name in ("level_error", "level_cond") else None
        if marker_axis is not None:
            shape[marker_axis] = len(markers)
        if level_axis is not None:
            shape[level_axis] = L
        a = np.full(shape, fill, dtype or ref.dtype)
        t0 = 0
        for r, p in zip(results, parts):
            n = len(r.status)
            if p is not None:
                cols = [markers.index(m) for m in r.marker_names]
                sl = [slice(t0, t0 + n)] + [slice(None)] * (p.ndim - 1)
                if p.ndim >= 2 and name not in ("controlled",):
                    sl[1] = slice(0, p.shape[1])
                if marker_axis is not None:
                    sl[marker_axis] = cols
                if level_axis is not None:
                    sl[level_axis] = slice(0, p.shape[level_axis])
                a[tuple(sl)] = p
            t0 += n
        return a

    for name in ("q", "qd", "torque", "dq", "marker_tracked", "marker_goal", "marker_error", "level_error",
                 "level_cond", "dq_bound", "dq_max", "dq_min", "q_true", "angles", "angles_true", "opensim_angles"):
        out[name] = stack(name)
    out["rank"] = stack("rank", 0)
    out["controlled"] = stack("controlled", 0)
    out["frame_flag"] = stack("frame_flag", 0)
    out["reseats"] = stack("reseats", 0)
    wall = sum(r.info.get("wall_time", 0.0) for r in results)
    info = dict(r0.info, wall_time=wall, compile_time=sum(r.info.get("compile_time", 0.0) for r in results),
                trials=T, batches=len(results))
    trial_steps = sum(r.info.get("steps", 0) * len(r.status) for r in results)
    if trial_steps:
        info["seconds_per_trial_step"] = wall / trial_steps
    for key in ("dt", "steps_per_frame", "settle_steps", "steps", "realtime_factor", "cutoff_hz", "lever"):
        vals = [r.info.get(key) for r in results]
        info[key] = vals[0] if all(v == vals[0] for v in vals) else vals
    out["info"] = info
    return Result(**out)
