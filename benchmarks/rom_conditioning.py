"""Condition number of the joint-space mass matrix along the range-of-motion motion (data=rom).

Prints one JSON line per model (root, scaling): the largest and median condition number over
the frames, and the frame and time where it peaks.

    python benchmarks/rom_conditioning.py [--rate 30]
"""

import argparse
import json

import numpy as np

from mdcwarp.dynamics import Dynamics
from mdcwarp.fit import range_of_motion_q
from mdcwarp.model import build_human


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rate", type=float, default=30.0, help="frames per second sampled [Hz]")
    ap.add_argument("--duration", type=float, default=26.0, help="length of the sequence [s]")
    a = ap.parse_args()
    for root in ("floating", "fixed"):
        for kw in (dict(), dict(stature=1.60, mass=55.0, sex="female")):
            model = build_human(root=root, **kw)
            t = np.arange(int(a.duration * a.rate) + 1) / a.rate
            q = range_of_motion_q(model, t, a.duration)
            A = Dynamics(model, trials=len(t), dtype="float64", device="cpu").crba(q)
            cond = np.linalg.cond(A)
            k = int(np.argmax(cond))
            print(json.dumps({"bench": "rom_conditioning", "root": root, "stature": model.stature, "frames": len(t),
                              "cond_max": float(cond.max()), "cond_median": float(np.median(cond)),
                              "t_max_s": float(t[k])}))


if __name__ == "__main__":
    main()
