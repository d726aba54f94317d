"""Marker tasks: groupings of markers into priority levels, gains, and their packing per trial."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..types import POSTURE_METRICS

__all__ = ["TaskSpec", "ControllerSettings", "PAPER_LEVELS", "RANGE_SETS", "range_choice", "range_dofs", "pack_tasks", "acceleration_bounds", "ACC_FACTOR",
           "ACC_FLOOR", "marker_levers", "NOISE_ANGLE"]

ACC_FACTOR = 5.0
"""Commanded marker accelerations are bounded at this many times the data's own (``acceleration_bounds``)."""
ACC_FLOOR = 10.0
"""[m/s^2] the data's acceleration taken as at least this (slow motion still needs room to correct)."""

NOISE_ANGLE = 0.5
"""[rad] a direction of a level in which the joints must turn by more than this for its markers to
move by their noise's RMS is taken as unobservable from them (``marker_levers``)."""

PAPER_LEVELS = (("RSHO", "LWRA"), ("LELB", "RWRA"))
"""Demircan et al.'s hierarchy: {right shoulder, left wrist} at level 1, {left elbow, right wrist} at level 2."""


@dataclass
class TaskSpec:
    """One trial's hierarchy of marker tasks.

    Attributes:
        levels: marker labels per level, highest priority first.
        kp: position gain per level [1/s^2] (a scalar applies to every level).
        kv: velocity gain per level [1/s].
        posture_kp: posture stiffness [1/s^2]; posture_kv: posture damping [1/s] (mass-weighted,
            acting in the null space of all marker levels).
    """

    levels: Sequence[Sequence[str]] = PAPER_LEVELS
    kp: float | Sequence[float] = 400.0
    kv: float | Sequence[float] = 40.0
    posture_kp: float = 400.0
    posture_kv: float = 40.0

    def gains(self) -> tuple[np.ndarray, np.ndarray]:
        L = len(self.levels)
        kp = np.broadcast_to(np.asarray(self.kp, float), (L,)) if np.ndim(self.kp) == 0 else np.asarray(self.kp, float)
        kv = np.broadcast_to(np.asarray(self.kv, float), (L,)) if np.ndim(self.kv) == 0 else np.asarray(self.kv, float)
        if kp.shape != (L,) or kv.shape != (L,):
            raise ValueError(f"kp and kv need one value per level ({L} levels), got {np.shape(self.kp)} and {np.shape(self.kv)}")
        return kp, kv

    @property
    def label(self) -> str:
        """The hierarchy in one spelling everywhere (summary, results file, tables): '{RSHO,LWRA}>{LELB,RWRA}'."""
        return ">".join("{" + ",".join(lv) + "}" for lv in self.levels)

    def validate(self, available: Sequence[str], where: str = "the data") -> None:
        """Raise ValueError naming the problem: empty level, unknown or repeated marker, bad gain."""
        if len(self.levels) == 0:
            raise ValueError("the task hierarchy has no level: give at least one subset of markers")
        seen: dict[str, int] = {}
        avail = set(available)
        for k, lev in enumerate(self.levels, 1):
            if isinstance(lev, str):
                raise ValueError(f"level {k} is the string {lev!r}: give a list of marker labels, e.g. [{lev!r}]")
            if len(lev) == 0:
                raise ValueError(f"level {k} is an empty subset of markers: remove it or name at least one marker")
            for m in lev:
                if m not in avail:
                    raise ValueError(f"level {k} names marker {m!r}, which {where} lacks; available: {sorted(avail)}")
                if m in seen:
                    raise ValueError(f"marker {m!r} appears in level {seen[m]} and level {k}: put each marker in one level")
                seen[m] = k
        kp, kv = self.gains()
        for name, g in (("kp", kp), ("kv", kv)):
            if np.any(~np.isfinite(g)) or np.any(g < 0):
                raise ValueError(f"gain {name}={g.tolist()} must be finite and >= 0 (per level, [1/s^2] for kp, [1/s] for kv)")
        for name, g in (("posture_kp", self.posture_kp), ("posture_kv", self.posture_kv)):
            if not np.isfinite(g) or g < 0:
                raise ValueError(f"gain {name}={g!r} must be finite and >= 0")


@dataclass
class ControllerSettings:
    """Settings shared by all trials of a batch.

    Attributes:
        vmax: [m/s] saturation of the velocity the position error may command (Kp/Kv e).
        sr_eps: eigenvalues of a level's Lambda^-1 below sr_eps x its largest raw diagonal are dropped.
        sr_damp: largest damping of a level's task-space inverse (sigma / (sigma^2 + lambda^2),
            lambda^2 = sr_damp^2 x the level's largest raw Lambda^-1 diagonal, so relative and
            independent of the body mass); reached as the level's smallest pivot goes to 0.
        sr_threshold: relative singular value (pivot over the square root of that diagonal)
            below which damping starts; above it the level is solved exactly (strict priority).
        amax: [m/s^2] bound of each marker's commanded acceleration xdd* (feed-forward plus
            feedback), so that a jumping goal cannot ask for more than a body can do; None
            (default): per data item, ``ACC_FACTOR`` x the 99.9th percentile of its smoothed
            goal accelerations (at least ``ACC_FLOOR``).
        posture_metric: metric of the posture's null-space projection: 'joint' (Euclidean in
            joint coordinates: the null-space motion closest to the posture PD; default) or
            'mass' (A-metric, dynamically consistent; light distal joints then absorb the
            posture's corrections and drift).
        joint_limits: which coordinates the range task at the top of the hierarchy holds inside
            their anatomical ranges: 'forearm' (default: pronation, wrist flexion and deviation,
            which the markers see only through small levers, so that they wander and spin up),
            'limbs' (those, the elbows and the knees, which a real trial can bend backwards where
            a marker is off; a row on a knee moves the hip and pelvis with it, dynamically
            consistent, and an unstable trial then spins the hip instead), 'all' (every
            coordinate; it costs marker error while the girdle's and the feet's coordinates sit
            beyond their ranges on real data: benchmarks/README.md) or 'none'.
            true / false mean 'all' / 'none'.
        jl_margin [rad], jl_kp [1/s^2], jl_kv [1/s]: the margin inside each bound and the gains of
            the brake toward it; a coordinate gets a row only where the hierarchy's acceleration
            without it breaks jl_kp (bound - c) - jl_kv c_d (``control.ranges``).
        lever: [m/rad] a level's directions that move its markers by much less than this per
            radian are held at the joints (damped toward rest) instead of followed, those moving
            them by much more are followed as without it (a direction moving them s per radian is
            followed by s^4 / (s^4 + lever^4); ``control.kernels.lever_gram``): noise in the
            goals of markers that barely see a direction would otherwise spin it up. None
            (default): per data item, its noise RMS (residual analysis) over ``NOISE_ANGLE``, 0
            where it has no noise (exact tracking, bit for bit as without it); 0: off.
        max_rows: rows per level at most (3 per marker); None: from the largest level.
    """

    vmax: float = 1.0
    sr_eps: float = 1e-5
    sr_damp: float = 0.05
    sr_threshold: float = 0.03
    amax: float | None = None
    posture_metric: str = "joint"
    joint_limits: str = "forearm"
    jl_margin: float = 0.02
    jl_kp: float = 400.0
    jl_kv: float = 40.0
    lever: float | None = None
    max_rows: int | None = None

    def validate(self) -> None:
        """Raise ValueError naming the first setting out of its range."""
        if self.posture_metric not in POSTURE_METRICS:
            raise ValueError(f"controller.posture_metric={self.posture_metric!r}: use one of {', '.join(POSTURE_METRICS)}")
        range_choice(self.joint_limits)
        for name in ("vmax", "sr_eps", "sr_damp", "sr_threshold", "amax", "jl_margin", "jl_kp", "jl_kv", "lever"):
            v = getattr(self, name)
            if v is None and name in ("amax", "lever"):
                continue
            if not np.isfinite(v) or v < 0 or (name in ("vmax", "amax") and v == 0):
                raise ValueError(f"controller.{name}={v!r} must be finite and {'> 0' if name in ('vmax', 'amax') else '>= 0'}")


FOREARM_RANGES = ("pronation_", "wrist_flexion_", "wrist_deviation_")
RANGE_SETS = {"none": (), "forearm": FOREARM_RANGES, "limbs": (*FOREARM_RANGES, "elbow_flexion_", "knee_flexion_"),
              "all": None}
"""The coordinates each ``ControllerSettings.joint_limits`` choice holds, by DoF-name prefix (None:
every one)."""


def range_choice(value) -> str:
    """``joint_limits`` as one of ``RANGE_SETS`` (true / false: 'all' / 'none'); ValueError otherwise."""
    if isinstance(value, (bool, np.bool_)):
        return "all" if value else "none"
    v = str(value).strip().lower()
    v = {"true": "all", "false": "none"}.get(v, v)
    if v not in RANGE_SETS:
        raise ValueError(f"controller.joint_limits={value!r}: use one of {', '.join(RANGE_SETS)}")
    return v


def range_dofs(dof_names: Sequence[str], value) -> np.ndarray:
    """(n,) bool: the DoFs whose ranges the range task holds for ``joint_limits`` = ``value``."""
    prefixes = RANGE_SETS[range_choice(value)]
    if prefixes is None:
        return np.ones(len(dof_names), bool)
    return np.array([any(str(d).startswith(p) for p in prefixes) for d in dof_names], bool)


def pack_tasks(specs: Sequence[TaskSpec], marker_names: Sequence[str]):
    """Per-trial arrays for the kernels.

    Returns dict with slot_marker (T, S) int32, level_start (T, L + 1) int32, n_levels (T,),
    kp, kv (T, L), post_kp, post_kv (T,), and the largest level size in markers.
    """
    T = len(specs)
    lookup = {m: i for i, m in enumerate(marker_names)}
    L = max(len(s.levels) for s in specs)
    S = max(sum(len(lv) for lv in s.levels) for s in specs)
    slot = np.zeros((T, max(S, 1)), np.int32)
    start = np.zeros((T, L + 1), np.int32)
    nlev = np.zeros(T, np.int32)
    kp = np.zeros((T, L))
    kv = np.zeros((T, L))
    pkp = np.zeros(T)
    pkv = np.zeros(T)
    widest = 1
    for t, s in enumerate(specs):
        k = 0
        gp, gv = s.gains()
        for li, lev in enumerate(s.levels):
            start[t, li] = k
            for m in lev:
                slot[t, k] = lookup[m]
                k += 1
            widest = max(widest, len(lev))
        start[t, len(s.levels):] = k
        nlev[t] = len(s.levels)
        kp[t, : len(s.levels)] = gp
        kv[t, : len(s.levels)] = gv
        pkp[t] = s.posture_kp
        pkv[t] = s.posture_kv
    return dict(slot_marker=slot, level_start=start, n_levels=nlev, kp=kp, kv=kv, post_kp=pkp, post_kv=pkv,
                widest=widest, L=L)


def acceleration_bounds(coef: np.ndarray, valid: np.ndarray, amax: float | None) -> np.ndarray:
    """(D,) [m/s^2] bound of the commanded marker accelerations per data item: ``amax`` if given,
    else ACC_FACTOR x the 99.9th percentile of the goal accelerations at the capture frames
    (``coef`` (D, F - 1, M, 4, 3) goal splines, ``valid`` (D, F, M)), at least ACC_FACTOR x ACC_FLOOR."""
    D = coef.shape[0]
    if amax is not None:
        return np.full(D, float(amax))
    out = np.empty(D)
    for d in range(D):
        ok = valid[d, :-1] & valid[d, 1:]
        acc = 2.0 * np.linalg.norm(coef[d, :, :, 2], axis=-1)[ok]
        out[d] = ACC_FACTOR * max(float(np.percentile(acc, 99.9)) if acc.size else 0.0, ACC_FLOOR)
    return out


def marker_levers(noise: Sequence[float | None], lever: float | None) -> np.ndarray:
    """(D,) [m/rad] the lever of ``ControllerSettings.lever`` per data item: ``lever`` if given, else
    each item's noise RMS estimate [m] (None or below the noise floor: no noise, 0) over
    ``NOISE_ANGLE``."""
    if lever is not None:
        return np.full(len(noise), float(lever))
    return np.array([0.0 if nz is None else float(nz) / NOISE_ANGLE for nz in noise])
