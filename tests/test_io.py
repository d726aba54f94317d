"""HDF5 results: schema, h5py and xarray read-back, atomic writes."""

import h5py
import numpy as np
import pytest

from mdcwarp.control import TaskSpec
from mdcwarp.fit import tai_chi
from mdcwarp.io import SCHEMA_VERSION, read_result, write_result
from mdcwarp.model import build_human
from mdcwarp.sim import Reconstruction, Trial


@pytest.fixture(scope="module")
def result():
    model = build_human()
    data = tai_chi(duration=1.0)
    trials = [Trial(TaskSpec(), params={"kp": 400.0, "ordering": "paper"}),
              Trial(TaskSpec(levels=[["LELB", "RWRA"], ["RSHO", "LWRA"]], kp=100.0, kv=20.0),
                    params={"kp": 100.0, "ordering": "swapped"})]
    return Reconstruction(model, data, trials, device="cpu").run(progress=False)


def test_h5py_schema(result, tmp_path):
    p = write_result(tmp_path / "r.h5", result, config_yaml="gains:\n  kp: 400\n")
    with h5py.File(p, "r") as f:
        assert f.attrs["schema_version"] == SCHEMA_VERSION and f.attrs["complete"]
        assert "gains" in f.attrs["config_yaml"] and "version_warp-lang" in f.attrs
        T, F, nq = result.q.shape
        assert f["q"].shape == (T, F, nq) and f["q"].attrs["units"] == "rad | m | 1"
        assert f["qd"].shape == (T, F, len(result.dof_names)) and f["angles"].shape == (T, F, len(result.coord_names))
        assert f["marker_goal"].shape == (T, F, len(result.marker_names), 3)
        for name in ("marker_tracked", "marker_error", "dq_bound", "dq_max", "dq_min", "torque", "q_true", "angles_true"):
            assert name in f
        assert [s.decode() for s in f["status"][()]] == ["ok", "ok"]
        np.testing.assert_allclose(f["param_kp"][()], [400.0, 100.0])
    back = read_result(p)
    np.testing.assert_array_equal(back["q"], result.q)


def test_xarray_named_dimensions(result, tmp_path):
    xr = pytest.importorskip("xarray")
    p = write_result(tmp_path / "r.h5", result)
    with xr.open_dataset(p, engine="h5netcdf") as ds:
        assert ds["q"].dims == ("trial", "time", "qpos")
        assert ds["qd"].dims == ("trial", "time", "dof") and ds["torque"].dims == ("trial", "time", "dof")
        assert ds["angles"].dims == ("trial", "time", "coordinate")
        assert ds["opensim_angles"].dims == ("trial", "time", "opensim_coordinate")
        knee = ds["opensim_angles"].sel(opensim_coordinate="knee_angle_l", trial=1).values  # OpenSim: flexion < 0
        np.testing.assert_allclose(knee, -result.angles[1, :, result.coord_names.index("knee_flexion_l")], atol=1e-6)
        assert ds["marker_goal"].dims == ("trial", "time", "marker", "xyz")
        assert "param_ordering" in ds.coords and list(ds["param_ordering"].values) == ["paper", "swapped"]
        e = ds["angles"].sel(coordinate="elbow_flexion_l", trial=1).values
        np.testing.assert_allclose(e, result.angles[1, :, result.coord_names.index("elbow_flexion_l")])
        w = ds["q"].sel(qpos="shoulder_r_qw", trial=1).values  # a ball joint's quaternion, unit
        quat = ds["q"].sel(qpos=[f"shoulder_r_q{c}" for c in "wxyz"], trial=1).values
        np.testing.assert_allclose(np.linalg.norm(quat, axis=-1), 1.0, atol=1e-5)
        assert np.all(np.abs(w) <= 1.0)
        assert ds["time"].attrs["units"] == "s"


def test_failed_write_leaves_nothing(result, tmp_path, monkeypatch):
    target = tmp_path / "r.h5"

    def boom(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr("mdcwarp.io.hdf5._versions", boom)
    with pytest.raises(KeyboardInterrupt):
        write_result(target, result)
    assert list(tmp_path.iterdir()) == []


def test_incomplete_file_is_refused(tmp_path):
    p = tmp_path / "half.h5"
    with h5py.File(p, "w") as f:
        f["q"] = np.zeros(3)
    with pytest.raises(ValueError, match="not a complete"):
        read_result(p)


def test_streamed_file_equals_in_memory_file(tmp_path):
    """Frames streamed chunk by chunk (host keeps none) give the same file as an in-memory run."""
    from mdcwarp.io import ResultWriter
    from mdcwarp.sim import SimSettings

    model = build_human()
    data = tai_chi(duration=1.5)
    trials = [Trial(TaskSpec()), Trial(TaskSpec(kp=100.0, kv=20.0))]
    sim = SimSettings(chunk=16)
    full = Reconstruction(model, data, trials, device="cpu", sim=sim).run(progress=False)
    a = write_result(tmp_path / "a.h5", full)
    rec = Reconstruction(model, data, trials, device="cpu", sim=sim)
    names = {"qpos": model.q_names, "dof": model.dof_names, "coordinate": model.coord_names,
             "opensim_coordinate": rec.opensim_names}
    w = ResultWriter(tmp_path / "b.h5", rec.T, full.time, names, model.marker_names, rec.L, rec.dtype)
    meta = rec.run(progress=False, sink=w.write, keep=False)
    assert meta.q is None and meta.status == ["ok", "ok"]
    b = w.close(meta)
    with h5py.File(a, "r") as fa, h5py.File(b, "r") as fb:
        for name in ("q", "angles", "torque", "marker_goal", "marker_error", "dq_bound", "dq_max", "level_cond", "task_rank", "q_true",
                     "controlled_level", "status"):
            np.testing.assert_array_equal(fa[name][()], fb[name][()], err_msg=name)
        assert fb.attrs["complete"]


def test_gather_reads_both_schema_versions(result, tmp_path):
    """A schema-2 file (q over qpos, angles over coordinate) and a schema-1 file (q over dof, as
    written before ball joints) gather into rows with the same columns; the joint error comes
    from the angles in the first, from q in the second."""
    from mdcwarp.io.gather import gather

    (tmp_path / "new").mkdir()
    write_result(tmp_path / "new" / "results.h5", result)
    (tmp_path / "old").mkdir()
    F, M = len(result.time), len(result.marker_names)
    with h5py.File(tmp_path / "old" / "results.h5", "w") as f:  # the fields gather reads, as schema 1 had them
        f["time"] = result.time
        f["marker_error"] = np.full((1, F, M), 0.002)
        f["controlled_level"] = np.ones((1, M), np.int32)
        f["status"] = np.array(["ok"], dtype=object).astype(h5py.string_dtype())
        f["hierarchy"] = np.array(["LWRA"], dtype=object).astype(h5py.string_dtype())
        f["q"] = np.full((1, F, 3), 0.1)
        f["q_true"] = np.zeros((1, F, 3))
        f.attrs["schema_version"] = "1.0"
        f.attrs["complete"] = True
    rows, bad = gather(str(tmp_path))
    assert bad == [] and len(rows) == 3
    old = [r for r in rows if r["job"].endswith("old")][0]
    assert old["rms_all_mm"] == pytest.approx(2.0) and old["joint_rms_rad"] == pytest.approx(0.1)
    new = [r for r in rows if r["job"].endswith("new")]
    err = result.angles - result.angles_true
    sel = result.time >= 0.5
    assert new[0]["joint_rms_rad"] == pytest.approx(float(np.sqrt(np.nanmean(err[0, sel] ** 2))), rel=1e-5)


def test_task_rank_attribute_access_and_one_hierarchy_spelling(result, tmp_path):
    """xarray's attribute access reaches the rank (``ds.task_rank``; ``ds.rank`` is a method), and
    the hierarchy reads the same in the file as in summary.json."""
    xr = pytest.importorskip("xarray")
    from mdcwarp.experiment.summary import summarize

    p = write_result(tmp_path / "r.h5", result)
    with xr.open_dataset(p, engine="h5netcdf") as ds:
        assert ds.task_rank.dims == ("trial", "time")
        np.testing.assert_array_equal(ds.task_rank.values, result.rank)
        assert list(ds["hierarchy"].values) == [r["hierarchy"] for r in summarize(result)["trials"]]
        assert ds["hierarchy"].values[1] == "{LELB,RWRA}>{RSHO,LWRA}"


def test_streamed_summary_equals_in_memory_summary(result, tmp_path):
    """The summary computed back from the file (a streamed run's) equals the in-memory one,
    joint errors against the truth included."""
    from mdcwarp.experiment.summary import strict_json, summarize, summarize_file

    p = write_result(tmp_path / "r.h5", result)
    a, b = strict_json(summarize(result)), strict_json(summarize_file(p, result))
    for ra, rb in zip(a["trials"], b["trials"]):
        assert ra.keys() == rb.keys() and "joint_rms" in rb
        for k in ra:
            if isinstance(ra[k], float):
                assert rb[k] == pytest.approx(ra[k], rel=1e-5), k
            elif k == "joint_rms":
                assert rb[k] == pytest.approx(ra[k], rel=1e-4, abs=1e-6)


def test_parallel_chunk_compression_reads_back_as_hdf5_writes_it(tmp_path):
    """Chunks deflated on a thread pool and written raw (ResultWriter threads > 1) hold the same
    values as HDF5's own filters write (threads = 1): floats with NaN, integers, a last chunk
    shorter than the chunk, and a streamed write of two chunks."""
    from mdcwarp.io.hdf5 import ResultWriter

    rng = np.random.default_rng(3)
    T, F, M = 3, 300, 5  # chunks of 256 frames: the second one is partial
    names = {"qpos": [f"q{i}" for i in range(4)], "dof": ["a", "b", "c"], "coordinate": ["a", "b", "c"],
             "opensim_coordinate": ["x"]}
    arrays = {"q": rng.normal(size=(T, F, 4)).cumsum(1).astype(np.float32),
              "marker_tracked": rng.normal(size=(T, F, M, 3)).astype(np.float32),
              "rank": rng.integers(0, 9, (T, F)).astype(np.int32),
              "frame_flag": rng.integers(0, 3, (T, F)).astype(np.uint8)}
    arrays["marker_tracked"][1, 100:280] = np.nan
    out = {}
    for threads, pieces in ((1, [(0, F)]), (2, [(0, F)]), (3, [(0, 256), (256, F)])):
        path = tmp_path / f"w{threads}.h5"
        w = ResultWriter(path, T, np.arange(F) / 60.0, names, [f"m{i}" for i in range(M)], 1, threads=threads)
        for f0, f1 in pieces:
            w.write(f0, f1, {k: v[:, f0:f1] for k, v in arrays.items()})
        w.f.close()
        with h5py.File(w.tmp, "r") as f:
            out[threads] = {k: f[k][()] for k in ("q", "marker_tracked", "task_rank", "frame_flag")}
    for threads in (2, 3):
        for k, v in out[1].items():
            np.testing.assert_array_equal(out[threads][k], v, err_msg=f"{k}, {threads} threads")
    np.testing.assert_array_equal(out[1]["q"], arrays["q"])


def test_trials_of_one_recording_share_their_goals_and_truth(result, tmp_path):
    """marker_goal, q_true and angles_true are stored once per distinct trial array (a sweep over
    one recording repeats them) and read back, by h5py and xarray, exactly as the Result holds
    them; a trial whose goals differ (here: a gap) keeps its own copy."""
    import copy

    r = copy.deepcopy(result)
    r.marker_goal = np.concatenate([r.marker_goal, r.marker_goal[:1]])  # a third trial, its goals with a gap
    r.marker_goal[2, 10:20] = np.nan
    for name in ("q", "qd", "torque", "dq", "marker_tracked", "marker_error", "level_error", "level_cond",
                 "dq_bound", "dq_max", "dq_min", "rank", "angles", "opensim_angles", "frame_flag", "q_true",
                 "angles_true", "controlled", "reseats", "rate", "frames"):
        a = getattr(r, name)
        if a is not None:
            setattr(r, name, np.concatenate([a, a[:1]]))
    r.status, r.trials = r.status + r.status[:1], r.trials + r.trials[:1]
    p = write_result(tmp_path / "shared.h5", r)
    with h5py.File(p, "r") as f:
        assert f["marker_goal"].is_virtual and f["shared/marker_goal"].shape[0] == 2  # trials 0 and 1 share one copy
        assert f["shared/angles_true"].shape[0] == 1 if r.angles_true is not None else True
        np.testing.assert_array_equal(f["marker_goal"][()], r.marker_goal.astype(np.float32))
        if r.q_true is not None:
            np.testing.assert_array_equal(f["q_true"][()], r.q_true.astype(f["q_true"].dtype))
    xr = pytest.importorskip("xarray")
    with xr.open_dataset(p, engine="h5netcdf") as ds:
        assert ds["marker_goal"].dims == ("trial", "time", "marker", "xyz")
        np.testing.assert_array_equal(ds["marker_goal"].values, r.marker_goal.astype(np.float32))
