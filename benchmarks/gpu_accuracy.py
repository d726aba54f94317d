"""What CUDA fast math does to a reconstruction: the synthetic tai chi (known joint trajectory)
on a GPU in float32, with and without ``SimSettings.fast_math``, paper subsets and 41 markers.

Prints JSON lines: per hierarchy and setting, the marker RMS of each level after 0.5 s [m] (worst trial), the
joint error against the ground truth over every joint (RMS and max [rad | m]), and
the largest joint difference between the two settings [rad | m]. Usage:
    python benchmarks/gpu_accuracy.py [--device cuda:0] [--duration 3] [--trials 4]
"""

from __future__ import annotations

import argparse
import json

import numpy as np
import warp as wp
from gpu_throughput import FULL41, source_commit  # sibling script (its folder is on sys.path)

from mdcwarp._warp import init, resolve_device
from mdcwarp.control import PAPER_LEVELS, TaskSpec
from mdcwarp.experiment import summarize
from mdcwarp.fit import tai_chi
from mdcwarp.model import build_human
from mdcwarp.sim import Reconstruction, SimSettings, Trial


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--device", default="cuda:0")
    p.add_argument("--duration", type=float, default=3.0, help="[s] of tai chi")
    p.add_argument("--trials", type=int, default=4)
    a = p.parse_args(argv)
    init()
    dev = resolve_device(a.device)
    model = build_human()
    data = tai_chi(duration=a.duration, device=dev)
    card = wp.get_device(dev).name
    for name, levels in (("paper", [list(x) for x in PAPER_LEVELS]), ("full41", FULL41)):
        res = {}
        for fast in (False, True):
            rec = Reconstruction(model, data, [Trial(TaskSpec(levels=levels))] * a.trials, device=dev,
                                 dtype="float32", sim=SimSettings(settle=0.2, fast_math=fast))
            res[fast] = r = rec.run(progress=False)
            rows = summarize(r)["trials"]  # the main job's per-trial metrics [mm]
            per_level = [1e-3 * max(x[f"rms_level{k}_mm"] for x in rows) for k in range(1, r.controlled[0].max() + 1)]
            sel = r.time >= 0.5
            err = (r.q - r.q_true)[:, sel]  # every joint (those no marker determines follow the posture task)
            print(json.dumps(dict(bench="gpu_accuracy", hierarchy=name, fast_math=rec.fast_math, card=card,
                                  commit=source_commit(), trials=a.trials, duration_s=a.duration,
                                  status=sorted(set(r.status)), level_rms_m=per_level,
                                  q_err_rms=float(np.sqrt(np.mean(err ** 2))), q_err_max=float(np.abs(err).max()))),
                  flush=True)
        print(json.dumps(dict(bench="gpu_accuracy_diff", hierarchy=name, card=card,
                              max_abs_dq_fast_vs_ieee=float(np.abs(res[True].q - res[False].q).max()),
                              max_abs_dtorque_fast_vs_ieee=float(np.abs(res[True].torque - res[False].torque).max()),
                              max_abs_drms_m=float(np.abs(res[True].rms_error(0.5) - res[False].rms_error(0.5)).max()))),
              flush=True)


if __name__ == "__main__":
    main()
