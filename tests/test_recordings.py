"""Several recordings in one job (data.paths): which files, which static trial, which hierarchy;
one batch per marker set and capture rate; per-trial results the same as one job per recording."""

import json

import h5py
import numpy as np
import pytest

from conftest import write_trc
from mdcwarp.experiment.recordings import hierarchy_levels, match_static, recordings_from_config
from mdcwarp.experiment.track import job_config, run_track
from mdcwarp.fit import tai_chi
from mdcwarp.io import gather


def _touch(folder, *names):
    for n in names:
        p = folder / n
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text("")
    return folder


def test_patterns_statics_and_entries(tmp_path):
    _touch(tmp_path, "s01/walk.trc", "s01/run.trc", "s01/s01_static.trc", "s02/walk.trc", "s02/static.trc")
    cfg = job_config({"data": {"kind": "trc", "paths": [str(tmp_path / "s*" / "*.trc")],
                               "static": str(tmp_path / "s*" / "*static*.trc")}})
    recs = recordings_from_config(cfg)
    # static trials that the pattern also matches are fitted on, not tracked
    assert [r.label for r in recs] == ["run", "s01/walk", "s02/walk"]
    assert [r.data.static.split("/")[-1] for r in recs] == ["s01_static.trc", "s01_static.trc", "static.trc"]
    assert all(r.data.kind == "trc" and r.data.paths is None and r.markerset == "cmu41" for r in recs)
    # an entry's own settings win over the job's
    cfg = job_config({"data": {"kind": "c3d", "static": str(tmp_path / "s02" / "static.trc"), "paths": [
        str(tmp_path / "s01" / "walk.trc"),
        {"path": str(tmp_path / "s01" / "run.trc"), "markerset": "delaware", "markers": "delaware_flat", "up": "z",
         "static": str(tmp_path / "s01" / "s01_static.trc"), "functional": str(tmp_path / "s01" / "circles.trc"),
         "feet_flat": False}]}})
    a, b = recordings_from_config(cfg)
    assert a.data.static.endswith("s02/static.trc") and a.levels == [["RSHO", "LWRA"], ["LELB", "RWRA"]]
    assert b.markerset == "delaware" and b.data.up == "z" and b.data.static.endswith("s01_static.trc")
    assert a.data.functional is None and b.data.functional.endswith("s01/circles.trc")
    assert a.data.feet_flat is True and b.data.feet_flat is False
    assert b.levels == hierarchy_levels("delaware_flat") and len(b.levels) == 1 and "R.Acromium" in b.levels[0]


def test_static_matching_by_folder_then_name(tmp_path):
    _touch(tmp_path, "a/subject02_static.trc", "a/subject03_static.trc", "b/x_static.trc")
    st = [str(p) for p in sorted(tmp_path.rglob("*static.trc"))]
    assert match_static(str(tmp_path / "a" / "subject03_running.trc"), st).endswith("subject03_static.trc")
    assert match_static(str(tmp_path / "b" / "walk.trc"), st).endswith("x_static.trc")
    with pytest.raises(ValueError, match="folder"):
        match_static(str(tmp_path / "c" / "walk.trc"), st)
    with pytest.raises(ValueError, match="equally well"):
        match_static(str(tmp_path / "a" / "other.trc"), st[:2])


@pytest.mark.parametrize("data,match", [
    ({"kind": "tai_chi", "paths": ["x.trc"]}, "add data=c3d or data=trc"),
    ({"kind": "trc", "path": "x.trc", "paths": ["y.trc"]}, "not both"),
    ({"kind": "trc", "paths": ["/nowhere/*.trc"]}, "matches no file"),
    ({"kind": "trc", "paths": [{"path": "x.trc", "weight": 2}]}, "unknown key"),
    ({"kind": "trc", "paths": [{"path": "x.trc", "markers": "no_such_hierarchy"}]}, "no_such_hierarchy"),
    ({"kind": "trc", "paths": ["x.csv"]}, ".c3d and .trc"),
    ({"kind": "trc", "path": "x.trc", "static": ["a.trc", "b.trc"]}, "several files"),
])
def test_bad_recordings_are_named(data, match):
    with pytest.raises((ValueError, FileNotFoundError), match=match):
        recordings_from_config(job_config({"data": data}))


def _q(path):
    with h5py.File(path, "r") as f:
        names = [m.decode() for m in f["marker"][()]]
        return {k: f[k][()] for k in ("q", "marker_error", "trial_frames", "trial_rate")}, names, dict(f["time"].attrs), \
            (f["trial_time"][()] if "trial_time" in f else None)


def test_recordings_in_one_job_equal_one_job_each(tmp_path):
    """Three TRC recordings (two at 60 Hz of different lengths, one at 100 Hz) with a two-point gain
    sweep in one job: two batches (by rate), six trials, each trial's motion bit-identical to the
    job of its recording alone; the file keeps each trial's length, rate and time."""
    files = [tmp_path / "long.trc", tmp_path / "short.trc", tmp_path / "fast.trc"]
    write_trc(files[0], tai_chi(duration=1.6, seed=1, noise_mm=0.5))
    write_trc(files[1], tai_chi(duration=1.1, seed=2, noise_mm=0.5))
    write_trc(files[2], tai_chi(duration=1.3, rate=100.0, seed=3, noise_mm=0.5))
    base = {"device": "cpu", "plots": False, "sweep": {"kp": [200.0, 400.0]},
            "solver": {"settle": 0.2}, "data": {"kind": "trc", "up": "y"}}
    cfg = {**base, "data": {**base["data"], "paths": [str(p) for p in files]}}
    summary = run_track(cfg, str(tmp_path / "one"))
    assert summary["info"]["batches"] == 2 and summary["info"]["trials"] == 6
    assert [r["params"]["recording"] for r in summary["trials"]] == ["long", "long", "short", "short", "fast", "fast"]
    assert set(summary["best_per_recording"]) == set(summary["subjects"]) == {"long", "short", "fast"}
    one, names, time_attrs, trial_time = _q(tmp_path / "one" / "results.h5")
    assert time_attrs["units"] == "1" and trial_time is not None  # rates differ: frames, and each trial's seconds
    np.testing.assert_array_equal(one["trial_rate"], [60, 60, 60, 60, 100, 100])
    np.testing.assert_array_equal(one["trial_frames"], [97, 97, 67, 67, 131, 131])
    np.testing.assert_allclose(trial_time[4, :131], np.arange(131) / 100.0)
    assert np.isnan(trial_time[2, 67:]).all() and np.isnan(one["q"][2, 67:]).all()
    rows = {1: (2, 3), 2: (4, 5)}  # the shorter recording of the first batch (padded), the second batch
    for k, p in ((1, files[1]), (2, files[2])):
        out = tmp_path / f"sep{k}"
        s = run_track({**base, "data": {**base["data"], "path": str(p)}}, str(out))
        sep, sep_names, _, _ = _q(out / "results.h5")
        n = int(sep["trial_frames"][0])
        assert sep["q"].shape[1] == n
        for j, t in enumerate(rows[k]):
            np.testing.assert_array_equal(one["q"][t, :n], sep["q"][j])
            assert np.isnan(one["q"][t, n:]).all()
        assert [r["rms_controlled_mm"] for r in s["trials"]] == \
            [summary["trials"][t]["rms_controlled_mm"] for t in rows[k]]
    rows, _ = gather(str(tmp_path / "one"))  # each trial's metrics over its own time, as the summary's
    np.testing.assert_allclose([r["rms_controlled_mm"] for r in rows],
                               [r["rms_controlled_mm"] for r in summary["trials"]], rtol=1e-6)
    xr = pytest.importorskip("xarray")
    with xr.open_dataset(tmp_path / "one" / "results.h5", engine="h5netcdf") as ds:
        assert ds["trial_time"].dims == ("trial", "time") and ds["q"].sizes["trial"] == 6
    json.loads((tmp_path / "one" / "summary.json").read_text())


def test_a_marker_the_file_lacks_leaves_the_hierarchy_with_a_warning(tmp_path, caplog):
    """A session that lost a marker runs with the lab's hierarchy: the marker (in the model, absent
    from the file) is named in a WARNING and its rows left out, its level kept with what remains;
    the summary's hierarchy says so. A label the model lacks (a typo) is still an error."""
    import logging

    d = tai_chi(duration=1.0, noise_mm=0.5)
    path = tmp_path / "lost.trc"
    write_trc(path, d.select([m for m in d.labels if m != "LELB"]))
    cfg = {"device": "cpu", "plots": False, "solver": {"settle": 0.2},
           "data": {"kind": "trc", "up": "y", "path": str(path)}, "markers": {"levels": [["RSHO", "LWRA"], ["LELB", "RWRA"]]}}
    with caplog.at_level(logging.WARNING, logger="mdcwarp"):
        summary = run_track(cfg, str(tmp_path / "out"))
    assert any("LELB" in r.getMessage() and "left out" in r.getMessage() for r in caplog.records)
    assert summary["trials"][0]["status"] == "ok"
    assert summary["trials"][0]["hierarchy"] == "{RSHO,LWRA}>{RWRA}"
    cfg["markers"] = {"levels": [["RSHO", "LWRA"], ["LELBOW", "RWRA"]]}
    with pytest.raises(ValueError, match="LELBOW"):
        run_track(cfg, str(tmp_path / "typo"))


def test_a_file_of_another_marker_set_is_refused_naming_the_set_that_fits(tmp_path):
    """A file whose labels are none of the chosen set's: the error names the bundled set that
    names them (here the CMU labels of the synthetic motion, asked with the Delaware set)."""
    path = tmp_path / "cmu.trc"
    write_trc(path, tai_chi(duration=0.5))
    cfg = {"device": "cpu", "plots": False, "model": {"markerset": "delaware"},
           "data": {"kind": "trc", "up": "y", "path": str(path)}}
    with pytest.raises(ValueError, match=r"marker set 'delaware'.*model.markerset=cmu41 \(41 of 41 labels\)"):
        run_track(cfg, str(tmp_path / "out"))


def test_plugin_gait_labels_track_as_the_cmu_ones(tmp_path):
    """The bundled Plug-in Gait set is the CMU set's placements under Vicon's labels (plus SACR, which
    this file lacks): a file with the CMU labels renamed to Plug-in Gait's, fitted and tracked with
    it, gives the CMU run's subject and errors (nothing keys on label names)."""
    from mdcwarp.data import MarkerData

    pig = {"LFWT": "LASI", "RFWT": "RASI", "LBWT": "LPSI", "RBWT": "RPSI", "RBAC": "RBAK", "LSHN": "LTIB",
           "RSHN": "RTIB"}
    d = tai_chi(duration=1.0, noise_mm=0.5)
    write_trc(tmp_path / "cmu.trc", d)
    write_trc(tmp_path / "pig.trc", MarkerData([pig.get(m, m) for m in d.labels], d.rate, d.xyz, d.source))
    out = {}
    for name, markerset in (("cmu", "cmu41"), ("pig", "plugin_gait")):
        cfg = {"device": "cpu", "plots": False, "solver": {"settle": 0.2}, "model": {"markerset": markerset},
               "markers": {"levels": [["*"]]}, "data": {"kind": "trc", "up": "y", "path": str(tmp_path / f"{name}.trc")}}
        out[name] = run_track(cfg, str(tmp_path / name))
    a, b = out["cmu"]["trials"][0], out["pig"]["trials"][0]
    assert a["status"] == b["status"] == "ok"
    assert abs(out["cmu"]["subject"]["stature_m"] - out["pig"]["subject"]["stature_m"]) < 1e-9
    assert abs(a["rms_controlled_mm"] - b["rms_controlled_mm"]) < 1e-3
    assert b["rms_marker_mm"]["RTIB"] == pytest.approx(a["rms_marker_mm"]["RSHN"], abs=1e-3)
