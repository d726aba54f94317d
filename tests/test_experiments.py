"""Experiments: structured configs, sweeps as one batch, multirun with joblib and submitit_local,
gathering, and what an interrupted job leaves behind."""

import os
import re
import signal
import subprocess
import sys
import time

import h5py
import numpy as np
import pytest
import yaml
from hydra import compose, initialize_config_dir

from conftest import ROOT
from mdcwarp._warp import available_cores
from mdcwarp.experiment import build_job, expand_trials, ordered_partitions, register_configs
from mdcwarp.io import gather

TRACK = str(ROOT / "experiments" / "track.py")
GATHER = str(ROOT / "experiments" / "gather.py")
TINY = ["device=cpu", "data.duration=0.5", "plots=false", "solver.settle=0.1"]


def _compose(overrides=()):
    register_configs()
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base=None):
        return compose("track", overrides=list(overrides))


def test_sweeps_expand_into_one_batch():
    from omegaconf import OmegaConf

    cfg = OmegaConf.to_container(_compose(["+sweep=gains"]), resolve=True)
    models, data, trials = build_job(cfg)
    assert len(trials) == 64 and len(models) == 1 and len(data) == 1
    assert {(t.params["kp"], t.params["kv"]) for t in trials} == {(a, b) for a in cfg["sweep"]["kp"] for b in cfg["sweep"]["kv"]}
    cfg = OmegaConf.to_container(_compose(["+sweep=ordering"]), resolve=True)
    _, _, trials = build_job(cfg)
    assert len(trials) == 75 == len(ordered_partitions(["a", "b", "c", "d"]))
    assert len({t.params["hierarchy"] for t in trials}) == 75
    cfg = OmegaConf.to_container(_compose(["+sweep=scaling", "data.duration=0.2"]), resolve=True)
    models, data, trials = build_job(cfg)
    assert len(trials) == 15 and len(models) == 15
    assert sorted({round(m.stature, 4) for m in models}) == [round(1.741 * s, 4) for s in (0.9, 0.95, 1.0, 1.05, 1.1)]
    t, _, _ = expand_trials([["A", "B"], ["C"]], {}, {"orderings": "permutations", "kp": [1.0, 2.0]})
    assert len(t) == 4


def _gpu_present() -> bool:
    from conftest import devices

    return len(devices()) > 1


@pytest.mark.parametrize("overrides,message", [
    (["gains.kpp=3"], "kpp"), (["+gains.kpp=3"], "kpp"), (["model.stature=tall"], "stature"), (["devcie=cpu"], "devcie"), (["markers.levels=[[RSHO,NOSE]]"], "NOSE"), (["gains.kv=-3"], "kv"),
    (["data=c3d", "data.path=/no/such/file.c3d"], "/no/such/file.c3d: no such file"),
    (["data=c3d", "data.path={not_c3d}"], "not a C3D file"), (["data=nosuch"], "data/nosuch"),
    (["device=cuda"], "no CUDA device is available"),
    (["solver.joint_limits=forarm"], "solver.joint_limits='forarm': use one of none, forearm, limbs, all"),
])
def test_user_error_is_one_line_and_exit_2(tmp_path, overrides, message):
    """A user error (bad key, value, marker, file, device, group option) prints one line starting
    with 'error:', no traceback, exits with status 2 and leaves no result behind."""
    if overrides == ["device=cuda"] and _gpu_present():
        pytest.skip("a GPU is present: device=cuda is not an error here")
    fake = tmp_path / "fake.c3d"
    fake.write_text("this is not a c3d file\n" * 50)
    args = [o.format(not_c3d=fake) for o in overrides]
    r = subprocess.run([sys.executable, TRACK, "data.duration=0.3", "plots=false", *args, f"hydra.run.dir={tmp_path}"],
                       capture_output=True, text=True, timeout=300)
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert r.returncode == 2, r.stderr[-2000:]
    assert len(lines) == 1 and lines[0].startswith("error: ") and message in lines[0], lines
    assert "Traceback" not in r.stderr + r.stdout
    assert not (tmp_path / "results.h5").exists() and not (tmp_path / "summary.json").exists()


@pytest.mark.parametrize("key, value, message", [
    ("dt", 0.0, "solver.dt must be a positive step"), ("sr_damp", -1.0, "solver.sr_damp=-1.0 must be finite"),
    ("posture_metric", "euclid", "solver.posture_metric='euclid': use one of"), ("max_reseats", -2, "solver.max_reseats=-2"),
])
def test_solver_settings_are_checked_under_the_names_the_job_uses(key, value, message):
    """The job checks the solver group before it reads data, naming a bad setting as the user wrote
    it (the library's own messages say sim. or controller.); the IK baseline is not checked here."""
    from mdcwarp.experiment.config import SolverConf, check_solver_settings

    check_solver_settings(SolverConf())
    with pytest.raises(ValueError, match=re.escape(message)):
        check_solver_settings(SolverConf(**{key: value}))
    check_solver_settings(SolverConf(name="ik", **{key: value}))


def test_blas_threads_hold_a_job_to_its_share():
    """``blas_threads(n)``, which a multirun job runs in with its share of the cores, holds numpy's
    and scipy's BLAS to n threads inside and gives back the count they had after; None changes
    nothing."""
    import scipy.linalg  # noqa: F401 (scipy's BLAS loaded beside numpy's)
    from threadpoolctl import threadpool_info, threadpool_limits

    from mdcwarp.experiment.cli import blas_threads

    def counts():
        return [i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"]

    with threadpool_limits(limits=2, user_api="blas"):  # numpy's and scipy's at 2 (a single-threaded build stays at 1)
        outer = counts()
        assert max(outer) == 2
        with blas_threads(1):
            assert all(c == 1 for c in counts())
        assert counts() == outer
        with blas_threads(None):
            assert counts() == outer


@pytest.mark.parametrize("launcher", ["local", "local_submitit"])
def test_two_job_multirun_and_gather(tmp_path, launcher):
    out = tmp_path / "mr"
    r = subprocess.run([sys.executable, TRACK, "--multirun", f"hydra/launcher={launcher}", *TINY, "gains.kp=100,400",
                        f"hydra.sweep.dir={out}"], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    for k in (0, 1):  # the parallel jobs' log lines carry their job number
        assert f"job {k}: setting up" in (out / str(k) / "track.log").read_text()
    files = sorted(out.rglob("results.h5"))
    assert len(files) == 2
    kp = []
    # jobs running at once share the cores: joblib's n_jobs=2 halves them, submitit gives cpus_per_task=1
    share = max(1, available_cores() // 2) if launcher == "local" else 1
    for f in files:
        with h5py.File(f, "r") as h:
            assert h.attrs["complete"]
            kp.append(float(h.attrs["overrides"].split("gains.kp=")[1].split()[0]))
            assert yaml.safe_load(h.attrs["config_yaml"])["solver"]["threads"] == share
    assert sorted(kp) == [100.0, 400.0]
    g = subprocess.run([sys.executable, GATHER, str(out)], capture_output=True, text=True, timeout=300)
    assert g.returncode == 0, g.stderr
    assert (out / "gathered.csv").exists()
    with h5py.File(out / "gathered.h5", "r") as h:
        assert sorted(h["gains.kp"][()].tolist()) == [100.0, 400.0]
        assert np.all(h["rms_controlled_mm"][()] < 1.0)
    xr = pytest.importorskip("xarray")
    with xr.open_dataset(files[0], engine="h5netcdf") as ds:
        assert ds["marker_error"].dims == ("trial", "time", "marker")


def test_killed_job_leaves_nothing_complete(tmp_path):
    out = tmp_path / "killed"
    p = subprocess.Popen([sys.executable, TRACK, "device=cpu", "data.duration=30", "plots=false",
                          f"hydra.run.dir={out}"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                         start_new_session=True)
    t0 = time.time()
    seen = ""
    while time.time() - t0 < 120:
        line = p.stdout.readline()
        seen += line
        if "frames 256/" in line:  # it is stepping: kill it mid-run
            break
    os.killpg(p.pid, signal.SIGKILL)
    p.wait(timeout=30)
    assert "frames 256/" in seen, seen[-2000:]
    (out / "fake.h5.partial").write_bytes(b"half a file")
    rows, incomplete = gather(str(out))
    assert rows == []
    assert any(f.name.endswith(".partial") for f in incomplete)


def test_gather_counts_a_job_only_when_its_summary_exists(tmp_path):
    """A job folder (Hydra's ``.hydra/``) whose results file is complete but whose summary.json, the
    job's last file, is missing was killed after the results: gather skips and reports it. Its
    own table (gathered.h5) is neither a result nor an interrupted job on the next run."""
    from mdcwarp import Reconstruction, Trial, build_human, tai_chi, write_result
    from mdcwarp.io.gather import write_table

    result = Reconstruction(build_human(), tai_chi(duration=0.3), [Trial()], device="cpu").run(progress=False)
    for name, done in (("job0", True), ("job1", False)):
        d = tmp_path / name
        (d / ".hydra").mkdir(parents=True)
        write_result(str(d / "results.h5"), result)
        if done:
            (d / "summary.json").write_text("{}")
    rows, incomplete = gather(str(tmp_path))
    assert [r["job"] for r in rows] == [str(tmp_path / "job0")]  # a 0.3 s trial: metrics empty, the row is there
    assert [p.parent.name for p in incomplete] == ["job1"]
    write_table(rows, str(tmp_path / "gathered"))
    rows2, incomplete2 = gather(str(tmp_path))
    assert len(rows2) == len(rows) and [p.parent.name for p in incomplete2] == ["job1"]


@pytest.mark.parametrize("stage", ["results", "figures", "motion file"])
def test_job_failing_at_each_writing_stage_is_not_counted(tmp_path, monkeypatch, stage):
    """A job that dies while writing its results, its figures or its motion file leaves no
    summary.json, so gather does not count it; one that dies in the results leaves no file at all."""
    import mdcwarp.experiment.track as track
    import mdcwarp.io.hdf5 as hdf5
    import mdcwarp.io.opensim as opensim
    import mdcwarp.plot.figures as figures

    def die(*a, **k):
        raise RuntimeError(f"killed while writing the {stage}")

    if stage == "results":
        monkeypatch.setattr(hdf5.ResultWriter, "close", die)
    elif stage == "figures":
        monkeypatch.setattr(figures, "paper_figures", die)
    else:
        monkeypatch.setattr(opensim, "write_mot", die)
    out = tmp_path / "job"
    (out / ".hydra").mkdir(parents=True)  # a Hydra job folder
    with pytest.raises(RuntimeError, match="killed"):
        track.run_track({"device": "cpu", "data": {"duration": 0.6}, "plots": stage != "motion file"}, str(out))
    assert not (out / "summary.json").exists() and not list(out.glob("*.partial"))
    rows, incomplete = gather(str(tmp_path))
    assert rows == []
    assert [p.name for p in incomplete] == ([] if stage == "results" else ["results.h5"])


def test_stick_figure_animation(tmp_path):
    from mdcwarp.control import TaskSpec
    from mdcwarp.dynamics import Dynamics
    from mdcwarp.fit import tai_chi
    from mdcwarp.model import build_human
    from mdcwarp.plot.animate import animate_trial, animation_frames
    from mdcwarp.sim import Reconstruction, Trial

    model = build_human()
    res = Reconstruction(model, tai_chi(duration=1.0), [Trial(TaskSpec())], device="cpu").run(progress=False)
    frames = animation_frames(res, 0, fps=10.0)
    seg = Dynamics(model, trials=len(frames), dtype="float64", device="cpu").segment_positions(res.q[0, frames])
    p = animate_trial(res, frames, seg, model.segment_parent, str(tmp_path / "motion.gif"), fps=10.0)
    data = open(p, "rb").read()
    assert data[:6] in (b"GIF89a", b"GIF87a") and len(data) > 10_000


@pytest.mark.parametrize("cores,launcher,share", [
    (16, {"n_jobs": 4}, 4), (16, {"n_jobs": -1}, 1), (16, {"n_jobs": -2}, 1), (16, {"n_jobs": 3}, 5),
    (2, {"n_jobs": 8}, 1), (16, {"cpus_per_task": 4}, 4), (2, {"cpus_per_task": 4}, 2), (8, {}, None),
])
def test_parallel_jobs_share_the_cores(cores, launcher, share):
    from mdcwarp.experiment.cli import threads_share

    assert threads_share(cores, launcher) == share
