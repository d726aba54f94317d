"""What a job reports: per-trial summary metrics of a Result (or of a results file, trial by
trial), strict JSON, and ``summary.json``, written last (its presence marks the job complete)."""

from __future__ import annotations

import json
import os
import warnings

import numpy as np

from .sweep import hierarchy_label

__all__ = ["METRICS_START", "SUMMARY_UNITS", "summarize", "summarize_file", "strict_json", "best_trial", "write_summary"]


def _marker_metrics(e: np.ndarray, lev: np.ndarray, names) -> dict:
    """Summary metrics [mm] of one trial from its marker errors ``e`` (frames after 0.5 s, M) [m]
    and each marker's level ``lev`` (M,), 0 = not controlled."""
    d = {}
    with np.errstate(invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        rms = np.sqrt(np.nanmean(e * e, axis=0))
        for k in range(1, int(lev.max()) + 1):
            d[f"rms_level{k}_mm"] = float(1e3 * np.sqrt(np.nanmean(rms[lev == k] ** 2)))
        d["rms_controlled_mm"] = float(1e3 * np.sqrt(np.nanmean(rms[lev > 0] ** 2)))
        d["rms_all_mm"] = float(1e3 * np.sqrt(np.nanmean(rms ** 2)))
        d["rms_marker_mm"] = {names[i]: float(1e3 * rms[i]) for i in np.flatnonzero(lev > 0)}
        ctrl = e[:, lev > 0]
        d["max_error_mm"] = float(1e3 * np.nanmax(ctrl)) if ctrl.size else float("nan")
    return d


def _frames(d: dict, flags: np.ndarray, reseats: int) -> dict:
    """The trial's recovery record: re-seats, and the share of frames its metrics cover."""
    d["reseats"] = int(reseats)
    d["frames_flagged"] = int((flags != 0).sum())
    d["frames_tracked_fraction"] = float((flags == 0).mean()) if flags.size else 1.0
    return d


METRICS_START = 0.5
"""[s] the summary metrics cover the frames after this time (the settle phase and the first
transients are left out)."""


def _joint_rms(e: np.ndarray, names) -> dict:
    """Per-coordinate RMS [rad | m] of the joint errors ``e`` (frames, coordinates)."""
    with np.errstate(invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return dict(zip(names, np.sqrt(np.nanmean(e * e, axis=0)).round(6).tolist()))


SUMMARY_UNITS = {
    "rms_level*_mm, rms_controlled_mm, rms_all_mm, rms_marker_mm, max_error_mm": "mm",
    "joint_rms": "rad for angles, m for the root's translation (pelvis_tx, pelvis_ty, pelvis_tz)",
    "frames_tracked_fraction": "1", "reseats, frames_flagged": "count",
    "info.wall_time, info.compile_time": "s", "info.dt": "s", "info.seconds_per_trial_step": "s",
    "subject.stature_m": "m", "subject.static_rms_mm": "mm", "subject.segment_scale": "1 (length factors)",
    "subject.functional_centres": "mm (standard error of each joint centre from data.functional)",
    "subject.feet_levelled_deg": "deg (how far each static ankle was turned to level its foot: data.feet_flat)",
    "stages_s": "s of the job's wall time: setup (data, subject fit, goal splines, start postures), compile (kernels "
                "built or loaded), simulation, write (results.h5), figures",
}
"""Units of summary.json's fields (written into it)."""


def _window_note(d: dict, sel: np.ndarray, duration: float) -> dict:
    if not sel.any():
        d["note"] = (f"trial of {duration:.3g} s has no tracked frame after {METRICS_START} s, where the metrics start: "
                     "they are empty (null)")
    return d


def summarize(result) -> dict:
    """Per-trial summary metrics after 0.5 s over the tracked frames (``Result.tracked``; frames
    flagged re-seated or diverged are excluded and counted): RMS error [mm] of the controlled
    markers per level, of each controlled marker, of all markers; joint RMS error against truth
    [rad | m] where known."""
    out = []
    tracked = result.tracked()
    for t in range(len(result.trials)):
        own, tt = result.trial_frames(t), result.trial_time(t)  # its recording's frames (the rest is padding)
        sel = (tt >= METRICS_START) & tracked[t] & (np.arange(len(tt)) < own)
        d = {"trial": t, "status": result.status[t], "hierarchy": hierarchy_label(result.trials[t].tasks.levels)}
        _window_note(d, sel, float(tt[own - 1]) if own else 0.0)
        flags = np.zeros(len(tt), np.uint8) if result.frame_flag is None else result.frame_flag[t]
        _frames(d, flags[:own], 0 if result.reseats is None else result.reseats[t])
        d.update(_marker_metrics(result.marker_error[t, sel], result.controlled[t], result.marker_names))
        if result.angles_true is not None:
            d["joint_rms"] = _joint_rms(result.angles[t, sel] - result.angles_true[t, sel], result.coord_names)
        d["params"] = result.trials[t].params
        out.append(d)
    return {"trials": out, "info": result.info}


def strict_json(obj):
    """``obj`` with every NaN or infinite float as None (JSON ``null``: strict parsers reject NaN),
    numpy scalars and arrays as Python values."""
    if isinstance(obj, dict):
        return {str(k): strict_json(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [strict_json(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return strict_json(obj.tolist())
    if isinstance(obj, (np.floating, float)):
        return float(obj) if np.isfinite(obj) else None
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj

def summarize_file(path: str, meta) -> dict:
    """Per-trial summary metrics computed from a results file, trial by trial (bounded memory)."""
    import h5py

    rows = []
    with h5py.File(path, "r") as f:
        times = f["time"][()]
        late = times >= METRICS_START
        lev_all = f["controlled_level"][()]
        names = [m.decode() if isinstance(m, bytes) else m for m in f["marker"][()]]
        for t in range(lev_all.shape[0]):
            own = meta.trial_frames(t)  # its recording's frames (the rest is padding)
            flags = f["frame_flag"][t]
            sel = late & (flags == 0) & (np.arange(len(times)) < own)
            d = {"trial": t, "status": meta.status[t], "hierarchy": hierarchy_label(meta.trials[t].tasks.levels)}
            _window_note(d, sel, float(times[own - 1]) if own else 0.0)
            _frames(d, flags[:own], f["reseats"][t] if "reseats" in f else 0)
            d.update(_marker_metrics(f["marker_error"][t][sel], lev_all[t], names))
            if "angles_true" in f:  # as summarize() does in memory
                coords = [c.decode() if isinstance(c, bytes) else c for c in f["coordinate"][()]]
                d["joint_rms"] = _joint_rms(f["angles"][t][sel] - f["angles_true"][t][sel], coords)
            d["params"] = meta.trials[t].params
            rows.append(d)
    return {"trials": rows, "info": meta.info}

def best_trial(rows: list) -> dict | None:
    """The ok trial of ``rows`` with the lowest controlled-marker RMS."""
    return min((r for r in rows if r["status"] == "ok" and np.isfinite(r["rms_controlled_mm"])),
               key=lambda r: r["rms_controlled_mm"], default=None)

def write_summary(path: str, summary: dict) -> None:
    """``summary.json``, written under a temporary name and renamed (gather counts a job whose
    summary exists: it is the last file the job writes)."""
    tmp = path + ".partial"
    try:
        with open(tmp, "w") as f:
            json.dump(strict_json(summary), f, indent=1, allow_nan=False)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)
