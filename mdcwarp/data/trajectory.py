"""Desired marker trajectories: gap handling, optional low-pass filtering, cubic splines.

Capture samples (60-200 Hz) become piecewise cubics between frames, so the control loop can
evaluate consistent x_d, xdot_d, xddot_d at any control time (scipy does the fitting).
"""

from __future__ import annotations

import logging
import warnings
from collections.abc import Sequence

import numpy as np

from .markerdata import MarkerData

__all__ = ["spline_goals", "residual_cutoff", "goal_cutoffs", "noise_estimates", "log_cutoffs", "NOISE_FLOOR"]


def _runs(mask: np.ndarray):
    """(start, stop) of runs of True in a 1-D bool array."""
    d = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1)))


BLOCK = 1024
"""Frames per block of the residual analysis of a long recording (four blocks, evenly spaced)."""

NOISE_FLOOR = 1e-4
"""[m] a noise estimate below this (0.1 mm, under the resolution of optical motion capture) is the
motion's own residual, not noise: such data is interpolated unfiltered (``goal_cutoffs``)."""


def residual_cutoff(data: MarkerData, labels: list[str] | None = None, order: int = 4, step_hz: float = 0.5,
                    lowest_hz: float = 1.0) -> tuple[float | None, float]:
    """Low-pass cut-off from the data's own noise (Winter's residual analysis).

    For cut-offs fc on a grid from ``lowest_hz`` up to a quarter of the capture rate (at most
    30 Hz), the RMS residual R(fc) between the samples and the same samples filtered (the zero-lag
    Butterworth of ``spline_goals``) is taken over every present coordinate of the markers
    ``labels`` (default all). Above the motion's band, R falls only linearly with fc: a line fitted
    to the upper half of the grid, extrapolated to fc = 0, estimates the noise's RMS; the cut-off
    is the lowest fc whose residual is no larger than that estimate (the noise is removed, little
    of the motion). Where the residual at the top of the grid is under half what white noise of
    that size would leave there, the data is taken as noise-free: the estimate is then that
    residual (near 0), and no cut-off is returned.

    Returns (cut-off [Hz] or None, noise RMS estimate [m] per coordinate)."""
    cols = [i for i, m in enumerate(data.labels) if labels is None or m in set(labels)]
    x = data.xyz[:, cols].reshape(data.nframes, -1)
    ok = np.all(np.isfinite(x), axis=0)
    top = min(data.rate / 4.0, 30.0)
    if ok.sum() == 0 or data.nframes <= 3 * (order + 1) or top <= lowest_hz + step_hz:
        return None, 0.0
    x = x[:, ok]
    F = x.shape[0]
    # long recordings: evenly spaced blocks of BLOCK frames stand for the whole (the noise and the
    # motion's band are sampled across it, the cost stays that of a short trial)
    blocks = [x] if F <= 4 * BLOCK else [x[s:s + BLOCK] for s in np.linspace(0, F - BLOCK, 4).astype(int)]
    grid = np.arange(lowest_hz, top + 1e-9, step_hz)
    res = np.empty(len(grid))
    from scipy.signal import butter, filtfilt  # noqa: PLC0415 (scipy is slow to import; a job that stops at a bad setting never needs it)

    for i, fc in enumerate(grid):
        b, a = butter(order, fc / (data.rate / 2))
        sq = [np.sum((blk - filtfilt(b, a, blk, axis=0, method="gust")) ** 2) for blk in blocks]
        res[i] = np.sqrt(sum(sq) / sum(blk.size for blk in blocks))
    upper = grid >= grid[len(grid) // 2]
    _, noise = np.polyfit(grid[upper], res[upper], 1)
    # white noise leaves about sqrt(1 - fc / Nyquist) of itself above fc: far less than that at
    # the top of the grid means there is no noise to speak of (the intercept then extrapolates
    # the motion's own residual), and what is left is the estimate
    left = float(res[-1]) / np.sqrt(1.0 - grid[-1] / (data.rate / 2))
    if left < 0.5 * noise:
        return None, max(left, 0.0)
    noise = max(float(noise), 0.0)
    below = np.flatnonzero(res <= noise)
    return float(grid[below[0]] if len(below) else grid[-1]), noise


def goal_cutoffs(data: Sequence[MarkerData], marker_names: list, cutoff_hz) -> list[tuple[float | None, float | None]]:
    """(cut-off [Hz] or None, noise estimate [m] or None) of each data item: ``cutoff_hz`` None
    picks it from the item's own noise (``residual_cutoff``; none below ``NOISE_FLOOR``), 0
    interpolates the samples unfiltered, a value is used as given."""
    out = []
    for d in data:
        if cutoff_hz is None:
            fc, noise = residual_cutoff(d, marker_names)
            out.append((fc if fc is not None and noise >= NOISE_FLOOR else None, noise))
        else:
            out.append((float(cutoff_hz) if cutoff_hz > 0 else None, None))
    return out


def noise_estimates(data: Sequence[MarkerData], marker_names: list, cutoffs) -> list[float | None]:
    """Noise RMS estimate [m] of each data item, None where the residual analysis finds no noise
    (see ``residual_cutoff``, ``NOISE_FLOOR``): the one ``goal_cutoffs`` made, or (a cut-off
    given) an analysis of its own."""
    out = []
    for d, (fc, noise) in zip(data, cutoffs):
        if noise is None:  # a cut-off was given: the analysis goal_cutoffs makes without one
            fc, noise = goal_cutoffs([d], marker_names, None)[0]
        out.append(noise if fc is not None else None)
    return out


def log_cutoffs(cutoffs) -> None:
    """One INFO line per data item whose cut-off came from its noise (``goal_cutoffs``)."""
    log = logging.getLogger("mdcwarp")
    for i, (fc, noise) in enumerate(cutoffs):
        if noise is None:
            continue
        if fc is None:
            log.info("goals of data item %d: no noise found (residual analysis: %.3f mm RMS): samples interpolated "
                     "unfiltered", i, 1e3 * noise)
        else:
            log.info("goals of data item %d: low-pass cut-off %.1f Hz from its noise (residual analysis: noise estimate "
                     "%.2f mm RMS)", i, fc, 1e3 * noise)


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
    from scipy.interpolate import CubicSpline  # noqa: PLC0415 (as above)
    from scipy.signal import butter, filtfilt  # noqa: PLC0415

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
