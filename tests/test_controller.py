"""The prioritized controller against its defining properties and a dense numpy reference."""

import numpy as np
import pytest
import yaml

from conftest import ROOT, random_q, step_devices
from mdcwarp.control import ControllerSettings, TaskSpec
from mdcwarp.data import MarkerData
from mdcwarp.dynamics import Dynamics
from mdcwarp.fit import tai_chi
from mdcwarp.model import build_human, load_markerset
from mdcwarp.sim import Reconstruction, SimSettings, Trial
from reference import prioritized_qdd

L1, L2, L3 = ["RSHO", "LWRA"], ["LELB", "RWRA"], ["LFIN", "C7"]


@pytest.fixture(scope="module")
def setup():
    model = build_human()
    data = tai_chi(duration=1.0)
    rng = np.random.default_rng(5)
    q = random_q(model, 1, rng, 0.4)
    qd = rng.uniform(-1.0, 1.0, (1, model.n))
    return model, data, q, qd


def _evaluate(model, data, hierarchies, q, qd, time=-1.0, posture=True, gains=(0.0, 0.0), post=(0.0, 1.0), **ctrl):
    trials = [Trial(TaskSpec(levels=h, kp=gains[0], kv=gains[1], posture_kp=post[0], posture_kv=post[1])) for h in hierarchies]
    rec = Reconstruction(model, data, trials, device="cpu", dtype="float64",
                         controller=ControllerSettings(sr_damp=0.0, **ctrl), sim=SimSettings(init="nominal"))
    T = len(trials)
    return rec.evaluate_controller(np.repeat(q, T, 0), np.repeat(qd, T, 0), time, posture=posture)


def _task_terms(model, q, qd, markers):
    dyn = Dynamics(model, trials=1, dtype="float64", device="cpu")
    _, _, xdd, J = dyn.marker_jacobians(q, qd, markers)
    return J[0], xdd[0].ravel()


FULL41 = yaml.safe_load((ROOT / "conf" / "markers" / "full41.yaml").read_text())["levels"]


@pytest.mark.parametrize("metric,hierarchy", [("joint", "three"), ("mass", "three"), ("joint", "full41")])
def test_matches_dense_reference(setup, metric, hierarchy):
    """kp = kv = 0 and goals held (t < 0): xdd* = 0, so e_k = -Jdot_k qd; posture qdd_p = -qd
    projected in either null-space metric. The 41-marker hierarchy has overdetermined levels
    (least squares) and levels that take every remaining coordinate of their support (the
    kernel then zeroes those coordinates instead of projecting)."""
    model, data, q, qd = setup
    levels_m = [L1, L2, L3] if hierarchy == "three" else FULL41
    qdd, tau = _evaluate(model, data, [levels_m], q, qd, posture_metric=metric)
    dyn = Dynamics(model, trials=1, dtype="float64", device="cpu")
    A = dyn.crba(q)[0]
    b = dyn.bias_forces(q, qd)[0]
    levels = []
    for L in levels_m:
        J, jdqd = _task_terms(model, q, qd, L)
        levels.append((J, -jdqd))
    ref, _ = prioritized_qdd(A, levels, -qd[0], rcond=1e-9, metric=metric)
    assert np.abs(qdd[0] - ref).max() < 1e-8 * np.abs(ref).max()
    assert np.abs(tau[0] - (A @ ref + b)).max() < 1e-8 * np.abs(tau[0]).max()


@pytest.mark.parametrize("hierarchy", ["three", "full41"])
def test_lever_damping_matches_dense_reference(setup, hierarchy):
    """ControllerSettings.lever: each level's share against the dense reference written from its
    definition (reference.prioritized_qdd), kp = 0 and kv = 10 with the goals held (xdd* = -kv
    Jq_d, so that the joints' damping toward -kv qd counts), no acceleration bound. The lever
    (50 mm/rad) changes the accelerations by far more than the tolerance."""
    model, data, q, qd = setup
    levels_m = [L1, L2, L3] if hierarchy == "three" else FULL41
    kv, lever = 10.0, 0.05
    qdd, _ = _evaluate(model, data, [levels_m], q, qd, posture=False, gains=(0.0, kv), lever=lever, amax=1e9)
    qdd0, _ = _evaluate(model, data, [levels_m], q, qd, posture=False, gains=(0.0, kv), lever=0.0, amax=1e9)
    A = Dynamics(model, trials=1, dtype="float64", device="cpu").crba(q)[0]
    levels = []
    for L in levels_m:
        J, jdqd = _task_terms(model, q, qd, L)
        levels.append((J, -kv * (J @ qd[0]) - jdqd))
    ref, _ = prioritized_qdd(A, levels, rcond=1e-9, lever=lever, kv=kv, qd=qd[0])
    scale = np.abs(ref).max()
    assert np.abs(qdd[0] - ref).max() < 1e-8 * scale
    assert np.abs(qdd0[0] - ref).max() > 1e-3 * scale


def test_lower_levels_leave_higher_task_accelerations_unchanged(setup):
    """Adding a lower level (or the posture) changes no higher level's task acceleration (1e-8)."""
    model, data, q, qd = setup
    hier = [[L1], [L1, L2], [L1, L2, L3]]
    qdd, tau = _evaluate(model, data, hier, q, qd, posture=False)
    qdd_p, _ = _evaluate(model, data, hier, q, qd, posture=True, post=(50.0, 10.0))
    J1, b1 = _task_terms(model, q, qd, L1)
    J2, b2 = _task_terms(model, q, qd, L2)
    acc1 = [J1 @ a + b1 for a in np.concatenate([qdd, qdd_p])]
    acc2 = [J2 @ a + b2 for a in np.concatenate([qdd[1:], qdd_p[1:]])]
    scale = max(np.abs(qdd).max(), 1.0)
    for a in acc1[1:]:
        assert np.abs(a - acc1[0]).max() < 1e-8 * scale
    for a in acc2[1:]:
        assert np.abs(a - acc2[0]).max() < 1e-8 * scale
    # feasible levels are tracked exactly: xdd = xdd* = 0 here
    assert np.abs(acc1[0]).max() < 1e-8 * scale and np.abs(acc2[0]).max() < 1e-8 * scale
    # the lower levels' torque lies in the null space seen by level 1: J1 A^-1 (tau_12 - tau_1) = 0
    dyn = Dynamics(model, trials=1, dtype="float64", device="cpu")
    A = dyn.crba(q)[0]
    dtau = tau[2] - tau[0]
    assert np.abs(J1 @ np.linalg.solve(A, dtau)).max() < 1e-8 * np.abs(dtau).max()
    assert np.abs(dtau).max() > 1e-3  # the lower levels did command something


@pytest.mark.parametrize("metric", ["joint", "mass"])
def test_posture_does_not_disturb_marker_tasks(setup, metric):
    model, data, q, qd = setup
    soft, _ = _evaluate(model, data, [[L1, L2]], q, qd, post=(1.0, 1.0), posture_metric=metric)
    stiff, _ = _evaluate(model, data, [[L1, L2]], q, qd, post=(400.0, 40.0), posture_metric=metric)
    assert np.abs(soft - stiff).max() > 1.0  # the posture did act
    for L in (L1, L2):
        J, _ = _task_terms(model, q, qd, L)
        assert np.abs(J @ (soft[0] - stiff[0])).max() < 1e-8 * np.abs(stiff).max()


def test_rank_loss_from_coincident_markers_stays_finite(setup):
    """A second marker at the same place as LWRA (coincident rows) and one singular level."""
    model, data, q, qd = setup
    ms = load_markerset("cmu41")
    ms.labels.append("LWRA_TWIN")
    ms.segments.append(ms.segments[ms.labels.index("LWRA")])
    ms.offsets = np.vstack([ms.offsets, ms.offsets[ms.labels.index("LWRA")]])
    twin_model = model.with_markers(ms)
    xyz = np.concatenate([data.xyz, data.xyz[:, [data.labels.index("LWRA")]]], axis=1)
    twin_data = MarkerData(data.labels + ["LWRA_TWIN"], data.rate, xyz)
    qdd, _ = _evaluate(twin_model, twin_data, [[["RSHO", "LWRA", "LWRA_TWIN"], L2]], q, qd)
    ref, _ = _evaluate(model, data, [[L1, L2]], q, qd)
    assert np.all(np.isfinite(qdd))
    assert np.abs(qdd - ref).max() < 1e-6 * np.abs(ref).max()


def test_trials_of_one_batch_may_differ_in_grouping_and_order(setup):
    model, data, q, qd = setup
    hier = [[L1, L2], [L2, L1], [L1 + L2], [["LWRA"], ["RSHO"], L2]]
    # without the range task: its rows, on top of every hierarchy, would not be jointly feasible
    # with the markers at this random state's accelerations
    batch, _ = _evaluate(model, data, hier, q, qd, gains=(100.0, 20.0), joint_limits=False)
    for i, h in enumerate(hier):
        single, _ = _evaluate(model, data, [h], q, qd, gains=(100.0, 20.0), joint_limits=False)
        assert np.abs(batch[i] - single[0]).max() < 1e-10 * np.abs(single).max()
    # all these levels are jointly feasible: then priority order and grouping do not change qdd
    for i in (1, 2, 3):
        assert np.abs(batch[i] - batch[0]).max() < 1e-8 * np.abs(batch[0]).max()


def test_joint_limit_task_pushes_back(setup):
    """The ranges as inequalities jl_kp (lo' - q_i) - jl_kv qd_i <= qdd_i <= jl_kp (hi' - q_i) -
    jl_kv qd_i (lo', hi': the limits less the margin): each joint whose acceleration without the
    range task (an independent solve, the task off) breaks one gets exactly that bound from the top
    level, whatever the marker levels below ask, and the result keeps every joint's inequality."""
    model, data, q, qd = setup
    i = model.dof_names.index("elbow_flexion_l")
    q2 = q.copy()
    q2[0, model.dof_qadr[i]] = model.q_upper[i] + 0.1  # beyond the limit
    k = model.dof_names.index("knee_flexion_r")
    q2[0, model.dof_qadr[k]] = model.q_lower[k] + 0.05  # inside, but heading for the bound at 3 rad/s
    qd = qd.copy()
    qd[0, k] = -3.0
    on, _ = _evaluate(model, data, [[L2]], q2, qd, joint_limits=True, jl_kp=100.0, jl_kv=10.0, jl_margin=0.02)
    off, _ = _evaluate(model, data, [[L2]], q2, qd, joint_limits=False)
    lo, hi = model.q_lower + 0.02, model.q_upper - 0.02
    qv = q2[0, model.dof_qadr]  # each hinge's angle (ball DoFs have no interval: infinite limits)
    v = qd[0]
    brake_lo, brake_hi = 100.0 * (lo - qv) - 10.0 * v, 100.0 * (hi - qv) - 10.0 * v
    hinge = model.dof_type != 2
    broken = hinge & ((off[0] < brake_lo) | (off[0] > brake_hi))
    assert broken[i]
    assert broken[k] and lo[k] < qv[k] < hi[k]  # inside its range, broken by its speed
    held = np.where(off[0] < brake_lo, brake_lo, brake_hi)
    scale = np.abs(held[broken]).max()
    assert np.abs(on[0, broken] - held[broken]).max() < 1e-8 * scale
    tol = 1e-8 * scale
    assert np.all(on[0, hinge] >= brake_lo[hinge] - tol) and np.all(on[0, hinge] <= brake_hi[hinge] + tol)
    assert on[0, i] < -5.0  # back inside


@pytest.mark.parametrize("device,dtype", step_devices())
def test_single_task_tracks_smooth_trajectory(device, dtype):
    """One feasible level (LWRA) on smooth data: < 0.1 mm after 0.5 s, on every device."""
    model = build_human()
    data = tai_chi(duration=6.0)
    res = Reconstruction(model, data, [Trial(TaskSpec(levels=[["LWRA"]]))], device=device, dtype=dtype).run(progress=False)
    e = res.marker_error[0, res.time >= 0.5, model.marker_names.index("LWRA")]
    assert res.status == ["ok"]
    assert e.max() < 1e-4


@pytest.mark.parametrize("name,deg", [("hip_abduction_r", 60.0), ("hip_flexion_r", -45.0), ("hip_rotation_r", 55.0),
                                      ("shoulder_flexion_l", -70.0), ("lumbar_rotation", -50.0)])
def test_range_task_holds_ball_coordinates(setup, name, deg):
    """A ball's coordinate beyond its range (hip abduction 60 deg, range to 50) gets exactly
    c_dd* = jl_kp (bound - c) - jl_kv c_d from the top level, with the coordinate's row dc/dω
    checked here by finite differences of Model.coordinates along each of the ball's DoFs;
    coordinates inside their range less the margin whose accelerations keep within the brakes
    (test_joint_limit_task_pushes_back) get no row (their acceleration is the marker levels'
    alone: the same as with the range task off)."""
    model, data, q, qd = setup
    rng = np.random.default_rng(11)
    c = rng.uniform(-0.2, 0.2, len(model.coord_names))
    k = model.coord_names.index(name)
    c[k] = np.deg2rad(deg)
    q2 = model.q_from_coordinates(c)[None]
    on, _ = _evaluate(model, data, [[L2]], q2, qd, joint_limits=True, jl_kp=100.0, jl_kv=10.0, jl_margin=0.02)
    b = next(b for b in range(len(model.ball_names)) if k in model.ball_coords[b])
    d = model.ball_dof[b]
    h = 1e-6
    row = np.zeros(model.n)
    for j in range(3):
        e = np.zeros(model.n)
        e[d + j] = h
        row[d + j] = (model.coordinates(model.integrate(q2[0], e))[k] - model.coordinates(model.integrate(q2[0], -e))[k]) / (2 * h)
    beyond_upper = c[k] > model.coord_upper[k]
    target = model.coord_upper[k] - 0.02 if beyond_upper else model.coord_lower[k] + 0.02
    expect = 100.0 * (target - c[k]) - 10.0 * row @ qd[0]
    assert abs(row @ on[0] - expect) < 1e-5 * abs(expect)
    assert (row @ on[0] < -5.0) if beyond_upper else (row @ on[0] > 5.0)  # pushed back inside
    # inside the ranges less the margin, slowly: within the brakes
    inside = model.q_from_coordinates(np.clip(c, model.coord_lower + 0.1, model.coord_upper - 0.1))[None]
    a, _ = _evaluate(model, data, [[L2]], inside, 0.1 * qd, joint_limits=True, jl_kp=100.0, jl_kv=10.0, jl_margin=0.02)
    b0, _ = _evaluate(model, data, [[L2]], inside, 0.1 * qd, joint_limits=False)
    np.testing.assert_allclose(a, b0, rtol=1e-10, atol=1e-10)
