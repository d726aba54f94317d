"""The scaled human: de Leva scaling, marker sets, MJCF export, bad input."""

import numpy as np
import pytest

from mdcwarp.model import SEGMENT_GROUPS, build_human, load_markerset, to_mjcf
from mdcwarp.model.anthropometry import DELEVA


def test_default_model_has_paper_joints():
    m = build_human(root="fixed")
    assert m.n >= 25
    for name in ("lumbar_flexion", "neck_rotation", "shoulder_abduction_r", "elbow_flexion_l", "pronation_r",
                 "wrist_deviation_l", "hip_rotation_r", "knee_flexion_l", "ankle_dorsiflexion_r"):
        assert name in m.coord_names
    f = build_human(root="floating")
    assert f.n == m.n + 6
    assert f.dof_names[:6] == ["pelvis_tx", "pelvis_ty", "pelvis_tz", "pelvis_rx", "pelvis_ry", "pelvis_rz"]
    assert f.q_names[:7] == ["pelvis_tx", "pelvis_ty", "pelvis_tz", "pelvis_qw", "pelvis_qx", "pelvis_qy", "pelvis_qz"]
    assert f.coord_names[:6] == ["pelvis_tx", "pelvis_ty", "pelvis_tz", "pelvis_yaw", "pelvis_pitch", "pelvis_roll"]
    assert np.all(m.q_lower < m.q_upper)
    assert np.all(m.coord_lower < m.coord_upper)


def test_three_rotations_meet_in_ball_joints_only():
    """Shoulders, hips, lumbar and neck are ball joints (a quaternion each: nq = n + balls); no
    chain of hinges inside one segment has three axes, and the two-axis chains are perpendicular
    (their axes never align, so no pose of theirs is singular)."""
    from mdcwarp.model.skeleton import HINGE
    for root in ("fixed", "floating"):
        m = build_human(root=root)
        balls = {"lumbar", "neck", "shoulder_r", "shoulder_l", "hip_r", "hip_l"} | ({"root"} if root == "floating" else set())
        assert set(m.ball_names) == balls
        assert m.nq == m.n + len(balls)
        for s in range(len(m.segment_names)):
            hinges = np.flatnonzero((m.dof_segment == s) & (m.dof_type == HINGE))
            assert len(hinges) <= 2
            if len(hinges) == 2:
                assert abs(np.dot(m.dof_axis[hinges[0]], m.dof_axis[hinges[1]])) < 1e-12
        # every DoF with mass is the last of its segment: no massive link between two DoFs of one joint
        for i in range(m.n - 1):
            if m.dof_segment[i + 1] == m.dof_segment[i] and m.dof_parent[i + 1] == i:
                assert m.link_mass[i] == 0.0


def test_coordinates_round_trip_and_manifold_integration():
    """q_from_coordinates and coordinates invert each other away from the reported angles' gimbal
    pose; integrate and difference invert each other and keep quaternions unit."""
    m = build_human()
    rng = np.random.default_rng(5)
    c = rng.uniform(-1.2, 1.2, (50, len(m.coord_names)))
    q = m.q_from_coordinates(c)
    np.testing.assert_allclose(m.coordinates(q), c, atol=1e-12)
    v = rng.uniform(-1.5, 1.5, (50, m.n))  # rotations under pi: the log is the short way
    q2 = m.integrate(q, v, 0.7)
    np.testing.assert_allclose(m.difference(q2, q), 0.7 * v, atol=1e-10)
    for a in m.ball_qadr:
        np.testing.assert_allclose(np.linalg.norm(q2[:, a:a + 4], axis=1), 1.0, atol=1e-14)


def test_deleva_mass_fractions_sum_to_one():
    for sex in ("male", "female"):
        d = DELEVA[sex]
        total = d["head"].mass + d["trunk"].mass + 2 * sum(d[k].mass for k in ("upper_arm", "forearm", "hand", "thigh", "shank", "foot"))
        assert abs(total - 1.0) < 2e-4


@pytest.mark.parametrize("H,M", [(1.60, 55.0), (1.90, 95.0)])
def test_lengths_and_mass_follow_stature_and_mass(H, M):
    ref = build_human(1.741, 73.0)
    m = build_human(H, M)
    assert m.total_mass == pytest.approx(M, rel=1e-12)
    np.testing.assert_allclose(m.segment_length, ref.segment_length * H / 1.741, rtol=1e-12)
    np.testing.assert_allclose(m.marker_offset, ref.marker_offset * H / 1.741, rtol=1e-12)
    # standing height of the zero pose equals the stature: vertex of the head above the sole
    head = m.segment_names.index("head")
    vertex = m.root_height + m.dof_pos[m.dof_segment == m.segment_names.index("torso")][0][2] \
        + m.dof_pos[m.dof_segment == head][0][2] + m.segment_length[head]
    assert vertex == pytest.approx(H, rel=1e-9)
    # inertia scales with mass x length^2
    r = (M / 73.0) * (H / 1.741) ** 2
    np.testing.assert_allclose(m.link_inertia, ref.link_inertia * r, rtol=1e-10, atol=1e-14)


def test_tall_heavy_vs_short_light():
    a, b = build_human(1.90, 95.0), build_human(1.60, 55.0)
    assert a.total_mass - b.total_mass == pytest.approx(40.0)
    assert np.all(a.segment_length > b.segment_length)
    assert a.segment_length.sum() / b.segment_length.sum() == pytest.approx(1.90 / 1.60)


def test_segment_scale_changes_only_that_segment():
    ref = build_human()
    m = build_human(segment_scale={"upper_arm": 1.1, "thigh_l": 0.9})
    i_ua = [m.segment_names.index("upper_arm_r"), m.segment_names.index("upper_arm_l")]
    i_th = m.segment_names.index("thigh_l")
    np.testing.assert_allclose(m.segment_length[i_ua], 1.1 * ref.segment_length[i_ua])
    assert m.segment_length[i_th] == pytest.approx(0.9 * ref.segment_length[i_th])
    other = [i for i in range(len(m.segment_names)) if i not in i_ua + [i_th]]
    np.testing.assert_allclose(m.segment_length[other], ref.segment_length[other])
    assert m.total_mass == pytest.approx(ref.total_mass)
    assert set(SEGMENT_GROUPS) >= {"upper_arm", "thigh"}


def test_cmu_marker_set():
    ms = load_markerset("cmu41")
    assert len(ms.labels) == 41 and len(set(ms.labels)) == 41
    for label in ("RSHO", "LWRA", "LELB", "RWRA", "LFIN", "RMT5", "C7", "STRN"):
        assert label in ms.labels


@pytest.mark.parametrize("kw,match", [
    (dict(stature=0.0), "stature"), (dict(stature=-1.7), "stature"), (dict(mass=0.0), "mass"),
    (dict(mass=float("nan")), "mass"), (dict(root="wobbly"), "root"), (dict(segment_scale={"tail": 1.0}), "tail"),
    (dict(segment_scale={"thigh": -1.0}), "thigh"),
])
def test_bad_model_input(kw, match):
    with pytest.raises(ValueError, match=match):
        build_human(**kw)


def test_marker_on_missing_body(tmp_path):
    p = tmp_path / "bad.yaml"
    p.write_text("name: bad\nmarkers:\n  TAIL: {segment: tail, offset: [0, 0, 0]}\n")
    with pytest.raises(ValueError, match="TAIL.*tail"):
        build_human(markerset=str(p))


def test_unknown_marker_name():
    m = build_human()
    with pytest.raises(ValueError, match="NOSE"):
        m.marker_index(["RSHO", "NOSE"])


def test_mjcf_loads_in_mujoco():
    mujoco = pytest.importorskip("mujoco")
    for root in ("fixed", "floating"):
        m = build_human(root=root)
        mm = mujoco.MjModel.from_xml_string(to_mjcf(m))
        assert mm.nq == m.nq and mm.nv == m.n and mm.nsite == m.nmarkers
        hinges = [m.dof_names[i] for i in range(m.n) if m.dof_type[i] != 2 and not (root == "floating" and i < 3)]
        names = [mm.joint(i).name for i in range(mm.njnt)]
        assert sorted(names) == sorted(hinges + m.ball_names)
        ball, free = mujoco.mjtJoint.mjJNT_BALL, mujoco.mjtJoint.mjJNT_FREE
        kinds = {mm.joint(i).name: mm.jnt_type[i] for i in range(mm.njnt)}
        assert all(kinds[b] == (free if b == "root" else ball) for b in m.ball_names)
        assert not mm.jnt_limited.any()  # ranges written, not enforced (the project's dynamics have none)
        assert mujoco.MjModel.from_xml_string(to_mjcf(m, limits=True)).jnt_limited.sum() == len(hinges)
        assert sum(mm.body_mass[1:]) == pytest.approx(m.total_mass if root == "floating" else m.total_mass + 1.0)


def test_range_of_motion_stays_inside_the_anatomical_ranges():
    """data=rom drives the joints to their ranges, not beyond: every anatomical coordinate of
    the generated trajectory lies inside its range (pelvis translation and rotation are free),
    except a ball's outer two within 10 degrees of its sequence's gimbal pose (the T-pose for
    the shoulders), where only their sum is defined."""
    from mdcwarp.fit import range_of_motion_q

    m = build_human()
    c = m.coordinates(range_of_motion_q(m, np.arange(0.0, 26.0, 0.05), 26.0))
    ok = (c >= m.coord_lower - 1e-9) & (c <= m.coord_upper + 1e-9)
    for b in range(len(m.ball_names)):
        i0, i1, i2 = m.ball_coords[b]
        gimbal = np.abs(np.cos(c[:, i1])) < np.sin(np.deg2rad(10.0))
        ok[gimbal, i0] = ok[gimbal, i2] = True
    assert ok.all(), [m.coord_names[j] for j in np.flatnonzero(~ok.all(0))]
    span = c.max(0) - c.min(0)
    moved = [n for n, s in zip(m.coord_names, span) if s > np.deg2rad(30.0)]
    assert {"shoulder_abduction_r", "shoulder_flexion_l", "hip_flexion_r", "knee_flexion_l", "lumbar_flexion",
            "neck_rotation", "pronation_r", "pelvis_pitch"} <= set(moved)


def test_opensim_coordinates_of_known_poses():
    """OpenSim's gait-model conventions: hip and arm flexion positive, adduction positive (the
    abduction of this model's coordinates with the sign turned, on both sides), knee angle
    negative in flexion, lumbar extension positive backward, pelvis tilt about OpenSim's z
    (this model's -y), pro_sup 90 deg in the supinated zero pose; the acromial angles see the
    shoulder girdle and the ball together (torso to upper arm)."""
    from mdcwarp.model.opensim_coordinates import opensim_angles

    m = build_human()
    pose = {"hip_flexion_r": 30, "hip_abduction_r": 20, "hip_abduction_l": 15, "knee_flexion_l": 40,
            "lumbar_flexion": 20, "pelvis_pitch": 10, "shoulder_flexion_r": 35, "clavicle_elevation_l": 20,
            "pronation_r": 30}
    c = np.zeros(len(m.coord_names))
    for n, v in pose.items():
        c[m.coord_names.index(n)] = np.deg2rad(v)
    names, vals = opensim_angles(m, m.q_from_coordinates(c))
    got = dict(zip(names, np.rad2deg(vals)))
    expect = {"hip_flexion_r": 30, "hip_adduction_r": -20, "hip_adduction_l": -15, "knee_angle_l": -40,
              "lumbar_extension": -20, "pelvis_tilt": -10, "arm_flex_r": 35, "arm_add_l": -20, "pro_sup_r": 60,
              "pro_sup_l": 90, "hip_rotation_r": 0, "arm_add_r": 0, "pelvis_list": 0}
    for n, v in expect.items():
        assert got[n] == pytest.approx(v, abs=1e-9), n
    assert vals[names.index("pelvis_ty")] == pytest.approx(m.root_height)  # [m], OpenSim y is up
