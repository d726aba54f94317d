"""Direct marker control against per-frame IK on noisy tai chi: joint error against the truth and
joint jerk, one JSON line per point (issue: DMC that does not blow up, "against noise").

Both run on the same data (41 markers, ``data.noise_mm``, default 5 mm) and model. DMC runs its
defaults (cut-off from the data's noise) with ``full41_flat`` and ``full41``; IK gets the automatic
cut-off and a grid of cut-offs (default 1-10 Hz in 0.5 Hz steps), which traces its error-jerk curve.
Joint error: the geodesic angle of each ball joint (root orientation included) and the angle of
each hinge against the truth, root translation excluded, median over joints and frames after
0.5 s [deg]. Jerk: third differences of the anatomical angles at the capture rate, RMS over
joints and frames [deg/s^3]. A DMC point is *dominated* when some IK point is no worse on both.

    python benchmarks/dmc_vs_ik.py [--noise-mm 5] [--duration 20] [--grid 1:10:0.5]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def joint_errors(model, q, q_true) -> np.ndarray:
    """(F, joints) [rad]: geodesic angle per ball joint, |angle difference| per hinge."""
    from mdcwarp.model.skeleton import HINGE

    cols = []
    for a in model.ball_qadr:
        d = np.abs(np.sum(q[:, a:a + 4] * q_true[:, a:a + 4], axis=1))
        cols.append(2.0 * np.arccos(np.clip(d, 0.0, 1.0)))
    for i in range(model.n):
        if model.dof_type[i] == HINGE:
            a = model.dof_qadr[i]
            cols.append(np.abs(np.angle(np.exp(1j * (q[:, a] - q_true[:, a])))))
    return np.stack(cols, axis=1)


def point(model, res, t: int = 0) -> dict:
    sel = res.time >= 0.5
    q = res.q[t, sel].astype(np.float64)
    qt = res.q_true[t, sel]
    err = joint_errors(model, q, qt)
    rate = 1.0 / (res.time[1] - res.time[0])
    hinge = np.array([not n.endswith(("_tx", "_ty", "_tz")) for n in res.coord_names])
    jerk = np.diff(res.angles[t, sel][:, hinge].astype(np.float64), 3, axis=0) * rate ** 3
    return {"joint_error_deg_median": float(np.degrees(np.median(err))),
            "jerk_rms_deg_s3": float(np.degrees(np.sqrt(np.mean(jerk ** 2)))),
            "status": res.status[t]}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--noise-mm", type=float, default=5.0)
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--grid", default="1:10:0.5", help="IK cut-offs lo:hi:step [Hz]")
    args = ap.parse_args(argv)
    import yaml

    from mdcwarp import IKSettings, InverseKinematics, Reconstruction, TaskSpec, Trial, build_human, tai_chi

    model = build_human()
    data = tai_chi(duration=args.duration, noise_mm=args.noise_mm)
    levels = {name: yaml.safe_load((ROOT / "conf" / "markers" / f"{name}.yaml").read_text())["levels"]
              for name in ("full41_flat", "full41")}
    dmc = {}
    for name, lv in levels.items():
        res = Reconstruction(model, data, [Trial(TaskSpec(levels=lv))], device="cpu").run(progress=False)
        dmc[name] = {"solver": "dmc", "markers": name, "cutoff_hz": res.info["cutoff_hz"][0], **point(model, res)}
    lo, hi, step = (float(x) for x in args.grid.split(":"))
    ik = []
    for fc in [None] + list(np.arange(lo, hi + 1e-9, step)):
        solver = InverseKinematics(model, data, [Trial(TaskSpec(levels=levels["full41_flat"]))],
                                   IKSettings(cutoff_hz=None if fc is None else float(fc)), device="cpu")
        res = solver.run(progress=False)
        row = {"solver": "ik", "cutoff_hz": solver.cutoffs[0][0], "auto": fc is None, **point(model, res)}
        ik.append(row)
        print(json.dumps(row), flush=True)
    for row in dmc.values():
        e, j = row["joint_error_deg_median"], row["jerk_rms_deg_s3"]
        by = [r["cutoff_hz"] for r in ik if r["joint_error_deg_median"] <= e and r["jerk_rms_deg_s3"] <= j]
        row["dominated_by_ik_cutoffs_hz"] = by
        print(json.dumps(row), flush=True)


if __name__ == "__main__":
    main()
