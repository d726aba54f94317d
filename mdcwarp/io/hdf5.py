"""HDF5 results: one file a job, trial axis first, xarray-readable through dimension scales.

Schema (``SCHEMA_VERSION``): dimensions ``trial``, ``time``, ``dof``, ``marker``, ``xyz``, ``level``
are dimension-scale datasets (coordinates); every data variable attaches them, carries ``units``
and ``long_name``; per-trial sweep parameters are 1-D variables on ``trial``; ``status`` is a
string per trial. Root attributes: ``config_yaml``, ``schema_version``, ``complete``, package
versions, run info. Files are written under a temporary name and renamed when complete, so a
crash never leaves a truncated file under the final name.
"""

from __future__ import annotations

import os
from importlib import metadata

import h5py
import numpy as np

__all__ = ["SCHEMA_VERSION", "write_result", "read_result", "VARIABLES"]

SCHEMA_VERSION = "1.0"

# name: (dims, units, description)
VARIABLES = {
    "q": (("trial", "time", "dof"), "rad | m", "reconstructed joint coordinates (slides in m, hinges in rad)"),
    "qd": (("trial", "time", "dof"), "rad/s | m/s", "joint velocities"),
    "torque": (("trial", "time", "dof"), "N m | N", "joint torques (root coordinates: residual forces/moments)"),
    "dq": (("trial", "time", "dof"), "rad | m", "joint-error estimate Jbar_x Dx_x (eq. 14-17)"),
    "q_true": (("trial", "time", "dof"), "rad | m", "ground-truth joint coordinates (synthetic data)"),
    "marker_goal": (("trial", "time", "marker", "xyz"), "m", "desired marker positions (NaN where missing)"),
    "marker_tracked": (("trial", "time", "marker", "xyz"), "m", "model marker positions"),
    "marker_error": (("trial", "time", "marker"), "m", "distance between tracked and goal marker"),
    "level_error": (("trial", "time", "level"), "m", "RMS marker error of each priority level"),
    "level_cond": (("trial", "time", "level"), "1", "condition number of Lambda^-1 of each level"),
    "dq_bound": (("trial", "time"), "rad | m", "joint-error bound ||Jbar_x|| ||Dx_x||"),
    "dq_max": (("trial", "time"), "rad | m", "max over joints of dq"),
    "dq_min": (("trial", "time"), "rad | m", "min over joints of dq"),
    "rank": (("trial", "time"), "1", "task-space rank taken by the marker levels"),
    "controlled_level": (("trial", "marker"), "1", "priority level of each marker (0: not controlled)"),
}


def _versions() -> dict:
    out = {}
    for pkg in ("mdcwarp", "warp-lang", "numpy", "scipy", "h5py", "hydra-core"):
        try:
            out[f"version_{pkg}"] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            pass
    return out


def write_result(path: str, result, config_yaml: str = "", attrs: dict | None = None, compression: str = "gzip") -> str:
    """Write a :class:`mdcwarp.sim.Result` to ``path`` (atomically). Returns the path."""
    path = os.fspath(path)
    tmp = f"{path}.partial"
    T, F, n = result.q.shape
    L = result.level_error.shape[2]
    try:
        with h5py.File(tmp, "w") as f:
            str_t = h5py.string_dtype()
            scales = {
                "trial": np.arange(T, dtype=np.int64),
                "time": np.asarray(result.time, np.float64),
                "dof": np.array(result.dof_names, dtype=object),
                "marker": np.array(result.marker_names, dtype=object),
                "xyz": np.array(["x", "y", "z"], dtype=object),
                "level": np.arange(1, L + 1, dtype=np.int64),
            }
            for name, vals in scales.items():
                ds = f.create_dataset(name, data=vals, dtype=str_t if vals.dtype == object else vals.dtype)
                ds.make_scale(name)
            f["time"].attrs["units"] = "s"
            f["time"].attrs["long_name"] = "capture time"
            f["level"].attrs["long_name"] = "priority level (1 = highest)"
            data = {k: getattr(result, k, None) for k in VARIABLES if k != "controlled_level"}
            data["controlled_level"] = result.controlled
            for name, (dims, units, desc) in VARIABLES.items():
                arr = data.get(name)
                if arr is None:
                    continue
                arr = np.asarray(arr)
                dt = np.int32 if arr.dtype.kind in "iu" else (np.float32 if arr.dtype == np.float32 else np.float64)
                chunks = None
                if arr.ndim >= 2 and arr.size > 4096:
                    chunks = (1,) + tuple(min(s, 512) if i == 0 else s for i, s in enumerate(arr.shape[1:]))
                ds = f.create_dataset(name, data=arr.astype(dt), dtype=dt, chunks=chunks,
                                      compression=compression if chunks else None)
                ds.attrs["units"] = units
                ds.attrs["long_name"] = desc
                for i, dname in enumerate(dims):
                    ds.dims[i].attach_scale(f[dname])
            st = f.create_dataset("status", data=np.array(result.status, dtype=object), dtype=str_t)
            st.dims[0].attach_scale(f["trial"])
            st.attrs["long_name"] = "trial outcome (ok / diverged)"
            # sweep parameters: one variable per key, on the trial axis
            keys = sorted({k for tr in result.trials for k in tr.params})
            for k in keys:
                vals = [tr.params.get(k) for tr in result.trials]
                if all(isinstance(v, (int, float, np.integer, np.floating)) for v in vals):
                    ds = f.create_dataset(f"param_{k}", data=np.asarray(vals, np.float64))
                else:
                    ds = f.create_dataset(f"param_{k}", data=np.array([str(v) for v in vals], dtype=object), dtype=str_t)
                ds.dims[0].attach_scale(f["trial"])
                ds.attrs["long_name"] = f"sweep parameter {k}"
            levels = [" | ".join(",".join(lv) for lv in tr.tasks.levels) for tr in result.trials]
            ds = f.create_dataset("hierarchy", data=np.array(levels, dtype=object), dtype=str_t)
            ds.dims[0].attach_scale(f["trial"])
            ds.attrs["long_name"] = "marker subsets by level, highest first ('|' separates levels)"
            # CF convention: the per-trial variables are auxiliary coordinates of every data variable
            aux = " ".join(["status", "hierarchy"] + [f"param_{k}" for k in keys])
            for name in VARIABLES:
                if name in f:
                    f[name].attrs["coordinates"] = aux
            f.attrs["schema_version"] = SCHEMA_VERSION
            f.attrs["config_yaml"] = config_yaml
            for k, v in {**_versions(), **{f"info_{k}": v for k, v in result.info.items()}, **(attrs or {})}.items():
                f.attrs[k] = v if isinstance(v, (int, float, str, np.number)) else str(v)
            f.attrs["complete"] = True
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise
    return path


def read_result(path: str) -> dict:
    """Read a results file into a dict of numpy arrays and attributes (``attrs``); raises if the
    file is not a complete mdcwarp result."""
    with h5py.File(path, "r") as f:
        if not f.attrs.get("complete", False):
            raise ValueError(f"{path} is not a complete mdcwarp result (interrupted run?)")
        out = {}
        for k in f:
            v = f[k][()]
            if isinstance(v, np.ndarray) and v.dtype == object:
                v = np.array([x.decode() if isinstance(x, bytes) else x for x in v])
            out[k] = v
        out["attrs"] = dict(f.attrs)
    return out
