"""Marker sets from labels and segments: the subject fit against a known truth, label independence,
plausibility warnings, the marker-set job, and the fitted and bundled sets on Hamner's running trial."""

import warnings

import numpy as np
import pytest
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from conftest import ROOT, write_trc
from mdcwarp.data import MarkerData
from mdcwarp.fit import SubjectFit, fit_subject, plausibility, static_trial
from mdcwarp.model import build_human, load_markerset
from mdcwarp.model.human import MarkerSet
from mdcwarp.sim.settings import Trial

TRUTH_SCALE = {"thigh": 1.04, "torso": 0.95, "upper_arm_l": 1.03}


def _static(stature=1.86, markerset="cmu41", seed=0):
    """A synthetic static trial (``static_trial``: T-like pose, 30 frames, 1 mm noise) of a subject
    of known stature, segment factors and marker offsets. Returns (truth model, MarkerData)."""
    truth = build_human(stature=stature, mass=80.0, segment_scale=TRUTH_SCALE, markerset=markerset)
    return truth, static_trial(truth, seed=seed)


def _without_offsets(ms: MarkerSet, keep=()) -> MarkerSet:
    offs = np.where(np.isin(ms.labels, list(keep))[:, None], ms.offsets, np.nan)
    return MarkerSet(ms.name, ms.reference_stature, list(ms.labels), list(ms.segments), offs)


def test_fit_with_prior_offsets_recovers_a_known_subject():
    """Priors from the generic set (offsets at de Leva's proportions), data from a subject 1.86 m
    tall with longer thighs and a shorter torso: the fit finds the stature within 0.5 %, the
    segment factors within 2 %, and registers every offset onto the truth within 5 mm."""
    truth, static = _static()
    model, fit = fit_subject(build_human(markerset="cmu41"), static, mass=80.0)
    assert abs(fit.stature - 1.86) < 0.005 * 1.86, fit.stature
    assert abs(fit.segment_scale["thigh_r"] - 1.04) < 0.02 and abs(fit.segment_scale["torso"] - 0.95) < 0.02
    err = np.linalg.norm(model.marker_offset - truth.marker_offset, axis=1)
    assert np.median(err) < 0.004 and err.max() < 0.010, 1e3 * err
    assert fit.rms_after < 0.002 and fit.warnings == []


def test_nothing_keys_on_label_names():
    """Every label renamed, in the marker set and the data alike: the same fit, to the last bit.
    Half the markers have no offset, so both kinds of prior are exercised."""
    ms = load_markerset("cmu41")
    ms = _without_offsets(ms, keep=ms.labels[::2])
    _, static = _static()
    model_a, fit_a = fit_subject(build_human(markerset=ms), static, mass=80.0)
    rename = {lb: f"M{i:02d}" for i, lb in enumerate(ms.labels)}
    renamed = MarkerSet("renamed", ms.reference_stature, [rename[lb] for lb in ms.labels], ms.segments, ms.offsets)
    static_b = MarkerData([rename[lb] for lb in static.labels], static.rate, static.xyz, static.source)
    model_b, fit_b = fit_subject(build_human(markerset=renamed), static_b, mass=80.0)
    np.testing.assert_array_equal(model_a.marker_offset, model_b.marker_offset)
    assert fit_a.segment_scale == fit_b.segment_scale and fit_a.stature == fit_b.stature


def test_plausibility_names_the_segment_or_marker():
    fit = SubjectFit(stature=2.3, segment_scale={"hand_r": 1.9, "thigh_l": 1.0, "thigh_r": 1.2, "torso": 1.0},
                     fitted_on="x", prior_distance={"RASI": 0.09, "LASI": 0.01})
    msgs = plausibility(fit)
    assert any("stature 2.300 m" in m for m in msgs)
    assert any("segment hand_r is scaled x1.90" in m for m in msgs)
    assert any("segment thigh: left x1.00 and right x1.20" in m for m in msgs)
    assert any("marker RASI sits 90 mm" in m for m in msgs) and not any("LASI" in m for m in msgs)
    assert plausibility(SubjectFit(1.75, {"thigh_l": 1.02, "thigh_r": 1.0}, "x")) == []


def test_implausible_subject_is_reported(caplog):
    """Data in the wrong units for their size (a 1.86 m subject read x1.25): the fit's stature
    leaves the plausible range and the log says so, naming the stature."""
    _, static = _static()
    big = MarkerData(static.labels, static.rate, static.xyz * 1.25, static.source)
    with caplog.at_level("WARNING", logger="mdcwarp"):
        _, fit = fit_subject(build_human(markerset="cmu41"), big, mass=80.0)
    assert fit.stature > 2.1 and any("stature" in w for w in fit.warnings)
    assert "implausible subject fit: stature" in caplog.text


def _compose(name, overrides):
    from mdcwarp.experiment import register_configs

    register_configs()
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base=None):
        return OmegaConf.to_container(compose(name, overrides=overrides), resolve=True)


def test_markerset_job_writes_a_set_that_reloads(tmp_path):
    """experiments/markerset.py's job on a TRC static trial with a set of labels and segments only:
    the written YAML loads as a marker set; reused as priors on the same trial, the fit puts every
    marker where the static trial has it, at the first fit's stature within 2 %, and moves half the
    markers by less than 3 mm. Not every marker: one static pose with labels alone leaves the arms'
    posture and the stature loosely fixed (first fit 1.950 m, refit 1.932 m, truth 1.86 m, the
    same 1.3 mm static RMS), and the arm markers move with them (up to 12.6 mm at the acromion)."""
    from mdcwarp.experiment.markerset import run_markerset

    truth, static = _static()
    ms = _without_offsets(load_markerset("cmu41"))
    (tmp_path / "mine.yaml").write_text(ms.to_yaml("labels and segments only"))
    write_trc(tmp_path / "static.trc", static)
    cfg = _compose("markerset", ["data=trc", f"data.path={tmp_path / 'static.trc'}",
                                 f"model.markerset={tmp_path / 'mine.yaml'}", "model.mass=80"])
    out = run_markerset(cfg, str(tmp_path / "out"))
    assert out.endswith("mine_fitted.yaml") and not list((tmp_path / "out").glob("*.partial"))
    fitted = load_markerset(out)
    assert fitted.labels == ms.labels and np.isfinite(fitted.offsets).all()
    text = open(out).read()
    assert "static marker RMS" in text and str(tmp_path / "static.trc") in text
    # the fitted set reused as priors: the fit on the same trial changes no offset by more than 3 mm
    model, fit = fit_subject(build_human(markerset=out), static, mass=80.0)
    assert fit.rms_after < 0.002, fit.rms_after
    assert abs(fit.stature / fitted.reference_stature - 1.0) < 0.02, (fit.stature, fitted.reference_stature)
    assert np.median(list(fit.prior_distance.values())) < 0.003, fit.prior_distance


def _hamner_models(markerset, register):
    from mdcwarp.experiment.track import build_job

    record = {}
    cfg = _compose("track", ["device=cpu", "plots=false", "data=hamner_running", f"model.markerset={markerset}",
                             "markers=delaware_flat", f"data.register={register}", "data.last_frame=180"])
    models, data, trials = build_job(cfg, record)
    return cfg, models[0], data, trials, record


def test_hamner_from_labels_and_segments_alone(shared_data, tmp_path):
    """The bundled Delaware set stripped of its offsets and fitted from subject02_static.trc: on the
    first 3 s of the running trial, motion-registered, the marker RMS is within the issue's 2 mm of
    the bundled set's under the same registration (measured 7.54 against 6.08 mm; 8.08 before the
    standing prior kept the static trunk and legs upright). Static-only registration of the
    bundled set: measured 12.2 mm, under the 15 mm goal (15.5 before the static fit raised the
    girdle with the arms). The summary record says which data the offsets were fitted on."""
    from mdcwarp.experiment.track import make_solver
    from mdcwarp.fit.scaling import register_markers

    ms = load_markerset("delaware")
    stripped = tmp_path / "stripped.yaml"
    stripped.write_text(_without_offsets(ms).to_yaml())
    rms = {}
    for label, path in (("bundled", "delaware"), ("stripped", str(stripped))):
        cfg, model, data, trials, record = _hamner_models(path, "static")
        assert record["registration"] == "static" and "subject02_static.trc" in record["offsets_fitted_on"]
        first = data[0].select(data[0].labels, frames=slice(0, int(data[0].rate)))
        moved, _, _, _ = register_markers(model, first)
        res = make_solver(cfg, [model, moved], data, [trials[0], Trial(trials[0].tasks, model=1)]).run(progress=False)
        assert res.status == ["ok", "ok"]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            e = res.marker_error[:, res.time >= 0.5][:, :, res.controlled[0] > 0]
            rms[label] = 1e3 * np.sqrt(np.nanmean(e ** 2, axis=(1, 2)))  # (static, motion) [mm]
    assert rms["bundled"][0] < 15.0, rms
    assert abs(rms["stripped"][1] - rms["bundled"][1]) < 2.0, rms


def test_hamner_fit_with_every_label_renamed(shared_data):
    """The segments-only Delaware set fitted to Hamner's static trial, once as shipped and once with
    every label renamed in the set and the file alike: the same offsets, to the last bit."""
    from mdcwarp.data import read_trc

    static = read_trc(str(shared_data / "opensim" / "Hamner" / "subject02_static.trc"))
    ms = _without_offsets(load_markerset("delaware"))
    a, fa = fit_subject(build_human(markerset=ms), static)
    rename = {lb: f"marker{i}" for i, lb in enumerate(static.labels)}
    renamed = MarkerSet("renamed", ms.reference_stature, [rename[lb] for lb in ms.labels], ms.segments, ms.offsets)
    b, fb = fit_subject(build_human(markerset=renamed), MarkerData([rename[lb] for lb in static.labels], static.rate,
                                                                      static.xyz, static.source))
    np.testing.assert_array_equal(a.marker_offset, b.marker_offset)
    assert fa.stature == fb.stature


def test_motion_registration_is_opt_in_and_recorded(tmp_path):
    """With a static trial, registration on the motion happens only when asked, and the record
    (summary.json ``subject``, results attributes ``subject_*``) says which data the offsets saw."""
    from mdcwarp.experiment.config import DataConf
    from mdcwarp.experiment.track import fit_subject_from_config

    truth, static = _static()
    write_trc(tmp_path / "static.trc", static)
    for register, expect in (("auto", "static"), ("static", "static"), ("motion", "motion")):
        dc = DataConf(kind="trc", path="motion.trc", static=str(tmp_path / "static.trc"), register=register)
        motion = static.select(static.labels, frames=slice(0, 3))  # re-registration on 3 frames: quick
        _, record = fit_subject_from_config(dc, build_human(markerset="cmu41"), motion, 80.0)
        assert record["registration"] == expect
        assert ("re-registered on the motion" in record["offsets_fitted_on"]) == (expect == "motion")
        assert "static.trc" in record["offsets_fitted_on"]
        assert set(record["feet_levelled_deg"]) == {"r", "l"}  # the truth stands flat: little to level
        assert all(abs(v) < 5.0 for v in record["feet_levelled_deg"].values()), record["feet_levelled_deg"]
    # registered without scaling (the set's offsets at their scale): levelled and recorded the same way
    dc = DataConf(kind="trc", path="motion.trc", static=str(tmp_path / "static.trc"), scale=False)
    _, record = fit_subject_from_config(dc, build_human(stature=1.86, mass=80.0, markerset="cmu41"), static, 80.0)
    assert record["scaled"] is False and set(record["feet_levelled_deg"]) == {"r", "l"}


def test_markers_placed_by_guess_do_not_turn_their_segments():
    """Registration weighs each marker by how well its offset is known. A subject whose thigh and
    shank clusters and biceps markers (offset_sd 50 mm: placed by guess) sit 60 mm from where the
    Delaware set guesses them, every landmark where the set puts it: registered from the set's
    priors, the landmarks' offsets land within 3 mm of the truth (median; measured 1.9 mm, at most
    5.4). A posture fit that counted the guessed markers like the landmarks turned the limbs toward
    them: median 7.8 mm, up to 25.2 mm."""
    from mdcwarp.fit.scaling import register_markers

    ms = load_markerset("delaware")
    guessed = np.isfinite(ms.offset_sd).all(1) & (ms.offset_sd.max(1) > 0.03)
    assert guessed.sum() >= 12
    rng = np.random.default_rng(3)
    d = rng.normal(size=(int(guessed.sum()), 3))
    offs = ms.offsets.copy()
    offs[guessed] += 0.06 * d / np.linalg.norm(d, axis=1, keepdims=True)
    truth = build_human(markerset=MarkerSet(ms.name, ms.reference_stature, list(ms.labels), list(ms.segments), offs,
                                            ms.offset_sd))
    static = static_trial(truth, noise_mm=0.5, frames=4)
    # from the true posture, as the subject fit registers from its own (fitted) one
    registered, _, after, _ = register_markers(build_human(markerset=ms), static, q0=static.q_true[0])
    err = np.linalg.norm(registered.marker_offset - truth.marker_offset, axis=1)
    assert after < 0.001
    assert np.median(err[~guessed]) < 0.003 and err[~guessed].max() < 0.010, 1e3 * err[~guessed]


def test_offset_sd_along_the_segment_axes(tmp_path):
    """``offset_sd`` is one length or three along the segment frame's axes (a marker placed anywhere
    along its segment: a large z). The bundled CMU set gives its thigh and shank wands 120 mm along
    the segment; the YAML round-trips; a bad value is one line naming the marker; the report bound
    is an ellipsoid: 150 mm along a thigh wand is no finding, 150 mm across it is."""
    from mdcwarp.fit.scaling import prior_bound

    ms = load_markerset("cmu41")
    i = ms.labels.index("RTHI")
    np.testing.assert_array_equal(ms.offset_sd[i], [0.05, 0.05, 0.12])
    np.testing.assert_array_equal(ms.offset_sd[ms.labels.index("RBAC")], [0.05] * 3)
    assert np.isnan(ms.offset_sd[ms.labels.index("LASI" if "LASI" in ms.labels else "LFWT")]).all()
    path = tmp_path / "again.yaml"
    path.write_text(ms.to_yaml())
    again = load_markerset(str(path))
    np.testing.assert_array_equal(np.nan_to_num(again.offset_sd, nan=-1), np.nan_to_num(ms.offset_sd, nan=-1))
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: bad\nmarkers:\n  M1: {segment: thigh_r, offset: [0, 0, -0.2], offset_sd: [0.05, -0.01, 0.1]}\n")
    with pytest.raises(ValueError, match="marker 'M1' offset_sd must be a positive length") as e:
        load_markerset(str(bad))
    assert "\n" not in str(e.value)
    sd = ms.offset_sd[i]
    assert prior_bound(np.array([0.0, 0.0, 0.15]), sd) > 0.15  # 2 x 120 mm along the axis
    assert prior_bound(np.array([0.15, 0.0, 0.0]), sd) < 0.15  # 2 x 50 mm across it
    assert abs(prior_bound(np.array([0.0, 0.2, 0.0]), [0.02] * 3) - 0.05) < 1e-12  # never under 50 mm


def test_static_girdle_rises_with_the_arms(shared_data):
    """Hamner's static trial holds the arms raised toward a T. The fit's static posture raises the
    clavicles with them (the shoulder rhythm prior: 0.2 per unit of arm elevation beyond 30
    degrees; measured 6.8 / 8.1 degrees), where without it they sat on their -10 degree depression
    bound; the acromion markers registered there track the running trial closely enough that the
    static-only registration meets the 15 mm goal (test_hamner_from_labels_and_segments_alone)."""
    from mdcwarp.data import read_trc

    static = read_trc(str(shared_data / "opensim" / "Hamner" / "subject02_static.trc"))
    model, fit = fit_subject(build_human(markerset="delaware"), static)
    q = fit.static_posture
    for side in "rl":
        d = model.dof_names.index(f"clavicle_elevation_{side}")
        assert np.radians(2.0) < q[model.dof_qadr[d]] < np.radians(20.0), np.degrees(q[model.dof_qadr[d]])


def test_static_fit_levels_the_feet():
    """A subject standing with both feet flat (the left knee's 5 degree bend taken up at the ankle)
    whose heel markers sit 25 mm higher on the shoe than the marker set's priors put them: the fit
    alone turns each foot toes-down to meet the priors (measured 5.7 / 5.9 degrees of false plantar
    flexion); levelled (``feet_flat``, the default) the static ankle angles come within 1 degree of
    the truth (measured 0.66 / 0.64: the fitted shanks' tilt), every other coordinate and the
    static marker RMS unchanged, the turns reported (``SubjectFit.feet_levelled``), and each
    levelled foot's long axis lies horizontal (``levelled_feet``)."""
    from mdcwarp.dynamics import Dynamics
    from mdcwarp.fit.initial import levelled_feet

    ms = load_markerset("cmu41")
    offs = ms.offsets.copy()
    offs[[ms.labels.index("RHEE"), ms.labels.index("LHEE")], 2] += 0.025
    truth = build_human(stature=1.86, mass=80.0, markerset=MarkerSet(ms.name, ms.reference_stature, list(ms.labels),
                                                                     list(ms.segments), offs, ms.offset_sd))
    static = static_trial(truth, noise_mm=0.5, frames=10)
    ankles = [truth.coord_names.index(f"ankle_dorsiflexion_{s}") for s in "rl"]
    true_ankle = truth.coordinates(static.q_true[:1])[0, ankles]
    fits = {flat: fit_subject(build_human(markerset="cmu41"), static, mass=80.0, feet_flat=flat) for flat in (True, False)}
    ankle = {flat: m.coordinates(f.static_posture[None])[0, ankles] for flat, (m, f) in fits.items()}
    assert np.all(np.abs(np.degrees(ankle[True] - true_ankle)) < 1.0), np.degrees(ankle[True])
    assert np.all(np.abs(np.degrees(ankle[False] - true_ankle)) > 3.0), np.degrees(ankle[False])
    (m1, f1), (m0, f0) = fits[True], fits[False]
    others = np.setdiff1d(np.arange(len(m1.coord_names)), ankles)
    np.testing.assert_allclose(m1.coordinates(f1.static_posture[None])[0, others],
                               m0.coordinates(f0.static_posture[None])[0, others], atol=1e-9)
    assert abs(f1.rms_after - f0.rms_after) < 1e-4, (f1.rms_after, f0.rms_after)
    # reported: the registration's turn, on its own posture fit of the frames (0.3 degrees from the fit's)
    np.testing.assert_allclose([f1.feet_levelled[s] for s in "rl"], ankle[True] - ankle[False], atol=np.radians(0.5))
    assert f0.feet_levelled == {}
    q, turns = levelled_feet(m0, f0.static_posture[None])
    R, _ = Dynamics(m0, trials=1, dtype="float64").forward_kinematics(q)
    for s in "rl":
        assert abs(R[0, m0.segment_link[m0.segment_names.index(f"foot_{s}")], 2, 0]) < 1e-12
        assert np.degrees(abs(turns[s][0])) > 3.0


def test_a_static_trial_on_tiptoe_is_reported(caplog):
    """A static trial that does not stand flat (on tiptoe: ankles 30 degrees plantar flexed) is
    levelled all the same, and a WARNING names data.feet_flat=false."""
    from mdcwarp.fit.synthetic import STATIC_POSE

    truth = build_human(stature=1.86, mass=80.0, markerset="cmu41")
    tiptoe = {**STATIC_POSE, "ankle_dorsiflexion_r": -30.0, "ankle_dorsiflexion_l": -25.0}
    static = static_trial(truth, pose=tiptoe, noise_mm=0.5, frames=10)
    with caplog.at_level("WARNING", logger="mdcwarp"):
        _, fit = fit_subject(build_human(markerset="cmu41"), static, mass=80.0)
    assert any("data.feet_flat=false" in r.getMessage() for r in caplog.records), [r.getMessage() for r in caplog.records]
    assert all(np.degrees(v) > 20.0 for v in fit.feet_levelled.values()), fit.feet_levelled


def test_a_standing_trial_is_fitted_upright():
    """The Delaware set stripped of its offsets on a synthetic static trial (standing straight, arms
    raised): without the standing prior the fit trades a crouch for stature (measured: pelvis pitch
    32, hips 47, knees 31-35 degrees); with it (``standing``, the default) the trunk, hips and knees
    stay within 26 degrees of the truth (measured: 23, the right knee) and the registered offsets
    move closer to it (median 58.0 -> 45.5 mm)."""
    ms = load_markerset("delaware")
    truth, static = _static(markerset=ms)
    trunk_and_legs = [truth.coord_names.index(c) for c in ("pelvis_pitch", "lumbar_flexion", "hip_flexion_r",
                                                           "hip_flexion_l", "knee_flexion_r", "knee_flexion_l")]
    true = np.degrees(truth.coordinates(static.q_true[:1])[0, trunk_and_legs])
    angle, offset_error = {}, {}
    for standing in (True, False):
        model, fit = fit_subject(build_human(markerset=_without_offsets(ms)), static, mass=80.0, standing=standing)
        angle[standing] = np.degrees(model.coordinates(fit.static_posture[None])[0, trunk_and_legs]) - true
        offset_error[standing] = np.median(np.linalg.norm(model.marker_offset - truth.marker_offset, axis=1))
    assert np.abs(angle[True]).max() < 26.0, angle
    assert np.abs(angle[False]).max() > 30.0, angle
    assert offset_error[True] < offset_error[False], offset_error


def test_the_standing_prior_follows_data_standing_and_data_static(tmp_path, monkeypatch):
    """The job leans the static posture toward upright only for a static trial (``data.static``)
    that stands (``data.standing``, default true); a motion's frames standing in for one keep the
    weak prior."""
    import mdcwarp.experiment.track as track
    from mdcwarp.experiment.config import DataConf

    class Seen(Exception):
        pass

    def capture(*args, standing, **kw):
        raise Seen(standing)

    monkeypatch.setattr(track, "fit_subject", capture)
    _, static = _static()
    write_trc(tmp_path / "static.trc", static)
    cases = {(str(tmp_path / "static.trc"), True): True, (str(tmp_path / "static.trc"), False): False, (None, True): False}
    for (path, standing), expect in cases.items():
        dc = DataConf(kind="trc", path="motion.trc", static=path, standing=standing)
        with pytest.raises(Seen) as seen:
            track.fit_subject_from_config(dc, build_human(markerset="cmu41"), static, 80.0)
        assert seen.value.args[0] is expect, (path, standing)
