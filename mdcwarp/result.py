"""What a reconstruction (or the IK baseline) returns: the recorded frames, trial axis first,
and the metrics derived from them (computed here only, for results held in memory and for
frames streamed to a file alike). Host data only (numpy)."""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

__all__ = ["Result", "frame_metrics", "trials_q_true"]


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

    def tracked(self) -> np.ndarray:
        """(T, F) bool: frames the controller tracked (flag 0; all frames where no flags exist)."""
        if self.frame_flag is None:
            return np.ones(self.marker_error.shape[:2], bool)
        return np.asarray(self.frame_flag) == 0

    def rms_error(self, t0: float = 0.5, markers=None) -> np.ndarray:
        """(T, M) RMS marker error [m] over the tracked frames (``tracked``) with time >= t0 (NaN-aware)."""
        sel = self.time >= t0
        e = np.where(self.tracked()[:, :, None], self.marker_error, np.nan)[:, sel]
        if markers is not None:
            e = e[..., [self.marker_names.index(m) for m in markers]]
        with np.errstate(invalid="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            return np.sqrt(np.nanmean(e * e, axis=1))
