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


if __name__ == "__main__":
    main()
