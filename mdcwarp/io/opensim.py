"""OpenSim-compatible output: joint angles as a .mot (storage) file."""

from __future__ import annotations

import os

import numpy as np

from ..model.skeleton import SLIDE

__all__ = ["write_mot"]


def write_mot(path: str, time: np.ndarray, q: np.ndarray, dof_names, dof_type=None, name: str = "mdcwarp") -> str:
    """Write coordinates (F, n) at ``time`` (F,) [s] as an OpenSim .mot file: hinge coordinates in
    degrees, slides in metres (``dof_type``: ``Model.dof_type``, HINGE or SLIDE; default: names
    ending in _tx/_ty/_tz are slides)."""
    q = np.asarray(q, np.float64)
    if dof_type is None:
        slide = np.array([n.endswith(("_tx", "_ty", "_tz")) for n in dof_names])
    else:
        slide = np.asarray(dof_type) == SLIDE
    vals = np.where(slide[None, :], q, np.rad2deg(q))
    ok = np.all(np.isfinite(vals), axis=1)
    tmp = f"{path}.partial"
    with open(tmp, "w") as f:
        f.write(f"{name}\nversion=1\nnRows={int(ok.sum())}\nnColumns={len(dof_names) + 1}\ninDegrees=yes\nendheader\n")
        f.write("time\t" + "\t".join(dof_names) + "\n")
        for t, row in zip(np.asarray(time)[ok], vals[ok]):
            f.write(f"{t:.6f}\t" + "\t".join(f"{v:.6f}" for v in row) + "\n")
    os.replace(tmp, path)
    return path
