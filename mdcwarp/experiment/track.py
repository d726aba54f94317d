"""The main job as a library function: config (plain dict) -> model, data, trials -> run -> files.

Experiment scripts only compose the Hydra config and call :func:`run_track`; all Warp set-up
happens in here (safe for Hydra's parallel launchers).
"""

from __future__ import annotations

import json
import logging
import os

import numpy as np

from ..control.tasks import ControllerSettings, TaskSpec
from ..data.markerdata import MarkerData
from ..data.synthetic import tai_chi
from ..model.human import Model, build_human
from ..sim.reconstruct import Reconstruction, SimSettings, Trial

__all__ = ["run_track", "model_from_config", "data_from_config", "settings_from_config", "summarize"]

log = logging.getLogger("mdcwarp")


def model_from_config(mc: dict) -> Model:
    return build_human(stature=float(mc.get("stature", 1.741)), mass=float(mc.get("mass", 73.0)),
                       sex=mc.get("sex", "male"), root=mc.get("root", "floating"),
                       segment_scale=dict(mc.get("segment_scale") or {}), markerset=mc.get("markerset", "cmu41"))


def data_from_config(dc: dict, model: Model) -> MarkerData:
    kind = dc.get("kind", "tai_chi")
    if kind == "tai_chi":
        gen = model
        scale = float(dc.get("gen_scale", 1.0))
        if scale != 1.0:
            gen = build_human(stature=model.stature * scale, mass=model.body_mass * scale ** 3, sex=model.sex,
                              root=model.root, segment_scale=model.segment_scale, markerset="cmu41")
        return tai_chi(duration=float(dc.get("duration", 20.0)), rate=float(dc.get("rate", 60.0)), gen_model=gen,
                       noise_mm=float(dc.get("noise_mm", 0.0)), gaps=int(dc.get("gaps", 0)),
                       gap_length=float(dc.get("gap_length", 0.3)), seed=int(dc.get("seed", 0)),
                       period=float(dc.get("period", 8.0)))
    raise ValueError(f"unknown data kind {kind!r}: use data=tai_chi")


def settings_from_config(sc: dict) -> tuple[SimSettings, ControllerSettings]:
    sim = SimSettings(dt=float(sc.get("dt", 1e-3)), settle=float(sc.get("settle", 1.0)), chunk=int(sc.get("chunk", 256)),
                      qd_limit=float(sc.get("qd_limit", 100.0)),
                      cutoff_hz=None if sc.get("cutoff_hz") is None else float(sc["cutoff_hz"]),
                      max_gap=float(sc.get("max_gap", 0.1)))
    ctrl = ControllerSettings(vmax=float(sc.get("vmax", 1.0)), sr_eps=float(sc.get("sr_eps", 1e-5)),
                              sr_damp=float(sc.get("sr_damp", 1e-2)), joint_limits=bool(sc.get("joint_limits", False)))
    return sim, ctrl


def summarize(result) -> dict:
    """Per-trial summary metrics: RMS error [m] of the controlled markers per level after 0.5 s,
    joint RMS error against truth [rad] where known, status."""
    rms = result.rms_error(0.5)
    out = []
    for t in range(len(result.trials)):
        lev = result.controlled[t]
        d = {"trial": t, "status": result.status[t]}
        for k in range(1, int(lev.max()) + 1):
            sel = lev == k
            with np.errstate(invalid="ignore"):
                d[f"rms_level{k}_mm"] = float(1e3 * np.sqrt(np.nanmean(rms[t, sel] ** 2)))
        d["rms_controlled_mm"] = float(1e3 * np.sqrt(np.nanmean(rms[t, lev > 0] ** 2)))
        if result.q_true is not None:
            sel = result.time >= 0.5
            e = result.q[t, sel] - result.q_true[t, sel]
            d["joint_rms"] = dict(zip(result.dof_names, np.sqrt(np.nanmean(e * e, axis=0)).round(6).tolist()))
        d["params"] = result.trials[t].params
        out.append(d)
    return {"trials": out, "info": result.info}


def run_track(cfg: dict, outdir: str, config_yaml: str = "") -> dict:
    """Run the configured reconstruction, write ``results.h5`` and the figures into ``outdir``."""
    from ..io.hdf5 import write_result
    from ..plot.figures import paper_figures

    os.makedirs(outdir, exist_ok=True)
    model = model_from_config(cfg.get("model", {}))
    data = data_from_config(cfg.get("data", {}), model)
    g = cfg.get("gains", {})
    levels = [list(lv) for lv in cfg.get("markers", {}).get("levels", [])]
    tasks = TaskSpec(levels=levels, kp=g.get("kp", 400.0), kv=g.get("kv", 40.0),
                     posture_kp=float(g.get("posture_kp", 4.0)), posture_kv=float(g.get("posture_kv", 4.0)))
    sim, ctrl = settings_from_config(cfg.get("solver", {}))
    rec = Reconstruction(model, data, [Trial(tasks)], controller=ctrl, sim=sim,
                         device=cfg.get("device", "auto"), dtype=cfg.get("dtype", "float32"))
    log.info("reconstructing %s: %d frames at %g Hz, %d DoF, levels %s on %s (%s)", data.source, data.nframes,
             data.rate, model.n, levels, rec.device, cfg.get("dtype", "float32"))
    result = rec.run(progress=True)
    path = write_result(os.path.join(outdir, cfg.get("results", "results.h5")), result, config_yaml)
    summary = summarize(result)
    with open(os.path.join(outdir, "summary.json"), "w") as f:
        json.dump(summary, f, indent=1)
    figs = paper_figures(result, outdir, int(cfg.get("plot_trial", 0))) if cfg.get("plots", True) else []
    t0 = summary["trials"][0]
    log.info("status %s; RMS controlled-marker error after 0.5 s: %s mm; %.1fx real time (%.2f s wall, compile %.1f s)",
             t0["status"], {k: round(v, 4) for k, v in t0.items() if k.startswith("rms_")},
             result.info["realtime_factor"], result.info["wall_time"], result.info["compile_time"])
    log.info("wrote %s and %d figure files in %s", path, len(figs), outdir)
    return summary
