"""Robustness cases of direct marker control, one JSON line each (issue: DMC that does not blow up).

Every case runs the job's own path (Hydra config -> build_job -> make_solver -> run) with the
default settings (no cut-off given, default gains) unless the case names an override, on the CPU
in float32 as a user would. Per case: trials ok / recovered / diverged, re-seats, the RMS error
of the controlled markers [mm] per level after 0.5 s, and on synthetic data the largest joint
speed against the truth's (root translation excluded) and the median joint error against the
truth (geodesic per ball joint, as ``dmc_vs_ik.py``) [deg]. Metrics cover the tracked frames only (as the
job's summary: frames flagged re-seated or diverged are left out and counted).

    python benchmarks/robustness.py [--only NAME,...] [--list] [--quick] [--set OVERRIDE ...]
    python benchmarks/robustness.py --step-cost   # the step with the lever's damping against without (timing)

``--quick`` shortens the synthetic cases to 6 s (the suite's short versions live in
tests/test_robustness.py). Real-data cases read ../shared/data and are skipped where it is absent.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

SHARED = Path(os.environ.get("MDCWARP_SHARED_DATA", ROOT.parent / "shared" / "data"))

CPU = ["device=cpu", "plots=false"]
CMU = ["model.markerset=cmu41"]
HAMNER = ["data=hamner_running", "model.markerset=delaware"]


def cases(quick: bool):
    d = ["data.duration=6"] if quick else []
    out = []
    for markers in ("paper", "full41"):
        for noise in (0, 2, 5, 10):
            out.append((f"tai_chi_{markers}_noise{noise}", [f"markers={markers}", f"data.noise_mm={noise}"] + d))
    for markers in ("paper", "full41", "full41_flat"):  # eight times as fast: the truth turns at up to 2.7 rad/s
        for noise in (0, 5):
            out.append((f"tai_chi_fast_{markers}_noise{noise}", [f"markers={markers}", f"data.noise_mm={noise}",
                                                                  "data.period=1", "data.duration=" + ("6" if quick else "10")]))
    out.append(("tai_chi_seeds_noise5", ["+sweep=seeds", "data.noise_mm=5"] + d))
    out.append(("tai_chi_gains_noise5", ["+sweep=gains", "data.noise_mm=5"] + d))
    out.append(("readme_library", "readme"))
    out.append(("tai_chi_gaps", ["data.gaps=6", "data.gap_length=0.05"] + d))
    out.append(("tai_chi_long_gaps", ["data.gaps=6", "data.gap_length=0.5", "markers=full41"] + d))
    rd = ["data.duration=8"] if quick else []
    for markers in ("paper", "full41", "full41_flat"):
        out.append((f"rom_{markers}", ["data=rom", f"markers={markers}"] + rd))
        out.append((f"rom_{markers}_noise5", ["data=rom", f"markers={markers}", "data.noise_mm=5"] + rd))
        out.append((f"rom_{markers}_gen_scale0.95", ["data=rom", f"markers={markers}", "data.gen_scale=0.95"] + rd))
    for trial in ("85_02", "135_02"):
        for markers in ("full41", "full41_flat"):
            out.append((f"cmu_{trial}_{markers}", ["data=c3d", f"data.path={SHARED / 'cmu' / (trial + '.c3d')}"] + CMU
                        + [f"markers={markers}"]))
    for markers in ("delaware", "delaware_flat"):
        out.append((f"hamner_{markers}", HAMNER + [f"markers={markers}"]))
    return out


def run_overrides(overrides):
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    from mdcwarp.experiment import register_configs
    from mdcwarp.experiment.track import build_job, make_solver

    register_configs()
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base=None):
        cfg = OmegaConf.to_container(compose("track", overrides=CPU + list(overrides)), resolve=True)
    models, data, trials = build_job(cfg)
    return models[0], make_solver(cfg, models, data, trials).run(progress=False)


def run_readme():
    """The README's library example as the issue states it (2 mm noise, kp 100/400/900)."""
    from mdcwarp import Reconstruction, TaskSpec, Trial, build_human, tai_chi

    model = build_human(stature=1.80, mass=80.0)
    data = tai_chi(duration=20.0, noise_mm=2.0)
    trials = [Trial(TaskSpec(kp=kp, kv=2 * kp ** 0.5), params={"kp": kp}) for kp in (100.0, 400.0, 900.0)]
    return model, Reconstruction(model, data, trials, device="cpu").run(progress=False)


def measure(model, res) -> dict:
    sel = res.time >= 0.5
    T = len(res.trials)
    status = list(res.status)
    row = {"trials": T, "ok": status.count("ok"), "recovered": status.count("recovered"),
           "diverged": status.count("diverged")}
    row["reseats"] = int(np.sum(res.reseats)) if res.reseats is not None else 0
    err = np.where(res.tracked()[:, :, None], res.marker_error, np.nan)  # the tracked frames, as the summary
    lev_rms = []
    for t in range(T):
        e = err[t, sel]
        lev = res.controlled[t]
        lev_rms.append([float(1e3 * np.sqrt(np.nanmean(e[:, lev == k] ** 2))) for k in range(1, int(lev.max()) + 1)])
    row["rms_level_mm_median"] = [float(np.median([r[k] for r in lev_rms if len(r) > k])) for k in range(max(map(len, lev_rms)))]
    row["rms_controlled_mm_max"] = float(max(1e3 * np.sqrt(np.nanmean(err[t, sel][:, res.controlled[t] > 0] ** 2))
                                           for t in range(T)))
    from mdcwarp.model.skeleton import SLIDE

    rot = np.asarray(model.dof_type) != SLIDE  # joint speeds [rad/s]: root translation excluded
    qd = np.abs(res.qd[:, :, rot])
    row["qd_max"] = float(np.nanmax(qd))
    if res.q_true is not None:  # the truth's speeds from its positions (differences between frames)
        q_true = res.q_true[0]
        v = model.difference(q_true[1:], q_true[:-1]) * float(1 / (res.time[1] - res.time[0]))
        row["qd_true_max"] = float(np.nanmax(np.abs(v[:, rot])))
        row["qd_ratio"] = round(row["qd_max"] / max(row["qd_true_max"], 1e-9), 3)
        from dmc_vs_ik import joint_errors

        err = [float(np.degrees(np.median(joint_errors(model, res.q[t, sel].astype(np.float64), res.q_true[t, sel]))))
               for t in range(T)]
        row["joint_error_deg_median"] = float(np.median(err))  # per trial over joints and frames, then over trials
    return row


def step_costs(model, data, levels, controllers: dict, trials: int = 512, rounds: int = 3) -> tuple[dict, dict, dict]:
    """µs per trial-step of the whole step on the CPU (one thread, float32, ``trials`` copies of one
    trial) for each of ``controllers`` (name: ControllerSettings), in interleaved rounds: medians of
    the wall time and of the process's CPU time (a VM's stolen time left out), each {name: µs},
    and the reconstructions {name: Reconstruction}."""
    import statistics

    from mdcwarp.control import TaskSpec
    from mdcwarp.sim import Reconstruction, SimSettings, Trial

    recs = {k: Reconstruction(model, data, [Trial(TaskSpec(levels=levels))] * trials, device="cpu", dtype="float32",
                              controller=ctrl, sim=SimSettings(settle=0.0, chunk=64, threads=1))
            for k, ctrl in controllers.items()}
    for r in recs.values():
        r.plan.load()
        r.step(r.spf)
    wall = {k: [] for k in recs}
    cpu = {k: [] for k in recs}
    for _ in range(rounds):
        for k, r in recs.items():
            t0, c0 = time.perf_counter(), time.process_time()
            r.step(2 * r.spf)
            wall[k].append((time.perf_counter() - t0) / (2 * r.spf * trials))
            cpu[k].append((time.process_time() - c0) / (2 * r.spf * trials))
    med = {k: round(1e6 * statistics.median(v), 3) for k, v in wall.items()}
    med_cpu = {k: round(1e6 * statistics.median(v), 3) for k, v in cpu.items()}
    return med, med_cpu, recs


def hierarchies() -> tuple:
    """(name, levels) of the paper's subsets and the 41 markers in 7 levels."""
    import yaml

    from mdcwarp.control import PAPER_LEVELS

    full41 = yaml.safe_load((ROOT / "conf" / "markers" / "full41.yaml").read_text())["levels"]
    return ("paper", [list(x) for x in PAPER_LEVELS]), ("full41", full41)


def step_cost(trials: int = 512) -> None:
    """The step with ``solver.lever`` from the noise (the default) and 0 (off), tai chi with 5 mm
    noise (the goals filtered as the job does): one line per hierarchy."""
    from mdcwarp.control import ControllerSettings
    from mdcwarp.fit import tai_chi
    from mdcwarp.model import build_human

    model, data = build_human(), tai_chi(duration=6.0, noise_mm=5.0)
    for name, levels in hierarchies():
        ctrl = {"off": ControllerSettings(lever=0.0), "lever": ControllerSettings()}
        med, med_cpu, recs = step_costs(model, data, levels, ctrl, trials)
        print(json.dumps({"bench": "lever_step_cost", "hierarchy": name, "trials": trials, "threads": 1,
                          "lever_m_per_rad": recs["lever"].lever.tolist(), "us_per_trial_step": med, "cpu_us_per_trial_step": med_cpu,
                          "ratio_lever_to_off": round(med["lever"] / med["off"], 4)}), flush=True)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--only", default="", help="comma-separated case names (prefixes)")
    ap.add_argument("--list", action="store_true")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--step-cost", action="store_true", help="time the step with the lever's damping against without")
    ap.add_argument("--set", nargs="*", default=[], metavar="OVERRIDE",
                    help="Hydra overrides added to every case (not the README example), e.g. solver.sr_threshold=0.1")
    args = ap.parse_args(argv)
    if args.step_cost:
        step_cost()
        return
    todo = cases(args.quick)
    if args.only:
        want = args.only.split(",")
        todo = [c for c in todo if any(c[0].startswith(w) for w in want)]
    if args.list:
        print("\n".join(c[0] for c in todo))
        return
    for name, ov in todo:
        if ov != "readme" and any("shared" in o or o.startswith("data=hamner") for o in ov) and not SHARED.exists():
            print(json.dumps({"case": name, "skipped": f"{SHARED} absent"}), flush=True)
            continue
        t0 = time.perf_counter()
        model, res = run_readme() if ov == "readme" else run_overrides(list(ov) + args.set)
        row = {"case": name, **({"set": args.set} if args.set and ov != "readme" else {}), **measure(model, res),
               "wall_s": round(time.perf_counter() - t0, 1)}
        print(json.dumps(row), flush=True)


if __name__ == "__main__":
    main()
