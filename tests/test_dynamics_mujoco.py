"""Batched Warp dynamics against MuJoCo (independent oracle) on the exported MJCF model."""

import numpy as np
import pytest

from conftest import devices
from mdcwarp.dynamics import Dynamics
from mdcwarp.model import build_human, to_mjcf

mujoco = pytest.importorskip("mujoco")

SCALINGS = [dict(stature=1.741, mass=73.0), dict(stature=1.60, mass=55.0, sex="female"),
            dict(stature=1.90, mass=95.0, segment_scale={"forearm": 1.08, "thigh_l": 0.95})]
TOL = {"float64": 1e-9, "float32": 1e-4}


def _mujoco_reference(model, q, qd):
    mm = mujoco.MjModel.from_xml_string(to_mjcf(model))
    d = mujoco.MjData(mm)
    out = {k: [] for k in ("body", "site", "jac", "M", "bias", "jacdot")}
    site_order = [mm.site(m).id for m in model.marker_names]
    body_order = [mm.body(s).id for s in model.segment_names]
    for qi, qdi in zip(q, qd):
        d.qpos[:] = qi
        d.qvel[:] = qdi
        mujoco.mj_forward(mm, d)
        out["body"].append(d.xpos[body_order].copy())
        out["site"].append(d.site_xpos[site_order].copy())
        J = np.zeros((3 * model.nmarkers, model.n))
        for k, s in enumerate(site_order):
            mujoco.mj_jacSite(mm, d, J[3 * k: 3 * k + 3], None, s)
        out["jac"].append(J)
        M = np.zeros((model.n, model.n))
        mujoco.mj_fullM(mm, d, M)
        out["M"].append(M)
        out["bias"].append(d.qfrc_bias.copy())
    return {k: np.array(v) for k, v in out.items() if v}


def special_poses(model, T, rng):
    """T position states: the singular poses of the old three-hinge joints first (T-pose with
    90 deg shoulder abduction, both arms overhead at 170 deg, 90 deg abduction with rotation, hips
    flexed 90 deg, the root pitched 90 deg, lying forward), then random anatomical coordinates."""
    nc = len(model.coord_names)
    c = rng.uniform(-0.8, 0.8, (T, nc))
    idx = {n: i for i, n in enumerate(model.coord_names)}
    poses = [
        {"shoulder_abduction_r": 90, "shoulder_abduction_l": 90, "shoulder_flexion_r": 0, "shoulder_flexion_l": 0},
        {"shoulder_flexion_r": 170, "shoulder_flexion_l": 170, "shoulder_abduction_r": 0, "shoulder_abduction_l": 0},
        {"shoulder_abduction_r": 90, "shoulder_rotation_r": 60, "shoulder_abduction_l": 90, "shoulder_rotation_l": -45},
        {"hip_abduction_r": 90, "hip_flexion_l": 90, "lumbar_bending": 90, "neck_bending": 90},
        {"pelvis_pitch": 90, "pelvis_yaw": 30},
        {"pelvis_pitch": -90, "shoulder_flexion_r": 180, "shoulder_abduction_l": 90},
    ]
    for k, pose in enumerate(poses[:T]):
        for name, deg in pose.items():
            if name in idx:
                c[k, idx[name]] = np.deg2rad(deg)
    return model.q_from_coordinates(c)


def _rel(a, b):
    return np.abs(a - b).max() / max(np.abs(b).max(), 1e-12)


@pytest.mark.parametrize("device", devices())
@pytest.mark.parametrize("dtype", ["float64", "float32"])
@pytest.mark.parametrize("root", ["floating", "fixed"])
def test_against_mujoco(root, dtype, device):
    rng = np.random.default_rng(7)
    models = [build_human(root=root, **s) for s in SCALINGS]
    T = 24  # >= 20 random states over three scalings
    model_id = np.arange(T) % len(models)
    q = special_poses(models[0], T, rng)
    qd = rng.uniform(-2.0, 2.0, (T, models[0].n))
    dyn = Dynamics(models, trials=T, model_id=model_id, dtype=dtype, device=device)
    body = dyn.segment_positions(q)
    x, xd, xdd, J = dyn.marker_jacobians(q, qd)
    A = dyn.crba(q)
    bias = dyn.bias_forces(q, qd)
    tol = TOL[dtype]
    for v, model in enumerate(models):
        sel = model_id == v
        ref = _mujoco_reference(model, q[sel], qd[sel])
        assert _rel(body[sel], ref["body"]) < tol
        assert _rel(x[sel], ref["site"]) < tol
        assert _rel(J[sel], ref["jac"]) < tol
        assert _rel(A[sel], ref["M"]) < tol
        assert _rel(bias[sel], ref["bias"]) < tol
        # marker velocities are J qd
        assert _rel(xd[sel].reshape(sel.sum(), -1), np.einsum("tij,tj->ti", ref["jac"], qd[sel])) < tol


def test_jdot_qdot_by_finite_differences():
    """Jdot qd (marker bias acceleration) against central differences of J along qd (float64)."""
    model = build_human()
    rng = np.random.default_rng(3)
    q = special_poses(model, 2, rng)[1]
    qd = rng.uniform(-1.5, 1.5, model.n)
    h = 1e-6
    dyn = Dynamics(model, trials=3, dtype="float64", device="cpu")
    qs = np.stack([q, model.integrate(q, qd, h), model.integrate(q, qd, -h)])  # along qd on the manifold
    _, _, xdd, J = dyn.marker_jacobians(qs, np.stack([qd] * 3))
    jdot_qd = (J[1] - J[2]) @ qd / (2 * h)
    assert np.abs(jdot_qd - xdd[0].ravel()).max() < 1e-7 * max(1.0, np.abs(xdd[0]).max())


def test_nan_state_is_rejected():
    model = build_human()
    dyn = Dynamics(model, trials=2, dtype="float32", device="cpu")
    q = np.tile(model.neutral_q(), (2, 1))
    q[1, 7] = np.nan
    with pytest.raises(ValueError, match=r"q contains NaN.*\(1, 7\)"):
        dyn.crba(q)


def test_unknown_marker_in_jacobian_request():
    dyn = Dynamics(build_human(), trials=1, dtype="float32", device="cpu")
    with pytest.raises(ValueError, match="XWRA"):
        dyn.marker_jacobians(build_human().neutral_q()[None], markers=["LWRA", "XWRA"])
