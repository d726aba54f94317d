"""Behaviour check across commits: run a fixed set of reconstructions and save (or compare) their
recorded arrays.

A restructuring that keeps the arithmetic must reproduce these arrays: float64 on the CPU to
1e-12 relative (bit-identical where the code path is unchanged). Only the top-level ``mdcwarp``
API is used, so the same script runs against an older checkout (``git worktree``):

    PYTHONPATH=OLD python benchmarks/regression_arrays.py --out old.npz
    python benchmarks/regression_arrays.py --out new.npz
    python benchmarks/regression_arrays.py --compare old.npz new.npz

Prints one JSON line per array (``--compare``): the largest difference relative to the array's
largest magnitude, and whether NaNs sit in the same places.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import yaml

ARRAYS = ("q", "qd", "torque", "dq", "marker_tracked", "marker_goal", "level_error", "level_cond", "dq_bound",
          "dq_max", "dq_min", "rank")
CONF = Path(__file__).resolve().parents[1] / "conf"


def _levels(name: str) -> list:
    return yaml.safe_load((CONF / "markers" / f"{name}.yaml").read_text())["levels"]


def cases():
    """(name, kwargs of the run) of every checked reconstruction."""
    return [
        ("paper_native_f64", dict(levels="paper", duration=6.0, dtype="float64")),
        ("paper_generic_f64", dict(levels="paper", duration=6.0, dtype="float64", kernel_code="generic")),
        ("full41_native_f64", dict(levels="full41", duration=3.0, dtype="float64")),
        ("full41_limits_noise_f64", dict(levels="full41", duration=3.0, dtype="float64", noise_mm=2.0, gaps=2,
                                         cutoff_hz=4.0, joint_limits=True)),
        ("paper_mass_metric_f64", dict(levels="paper", duration=3.0, dtype="float64", posture_metric="mass")),
        ("paper_native_f32", dict(levels="paper", duration=6.0, dtype="float32")),
        ("ik_full41_f64", dict(levels="full41", duration=3.0, dtype="float64", solver="ik", noise_mm=2.0)),
    ]


def run_case(levels: str, duration: float, dtype: str, kernel_code: str = "auto", noise_mm: float = 0.0,
             gaps: int = 0, cutoff_hz: float | None = None, joint_limits: bool = False,
             posture_metric: str = "joint", solver: str = "dmc") -> dict:
    import mdcwarp as mw

    model = mw.build_human()
    data = mw.tai_chi(duration=duration, noise_mm=noise_mm, gaps=gaps)
    lv = [list(x) for x in mw.control.PAPER_LEVELS] if levels == "paper" else _levels(levels)
    trials = [mw.Trial(mw.TaskSpec(levels=lv, kp=kp, kv=2 * kp ** 0.5)) for kp in (400.0, 900.0)]
    if solver == "ik":  # the per-frame IK baseline on the same trials
        res = mw.InverseKinematics(model, data, trials, mw.IKSettings(), device="cpu", dtype=dtype).run(progress=False)
        return {k: np.asarray(getattr(res, k)) for k in ("q", "marker_tracked", "marker_error", "level_error")}
    ctrl = mw.ControllerSettings(joint_limits=joint_limits, posture_metric=posture_metric)
    sim = mw.SimSettings(kernel_code=kernel_code, cutoff_hz=cutoff_hz)
    res = mw.Reconstruction(model, data, trials, controller=ctrl, sim=sim, device="cpu", dtype=dtype).run(progress=False)
    return {k: np.asarray(getattr(res, k)) for k in ARRAYS}


def compare(a_path: str, b_path: str) -> int:
    a, b = np.load(a_path), np.load(b_path)
    worst = 0.0
    for key in sorted(set(a.files) | set(b.files)):
        if key not in a.files or key not in b.files:
            print(json.dumps({"array": key, "missing_in": a_path if key not in a.files else b_path}))
            worst = np.inf
            continue
        x, y = a[key].astype(np.float64), b[key].astype(np.float64)
        same_nan = bool(np.array_equal(np.isnan(x), np.isnan(y)))
        ok = ~np.isnan(x) & ~np.isnan(y)
        scale = float(np.max(np.abs(x[ok]))) if ok.any() else 0.0
        diff = float(np.max(np.abs(x[ok] - y[ok]))) if ok.any() else 0.0
        rel = diff / scale if scale > 0 else diff
        worst = max(worst, rel if same_nan else np.inf)
        print(json.dumps({"array": key, "max_rel_diff": rel, "max_abs_diff": diff, "same_nan": same_nan,
                          "identical": bool(same_nan and diff == 0.0)}))
    print(json.dumps({"worst_rel_diff": worst}))
    return 0


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", help="run every case and save the arrays here (.npz)")
    p.add_argument("--compare", nargs=2, metavar=("A", "B"), help="compare two saved files")
    a = p.parse_args(argv)
    if a.compare:
        return compare(*a.compare)
    if not a.out:
        p.error("give --out FILE or --compare A B")
    arrays = {}
    for name, kw in cases():
        for k, v in run_case(**kw).items():
            arrays[f"{name}/{k}"] = v
    np.savez(a.out, **arrays)
    print(json.dumps({"saved": a.out, "arrays": len(arrays)}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
