"""Anatomical ranges on the shipped real trials: how far the reconstructed coordinates leave the
model's ranges with the range task holding none, the forearm's (the default) or all coordinates
(``solver.joint_limits``), and what it costs in marker error. Not a timing; one JSON line per
trial and setting:

    python benchmarks/ranges.py [--only cmu_85_02,cmu_135_02,hamner]
    python benchmarks/ranges.py --step-cost     # the step's cost with the default against none (CPU)

Per coordinate (``Model.coord_names``, anatomical angles [deg]): the share of frames outside its
range and the largest excess; per run the controlled-marker RMS [mm] (the job's summary, after
0.5 s over the tracked frames), trials ok / recovered. Reads ../shared/data (skipped where absent).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))

from robustness import CMU, HAMNER, SHARED, hierarchies, measure, run_overrides, step_costs  # noqa: E402  (sibling script)

TRIALS = {
    "cmu_85_02": ["data=c3d", f"data.path={SHARED / 'cmu' / '85_02.c3d'}", *CMU, "markers=full41_flat"],
    "cmu_135_02": ["data=c3d", f"data.path={SHARED / 'cmu' / '135_02.c3d'}", *CMU, "markers=full41_flat"],
    "hamner": [*HAMNER, "markers=delaware_flat"],
}


def excursions(model, res) -> dict:
    """{coordinate: (share of frames outside the range, largest excess [deg])} of trial 0, for the
    coordinates that leave their range at all."""
    ang = res.angles[0] if getattr(res, "angles", None) is not None else model.coordinates(res.q[0])
    lo, hi = np.asarray(model.coord_lower), np.asarray(model.coord_upper)
    keep = np.all(np.isfinite(ang), axis=1)
    a = ang[keep]
    out = {}
    for k, name in enumerate(model.coord_names):
        excess = np.maximum(lo[k] - a[:, k], a[:, k] - hi[k])
        if (excess > 0).any():
            out[name] = (round(float(np.mean(excess > 0)), 4), round(float(np.degrees(excess.max())), 1))
    return out


def step_cost(trials: int = 512) -> None:
    """µs per trial-step of the whole step on the CPU (one thread, tai chi) with the range task
    holding the forearm (the default) and none, interleaved rounds, medians: one line per hierarchy."""
    from mdcwarp.control import ControllerSettings
    from mdcwarp.fit import tai_chi
    from mdcwarp.model import build_human

    model, data = build_human(), tai_chi(duration=4.0)
    for name, levels in hierarchies():
        ctrl = {jl: ControllerSettings(joint_limits=jl) for jl in ("none", "forearm")}
        med, med_cpu, _ = step_costs(model, data, levels, ctrl, trials)
        print(json.dumps({"bench": "range_task_step_cost", "hierarchy": name, "trials": trials, "threads": 1,
                          "us_per_trial_step": med, "cpu_us_per_trial_step": med_cpu,
                          "ratio_forearm_to_none": round(med["forearm"] / med["none"], 4)}), flush=True)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--only", default="", help="comma-separated trial names: " + ", ".join(TRIALS))
    ap.add_argument("--limits", default="none,forearm,all", help="comma-separated solver.joint_limits settings")
    ap.add_argument("--step-cost", action="store_true", help="time the step with the default ranges against none")
    a = ap.parse_args(argv)
    if a.step_cost:
        step_cost()
        return
    names = a.only.split(",") if a.only else list(TRIALS)
    if not SHARED.exists():
        print(json.dumps({"skipped": f"{SHARED} absent"}))
        return
    for name in names:
        for limits in a.limits.split(","):
            model, res = run_overrides(TRIALS[name] + [f"solver.joint_limits={limits}"])
            exc = excursions(model, res)
            worst = max(exc.items(), key=lambda kv: kv[1][1]) if exc else (None, (0.0, 0.0))
            print(json.dumps({"bench": "ranges", "trial": name, "joint_limits": limits,
                              "status": list(res.status), "rms_controlled_mm": round(measure(model, res)["rms_controlled_mm_max"], 2),
                              "worst": worst[0], "worst_excess_deg": worst[1][1],
                              "coordinates_outside_5deg": sorted(k for k, v in exc.items() if v[1] > 5.0),
                              "excursions": exc}), flush=True)


if __name__ == "__main__":
    main()
