"""Joint angles against OpenSim's inverse kinematics on the shipped Hamner running trial.

Reconstructs the trial as the README does (scaled and registered model, 40 Delaware markers at
one level), writes the angles in OpenSim's conventions (``mdcwarp.model.opensim_coordinates``),
runs OpenSim 4.6's IK (the optional ``opensim`` package) on the registered OpenSim model of the
same subject, and prints one JSON line per coordinate: the RMS difference [deg] over the frames
after 0.5 s, that difference less its mean, and the two means (an offset between the models' segment
frames shows there).
``--trial static`` tracks the static trial instead (both sides on the frames the offsets were
registered on): an offset that is already there comes from the two fits' static postures, not
from the motion.

    python benchmarks/opensim_angles.py [--data ../shared/data/opensim/Hamner] [--out /tmp/opensim_angles]
        [--trial running|static] [--set OVERRIDE ...]
"""

import argparse
import json
import logging
import os
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default=str(ROOT.parent / "shared" / "data" / "opensim" / "Hamner"))
    ap.add_argument("--out", default="/tmp/opensim_angles")
    ap.add_argument("--trial", choices=["running", "static"], default="running",
                    help="the trial both sides track (static: the one the offsets are registered on)")
    ap.add_argument("--set", nargs="*", default=[], metavar="OVERRIDE",
                    help="Hydra overrides added to the job, e.g. data.functional=FILE (printed with each row)")
    a = ap.parse_args()
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    from mdcwarp.experiment import register_configs
    from mdcwarp.experiment.opensim_ik import opensim_available, read_sto, run_opensim_ik
    from mdcwarp.experiment.track import build_job, make_solver
    from mdcwarp.model.opensim_coordinates import opensim_angles

    if not opensim_available():
        sys.exit("opensim is not installed: pip install opensim (4.6) to compare with OpenSim's IK")
    logging.basicConfig(level=logging.WARNING)
    register_configs()
    trc = os.path.join(a.data, f"subject02_{a.trial}.trc")
    ov = ["device=cpu", "plots=false", "data=hamner_running", "model.markerset=delaware", "markers=delaware_flat",
          "solver.cutoff_hz=8", "solver.dt=0.004", "gains.kp=6400", "gains.kv=160", f"data.path={trc}"] + a.set
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base=None):
        cfg = OmegaConf.to_container(compose("track", overrides=ov), resolve=True)
    models, data, trials = build_job(cfg)
    res = make_solver(cfg, models, data, trials).run(progress=False)
    names, ours = opensim_angles(models[0], res.q[0].astype(np.float64))
    ik = run_opensim_ik(os.path.join(a.data, "subject02_registered.osim"), trc, a.out, markers=data[0].labels)
    cols, vals = read_sto(ik["mot"])
    t_os = vals[:, 0] - vals[0, 0]
    sel = res.time >= 0.5
    # OpenSim's frame nearest each recorded time: the TRC's time column is rounded to the
    # millisecond (0.017, 0.033, 0.05, ...), so a frame's time can lie either side of ours
    idx = np.abs(t_os[None, :] - res.time[sel][:, None]).argmin(axis=1)
    for k, n in enumerate(names):
        if n not in cols or n in ("pelvis_tx", "pelvis_ty", "pelvis_tz"):  # other pelvis origins
            continue
        theirs = vals[idx, cols.index(n)]  # degrees (inDegrees=yes)
        mine = np.degrees(ours[sel, k])
        d = mine - theirs
        print(json.dumps({"bench": "opensim_angles", "trial": a.trial, "coordinate": n, "rms_diff_deg": float(np.sqrt(np.mean(d ** 2))),
                          "rms_diff_less_mean_deg": float(np.std(d)),
                          "mean_mdcwarp_deg": float(mine.mean()), "mean_opensim_deg": float(theirs.mean()),
                          "frames": int(sel.sum()), "overrides": a.set}))
    print(json.dumps({"bench": "opensim_angles", "trial": a.trial, "opensim_marker_rms_mm": ik["rms_mm"], "overrides": a.set}))
    if a.trial == "static":  # how each side stands: an ankle angle is the foot's pitch plus the shank's tilt
        from mdcwarp.dynamics import Dynamics

        m = models[0]
        q = res.q[0][sel].astype(np.float64)
        R, _ = Dynamics(m, trials=len(q), dtype="float64").forward_kinematics(q)
        p = Dynamics(m, trials=len(q), dtype="float64").segment_positions(q)
        for side in ("r", "l"):
            foot, shank = m.segment_names.index(f"foot_{side}"), m.segment_names.index(f"shank_{side}")
            ours = _pitch_and_tilt(R[:, m.segment_link[foot], :, 0], p[:, shank] - p[:, foot], up=2)
            theirs = _opensim_pitch_and_tilt(os.path.join(a.data, "subject02_registered.osim"), cols, vals[idx[::10]], side)
            print(json.dumps({"bench": "opensim_angles", "trial": a.trial, "side": side,
                              "foot_pitch_deg": {"mdcwarp": ours[0], "opensim": theirs[0]},
                              "shank_forward_tilt_deg": {"mdcwarp": ours[1], "opensim": theirs[1]}, "overrides": a.set}))


def _pitch_and_tilt(foot_axis: np.ndarray, shank: np.ndarray, up: int) -> tuple[float, float]:
    """Median foot pitch [deg] (its long axis above the horizontal: toes up) and the shank's forward
    tilt [deg] (ankle-to-knee vector toward the toes) over frames of (F, 3) foot axes and shank vectors."""
    vert = np.eye(3)[up]
    ahead = foot_axis - np.einsum("fi,i->f", foot_axis, vert)[:, None] * vert
    ahead /= np.linalg.norm(ahead, axis=1, keepdims=True)
    pitch = np.arctan2(foot_axis @ vert, np.einsum("fi,fi->f", foot_axis, ahead))
    tilt = np.arctan2(np.einsum("fi,fi->f", shank, ahead), shank @ vert)
    return float(np.degrees(np.median(pitch))), float(np.degrees(np.median(tilt)))


def _opensim_pitch_and_tilt(osim_path: str, cols: list, rows: np.ndarray, side: str) -> tuple[float, float]:
    """The same for OpenSim's model in its IK postures ``rows`` (columns ``cols``, degrees)."""
    import opensim  # noqa: PLC0415 (optional)

    model = opensim.Model(osim_path)
    state = model.initSystem()
    coords = model.getCoordinateSet()
    calcn = model.getBodySet().get(f"calcn_{side}")
    knee, ankle = model.getJointSet().get(f"knee_{side}"), model.getJointSet().get(f"ankle_{side}")
    axes, shanks = [], []
    for row in rows:
        for i in range(coords.getSize()):
            c = coords.get(i)
            if c.getName() in cols:
                v = row[cols.index(c.getName())]
                c.setValue(state, np.radians(v) if c.getMotionType() == 1 else v, False)  # 1: rotational
        model.realizePosition(state)
        rot = calcn.getTransformInGround(state).R().asMat33()
        axes.append([rot.get(i, 0) for i in range(3)])
        shanks.append(knee.getChildFrame().getPositionInGround(state).to_numpy()
                      - ankle.getParentFrame().getPositionInGround(state).to_numpy())
    return _pitch_and_tilt(np.array(axes), np.array(shanks), up=1)


if __name__ == "__main__":
    main()
