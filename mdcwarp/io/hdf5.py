"""HDF5 results: one file a job, trial axis first, xarray-readable through dimension scales.

Schema (``SCHEMA_VERSION``): dimensions ``trial``, ``time``, ``qpos`` (position coordinates: ball
joints as quaternions), ``dof`` (velocity coordinates), ``coordinate`` (anatomical angles), ``opensim_coordinate`` (OpenSim's),
``marker``, ``xyz``, ``level`` are dimension-scale datasets (coordinates); every data variable
attaches them, carries ``units``
and ``long_name``; per-trial sweep parameters are 1-D variables on ``trial``; ``status`` is a
string per trial. Root attributes: ``config_yaml``, ``schema_version``, ``complete``, package
versions, run info. Files are written under a temporary name and renamed when complete, so a
crash never leaves a truncated file under the final name.
"""

from __future__ import annotations

import hashlib
import os
import zlib
from concurrent.futures import ThreadPoolExecutor
from importlib import metadata

import h5py
import numpy as np

from .._warp import available_cores
from ..result import Result, frame_metrics

__all__ = ["SCHEMA_VERSION", "SHARED_VARIABLES", "write_result", "read_result", "read_trials", "VARIABLES", "FRAME_VARIABLES", "ResultWriter"]

SCHEMA_VERSION = "3.1"
"""3.1: ``trial_rate`` and ``trial_frames`` (trials of several recordings in one file, each with its
own length: frames past ``trial_frames`` are padding, NaN); where the rates differ, ``time`` is the
frame number and ``trial_time`` each trial's seconds; ``marker_goal``, ``q_true``, ``angles_true``
may be virtual datasets over their distinct trials in the group ``shared`` (``SHARED_VARIABLES``); 3.0: ``task_rank`` (was ``rank``, which xarray's ``Dataset.rank`` method shadows), ``hierarchy``
spelt as in summary.json (``{A,B}>{C}``); 2.0: q over ``qpos`` (quaternions for ball joints),
``angles`` over ``coordinate``; 1.0 had q over ``dof``."""

DATASET_NAMES = {"rank": "task_rank"}
"""Result attribute -> dataset name where they differ."""


def _ds(name: str) -> str:
    return DATASET_NAMES.get(name, name)


SHARED_VARIABLES = ("marker_goal", "q_true", "angles_true")
"""Variables that trials of one recording (a sweep) repeat: each distinct trial's array is stored
once, in the group ``shared``, and the variable itself is a virtual dataset that maps every trial
onto its copy (h5py, xarray and HDF5 tools read it as an ordinary dataset)."""

GZIP_LEVEL = 4
"""Deflate level of the frame variables (h5py's default)."""


def _shuffled_deflate(block: np.ndarray) -> bytes:
    """One chunk through HDF5's shuffle then deflate filters, as the library would apply them:
    the bytes of every element grouped by significance, then zlib (which runs without the GIL)."""
    b = np.ascontiguousarray(block)
    size = b.dtype.itemsize
    raw = b.view(np.uint8).reshape(-1, size).T.tobytes() if size > 1 else b.tobytes()
    return zlib.compress(raw, GZIP_LEVEL)

# name: (dims, units, description)
VARIABLES = {
    "q": (("trial", "time", "qpos"), "rad | m | 1", "reconstructed position state (slides in m, hinges in rad, "
          "ball joints as unit quaternions w, x, y, z)"),
    "angles": (("trial", "time", "coordinate"), "rad | m", "anatomical joint angles of q (slides in m)"),
    "opensim_angles": (("trial", "time", "opensim_coordinate"), "rad | m",
                       "joint angles of q in OpenSim's gait-model names and conventions (pelvis translation in m)"),
    "qd": (("trial", "time", "dof"), "rad/s | m/s", "joint velocities (ball joints: angular velocity, segment frame)"),
    "torque": (("trial", "time", "dof"), "N m | N", "joint torques (root coordinates: residual forces/moments)"),
    "dq": (("trial", "time", "dof"), "rad | m", "joint-error estimate Jbar_x Dx_x (eq. 14-17)"),
    "q_true": (("trial", "time", "qpos"), "rad | m | 1", "ground-truth position state (synthetic data)"),
    "angles_true": (("trial", "time", "coordinate"), "rad | m", "ground-truth anatomical angles (synthetic data)"),
    "marker_goal": (("trial", "time", "marker", "xyz"), "m", "desired marker positions (NaN where missing)"),
    "marker_tracked": (("trial", "time", "marker", "xyz"), "m", "model marker positions"),
    "marker_error": (("trial", "time", "marker"), "m", "distance between tracked and goal marker"),
    "level_error": (("trial", "time", "level"), "m", "RMS marker error of each priority level"),
    "level_cond": (("trial", "time", "level"), "1", "condition number of Lambda^-1 of each level"),
    "dq_bound": (("trial", "time"), "rad | m", "joint-error bound ||Jbar_x|| ||Dx_x||"),
    "dq_max": (("trial", "time"), "rad | m", "max over joints of dq"),
    "dq_min": (("trial", "time"), "rad | m", "min over joints of dq"),
    "rank": (("trial", "time"), "1", "task-space rank taken by the marker levels"),
    "frame_flag": (("trial", "time"), "1", "0: tracked, 1: re-seated on the markers (or settling after it), "
                   "2: diverged (tripped, missed or frozen); metrics exclude frames not 0"),
    "reseats": (("trial",), "1", "times the trial diverged and was re-seated on the markers"),
    "controlled_level": (("trial", "marker"), "1", "priority level of each marker (0: not controlled)"),
    "trial_rate": (("trial",), "Hz", "capture rate of the trial's recording"),
    "trial_frames": (("trial",), "1", "frames of the trial's own recording; the frames after them are padding (NaN)"),
    "trial_time": (("trial", "time"), "s", "time of each frame of the trial (written where the trials' rates differ)"),
}


def _versions() -> dict:
    out = {}
    for pkg in ("mdcwarp", "warp-lang", "numpy", "scipy", "h5py", "hydra-core"):
        try:
            out[f"version_{pkg}"] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            pass
    return out


FRAME_VARIABLES = ("q", "angles", "opensim_angles", "qd", "torque", "dq", "marker_goal", "marker_tracked", "marker_error", "level_error",
                   "level_cond", "dq_bound", "dq_max", "dq_min", "rank", "frame_flag")
"""Variables with a time axis: written chunk by chunk while a run streams."""


class ResultWriter:
    """Write a results file frame chunk by frame chunk (memory stays bounded on long runs).

    ``ResultWriter(path, T, time, names, marker_names, n_levels, dtype)`` creates
    ``path.partial`` with every dataset at its full size; :meth:`write` fills frames [f0, f1) from
    a dict of arrays (trial axis first); :meth:`close` adds the per-trial variables and attributes,
    marks the file complete and renames it; on an exception the partial file is removed.
    """

    def __init__(self, path: str, trials: int, time, names: dict, marker_names, n_levels: int, dtype=np.float32,
                 compression: str = "gzip", chunk_frames: int = 256, threads: int | None = None, shared=()):
        """``names``: {"qpos": q names, "dof": DoF names, "coordinate": angle names,
        "opensim_coordinate": OpenSim's names} (``Model``'s q_names, dof_names, coord_names, and
        ``model.opensim_coordinates.opensim_angles``'s names). ``threads``: chunks compressed in
        parallel (default: the cores available; 1: by HDF5 itself); the file's bytes are the same.
        ``shared``: frame variables written whole by :meth:`write_shared` instead of chunk by chunk."""
        self.path = os.fspath(path)
        self.compression = compression
        self.shared = set(shared)
        self.chunk_frames = int(chunk_frames)
        self.threads = available_cores() if threads is None else max(1, int(threads))
        self._pool = None  # the compression threads, started on the first whole-chunk write
        self.tmp = f"{self.path}.partial"
        T, F, M, L = int(trials), len(time), len(marker_names), max(int(n_levels), 1)
        self.f = h5py.File(self.tmp, "w")
        f = self.f
        str_t = h5py.string_dtype()
        scales = {
            "trial": np.arange(T, dtype=np.int64),
            "time": np.asarray(time, np.float64),
            "qpos": np.array(list(names["qpos"]), dtype=object),
            "dof": np.array(list(names["dof"]), dtype=object),
            "coordinate": np.array(list(names["coordinate"]), dtype=object),
            "opensim_coordinate": np.array(list(names["opensim_coordinate"]), dtype=object),
            "marker": np.array(list(marker_names), dtype=object),
            "xyz": np.array(["x", "y", "z"], dtype=object),
            "level": np.arange(1, L + 1, dtype=np.int64),
        }
        for name, vals in scales.items():
            ds = f.create_dataset(name, data=vals, dtype=str_t if vals.dtype == object else vals.dtype)
            ds.make_scale(name)
        f["time"].attrs["units"] = "s"
        f["time"].attrs["long_name"] = "capture time"
        f["level"].attrs["long_name"] = "priority level (1 = highest)"
        sizes = {"trial": T, "time": F, "qpos": len(names["qpos"]), "dof": len(names["dof"]),
                 "coordinate": len(names["coordinate"]), "opensim_coordinate": len(names["opensim_coordinate"]),
                 "marker": M, "xyz": 3, "level": L}
        fdt = np.float32 if np.dtype(dtype) == np.float32 else np.float64
        self.float_type = fdt
        for name in FRAME_VARIABLES:
            if name in self.shared:
                continue
            dims, units, desc = VARIABLES[name]
            shape = tuple(sizes[d] for d in dims)
            integer = name in ("rank", "frame_flag")
            dt = {"rank": np.int32, "frame_flag": np.uint8}.get(name, fdt)
            chunks = (1, min(F, chunk_frames)) + shape[2:]
            ds = f.create_dataset(_ds(name), shape=shape, dtype=dt, chunks=chunks, compression=compression,
                                  compression_opts=GZIP_LEVEL if compression == "gzip" else None,
                                  shuffle=compression is not None,  # bytes grouped by significance before gzip
                                  fillvalue=0 if integer else np.nan)
            self._describe(ds, dims, units, desc)

    def _describe(self, ds, dims, units, desc):
        ds.attrs["units"] = units
        ds.attrs["long_name"] = desc
        for i, dname in enumerate(dims):
            ds.dims[i].attach_scale(self.f[dname])

    def write(self, f0: int, f1: int, arrays: dict) -> None:
        """Frames [f0, f1) of the time variables present in ``arrays`` ((T, f1 - f0, ...) each);
        marker_error, dq_max and dq_min are derived when not given."""
        arrays = dict(arrays)
        if "marker_error" not in arrays and {"marker_tracked", "marker_goal", "dq"} <= arrays.keys():
            arrays.update(frame_metrics(arrays["marker_tracked"], arrays["marker_goal"], arrays["dq"]))
        for name in FRAME_VARIABLES:
            if name in arrays and arrays[name] is not None and name not in self.shared:
                self._write_frames(self.f[_ds(name)], f0, f1, arrays[name])

    def write_shared(self, name: str, a) -> None:
        """Variable ``name`` (``SHARED_VARIABLES``; all frames, trial axis first) stored once per
        distinct trial array in ``shared/NAME`` and mapped onto every trial by a virtual dataset."""
        a = np.asarray(a, self.float_type)
        owner, first, by_hash = [], [], {}
        for t in range(a.shape[0]):
            key = hashlib.blake2b(np.ascontiguousarray(a[t]).tobytes(), digest_size=16).digest()
            u = by_hash.get(key)
            if u is None or not np.array_equal(a[t], a[first[u]], equal_nan=True):
                u = len(first)
                by_hash[key] = u
                first.append(t)
            owner.append(u)
        chunks = (1, max(1, min(a.shape[1], self.chunk_frames))) + a.shape[2:]
        src = self.f.require_group("shared").create_dataset(
            name, data=a[first], chunks=chunks, compression=self.compression, shuffle=self.compression is not None)
        src.attrs["long_name"] = f"the distinct trials of {name} (the variable maps every trial onto one of these)"
        layout = h5py.VirtualLayout(shape=a.shape, dtype=a.dtype)
        source = h5py.VirtualSource(".", src.name, shape=src.shape, dtype=src.dtype)  # '.': this file, under any name
        for t, u in enumerate(owner):
            layout[t] = source[u]
        ds = self.f.create_virtual_dataset(name, layout, fillvalue=np.nan)
        self._describe(ds, *VARIABLES[name])

    def _write_frames(self, ds, f0: int, f1: int, a) -> None:
        """Frames [f0, f1) of ``ds``; whole chunks are compressed by a pool of threads and written
        as raw chunks (HDF5 would deflate them one by one on this thread)."""
        cf, F = ds.chunks[1], ds.shape[1]
        whole = f0 % cf == 0 and (f1 % cf == 0 or f1 == F)
        if self.compression != "gzip" or self.threads == 1 or not whole:
            ds[:, f0:f1] = a
            return
        a = np.asarray(a, ds.dtype)
        offsets, blocks = [], []
        for t in range(a.shape[0]):
            for j in range(0, f1 - f0, cf):
                block = a[t:t + 1, j:j + cf]
                if block.shape[1] < cf:  # the last chunk is stored whole: pad past the dataset's end
                    pad = np.full((1, cf - block.shape[1]) + block.shape[2:], ds.fillvalue, ds.dtype)
                    block = np.concatenate([block, pad], axis=1)
                offsets.append((t, f0 + j) + (0,) * (a.ndim - 2))
                blocks.append(block)
        if self._pool is None:
            self._pool = ThreadPoolExecutor(self.threads, thread_name_prefix="mdcwarp-deflate")
        for offset, data in zip(offsets, self._pool.map(_shuffled_deflate, blocks)):
            ds.id.write_direct_chunk(offset, data)

    def close(self, result, config_yaml: str = "", attrs: dict | None = None) -> str:
        """Per-trial variables (status, parameters, hierarchy, controlled levels, q_true) and root
        attributes from ``result`` (a :class:`mdcwarp.result.Result`; its frame arrays may be None)."""
        f = self.f
        str_t = h5py.string_dtype()
        for name in ("q_true", "angles_true"):
            a = getattr(result, name, None)
            if a is not None:  # in the run's precision: a float32 run's errors against the truth need no more
                self.write_shared(name, a)
        dims, units, desc = VARIABLES["controlled_level"]
        ds = f.create_dataset("controlled_level", data=np.asarray(result.controlled, np.int32))
        self._describe(ds, dims, units, desc)
        T, F = len(result.status), f["time"].shape[0]
        per_trial = {"trial_rate": None if result.rate is None else np.asarray(result.rate, np.float64),
                     "trial_frames": np.array([result.trial_frames(t) for t in range(T)], np.int64)}
        for name, a in per_trial.items():
            if a is not None:
                self._describe(f.create_dataset(name, data=a), *VARIABLES[name])
        if not result.one_rate:  # each trial's own seconds; the shared axis counts frames
            f["time"].attrs["units"] = "1"
            f["time"].attrs["long_name"] = "frame number (the trials' capture rates differ: trial_time holds each trial's time)"
            tt = np.stack([np.where(np.arange(F) < result.trial_frames(t), result.trial_time(t), np.nan) for t in range(T)])
            self._describe(f.create_dataset("trial_time", data=tt), *VARIABLES["trial_time"])
        st = f.create_dataset("status", data=np.array(result.status, dtype=object), dtype=str_t)
        st.dims[0].attach_scale(f["trial"])
        st.attrs["long_name"] = "trial outcome (ok / recovered: re-seated at least once / diverged: frozen)"
        reseats = getattr(result, "reseats", None)
        dims, units, desc = VARIABLES["reseats"]
        ds = f.create_dataset("reseats", data=np.zeros(len(result.status), np.int32) if reseats is None
                              else np.asarray(reseats, np.int32))
        self._describe(ds, dims, units, desc)
        keys = sorted({k for tr in result.trials for k in tr.params})
        for k in keys:  # sweep parameters: one variable per key, on the trial axis
            vals = [tr.params.get(k) for tr in result.trials]
            if all(isinstance(v, (int, float, np.integer, np.floating)) for v in vals):
                ds = f.create_dataset(f"param_{k}", data=np.asarray(vals, np.float64))
            else:
                ds = f.create_dataset(f"param_{k}", data=np.array([str(v) for v in vals], dtype=object), dtype=str_t)
            ds.dims[0].attach_scale(f["trial"])
            ds.attrs["long_name"] = f"sweep parameter {k}"
        levels = [tr.tasks.label for tr in result.trials]
        ds = f.create_dataset("hierarchy", data=np.array(levels, dtype=object), dtype=str_t)
        ds.dims[0].attach_scale(f["trial"])
        ds.attrs["long_name"] = "marker subsets by level, highest first: {A,B}>{C}"
        aux = " ".join(["status", "hierarchy"] + [f"param_{k}" for k in keys])  # CF auxiliary coordinates
        for name in VARIABLES:
            if name in f:
                f[name].attrs["coordinates"] = aux
        f.attrs["schema_version"] = SCHEMA_VERSION
        f.attrs["config_yaml"] = config_yaml
        for k, v in {**_versions(), **{f"info_{k}": v for k, v in result.info.items()}, **(attrs or {})}.items():
            f.attrs[k] = v if isinstance(v, (int, float, str, np.number)) else str(v)
        f.attrs["complete"] = True
        f.close()
        self._stop_pool()
        os.replace(self.tmp, self.path)
        return self.path

    def _stop_pool(self) -> None:
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None

    def abort(self) -> None:
        """Close and remove the partial file (nothing is left that looks complete)."""
        try:
            self.f.close()
        finally:
            self._stop_pool()
            if os.path.exists(self.tmp):
                os.remove(self.tmp)


def write_result(path: str, result, config_yaml: str = "", attrs: dict | None = None, compression: str = "gzip",
                 threads: int | None = None) -> str:
    """Write a :class:`mdcwarp.result.Result` held in memory to ``path`` (atomically), compressing on
    ``threads`` threads (default: every available core). Returns the path."""
    T, F, _ = result.q.shape
    names = {"qpos": result.q_names, "dof": result.dof_names, "coordinate": result.coord_names,
             "opensim_coordinate": result.opensim_names}
    w = ResultWriter(path, T, result.time, names, result.marker_names, result.level_error.shape[2], result.q.dtype,
                     compression, threads=threads, shared=("marker_goal",))
    try:
        w.write(0, F, {k: getattr(result, k) for k in FRAME_VARIABLES})
        w.write_shared("marker_goal", result.marker_goal)
        return w.close(result, config_yaml, attrs)
    except BaseException:
        w.abort()
        raise


def read_result(path: str) -> dict:
    """Read a results file into a dict of numpy arrays and attributes (``attrs``); raises if the
    file is not a complete mdcwarp result."""
    with h5py.File(path, "r") as f:
        if not f.attrs.get("complete", False):
            raise ValueError(f"{path} is not a complete mdcwarp result (interrupted run?)")
        out = {}
        for k in f:
            if not isinstance(f[k], h5py.Dataset):  # the group of shared copies: read through its variables
                continue
            v = f[k][()]
            if isinstance(v, np.ndarray) and v.dtype == object:
                v = np.array([x.decode() if isinstance(x, bytes) else x for x in v])
            out[k] = v
        out["attrs"] = dict(f.attrs)
    return out


def read_trials(path: str, trial_objs, index):
    """A :class:`~mdcwarp.result.Result` holding the trials ``index`` of a results file
    (``trial_objs`` their :class:`Trial` objects), e.g. for the figures of a streamed run."""

    idx = list(index)
    with h5py.File(path, "r") as f:
        get = {k: (f[_ds(k)][idx] if _ds(k) in f else None) for k in FRAME_VARIABLES + ("q_true", "angles_true")}
        dec = lambda a: [x.decode() if isinstance(x, bytes) else x for x in a]  # noqa: E731
        names = {k: dec(f[k][()]) if k in f else [] for k in ("qpos", "coordinate", "opensim_coordinate")}
        per_trial = {k: (f[v][idx] if v in f else None) for k, v in (("rate", "trial_rate"), ("frames", "trial_frames"))}
        return Result(time=f["time"][()], status=dec(f["status"][idx]), controlled=f["controlled_level"][idx], **per_trial,
                      dof_names=dec(f["dof"][()]), marker_names=dec(f["marker"][()]), trials=list(trial_objs),
                      info={k[5:]: f.attrs[k] for k in f.attrs if k.startswith("info_")}, q_names=names["qpos"],
                      coord_names=names["coordinate"], opensim_names=names["opensim_coordinate"], **get)
