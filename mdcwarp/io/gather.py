"""Gather the results of a multirun: one table of per-trial summary metrics (CSV and HDF5).

Only complete results count: the file's ``complete`` attribute set (it is written under a
temporary name and renamed), and, inside a job folder (one Hydra made: ``.hydra/``), the job's
``summary.json``, which the job writes last, after the results, the figures and the motion
file. A job killed at any stage is skipped and reported. Tables this module wrote are ignored.
"""

from __future__ import annotations

import csv
import os
import warnings
from pathlib import Path

import h5py
import numpy as np

__all__ = ["find_results", "gather", "write_table"]


TABLE_ATTR = "mdcwarp_table"
"""Root attribute of the tables :func:`write_table` writes (never gathered as results)."""


def find_results(root: str) -> tuple[list[Path], list[Path]]:
    """(complete result files, incomplete ones) under ``root``."""
    complete, incomplete = [], []
    for p in sorted(Path(root).rglob("*.h5*")):
        if p.name.endswith(".partial"):
            incomplete.append(p)
            continue
        if p.suffix != ".h5":
            continue
        try:
            with h5py.File(p, "r") as f:
                if f.attrs.get(TABLE_ATTR, False):
                    continue
                done = f.attrs.get("complete", False) and "q" in f
        except OSError:
            done = False
        if done and (p.parent / ".hydra").is_dir() and not (p.parent / "summary.json").is_file():
            done = False  # the job died after its results file, before its summary
        (complete if done else incomplete).append(p)
    return complete, incomplete


def _rows(path: Path, t0: float) -> list[dict]:
    with h5py.File(path, "r") as f:
        time = f["time"][()]
        T = f["status"].shape[0]
        # each trial's own time where the rates differ (schema 3.1), else the shared axis
        tt = f["trial_time"][()] if "trial_time" in f else np.broadcast_to(time, (T, len(time)))
        with np.errstate(invalid="ignore"):
            late = tt >= t0  # (T, F); padding (NaN time) is never late
        err = np.where(late[:, :, None], f["marker_error"][()], np.nan)  # (T, F, M)
        if "frame_flag" in f:  # frames a trial was not tracked (re-seated or diverged) are left out
            err = np.where(f["frame_flag"][()][:, :, None] == 0, err, np.nan)
        reseats = f["reseats"][()] if "reseats" in f else np.zeros(err.shape[0], np.int32)
        lev = f["controlled_level"][()]
        status = [s.decode() if isinstance(s, bytes) else s for s in f["status"][()]]
        hier = [s.decode() if isinstance(s, bytes) else s for s in f["hierarchy"][()]]
        params = {k[len("param_"):]: f[k][()] for k in f if k.startswith("param_")}
        info = {k: f.attrs[k] for k in f.attrs if k.startswith("info_")}
        job_params = {}
        for item in str(f.attrs.get("overrides", "")).split():
            if "=" in item and not item.startswith(("hydra", "device=")):
                k, v = item.split("=", 1)
                try:
                    job_params[k.lstrip("+~")] = float(v)
                except ValueError:
                    job_params[k.lstrip("+~")] = v
        q_err = None  # joint error: over the angles (schema 2) or, in files of schema 1, over q
        if "angles_true" in f and "angles" in f:
            q_err = np.where(late[:, :, None], f["angles"][()] - f["angles_true"][()], np.nan)
        elif "q_true" in f and str(f.attrs.get("schema_version", "1.0")).startswith("1."):
            q_err = np.where(late[:, :, None], f["q"][()] - f["q_true"][()], np.nan)
        rows = []
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            rms_m = np.sqrt(np.nanmean(err * err, axis=1))  # (T, M)
            for t in range(err.shape[0]):
                r = {"job": str(path.parent), "file": path.name, "trial": t, "status": status[t], "hierarchy": hier[t],
                     **job_params}
                for k, v in params.items():
                    x = v[t]
                    r[k] = x.decode() if isinstance(x, bytes) else (float(x) if np.ndim(x) == 0 else x)
                for k in range(1, int(lev[t].max()) + 1):
                    r[f"rms_level{k}_mm"] = float(1e3 * np.sqrt(np.nanmean(rms_m[t, lev[t] == k] ** 2)))
                r["rms_controlled_mm"] = float(1e3 * np.sqrt(np.nanmean(rms_m[t, lev[t] > 0] ** 2)))
                r["rms_all_mm"] = float(1e3 * np.sqrt(np.nanmean(rms_m[t] ** 2)))
                ctrl = err[t][:, lev[t] > 0]  # all NaN for a trial shorter than t0
                r["max_controlled_mm"] = float(1e3 * np.nanmax(ctrl)) if np.isfinite(ctrl).any() else np.nan
                if q_err is not None:
                    r["joint_rms_rad"] = float(np.sqrt(np.nanmean(q_err[t] ** 2)))
                r["reseats"] = int(reseats[t])
                r["wall_time_s"] = float(info.get("info_wall_time", np.nan))
                r["device"] = str(info.get("info_device", ""))
                rows.append(r)
    return rows


def gather(root: str, t0: float = 0.5) -> tuple[list[dict], list[Path]]:
    """Per-trial rows of every complete results file under ``root`` (metrics after ``t0`` s),
    and the list of incomplete files that were skipped."""
    complete, incomplete = find_results(root)
    rows = []
    for p in complete:
        rows += _rows(p, t0)
    return rows, incomplete


def write_table(rows: list[dict], stem: str) -> tuple[str, str]:
    """Write ``stem.csv`` and ``stem.h5`` (one dataset per column, on a ``row`` dimension)."""
    cols = []
    for r in rows:
        for k in r:
            if k not in cols:
                cols.append(k)
    csv_path, h5_path = f"{stem}.csv", f"{stem}.h5"
    os.makedirs(os.path.dirname(os.path.abspath(stem)), exist_ok=True)
    with open(csv_path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=cols)
        w.writeheader()
        for r in rows:
            w.writerow({k: r.get(k, "") for k in cols})
    tmp = h5_path + ".table-partial"  # not a results file's ".partial": never reported as an interrupted job
    with h5py.File(tmp, "w") as f:
        rid = f.create_dataset("row", data=np.arange(len(rows)))
        rid.make_scale("row")
        for k in cols:
            vals = [r.get(k) for r in rows]
            if all(isinstance(v, (int, float, np.integer, np.floating)) for v in vals):
                ds = f.create_dataset(k, data=np.asarray(vals, np.float64))
            else:
                ds = f.create_dataset(k, data=np.array(["" if v is None else str(v) for v in vals], dtype=object),
                                      dtype=h5py.string_dtype())
            ds.dims[0].attach_scale(rid)
        f.attrs["complete"] = True
        f.attrs[TABLE_ATTR] = True
    os.replace(tmp, h5_path)
    return csv_path, h5_path
