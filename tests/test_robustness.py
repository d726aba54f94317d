"""Direct marker control on data that is noisy, fast or broken: damping in the right units, the
divergence test, re-seating, and reporting (short versions of benchmarks/robustness.py)."""

import json

import numpy as np
import pytest

from conftest import random_q, step_devices
from mdcwarp.control import ControllerSettings, TaskSpec
from mdcwarp.data.trajectory import residual_cutoff
from mdcwarp.experiment.summary import strict_json, summarize
from mdcwarp.fit import tai_chi
from mdcwarp.model import build_human
from mdcwarp.sim import Reconstruction, SimSettings, Trial
from mdcwarp.types import STATUS_DIVERGED, STATUS_OK


@pytest.fixture(scope="module")
def reference_cutoffs():
    """Residual analysis of the noise-free tai chi and of 0.5 mm noise (the same for every case)."""
    return residual_cutoff(tai_chi(duration=10.0, noise_mm=0.0)), residual_cutoff(tai_chi(duration=10.0, noise_mm=0.5, seed=3))


@pytest.mark.parametrize("noise_mm", [2.0, 5.0, 10.0])
def test_noise_estimate_matches_the_noise_put_in(noise_mm, reference_cutoffs):
    """Residual analysis recovers the standard deviation of the noise added to the synthetic
    markers (known truth) within 10 %, and picks a lower cut-off for more noise."""
    fc, noise = residual_cutoff(tai_chi(duration=10.0, noise_mm=noise_mm, seed=3))
    assert abs(1e3 * noise - noise_mm) < 0.1 * noise_mm, (noise, noise_mm)
    (fc0, noise0), (fc_low, _) = reference_cutoffs
    assert fc0 is None and 1e3 * noise0 < 0.1  # noise-free: interpolated, not filtered
    assert fc < fc_low


@pytest.mark.parametrize("damping", [dict(sr_damp=0.3, sr_threshold=1.0), dict(sr_damp=0.0, lever=0.05)])
def test_damped_task_accelerations_do_not_depend_on_body_mass(damping):
    """The same kinematic state of a model at half and at double the body mass (every segment's
    mass and inertia scaled alike): the commanded joint accelerations agree to rounding with the
    damping on at every level (sr_threshold = 1 damps any level; or the lever's, in m/rad); a
    damping added in the units of Lambda^-1 squared would change them by the mass ratio."""
    data = tai_chi(duration=1.0)
    base = build_human()
    q = random_q(base, 1, np.random.default_rng(2), 0.4)
    qd = np.random.default_rng(7).uniform(-1, 1, (1, base.n))
    out = []
    for mass in (37.0, 148.0):
        model = build_human(stature=1.75, mass=mass)
        rec = Reconstruction(model, data, [Trial(TaskSpec(kp=400.0, kv=40.0))], device="cpu", dtype="float64",
                             controller=ControllerSettings(**damping), sim=SimSettings(init="nominal"))
        out.append(rec.evaluate_controller(q, qd, 0.3)[0])
    scale = np.abs(out[0]).max()
    assert np.abs(out[0] - out[1]).max() < 1e-9 * scale
    und = Reconstruction(build_human(stature=1.75, mass=37.0), data, [Trial(TaskSpec(kp=400.0, kv=40.0))], device="cpu",
                         dtype="float64", controller=ControllerSettings(sr_damp=0.0, lever=0.0), sim=SimSettings(init="nominal"))
    assert np.abs(und.evaluate_controller(q, qd, 0.3)[0] - out[0]).max() > 1e-4 * scale  # the damping is on


@pytest.mark.parametrize("device,dtype", step_devices())
def test_chattering_joint_trips_the_divergence_test(device, dtype):
    """A wrist chattering at 58 rad/s on tai chi (whose markers move below 0.5 m/s) trips the test
    on the next step and names the DoF; the same state at a plausible speed does not."""
    model = build_human()
    rec = Reconstruction(model, tai_chi(duration=2.0), [Trial(), Trial()], device=device, dtype=dtype)
    i = model.dof_names.index("wrist_flexion_l")
    assert rec.qd_bound[0, i] < 58.0
    qd = np.zeros((2, model.n))
    qd[0, i] = 58.0
    qd[1, i] = 3.0
    rec.state.qd.assign(qd.astype(rec.dtype))
    rec.step(1)
    assert rec.state.status.numpy().tolist() == [STATUS_DIVERGED, STATUS_OK]
    assert rec.state.trip.numpy()[0] == i


@pytest.mark.parametrize("device,dtype", step_devices())
def test_runaway_trial_is_reseated_without_touching_the_others(device, dtype):
    """A trial with absurd gains (kp = 1e7, no damping) among normal ones diverges, is re-seated on
    the markers (or frozen) and flagged; the other trials are bit-identical to a batch without
    it; the summary counts the frames it excluded and is strict JSON."""
    model = build_human()
    data = tai_chi(duration=3.0, noise_mm=2.0)
    normal = [Trial(TaskSpec(kp=400.0, kv=40.0)), Trial(TaskSpec(kp=900.0, kv=60.0))]
    wild = Trial(TaskSpec(kp=1e7, kv=0.0), params={"kp": 1e7})
    with_it = Reconstruction(model, data, [normal[0], wild, normal[1]], device=device, dtype=dtype,
                             sim=SimSettings(max_reseats=3)).run(progress=False)
    without = Reconstruction(model, data, normal, device=device, dtype=dtype).run(progress=False)
    for a, b in ((0, 0), (2, 1)):
        np.testing.assert_array_equal(with_it.q[a], without.q[b])
        assert with_it.status[a] == "ok" and with_it.reseats[a] == 0
    assert with_it.status[1] in ("recovered", "diverged") and 1 <= with_it.reseats[1] <= 3
    assert (with_it.frame_flag[1] != 0).any() and (with_it.frame_flag[[0, 2]] == 0).all()
    summary = summarize(with_it)
    row = summary["trials"][1]
    assert row["frames_flagged"] == int((with_it.frame_flag[1] != 0).sum()) and row["reseats"] == with_it.reseats[1]
    json.dumps(strict_json(summary), allow_nan=False)
    from mdcwarp.plot.figures import plot_errors

    shaded = [len(plot_errors(with_it, t).axes[0].patches) for t in (0, 1)]  # the flagged frames are shaded
    assert shaded[0] == 0 and shaded[1] > 0


def test_strict_json_turns_nan_into_null():
    out = json.loads(json.dumps(strict_json({"a": float("nan"), "b": [np.float32(1.5), np.inf], "c": np.arange(2)}),
                                allow_nan=False))
    assert out == {"a": None, "b": [1.5, None], "c": [0, 1]}


@pytest.mark.parametrize("markers", ["paper", "full41"])
def test_noisy_tai_chi_runs_with_the_defaults(markers):
    """5 mm noise, no cut-off given, default gains: no trial diverges or is re-seated (the goals
    are low-passed at the cut-off from the data's own noise), and no joint turns faster than 3x
    the truth's fastest (the lever from the noise holds the directions the markers barely see;
    without it the paper's four markers spin the forearm up to about ten times the truth's)."""
    from test_real_data import _run

    speeds = {}
    for lever in ([], ["solver.lever=0"]) if markers == "paper" else ([],):
        data, res = _run(["device=cpu", "plots=false", f"markers={markers}", "data.noise_mm=5", "data.duration=4"] + lever)
        assert res.status == ["ok"] and res.reseats.tolist() == [0]
        assert np.isfinite(res.q).all()
        speeds[bool(lever)] = _speed_ratio(res)
    assert speeds[False] < 3.0, speeds
    if markers == "paper":
        assert speeds[True] > 3.0, speeds


def _speed_ratio(res) -> float:
    """Largest joint speed over the truth's (rotational coordinates, after 0.5 s)."""
    from mdcwarp.model.skeleton import SLIDE

    model = build_human()
    rot = np.asarray(model.dof_type) != SLIDE
    sel = res.time >= 0.5
    v = model.difference(res.q_true[0, 1:], res.q_true[0, :-1]) / float(res.time[1] - res.time[0])
    return float(np.abs(res.qd[0, sel][:, rot]).max() / np.abs(v[:, rot]).max())


def test_readme_library_example_with_noise():
    """The README's library example as it stood with 2 mm noise and no cut-off (all three trials
    used to diverge within 0.2 s)."""
    model = build_human(stature=1.80, mass=80.0)
    data = tai_chi(duration=6.0, noise_mm=2.0)
    trials = [Trial(TaskSpec(kp=kp, kv=2 * kp ** 0.5), params={"kp": kp}) for kp in (100.0, 400.0, 900.0)]
    res = Reconstruction(model, data, trials, device="cpu").run(progress=False)
    assert res.status == ["ok"] * 3 and res.reseats.tolist() == [0, 0, 0]
    assert np.isfinite(res.rms_error(0.5)).all()


def test_noisy_gain_sweep_runs_with_the_defaults():
    """The gain grid of conf/sweep/gains.yaml (kp 25-3200 x kv 5-160, 64 trials in one batch) on
    tai chi with 5 mm noise, no cut-off given: every trial runs without a re-seat."""
    from test_real_data import _run

    data, res = _run(["device=cpu", "plots=false", "+sweep=gains", "data.noise_mm=5", "data.duration=2"])
    assert len(res.status) == 64 and res.status == ["ok"] * 64 and not res.reseats.any()
