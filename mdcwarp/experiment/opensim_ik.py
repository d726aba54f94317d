"""OpenSim's inverse kinematics on a TRC file, for the comparison (only where ``opensim`` imports).

Runs ``InverseKinematicsTool`` with every model marker that the TRC holds as a task of weight 1,
writes its ``.mot`` and marker-error report, and returns the RMS/max marker error over frames
[m] (as OpenSim computes it, on its own model) and the frames per second.
"""

from __future__ import annotations

import os
import time

import numpy as np

__all__ = ["opensim_available", "run_opensim_ik", "read_sto"]


def opensim_available() -> bool:
    try:
        import opensim  # noqa: F401
    except ImportError:
        return False
    return True


def read_sto(path: str) -> tuple[list[str], np.ndarray]:
    """Columns and values of an OpenSim storage (.sto / .mot) file."""
    with open(path) as f:
        lines = f.read().splitlines()
    k = next(i for i, ln in enumerate(lines) if ln.strip().lower() == "endheader")
    cols = lines[k + 1].split("\t")
    vals = np.array([[float(x) for x in ln.split("\t")] for ln in lines[k + 2:] if ln.strip()])
    return cols, vals


def run_opensim_ik(model_path: str, trc_path: str, outdir: str, name: str = "opensim", markers=None) -> dict:
    """``markers``: labels to use (default: every model marker in the TRC; pass the labels that
    :func:`mdcwarp.data.read_trc` kept to leave out markers that are never seen)."""
    import opensim as osim

    os.makedirs(outdir, exist_ok=True)
    model = osim.Model(model_path)
    model.initSystem()
    data = osim.MarkerData(trc_path)
    names = data.getMarkerNames()
    labels = {names.get(i) for i in range(names.getSize())}
    tool = osim.InverseKinematicsTool()
    tool.setModel(model)
    tool.setMarkerDataFileName(trc_path)
    tool.setStartTime(data.getStartFrameTime())
    tool.setEndTime(data.getLastFrameTime())
    tasks = tool.getIKTaskSet()
    ms = model.getMarkerSet()
    used = 0
    for i in range(ms.getSize()):
        m = ms.get(i).getName()
        if m in labels and (markers is None or m in markers):
            t = osim.IKMarkerTask()
            t.setName(m)
            t.setApply(True)
            t.setWeight(1.0)
            tasks.cloneAndAppend(t)
            used += 1
    mot = os.path.join(outdir, f"{name}_ik.mot")
    tool.setOutputMotionFileName(mot)
    tool.setResultsDir(outdir)
    tool.set_report_errors(True)
    tool.setName(name)
    t0 = time.perf_counter()
    tool.run()
    wall = time.perf_counter() - t0
    err_file = os.path.join(outdir, f"{name}_ik_marker_errors.sto")
    cols, vals = read_sto(err_file)
    rms = vals[:, cols.index("marker_error_RMS")]
    mx = vals[:, cols.index("marker_error_max")]
    frames = vals.shape[0]
    # the .mot joins the comparison: smoothness of its rotational coordinates (degrees) after 0.5 s
    mcols, mvals = read_sto(mot)
    t = mvals[:, 0]
    rot = [i for i, c in enumerate(mcols) if i > 0 and not c.endswith(("_tx", "_ty", "_tz"))]
    sel = t >= t[0] + 0.5
    dt = float(np.median(np.diff(t)))
    jerk = np.diff(mvals[sel][:, rot], 3, axis=0) / dt ** 3
    return {"solver": "opensim_ik", "markers": used, "frames": frames, "rms_mm": float(1e3 * np.sqrt(np.mean(rms ** 2))),
            "max_mm": float(1e3 * mx.max()), "frames_per_second": frames / wall, "wall_time_s": wall, "mot": mot,
            "coordinates": len(rot), "jerk_rms_deg_s3": float(np.sqrt(np.mean(jerk ** 2)))}
