"""The main job as a library function: config -> model, data, trials -> run -> files.

Experiment scripts only compose the Hydra config and call :func:`run_track`; all Warp set-up
happens in here (safe for Hydra's parallel launchers). The job works on the typed config
(:class:`~mdcwarp.experiment.config.TrackConf`): every default lives in those schemas.
"""

from __future__ import annotations

import json
import logging
import os
import time
import warnings
from dataclasses import asdict, fields, replace

import numpy as np

from ..control.tasks import ControllerSettings
from ..data.markerdata import MarkerData
from ..data.readers import read_markers
from ..fit.scaling import fit_subject, register_markers, scaled_copy
from ..fit.synthetic import range_of_motion, tai_chi
from ..model.human import Model, build_human
from ..sim.reconstruct import Reconstruction
from ..sim.settings import SimSettings
from .config import DataConf, ModelConf, SolverConf, TrackConf
from .sweep import expand_trials, hierarchy_label

__all__ = ["run_track", "build_job", "make_solver", "model_from_config", "data_from_config", "settings_from_config",
           "summarize", "job_config"]

SYNTHETIC = ("tai_chi", "rom")
"""Data kinds generated with a known joint trajectory (noise, gap and model-mismatch options)."""

log = logging.getLogger("mdcwarp")


def job_config(cfg) -> TrackConf:
    """The typed job config from a composed Hydra config, a plain dict (keys it lacks take the
    schemas' defaults) or a TrackConf."""
    if isinstance(cfg, TrackConf):
        return cfg
    from omegaconf import OmegaConf
    from omegaconf.errors import ConfigKeyError

    try:
        return OmegaConf.to_object(OmegaConf.merge(OmegaConf.structured(TrackConf), cfg))
    except ConfigKeyError as e:  # a mistyped or invented key, also one appended with '+'
        known = sorted(f.name for f in fields(e.object_type)) if e.object_type is not None else []
        raise ValueError(f"unknown configuration key {e.full_key!r}: the keys there are {', '.join(known)}") from None


def model_from_config(mc: ModelConf) -> Model:
    return build_human(stature=float(mc.stature), mass=float(mc.mass), sex=mc.sex, root=mc.root,
                       segment_scale=dict(mc.segment_scale or {}), markerset=mc.markerset)


def data_from_config(dc: DataConf, model: Model) -> MarkerData:
    if dc.kind in SYNTHETIC:
        if dc.path:
            raise ValueError(f"data.path={dc.path} is given but data={dc.kind} generates its motion: add data=c3d or "
                             "data=trc to read the file")
        if model.unplaced_markers:
            raise ValueError(f"marker(s) {model.unplaced_markers} have no offset in the marker set: "
                             "synthetic motions need placed markers (fit the set first: experiments/markerset.py)")
        gen = model if float(dc.gen_scale) == 1.0 else scaled_copy(model, float(dc.gen_scale))
        kw = dict(duration=float(dc.duration), rate=float(dc.rate), gen_model=gen, noise_mm=float(dc.noise_mm),
                  gaps=int(dc.gaps), gap_length=float(dc.gap_length), seed=int(dc.seed))
        if dc.kind == "rom":
            return range_of_motion(**kw)
        return tai_chi(period=float(dc.period), **kw)
    if dc.kind in ("c3d", "trc"):
        if not dc.path:
            raise ValueError(f"data={dc.kind} needs data.path=FILE (the marker file to reconstruct)")
        kw = {"first_frame": int(dc.first_frame), "last_frame": dc.last_frame}
        if dc.up:
            kw["up"] = dc.up
        return read_markers(str(dc.path), **kw)
    raise ValueError(f"unknown data kind {dc.kind!r}: use data=tai_chi, data=rom, data=c3d or data=trc")


def _pick(cls, values: dict):
    """An instance of dataclass ``cls`` from the entries of ``values`` it has fields for."""
    names = {f.name for f in fields(cls)}
    return cls(**{k: v for k, v in values.items() if k in names})


def settings_from_config(sc: SolverConf) -> tuple[SimSettings, ControllerSettings]:
    """Solver config group -> (SimSettings, ControllerSettings)."""
    values = asdict(sc)
    return _pick(SimSettings, values), _pick(ControllerSettings, values)


def _marker_metrics(e: np.ndarray, lev: np.ndarray, names) -> dict:
    """Summary metrics [mm] of one trial from its marker errors ``e`` (frames after 0.5 s, M) [m]
    and each marker's level ``lev`` (M,), 0 = not controlled."""
    d = {}
    with np.errstate(invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        rms = np.sqrt(np.nanmean(e * e, axis=0))
        for k in range(1, int(lev.max()) + 1):
            d[f"rms_level{k}_mm"] = float(1e3 * np.sqrt(np.nanmean(rms[lev == k] ** 2)))
        d["rms_controlled_mm"] = float(1e3 * np.sqrt(np.nanmean(rms[lev > 0] ** 2)))
        d["rms_all_mm"] = float(1e3 * np.sqrt(np.nanmean(rms ** 2)))
        d["rms_marker_mm"] = {names[i]: float(1e3 * rms[i]) for i in np.flatnonzero(lev > 0)}
        ctrl = e[:, lev > 0]
        d["max_error_mm"] = float(1e3 * np.nanmax(ctrl)) if ctrl.size else float("nan")
    return d


def _frames(d: dict, flags: np.ndarray, reseats: int) -> dict:
    """The trial's recovery record: re-seats, and the share of frames its metrics cover."""
    d["reseats"] = int(reseats)
    d["frames_flagged"] = int((flags != 0).sum())
    d["frames_tracked_fraction"] = float((flags == 0).mean()) if flags.size else 1.0
    return d


METRICS_START = 0.5
"""[s] the summary metrics cover the frames after this time (the settle phase and the first
transients are left out)."""


def _joint_rms(e: np.ndarray, names) -> dict:
    """Per-coordinate RMS [rad | m] of the joint errors ``e`` (frames, coordinates)."""
    with np.errstate(invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return dict(zip(names, np.sqrt(np.nanmean(e * e, axis=0)).round(6).tolist()))


SUMMARY_UNITS = {
    "rms_level*_mm, rms_controlled_mm, rms_all_mm, rms_marker_mm, max_error_mm": "mm",
    "joint_rms": "rad for angles, m for the root's translation (pelvis_tx, pelvis_ty, pelvis_tz)",
    "frames_tracked_fraction": "1", "reseats, frames_flagged": "count",
    "info.wall_time, info.compile_time": "s", "info.dt": "s", "info.seconds_per_trial_step": "s",
    "subject.stature_m": "m", "subject.static_rms_mm": "mm", "subject.segment_scale": "1 (length factors)",
}
"""Units of summary.json's fields (written into it)."""


def _window_note(d: dict, sel: np.ndarray, duration: float) -> dict:
    if not sel.any():
        d["note"] = (f"trial of {duration:.3g} s has no tracked frame after {METRICS_START} s, where the metrics start: "
                     "they are empty (null)")
    return d


def summarize(result) -> dict:
    """Per-trial summary metrics after 0.5 s over the tracked frames (``Result.tracked``; frames
    flagged re-seated or diverged are excluded and counted): RMS error [mm] of the controlled
    markers per level, of each controlled marker, of all markers; joint RMS error against truth
    [rad | m] where known."""
    out = []
    tracked = result.tracked()
    for t in range(len(result.trials)):
        sel = (result.time >= METRICS_START) & tracked[t]
        d = {"trial": t, "status": result.status[t], "hierarchy": hierarchy_label(result.trials[t].tasks.levels)}
        _window_note(d, sel, float(result.time[-1]) if len(result.time) else 0.0)
        flags = np.zeros(len(result.time), np.uint8) if result.frame_flag is None else result.frame_flag[t]
        _frames(d, flags, 0 if result.reseats is None else result.reseats[t])
        d.update(_marker_metrics(result.marker_error[t, sel], result.controlled[t], result.marker_names))
        if result.angles_true is not None:
            d["joint_rms"] = _joint_rms(result.angles[t, sel] - result.angles_true[t, sel], result.coord_names)
        d["params"] = result.trials[t].params
        out.append(d)
    return {"trials": out, "info": result.info}


def strict_json(obj):
    """``obj`` with every NaN or infinite float as None (JSON ``null``: strict parsers reject NaN),
    numpy scalars and arrays as Python values."""
    if isinstance(obj, dict):
        return {str(k): strict_json(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [strict_json(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return strict_json(obj.tolist())
    if isinstance(obj, (np.floating, float)):
        return float(obj) if np.isfinite(obj) else None
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


def _trim_unseen(d: MarkerData, names) -> MarkerData:
    """``d`` without its leading and trailing frames in which no marker of the set is seen (a subject
    still outside the capture volume): the simulation starts on the first frame that has markers."""
    use = [m for m in names if m in d.labels]
    seen = d.valid[:, d.index(use)].any(1) if use else np.zeros(d.nframes, bool)
    if not seen.any():
        raise ValueError(f"{d.source}: no marker of the marker set is seen in any frame (labels {d.labels})")
    first, last = int(np.argmax(seen)), int(d.nframes - 1 - np.argmax(seen[::-1]))
    if first == 0 and last == d.nframes - 1:
        return d
    log.info("%s: only frames %d-%d of %d see markers of the set; the others are left out (time 0 = frame %d)",
             d.source, first, last, d.nframes, first)
    out = d.select(d.labels, frames=slice(first, last + 1))
    out.meta["first_frame"] = int(d.meta.get("first_frame", 0)) + first
    return out


def _static_trial(dc: DataConf, motion: MarkerData) -> tuple[MarkerData, str]:
    """The frames the subject is fitted on, and their description: the static trial when given (read
    with the motion's ``data.up``), else the motion's first 10 frames that see the most markers."""
    if dc.static:
        kw = {"up": dc.up} if dc.up else {}
        static = read_markers(str(dc.static), **kw)
        return static, f"static trial {dc.static} ({static.nframes} frames)"
    n = min(10, motion.nframes)
    seen = np.convolve(motion.valid.sum(1), np.ones(n), mode="valid")  # markers seen in each window of n frames
    f0 = int(np.argmax(seen))  # the first window that sees the most
    where = f"the motion's frames {f0}-{f0 + n - 1} (no data.static given; the first {n} frames that see the most markers)"
    return motion.select(motion.labels, frames=slice(f0, f0 + n)), where


def fit_subject_from_config(dc: DataConf, model: Model, motion: MarkerData, mass: float) -> tuple[Model, dict]:
    """Scale the subject and place its markers (``data.scale``, ``data.register``); returns the
    model and a record of what the offsets were fitted on (written to the summary and the file)."""
    static, where = _static_trial(dc, motion)
    register = dc.register
    if register not in ("auto", "static", "motion"):
        raise ValueError(f"data.register={register!r}: use auto (static when data.static is given, else motion), static or motion")
    if register == "auto":
        register = "static" if dc.static else "motion"
    if dc.scale:
        model, fit = fit_subject(model, static, mass=mass, fitted_on=where)
        record = {"stature_m": fit.stature, "segment_scale": fit.segment_scale, "static_rms_mm": 1e3 * fit.rms_after,
                  "warnings": fit.warnings}
    else:
        if model.unplaced_markers:
            raise ValueError(f"marker(s) {model.unplaced_markers} have no offset in the marker set: keep data.scale=true "
                             "to fit them from the static trial")
        model, before, after = register_markers(model, static)
        log.info("markers registered on %s without scaling: fit RMS %.1f mm -> %.1f mm", where, 1e3 * before, 1e3 * after)
        record = {"stature_m": model.stature, "segment_scale": dict(model.segment_scale), "static_rms_mm": 1e3 * after,
                  "warnings": []}
    record["scaled"] = bool(dc.scale)
    record["offsets_fitted_on"] = where
    if register == "motion" and dc.static:  # opt-in: re-register the offsets on the motion's first second
        first = motion.select(motion.labels, frames=slice(0, max(2, int(motion.rate))))
        model, before, after = register_markers(model, first)
        log.info("markers re-registered on the first second of the motion (data.register=motion): fit RMS %.1f mm -> "
                 "%.1f mm; the scored data took part in the fit", 1e3 * before, 1e3 * after)
        record["offsets_fitted_on"] = f"{where}, then re-registered on the motion's first second"
    record["registration"] = "motion" if (register == "motion" or not dc.static) else "static"
    return model, record


def build_job(cfg, subject: dict | None = None):
    """Models, data items and trials of a job (sweeps expanded into the trial axis). For marker
    files the subject is scaled and the markers placed first (:func:`fit_subject_from_config`);
    what they were fitted on goes into ``subject`` when a dict is given."""
    cfg = job_config(cfg)
    mc, dc = cfg.model, cfg.data
    levels = [list(lv) for lv in cfg.markers.levels]
    data_keys = list(dict.fromkeys(cfg.sweep.seeds)) if cfg.sweep.seeds else [None]  # one data item per seed
    base_model = model_from_config(mc)
    data = []
    if dc.kind in SYNTHETIC:
        for seed in data_keys:
            data.append(data_from_config(dc if seed is None else replace(dc, seed=seed), base_model))
    else:
        if any(seed is not None for seed in data_keys):
            raise ValueError("sweep.seeds applies to synthetic data only (data=tai_chi or data=rom)")
        data.append(_trim_unseen(data_from_config(dc, base_model), base_model.marker_names))
        missing = [m for m in base_model.marker_names if m not in data[0].labels]
        unmapped = [m for m in data[0].labels if m not in base_model.marker_names]
        if unmapped:
            log.info("labels in %s without a model marker (ignored): %s", data[0].source, unmapped)
        if missing:
            log.info("model markers (%s) absent from the data: %s", mc.markerset, missing)
        base_model, record = fit_subject_from_config(dc, base_model, data[0], float(mc.mass))
        if subject is not None:
            subject.update(record)
    if any("*" in lv for lv in levels):  # markers=all: every model marker the data contain
        seen = set().union(*({lb for lb, v in zip(d.labels, d.valid.any(0)) if v} for d in data))
        every = [m for m in base_model.marker_names if m in seen]
        levels = [[m for x in lv for m in (every if x == "*" else [x])] for lv in levels]
    trials, model_keys, data_keys = expand_trials(levels, cfg.gains, cfg.sweep)
    models = [scaled_copy(base_model, scale, dict(segs)) for scale, segs in model_keys]
    return models, data, trials


def make_solver(cfg, models, data, trials):
    """Direct marker control (solver=dmc) or the per-frame IK baseline (solver=ik) for the batch."""
    cfg = job_config(cfg)
    sc = cfg.solver
    if sc.name == "ik":
        from ..baselines.ik import IKSettings, InverseKinematics

        ik = IKSettings(iters=int(sc.iterations), damping=float(sc.ik_damping),
                        cutoff_hz=None if sc.cutoff_hz is None else float(sc.cutoff_hz))
        return InverseKinematics(models, data, trials, ik, device=cfg.device, dtype=cfg.dtype)
    if sc.name != "dmc":
        raise ValueError(f"solver.name={sc.name!r}: use solver=dmc or solver=ik")
    sim, ctrl = settings_from_config(sc)
    return Reconstruction(models, data, trials, controller=ctrl, sim=sim, device=cfg.device, dtype=cfg.dtype)


def _should_stream(cfg: TrackConf, rec) -> bool:
    """Stream frames to the file when asked, or ('auto') when they would not fit comfortably in memory."""
    mode = str(cfg.stream).lower()
    if not isinstance(rec, Reconstruction) or mode in ("false", "0", "no"):  # the IK baseline keeps its frames
        return False
    if mode in ("true", "1", "yes"):
        return True
    per_frame = rec.T * (4 * rec.n + 7 * rec.M + 2 * max(rec.L, 1) + 4) * np.dtype(rec.dtype).itemsize
    return per_frame * rec.nframes > 2 * 1024 ** 3


def summarize_file(path: str, meta) -> dict:
    """Per-trial summary metrics computed from a results file, trial by trial (bounded memory)."""
    import h5py

    rows = []
    with h5py.File(path, "r") as f:
        times = f["time"][()]
        late = times >= METRICS_START
        lev_all = f["controlled_level"][()]
        names = [m.decode() if isinstance(m, bytes) else m for m in f["marker"][()]]
        for t in range(lev_all.shape[0]):
            flags = f["frame_flag"][t]
            sel = late & (flags == 0)
            d = {"trial": t, "status": meta.status[t], "hierarchy": hierarchy_label(meta.trials[t].tasks.levels)}
            _window_note(d, sel, float(times[-1]) if len(times) else 0.0)
            _frames(d, flags, f["reseats"][t] if "reseats" in f else 0)
            d.update(_marker_metrics(f["marker_error"][t][sel], lev_all[t], names))
            if "angles_true" in f:  # as summarize() does in memory
                coords = [c.decode() if isinstance(c, bytes) else c for c in f["coordinate"][()]]
                d["joint_rms"] = _joint_rms(f["angles"][t][sel] - f["angles_true"][t][sel], coords)
            d["params"] = meta.trials[t].params
            rows.append(d)
    return {"trials": rows, "info": meta.info}


def paper_figures_for(result, outdir: str, label: int, k: int) -> list[str]:
    """The paper's figures of row ``k`` of ``result``, named after trial ``label``."""
    from ..plot.figures import paper_figures

    paths = paper_figures(result, outdir, k)
    if label != k:  # rename trial{k} -> trial{label}
        out = []
        for p in paths:
            q = p.replace(f"trial{k}.", f"trial{label}.")
            os.replace(p, q)
            out.append(q)
        paths = out
    return paths


def run_track(cfg, outdir: str, config_yaml: str = "", overrides: list[str] | None = None) -> dict:
    """Run the configured reconstruction (all sweep points as one batch), write ``results.h5``,
    ``summary.json`` and the figures into ``outdir``."""
    from ..io.hdf5 import ResultWriter, read_trials, write_result
    from ..plot import sweeps as sweep_plots
    from ..plot.figures import save

    cfg = job_config(cfg)
    os.makedirs(outdir, exist_ok=True)
    subject = {}
    models, data, trials = build_job(cfg, subject)
    log.info("setting up %d trial(s): goal splines, start postures, kernels", len(trials))
    rec = make_solver(cfg, models, data, trials)
    log.info("reconstructing %s: %d frames at %g Hz, %d DoF, %d trial(s) (%d model variant(s), %d data item(s)) on %s (%s)",
             data[0].source, data[0].nframes, data[0].rate, models[0].n, len(trials), len(models), len(data),
             rec.device, cfg.dtype)
    path = os.path.join(outdir, cfg.results)
    attrs = {"overrides": " ".join(overrides or [])}
    if subject:  # which data the marker offsets were fitted on, and the fitted subject
        attrs.update({"subject_offsets_fitted_on": subject["offsets_fitted_on"], "subject_registration": subject["registration"],
                      "subject_stature_m": subject["stature_m"], "subject_static_rms_mm": subject["static_rms_mm"],
                      "subject_segment_scale": json.dumps(subject["segment_scale"])})
    if _should_stream(cfg, rec):
        m0 = models[0]
        names = {"qpos": m0.q_names, "dof": m0.dof_names, "coordinate": m0.coord_names,
                 "opensim_coordinate": rec.opensim_names}
        writer = ResultWriter(path, rec.T, np.arange(rec.nframes) / data[0].rate, names, m0.marker_names, rec.L,
                              rec.dtype)
        try:
            meta = rec.run(progress=True, sink=writer.write, keep=False)
            writer.close(meta, config_yaml, attrs)
        except BaseException:
            writer.abort()
            raise
        log.info("streamed the recorded frames to %s (host memory bounded by one chunk)", path)
        summary = summarize_file(path, meta)
        result = None
    else:
        result = rec.run(progress=True)
        write_result(path, result, config_yaml, attrs=attrs)
        summary = summarize(result)
    rows = summary["trials"]
    best = min((r for r in rows if r["status"] == "ok" and np.isfinite(r["rms_controlled_mm"])),
               key=lambda r: r["rms_controlled_mm"], default=None)
    summary["best"] = best
    if subject:
        summary["subject"] = subject
    summary["units"] = SUMMARY_UNITS
    summary["metrics_start_s"] = METRICS_START
    figs = []
    pt = int(cfg.plot_trial) if best is None or len(rows) == 1 else best["trial"]
    if result is None:  # streamed: the figures read their trial back from the file
        result = read_trials(path, [trials[pt]], [pt])
        trial_map = {pt: 0}
    else:
        trial_map = {t: t for t in range(len(trials))}
    if cfg.plots:
        t_fig = time.perf_counter()
        log.info("drawing the figures of trial %d (PNG and PDF)%s", pt, " and the sweep comparisons" if len(rows) > 1 else "")
        figs += paper_figures_for(result, outdir, pt, trial_map[pt])
        keys = set().union(*(r["params"].keys() for r in rows))
        if {"kp", "kv"} <= keys:
            figs += save(sweep_plots.plot_gain_heatmap(rows, "kp", "kv"), os.path.join(outdir, "sweep_gains"))
        elif {"kp", "kv_ratio"} <= keys:
            figs += save(sweep_plots.plot_gain_heatmap(rows, "kp", "kv_ratio"), os.path.join(outdir, "sweep_gains"))
        if "hierarchy" in keys:
            figs += save(sweep_plots.plot_hierarchies(rows), os.path.join(outdir, "sweep_hierarchies"))
        for k in sorted(keys):
            if k == "stature_scale" or k.startswith("scale_"):
                figs += save(sweep_plots.plot_scale_curve(rows, k), os.path.join(outdir, f"sweep_{k}"))
        log.info("drew %d figure file(s) in %.1f s", len(figs), time.perf_counter() - t_fig)
    from ..io.opensim import write_mot

    k = trial_map[pt]
    figs.append(write_mot(os.path.join(outdir, f"motion_trial{pt}.mot"), result.time, result.opensim_angles[k],
                          result.opensim_names, name=f"mdcwarp trial {pt}"))
    if cfg.animate:
        from ..dynamics import Dynamics
        from ..plot.animate import animate_trial, animation_frames

        fps = float(cfg.animate_fps)
        model = models[trials[pt].model]
        frames = animation_frames(result, k, fps)
        t_gif = time.perf_counter()
        log.info("rendering the stick-figure GIF of trial %d (%d frames at %g fps)", pt, len(frames), fps)
        segments = Dynamics(model, trials=len(frames), dtype="float64", device="cpu").segment_positions(
            result.q[k, frames].astype(np.float64))
        figs.append(animate_trial(result, frames, segments, model.segment_parent,
                                  os.path.join(outdir, f"motion_trial{pt}.gif"), k, fps))
        log.info("rendered %s in %.1f s", figs[-1], time.perf_counter() - t_gif)
    ok = sum(r["status"] == "ok" for r in rows)
    recovered = sum(r["status"] == "recovered" for r in rows)
    diverged = sum(r["status"] == "diverged" for r in rows)
    if recovered or diverged:
        log.warning("%d trial(s) re-seated after diverging and %d frozen (their metrics exclude the flagged frames: "
                    "summary.json frames_flagged, results frame_flag)", recovered, diverged)
    log.info("%d/%d trial(s) ok; %.1f s wall for %d trial(s) (%.3g s per trial-step, compile %.1f s)", ok, len(rows),
             result.info["wall_time"], len(rows), result.info["seconds_per_trial_step"], result.info["compile_time"])
    if best is not None:
        log.info("best trial %d %s: RMS controlled-marker error after 0.5 s %.4f mm (%s)", best["trial"], best["params"],
                 best["rms_controlled_mm"], {k: round(v, 4) for k, v in best.items() if k.startswith("rms_level")})
    _write_summary(os.path.join(outdir, "summary.json"), summary)  # last: its presence marks the job complete
    log.info("wrote %s, summary.json and %d figure/motion file(s) in %s", path, len(figs), outdir)
    return summary


def _write_summary(path: str, summary: dict) -> None:
    """``summary.json``, written under a temporary name and renamed (gather counts a job whose
    summary exists: it is the last file the job writes)."""
    tmp = path + ".partial"
    try:
        with open(tmp, "w") as f:
            json.dump(strict_json(summary), f, indent=1, allow_nan=False)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)
