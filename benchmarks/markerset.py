"""Marker sets from labels and segments: the subject fit against known truths and on the shipped
recordings, one JSON line per case.

    python benchmarks/markerset.py [--only NAME,...]

Cases:
- ``synthetic_<set>_<priors|segments_only>[_functional]``: a static pose of a subject 1.86 m tall
  with longer thighs, a shorter torso and a longer left upper arm, 1 mm noise; the fit's stature
  and its registered offsets against the truth [mm], overall and per segment (median). With
  ``_functional`` the fit also holds the ball-joint centres of a synthetic functional trial (hip,
  trunk, head and arm circles, knee bends, 1 mm noise; ``mdcwarp.fit.functional_trial``), whose
  distance from the true joints is reported [mm] (a hinge's: of the true joint from its axis).
- ``standing_prior_<set>``: the segments-only fit with and without the standing prior
  (``fit_subject(standing=...)``) on subjects it was not chosen on: 1.62 and 1.95 m tall, thighs
  x0.97, forearms x1.03, 70 kg, in three static poses (``STATIC_POSE``; arms low at 15-20 degrees;
  the right knee, hip and trunk bent 3-5 degrees), seed 1: offset error median / p90 [mm] and
  stature [m] per case, and the means over the cases.
- ``hamner_offsets``: the bundled Delaware set and the same set stripped of its offsets, both fitted
  to subject02_static.trc; the distribution of the distance between their registered offsets [mm].
  ``_knee_axes``: the stripped set's fit also holds the knee axes of the running trial.
- ``hamner_running_<bundled|segments_only>``: the whole running trial, all 40 markers at one level,
  defaults, with the offsets from the static trial alone and re-registered on the motion's first
  second: RMS error of the controlled markers after 0.5 s [mm]. ``..._knee_axes``: the same with
  the running trial itself as ``data.functional`` (it gives the knee axes only: its hips swing too
  little), so the knee axes come from the scored data.
- ``gait_c3d_segments_only``: BMClab's Gait.c3d through ``bmc_gait`` (labels and segments only),
  ``markers=all``: RMS [mm] and the fitted stature.
- ``cmu_<trial>_halves``: the CMU trial's first and second halves each as a functional trial
  (its first 10 frames as the static one): the joints whose centres each half fits, and where both
  do, the distance between the two fits [mm] (a repeatability figure; no truth is known).
- ``hamner_running_as_functional``: the running trial as a functional trial for
  subject02_static.trc: the joints it fits centres for (none: it swings the hips too little), and,
  with the swing check off, the distance of its hip centres from those of OpenSim's registered
  model of the subject (subject02_registered.osim, placed by its pelvis markers) [mm], beside the
  static fit's own hips; needs opensim.
Real-data cases read ../shared/data and are skipped where it is absent.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
SHARED = Path(os.environ.get("MDCWARP_SHARED_DATA", ROOT.parent / "shared" / "data"))


def _commit():
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True).stdout.strip()
    except OSError:
        return ""


def _strip(ms):
    from mdcwarp.model.human import MarkerSet

    return MarkerSet(ms.name + "_segments_only", ms.reference_stature, list(ms.labels), list(ms.segments),
                     np.full_like(ms.offsets, np.nan))


def _dist(d):
    d = np.asarray(d)
    return {"median": round(float(np.median(d)), 1), "p90": round(float(np.percentile(d, 90)), 1),
            "max": round(float(d.max()), 1)}


def synthetic(setname: str, priors: bool, functional: bool = False) -> dict:
    from mdcwarp.dynamics import Dynamics
    from mdcwarp.fit import fit_subject, functional_centres, functional_trial, static_trial
    from mdcwarp.model import build_human, load_markerset

    ms = load_markerset(setname)
    truth = build_human(stature=1.86, mass=80.0, segment_scale={"thigh": 1.04, "torso": 0.95, "upper_arm_l": 1.03},
                        markerset=ms)
    static = static_trial(truth)
    t0 = time.perf_counter()
    row, centres = {}, None
    if functional:
        centres = functional_centres(truth, static, functional_trial(truth))
        origin = Dynamics(truth, trials=1, dtype="float64").segment_positions(static.q_true[:1])[0]
        def off(c):  # a hinge's centre: the true joint's distance from its axis
            d = origin[truth.segment_names.index(c.segment)] - c.position
            return round(1e3 * float(np.linalg.norm(d if c.axis is None else d - (d @ c.axis) * c.axis)), 1)

        row["centre_error_mm"] = {c.segment: off(c) for c in centres}
    model, fit = fit_subject(build_human(markerset=ms if priors else _strip(ms)), static, mass=80.0, centres=centres)
    err = 1e3 * np.linalg.norm(model.marker_offset - truth.marker_offset, axis=1)
    segs = np.array(ms.segments)
    by_segment = {g: round(float(np.median(err[segs == g])), 1) for g in dict.fromkeys(ms.segments)}
    return {"stature_m": round(fit.stature, 4), "stature_true_m": 1.86, "offset_error_mm": _dist(err),
            "offset_error_by_segment_mm": by_segment, **row,
            "thigh_r": fit.segment_scale["thigh_r"], "torso": fit.segment_scale["torso"],
            "fit_s": round(time.perf_counter() - t0, 2)}


def standing_prior(setname: str) -> dict:
    from mdcwarp.fit import fit_subject, static_trial
    from mdcwarp.fit.synthetic import STATIC_POSE
    from mdcwarp.model import build_human, load_markerset

    ms = load_markerset(setname)
    poses = {"t_pose": STATIC_POSE,
             "arms_low": {**STATIC_POSE, "shoulder_abduction_r": 20.0, "shoulder_abduction_l": 15.0,
                          "clavicle_elevation_r": 0.0, "clavicle_elevation_l": 0.0},
             "bent_right_leg": {**STATIC_POSE, "knee_flexion_r": 5.0, "hip_flexion_r": 3.0, "ankle_dorsiflexion_r": 5.0,
                                "lumbar_flexion": 5.0}}
    rows, mean = {}, {"with": [], "without": []}
    for stature in (1.62, 1.95):
        truth = build_human(stature=stature, mass=70.0, segment_scale={"thigh": 0.97, "forearm": 1.03}, markerset=ms)
        for pose_name, pose in poses.items():
            static = static_trial(truth, pose=pose, seed=1)
            row = {}
            for label, standing in (("without", False), ("with", True)):
                model, fit = fit_subject(build_human(markerset=_strip(ms)), static, mass=70.0, standing=standing)
                err = 1e3 * np.linalg.norm(model.marker_offset - truth.marker_offset, axis=1)
                row[label] = [round(float(np.median(err)), 1), round(float(np.percentile(err, 90)), 1), round(fit.stature, 3)]
                mean[label].append(row[label][:2])
            rows[f"{stature}_{pose_name}"] = row
    return {"cases": rows, "mean_median_p90_mm": {k: np.round(np.mean(v, axis=0), 1).tolist() for k, v in mean.items()}}


def hamner_offsets(running_as_functional: bool = False) -> dict:
    from mdcwarp.data import read_markers
    from mdcwarp.fit import fit_subject, functional_centres
    from mdcwarp.model import build_human, load_markerset

    static = read_markers(str(SHARED / "opensim" / "Hamner" / "subject02_static.trc"))
    ms = load_markerset("delaware")
    centres = None
    if running_as_functional:
        running = read_markers(str(SHARED / "opensim" / "Hamner" / "subject02_running.trc"))
        centres = functional_centres(build_human(markerset=ms), static, running)
    mb, fb = fit_subject(build_human(markerset=ms), static)
    mf, ff = fit_subject(build_human(markerset=_strip(ms)), static, centres=centres)
    d = [1e3 * np.linalg.norm(mb.marker_offset[mb.marker_names.index(m)] - mf.marker_offset[mf.marker_names.index(m)])
         for m in fb.registered]
    return {"offset_distance_mm": _dist(d), "stature_bundled_m": round(fb.stature, 3),
            "stature_segments_only_m": round(ff.stature, 3)}


def cmu_halves(trial: str) -> dict:
    from mdcwarp.data import read_markers
    from mdcwarp.fit import functional_centres
    from mdcwarp.model import build_human

    d = read_markers(str(SHARED / "cmu" / f"{trial}.c3d"))
    model = build_human(markerset="cmu41")
    static = d.select(d.labels, frames=slice(0, 10))
    half = d.nframes // 2
    a, b = ({c.segment: c for c in functional_centres(model, static, d.select(d.labels, frames=sl))}
            for sl in (slice(0, half), slice(half, d.nframes)))
    return {"frames": d.nframes, "joints_first_half": sorted(a), "joints_second_half": sorted(b),
            "halves_distance_mm": {s: round(1e3 * float(np.linalg.norm(a[s].position - b[s].position)), 1) for s in a if s in b},
            "swing_deg": {s: [round(a[s].swing_deg), round(b[s].swing_deg)] for s in a if s in b}}


def hamner_running_as_functional() -> dict:
    import opensim

    from mdcwarp.data import read_markers
    from mdcwarp.dynamics import Dynamics
    from mdcwarp.fit import fit_subject, functional_centres
    from mdcwarp.fit.functional import rigid_transforms
    from mdcwarp.model import build_human

    folder = SHARED / "opensim" / "Hamner"
    static = read_markers(str(folder / "subject02_static.trc"))
    running = read_markers(str(folder / "subject02_running.trc"))
    osim = opensim.Model(str(folder / "subject02_registered.osim"))
    state = osim.initSystem()
    pelvis = ["R.ASIS", "L.ASIS", "V.Sacral"]
    P = np.array([osim.getMarkerSet().get(m).getLocationInGround(state).to_numpy() for m in pelvis])
    R, t, _ = rigid_transforms(P, np.nanmean(static.xyz[:, static.index(pelvis)], axis=0)[None])
    hips = {seg: R[0] @ osim.getJointSet().get(j).getChildFrame().getPositionInGround(state).to_numpy() + t[0]
            for seg, j in (("thigh_r", "hip_r"), ("thigh_l", "hip_l"))}
    model = build_human(markerset="delaware")
    accepted = [c.segment for c in functional_centres(model, static, running)]
    unchecked = {c.segment: c for c in functional_centres(model, static, running, min_swing_deg=0.0)}
    fitted, fit = fit_subject(model, static)
    origin = Dynamics(fitted, trials=1, dtype="float64").segment_positions(fit.static_posture[None])[0]
    dist = lambda x, s: round(1e3 * float(np.linalg.norm(x - hips[s])), 1)  # noqa: E731
    return {"joints_fitted": accepted,
            "unchecked_hip_swing_deg": {s: round(c.swing_deg, 1) for s, c in unchecked.items() if s in hips},
            "unchecked_hip_sd_mm": {s: round(1e3 * c.sd, 2) for s, c in unchecked.items() if s in hips},
            "unchecked_hips_to_opensim_mm": {s: dist(c.position, s) for s, c in unchecked.items() if s in hips},
            "static_fit_hips_to_opensim_mm": {s: dist(origin[fitted.segment_names.index(s)], s) for s in hips}}


def _job(overrides):
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    from mdcwarp.experiment import register_configs
    from mdcwarp.experiment.track import build_job

    register_configs()
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base=None):
        cfg = OmegaConf.to_container(compose("track", overrides=["device=cpu", "plots=false"] + overrides), resolve=True)
    record = {}
    models, data, trials = build_job(cfg, record)
    return cfg, models, data, trials, record


def _rms(res):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        e = res.marker_error[:, res.time >= 0.5][:, :, res.controlled[0] > 0]
        return [round(float(v), 2) for v in 1e3 * np.sqrt(np.nanmean(e ** 2, axis=(1, 2)))]


def hamner_running(segments_only: bool, tmp: Path, running_as_functional: bool = False) -> dict:
    from mdcwarp.experiment.track import make_solver
    from mdcwarp.fit import register_markers
    from mdcwarp.model import load_markerset
    from mdcwarp.sim.settings import Trial

    path = "delaware"
    if segments_only:
        path = str(tmp / "delaware_segments_only.yaml")
        Path(path).write_text(_strip(load_markerset("delaware")).to_yaml())
    functional = [f"data.functional={SHARED / 'opensim' / 'Hamner' / 'subject02_running.trc'}"] if running_as_functional else []
    cfg, models, data, trials, record = _job(["data=hamner_running", f"model.markerset={path}", "markers=delaware_flat"] + functional)
    first = data[0].select(data[0].labels, frames=slice(0, int(data[0].rate)))
    moved, _, _, _ = register_markers(models[0], first)
    res = make_solver(cfg, [models[0], moved], data, [trials[0], Trial(trials[0].tasks, model=1)]).run(progress=False)
    static, motion = _rms(res)
    return {"rms_static_registration_mm": static, "rms_motion_registration_mm": motion, "status": res.status,
            "stature_m": round(record["stature_m"], 3), "functional_centres_mm": record["functional_centres"]}


def gait_c3d() -> dict:
    from mdcwarp.experiment.track import make_solver

    cfg, models, data, trials, record = _job(["data=c3d", f"data.path={SHARED / 'bmc' / 'Gait.c3d'}",
                                             "model.markerset=bmc_gait", "markers=all"])
    res = make_solver(cfg, models, data, trials).run(progress=False)
    return {"rms_mm": _rms(res)[0], "status": res.status, "frames": data[0].nframes, "stature_m": round(record["stature_m"], 3),
            "fitted_on": record["offsets_fitted_on"], "warnings": record["warnings"]}


def main():
    import tempfile

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--only", default="", help="comma-separated case names")
    args = ap.parse_args()
    tmp = Path(tempfile.mkdtemp())
    cases = {f"synthetic_{s}_{'priors' if p else 'segments_only'}{'_functional' if f else ''}": (lambda s=s, p=p, f=f: synthetic(s, p, f))
             for s in ("cmu41", "delaware") for p in (True, False) for f in (False, True)}
    cases.update({f"standing_prior_{s}": (lambda s=s: standing_prior(s)) for s in ("cmu41", "delaware")})
    real = {"hamner_offsets": hamner_offsets, "hamner_offsets_knee_axes": lambda: hamner_offsets(True),
            "hamner_running_bundled": lambda: hamner_running(False, tmp),
            "hamner_running_segments_only": lambda: hamner_running(True, tmp),
            "hamner_running_bundled_knee_axes": lambda: hamner_running(False, tmp, True),
            "hamner_running_segments_only_knee_axes": lambda: hamner_running(True, tmp, True),
            "gait_c3d_segments_only": gait_c3d,
            "cmu_85_02_halves": lambda: cmu_halves("85_02"), "cmu_135_02_halves": lambda: cmu_halves("135_02"),
            "hamner_running_as_functional": hamner_running_as_functional}
    cases.update(real)
    only = [x for x in args.only.split(",") if x]
    for name, fn in cases.items():
        if only and name not in only:
            continue
        if name in real and not SHARED.is_dir():
            print(json.dumps({"case": name, "skipped": f"{SHARED} is absent"}))
            continue
        t0 = time.perf_counter()
        row = {"case": name, **fn(), "wall_s": round(time.perf_counter() - t0, 1), "commit": _commit(), "device": "cpu"}
        print(json.dumps(row), flush=True)


if __name__ == "__main__":
    main()
