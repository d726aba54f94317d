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
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field, fields, replace

import numpy as np

from .._warp import available_cores
from ..data.markerdata import MarkerData
from ..data.outliers import drop_rigid_outliers
from ..data.readers import read_markers
from ..fit.functional import functional_centres
from ..fit.scaling import fit_subject, register_markers, scaled_copy
from ..fit.synthetic import range_of_motion, tai_chi
from ..model.human import Model, build_human, markersets_naming
from ..sim.reconstruct import Reconstruction
from ..sim.settings import Trial
from .config import DataConf, ModelConf, TrackConf, check_solver_settings, settings_from_config
from .recordings import Recording, levels_seen_in, recordings_from_config
from .summary import (
    METRICS_START,
    SUMMARY_UNITS,
    best_trial,
    strict_json,
    summarize,
    summarize_file,
    write_summary,
)
from .sweep import expand_trials

__all__ = ["run_track", "build_job", "build_batches", "Batch", "make_solver", "model_from_config", "data_from_config",
           "job_config"]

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


def _trim_unseen(d: MarkerData, names, markerset: str = "") -> MarkerData:
    """``d`` without its leading and trailing frames in which no marker of the set is seen (a subject
    still outside the capture volume): the simulation starts on the first frame that has markers."""
    use = [m for m in names if m in d.labels]
    seen = d.valid[:, d.index(use)].any(1) if use else np.zeros(d.nframes, bool)
    if not seen.any():
        sets = [f"model.markerset={n} ({k} of {len(d.labels)} labels)" for n, k in markersets_naming(d.labels)]
        raise ValueError(f"{d.source}: no marker of the marker set {markerset!r} is seen in any frame; "
                         + (f"the file's labels match {', '.join(sets)}" if sets else
                            f"write a marker set naming its labels {d.labels[:8]}... (README: Your own motion-capture files)"))
    first, last = int(np.argmax(seen)), int(d.nframes - 1 - np.argmax(seen[::-1]))
    if first == 0 and last == d.nframes - 1:
        return d
    log.info("%s: only frames %d-%d of %d see markers of the set; the others are left out (time 0 = frame %d)",
             d.source, first, last, d.nframes, first)
    out = d.select(d.labels, frames=slice(first, last + 1))
    out.meta["first_frame"] = int(d.meta.get("first_frame", 0)) + first
    return out


def without_outliers(dc: DataConf, d: MarkerData, model: Model) -> MarkerData:
    """``d`` with the samples that break ``model``'s rigid marker groups as gaps (``data.drop_outliers``)."""
    return drop_rigid_outliers(d, model.marker_groups)[0] if dc.drop_outliers else d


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


def functional_centres_of(dc: DataConf, model: Model, static: MarkerData) -> list:
    """The joint centres and knee axes of ``data.functional`` (read with the motion's ``data.up``) in
    the static trial's coordinates; a trial that moves no joint enough gives none, with a WARNING."""
    functional = read_markers(str(dc.functional), **({"up": dc.up} if dc.up else {}))
    centres = functional_centres(model, static, without_outliers(dc, functional, model))
    if not centres:
        log.warning("functional trial %s: no joint moved far enough to fit its centre (hip, trunk and head circles, knee "
                    "bends are needed): the subject is fitted on the static trial alone", dc.functional)
    return centres


def fit_subject_from_config(dc: DataConf, model: Model, motion: MarkerData, mass: float) -> tuple[Model, dict]:
    """Scale the subject and place its markers (``data.scale``, ``data.register``); returns the
    model and a record of what the offsets were fitted on (written to the summary and the file)."""
    static, where = _static_trial(dc, motion)
    if dc.static:
        static = without_outliers(dc, static, model)
    register = dc.register
    if register not in ("auto", "static", "motion"):
        raise ValueError(f"data.register={register!r}: use auto (static when data.static is given, else motion), static or motion")
    if register == "auto":
        register = "static" if dc.static else "motion"
    if dc.functional and not dc.scale:
        raise ValueError("data.functional gives joint centres to the subject fit: keep data.scale=true, or drop data.functional")
    if dc.scale:
        if dc.functional and not dc.static:
            raise ValueError("data.functional needs data.static: the joint centres are placed in the static trial's frame")
        centres = functional_centres_of(dc, model, static) if dc.functional else None
        model, fit = fit_subject(model, static, mass=mass, fitted_on=where, centres=centres, feet_flat=dc.feet_flat, standing=dc.standing and bool(dc.static))
        turn = fit.feet_levelled
        record = {"stature_m": fit.stature, "segment_scale": fit.segment_scale, "static_rms_mm": 1e3 * fit.rms_after,
                  "warnings": fit.warnings, "functional_centres": {k: 1e3 * v for k, v in fit.centres.items()}}
    else:
        if model.unplaced_markers:
            raise ValueError(f"marker(s) {model.unplaced_markers} have no offset in the marker set: keep data.scale=true "
                             "to fit them from the static trial")
        model, before, after, turn = register_markers(model, static, feet_flat=dc.feet_flat)
        log.info("markers registered on %s without scaling: fit RMS %.1f mm -> %.1f mm", where, 1e3 * before, 1e3 * after)
        record = {"stature_m": model.stature, "segment_scale": dict(model.segment_scale), "static_rms_mm": 1e3 * after,
                  "warnings": [], "functional_centres": {}}
    record.update(scaled=bool(dc.scale), offsets_fitted_on=where, feet_levelled_deg={k: float(np.degrees(v)) for k, v in turn.items()})
    if register == "motion" and dc.static:  # opt-in: re-register the offsets on the motion's first second
        first = motion.select(motion.labels, frames=slice(0, max(2, int(motion.rate))))
        model, before, after, _ = register_markers(model, first)
        log.info("markers re-registered on the first second of the motion (data.register=motion): fit RMS %.1f mm -> "
                 "%.1f mm; the scored data took part in the fit", 1e3 * before, 1e3 * after)
        record["offsets_fitted_on"] = f"{where}, then re-registered on the motion's first second"
    record["registration"] = "motion" if (register == "motion" or not dc.static) else "static"
    return model, record


@dataclass
class Batch:
    """One Reconstruction's share of a job: recordings of one marker set and capture rate (or the
    synthetic data items), their fitted models (one per recording and sweep scale), the trials
    (recordings x sweep points) and, per data item, its label and subject record."""

    models: list
    data: list
    trials: list
    labels: list = field(default_factory=list)
    subjects: list = field(default_factory=list)


def _recording_items(cfg: TrackConf, r: Recording) -> tuple[Model, list, list, dict]:
    """The fitted model, data items, hierarchy and subject record of recording ``r``."""
    mc, dc = replace(cfg.model, markerset=r.markerset), r.data
    levels = [list(lv) for lv in r.levels]
    data_keys = list(dict.fromkeys(cfg.sweep.seeds)) if cfg.sweep.seeds else [None]  # one data item per seed
    base_model = model_from_config(mc)
    data, record = [], {}
    if dc.kind in SYNTHETIC:
        for seed in data_keys:
            data.append(data_from_config(dc if seed is None else replace(dc, seed=seed), base_model))
    else:
        if any(seed is not None for seed in data_keys):
            raise ValueError("sweep.seeds applies to synthetic data only (data=tai_chi or data=rom)")
        data.append(without_outliers(dc, _trim_unseen(data_from_config(dc, base_model), base_model.marker_names, mc.markerset), base_model))
        missing = [m for m in base_model.marker_names if m not in data[0].labels]
        unmapped = [m for m in data[0].labels if m not in base_model.marker_names]
        if unmapped:
            log.info("labels in %s without a model marker (ignored): %s", data[0].source, unmapped)
        if missing:
            log.info("model markers (%s) absent from the data: %s", mc.markerset, missing)
        base_model, record = fit_subject_from_config(dc, base_model, data[0], float(mc.mass))
        record["outlier_samples"] = int(data[0].meta.get("rigid_outliers", 0))
    if any("*" in lv for lv in levels):  # markers=all: every model marker the data contain
        seen = set().union(*(d.seen for d in data))
        every = [m for m in base_model.marker_names if m in seen]
        levels = [[m for x in lv for m in (every if x == "*" else [x])] for lv in levels]
    elif dc.kind not in SYNTHETIC:
        levels = levels_seen_in(levels, data[0], base_model.marker_names)
    return base_model, data, levels, record


def build_batches(cfg) -> list[Batch]:
    """The job as batches (one Reconstruction each): its recordings (``data.path`` or
    ``data.paths``, :mod:`~mdcwarp.experiment.recordings`) fitted one by one, then grouped by marker
    set and capture rate, in order of first appearance; sweeps multiply with the recordings. With
    several recordings each trial's ``params`` name its ``recording``."""
    cfg = job_config(cfg)
    recordings = recordings_from_config(cfg)
    several = len(recordings) > 1
    batches: dict[tuple, Batch] = {}
    for r in recordings:
        base_model, data, levels, record = _recording_items(cfg, r)
        trials, model_keys, _ = expand_trials(levels, cfg.gains, cfg.sweep)
        b = batches.setdefault((r.markerset, data[0].rate), Batch([], [], []))
        m0, d0 = len(b.models), len(b.data)
        b.models += [scaled_copy(base_model, scale, dict(segs)) for scale, segs in model_keys]
        b.data += data
        b.labels += [r.label] * len(data)
        b.subjects += [record] * len(data)
        for tr in trials:
            params = {"recording": r.label, **tr.params} if several else tr.params
            b.trials.append(Trial(tr.tasks, model=m0 + tr.model, data=d0 + tr.data, params=params))
    return list(batches.values())


def build_job(cfg, subject: dict | None = None):
    """Models, data items and trials of a job of one batch (sweeps expanded into the trial axis;
    :func:`build_batches` for several recordings). For marker files the subject is scaled and the
    markers placed first (:func:`fit_subject_from_config`); what they were fitted on goes into
    ``subject`` when a dict is given."""
    batches = build_batches(cfg)
    if len(batches) > 1:
        raise ValueError(f"this job takes recordings of one marker set and capture rate, and data.paths gives "
                         f"{len(batches)} kinds: split data.paths by marker set and rate (experiments/track.py runs "
                         "them all in one job)")
    b = batches[0]
    if subject is not None and b.subjects and b.subjects[0]:
        subject.update(b.subjects[0])
    return b.models, b.data, b.trials


def make_solver(cfg, models, data, trials):
    """Direct marker control (solver=dmc) or the per-frame IK baseline (solver=ik) for the batch."""
    cfg = job_config(cfg)
    sc = cfg.solver
    if sc.name == "ik":
        from ..baselines.ik import IKSettings, InverseKinematics

        ik = IKSettings(iters=int(sc.iterations), damping=float(sc.ik_damping),
                        cutoff_hz=None if sc.cutoff_hz is None else float(sc.cutoff_hz), threads=sc.threads)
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


def _subject_attrs(subject: dict) -> dict:
    return {"subject_offsets_fitted_on": subject["offsets_fitted_on"], "subject_registration": subject["registration"],
            "subject_stature_m": subject["stature_m"], "subject_static_rms_mm": subject["static_rms_mm"],
            "subject_segment_scale": json.dumps(subject["segment_scale"]), "subject_feet_levelled_deg": json.dumps(subject["feet_levelled_deg"]),
            "subject_functional_centres_mm": json.dumps(subject["functional_centres"])}


def _solver_for(cfg: TrackConf, b: Batch, k: int, nbatches: int):
    """The batch's solver, set up (goal splines, start postures) and announced."""
    where = f"batch {k + 1}/{nbatches}: " if nbatches > 1 else ""
    log.info("%ssetting up %d trial(s): goal splines, start postures, kernels", where, len(b.trials))
    rec = make_solver(cfg, b.models, b.data, b.trials)
    what = b.data[0].source if len(b.data) == 1 else f"{len(b.data)} recordings ({', '.join(dict.fromkeys(b.labels))})"
    log.info("%sreconstructing %s: %d frames at %g Hz, %d DoF, %d trial(s) (%d model variant(s), %d data item(s)) on %s (%s)",
             where, what, max(d.nframes for d in b.data), b.data[0].rate, b.models[0].n, len(b.trials), len(b.models),
             len(b.data), rec.device, cfg.dtype)
    return rec


def _figures_and_motions(cfg: TrackConf, outdir: str, result, path: str, batches: list, per_recording: dict,
                         several: bool, ntrials: int) -> list[str]:
    """The paper's figures, the sweep comparisons and the ``.mot`` of each recording's best trial
    (``plot_trial`` where none is ok, or the only trial); ``result`` None: read back from ``path``."""
    from ..io.hdf5 import read_trials
    from ..io.opensim import write_mot
    from ..plot import sweeps as sweep_plots
    from ..plot.figures import save

    trials = [tr for b in batches for tr in b.trials]
    batch_of = [b for b in batches for _ in b.trials]  # each trial's batch (its model variants)
    figs = []
    for lb, rs in per_recording.items():  # the figures of each recording's best trial
        b_r = best_trial(rs)
        pt = (int(cfg.plot_trial) if not several else rs[0]["trial"]) if b_r is None or ntrials == 1 else b_r["trial"]
        if result is None:  # streamed: the figures read their trial back from the file
            shown, k = read_trials(path, [trials[pt]], [pt]), 0
        elif several:
            shown, k = result.subset([pt]), 0
        else:
            shown, k = result, pt
        tag = f"_{lb.replace('/', '_')}" if several else ""
        if cfg.plots:
            log.info("drawing the figures of trial %d%s (PNG and PDF)%s", pt, f" ({lb})" if several else "",
                     " and the sweep comparisons" if len(rs) > 1 else "")
            figs += paper_figures_for(shown, outdir, pt, k)
            keys = set().union(*(r["params"].keys() for r in rs))
            if {"kp", "kv"} <= keys:
                figs += save(sweep_plots.plot_gain_heatmap(rs, "kp", "kv"), os.path.join(outdir, f"sweep_gains{tag}"))
            elif {"kp", "kv_ratio"} <= keys:
                figs += save(sweep_plots.plot_gain_heatmap(rs, "kp", "kv_ratio"), os.path.join(outdir, f"sweep_gains{tag}"))
            if "hierarchy" in keys:
                figs += save(sweep_plots.plot_hierarchies(rs), os.path.join(outdir, f"sweep_hierarchies{tag}"))
            for key in sorted(keys):
                if key == "stature_scale" or key.startswith("scale_"):
                    figs += save(sweep_plots.plot_scale_curve(rs, key), os.path.join(outdir, f"sweep_{key}{tag}"))
        own = shown.trial_frames(k)
        figs.append(write_mot(os.path.join(outdir, f"motion_trial{pt}.mot"), shown.time[:own], shown.opensim_angles[k, :own],
                              shown.opensim_names, name=f"mdcwarp trial {pt}" + (f" ({lb})" if several else "")))
        if cfg.animate:
            from ..dynamics import Dynamics
            from ..plot.animate import animate_trial, animation_frames

            fps = float(cfg.animate_fps)
            model = batch_of[pt].models[trials[pt].model]
            frames = animation_frames(shown, k, fps)
            t_gif = time.perf_counter()
            log.info("rendering the stick-figure GIF of trial %d (%d frames at %g fps)", pt, len(frames), fps)
            segments = Dynamics(model, trials=len(frames), dtype="float64", device="cpu").segment_positions(
                shown.q[k, frames].astype(np.float64))
            figs.append(animate_trial(shown, frames, segments, model.segment_parent,
                                      os.path.join(outdir, f"motion_trial{pt}.gif"), k, fps))
            log.info("rendered %s in %.1f s", figs[-1], time.perf_counter() - t_gif)
    return figs


def run_track(cfg, outdir: str, config_yaml: str = "", overrides: list[str] | None = None) -> dict:
    """Run the configured reconstruction (all sweep points, and the recordings of one marker set
    and rate, as one batch), write ``results.h5``, ``summary.json`` and the figures into ``outdir``."""
    cfg = job_config(cfg)
    check_solver_settings(cfg.solver)
    os.makedirs(outdir, exist_ok=True)
    with ThreadPoolExecutor(1, thread_name_prefix="mdcwarp-write") as background:
        return _run_track(cfg, outdir, config_yaml, overrides, background)


def _run_track(cfg: TrackConf, outdir: str, config_yaml: str, overrides, background: ThreadPoolExecutor) -> dict:
    from ..io.hdf5 import ResultWriter, write_result
    from ..result import merge_results

    stages, t_stage = {}, time.perf_counter()
    writing = None
    batches = build_batches(cfg)
    labels = list(dict.fromkeys(lb for b in batches for lb in b.labels))
    several = len(labels) > 1
    subjects = {lb: rec for b in batches for lb, rec in zip(b.labels, b.subjects) if rec}
    path = os.path.join(outdir, cfg.results)
    attrs = {"overrides": " ".join(overrides or [])}
    if subjects and not several:  # which data the marker offsets were fitted on, and the fitted subject
        attrs.update(_subject_attrs(next(iter(subjects.values()))))
    elif subjects:
        attrs["subjects_json"] = json.dumps(strict_json(subjects))
    stages["setup"] = time.perf_counter() - t_stage
    if len(batches) == 1:
        t_stage = time.perf_counter()
        rec = _solver_for(cfg, batches[0], 0, 1)
        stages["setup"] += time.perf_counter() - t_stage
        stream = _should_stream(cfg, rec)
    else:
        if str(cfg.stream).lower() in ("true", "1", "yes"):
            raise ValueError(f"stream=true needs one batch, and the recordings form {len(batches)} (their marker sets or "
                             "capture rates differ): run one job per marker set and rate")
        stream, rec = False, None
    if stream:
        m0, data = batches[0].models[0], batches[0].data
        names = {"qpos": m0.q_names, "dof": m0.dof_names, "coordinate": m0.coord_names,
                 "opensim_coordinate": rec.opensim_names}
        writer = ResultWriter(path, rec.T, np.arange(rec.nframes) / data[0].rate, names, m0.marker_names, rec.L,
                              rec.dtype, threads=cfg.solver.threads)
        try:
            meta = rec.run(progress=True, sink=writer.write, keep=False)
            t_stage = time.perf_counter()
            writer.close(meta, config_yaml, attrs)
            stages["write"] = time.perf_counter() - t_stage
        except BaseException:
            writer.abort()
            raise
        log.info("streamed the recorded frames to %s (host memory bounded by one chunk)", path)
        summary = summarize_file(path, meta)
        result, info = None, meta.info
    else:
        results = []
        for k, b in enumerate(batches):
            if rec is None:  # a single batch's solver exists already
                t_stage = time.perf_counter()
                rec = _solver_for(cfg, b, k, len(batches))
                stages["setup"] += time.perf_counter() - t_stage
            results.append(rec.run(progress=True))
            rec = None  # its device memory goes before the next batch's
        result = merge_results(results)
        info = result.info

        # the file is compressed on other threads (zlib runs without the GIL) while the figures draw
        # on this one: the cores less the one drawing
        cores = cfg.solver.threads or available_cores()
        write_threads = max(1, cores - 1) if cfg.plots else cores

        def write() -> float:
            t0 = time.perf_counter()
            write_result(path, result, config_yaml, attrs=attrs, threads=write_threads)
            return time.perf_counter() - t0

        writing = background.submit(write)
        summary = summarize(result)
    rows = summary["trials"]
    best = best_trial(rows)
    summary["best"] = best
    per_recording = {lb: [r for r in rows if r["params"].get("recording", lb) == lb] for lb in labels}
    if several:
        summary["best_per_recording"] = {lb: best_trial(rs) for lb, rs in per_recording.items()}
        if subjects:
            summary["subjects"] = subjects
    elif subjects:
        summary["subject"] = next(iter(subjects.values()))
    summary["units"] = SUMMARY_UNITS
    summary["metrics_start_s"] = METRICS_START
    t_fig = time.perf_counter()
    figs = _figures_and_motions(cfg, outdir, result, path, batches, per_recording, several, len(rows))
    if cfg.plots:
        stages["figures"] = time.perf_counter() - t_fig
        log.info("drew %d figure file(s) in %.1f s", sum(not f.endswith(".mot") for f in figs), stages["figures"])
    ok = sum(r["status"] == "ok" for r in rows)
    recovered = sum(r["status"] == "recovered" for r in rows)
    diverged = sum(r["status"] == "diverged" for r in rows)
    if recovered or diverged:
        log.warning("%d trial(s) re-seated after diverging and %d frozen (their metrics exclude the flagged frames: "
                    "summary.json frames_flagged, results frame_flag)", recovered, diverged)
    log.info("%d/%d trial(s) ok; %.1f s wall for %d trial(s) (%.3g s per trial-step, compile %.1f s)", ok, len(rows),
             info["wall_time"], len(rows), info["seconds_per_trial_step"], info["compile_time"])
    if best is not None:
        log.info("best trial %d %s: RMS controlled-marker error after 0.5 s %.4f mm (%s)", best["trial"], best["params"],
                 best["rms_controlled_mm"], {k: round(v, 4) for k, v in best.items() if k.startswith("rms_level")})
    elif ok:
        log.warning("no trial has a tracked frame after %g s, where the metrics start: summary.json's metrics are null", METRICS_START)
    if writing is not None:
        stages["write"] = writing.result()  # raises what the writer raised
    stages["compile"], stages["simulation"] = info["compile_time"], info["wall_time"]
    summary["stages_s"] = stages
    write_summary(os.path.join(outdir, "summary.json"), summary)  # last: its presence marks the job complete
    log.info("wrote %s, summary.json and %d figure/motion file(s) in %s", path, len(figs), outdir)
    return summary
