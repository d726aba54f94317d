"""Synthetic motions with a known joint trajectory, and their markers: tai chi ("cloud hands")
and a range-of-motion sequence.

The motion is defined as q_true(t) on a floating-root model: both arms sweep slow vertical
ellipses in front of the body in anti-phase, the trunk and head turn toward the rising hand,
and the pelvis shifts the weight from leg to leg in a slight squat. Amplitudes ramp in smoothly
over the first ``ramp`` seconds so the motion starts from rest. Markers come from forward
kinematics of the generating model at the capture rate; options add noise [mm], gaps and model
mismatch (reconstruct with a model scaled differently from ``gen_model``).

The range-of-motion sequence (``range_of_motion``) drives every joint through its anatomical
range, one pose after another with smooth (minimum-jerk) transitions: T-pose, rotation at 90
degrees of abduction, both arms overhead at 170 degrees, elbows, forearms and wrists at their
ranges, a deep squat, trunk flexion of 90 degrees with a twist, head turns, hip abduction and
rotation, and the body pitched 90 degrees forward (lying prone): the poses where chains of
three hinges and a yaw-pitch-roll root were singular.
"""

from __future__ import annotations

import numpy as np

from ..data.markerdata import MarkerData
from ..dynamics import Dynamics
from ..model.human import Model, build_human

__all__ = ["tai_chi_q", "tai_chi", "ROM_POSES", "range_of_motion_q", "range_of_motion", "static_trial", "STATIC_POSE",
           "FUNCTIONAL_CIRCLES", "functional_trial"]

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
    """(F, nq) position state of the cloud-hands motion at times ``t`` [s] on ``model``.

    The motion is defined on the anatomical coordinates (``model.coord_names``). Offsets (the
    held stance) are present from t = 0; the oscillating parts ramp in with a smoothstep over
    ``ramp`` seconds. A fixed-root model simply ignores the pelvis coordinates.
    """
    t = np.asarray(t, float)
    phi = 2 * np.pi * t / period
    u = np.clip(t / ramp, 0.0, 1.0) if ramp > 0 else np.ones_like(t)
    env = u * u * (3 - 2 * u)
    c = np.zeros((t.size, len(model.coord_names)))
    for i, name in enumerate(model.coord_names):
        if name in _PATTERN:
            off, a_s, a_c, a_2 = _PATTERN[name]
            c[:, i] = off + env * (a_s * np.sin(phi) + a_c * (np.cos(phi) - 1.0) + a_2 * np.sin(2 * phi))
    return model.q_from_coordinates(c)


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
    _check(duration, rate, noise_mm)
    model = gen_model or build_human()
    F = int(round(duration * rate)) + 1
    t = np.arange(F) / rate
    q = tai_chi_q(model, t, period)
    meta = dict(generator="tai_chi", period=period)
    src = f"synthetic tai chi ({duration:g} s at {rate:g} Hz, noise {noise_mm:g} mm, {gaps} gaps, seed {seed})"
    return _markers_of(model, q, rate, noise_mm, gaps, gap_length, seed, meta, src, device)


def _check(duration, rate, noise_mm):
    if duration <= 0 or rate <= 0:
        raise ValueError(f"duration [s] and rate [Hz] must be positive, got {duration}, {rate}")
    if noise_mm < 0:
        raise ValueError(f"noise_mm must be >= 0, got {noise_mm}")


def _markers_of(model, q, rate, noise_mm, gaps, gap_length, seed, meta, src, device) -> MarkerData:
    """Markers of the position states q (F, nq) of ``model`` at ``rate`` [Hz], with noise and gaps."""
    F = q.shape[0]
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
    meta = dict(meta, noise_mm=noise_mm, gaps=gaps, gap_length=gap_length, seed=seed, gen_stature=model.stature,
                gen_mass=model.body_mass)
    return MarkerData(list(model.marker_names), float(rate), xyz, src, q, list(model.q_names), meta)


def _both(name, r, l=None):
    return {f"{name}_r": r, f"{name}_l": r if l is None else l}


ROM_POSES: tuple[dict, ...] = (
    {},  # anatomical pose
    {**_both("shoulder_abduction", 90)},  # T-pose
    {**_both("shoulder_abduction", 90), "shoulder_rotation_r": 65, "shoulder_rotation_l": -60},
    {**_both("shoulder_abduction", 90), "shoulder_rotation_r": -60, "shoulder_rotation_l": 65},
    {**_both("shoulder_flexion", 170)},  # both arms overhead
    {**_both("shoulder_flexion", 90), **_both("elbow_flexion", 130), **_both("pronation", 160),
     **_both("wrist_flexion", 70), **_both("wrist_deviation", 30)},
    {**_both("shoulder_flexion", 60), **_both("elbow_flexion", 90), **_both("pronation", 0),
     **_both("wrist_flexion", -60), **_both("wrist_deviation", -20), "shoulder_abduction_r": -30},
    {**_both("hip_flexion", 110), **_both("knee_flexion", 130), **_both("ankle_dorsiflexion", -25),  # deep squat
     "pelvis_tz": -0.45, "pelvis_pitch": 25, "lumbar_flexion": 20, **_both("shoulder_flexion", 90)},
    {"pelvis_pitch": 40, **_both("hip_flexion", -25), "lumbar_flexion": 55, "lumbar_rotation": 35,  # trunk 90 deg, twist
     "lumbar_bending": 15, **_both("shoulder_flexion", 45)},
    {"neck_rotation": 70, "neck_flexion": 45, "neck_bending": 30, "lumbar_rotation": -30},  # head turns
    {"neck_rotation": -70, "neck_flexion": -40, "neck_bending": -30, "lumbar_bending": -25},
    {**_both("hip_abduction", 40), **_both("hip_rotation", 35), **_both("knee_flexion", 60),
     **_both("ankle_inversion", 30), "shoulder_abduction_r": 150, "shoulder_abduction_l": 120},
    {"pelvis_pitch": 90, "pelvis_tz": -0.6, **_both("shoulder_flexion", 160), "pelvis_yaw": 30},  # lying prone
    {},
)
"""Key poses of ``range_of_motion``: anatomical coordinates [deg] (``pelvis_tz`` [m]), the rest 0."""


def range_of_motion_q(model: Model, t: np.ndarray, duration: float) -> np.ndarray:
    """(F, nq) position state of the range-of-motion sequence at times ``t`` [s]: ``ROM_POSES`` in
    turn, ``duration`` [s] in all, each transition a minimum-jerk blend of the coordinates."""
    t = np.asarray(t, float)
    nc = len(model.coord_names)
    idx = {n: i for i, n in enumerate(model.coord_names)}
    keys = np.zeros((len(ROM_POSES), nc))
    for k, pose in enumerate(ROM_POSES):
        for name, val in pose.items():
            if name in idx:
                keys[k, idx[name]] = val if name.startswith("pelvis_t") else np.deg2rad(val)
    seg = duration / (len(ROM_POSES) - 1)
    u = np.clip(t / seg, 0.0, len(ROM_POSES) - 1 - 1e-12)
    k = np.floor(u).astype(int)
    s = u - k
    s = s * s * s * (10 - 15 * s + 6 * s * s)  # minimum jerk: rest at every key pose
    c = keys[k] + s[:, None] * (keys[k + 1] - keys[k])
    return model.q_from_coordinates(c)


def range_of_motion(
    duration: float = 26.0,
    rate: float = 60.0,
    gen_model: Model | None = None,
    noise_mm: float = 0.0,
    gaps: int = 0,
    gap_length: float = 0.3,
    seed: int = 0,
    device: str = "cpu",
) -> MarkerData:
    """Synthetic range-of-motion marker data with known joint trajectory (options as ``tai_chi``)."""
    _check(duration, rate, noise_mm)
    model = gen_model or build_human()
    F = int(round(duration * rate)) + 1
    q = range_of_motion_q(model, np.arange(F) / rate, duration)
    src = f"synthetic range of motion ({duration:g} s at {rate:g} Hz, noise {noise_mm:g} mm, {gaps} gaps, seed {seed})"
    return _markers_of(model, q, rate, noise_mm, gaps, gap_length, seed, dict(generator="rom"), src, device)


STATIC_POSE = {"shoulder_abduction_r": 80.0, "shoulder_abduction_l": 75.0, "clavicle_elevation_r": 10.0,
               "clavicle_elevation_l": 9.0, "elbow_flexion_r": 20.0, "knee_flexion_l": 5.0, "ankle_dorsiflexion_l": 5.0, "pelvis_yaw": 30.0}
"""[deg] a static trial's pose as labs take it: standing with both feet flat on the floor (the left
knee's bend taken up at the ankle), arms raised toward a T (the girdle raised with them), turned in
the room."""


def static_trial(model: Model, pose: dict | None = None, shift=(0.5, -0.2, 0.0), frames: int = 30, rate: float = 60.0,
                 noise_mm: float = 1.0, seed: int = 0, device: str = "cpu") -> MarkerData:
    """A static trial of ``model`` (its markers, known offsets): ``frames`` samples of one pose
    (anatomical coordinates [deg], default ``STATIC_POSE``), the root shifted by ``shift`` [m],
    with ``noise_mm`` of noise; ``q_true`` holds the pose."""
    _check(frames / rate, rate, noise_mm)
    c = np.zeros(len(model.coord_names))
    for name, deg in (STATIC_POSE if pose is None else pose).items():
        c[model.coord_names.index(name)] = np.deg2rad(deg)
    q = model.q_from_coordinates(c)
    q[:3] += np.asarray(shift, float)
    return _markers_of(model, np.tile(q, (int(frames), 1)), rate, noise_mm, 0, 0.0, seed, {"static": True},
                       "synthetic static trial", device)


FUNCTIONAL_CIRCLES = (("hip_flexion_r", 35.0, "hip_abduction_r", 25.0), ("hip_flexion_l", 35.0, "hip_abduction_l", 25.0),
                      ("lumbar_flexion", 30.0, "lumbar_bending", 25.0), ("neck_flexion", 30.0, "neck_bending", 25.0),
                      ("shoulder_flexion_r", 40.0, "shoulder_abduction_r", 30.0),
                      ("shoulder_flexion_l", 40.0, "shoulder_abduction_l", 30.0),
                      ("knee_flexion_r", 70.0, None, 0.0), ("knee_flexion_l", 70.0, None, 0.0))
"""A functional trial's moves, one after another: (coordinate, amplitude [deg], coordinate,
amplitude [deg]) traced as circles (hip circles, trunk and head circles, arm circles), or, with no
second coordinate, a swing from 0 to the amplitude and back (knee bends)."""


def functional_trial(model: Model, circles=FUNCTIONAL_CIRCLES, seconds: float = 4.0, turns: int = 2,
                     shift=(0.5, -0.2, 0.0), rate: float = 60.0, noise_mm: float = 1.0, seed: int = 1,
                     device: str = "cpu") -> MarkerData:
    """A functional trial of ``model``: standing in the static pose (``STATIC_POSE``, the arms
    down), each of ``circles`` traced ``turns`` times in ``seconds`` [s], its amplitude rising and
    falling smoothly; ``q_true`` holds the motion."""
    F = int(round(len(circles) * seconds * rate))
    t = np.arange(F) / rate
    base = np.zeros(len(model.coord_names))
    for name, deg in STATIC_POSE.items():
        if not name.startswith(("shoulder_abduction", "clavicle")):
            base[model.coord_names.index(name)] = np.deg2rad(deg)
    c = np.tile(base, (F, 1))
    for k, (a, amp_a, b, amp_b) in enumerate(circles):
        u = np.clip((t - k * seconds) / seconds, 0.0, 1.0)
        env = np.sin(np.pi * u) ** 2
        phi = 2 * np.pi * turns * u
        if b is None:
            c[:, model.coord_names.index(a)] += env * np.deg2rad(amp_a) * 0.5 * (1.0 - np.cos(phi))
            continue
        c[:, model.coord_names.index(a)] += env * np.deg2rad(amp_a) * np.sin(phi)
        c[:, model.coord_names.index(b)] += env * np.deg2rad(amp_b) * np.cos(phi)
    q = model.q_from_coordinates(c)
    q[:, :3] += np.asarray(shift, float)
    return _markers_of(model, q, rate, noise_mm, 0, 0.0, seed, {"functional": True}, "synthetic functional trial", device)
