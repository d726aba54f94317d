"""Identities of the dynamics: SPD mass matrix, inverse = forward, energy drift of the integrator."""

import numpy as np
import pytest
import warp as wp

from conftest import random_q
from mdcwarp.dynamics import TRIAL_PAD, Dynamics, alloc
from mdcwarp.model import build_human


@pytest.fixture(scope="module")
def dyn64():
    models = [build_human(), build_human(1.6, 55.0)]
    return Dynamics(models, trials=8, dtype="float64", device="cpu")


def test_mass_matrix_spd_and_equals_rnea_with_unit_accelerations(dyn64, rng):
    q = random_q(dyn64.models[0], dyn64.T, rng)
    A = dyn64.crba(q)
    assert np.abs(A - np.transpose(A, (0, 2, 1))).max() < 1e-12
    assert np.all(np.linalg.eigvalsh(A) > 0)
    # column j of A = RNEA(q, 0, e_j) without gravity
    for j in (0, 5, 12, 30, dyn64.n - 1):
        e = np.zeros((dyn64.T, dyn64.n))
        e[:, j] = 1.0
        col = dyn64.rnea(q, np.zeros_like(e), e, gravity=False)
        assert np.abs(col - A[:, :, j]).max() < 1e-10


def test_inverse_dynamics_is_A_qdd_plus_bias_and_forward_inverts_it(dyn64, rng):
    q = random_q(dyn64.models[0], dyn64.T, rng)
    qd = rng.uniform(-2, 2, (dyn64.T, dyn64.n))
    qdd = rng.uniform(-5, 5, (dyn64.T, dyn64.n))
    tau = dyn64.rnea(q, qd, qdd)
    A = dyn64.crba(q)
    b = dyn64.bias_forces(q, qd)
    assert np.abs(tau - (np.einsum("tij,tj->ti", A, qdd) + b)).max() < 1e-9 * np.abs(tau).max()
    qdd2 = dyn64.forward_dynamics(q, qd, tau)
    assert np.abs(qdd2 - qdd).max() < 1e-8 * np.abs(qdd).max()


def test_fused_terms_equal_crba_and_rnea(dyn64, rng):
    """The step's two-sweep pass (FK + bias + composite inertias + A) against the separate algorithms."""
    q = random_q(dyn64.models[0], dyn64.T, rng)
    qd = rng.uniform(-2, 2, (dyn64.T, dyn64.n))
    A, b = dyn64.terms(q, qd)
    A0 = dyn64.crba(q)
    b0 = dyn64.bias_forces(q, qd)
    assert np.abs(A - A0).max() < 1e-12 * np.abs(A0).max()
    assert np.abs(b - b0).max() < 1e-12 * np.abs(b0).max()


# every coordinate at once gets a random speed up to 0.5 rad/s (m/s for root slides): above the
# joint speeds of the tai chi data, in the range where the first-order error term dominates
VSCALE = 0.5


def _energy_drift(dt):
    model = build_human()
    dyn = Dynamics(model, trials=4, dtype="float64", device="cpu")
    rng = np.random.default_rng(0)
    q = random_q(model, 4, rng, 0.5)
    qd = rng.uniform(-VSCALE, VSCALE, (4, model.n))
    tau = np.zeros_like(qd)

    def energy(q, qd):
        A = dyn.crba(q)
        return 0.5 * np.einsum("ti,tij,tj->t", qd, A, qd)

    e0 = energy(q, qd)
    steps = int(round(0.05 / dt))
    drift = np.zeros(4)
    for _ in range(int(round(2.0 / 0.05))):
        q, qd = dyn.integrate(q, qd, tau, dt, steps, gravity=False)
        drift = np.maximum(drift, np.abs(energy(q, qd) - e0) / e0)
    return drift.max()


def test_energy_drift_first_order_and_small():
    d1 = _energy_drift(1e-3)
    d2 = _energy_drift(5e-4)
    assert d1 < 0.01, f"energy drift {d1:.2%} over 2 s at 1 ms"
    assert 1.5 < d1 / d2 < 3.0, f"halving the step divided the drift by {d1 / d2:.2f}, not about 2"


@pytest.mark.parametrize("pad", [0, 32, TRIAL_PAD])
def test_trial_minor_layout_indexes_like_trial_major(pad):
    """The GPU layout (trial index fastest, rows padded by ``pad`` trials; TRIAL_PAD is the
    default) built on the CPU: a kernel writing a[t, i, j] and the host copy see the same array
    as the trial-major one."""
    out = {}
    for layout in ("trial_major", "trial_minor"):
        a = alloc((37, 3, 5), wp.float32, "cpu", layout=layout, pad=pad)
        wp.launch(_fill_index, dim=37, inputs=[a], device="cpu")
        out[layout] = a.numpy()
    assert out["trial_minor"].shape == (37, 3, 5)
    np.testing.assert_array_equal(out["trial_minor"], out["trial_major"])
    assert out["trial_major"][36, 2, 4] == 36 * 100 + 2 * 10 + 4


@wp.kernel
def _fill_index(a: wp.array3d(dtype=wp.float32)):
    t = wp.tid()
    for i in range(a.shape[1]):
        for j in range(a.shape[2]):
            a[t, i, j] = float(t * 100 + i * 10 + j)


def test_mass_matrix_well_conditioned_along_range_of_motion():
    """Along the range-of-motion sequence (T-pose, arms overhead, lying prone: where the
    three-hinge shoulders and the yaw-pitch-roll root had cond(A) of 1e9 and a zero eigenvalue)
    the mass matrix stays below 1e6 on every frame (benchmarks/rom_conditioning.py: 1.3e5)."""
    from mdcwarp.fit import range_of_motion_q

    model = build_human()
    t = np.arange(0.0, 26.0, 0.2)
    A = Dynamics(model, trials=len(t), dtype="float64", device="cpu").crba(range_of_motion_q(model, t, 26.0))
    cond = np.linalg.cond(A)
    assert cond.max() < 1e6, cond.max()
