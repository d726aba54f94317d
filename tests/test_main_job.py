"""The main job end to end (subprocess, as a newcomer runs it) and its Hydra configuration."""

import subprocess
import sys

import h5py
import numpy as np
from hydra import compose, initialize_config_dir

from conftest import ROOT

TRACK = str(ROOT / "experiments" / "track.py")


def test_compose_default_config():
    from mdcwarp.experiment import register_configs

    register_configs()
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base=None):
        cfg = compose("track")
        assert cfg.markers.levels == [["RSHO", "LWRA"], ["LELB", "RWRA"]]
        assert cfg.data.kind == "tai_chi" and cfg.solver.dt == 0.001
        cfg2 = compose("track", overrides=["markers=full41", "gains.kp=900"])
        assert len(cfg2.markers.levels) == 7 and cfg2.gains.kp == 900


def test_main_job_runs_and_writes_results(tmp_path):
    out = tmp_path / "run"
    r = subprocess.run([sys.executable, TRACK, "device=cpu", "data.duration=2", f"hydra.run.dir={out}"],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    for name in ("results.h5", "summary.json", "fig2_joint_angles_trial0.png", "fig3_markers_trial0.pdf",
                 "fig4_errors_trial0.png"):
        assert (out / name).exists(), name
    with h5py.File(out / "results.h5", "r") as f:
        assert f.attrs["complete"]
        assert "RSHO" in f.attrs["config_yaml"]
        err = f["marker_error"][0, 30:]
        lev = f["controlled_level"][0]
        assert np.nanmax(err[:, lev > 0]) < 2e-3
    assert "frames/s" in r.stderr + r.stdout  # progress lines
    header = (out / "motion_trial0.mot").read_text().splitlines()
    cols = header[header.index("endheader") + 1].split("\t")  # OpenSim's coordinate names
    assert {"pelvis_tilt", "hip_adduction_r", "knee_angle_l", "arm_flex_r", "pro_sup_l"} <= set(cols)


