"""Joint centres from a functional trial: the sphere fit against a known centre, a motion in one
plane left out, the centres of a synthetic subject, the subject fit they improve, and the
``data.functional`` setting of the main job."""

from dataclasses import replace

import numpy as np
import pytest

from conftest import write_trc
from mdcwarp.dynamics import Dynamics
from mdcwarp.fit import fit_subject, functional_centres, functional_trial, static_trial
from mdcwarp.fit.functional import (
    AXIS_POINT,
    AXIS_SD,
    MAX_CENTRE_SD,
    MIN_CENTRE_SD,
    MIN_SWING_DEG,
    JointCentre,
    hinge_axis,
    position_noise,
    sphere_centre,
    swing,
    with_centres,
)
from mdcwarp.model import build_human, load_markerset
from mdcwarp.model.human import MarkerSet

TRUTH_SCALE = {"thigh": 1.04, "torso": 0.95, "upper_arm_l": 1.03}


def _cap(centre, radius, frames, rng, half_angle_deg=30.0):
    """Points on a spherical cap around +z of half-angle ``half_angle_deg`` (a joint's swing)."""
    th = np.deg2rad(half_angle_deg) * np.sqrt(rng.uniform(0, 1, frames))
    ph = rng.uniform(0, 2 * np.pi, frames)
    u = np.stack([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)], axis=1)
    return centre + radius * u


def test_sphere_centre_finds_a_known_centre_and_its_noise_bias_is_removed():
    """Three markers 0.15-0.40 m from a known centre, swung over a 30-degree cap with 3 mm noise:
    the noise-compensated fit is within 1 mm, where the plain least-squares sphere is pulled
    several mm towards the markers; the noise estimate from fourth differences is the true one
    within 10 % (the points here are ordered along a smooth path so that differences see noise only)."""
    rng = np.random.default_rng(3)
    centre = np.array([0.1, -0.2, 0.9])
    sigma = 0.003
    points, noise = [], []
    for r in (0.15, 0.25, 0.40):
        t = np.linspace(0, 1, 4000)
        th = np.deg2rad(30.0) * (0.5 + 0.5 * np.sin(2 * np.pi * 3 * t))
        ph = 2 * np.pi * 20 * t
        u = np.stack([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)], axis=1)
        x = centre + r * u + rng.normal(0, sigma, (len(t), 3))
        points.append(x)
        noise.append(position_noise(x))
    for n in noise:
        np.testing.assert_allclose(np.diag(n), sigma ** 2, rtol=0.1)
    c, sd = sphere_centre(points, noise)
    plain, _ = sphere_centre(points)
    assert np.linalg.norm(c - centre) < 1e-3, 1e3 * (c - centre)
    assert np.linalg.norm(plain - centre) > 3e-3, 1e3 * (plain - centre)
    assert 0 < sd < 2e-3


def test_a_swing_in_one_plane_leaves_the_centre_undetermined():
    """Markers moved about one axis only (a hinge, or running's hip): the centre along that axis is
    free, so its standard error is far above MAX_CENTRE_SD (and the joint is left out)."""
    rng = np.random.default_rng(0)
    ang = rng.uniform(-0.6, 0.6, 600)
    points = [np.stack([r * np.sin(ang), np.full_like(ang, y), -r * np.cos(ang)], 1) + rng.normal(0, 1e-3, (600, 3))
              for r, y in ((0.2, 0.05), (0.35, -0.04))]
    _, sd = sphere_centre(points, [position_noise(p) for p in points])
    assert sd > 10 * MAX_CENTRE_SD
    cap = _cap(np.zeros(3), 0.3, 600, rng)
    c_cap, sd_cap = sphere_centre([cap], None)
    assert sd_cap < MAX_CENTRE_SD  # the same fit on a two-direction swing is determined
    assert swing([cap], c_cap)[0] > MIN_SWING_DEG  # ... and swings far enough in both directions


def test_hinge_axis_finds_a_known_axis():
    """Three markers turning 0-70 degrees about a known tilted axis (a knee), 1 mm noise: the fitted
    axis within 1 degree of it and its line within 1 mm of the true one; the point lies level with
    the markers' centroid along the axis."""
    rng = np.random.default_rng(5)
    axis = np.array([0.1, 0.98, 0.05]) / np.linalg.norm([0.1, 0.98, 0.05])
    point = np.array([0.3, -0.1, 0.5])
    e1 = np.cross(axis, [0.0, 0.0, 1.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(axis, e1)
    ang = np.deg2rad(35.0) * (1 - np.cos(np.linspace(0, 12 * np.pi, 1500)))
    points = []
    for r, h, a0 in ((0.12, 0.04, 0.3), (0.25, -0.05, 0.0), (0.38, 0.0, -0.4)):
        x = point + h * axis + r * (np.outer(np.cos(ang + a0), e1) + np.outer(np.sin(ang + a0), e2))
        points.append(x + rng.normal(0, 1e-3, x.shape))
    c, a, sd = hinge_axis(points, [position_noise(x) for x in points])
    assert np.degrees(np.arccos(min(abs(a @ axis), 1.0))) < 1.0
    d = c - point
    assert np.linalg.norm(d - (d @ axis) * axis) < 1e-3 and sd < 1e-3
    assert abs((c - np.concatenate(points).mean(0)) @ a) < 1e-9


def test_a_hinge_enters_the_fit_as_a_line():
    """A knee axis becomes two fit markers on the shank, at the centre and AXIS_POINT along the
    axis, both free along the knee's axis in the shank frame (AXIS_SD) and held across it; a ball
    joint's centre becomes one, held in every direction."""
    model = build_human(markerset="delaware")
    static = static_trial(model, frames=5)
    axis = np.array([0.0, 1.0, 0.0])
    knee = JointCentre("shank_r", "thigh_r", np.array([0.5, -0.3, 0.5]), 1e-3, 100, 3, 40.0, axis)
    hip = JointCentre("thigh_r", "pelvis", np.array([0.5, -0.3, 0.9]), 2e-3, 100, 3, 40.0)
    m, st, names = with_centres(model, static, [knee, hip])
    assert names == ["functional centre thigh_r-shank_r", "functional axis thigh_r-shank_r", "functional centre pelvis-thigh_r"]
    shank = model.segment_link[model.segment_names.index("shank_r")]
    assert list(m.marker_link[-3:]) == [shank, shank, model.segment_link[model.segment_names.index("thigh_r")]]
    along = int(np.argmax(np.abs(model.dof_axis[shank])))
    for sd in m.marker_offset_sd[-3:-1]:
        assert sd[along] == AXIS_SD and np.all(np.delete(sd, along) == MIN_CENTRE_SD)
    np.testing.assert_array_equal(m.marker_offset_sd[-1], [MIN_CENTRE_SD] * 3)
    np.testing.assert_allclose(st.xyz[:, -2], np.broadcast_to(knee.position + AXIS_POINT * axis, (5, 3)))
    assert m.marker_names[:-3] == model.marker_names and st.labels[-3:] == names


def test_a_small_swing_is_refused_though_its_statistical_error_is_small():
    """A sagittal swing of +-30 degrees with +-5 degrees out of plane (a running hip), 0.5 mm noise:
    the statistical error is well under MAX_CENTRE_SD, but the swing across is under MIN_SWING_DEG,
    which is what keeps such a joint out of the fit (skin motion is not white noise)."""
    rng = np.random.default_rng(1)
    t = np.linspace(0, 20, 2400)
    flex, abd = np.deg2rad(30) * np.sin(2 * np.pi * t), np.deg2rad(5) * np.sin(2 * np.pi * 0.37 * t)
    u = np.stack([np.sin(flex) * np.cos(abd), np.sin(abd), -np.cos(flex) * np.cos(abd)], 1)
    points = [r * u + rng.normal(0, 5e-4, u.shape) for r in (0.25, 0.32)]
    c, sd = sphere_centre(points, [position_noise(p) for p in points])
    assert sd < MAX_CENTRE_SD
    swing_deg, radius, radius_sd = swing(points, c)
    assert 8.0 < swing_deg < MIN_SWING_DEG and abs(radius - 0.285) < 0.05 and radius_sd < 2e-3


@pytest.mark.parametrize("markerset", ["cmu41", "delaware"])
def test_functional_centres_of_a_synthetic_subject(markerset):
    """Hip, trunk and head circles and knee bends of a known subject (1 mm noise): the hip centres,
    the lumbar and neck centres and the knee axes where the parent segment carries a frame (the
    knees: Delaware's thigh clusters), within 3 mm of the model's joints in the static pose (a
    knee's: the joint's distance from its axis, whose direction is the model's within 2 degrees)."""
    truth = build_human(stature=1.86, mass=80.0, segment_scale=TRUTH_SCALE, markerset=markerset)
    static = static_trial(truth)
    centres = functional_centres(truth, static, functional_trial(truth))
    origin = Dynamics(truth, trials=1, dtype="float64").segment_positions(static.q_true[:1])[0]
    found = {c.segment: c for c in centres}
    assert {"thigh_r", "thigh_l", "torso"} | ({"shank_r", "shank_l"} if markerset == "delaware" else set()) <= set(found)
    R, _ = Dynamics(truth, trials=1, dtype="float64").forward_kinematics(static.q_true[:1])
    for seg, c in found.items():
        d = origin[truth.segment_names.index(seg)] - c.position
        if c.axis is not None:
            link = truth.segment_link[truth.segment_names.index(seg)]
            true_axis = R[0, link] @ truth.dof_axis[link]
            assert np.degrees(np.arccos(min(abs(c.axis @ true_axis), 1.0))) < 2.0, seg
            d = d - (d @ c.axis) * c.axis
        assert np.linalg.norm(d) < 3e-3, (seg, 1e3 * np.linalg.norm(d))
        assert c.sd < MAX_CENTRE_SD


def test_markers_sliding_on_their_segment_keep_its_joint_out():
    """The right thigh's markers slide 30 mm up and down the thigh while the hips circle (skin
    motion): their distances from the centre vary by more than MAX_RADIUS_SD, so the right hip
    is left out; the left one, untouched, is kept."""
    truth = build_human(stature=1.86, mass=80.0, segment_scale=TRUTH_SCALE, markerset="cmu41")
    static = static_trial(truth)
    functional = functional_trial(truth)
    segs = [truth.segment_names[truth.dof_segment[link]] for link in truth.marker_link]
    right = functional.index([m for m, s in zip(truth.marker_names, segs) if s == "thigh_r"])
    t = np.arange(functional.nframes) / functional.rate
    xyz = functional.xyz.copy()
    xyz[:, right, 2] += 0.03 * np.sin(2 * np.pi * 0.7 * t)[:, None]
    found = {c.segment for c in functional_centres(truth, static, replace(functional, xyz=xyz))}
    assert "thigh_l" in found and "thigh_r" not in found, found


def test_functional_centres_fix_what_a_static_pose_leaves_open():
    """A marker set of labels and segments only (no offsets) fitted to one static pose cannot tell
    how far below the pelvis markers the hips sit: stature 1.94 m for a 1.86 m subject, offsets off
    by 43 mm median. With the functional trial's centres the stature is within 1 cm and the median
    offset error below 25 mm (with the bundled offsets as priors: benchmarks/markerset.py)."""
    ms = load_markerset("cmu41")
    bare = MarkerSet(ms.name, ms.reference_stature, list(ms.labels), list(ms.segments), np.full_like(ms.offsets, np.nan))
    truth = build_human(stature=1.86, mass=80.0, segment_scale=TRUTH_SCALE, markerset=ms)
    static = static_trial(truth)
    centres = functional_centres(truth, static, functional_trial(truth))
    err = {}
    for use in (False, True):
        model, fit = fit_subject(build_human(markerset=bare), static, mass=80.0, centres=centres if use else None)
        err[use] = np.median(np.linalg.norm(model.marker_offset - truth.marker_offset, axis=1))
        assert model.marker_names == truth.marker_names  # the centres are not markers of the result
        assert (abs(fit.stature - 1.86) < 0.01) == use, fit.stature
        assert set(fit.centres) == ({f"{c.parent}-{c.segment}" for c in centres} if use else set())
    assert err[True] < 0.025 < err[False], err


def test_main_job_setting_reads_the_functional_trial(tmp_path):
    """``data.functional`` (a TRC file) gives the subject fit its joint centres, recorded with their
    standard errors, in the main job and the marker-set job; in the main job without ``data.static``
    it is refused with the fix."""
    from mdcwarp.experiment.config import DataConf
    from mdcwarp.experiment.track import fit_subject_from_config

    truth = build_human(stature=1.86, mass=80.0, segment_scale=TRUTH_SCALE, markerset="cmu41")
    static = static_trial(truth)
    write_trc(tmp_path / "static.trc", static)
    write_trc(tmp_path / "functional.trc", functional_trial(truth))
    dc = DataConf(kind="trc", path="motion.trc", up="z", static=str(tmp_path / "static.trc"),
                  functional=str(tmp_path / "functional.trc"))
    _, record = fit_subject_from_config(dc, build_human(markerset="cmu41"), static, 80.0)
    assert set(record["functional_centres"]) >= {"pelvis-thigh_r", "pelvis-thigh_l", "pelvis-torso"}
    assert all(0 < v < 1e3 * MAX_CENTRE_SD for v in record["functional_centres"].values())
    from mdcwarp.experiment.markerset import run_markerset  # the marker-set job takes it too

    out = run_markerset({"data": {"kind": "trc", "path": str(tmp_path / "static.trc"), "up": "z", "functional": dc.functional},
                         "model": {"markerset": "cmu41", "mass": 80.0}, "out": str(tmp_path / "fitted.yaml")}, str(tmp_path))
    assert "Joint centres from the functional trial" in open(out).read() and "pelvis-thigh_r" in open(out).read()
    with pytest.raises(ValueError, match="data.functional needs data.static"):
        fit_subject_from_config(DataConf(kind="trc", path="m.trc", functional=str(tmp_path / "functional.trc")),
                                build_human(markerset="cmu41"), static, 80.0)
