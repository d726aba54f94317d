"""GPU throughput: the whole direct-marker-control step and the dynamics chain at many trials,
side by side with mujoco_warp's smooth-dynamics chain and step (same process, same GPU).

Prints JSON lines (one per configuration) and a table. Usage:
    python benchmarks/gpu_throughput.py [--device cuda:0] [--trials 1024 8192 32768 131072]
        [--repeats 5] [--no-mujoco-warp] [--frames 4] [--stages] [--split]
        [--kernel-code auto|native|generic ...] [--fast-math on off] [--split-mode four tail] [--instances 3]

``--kernel-code``: the step's kernels (SimSettings.kernel_code; auto = native). On a GPU native
kernels run as four launches per control step (``--split-mode tail``: three), generic ones
fused, as in Reconstruction.run (on the CPU both fused); ``--split`` adds the other launch mode.
``--stages`` adds rows ``dmc_stage`` 1/5/6/2/3: the step cut after the dynamics terms, after the
marker levels' task rows, after their Gram-Schmidt, after the whole marker levels (the small
dense solves included), after posture and torque (the rest is forward dynamics, integration,
recording), and 4: the whole step without recording (its difference to ``dmc_step`` is the
recording's share).

Every line names the ``card``, the ``commit`` measured and, as ``env``, the ``MDCWARP_*`` throughput
settings in force (e.g. ``MDCWARP_MARKER_ROWS``, ``MDCWARP_TRIAL_PAD``); ``--fast-math on off`` times the
GPU step with and without CUDA fast math (``SimSettings.fast_math``, on by default; the CPU never).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import time
from pathlib import Path

import numpy as np
import warp as wp
import yaml

from mdcwarp._warp import init, resolve_device, trial_major
from mdcwarp.control import PAPER_LEVELS, TaskSpec
from mdcwarp.data import tai_chi
from mdcwarp.dynamics import Dynamics, alloc
from mdcwarp.model import PAPER_MARKERS, build_human
from mdcwarp.sim import Reconstruction, SimSettings, Trial

FULL41 = yaml.safe_load((Path(__file__).resolve().parents[1] / "conf" / "markers" / "full41.yaml").read_text())["levels"]


def struct_bytes(*structs) -> int:
    """Device bytes held by the arrays of Warp structs (views of one allocation counted once)."""
    seen, total = set(), 0
    for s in structs:
        for name in dir(s):
            if name.startswith("_"):
                continue
            a = getattr(s, name, None)
            if isinstance(a, wp.array) and a.ptr is not None and a.ptr not in seen:
                seen.add(a.ptr)
                total += a.size * wp.types.type_size_in_bytes(a.dtype)
    return total


def timed(fn, repeats, device):
    fn()
    wp.synchronize_device(device)
    ts = []
    for _ in range(repeats):
        wp.synchronize_device(device)
        t0 = time.perf_counter()
        fn()
        wp.synchronize_device(device)
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts), min(ts)


STAGES = {1: "dynamics terms (FK, RNEA, CRBA, LTDL)", 5: "+ marker task rows", 6: "+ their Gram-Schmidt",
          2: "+ marker levels", 3: "+ posture, torque", 4: "whole step without recording"}
"""Timing stages (``Reconstruction.step(profile=...)``) in the order they add up."""


def dmc_step(device, T, levels, name, repeats, frames, data, block_dim=256, profile=0, split=None, kernel_code="auto",
             split_mode="four", fast_math=True):
    """ns per trial-step of the whole step (profile 0) or of its first stages (profile 1-3, 5, 6:
    one state repeated, nothing recorded or integrated; differences place the time), or of the
    whole step without recording (profile 4). The stages start from the state the whole step
    reaches halfway through its timing (trials moved 4 x ``frames`` capture frames into the
    motion), so their rank and saturation are those the whole step meets."""
    model = build_human()
    rec = Reconstruction(model, data, [Trial(TaskSpec(levels=levels))] * T, device=device,
                         sim=SimSettings(settle=0.0, chunk=max(frames, 1), init="nominal", kernel_code=kernel_code,
                                         fast_math=fast_math))
    rec.split_mode = split_mode
    for kern in rec._kernels(split, profile):  # compile what this configuration launches (only that), before timing
        wp.load_module(kern.module, device=rec.device)
    nsteps = frames * rec.spf
    if profile not in (0, 4):
        rec.step(4 * nsteps, block_dim, 0, split)  # into the motion: the whole step's state midway
    graph = None
    if str(device).startswith("cuda"):
        rec.step(nsteps, block_dim, profile, split)
        with wp.ScopedCapture(device=rec.device) as cap:
            rec.step(nsteps, block_dim, profile, split)
        graph = cap.graph
    run = (lambda: wp.capture_launch(graph)) if graph is not None else (lambda: rec.step(nsteps, block_dim, profile, split))
    med, best = timed(run, repeats, rec.device)
    mem = struct_bytes(rec.mdl, rec.state, rec.work, rec.cwork, rec.tasks, rec.goals, rec.rec)
    st = rec.state.status.numpy()
    split = rec.split if split is None else split
    extra = dict(kernel_code=rec.kernel_code, fast_math=rec.fast_math)
    if profile:
        extra.update(stage=profile, stage_name=STAGES[profile])
    extra["split"] = bool(split)
    if split:
        extra["split_mode"] = split_mode
    return dict(bench="dmc_step" if profile == 0 else "dmc_stage", **extra, hierarchy=name, device=rec.device, dtype="float32", trials=T, dof=model.n,
                markers=sum(len(x) for x in levels), levels=len(levels), median_s_per_trial_step=med / (nsteps * T),
                min_s_per_trial_step=best / (nsteps * T), trial_steps_per_s=nsteps * T / med,
                bytes_per_trial=mem / T, steps_per_launch=nsteps, graph=graph is not None, diverged=int((st == 1).sum()),
                repeats=repeats, block_dim=block_dim)


def dynamics_chain(device, T, markers, repeats, steps=20):
    model = build_human()
    dyn = Dynamics(model, trials=T, dtype="float32", device=device)
    rng = np.random.default_rng(0)
    q = dyn._arr(rng.uniform(-0.3, 0.3, (T, model.n)), (T, model.n), "q")
    qd = dyn._arr(rng.uniform(-1, 1, (T, model.n)), (T, model.n), "qd")
    tau = dyn._arr(rng.uniform(-1, 1, (T, model.n)), (T, model.n), "tau")
    idx = dyn._marker_idx(markers)
    ns = dyn.ns
    x = alloc((T, len(idx)), ns.vec3, dyn.device)
    xdd = alloc((T, len(idx)), ns.vec3, dyn.device)
    J = alloc((T, 3 * len(idx), model.n), ns.scalar, dyn.device)
    qdd = alloc((T, model.n), ns.scalar, dyn.device)
    mk = wp.array(idx, dtype=wp.int32, device=dyn.device)
    inputs = [dyn.mdl, dyn.model_id, q, qd, tau, dyn.work, mk, x, xdd, J, qdd]
    wp.launch(ns.dynamics_chain_kernel, dim=T, inputs=inputs, device=dyn.device)
    with wp.ScopedCapture(device=dyn.device) as cap:
        for _ in range(steps):
            wp.launch(ns.dynamics_chain_kernel, dim=T, inputs=inputs, device=dyn.device)
    med, best = timed(lambda: wp.capture_launch(cap.graph), repeats, dyn.device)
    return dict(bench="dynamics_chain", device=dyn.device, dtype="float32", trials=T, dof=model.n, markers=len(idx),
                levels=0, median_s_per_trial_step=med / (steps * T), min_s_per_trial_step=best / (steps * T),
                repeats=repeats)


def mujoco_warp_anchor(device, T, repeats, steps=20):
    import mujoco
    import mujoco_warp as mjw
    from mujoco_warp import test_data

    path = Path(test_data.__file__).parent / "humanoid" / "humanoid.xml"
    mjm = mujoco.MjModel.from_xml_path(str(path))
    mjd = mujoco.MjData(mjm)
    if mjm.nkey:
        mujoco.mj_resetDataKeyframe(mjm, mjd, 0)
    mujoco.mj_forward(mjm, mjd)
    with wp.ScopedDevice(device):
        m = mjw.put_model(mjm)
        d = mjw.put_data(mjm, mjd, nworld=T)

        def chain():
            mjw.kinematics(m, d)
            mjw.com_pos(m, d)
            mjw.crb(m, d)
            mjw.factor_m(m, d)
            mjw.com_vel(m, d)
            mjw.rne(m, d)

        out = []
        for name, fn in (("mjw_smooth_chain", chain), ("mjw_step", lambda: mjw.step(m, d))):
            fn()
            with wp.ScopedCapture() as cap:
                for _ in range(steps):
                    fn()
            med, best = timed(lambda g=cap.graph: wp.capture_launch(g), repeats, device)
            out.append(dict(bench=name, device=device, trials=T, dof=int(mjm.nv), markers=0, levels=0,
                            median_s_per_trial_step=med / (steps * T), min_s_per_trial_step=best / (steps * T),
                            repeats=repeats, version=getattr(mjw, "__version__", "?")))
    return out


def source_commit() -> str | None:
    """Commit of the code measured: ``$MDCWARP_COMMIT`` (set it where the tree has no .git, e.g. a
    copy on a GPU machine), else ``git rev-parse`` with a ``+`` when the tree has changes, else None."""
    if os.environ.get("MDCWARP_COMMIT"):
        return os.environ["MDCWARP_COMMIT"]
    root = Path(__file__).resolve().parents[1]
    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=root, capture_output=True, text=True,
                              timeout=10)
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=root,
                               capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    if head.returncode != 0:
        return None
    return head.stdout.strip() + ("+" if dirty.stdout.strip() else "")


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--device", default="cuda:0")
    p.add_argument("--trials", type=int, nargs="+", default=[1024, 8192, 32768, 131072])
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--frames", type=int, default=4, help="capture frames (x17 steps) per timed launch")
    p.add_argument("--no-mujoco-warp", action="store_true")
    p.add_argument("--only", default=None, help="comma list of benches to run")
    p.add_argument("--block-dim", type=int, nargs="+", default=[256], help="thread-block sizes of the step kernel")
    p.add_argument("--stages", action="store_true", help="also time the step's first stages (where the time goes)")
    p.add_argument("--split", action="store_true", help="also time the other launch mode (fused / four kernels per "
                   "control step) than the one Reconstruction.run uses for the kernels")
    p.add_argument("--split-mode", nargs="+", default=["four"], choices=["four", "tail"],
                   help="split kernels (Reconstruction.split_mode): four, or tail (posture to integration as one)")
    p.add_argument("--instances", type=int, default=1,
                   help="separate Reconstructions per step configuration, interleaved across split modes "
                        "(the spread between instances, beside the repeats within one)")
    p.add_argument("--kernel-code", nargs="+", default=["auto"], choices=["auto", "native", "generic"],
                   help="tree solves of the step (SimSettings.kernel_code); several: each is timed")
    p.add_argument("--fast-math", nargs="+", default=["on"], choices=["on", "off"],
                   help="GPU step with CUDA fast math (SimSettings.fast_math); several: each is timed")
    a = p.parse_args(argv)
    init()
    dev = resolve_device(a.device)
    data = tai_chi(duration=4.0, device=dev)
    rows = []
    only = set(a.only.split(",")) if a.only else None

    card = wp.get_device(dev).name
    env = {k: v for k, v in sorted(os.environ.items())
           if k.startswith("MDCWARP_") and k not in ("MDCWARP_KERNEL_CACHE", "MDCWARP_COMMIT")}
    commit = source_commit()

    def emit(r):
        # which card, which commit and which throughput settings (environment) gave the figure
        r = dict(r, card=card, **({"commit": commit} if commit else {}), **({"env": env} if env else {}))
        rows.append(r)
        print(json.dumps(r), flush=True)

    for T in a.trials:
        if not a.no_mujoco_warp and (only is None or "mjw" in only):
            try:
                for r in mujoco_warp_anchor(dev, T, a.repeats):
                    emit(r)
            except Exception as e:  # report, keep going: the anchor is optional
                emit(dict(bench="mjw", device=dev, trials=T, error=repr(e)))
        if only is None or "chain" in only:
            emit(dynamics_chain(dev, T, list(PAPER_MARKERS), a.repeats))
        for name, levels in (("paper", [list(x) for x in PAPER_LEVELS]), ("full41", FULL41)):
            if only is None or name in only:
                for tc, fm in ((tc, fm == "on") for tc in a.kernel_code for fm in a.fast_math):
                    for bd in a.block_dim:
                        for inst in range(a.instances):
                            for sm in a.split_mode:
                                r = dmc_step(dev, T, levels, name, a.repeats, a.frames, data, bd, kernel_code=tc,
                                             split_mode=sm, fast_math=fm)
                                emit(dict(r, instance=inst) if a.instances > 1 else r)
                    if a.split:  # the other mode than the one run() uses for these kernels
                        emit(dmc_step(dev, T, levels, name, a.repeats, a.frames, data, a.block_dim[0],
                                      split=tc == "generic" or trial_major(dev), kernel_code=tc, fast_math=fm))
                    if a.stages:
                        for stage in STAGES:
                            emit(dmc_step(dev, T, levels, name, a.repeats, a.frames, data, a.block_dim[0], stage,
                                          kernel_code=tc, split_mode=a.split_mode[0], fast_math=fm))
    print("\nbench                        hierarchy  trials   ns/trial-step   ratio to mjw chain / step")
    for r in rows:
        if "median_s_per_trial_step" not in r:
            continue
        ref = {x["bench"]: x["median_s_per_trial_step"] for x in rows if x.get("trials") == r["trials"] and
               x.get("bench", "").startswith("mjw") and "median_s_per_trial_step" in x}
        rat = ""
        if ref and not r["bench"].startswith("mjw"):
            rat = f"{r['median_s_per_trial_step'] / ref.get('mjw_smooth_chain', np.nan):6.2f} / " \
                  f"{r['median_s_per_trial_step'] / ref.get('mjw_step', np.nan):6.2f}"
        label = r["bench"] + (f" {r['stage']}" if "stage" in r else "") + (" split" if r.get("split") else "") + \
            (" tail" if r.get("split_mode") == "tail" else "") + \
            (" native" if r.get("kernel_code") == "native" else "") + (" fast" if r.get("fast_math") else "")
        label += f" #{r['instance']}" if "instance" in r else ""
        print(f"{label:28s} {r.get('hierarchy', ''):9s} {r['trials']:7d} {1e9 * r['median_s_per_trial_step']:12.1f}   {rat}")
    groups = {}
    for r in rows:
        if "instance" in r:
            key = (r["hierarchy"], r["trials"], r["kernel_code"], r.get("split_mode", "fused"), r["block_dim"],
                   r["fast_math"])
            groups.setdefault(key, []).append(1e9 * r["median_s_per_trial_step"])
    if groups:
        print("\nover instances: hierarchy trials kernel_code split_mode block_dim fast_math  median  (min - max) "
              "ns/trial-step")
        for key, v in groups.items():
            print(" ".join(map(str, key)), f" {statistics.median(v):.1f}  ({min(v):.1f} - {max(v):.1f})")


if __name__ == "__main__":
    main()
