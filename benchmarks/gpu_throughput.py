"""GPU throughput: the whole direct-marker-control step and the dynamics chain at many trials,
side by side with mujoco_warp's smooth-dynamics chain and step (same process, same GPU).

Prints JSON lines (one per configuration) and a table. Usage:
    python benchmarks/gpu_throughput.py [--device cuda:0] [--trials 64 1024 8192 32768 131072]
        [--block-dim auto 32 64 128 256] [--lanes auto 1 32]
        [--repeats 5] [--no-mujoco-warp] [--frames 4] [--stages] [--split]
        [--kernel-code auto|native|generic ...] [--fast-math on off] [--trial-pad 160] [--instances 3]
        [--layout device trial_major]

The step runs as ``Reconstruction.run`` runs it (the launch plan, :mod:`mdcwarp.sim.plan`): on a
GPU native kernels as four launches per control step replayed from a CUDA graph, generic ones
fused; ``--split`` adds the other launch mode. ``--stages`` adds ``dmc_stage`` rows: the GPU time
of each of the four production kernels (dynamics terms; task levels; posture and torque;
recording and integration), measured by Warp's kernel timing on plain launches. Every line names
the ``card``, the ``commit`` and the throughput settings (``kernel_code``, ``fast_math``,
``trial_pad``, ``block_dim``, ``lanes``: threads per trial of the task levels). ``--layout
trial_major`` is a probe: the scratch stored trial-major on the GPU too (one trial's entries
contiguous) in place of the device's trial-minor layout, by swapping the layout choice of
``dynamics.batch.alloc`` for that row; the product has no such setting.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import json
import os
import statistics
import subprocess
import time
from pathlib import Path

import numpy as np
import warp as wp
import yaml
from dynamics import bench as dynamics_chain_bench  # sibling script (its folder is on sys.path)

import mdcwarp.dynamics.batch as dynamics_batch
from mdcwarp._warp import init, resolve_device, trial_major
from mdcwarp.control import PAPER_LEVELS, ControllerSettings, TaskSpec
from mdcwarp.dynamics import TRIAL_PAD
from mdcwarp.fit import tai_chi
from mdcwarp.model import PAPER_MARKERS, build_human
from mdcwarp.sim import SPLIT_KERNELS, Reconstruction, SimSettings, Trial
from mdcwarp.sim.kernels import LANES_KERNELS
from mdcwarp.types import STATUS_DIVERGED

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


@contextlib.contextmanager
def scratch_layout(layout: str):
    """``'device'``: the device's layout (trial-minor on a GPU); ``'trial_major'``: every array the
    step allocates stored trial-major (the probe of ``--layout``)."""
    choice = dynamics_batch.trial_major
    if layout == "trial_major":
        dynamics_batch.trial_major = lambda device: True
    try:
        yield
    finally:
        dynamics_batch.trial_major = choice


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


def _reconstruction(device, T, levels, frames, data, kernel_code, fast_math, trial_pad, lever=None):
    # the run's own start (least squares on the first frame): a start off the markers trips the
    # divergence bounds, and a frozen trial skips the work being timed
    model = build_human()
    return model, Reconstruction(model, data, [Trial(TaskSpec(levels=levels))] * T, device=device,
                                 controller=ControllerSettings(lever=lever), sim=SimSettings(settle=0.0, chunk=max(frames, 1),
                                                 kernel_code=kernel_code, fast_math=fast_math, trial_pad=trial_pad))


def dmc_step(device, T, levels, name, repeats, frames, data, block_dim=None, split=None, kernel_code="auto",
             fast_math=True, trial_pad=TRIAL_PAD, lanes=None, lever=None):
    """ns per trial-step of the whole step, launched as the run launches it (``split`` None) or in
    the other mode, ``frames`` capture frames per timed launch (one CUDA graph on a GPU), in blocks
    of ``block_dim`` threads (None: the run's, sized to the batch), the task levels with ``lanes``
    threads per trial (None: the run's)."""
    model, rec = _reconstruction(device, T, levels, frames, data, kernel_code, fast_math, trial_pad, lever)
    if lanes is not None:
        rec.plan = dataclasses.replace(rec.plan, lanes=int(lanes))
    block_dim = rec.plan.block_dim if block_dim is None else int(block_dim)
    # compile what this configuration launches (only that), before timing
    dataclasses.replace(rec.plan, block_dim=block_dim).load(split)
    nsteps = frames * rec.spf
    graph = None
    if str(device).startswith("cuda"):
        rec.step(nsteps, block_dim, split)
        with wp.ScopedCapture(device=rec.device) as cap:
            rec.step(nsteps, block_dim, split)
        graph = cap.graph
    run = (lambda: wp.capture_launch(graph)) if graph is not None else (lambda: rec.step(nsteps, block_dim, split))
    med, best = timed(run, repeats, rec.device)
    mem = struct_bytes(rec.mdl, rec.state, rec.work, rec.cwork, rec.tasks, rec.goals, rec.rec)
    st = rec.state.status.numpy()
    split = rec.split if split is None else split
    return dict(bench="dmc_step", kernel_code=rec.kernel_code, fast_math=rec.fast_math, split=bool(split),
                trial_pad=trial_pad, hierarchy=name, device=rec.device, dtype="float32", trials=T, dof=model.n,
                markers=sum(len(x) for x in levels), levels=len(levels), median_s_per_trial_step=med / (nsteps * T),
                min_s_per_trial_step=best / (nsteps * T), trial_steps_per_s=nsteps * T / med,
                bytes_per_trial=mem / T, steps_per_launch=nsteps, graph=graph is not None, diverged=int((st == STATUS_DIVERGED).sum()),
                repeats=repeats, block_dim=block_dim, lanes=rec.plan.lanes if split else 1,
                lever_m_per_rad=float(rec.lever[0]))


def dmc_stages(device, T, levels, name, repeats, frames, data, block_dim=None, kernel_code="auto", fast_math=True,
               trial_pad=TRIAL_PAD):
    """GPU time per trial-step of each production split kernel (where the time goes), from Warp's
    kernel timing over ``repeats`` x ``frames`` capture frames of plain launches, after as many
    frames into the motion (the rank and saturation the whole step meets)."""
    model, rec = _reconstruction(device, T, levels, frames, data, kernel_code, fast_math, trial_pad)
    block_dim = rec.plan.block_dim if block_dim is None else int(block_dim)
    dataclasses.replace(rec.plan, block_dim=block_dim).load(True)
    nsteps = frames * rec.spf
    rec.step(nsteps, block_dim, True)
    wp.synchronize_device(rec.device)
    wp.timing_begin(cuda_filter=wp.TIMING_KERNEL)
    for _ in range(repeats):
        rec.step(nsteps, block_dim, True)
    results = wp.timing_end()
    stages = tuple(dict.fromkeys(SPLIT_KERNELS))  # the range solves' two kernels run twice a step
    lanes_of = {lanes: k for k, lanes in LANES_KERNELS.items()}  # the task levels of a small batch: lanes kernels
    total = {k: 0.0 for k in stages}
    for r in results:
        k = next((lanes_of[x] for x in lanes_of if x in r.name), None) or next((k for k in stages if k in r.name), None)
        if k is not None:
            total[k] += 1e-3 * r.elapsed  # ms -> s
    per = repeats * nsteps * T
    return [dict(bench="dmc_stage", stage=k, kernel_code=rec.kernel_code, fast_math=rec.fast_math,
                 trial_pad=trial_pad, hierarchy=name, device=rec.device, dtype="float32", trials=T, dof=model.n,
                 markers=sum(len(x) for x in levels), levels=len(levels), median_s_per_trial_step=total[k] / per,
                 repeats=repeats, block_dim=block_dim, lanes=rec.plan.lanes) for k in stages]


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
    p.add_argument("--trials", type=int, nargs="+", default=[64, 1024, 8192, 32768, 131072])
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--noise-mm", type=float, default=0.0, help="marker noise of the tai chi [mm] (the lever from it)")
    p.add_argument("--lever", type=float, default=None, help="solver.lever [m/rad] (default: from the noise)")
    p.add_argument("--frames", type=int, default=4, help="capture frames (x17 steps) per timed launch")
    p.add_argument("--no-mujoco-warp", action="store_true")
    p.add_argument("--only", default=None, help="comma list of benches to run")
    p.add_argument("--block-dim", nargs="+", default=["auto"],
                   help="thread-block sizes of the step kernels; 'auto': the run's, sized to the batch")
    p.add_argument("--lanes", nargs="+", default=["auto"],
                   help="threads per trial of the split task levels; 'auto': the run's, chosen by batch size")
    p.add_argument("--stages", action="store_true", help="also time each production kernel (where the time goes)")
    p.add_argument("--split", action="store_true", help="also time the other launch mode (fused / four kernels per "
                   "control step) than the one Reconstruction.run uses for the kernels")
    p.add_argument("--trial-pad", type=int, nargs="+", default=[TRIAL_PAD],
                   help="SimSettings.trial_pad; several: each is timed")
    p.add_argument("--instances", type=int, default=1,
                   help="separate Reconstructions per step configuration, interleaved across the settings "
                        "(the spread between instances, beside the repeats within one)")
    p.add_argument("--kernel-code", nargs="+", default=["auto"], choices=["auto", "native", "generic"],
                   help="tree solves of the step (SimSettings.kernel_code); several: each is timed")
    p.add_argument("--fast-math", nargs="+", default=["on"], choices=["on", "off"],
                   help="GPU step with CUDA fast math (SimSettings.fast_math); several: each is timed")
    p.add_argument("--layout", nargs="+", default=["device"], choices=["device", "trial_major"],
                   help="probe: scratch in the device's layout or trial-major on a GPU too; several: each is timed")
    a = p.parse_args(argv)
    init()
    dev = resolve_device(a.device)
    data = tai_chi(duration=4.0, noise_mm=a.noise_mm, device=dev)
    rows = []
    only = set(a.only.split(",")) if a.only else None

    card = wp.get_device(dev).name
    commit = source_commit()

    def emit(r):
        # which card and which commit gave the figure (the settings are in the row itself)
        r = dict(r, card=card, **({"commit": commit} if commit else {}), warp=wp.__version__)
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
            emit(dynamics_chain_bench(dev, T, list(PAPER_MARKERS), "float32", a.repeats, 20))
        for name, levels in (("paper", [list(x) for x in PAPER_LEVELS]), ("full41", FULL41)):
            if only is None or name in only:
                for tc, fm in ((tc, fm == "on") for tc in a.kernel_code for fm in a.fast_math):
                    block_dims = [None if b == "auto" else int(b) for b in a.block_dim]
                    first_bd = block_dims[0]
                    for bd in block_dims:
                        for inst in range(a.instances):
                            for pad in a.trial_pad:
                                for ln, lay in ((None if x == "auto" else int(x), lay) for x in a.lanes
                                                for lay in a.layout):
                                    with scratch_layout(lay):
                                        r = dmc_step(dev, T, levels, name, a.repeats, a.frames, data, bd,
                                                     kernel_code=tc, fast_math=fm, trial_pad=pad, lanes=ln,
                                                     lever=a.lever)
                                    r = dict(r, layout=lay) if len(a.layout) > 1 or lay != "device" else r
                                    emit(dict(r, instance=inst) if a.instances > 1 else r)
                    if a.split:  # the other mode than the one run() uses for these kernels
                        emit(dmc_step(dev, T, levels, name, a.repeats, a.frames, data, first_bd,
                                      split=tc == "generic" or trial_major(dev), kernel_code=tc, fast_math=fm))
                    if a.stages and not trial_major(dev):
                        for r in dmc_stages(dev, T, levels, name, a.repeats, a.frames, data, first_bd,
                                            kernel_code=tc, fast_math=fm):
                            emit(r)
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
            (" native" if r.get("kernel_code") == "native" else "") + (" fast" if r.get("fast_math") else "")
        label += f" #{r['instance']}" if "instance" in r else ""
        label += f" b{r['block_dim']}" if r.get("block_dim") else ""
        label += f" l{r['lanes']}" if r.get("lanes", 1) > 1 else ""
        label += " trial-major" if r.get("layout") == "trial_major" else ""
        label += f" {r['diverged']} DIVERGED" if r.get("diverged") else ""  # frozen trials skip the work
        print(f"{label:28s} {r.get('hierarchy', ''):9s} {r['trials']:7d} {1e9 * r['median_s_per_trial_step']:12.1f}   {rat}")
    groups = {}
    for r in rows:
        if "instance" in r:
            key = (r["hierarchy"], r["trials"], r["kernel_code"], r["trial_pad"], r["block_dim"], r["fast_math"])
            groups.setdefault(key, []).append(1e9 * r["median_s_per_trial_step"])
    if groups:
        print("\nover instances: hierarchy trials kernel_code trial_pad block_dim fast_math  median  (min - max) "
              "ns/trial-step")
        for key, v in groups.items():
            print(" ".join(map(str, key)), f" {statistics.median(v):.1f}  ({min(v):.1f} - {max(v):.1f})")


if __name__ == "__main__":
    main()
