"""Synthetic tai chi ground truth ("cloud hands"): joint trajectories and their markers.

The motion is defined as q_true(t) on a floating-root model: both arms sweep slow vertical
ellipses in front of the body in anti-phase, the trunk and head turn toward the rising hand,
and the pelvis shifts the weight from leg to leg in a slight squat. Amplitudes ramp in smoothly
over the first ``ramp`` seconds so the motion starts from rest. Markers come from forward
kinematics of the generating model at the capture rate; options add noise [mm], gaps and model
mismatch (reconstruct with a model scaled differently from ``gen_model``).
"""

from __future__ import annotations

import numpy as np

from ..data.markerdata import MarkerData
from ..dynamics import Dynamics
from ..model.human import Model, build_human

__all__ = ["tai_chi_q", "tai_chi"]

# dof: (offset [rad or m], amplitude of sin(phi), amplitude of cos(phi), amplitude of sin(2 phi))
_PATTERN = {
    "pelvis_tx": (0.0, 0.0, 0.0, 0.015),
    "pelvis_ty": (0.0, 0.07, 0.0, 0.0),
    "pelvis_tz": (-0.05, 0.0, 0.0, 0.008),
    "pelvis_yaw": (0.0, 0.30, 0.0, 0.0),
    "pelvis_pitch": (0.04, 0.0, 0.0, 0.0),
    "pelvis_roll": (0.0, 0.04, 0.0, 0.0),
    "lumbar_flexion": (0.05, 0.0, 0.0, 0.02),
    "lumbar_bending": (0.0, 0.05, 0.0, 0.0),
    "lumbar_rotation": (0.0, 0.18, 0.0, 0.0),
    "neck_flexion": (0.05, 0.0, 0.0, 0.0),
    "neck_rotation": (0.0, 0.30, 0.0, 0.0),
    "shoulder_flexion_r": (0.85, 0.45, 0.0, 0.0),
    "shoulder_abduction_r": (0.30, 0.0, 0.20, 0.0),
    "shoulder_rotation_r": (0.20, 0.0, -0.20, 0.0),
    "elbow_flexion_r": (0.80, 0.0, 0.30, 0.0),
    "pronation_r": (0.30, 0.30, 0.0, 0.0),
    "wrist_flexion_r": (0.10, 0.15, 0.0, 0.0),
    "wrist_deviation_r": (0.0, 0.0, 0.10, 0.0),
    "shoulder_flexion_l": (0.85, -0.45, 0.0, 0.0),
    "shoulder_abduction_l": (0.30, 0.0, -0.20, 0.0),
    "shoulder_rotation_l": (0.20, 0.0, 0.20, 0.0),
    "elbow_flexion_l": (0.80, 0.0, -0.30, 0.0),
    "pronation_l": (0.30, -0.30, 0.0, 0.0),
    "wrist_flexion_l": (0.10, -0.15, 0.0, 0.0),
    "wrist_deviation_l": (0.0, 0.0, -0.10, 0.0),
    "hip_flexion_r": (0.30, 0.10, 0.0, 0.0),
    "hip_abduction_r": (0.10, -0.05, 0.0, 0.0),
    "knee_flexion_r": (0.45, 0.15, 0.0, 0.0),
    "ankle_dorsiflexion_r": (0.15, 0.05, 0.0, 0.0),
    "hip_flexion_l": (0.30, -0.10, 0.0, 0.0),
    "hip_abduction_l": (0.10, 0.05, 0.0, 0.0),
    "knee_flexion_l": (0.45, -0.15, 0.0, 0.0),
    "ankle_dorsiflexion_l": (0.15, -0.05, 0.0, 0.0),
}


def tai_chi_q(model: Model, t: np.ndarray, period: float = 8.0, ramp: float = 2.0) -> np.ndarray:
    """(F, n) joint trajectory of the cloud-hands motion at times ``t`` [s] on ``model``.

    Offsets (the held stance) are present from t = 0; the oscillating parts ramp in with a
    smoothstep over ``ramp`` seconds. A fixed-root model simply ignores the pelvis coordinates.
    """
    t = np.asarray(t, float)
    phi = 2 * np.pi * t / period
    u = np.clip(t / ramp, 0.0, 1.0) if ramp > 0 else np.ones_like(t)
    env = u * u * (3 - 2 * u)
    q = np.zeros((t.size, model.n))
    for i, name in enumerate(model.dof_names):
        if name in _PATTERN:
            off, a_s, a_c, a_2 = _PATTERN[name]
            q[:, i] = off + env * (a_s * np.sin(phi) + a_c * (np.cos(phi) - 1.0) + a_2 * np.sin(2 * phi))
    return q


def tai_chi(
    duration: float = 20.0,
    rate: float = 60.0,
    gen_model: Model | None = None,
    noise_mm: float = 0.0,
    gaps: int = 0,
    gap_length: float = 0.3,
    seed: int = 0,
    period: float = 8.0,
    device: str = "cpu",
) -> MarkerData:
    """Synthetic tai chi marker data with known joint trajectory.

    Args:
        duration: length [s]; rate: capture rate [Hz].
        gen_model: generating model (default: the default human, floating root, CMU 41 markers).
        noise_mm: standard deviation of Gaussian marker noise per coordinate [mm].
        gaps: number of gaps to cut (each in a random marker, NaN for ``gap_length`` seconds).
        seed: random seed for noise and gaps.
    """
    if duration <= 0 or rate <= 0:
        raise ValueError(f"duration [s] and rate [Hz] must be positive, got {duration}, {rate}")
    if noise_mm < 0:
        raise ValueError(f"noise_mm must be >= 0, got {noise_mm}")
    model = gen_model or build_human()
    F = int(round(duration * rate)) + 1
    t = np.arange(F) / rate
    q = tai_chi_q(model, t, period)
    dyn = Dynamics(model, trials=F, dtype="float64", device=device)
    xyz = dyn.marker_positions(q)
    rng = np.random.default_rng(seed)
    if noise_mm > 0:
        xyz = xyz + rng.normal(0.0, noise_mm * 1e-3, xyz.shape)
    glen = max(1, int(round(gap_length * rate)))
    for _ in range(int(gaps)):
        m = rng.integers(model.nmarkers)
        s = rng.integers(1, max(2, F - glen - 1))
        xyz[s:s + glen, m] = np.nan
    meta = dict(generator="tai_chi", period=period, noise_mm=noise_mm, gaps=gaps, gap_length=gap_length, seed=seed,
                gen_stature=model.stature, gen_mass=model.body_mass)
    src = f"synthetic tai chi ({duration:g} s at {rate:g} Hz, noise {noise_mm:g} mm, {gaps} gaps, seed {seed})"
    return MarkerData(list(model.marker_names), float(rate), xyz, src, q, list(model.dof_names), meta)
