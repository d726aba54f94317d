"""Direct marker control against per-frame IK on the same trials (same model, markers, data).

Metrics per solver and trial: RMS marker error of every used marker [mm] and overall, RMS joint
jerk of the hinge coordinates [deg/s^3] (smoothness), joint RMS error against the truth where it
is known [deg], frames per second. OpenSim's IK joins the comparison when the ``opensim`` package
is importable (it is skipped with a message otherwise).
"""

from __future__ import annotations

import json
import logging
import os
import warnings
from dataclasses import replace

import numpy as np

from .opensim_ik import opensim_available, run_opensim_ik
from .summary import strict_json
from .track import build_job, job_config, make_solver

__all__ = ["run_compare", "solver_metrics"]

log = logging.getLogger("mdcwarp")


def solver_metrics(result, t0: float = 0.5) -> list[dict]:
    sel = result.time >= t0
    rate = 1.0 / (result.time[1] - result.time[0])
    hinge = np.array([not n.endswith(("_tx", "_ty", "_tz")) for n in result.coord_names])
    out = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        for t in range(len(result.trials)):
            used = result.controlled[t] > 0
            e = result.marker_error[t, sel][:, used]
            d = {"trial": t, "status": result.status[t],
                 "rms_marker_mm": {m: float(1e3 * np.sqrt(np.nanmean(e[:, k] ** 2)))
                                   for k, m in enumerate(np.array(result.marker_names)[used])},
                 "rms_mm": float(1e3 * np.sqrt(np.nanmean(e ** 2))), "max_mm": float(1e3 * np.nanmax(e))}
            q = result.angles[t, sel][:, hinge].astype(np.float64)
            jerk = np.diff(q, 3, axis=0) * rate ** 3
            d["jerk_rms_deg_s3"] = float(np.rad2deg(np.sqrt(np.nanmean(jerk ** 2))))
            if result.angles_true is not None:
                err = np.rad2deg(result.angles[t, sel][:, hinge] - result.angles_true[t, sel][:, hinge])
                per = np.sqrt(np.nanmean(err ** 2, axis=0))
                d["joint_rms_deg"] = dict(zip(np.array(result.coord_names)[hinge], per.round(4).tolist()))
                d["joint_rms_deg_median"] = float(np.median(per))
                d["joint_rms_deg_mean"] = float(np.mean(per))
            d["frames_per_second"] = float(len(result.time) / result.info["wall_time"])
            out.append(d)
    return out


def _bars(metrics: dict, key: str, ylabel: str, title: str = ""):
    """Grouped bars of ``metrics[solver][0][key]`` (a dict name -> value) for every solver (log y)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    solvers = list(metrics)
    names = list(metrics[solvers[0]][0][key])
    fig, ax = plt.subplots(figsize=(max(6, 0.3 * len(names) + 2), 4), layout="constrained")
    w = 0.8 / len(solvers)
    for i, s in enumerate(solvers):
        ax.bar(np.arange(len(names)) + i * w, [metrics[s][0][key][x] for x in names], w, label=s)
    ax.set_xticks(np.arange(len(names)) + 0.4 - w / 2, names, rotation=90, fontsize=7)
    ax.set_ylabel(ylabel)
    ax.set_yscale("log")
    ax.grid(alpha=0.3, axis="y", which="both")
    ax.legend()
    ax.set_title(title, fontsize=8)
    return fig


def _plot(metrics: dict, outdir: str) -> list[str]:
    from ..plot.figures import save

    metrics = {k: v for k, v in metrics.items() if "rms_marker_mm" in v[0]}  # OpenSim's own model: not per marker
    title = ", ".join(f"{s}: {m[0]['rms_mm']:.2f} mm, jerk {m[0]['jerk_rms_deg_s3']:.3g} deg/s$^3$, "
                      f"{m[0]['frames_per_second']:.0f} fps" for s, m in metrics.items())
    paths = save(_bars(metrics, "rms_marker_mm", "RMS marker error [mm]", title), os.path.join(outdir, "compare_markers"))
    if "joint_rms_deg" in next(iter(metrics.values()))[0]:
        paths += save(_bars(metrics, "joint_rms_deg", "joint RMS error vs truth [deg]"),
                      os.path.join(outdir, "compare_joints"))
    return paths


def run_compare(cfg, outdir: str, config_yaml: str = "") -> dict:
    """Run direct marker control and IK on the configured trials; write both result files,
    ``compare.json`` and the comparison figures into ``outdir``."""
    from ..io.hdf5 import write_result

    cfg = job_config(cfg)
    os.makedirs(outdir, exist_ok=True)
    models, data, trials = build_job(cfg)
    metrics = {}
    for name in ("dmc", "ik"):
        c = replace(cfg, solver=replace(cfg.solver, name=name))
        res = make_solver(c, models, data, trials).run(progress=True)
        write_result(os.path.join(outdir, f"results_{name}.h5"), res, config_yaml, attrs={"solver": name})
        metrics[name] = solver_metrics(res)
        m = metrics[name][0]
        log.info("%s: RMS marker error %.2f mm (max %.1f), jerk %.3g deg/s^3, joint RMS vs truth %s deg, %.0f frames/s",
                 name, m["rms_mm"], m["max_mm"], m["jerk_rms_deg_s3"],
                 "n/a" if "joint_rms_deg_median" not in m else f"{m['joint_rms_deg_median']:.3f} (median)",
                 m["frames_per_second"])
    dc = cfg.data
    if not opensim_available():
        log.info("opensim is not installed: OpenSim IK skipped (pip install opensim adds it)")
    elif dc.kind != "trc" or not dc.opensim_model:
        log.info("OpenSim IK skipped: it needs data=trc and data.opensim_model=MODEL.osim")
    else:
        r = run_opensim_ik(str(dc.opensim_model), str(dc.path), os.path.join(outdir, "opensim"),
                           markers=set(data[0].labels))
        metrics["opensim_ik"] = [r]
        log.info("opensim_ik (its own model, %d markers): RMS marker error %.2f mm (max %.1f), jerk %.3g deg/s^3 "
                 "(%d coordinates), %.0f frames/s", r["markers"], r["rms_mm"], r["max_mm"], r["jerk_rms_deg_s3"],
                 r["coordinates"], r["frames_per_second"])
    with open(os.path.join(outdir, "compare.json"), "w") as f:
        json.dump(strict_json(metrics), f, indent=1, allow_nan=False)
    _plot(metrics, outdir)
    log.info("wrote compare.json and the comparison figures in %s", outdir)
    return metrics
