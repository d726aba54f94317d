"""Whole real trials reconstructed by direct marker control (skipped where ../shared/data is absent).

Both run the job's own path (Hydra config -> scaling and registration -> batch -> result), on CPU
in float32 as a user would; the thresholds sit a few millimetres above the figures measured
on 2026-12-12 (closing note of issue 5), so a regression in scaling, registration, the readers
or the controller shows up here.
"""

import numpy as np
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from conftest import ROOT
from mdcwarp.experiment import register_configs
from mdcwarp.experiment.track import build_job, make_solver


def _run(overrides):
    register_configs()
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base=None):
        cfg = OmegaConf.to_container(compose("track", overrides=overrides), resolve=True)
    models, data, trials = build_job(cfg)
    return data[0], make_solver(cfg, models, data, trials).run(progress=False)


def _check_whole(data, res, rms_mm, max_mm):
    assert res.status == ["ok"]
    assert res.q.shape[1] == data.nframes and np.isfinite(res.q).all()
    sel = res.time >= 0.5
    lev = res.controlled[0] > 0
    e = res.marker_error[0][sel][:, lev]
    rms = 1e3 * np.sqrt(np.nanmean(e ** 2))
    assert rms < rms_mm and 1e3 * np.nanmax(e) < max_mm, (rms, 1e3 * np.nanmax(e))


def test_cmu_85_02_whole_trial(shared_data):
    """CMU 85_02 (120 Hz, 41 markers, 6.7 s of fast dance with a jump): the whole trial, all
    markers in one level; measured 18.7 mm RMS, 168 mm max (the peak: RFWT landing the jump at
    4.8 s), the acromion markers (on the clavicles) 27.7 mm (LSHO) and less (RSHO); with
    three-hinge shoulders, hips and trunk and the acromions on the torso it was 24.0 mm RMS,
    124 mm max, LSHO 49 mm; the 7-level hierarchy diverges)."""
    assert (shared_data / "cmu" / "85_02.c3d").exists()
    data, res = _run(["device=cpu", "plots=false", "data=cmu_85_02", "model.markerset=cmu41",
                      "markers=full41_flat", "solver.cutoff_hz=8", "solver.dt=0.004", "gains.kp=6400", "gains.kv=80"])
    assert data.nframes == 810
    _check_whole(data, res, rms_mm=21.0, max_mm=180.0)
    sel = res.time >= 0.5
    for m in ("LSHO", "RSHO"):
        e = res.marker_error[0, sel, res.marker_names.index(m)]
        assert 1e3 * np.sqrt(np.nanmean(e ** 2)) < 31.0, m


def test_hamner_running_whole_trial(shared_data):
    """Hamner subject 02 running (60 Hz, 40 Delaware markers), scaled from the static trial, the
    offsets re-registered on the motion's first second as the published figures are;
    measured 6.2 mm RMS, 36 mm max (before the ball joints and the shoulder girdle 9.4 mm; OpenSim
    4.6 IK on the registered model: 23 mm). The arms
    stay on the anatomical branch: shoulders and elbows within their limits (+5 degrees)."""
    assert (shared_data / "opensim" / "Hamner" / "subject02_running.trc").exists()
    data, res = _run(["device=cpu", "plots=false", "data=hamner_running", "model.markerset=delaware", "data.register=motion",
                      "markers=delaware_flat", "solver.cutoff_hz=8", "solver.dt=0.004", "gains.kp=6400", "gains.kv=160"])
    _check_whole(data, res, rms_mm=9.0, max_mm=50.0)
    from mdcwarp.model import build_human

    m = build_human()
    slack = np.radians(5.0)
    for i, name in enumerate(m.coord_names):
        if name.startswith(("shoulder_", "elbow_")):
            a = res.angles[0, :, i]
            assert np.all((a > m.coord_lower[i] - slack) & (a < m.coord_upper[i] + slack)), (name, np.degrees([a.min(), a.max()]))


def test_hamner_running_ik_baseline(shared_data):
    """The per-frame IK baseline on the same scaled model and start: measured 12.7 mm RMS."""
    data, res = _run(["device=cpu", "plots=false", "data=hamner_running", "model.markerset=delaware", "data.register=motion",
                      "markers=delaware_flat", "solver=ik", "solver.cutoff_hz=8"])
    _check_whole(data, res, rms_mm=16.0, max_mm=120.0)
