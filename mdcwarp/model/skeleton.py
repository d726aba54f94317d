"""Topology of the default human: segments, anatomical joints and their degrees of freedom.

World and zero-pose segment frames: x forward, y left, z up (right-handed), SI units.
At q = 0 the model stands upright in the anatomical pose (arms hanging, palms forward) and
every segment frame is aligned with the world; a segment's origin is its proximal joint centre.

Each anatomical joint lists its *coordinates*: single-axis rotations (or slides) applied in the
order listed, so that the segment's orientation is ``R_parent · R(axis_1, c_1) · R(axis_2, c_2) ...``.
Axis signs are chosen so that the anatomical names read positive on both sides (flexion,
abduction, internal rotation, pronation, ...). How the joint is simulated is its ``kind``:

- ``"ball"``: three rotational DoFs as one spherical joint, its orientation a unit quaternion in
  the position state and its angular velocity (segment frame) in the velocity state. No
  orientation is singular; the coordinates are only how angles are reported and limited.
  Used where three rotations meet: glenohumeral, hip, lumbar, neck.
- ``"hinges"``: each coordinate is its own DoF, applied in turn inside one body (as MuJoCo applies
  several joints of one body). Used for one axis (knee) and for two perpendicular axes
  (elbow flexion then pronation, wrist, ankle, sternoclavicular): the second axis is turned by the
  first about a perpendicular axis, so the two never align and the pair has no singular pose.
- ``"free"``: the floating root, three slides along the world axes (absolute position [m]) and a
  ball (MuJoCo's free joint: world linear velocity, segment-frame angular velocity).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["DofSpec", "JointSpec", "SegmentSpec", "HUMAN_SEGMENTS", "HINGE", "SLIDE", "BALL", "JOINT_KINDS", "FIT_RANGE"]

HINGE = 0
SLIDE = 1
BALL = 2  # one of the three DoFs of a ball joint: angular velocity about a segment-frame axis

JOINT_KINDS = ("hinges", "ball", "free")

X = (1.0, 0.0, 0.0)
Y = (0.0, 1.0, 0.0)
Z = (0.0, 0.0, 1.0)
NX = (-1.0, 0.0, 0.0)
NY = (0.0, -1.0, 0.0)
NZ = (0.0, 0.0, -1.0)
INF = np.inf


@dataclass(frozen=True)
class DofSpec:
    """One degree of freedom: name, axis in the segment's zero-pose frame, type, limits [rad or m]."""

    name: str
    axis: tuple[float, float, float]
    lower: float
    upper: float
    kind: int = HINGE


@dataclass(frozen=True)
class JointSpec:
    """An anatomical joint between a segment and its parent: its coordinates in order, and how it
    is simulated (``kind``, see the module docstring). For a ball joint the coordinates are three
    rotations (their intrinsic sequence) whose limits are the anatomical ranges."""

    name: str
    dofs: tuple[DofSpec, ...]
    kind: str = "hinges"

    def __post_init__(self):
        if self.kind not in JOINT_KINDS:
            raise ValueError(f"joint {self.name!r}: kind {self.kind!r} is not one of {JOINT_KINDS}")
        rot = [d for d in self.dofs if d.kind == HINGE]
        if self.kind == "ball" and (len(self.dofs) != 3 or len(rot) != 3):
            raise ValueError(f"ball joint {self.name!r} needs three rotational coordinates")
        if self.kind == "free" and (len(self.dofs) != 6 or len(rot) != 3):
            raise ValueError(f"free joint {self.name!r} needs three slides then three rotations")


@dataclass(frozen=True)
class SegmentSpec:
    """A rigid segment (one MuJoCo body). ``parent`` is None for the root (pelvis)."""

    name: str
    parent: str | None
    joint: JointSpec | None
    side: str = ""  # "l", "r" or ""


def _d(name, axis, lo, hi):
    return DofSpec(name, axis, float(np.deg2rad(lo)), float(np.deg2rad(hi)))


# Ranges [deg] are the adult averages of the American Academy of Orthopaedic Surgeons (AAOS,
# "Joint Motion: Method of Measuring and Recording", 1965; tabulated in Greene & Heckman, "The
# Clinical Measurement of Joint Motion", AAOS 1994), mapped onto these coordinates, except where
# FullBodyModel_Hamner2010_v2_0.osim gives the coordinate (elbow 0-150, wrist deviation -25..35,
# knee hyperextension 10): shoulder flexion 180 / extension 60, abduction 180 (adduction 45
# across the body), wrist flexion 80 / extension 70,
# internal 70 / external rotation 90; forearm pronation and supination 80 each about thumb-up,
# which is 90 deg from this model's supinated zero pose (so pronation -10..170); hip flexion 120
# / extension 30, abduction 45 / adduction 30, rotation 45 each way; knee flexion 135; ankle
# dorsiflexion 20 / plantarflexion 50, inversion 35 / eversion 15 (+10 each for the model's
# foot frame); thoracolumbar flexion 80 / extension 25, lateral bending 35, rotation 45; cervical
# flexion and extension 45, lateral bending 45, rotation 60 (+10 for the head-neck segment).
# The sternoclavicular ranges (elevation 45 / depression 10, protraction and retraction 30) are
# rounded values of the clinical literature on shoulder-girdle motion (no AAOS entry).
# Ranges act in the range task (``ControllerSettings.joint_limits``), in IK and in the bounded
# start-up fit; the fit keeps the forearm within +-90 deg of the zero pose (``FIT_RANGE``): over
# the full range it can land on the wrist-marker branch pronated by 180 deg.
FIT_RANGE = {"pronation_r": (-90.0, 90.0), "pronation_l": (-90.0, 90.0)}
"""Narrower ranges [deg] the start-up least-squares fits use for these coordinates."""


def _arm(side: str) -> list[SegmentSpec]:
    s = side
    lat = NX if s == "r" else X  # abduction axis (positive = away from the midline)
    rot = Z if s == "r" else NZ  # internal rotation / pronation
    dev = NX if s == "r" else X  # radial deviation
    return [
        # the shoulder girdle: the clavicle turns about the sternoclavicular joint, carrying the
        # acromion and the glenohumeral centre (elevation raises, protraction brings forward its
        # lateral end); the two axes are perpendicular, so the pair has no singular pose
        SegmentSpec(f"clavicle_{s}", "torso", JointSpec(f"sternoclavicular_{s}", (
            _d(f"clavicle_elevation_{s}", lat, -10, 45),
            _d(f"clavicle_protraction_{s}", rot, -30, 30),
        )), s),
        SegmentSpec(f"upper_arm_{s}", f"clavicle_{s}", JointSpec(f"shoulder_{s}", (
            _d(f"shoulder_flexion_{s}", NY, -60, 180),
            _d(f"shoulder_abduction_{s}", lat, -45, 180),
            _d(f"shoulder_rotation_{s}", rot, -90, 70),
        ), "ball"), s),
        SegmentSpec(f"forearm_{s}", f"upper_arm_{s}", JointSpec(f"elbow_{s}", (
            _d(f"elbow_flexion_{s}", NY, 0, 150),
            _d(f"pronation_{s}", rot, -10, 170),
        )), s),
        SegmentSpec(f"hand_{s}", f"forearm_{s}", JointSpec(f"wrist_{s}", (
            _d(f"wrist_flexion_{s}", NY, -70, 80),
            _d(f"wrist_deviation_{s}", dev, -25, 35),
        )), s),
    ]


def _leg(side: str) -> list[SegmentSpec]:
    s = side
    lat = NX if s == "r" else X
    rot = Z if s == "r" else NZ
    inv = X if s == "r" else NX
    return [
        SegmentSpec(f"thigh_{s}", "pelvis", JointSpec(f"hip_{s}", (
            _d(f"hip_flexion_{s}", NY, -30, 120),
            _d(f"hip_abduction_{s}", lat, -30, 45),
            _d(f"hip_rotation_{s}", rot, -45, 45),
        ), "ball"), s),
        SegmentSpec(f"shank_{s}", f"thigh_{s}", JointSpec(f"knee_{s}", (
            _d(f"knee_flexion_{s}", Y, -10, 135),
        )), s),
        SegmentSpec(f"foot_{s}", f"shank_{s}", JointSpec(f"ankle_{s}", (
            _d(f"ankle_dorsiflexion_{s}", NY, -60, 30),
            _d(f"ankle_inversion_{s}", inv, -25, 45),
        )), s),
    ]


ROOT_FLOATING = JointSpec("root", (
    DofSpec("pelvis_tx", X, -INF, INF, SLIDE),
    DofSpec("pelvis_ty", Y, -INF, INF, SLIDE),
    DofSpec("pelvis_tz", Z, -INF, INF, SLIDE),
    DofSpec("pelvis_yaw", Z, -INF, INF),
    DofSpec("pelvis_pitch", Y, -INF, INF),
    DofSpec("pelvis_roll", X, -INF, INF),
), "free")

HUMAN_SEGMENTS: tuple[SegmentSpec, ...] = tuple(
    [
        SegmentSpec("pelvis", None, None),
        SegmentSpec("torso", "pelvis", JointSpec("lumbar", (
            _d("lumbar_flexion", Y, -25, 80),
            _d("lumbar_bending", X, -35, 35),
            _d("lumbar_rotation", Z, -45, 45),
        ), "ball")),
        SegmentSpec("head", "torso", JointSpec("neck", (
            _d("neck_flexion", Y, -55, 55),
            _d("neck_bending", X, -55, 55),
            _d("neck_rotation", Z, -70, 70),
        ), "ball")),
    ]
    + _arm("r") + _arm("l") + _leg("r") + _leg("l")
)
"""The default human in depth-first order (parents before children; MJCF export keeps this order)."""
