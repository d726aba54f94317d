"""Marker files as labs record them: C3D (through ezc3d) and OpenSim TRC (text).

Every reader returns a :class:`MarkerData` in metres, in the model's frame (z up): the file's
vertical axis is mapped onto z by a proper rotation (TRC files are y up, as OpenSim writes them;
C3D files are z up unless their ``POINT:Y_SCREEN`` says otherwise or ``up`` is given). Label
prefixes such as ``Male:`` are stripped, duplicate labels are reported (the first copy is kept),
samples that are NaN, have a negative residual (C3D) or are exactly (0, 0, 0) or blank (TRC)
become gaps, markers never seen are dropped with a warning. Bad files raise :class:`MarkerFileError` naming the file and the problem.
"""

from __future__ import annotations

import logging
import os
import warnings

import numpy as np

from .markerdata import MarkerData

__all__ = ["MarkerFileError", "read_c3d", "read_trc", "read_markers", "up_rotation"]

log = logging.getLogger("mdcwarp")

_UNITS = {"mm": 1e-3, "cm": 1e-2, "m": 1.0, "millimeters": 1e-3, "meters": 1.0}


class MarkerFileError(ValueError):
    """A marker file that cannot be read (missing, truncated, wrong format, no point data)."""


def up_rotation(up: str) -> np.ndarray:
    """Rotation taking a frame whose vertical is ``up`` ('x', 'y', 'z', optionally signed '-y')
    to the model frame (z up). For y up (OpenSim: x forward, y up, z right) the result has
    x forward, y left, z up."""
    up = up.lower().strip()
    sign = -1.0 if up.startswith("-") else 1.0
    axis = up.lstrip("+-")
    if axis == "z":
        R = np.eye(3)
    elif axis == "y":
        R = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])  # (x, y, z) -> (x, -z, y)
    elif axis == "x":
        R = np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])
    else:
        raise ValueError(f"up axis must be x, y or z (optionally signed), got {up!r}")
    if sign < 0:
        R = np.diag([1.0, -1.0, -1.0]) @ R  # turn upside down about x
    return R


def _finish(labels, rate, xyz, source, prefix_strip=True, unit_scale=1.0, up="z") -> MarkerData:
    if len(labels) == 0 or xyz.size == 0:
        raise MarkerFileError(f"{source}: the file holds no point (marker) data")
    if prefix_strip:
        labels = [lb.split(":")[-1].strip() for lb in labels]
    keep, seen, dups = [], {}, []
    for i, lb in enumerate(labels):
        if not lb:
            continue
        if lb in seen:
            dups.append(lb)
            continue
        seen[lb] = i
        keep.append(i)
    if dups:
        msg = f"{source}: duplicate marker labels {sorted(set(dups))}; the first copy of each is kept"
        warnings.warn(msg, stacklevel=3)
        log.warning(msg)
    labels = [labels[i] for i in keep]
    xyz = xyz[:, keep] * unit_scale
    xyz = xyz @ up_rotation(up).T
    seen_any = np.any(np.all(np.isfinite(xyz), axis=2), axis=0)
    if not seen_any.all():
        dropped = [lb for lb, s in zip(labels, seen_any) if not s]
        msg = f"{source}: marker(s) {dropped} have no valid sample and are dropped"
        warnings.warn(msg, stacklevel=3)
        log.warning(msg)
        labels = [lb for lb, s in zip(labels, seen_any) if s]
        xyz = xyz[:, seen_any]
    if not labels:
        raise MarkerFileError(f"{source}: no marker has a valid sample")
    return MarkerData(labels, float(rate), xyz, source, meta={"duplicates": sorted(set(dups)), "up": up})


def read_c3d(path: str, up: str | None = None, first_frame: int = 0, last_frame: int | None = None) -> MarkerData:
    """Read a C3D file with ezc3d. Units from ``POINT:UNITS``; gaps where the residual is < 0 or NaN."""
    try:
        import ezc3d
    except ImportError as e:  # pragma: no cover - depends on the install
        raise ImportError("reading C3D needs ezc3d: pip install 'mdcwarp[c3d]' (or pip install ezc3d)") from e
    if not os.path.isfile(path):
        raise MarkerFileError(f"{path}: no such file")
    with open(path, "rb") as f:
        head = f.read(512)
    if len(head) < 512 or head[1] != 0x50:
        raise MarkerFileError(f"{path}: not a C3D file (the header's second byte must be 0x50)")
    try:
        c = ezc3d.c3d(path)
    except Exception as e:  # ezc3d raises plain exceptions on truncated or corrupt files
        raise MarkerFileError(f"{path}: cannot be read as C3D ({e}); is the file truncated?") from None
    pt = c["parameters"].get("POINT", {})
    labels = list(pt.get("LABELS", {}).get("value", []))
    pts = c["data"]["points"]  # (4, M, F)
    if pts.size == 0 or not labels:
        raise MarkerFileError(f"{path}: the file holds no point (marker) data")
    labels = labels[: pts.shape[1]]
    rate = float(np.ravel(pt.get("RATE", {}).get("value", [c["header"]["points"]["frame_rate"]]))[0])
    units = str(np.ravel(pt.get("UNITS", {}).get("value", ["mm"]))[0]).strip().lower()
    if units not in _UNITS:
        raise MarkerFileError(f"{path}: unknown POINT:UNITS {units!r} (expected mm, cm or m)")
    xyz = np.transpose(pts[:3], (2, 1, 0)).astype(np.float64)  # (F, M, 3)
    res = c["data"]["meta_points"]["residuals"][0].T  # (F, M)
    xyz[res < 0] = np.nan
    xyz = xyz[first_frame:last_frame]
    if up is None:
        ys = str(np.ravel(pt.get("Y_SCREEN", {}).get("value", ["+Z"]))[0]).strip().upper()
        up = {"+Z": "z", "+Y": "y", "+X": "x", "-Z": "-z", "-Y": "-y", "-X": "-x"}.get(ys, "z")
    return _finish(labels, rate, xyz, path, unit_scale=_UNITS[units], up=up)


def read_trc(path: str, up: str = "y", first_frame: int = 0, last_frame: int | None = None) -> MarkerData:
    """Read an OpenSim TRC file (tab separated; header with DataRate, NumFrames, NumMarkers, Units)."""
    if not os.path.isfile(path):
        raise MarkerFileError(f"{path}: no such file")
    with open(path, encoding="utf-8", errors="replace") as f:
        lines = f.read().splitlines()
    if len(lines) < 5 or not lines[0].startswith("PathFileType"):
        raise MarkerFileError(f"{path}: not a TRC file (the first line must start with 'PathFileType')")
    keys = lines[1].split("\t")
    vals = lines[2].split("\t")
    hdr = {k.strip(): v.strip() for k, v in zip(keys, vals)}
    try:
        rate = float(hdr["DataRate"])
        nframes = int(float(hdr["NumFrames"]))
        nmarkers = int(float(hdr["NumMarkers"]))
        units = hdr["Units"].lower()
    except (KeyError, ValueError) as e:
        raise MarkerFileError(f"{path}: broken TRC header (line 2-3 need DataRate, NumFrames, NumMarkers, Units): {e}") from None
    if units not in _UNITS:
        raise MarkerFileError(f"{path}: unknown TRC units {units!r} (expected mm, cm or m)")
    names = [x.strip() for x in lines[3].split("\t")[2:] if x.strip()]
    if len(names) != nmarkers:
        raise MarkerFileError(f"{path}: header says {nmarkers} markers but the label line names {len(names)}")
    rows = []
    for ln in lines[5:]:
        if not ln.strip():
            continue
        parts = ln.split("\t")
        vals = [float(x) if x.strip() not in ("", "NaN", "nan") else np.nan for x in parts[2: 2 + 3 * nmarkers]]
        vals += [np.nan] * (3 * nmarkers - len(vals))
        rows.append(vals)
    if not rows:
        raise MarkerFileError(f"{path}: the file holds no point (marker) data")
    if len(rows) != nframes:
        warnings.warn(f"{path}: header says {nframes} frames, the file has {len(rows)}", stacklevel=2)
    xyz = np.asarray(rows, np.float64).reshape(len(rows), nmarkers, 3)[first_frame:last_frame]
    xyz[np.all(xyz == 0.0, axis=2)] = np.nan  # TRC exporters write 0 0 0 (or blanks) for gaps
    return _finish(names, rate, xyz, path, prefix_strip=False, unit_scale=_UNITS[units], up=up)


def read_markers(path: str, **kw) -> MarkerData:
    """Read a C3D or TRC file by its extension."""
    ext = os.path.splitext(path)[1].lower()
    if ext == ".c3d":
        return read_c3d(path, **kw)
    if ext == ".trc":
        return read_trc(path, **kw)
    raise MarkerFileError(f"{path}: unknown marker file type {ext!r} (expected .c3d or .trc)")
