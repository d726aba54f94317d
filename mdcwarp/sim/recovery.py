"""Divergence as the last resort: the joint speed bounds of the divergence test, and re-seating a
diverged trial on the markers of the current frame (host side; the step kernel freezes a trial
that trips the test, see ``sim.kernels.advance``).

Speed bounds. A joint turning at w moves a marker at distance r from its axis at w r relative to
the segment above the joint, so DoF i is bounded at ``factor`` x v_i / r_i: v_i the 99.9th
percentile over the frames of the speed of the markers it moves (on its segment and below)
relative to the mean of the markers of the nearest segment above it (absolute for the root), at
least ``V_FLOOR``, from the smoothed goals; r_i its largest lever arm on those markers (|column i|
of the marker Jacobian at the start posture, at least ``LEVER_FLOOR``; a slide's is 1). A trial
beyond it is not following the data, it is spinning up: the bound scales with each recording's
own motion, so a slow tai chi and a sprint are judged by their own markers.

Re-seating. A trial that tripped is put back on the markers at the next capture frame: the
bounded least-squares posture of the start (``fit.initial.least_squares_posture``, from its last
finite posture) and the least-squares joint velocity of the goal's marker velocities; the frames
in between are flagged. A trial that cannot be re-seated (no markers, a non-finite fit, or
``max_reseats`` used up) stays frozen.
"""

from __future__ import annotations

import warnings

import numpy as np

from ..dynamics import Dynamics
from ..fit.initial import least_squares_posture

__all__ = ["speed_bounds", "reseat", "V_FLOOR", "LEVER_FLOOR", "RESEAT_SETTLE", "FLAG_TRACKED", "FLAG_RESEATED", "FLAG_LOST"]

V_FLOOR = 0.5
"""[m/s] marker speed below which the bounds stop shrinking (a static trial still moves a little)."""
LEVER_FLOOR = 0.05
"""[m] smallest lever arm of the bounds (a DoF whose markers sit near its axis, or has none)."""

RESEAT_SETTLE = 0.1
"""[s] frames after a re-seat flagged as settling (the controller takes the trial over again)."""

FLAG_TRACKED = 0
"""Per-frame flag: tracked by the controller."""
FLAG_RESEATED = 1
"""Per-frame flag: the trial was re-seated on the markers at this frame, or is settling after it."""
FLAG_LOST = 2
"""Per-frame flag: the trial had diverged (the frame it tripped, and any it missed or stayed frozen)."""


def speed_bounds(models, model_of_data: list[int], q_start: np.ndarray, coef: np.ndarray, valid: np.ndarray,
                 factor: float, fixed: float | None = None) -> np.ndarray:
    """(D, n) joint speed bounds [rad/s | m/s] of the divergence test per data item.

    ``model_of_data[d]`` and ``q_start[d]`` (D, nq): a model variant and start posture of a trial
    of data item d; ``coef`` (D, F - 1, M, 4, 3) the goal splines, ``valid`` (D, F, M). ``fixed``: one
    bound for every DoF instead (``SimSettings.qd_limit``)."""
    m0 = models[0]
    D, n = len(model_of_data), m0.n
    if fixed is not None:
        return np.full((D, n), float(fixed))
    dyn = Dynamics(models, trials=D, model_id=model_of_data, dtype="float64", device="cpu")
    _, _, _, J = dyn.marker_jacobians(q_start)  # (D, 3M, n)
    below, above = _marker_sides(m0)
    out = np.empty((D, n))
    for d in range(D):
        ok = valid[d, :-1] & valid[d, 1:]  # (F - 1, M)
        vel = np.where(ok[..., None], coef[d, :, :, 1], np.nan)  # (F - 1, M, 3) goal velocities at the frames
        cols = np.linalg.norm(J[d].reshape(-1, 3, n), axis=1)  # (M, n) lever of DoF i on marker m
        for i in range(n):
            rel = vel[:, below[i]]
            if above[i].any():  # relative to the nearest segment above the joint that carries markers
                with np.errstate(invalid="ignore"), warnings.catch_warnings():
                    warnings.simplefilter("ignore", RuntimeWarning)
                    rel = rel - np.nanmean(vel[:, above[i]], axis=1, keepdims=True)
            speed = np.linalg.norm(rel, axis=-1)
            speed = speed[np.isfinite(speed)]
            v = max(float(np.percentile(speed, 99.9)) if speed.size else 0.0, V_FLOOR)
            has = below[i] & ok.any(axis=0)
            lever = float(cols[has, i].max()) if has.any() else 0.0
            out[d, i] = factor * v / max(lever, LEVER_FLOOR)
    return out


def _marker_sides(model) -> tuple[np.ndarray, np.ndarray]:
    """(n, M) bool each: the markers DoF i moves (on its link or below), and the markers of the
    nearest link above its joint that carries any (none for the root)."""
    n, M = model.n, len(model.marker_names)
    anc = [set() for _ in range(n)]  # DoFs on the path from the root to each DoF, itself included
    for j in range(n):
        k = j
        while k >= 0:
            anc[j].add(k)
            k = int(model.dof_parent[k])
    link = np.asarray(model.marker_link)
    below = np.array([[i in anc[int(link[m])] for m in range(M)] for i in range(n)]).reshape(n, M)
    above = np.zeros((n, M), bool)
    for i in range(n):
        k = int(model.dof_parent[i])
        while k >= 0 and not (link == k).any():
            k = int(model.dof_parent[k])
        if k >= 0:
            above[i] = link == k
    return below, above


def reseat(models, model_id: np.ndarray, q_last: np.ndarray, targets: np.ndarray, velocities: np.ndarray,
           weights: np.ndarray, max_rms: float = 0.05):
    """Postures and velocities putting trials back on their markers.

    ``model_id`` (K,), ``q_last`` (K, nq) the last finite postures (the fit's start), ``targets``
    and ``velocities`` (K, M, 3) [m, m/s] the goals at the re-seat frame, ``weights`` (K, M) 1 where
    present. Returns (q (K, nq), qd (K, n), ok (K,) bool: finite and within ``max_rms`` [m] RMS)."""
    K = len(model_id)
    m0 = models[0]
    q0 = np.where(np.isfinite(q_last), q_last, m0.neutral_q()[None])
    dyn = Dynamics(models, trials=K, model_id=model_id, dtype="float64", device="cpu")
    q, rms = least_squares_posture(dyn, targets, weights, q0)
    _, _, _, J = dyn.marker_jacobians(q)  # (K, 3M, n)
    w3 = np.repeat(weights, 3, axis=1)
    qd = np.zeros((K, m0.n))
    for k in range(K):
        Jw = J[k] * w3[k][:, None]
        H = Jw.T @ J[k]
        mu = 1e-6 * max(np.trace(H) / m0.n, 1e-12)
        qd[k] = np.linalg.solve(H + mu * np.eye(m0.n), Jw.T @ np.nan_to_num(velocities[k].reshape(-1)))
    ok = np.isfinite(q).all(1) & np.isfinite(qd).all(1) & (rms < max_rms) & (weights.sum(1) > 0)
    return q, qd, ok
