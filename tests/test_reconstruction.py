"""Reconstruction of the synthetic tai chi against its ground truth; divergence; bad input."""

import numpy as np
import pytest
import yaml

from conftest import ROOT, devices, step_devices
from mdcwarp._warp import trial_parts
from mdcwarp.control import PAPER_LEVELS, ControllerSettings, TaskSpec
from mdcwarp.dynamics import Dynamics
from mdcwarp.fit import tai_chi
from mdcwarp.model import build_human
from mdcwarp.sim import Reconstruction, SimSettings, Trial
from reference import onto_markers, prioritized_qdd


@pytest.fixture(scope="module", params=step_devices(), ids=lambda p: p[0])
def paper_run(request):
    """The paper's subsets on the tai chi, on every available device (its production settings)."""
    device, dtype = request.param
    model = build_human()
    data = tai_chi(duration=20.0)
    rec = Reconstruction(model, data, [Trial(TaskSpec())], device=device, dtype=dtype)
    return model, data, rec.run(progress=False)


def test_paper_accuracy(paper_run):
    """No noise, same model, after 0.5 s: level 1 <= 1 mm RMS, level 2 <= 2 mm RMS."""
    model, _, res = paper_run
    assert res.status == ["ok"]
    rms = res.rms_error(0.5)[0]
    lev = res.controlled[0]
    l1 = np.sqrt(np.mean(rms[lev == 1] ** 2))
    l2 = np.sqrt(np.mean(rms[lev == 2] ** 2))
    assert l1 <= 1e-3 and l2 <= 2e-3, (l1, l2)
    assert set(np.array(model.marker_names)[lev == 1]) == set(PAPER_LEVELS[0])


@pytest.fixture(scope="module")
def full_run():
    model = build_human()
    data = tai_chi(duration=8.0)
    levels = yaml.safe_load((ROOT / "conf" / "markers" / "full41.yaml").read_text())["levels"]
    rec = Reconstruction(model, data, [Trial(TaskSpec(levels=levels))], device="cpu", dtype="float64")
    return model, levels, rec.run(progress=False)


@pytest.fixture(scope="module")
def exact_paper_run():
    """The paper's subsets on the tai chi with the exact dynamically consistent inverse at every
    level (no damping): the setting eq. 14-17 and their bound are derived for."""
    model = build_human()
    data = tai_chi(duration=10.0)
    rec = Reconstruction(model, data, [Trial(TaskSpec())], device="cpu", dtype="float64",
                         controller=ControllerSettings(sr_damp=0.0))
    return model, data, rec.run(progress=False)


def test_determined_joint_error_within_bound_paper_markers(exact_paper_run):
    """The paper's four markers, no noise: the joint error the controlled markers determine stays
    within the recorded bound ||Jbar_x|| ||Dx_x|| on >= 99 % of frames after 0.5 s.

    The determined part is q - q*, with q* the configuration closest to q (A-metric) that puts the
    controlled markers exactly on the truth's (Gauss-Newton, tests/reference.py). Its
    linearisation at q is Jbar_x J_x (q - q_true) only while q - q_true is small in every
    direction; with four markers the undetermined directions (right arm swivel, pronation,
    wrists, neck, legs) sit at the posture's nominal values, 10-15 degrees from the truth, and
    the curvature of the marker map over that distance exceeds the sub-micrometre tracking error,
    so the projector taken at q is not the determined error there (see the 41-marker test).
    Level 2 is near-singular on this motion (condition number about 4e3): where the default
    damping acts on it, the joints do not chase its marker error along the weak direction, and the
    linear bound of the exact inverse no longer describes that error."""
    model, data, res = exact_paper_run
    frames = np.flatnonzero(res.time >= 0.5)[::4]
    markers = [m for lv in PAPER_LEVELS for m in lv]
    q = res.q[0, frames]
    dyn = Dynamics(model, trials=len(frames), dtype="float64", device="cpu")
    x_true = dyn.marker_positions(res.q_true[0, frames], markers)
    q_star = onto_markers(dyn, q, markers, x_true)
    assert np.abs(dyn.marker_positions(q_star, markers) - x_true).max() < 1e-9
    determined = np.linalg.norm(model.difference(q_star, q), axis=1)
    bound = res.dq_bound[0, frames]
    assert np.mean(determined <= bound) >= 0.99, np.mean(determined <= bound)
    assert np.median(determined / bound) > 0.01  # the bound is not vacuous
    # the recorded estimate dq = Jbar_x Dx_x is that correction, q* - q
    err = np.linalg.norm(res.dq[0, frames] - model.difference(q_star, q), axis=1)
    assert np.median(err / determined) < 0.05


def test_posture_holds_the_undetermined_directions(paper_run):
    """With the joint-metric posture the coordinates the four markers leave free stay near their
    start values: no coordinate is off the truth by more than 25 degrees RMS (the truth moves
    those coordinates by up to 0.28 rad). The dynamically consistent projection let light
    distal joints drift by 60-230 degrees here."""
    model, _, res = paper_run
    sel = res.time >= 0.5
    rms = np.sqrt(np.mean((res.angles[0, sel] - res.angles_true[0, sel]) ** 2, axis=0))
    rot = np.array(["pelvis_t" not in d for d in model.coord_names])  # angles only
    worst = model.coord_names[int(np.argmax(np.where(rot, rms, 0)))]
    assert np.degrees(rms[rot]).max() < 25.0, (worst, np.degrees(rms[rot]).max())


def test_determined_joint_error_within_bound_41_markers(full_run):
    """41 markers in 7 levels, no noise: here q stays close to q_true in every direction, so the
    linear form holds: P (q - q_true), P = Jbar_x J_x the projector onto what the controlled
    markers determine, stays within ||Jbar_x|| ||Dx_x|| on >= 99 % of frames after 0.5 s, and
    the estimate dq = Jbar_x Dx_x predicts q_true - q."""
    model, levels, res = full_run
    assert res.status == ["ok"]
    frames = np.flatnonzero(res.time >= 0.5)[::3]
    q = res.q[0, frames]
    dq_true = model.difference(res.q_true[0, frames], q)
    dyn = Dynamics(model, trials=len(frames), dtype="float64", device="cpu")
    A = dyn.crba(q)
    Js = [dyn.marker_jacobians(q, None, list(lv))[3] for lv in levels]
    inside = []
    for k in range(len(frames)):
        _, N = prioritized_qdd(A[k], [(J[k], np.zeros(J.shape[1])) for J in Js], rcond=1e-5)
        inside.append(np.linalg.norm((np.eye(model.n) - N) @ dq_true[k]) <= res.dq_bound[0, frames[k]])
    assert np.mean(inside) >= 0.99, np.mean(inside)
    est = res.dq[0, frames]
    assert np.median(np.linalg.norm(est - dq_true, axis=1) / np.linalg.norm(dq_true, axis=1)) < 0.1
    assert np.all(np.linalg.norm(est, axis=1) <= res.dq_bound[0, frames] * (1 + 1e-9))


def test_undetermined_joints_are_named(paper_run):
    """Legs and neck move no controlled marker: their Jacobian columns are identically zero."""
    model, _, res = paper_run
    dyn = Dynamics(model, trials=1, dtype="float64", device="cpu")
    markers = [m for lv in PAPER_LEVELS for m in lv]
    J = dyn.marker_jacobians(res.q[0, 100:101], None, markers)[3][0]
    undetermined = {model.dof_names[i] for i in np.flatnonzero(np.abs(J).max(0) == 0)}
    assert {"knee_flexion_l", "neck_rx", "neck_ry", "neck_rz", "wrist_flexion_r", "ankle_inversion_r"} <= undetermined
    assert "elbow_flexion_l" not in undetermined and "lumbar_rz" not in undetermined


@pytest.mark.parametrize("device", devices())
def test_diverging_trial_is_flagged_and_reseated_while_the_batch_goes_on(device):
    model = build_human()
    data = tai_chi(duration=2.0)
    trials = [Trial(TaskSpec()), Trial(TaskSpec(kp=4e8, kv=1e5)), Trial(TaskSpec(levels=[["LWRA"]]))]
    # the range task off: with the default forearm ranges the absurd gains' runaway is braked at
    # the wrist and pronation, and that trial no longer diverges
    res = Reconstruction(model, data, trials, device=device, dtype="float32", controller=ControllerSettings(joint_limits="none"),
                         sim=SimSettings(settle=0.2)).run(progress=False)
    assert res.status[0] == "ok" and res.status[2] == "ok" and res.status[1] in ("recovered", "diverged")
    assert np.all(np.isfinite(res.q[0])) and np.all(np.isfinite(res.q[2]))
    assert res.reseats[1] >= 1 and (res.frame_flag[1] != 0).any() and (res.frame_flag[[0, 2]] == 0).all()
    recorded = np.isfinite(res.q[1, :, 0])
    assert np.all(np.isfinite(res.q[1, recorded]))


@pytest.mark.parametrize("device", devices())
def test_gaps_drop_rows_and_tracking_resumes(device):
    model = build_human()
    data = tai_chi(duration=4.0)
    i = data.labels.index("LWRA")
    data.xyz[100:160, i] = np.nan  # a 1 s gap: longer than max_gap, so the rows drop out
    res = Reconstruction(model, data, [Trial(TaskSpec())], device=device, dtype="float32").run(progress=False)
    assert res.status == ["ok"]
    assert np.all(np.isnan(res.marker_goal[0, 101:159, i]))
    e = res.marker_error[0, :, i]
    assert np.nanmax(e[(res.time > 0.5) & (res.time < 1.6)]) < 1e-3
    assert np.nanmax(e[res.time > 3.5]) < 1e-3  # back on track after the gap


@pytest.mark.parametrize("tasks,match", [
    (TaskSpec(levels=[["RSHO", "NOSE"]]), "NOSE"),
    (TaskSpec(levels=[["RSHO"], []]), "level 2 is an empty subset"),
    (TaskSpec(levels=[]), "no level"),
    (TaskSpec(kp=[400.0, -1.0]), "kp"),
    (TaskSpec(kv=-40.0), "kv"),
    (TaskSpec(levels=[["RSHO"], ["RSHO"]]), "appears in level 1 and level 2"),
])
def test_bad_tasks_fail_before_any_simulation(tasks, match):
    model = build_human()
    data = tai_chi(duration=0.5)
    with pytest.raises(ValueError, match=match):
        Reconstruction(model, data, [Trial(TaskSpec()), Trial(tasks)], device="cpu")


def test_marker_missing_from_data_is_an_error():
    model = build_human()
    data = tai_chi(duration=0.5).select(["RSHO", "LWRA", "LELB"])
    with pytest.raises(ValueError, match="RWRA"):
        Reconstruction(model, data, [Trial(TaskSpec())], device="cpu")


def test_realtime_one_trial(paper_run):
    """One trial runs many times faster than real time on the CPU (the benchmark measures it
    properly). Not on a GPU: a single trial runs at about half real time (H100, 2026-12-22), the
    latency of one trial's whole step; the lanes that share its task levels shorten it by 1.1 to
    1.65 times, not to real time."""
    _, _, res = paper_run
    if res.info["device"] != "cpu":
        pytest.skip("a single trial on a GPU runs at about 0.5x real time: one trial's serial step")
    assert res.info["realtime_factor"] > 5


@pytest.mark.parametrize("lever", [None, 0.02])
def test_split_step_equals_fused_step(lever):
    """The step as split kernels per control step (the GPU's launch plan, the range level's
    solves included; with and without ControllerSettings.lever's damping), its task levels with the
    lanes of a thread block sharing each trial's level rows (the GPU's plan for small batches; here
    four lanes as cooperative CPU fibers, whose barriers interleave them), gives the fused
    launch's numbers bit for bit (generic code, which compiles quickly; one thread per trial in
    the split kernels and the native lanes are checked on a GPU, tests/test_gpu.py). A third trial
    with absurd gains brings in the range level's rows."""
    import dataclasses

    import warp as wp

    model = build_human()
    data = tai_chi(duration=1.0)
    levels = yaml.safe_load((ROOT / "conf" / "markers" / "full41.yaml").read_text())["levels"]
    trials = [Trial(TaskSpec()), Trial(TaskSpec(levels=levels)), Trial(TaskSpec(kp=4e8, kv=1e5))]
    out = []
    for split, lanes in ((False, 1), (True, 4)):
        rec = Reconstruction(model, data, trials, device="cpu", dtype="float64", controller=ControllerSettings(lever=lever),
                             sim=SimSettings(settle=0.0, chunk=4, kernel_code="generic"))
        rec.plan = dataclasses.replace(rec.plan, lanes=lanes)
        was = wp.config.enable_cpu_blocks
        wp.config.enable_cpu_blocks = lanes > 1
        try:
            rec.step(3 * rec.spf, split=split)
        finally:
            wp.config.enable_cpu_blocks = was
        out.append((rec.state.q.numpy().copy(), rec.rec.q.numpy().copy(), rec.rec.bound.numpy().copy(),
                    rec.rec.cond.numpy().copy(), rec.rec.level_err.numpy().copy(), rec.cwork.nr.numpy()[:3].copy()))
    for a, b in zip(out[0], out[1]):  # state, recorded q and bound, condition numbers, level errors
        np.testing.assert_array_equal(a, b)
    assert np.isfinite(out[0][2]).all() and np.abs(out[0][0]).max() > 0
    assert out[1][5][2] > 0  # the range level had rows


@pytest.mark.parametrize("root,levels,lever", [("floating", "paper", 0.02), ("floating", "full41", None)])
def test_native_kernels_match_generic(root, levels, lever):
    """The step compiled for the skeleton (kernel_code='native': straight-line tree solves,
    unrolled support loops) gives the generic step's motion to rounding, float64, with the paper
    and the 41-marker hierarchies (the paper's with ControllerSettings.lever's damping on; other
    trees, fixed roots and forests among them: the tree functions against the generic ones in
    tests/test_native.py)."""
    model = build_human(root=root)
    lv = [list(x) for x in PAPER_LEVELS] if levels == "paper" else \
        yaml.safe_load((ROOT / "conf" / "markers" / "full41.yaml").read_text())["levels"]
    data = tai_chi(duration=1.0)
    out = {}
    for code in ("generic", "native"):
        rec = Reconstruction(model, data, [Trial(TaskSpec(levels=lv))] * 2, device="cpu", dtype="float64",
                             controller=ControllerSettings(lever=lever), sim=SimSettings(settle=0.2, kernel_code=code))
        assert rec.kernel_code == code
        out[code] = rec.run(progress=False)
    g, n = out["generic"], out["native"]
    assert g.status == n.status == ["ok", "ok"]
    assert np.abs(g.q - n.q).max() < 1e-9
    assert np.abs(g.torque - n.torque).max() < 1e-6 * max(1.0, np.abs(g.torque).max())
    assert np.abs(g.dq_bound - n.dq_bound).max() < 1e-9


def test_bad_kernel_code_named():
    with pytest.raises(ValueError, match="kernel_code"):
        Reconstruction(build_human(), tai_chi(duration=0.5), [Trial(TaskSpec())], device="cpu",
                       sim=SimSettings(kernel_code="fast"))


def test_fast_math_is_a_gpu_setting():
    """solver.fast_math must be a boolean (the error names it); on the CPU the step is the plain
    IEEE build whatever it says (the same kernels as with fast_math off)."""
    with pytest.raises(ValueError, match="fast_math"):
        Reconstruction(build_human(), tai_chi(duration=0.5), [Trial(TaskSpec())], device="cpu",
                       sim=SimSettings(fast_math="yes"))
    recs = [Reconstruction(build_human(), tai_chi(duration=0.5), [Trial(TaskSpec())], device="cpu",
                           sim=SimSettings(fast_math=f)) for f in (True, False)]
    assert not recs[0].fast_math and not recs[1].fast_math
    assert recs[0].ns is recs[1].ns


def test_trial_parts_cover_the_axis_once():
    for T in (1, 2, 5, 64, 1000):
        for k in (1, 2, 3, 7, 64):
            parts = trial_parts(T, k)
            assert parts[0][0] == 0 and parts[-1][1] == T and len(parts) == min(k, T)
            assert all(a < b for a, b in parts) and all(p[1] == q[0] for p, q in zip(parts, parts[1:]))
            sizes = [b - a for a, b in parts]
            assert max(sizes) - min(sizes) <= 1


def test_cpu_threads_give_bit_identical_runs():
    """The trial axis stepped by 1, 2 or 3 CPU threads: the same bits in every recorded field,
    with a trial that diverges and is re-seated on the way (the host work between launches) and
    trials of different lengths of work (one stops early)."""
    model = build_human()
    data = tai_chi(duration=1.5)
    trials = [Trial(TaskSpec()), Trial(TaskSpec(kp=4e8, kv=1e5)), Trial(TaskSpec(levels=[["LWRA"]])),
              Trial(TaskSpec(kp=900.0, kv=60.0)), Trial(TaskSpec(levels=[["RSHO", "LWRA", "LELB", "RWRA"]]))]
    out = []
    for threads in (1, 2, 3):
        rec = Reconstruction(model, data, trials, device="cpu", dtype="float32",
                             controller=ControllerSettings(joint_limits="none"),  # so that trial 1 diverges
                             sim=SimSettings(settle=0.2, chunk=32, threads=threads))
        assert rec.threads == threads and len(rec.trial_threads.parts) == threads
        out.append(rec.run(progress=False))
    ref = out[0]
    assert ref.reseats[1] >= 1 and ref.status[0] == "ok"
    for res in out[1:]:
        assert res.status == ref.status and np.array_equal(res.reseats, ref.reseats)
        for name in ("q", "qd", "torque", "marker_tracked", "dq_bound", "level_cond"):
            np.testing.assert_array_equal(getattr(res, name), getattr(ref, name), err_msg=name)
        np.testing.assert_array_equal(res.frame_flag, ref.frame_flag)


def test_threads_setting_is_checked_and_capped():
    with pytest.raises(ValueError, match="threads"):
        Reconstruction(build_human(), tai_chi(duration=0.5), [Trial(TaskSpec())], device="cpu",
                       sim=SimSettings(threads=0))
    rec = Reconstruction(build_human(), tai_chi(duration=0.5), [Trial(TaskSpec())] * 2, device="cpu",
                         sim=SimSettings(threads=8))
    assert rec.threads == 2  # no more threads than trials


def test_auto_device_keeps_small_batches_on_the_cpu(monkeypatch):
    """With a GPU present, device='auto' takes it for a batch of at least GPU_TRIALS_PER_CORE trials
    per CPU thread, and keeps smaller batches on the CPU (one GPU thread per trial is slower there);
    a named device is taken as named."""
    import warp as wp

    from mdcwarp._warp import GPU_TRIALS_PER_CORE, resolve_device

    monkeypatch.setattr(wp, "get_cuda_device_count", lambda: 1)
    edge = GPU_TRIALS_PER_CORE * 2
    assert resolve_device("auto", trials=edge - 1, cores=2) == "cpu"
    assert resolve_device("auto", trials=edge, cores=2) == "cuda:0"
    assert resolve_device("auto", trials=edge, cores=4) == "cpu"
    assert resolve_device("auto") == "cuda:0"  # batch unknown: the GPU
    assert resolve_device("cuda", trials=1, cores=16) == "cuda:0"
    assert resolve_device("cpu", trials=10**6) == "cpu"


def test_gpu_blocks_spread_small_batches_over_every_multiprocessor():
    """The step's block size on a GPU: the largest allowed size that still gives each of the GPU's
    multiprocessors a block, the smallest where even that cannot, 256 where nothing is known."""
    from mdcwarp.sim.plan import BLOCK_DIMS, gpu_block_dim

    assert gpu_block_dim(None, 132) == gpu_block_dim(1024, None) == 256
    for sms in (1, 8, 46, 114, 132, 144):
        for trials in (1, 31, 64, 1000, 1024, 4224, 8192, 16895, 32768, 131072):
            bd = gpu_block_dim(trials, sms)
            assert bd in BLOCK_DIMS
            fills = [b for b in BLOCK_DIMS if -(-trials // b) >= sms]
            assert bd == (max(fills) if fills else min(BLOCK_DIMS)), (trials, sms, bd)


def test_small_batches_share_each_trial_between_lanes():
    """The task levels' threads per trial on a GPU: a warp's worth while the batch puts at most
    4 trials on each multiprocessor, one thread above (and wherever the GPU or batch is unknown)."""
    from mdcwarp.sim.plan import LEVEL_LANES, level_lanes

    assert level_lanes(None, 132) == level_lanes(64, None) == 1
    for sms in (1, 46, 132):
        for trials in (1, 64, 4 * sms, 4 * sms + 1, 32768):
            assert level_lanes(trials, sms) == (LEVEL_LANES if trials <= 4 * sms else 1), (trials, sms)


@pytest.mark.parametrize("levels", ["paper", "full41"])
def test_motion_within_its_ranges_is_untouched(levels):
    """Every range held (``joint_limits='all'``) on a motion that keeps to its ranges (the tai chi
    on the exact model) gives the motion without the range task bit for bit: a coordinate gets a
    row only where the markers' acceleration breaks its brake, and here none does. The same
    trials with a range narrowed onto the motion's path get rows and keep to the narrowed range."""
    import dataclasses

    model = build_human()
    data = tai_chi(duration=2.0)
    spec = TaskSpec() if levels == "paper" else TaskSpec(levels=yaml.safe_load(
        (ROOT / "conf" / "markers" / "full41.yaml").read_text())["levels"])
    out = {}
    for jl in ("none", "all"):
        out[jl] = Reconstruction(model, data, [Trial(spec)], device="cpu", dtype="float64",
                                 controller=ControllerSettings(joint_limits=jl), sim=SimSettings(settle=0.2)).run(progress=False)
    np.testing.assert_array_equal(out["none"].q, out["all"].q)
    # the right elbow's upper bound moved to 5 degrees below the largest flexion it reaches
    k = model.coord_names.index("elbow_flexion_r")
    peak = float(np.max(out["none"].angles[0][:, k]))
    i = model.dof_names.index("elbow_flexion_r")
    upper, coord_upper = np.array(model.q_upper, dtype=float), np.array(model.coord_upper, dtype=float)
    upper[i] = coord_upper[k] = peak - np.deg2rad(5.0)
    narrowed = dataclasses.replace(model, q_upper=upper, coord_upper=coord_upper)
    res = Reconstruction(narrowed, data, [Trial(spec)], device="cpu", dtype="float64",
                         controller=ControllerSettings(joint_limits="all"), sim=SimSettings(settle=0.2)).run(progress=False)
    assert res.status == ["ok"]
    assert np.max(res.angles[0][:, k]) <= upper[i] + np.deg2rad(0.5)
    assert np.max(res.angles[0][:, k]) > upper[i] - np.deg2rad(2.0)  # held at the bound, not short of it


def test_forearm_ranges_by_default_brake_a_runaway():
    """The default range task holds pronation and the wrists (``joint_limits='forearm'``): a trial
    with absurd gains, which diverges with the task off (the tests above), runs to its end with
    its forearm coordinates within 5 degrees of their ranges; the task's choices are checked."""
    model = build_human()
    data = tai_chi(duration=2.0)
    res = Reconstruction(model, data, [Trial(TaskSpec(kp=4e8, kv=1e5))], device="cpu", dtype="float32",
                         sim=SimSettings(settle=0.2)).run(progress=False)
    assert res.status == ["ok"] and res.reseats[0] == 0
    forearm = [k for k, c in enumerate(model.coord_names) if c.startswith(("pronation_", "wrist_"))]
    ang = res.angles[0][:, forearm]
    lo, hi = np.asarray(model.coord_lower)[forearm], np.asarray(model.coord_upper)[forearm]
    assert np.all(ang >= lo - np.deg2rad(5)) and np.all(ang <= hi + np.deg2rad(5))
    from mdcwarp.control import range_dofs

    assert range_dofs(model.dof_names, "forearm").sum() == 6 and range_dofs(model.dof_names, True).all()
    assert range_dofs(model.dof_names, "limbs").sum() == 10
    assert not range_dofs(model.dof_names, "none").any()
    with pytest.raises(ValueError, match="joint_limits"):
        Reconstruction(model, data, [Trial()], device="cpu", controller=ControllerSettings(joint_limits="arms"))
