"""Benchmark: the whole direct-marker-control step (goals, FK, Jacobians, A, bias, every priority
level, posture, torque, forward dynamics, integration, recording) per trial-step, plus the
real-time factor of one trial over 60 s of 60 Hz data.

Prints JSON lines. Usage:
    python benchmarks/controller.py [--device cpu|cuda:0] [--trials 1 64 1024] [--repeats 5]
        [--kernel-code native generic]
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

import warp as wp
import yaml

from mdcwarp._warp import init, resolve_device
from mdcwarp.control import PAPER_LEVELS, TaskSpec
from mdcwarp.fit import tai_chi
from mdcwarp.model import build_human
from mdcwarp.sim import Reconstruction, SimSettings, Trial
from mdcwarp.types import STATUS_DIVERGED

FULL41 = yaml.safe_load((Path(__file__).resolve().parents[1] / "conf" / "markers" / "full41.yaml").read_text())["levels"]


def step_time(device, trials, levels, dtype, repeats, frames_per_repeat, kernel_code="native"):
    model = build_human()
    data = tai_chi(duration=20.0)
    rec = Reconstruction(model, data, [Trial(TaskSpec(levels=levels))] * trials, device=device, dtype=dtype,
                         sim=SimSettings(settle=0.0, chunk=64, kernel_code=kernel_code))
    rec.plan.load()
    nsteps = frames_per_repeat * rec.spf
    rec.step(rec.spf)  # warm-up
    wp.synchronize_device(rec.device)
    times = []
    for _ in range(repeats):
        wp.synchronize_device(rec.device)
        t0 = time.perf_counter()
        rec.step(nsteps)
        wp.synchronize_device(rec.device)
        times.append((time.perf_counter() - t0) / (nsteps * trials))
    status = rec.state.status.numpy()
    return dict(bench="dmc_step", kernel_code=rec.kernel_code, device=rec.device, dtype=dtype, trials=trials, dof=model.n,
                markers=sum(len(lv) for lv in levels), levels=len(levels),
                median_s_per_trial_step=statistics.median(times), min_s_per_trial_step=min(times),
                trial_steps_per_s=1.0 / statistics.median(times), repeats=repeats, steps_per_repeat=nsteps,
                diverged=int((status == STATUS_DIVERGED).sum()))


def realtime(device, dtype, repeats):
    model = build_human()
    data = tai_chi(duration=60.0)
    walls = []
    for _ in range(repeats):
        rec = Reconstruction(model, data, [Trial(TaskSpec())], device=device, dtype=dtype)
        res = rec.run(progress=False)
        walls.append(res.info["wall_time"])
    wall = statistics.median(walls)
    return dict(bench="dmc_realtime", device=rec.device, dtype=dtype, trials=1, dof=model.n, markers=4, levels=2,
                data_seconds=60.0, capture_hz=60.0, dt=res.info["dt"], steps=res.info["steps"],
                median_wall_s=wall, realtime_factor=60.0 / wall,
                median_s_per_trial_step=wall / res.info["steps"], repeats=repeats)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--device", default="cpu")
    p.add_argument("--dtype", default="float32")
    p.add_argument("--trials", type=int, nargs="+", default=[1, 64, 1024])
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--skip-realtime", action="store_true")
    p.add_argument("--kernel-code", nargs="+", default=["native"], choices=["native", "generic"],
                   help="SimSettings.kernel_code; several: each is timed")
    a = p.parse_args(argv)
    init()
    dev = resolve_device(a.device)
    if not a.skip_realtime:
        print(json.dumps(realtime(dev, a.dtype, 3)), flush=True)
    for name, levels in (("paper", [list(x) for x in PAPER_LEVELS]), ("full41", FULL41)):
        for T in a.trials:
            for code in a.kernel_code:
                frames = max(1, min(60, 2000 // T)) if dev == "cpu" else 20
                r = step_time(dev, T, levels, a.dtype, a.repeats, frames, code)
                r["hierarchy"] = name
                print(json.dumps(r), flush=True)


if __name__ == "__main__":
    main()
