"""Desired marker trajectories: gap handling, optional low-pass filtering, cubic splines.

Capture samples (60-200 Hz) become piecewise cubics between frames, so the control loop can
evaluate consistent x_d, xdot_d, xddot_d at any control time (scipy does the fitting).
"""

from __future__ import annotations

import warnings

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.signal import butter, filtfilt

from .markerdata import MarkerData

__all__ = ["spline_goals"]


def _runs(mask: np.ndarray):
    """(start, stop) of runs of True in a 1-D bool array."""
    d = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1)))


def spline_goals(data: MarkerData, labels: list[str], cutoff_hz: float | None = None, max_gap: float = 0.1,
                 order: int = 4):
    """Cubic-spline goals for the model markers ``labels``.

    Args:
        data: the marker data (positions in metres, NaN = missing).
        labels: model marker labels; those the data lacks get no valid sample.
        cutoff_hz: low-pass cut-off of a zero-lag Butterworth filter [Hz] (None: no filtering).
        max_gap: gaps up to this long [s] are filled by the spline and count as present; longer
            gaps stay missing (their task rows drop out of the hierarchy for those frames).
        order: Butterworth order (applied forwards and backwards).

    Returns:
        coef: (F - 1, M, 4, 3) coefficients c0..c3 (ascending powers of the time since the frame [s]).
        valid: (F, M) bool.
    """
    F = data.nframes
    t = data.time
    M = len(labels)
    coef = np.zeros((F - 1, M, 4, 3))
    valid = np.zeros((F, M), dtype=bool)
    lookup = {m: i for i, m in enumerate(data.labels)}
    gap_frames = int(round(max_gap * data.rate))
    if cutoff_hz is not None:
        if cutoff_hz <= 0 or cutoff_hz >= data.rate / 2:
            raise ValueError(f"cutoff_hz={cutoff_hz} must lie in (0, {data.rate / 2}) Hz (below Nyquist of the {data.rate} Hz data)")
        b, a = butter(order, cutoff_hz / (data.rate / 2))
    for j, label in enumerate(labels):
        if label not in lookup:
            continue
        x = data.xyz[:, lookup[label]]
        ok = np.all(np.isfinite(x), axis=1)
        if ok.sum() < 4:
            if ok.any():
                warnings.warn(f"marker {label!r} has only {int(ok.sum())} samples: dropped", stacklevel=2)
            continue
        good = CubicSpline(t[ok], x[ok], axis=0)
        filled = x.copy()
        filled[~ok] = good(t[~ok])
        first, last = np.flatnonzero(ok)[[0, -1]]
        filled[:first] = x[first]
        filled[last + 1:] = x[last]
        v = ok.copy()
        for s, e in _runs(~ok):
            if s > 0 and e < F and e - s <= gap_frames:
                v[s:e] = True
        if cutoff_hz is not None and F > 3 * (order + 1):
            filled = filtfilt(b, a, filled, axis=0, method="gust")
        sp = CubicSpline(t, filled, axis=0, bc_type="natural")
        c = sp.c  # (4, F - 1, 3), highest power first
        coef[:, j] = np.transpose(c[::-1], (1, 0, 2))
        valid[:, j] = v
    return coef, valid
