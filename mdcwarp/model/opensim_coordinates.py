"""Joint angles in the coordinate conventions of OpenSim's gait models (Gait2392, Hamner 2010):
names, axis sequences and signs, computed from this model's position state.

OpenSim's ground frame is x forward, y up, z right; this model's is x forward, y left, z up, so
OpenSim's axes are (x, z, -y) here. Each OpenSim joint is a body-fixed sequence of rotations
(CustomJoint: rotation1, rotation2, rotation3) between the same two segments as here, so its
angles come from decomposing this model's relative rotation of those segments in OpenSim's
sequence. Where the two models differ in what a segment is (the pelvis frame, the foot's
oblique ankle axis, the forearm), the angles are comparable only up to that difference.
"""

from __future__ import annotations

import numpy as np

from .joints import matrix_to_euler, quat_axis_angle, quat_mul, quat_to_matrix

__all__ = ["OPENSIM_JOINTS", "opensim_angles", "opensim_names"]

_X, _Y, _Z = np.eye(3)
_SEQ_R = np.array([-_Y, _X, _Z])  # OpenSim (Z, X, Y): flexion or tilt, adduction or list, rotation
_SEQ_L = np.array([-_Y, -_X, -_Z])  # the left side's adduction and rotation axes point the other way

OPENSIM_JOINTS = {
    # OpenSim joint: (our ball or segments, sequence of axes, OpenSim coordinate names)
    "ground_pelvis": ("root", _SEQ_R, ("pelvis_tilt", "pelvis_list", "pelvis_rotation")),
    "back": ("lumbar", _SEQ_R, ("lumbar_extension", "lumbar_bending", "lumbar_rotation")),
    "hip_r": ("hip_r", _SEQ_R, ("hip_flexion_r", "hip_adduction_r", "hip_rotation_r")),
    "hip_l": ("hip_l", _SEQ_L, ("hip_flexion_l", "hip_adduction_l", "hip_rotation_l")),
    "acromial_r": ("shoulder_r", _SEQ_R, ("arm_flex_r", "arm_add_r", "arm_rot_r")),
    "acromial_l": ("shoulder_l", _SEQ_L, ("arm_flex_l", "arm_add_l", "arm_rot_l")),
}
"""Three-rotation OpenSim joints. OpenSim's arm hangs from the torso: its acromial angles here
are those of the torso-to-upper-arm rotation (shoulder girdle and glenohumeral ball together)."""

_HINGES = (  # OpenSim coordinate: (our coordinate, sign, offset [rad]): OpenSim = sign * ours + offset
    ("knee_angle_r", "knee_flexion_r", -1.0, 0.0), ("knee_angle_l", "knee_flexion_l", -1.0, 0.0),
    ("ankle_angle_r", "ankle_dorsiflexion_r", 1.0, 0.0), ("ankle_angle_l", "ankle_dorsiflexion_l", 1.0, 0.0),
    ("elbow_flex_r", "elbow_flexion_r", 1.0, 0.0), ("elbow_flex_l", "elbow_flexion_l", 1.0, 0.0),
    # OpenSim's pro_sup is 0 with the forearm in neutral (thumb forward) and 90 deg supinated; this
    # model's zero pose is supinated (palms forward)
    ("pro_sup_r", "pronation_r", -1.0, np.pi / 2), ("pro_sup_l", "pronation_l", -1.0, np.pi / 2),
    ("wrist_flex_r", "wrist_flexion_r", 1.0, 0.0), ("wrist_flex_l", "wrist_flexion_l", 1.0, 0.0),
    ("wrist_dev_r", "wrist_deviation_r", 1.0, 0.0), ("wrist_dev_l", "wrist_deviation_l", 1.0, 0.0),
)


def _ball_quat(model, q, name):
    a = model.ball_qadr[model.ball_names.index(name)]
    return q[..., a:a + 4]


def opensim_names(model) -> list[str]:
    """The OpenSim coordinate names ``opensim_angles`` returns for ``model``, in order."""
    return opensim_angles(model, model.neutral_q())[0]


def opensim_angles(model, q) -> tuple[list[str], np.ndarray]:
    """OpenSim coordinate names and values (..., k) [rad; pelvis_tx/ty/tz in m, OpenSim's axes,
    of this model's pelvis origin] of the position states q (..., nq). Joints the model lacks
    (a fixed root has no pelvis coordinates) are left out."""
    q = np.asarray(q, float)
    names, cols = [], []
    if model.root == "floating":
        for n, v in (("pelvis_tx", q[..., 0]), ("pelvis_ty", q[..., 2]), ("pelvis_tz", -q[..., 1])):
            names.append(n)
            cols.append(v)
    coord = {n: i for i, n in enumerate(model.coord_names)}
    for ours, seq, os_names in OPENSIM_JOINTS.values():
        if ours not in model.ball_names:
            continue
        quat = _ball_quat(model, q, ours)
        if ours.startswith("shoulder_"):  # torso to upper arm: the girdle's two hinges, then the ball
            side = ours[-1]
            for c in (f"clavicle_elevation_{side}", f"clavicle_protraction_{side}")[::-1]:
                if c in coord:
                    d = model.dof_names.index(c)
                    quat = quat_mul(quat_axis_angle(model.dof_axis[d], q[..., model.dof_qadr[d]]), quat)
        ang = matrix_to_euler(quat_to_matrix(quat), seq)
        names.extend(os_names)
        cols.extend(np.moveaxis(ang, -1, 0))
    for os_name, ours, sign, offset in _HINGES:
        if ours in coord:
            d = model.dof_names.index(ours)
            names.append(os_name)
            cols.append(sign * q[..., model.dof_qadr[d]] + offset)
    return names, np.stack(cols, -1)
