"""Benchmark: seconds per trial-step of FK + marker Jacobians (+ Jdot qdot) + A + bias + factor/solve.

Prints one JSON line per configuration (device, dtype, trials, dof, markers, median seconds per
trial-step over several repeats). Usage:
    python benchmarks/dynamics.py [--device cpu|cuda:0] [--trials 1 64 1024] [--repeats 7]
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import numpy as np
import warp as wp
from chain_kernel import chain_kernel  # sibling script (its folder is on sys.path)

from mdcwarp._warp import init, resolve_device
from mdcwarp.dynamics import Dynamics, alloc
from mdcwarp.model import PAPER_MARKERS, build_human


def bench(device: str, trials: int, markers, dtype: str, repeats: int, steps: int) -> dict:
    """Seconds per trial-step of the chain (one CUDA graph of ``steps`` launches on a GPU)."""
    model = build_human()
    dyn = Dynamics(model, trials=trials, dtype=dtype, device=device)
    rng = np.random.default_rng(0)
    q_np = model.q_from_coordinates(rng.uniform(-0.3, 0.3, (trials, len(model.coord_names))))
    q = dyn._arr(q_np, (trials, model.nq), "q")
    qd = dyn._arr(rng.uniform(-1, 1, (trials, model.n)), (trials, model.n), "qd")
    tau = dyn._arr(rng.uniform(-1, 1, (trials, model.n)), (trials, model.n), "tau")
    idx = dyn._marker_idx(markers)
    k = len(idx)
    ns = dyn.ns
    x = alloc((trials, k), ns.vec3, dyn.device)
    xdd = alloc((trials, k), ns.vec3, dyn.device)
    J = alloc((trials, 3 * k, model.n), ns.scalar, dyn.device)
    qdd = alloc((trials, model.n), ns.scalar, dyn.device)
    mk = wp.array(idx, dtype=wp.int32, device=dyn.device)
    inputs = [dyn.mdl, dyn.model_id, q, qd, tau, dyn.work, mk, x, xdd, J, qdd]

    kernel = chain_kernel(dyn.scalar)

    def launch():
        wp.launch(kernel, dim=trials, inputs=inputs, device=dyn.device)

    launch()
    wp.synchronize_device(dyn.device)
    graph = None
    if str(dyn.device).startswith("cuda"):
        with wp.ScopedCapture(device=dyn.device) as cap:
            for _ in range(steps):
                launch()
        graph = cap.graph
    times = []
    for _ in range(repeats):
        wp.synchronize_device(dyn.device)
        t0 = time.perf_counter()
        if graph is not None:
            wp.capture_launch(graph)
        else:
            for _ in range(steps):
                launch()
        wp.synchronize_device(dyn.device)
        times.append((time.perf_counter() - t0) / (steps * trials))
    return dict(bench="dynamics_chain", device=dyn.device, dtype=dtype, trials=trials, dof=model.n, markers=k,
                levels=0, median_s_per_trial_step=statistics.median(times), min_s_per_trial_step=min(times),
                repeats=repeats, steps_per_repeat=steps)


def bench_mujoco(trials: int, repeats: int) -> dict:
    """Seconds per mj_forward of MuJoCo (one thread) on the exported MJCF of the same model, over
    ``trials`` states like those of ``bench`` (the CPU anchor of the chain)."""
    import mujoco

    from mdcwarp.model import to_mjcf

    model = build_human()
    mm = mujoco.MjModel.from_xml_string(to_mjcf(model))
    d = mujoco.MjData(mm)
    rng = np.random.default_rng(0)
    q = model.q_from_coordinates(rng.uniform(-0.3, 0.3, (trials, len(model.coord_names))))
    qd = rng.uniform(-1, 1, (trials, model.n))
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for k in range(trials):
            d.qpos[:] = q[k]
            d.qvel[:] = qd[k]
            mujoco.mj_forward(mm, d)
        times.append((time.perf_counter() - t0) / trials)
    return dict(bench="mujoco_mj_forward", device="cpu", dtype="float64", trials=trials, dof=model.n,
                median_s_per_trial_step=statistics.median(times), min_s_per_trial_step=min(times), repeats=repeats,
                mujoco=mujoco.__version__)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--device", default="cpu")
    p.add_argument("--dtype", default="float32")
    p.add_argument("--trials", type=int, nargs="+", default=[1, 64, 1024])
    p.add_argument("--repeats", type=int, default=7)
    p.add_argument("--mujoco", action="store_true", help="also time MuJoCo's mj_forward on the exported model")
    a = p.parse_args(argv)
    init()
    dev = resolve_device(a.device)
    for markers in (list(PAPER_MARKERS), None):
        for T in a.trials:
            steps = max(2, min(2000, 20000 // T)) if dev == "cpu" else 50
            print(json.dumps(bench(dev, T, markers, a.dtype, a.repeats, steps)), flush=True)
    if a.mujoco:
        print(json.dumps(bench_mujoco(max(a.trials), a.repeats)), flush=True)


if __name__ == "__main__":
    main()
