"""The GPU step (float32, split into kernels per control step, CUDA fast math by default) against
ground truth and against the same step compiled without fast math; divergence detection under
fast math. Skipped where no CUDA device is present (CI's CPU machine); run on a GPU with
``python -m pytest -q tests/test_gpu.py``."""

import numpy as np
import pytest
import yaml

from conftest import ROOT, devices
from mdcwarp.control import PAPER_LEVELS, ControllerSettings, TaskSpec
from mdcwarp.fit import tai_chi
from mdcwarp.model import build_human
from mdcwarp.sim import Reconstruction, SimSettings, Trial

pytestmark = [pytest.mark.gpu,
              pytest.mark.skipif("cuda:0" not in devices(), reason="needs a CUDA device (the step's GPU kernels)")]

FULL41 = yaml.safe_load((ROOT / "conf" / "markers" / "full41.yaml").read_text())["levels"]


def level_rms(res, t0=0.5):
    """(T, L) RMS marker error [m] of each level's markers after ``t0`` [s]."""
    rms = res.rms_error(t0)
    lev = res.controlled[0]
    return np.stack([np.sqrt(np.mean(rms[:, lev == k] ** 2, axis=1)) for k in range(1, lev.max() + 1)], axis=1)


@pytest.fixture(scope="module")
def gpu_runs():
    """Tai chi (3 s, no noise) on the GPU, paper subsets and 41 markers, 4 trials each, with and
    without fast math."""
    model = build_human()
    data = tai_chi(duration=3.0, device="cuda:0")
    out = {}
    for name, levels in (("paper", [list(x) for x in PAPER_LEVELS]), ("full41", FULL41)):
        for fast in (False, True):
            rec = Reconstruction(model, data, [Trial(TaskSpec(levels=levels))] * 4, device="cuda:0", dtype="float32",
                                 sim=SimSettings(settle=0.2, fast_math=fast))
            assert rec.fast_math == fast and rec.split
            out[name, fast] = rec.run(progress=False)
    return out


@pytest.mark.parametrize("name", ["paper", "full41"])
def test_gpu_tracks_the_ground_truth(gpu_runs, name):
    """Same bounds as the CPU float64 test (paper: level 1 <= 1 mm, level 2 <= 2 mm RMS after
    0.5 s), 41 markers every level <= 2 mm, with and without fast math, on every trial."""
    for fast in (False, True):
        res = gpu_runs[name, fast]
        assert res.status == ["ok"] * 4
        rms = level_rms(res)
        bound = np.array([1e-3, 2e-3]) if name == "paper" else np.full(rms.shape[1], 2e-3)
        assert np.all(rms <= bound), (fast, rms)


JOINT_BOUND = {"full41": 1e-3, "paper": 5e-2}
"""[rad | m] largest joint difference fast math may make. 41 markers determine every coordinate.
The paper's four leave each arm redundant (clavicle, shoulder twist, pronation, wrist), resolved
by the posture task, and that redundancy amplifies rounding of any kind: over the same 3 s,
float32 against float64 on the CPU moves pronation_l by up to 1.7e-2 rad and the left clavicle,
shoulder and elbow by 1.5e-3 on one machine (6e-5 on another)."""


@pytest.mark.parametrize("name", ["paper", "full41"])
def test_fast_math_changes_the_motion_by_rounding_only(gpu_runs, name):
    """Fast math (flush-to-zero, ~2 ulp division and square root) moves the motion by float32
    rounding, not by anything that would change a result: marker RMS per level within 0.01 mm,
    joints within ``JOINT_BOUND``."""
    a, b = gpu_runs[name, False], gpu_runs[name, True]
    assert np.abs(level_rms(a) - level_rms(b)).max() < 1e-5
    d = np.abs(a.q - b.q).max(axis=(0, 1))
    assert d.max() < JOINT_BOUND[name], (build_human().q_names[int(np.argmax(d))], d.max())
    assert d.max() > 0  # the two builds are different machine code


def test_divergence_flagged_under_fast_math():
    """A trial with absurd gains diverges (NaN / runaway speed detected with fast math on) and is
    re-seated or frozen, while the other trials of the batch go on untouched."""
    model = build_human()
    data = tai_chi(duration=2.0, device="cuda:0")
    trials = [Trial(TaskSpec()), Trial(TaskSpec(kp=4e8, kv=1e5)), Trial(TaskSpec(levels=[["LWRA"]]))]
    rec = Reconstruction(model, data, trials, device="cuda:0", dtype="float32", sim=SimSettings(settle=0.2),
                         controller=ControllerSettings(joint_limits="none"))  # forearm ranges would brake the runaway
    assert rec.fast_math
    res = rec.run(progress=False)
    assert res.status[0] == res.status[2] == "ok" and res.status[1] in ("recovered", "diverged")
    assert res.reseats[1] >= 1 and (res.frame_flag[1] != 0).any() and (res.frame_flag[[0, 2]] == 0).all()
    assert np.all(np.isfinite(res.q[0])) and np.all(np.isfinite(res.q[2]))


def test_block_size_changes_nothing():
    """Trials share no state, so the threads per block (sized to the batch by the launch plan)
    cannot change a result: 8 trials of different gains stepped in blocks of 32 and of 256."""
    model = build_human()
    data = tai_chi(duration=1.0, device="cuda:0")
    trials = [Trial(TaskSpec(kp=kp, kv=2 * kp ** 0.5)) for kp in (100, 200, 400, 800) * 2]
    q = {}
    for bd in (32, 256):
        rec = Reconstruction(model, data, trials, device="cuda:0", dtype="float32", sim=SimSettings(settle=0.1))
        assert rec.plan.block_dim == 32  # 8 trials: the smallest blocks
        rec.step(3 * rec.spf, block_dim=bd)
        q[bd] = rec.state.q.numpy()
    assert np.all(np.isfinite(q[32])) and np.array_equal(q[32], q[256])


@pytest.mark.parametrize("lever", [None, 0.02])
def test_lanes_change_nothing(lever):
    """The task levels of a small batch run with one trial per block of lanes, which share each
    level's rows (the launch plan's choice up to 4 trials per multiprocessor): the state, the
    recorded markers and the level figures are bit-identical to one thread per trial, for the
    paper's subsets, 41 markers in 7 levels and the range level (absurd gains bring its rows),
    with and without ControllerSettings.lever's damping."""
    import dataclasses

    model = build_human()
    data = tai_chi(duration=1.0, device="cuda:0")
    trials = [Trial(TaskSpec(kp=kp, kv=2 * kp ** 0.5)) for kp in (100, 400)] + \
        [Trial(TaskSpec(levels=FULL41, kp=kp, kv=2 * kp ** 0.5)) for kp in (100, 400)] + [Trial(TaskSpec(kp=4e8, kv=1e5))]
    out = {}
    for lanes in (1, 32):
        rec = Reconstruction(model, data, trials, device="cuda:0", dtype="float32", sim=SimSettings(settle=0.0),
                             controller=ControllerSettings(lever=lever))
        assert rec.plan.lanes == 32  # 5 trials: a small batch
        rec.plan = dataclasses.replace(rec.plan, lanes=lanes)
        rec.step(4 * rec.spf)
        out[lanes] = [a.numpy().copy() for a in (rec.state.q, rec.rec.x, rec.rec.cond, rec.rec.level_err, rec.rec.bound)]
    assert np.all(np.isfinite(out[1][0]))
    for a, b in zip(out[1], out[32]):
        np.testing.assert_array_equal(a, b)
