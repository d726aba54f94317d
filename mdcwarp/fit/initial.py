"""One-off least-squares start posture: the model onto the first frame before the settle phase.

Damped Gauss-Newton (Levenberg-Marquardt style) over the markers present in the first frame,
batched over trials (marker Jacobians from the Warp kernels, the small normal-equation solves in
numpy). Used once per run to start the simulation; the reconstruction itself is direct marker
control, not inverse kinematics.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..dynamics.batch import Dynamics
from ..model.joints import quat_axis_angle
from ..model.skeleton import BALL, FIT_RANGE

__all__ = ["least_squares_posture", "levelled_feet", "rigid_yaw_start", "start_postures", "CONTROLLED_WEIGHT"]

CONTROLLED_WEIGHT = 100.0
"""Weight of a controlled marker against an uncontrolled one in the default ('lsq') start fit."""


def least_squares_posture(dyn: Dynamics, targets: np.ndarray, weights: np.ndarray, q0: np.ndarray,
                          iters: int = 60, damping: float = 1e-3, prior: float = 1e-3, tol: float = 1e-9,
                          limits: bool = True):
    """Postures minimising sum_m w_m |x_m(q) - target_m|^2 + prior |q ⊖ q0|^2 for every trial,
    inside the hinge limits unless ``limits`` is False (q ⊖ q0: ``Model.difference``; ball joints
    are unbounded here).

    Steps are taken in the velocity coordinates (n) and applied on the manifold
    (``Model.integrate``). With limits, each trial is solved by scipy's bounded trust-region
    least squares ('trf') about the current posture, re-centred a few times; without, by a
    batched Levenberg-Marquardt. Unbounded fits can land on a mirrored arm (upper arm turned
    170 degrees, elbow bent backwards) that places the markers about as well; the simulation
    would then start there.

    Args:
        dyn: a float64 :class:`Dynamics` with T trials over the model's M markers.
        targets: (T, M, 3) [m] (ignored where weights are 0); weights: (T, M) >= 0.
        q0: (T, nq) start and prior posture; damping: Levenberg-Marquardt damping (relative);
        prior: weight of the pull toward q0 (keeps undetermined joints where they are).

    Returns:
        q: (T, nq) and rms: (T,) [m] weighted RMS marker residual.
    """
    T, M = weights.shape
    w3 = np.repeat(weights, 3, axis=1)  # (T, 3M)
    tgt = np.nan_to_num(targets.reshape(T, 3 * M))
    q = np.array(q0, dtype=np.float64)
    if limits:
        q = _bounded(dyn, tgt, w3, q, iters, prior)
    else:
        q = _levenberg_marquardt(dyn, tgt, w3, q, iters, damping, prior, tol)
    r = dyn.marker_positions(q).reshape(T, 3 * M) - tgt
    rms = np.sqrt((w3 * r * r).sum(1) / np.maximum(w3.sum(1), 1e-12))
    return q, rms


def _bounded(dyn, tgt, w3, q0, iters, prior, recentre: int = 3):
    from scipy.optimize import least_squares  # noqa: PLC0415 (start-up only)

    model = dyn.models[0]
    lin = model.dof_type != BALL
    lo_q = np.full(model.nq, -np.inf)
    hi_q = np.full(model.nq, np.inf)
    lo_q[model.dof_qadr[lin]] = model.q_lower[lin]
    hi_q[model.dof_qadr[lin]] = model.q_upper[lin]
    for name, (lo_deg, hi_deg) in FIT_RANGE.items():  # narrower where the full range has a second branch
        if name in model.dof_names:
            a = model.dof_qadr[model.dof_names.index(name)]
            lo_q[a], hi_q[a] = max(lo_q[a], np.deg2rad(lo_deg)), min(hi_q[a], np.deg2rad(hi_deg))
    span = np.where(np.isfinite(hi_q - lo_q), hi_q - lo_q, 1.0)
    q = np.array(q0, float)
    q = np.where(np.isfinite(lo_q), np.maximum(q, lo_q + 1e-6 * span), q)
    q = np.where(np.isfinite(hi_q), np.minimum(q, hi_q - 1e-6 * span), q)
    sp = np.sqrt(prior)
    mid = dyn.model_id.numpy()
    single = {}  # one-trial Dynamics per model variant: each residual evaluates one posture only
    for t in range(q.shape[0]):
        sw = np.sqrt(w3[t])
        rows = sw > 0
        if not rows.any():
            continue
        if mid[t] not in single:
            single[mid[t]] = Dynamics(dyn.models, trials=1, model_id=[mid[t]], dtype="float64", device=dyn.device)
        one = single[mid[t]]
        for _ in range(recentre):  # the tangent step is exact to first order about its centre
            qc = q[t].copy()
            lo = np.where(lin, lo_q[model.dof_qadr] - qc[model.dof_qadr], -np.inf)
            hi = np.where(lin, hi_q[model.dof_qadr] - qc[model.dof_qadr], np.inf)

            def fun(x, t=t, one=one, sw=sw, rows=rows, qc=qc):
                qx = model.integrate(qc, x)
                r = one.marker_positions(qx[None])[0].reshape(-1) - tgt[t]
                return np.concatenate([(sw * r)[rows], sp * model.difference(qx, q0[t])])

            def jac(x, one=one, sw=sw, rows=rows, qc=qc):
                J = one.marker_jacobians(model.integrate(qc, x)[None])[3][0]
                return np.vstack([(sw[:, None] * J)[rows], sp * np.eye(x.size)])

            x = least_squares(fun, np.zeros(model.n), jac=jac, bounds=(np.minimum(lo, 0), np.maximum(hi, 0)),
                              method="trf", max_nfev=4 * iters).x
            q[t] = model.integrate(qc, x)
            if np.abs(x).max() < 1e-9:
                break
    return q


def _levenberg_marquardt(dyn, tgt, w3, q, iters, damping, prior, tol):
    model = dyn.models[0]
    T = q.shape[0]
    q0 = q.copy()
    lam = np.full(T, damping)
    eye = np.eye(model.n)

    def cost(qq):
        x = dyn.marker_positions(qq).reshape(tgt.shape)
        r = np.where(w3 > 0, x - tgt, 0.0)
        d = model.difference(qq, q0)
        return r, (w3 * r * r).sum(1) + prior * (d ** 2).sum(1)

    r, c = cost(q)
    for _ in range(iters):
        _, _, _, J = dyn.marker_jacobians(q)
        Jw = J * w3[:, :, None]
        H = np.einsum("tri,trj->tij", Jw, J) + prior * eye
        g = np.einsum("tri,tr->ti", Jw, r) + prior * model.difference(q, q0)
        Hd = H + lam[:, None, None] * (np.einsum("tii->ti", H)[:, :, None] * eye + 1e-9 * eye)
        step = np.linalg.solve(Hd, -g[..., None])[..., 0]
        qn = model.integrate(q, step)
        rn, cn = cost(qn)
        better = cn < c
        q[better], r[better], lam[better] = qn[better], rn[better], lam[better] * 0.3
        c = np.where(better, cn, c)
        lam[~better] *= 10.0
        if np.all(np.abs(step).max(1) < tol):
            break
    return q


def rigid_yaw_start(dyn: Dynamics, targets: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """(T, nq) zero pose with the floating root turned (yaw) and moved so that the model's markers
    best match ``targets`` (weighted 2-D Procrustes about the vertical, mean height). With a fixed
    root it returns the zero pose. The least-squares posture then starts from this guess."""
    model = dyn.models[0]
    T = weights.shape[0]
    q = np.tile(model.neutral_q(), (T, 1))
    if model.root != "floating":
        return q
    q[:, :3] = 0.0
    x0 = dyn.marker_positions(q)  # (T, M, 3): the zero pose with the pelvis origin at the world origin
    for t in range(T):
        w = weights[t]
        if w.sum() <= 0:
            q[t, 2] = dyn.models[int(dyn.model_id.numpy()[t])].root_height
            continue
        a = x0[t]
        b = np.nan_to_num(targets[t])
        wa = (w[:, None] * a).sum(0) / w.sum()
        wb = (w[:, None] * b).sum(0) / w.sum()
        A, B = a - wa, b - wb
        H = (w[:, None, None] * A[:, :2, None] * B[:, None, :2]).sum(0)
        yaw = np.arctan2(H[0, 1] - H[1, 0], H[0, 0] + H[1, 1]) if w.sum() >= 2 else 0.0
        c, s = np.cos(yaw), np.sin(yaw)
        Rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        q[t, :3] = wb - Rz @ wa
        q[t, 3:7] = quat_axis_angle((0.0, 0.0, 1.0), yaw)
    return q


def levelled_feet(model, q: np.ndarray, dyn: Dynamics | None = None) -> tuple[np.ndarray, dict]:
    """Postures q (F, nq) with each foot turned about its ankle's dorsiflexion axis until the
    foot's long axis (x) is horizontal, and the turn per side (F,) [rad]. ``dyn``: a float64
    Dynamics of ``model`` over F trials, where the caller has one.

    A static trial stands with the feet flat on the floor; the foot's markers sit at heights
    above the sole that no marker set knows, so the fit alone leaves the foot's pitch, and with
    it the zero of the ankle angle, wherever the priors put it. Levelling it (Plug-in Gait's
    'foot flat') makes ankle dorsiflexion 0 mean the foot flat under a vertical shank, as in
    OpenSim's gait models. The foot is a leaf, so nothing else moves; turning a hinge adds to
    its coordinate, in closed form: the foot axis v turned by d about the world axis a has height
    (v_z - C) cos d + (a x v)_z sin d + C with C = a_z (a . v)."""
    q = np.array(q, dtype=np.float64)
    if dyn is None:
        placed = replace(model, marker_offset=np.nan_to_num(model.marker_offset))  # markers the fit has yet to place
        dyn = Dynamics(placed, trials=len(q), dtype="float64", device="cpu")
    R, _ = dyn.forward_kinematics(q)
    turns = {}
    for side in ("r", "l"):
        name = f"ankle_dorsiflexion_{side}"
        if name not in model.dof_names or f"foot_{side}" not in model.segment_names:
            continue
        d = model.dof_names.index(name)
        a = R[:, d] @ model.dof_axis[d]  # (F, 3) the dorsiflexion axis in the world
        v = R[:, model.segment_link[model.segment_names.index(f"foot_{side}")], :, 0]  # the foot's long axis
        c = a[:, 2] * np.einsum("fi,fi->f", a, v)
        A, B = v[:, 2] - c, np.cross(a, v)[:, 2]
        phi = np.arctan2(B, A)
        half = np.arccos(np.clip(-c / np.maximum(np.hypot(A, B), 1e-12), -1.0, 1.0))
        turn = np.angle(np.exp(1j * np.stack([phi + half, phi - half])))  # both roots, wrapped to (-pi, pi]
        turn = turn[np.argmin(np.abs(turn), axis=0), np.arange(len(q))]
        q[:, model.dof_qadr[d]] += turn
        turns[side] = turn
    return q, turns


def start_postures(models, trials, first_goals: np.ndarray, first_valid: np.ndarray, init: str, device: str,
                   log=None) -> tuple[np.ndarray, np.ndarray | None]:
    """(T, nq) start posture of every trial (``SimSettings.init``), computed once per distinct
    (model variant, data item, controlled markers) and shared by the trials that have it.

    ``first_goals`` (D, M, 3) [m] and ``first_valid`` (D, M) are the first-frame goals of each
    data item on the model's marker list. Returns (q, RMS residual [m] per distinct start, or
    None when no fit ran)."""
    m0 = models[0]
    keys = []
    for tr in trials:
        used = tuple(sorted(m for lev in tr.tasks.levels for m in lev)) if init != "lsq" else ()
        keys.append((tr.model, tr.data, used))
    uniq = list(dict.fromkeys(keys))
    first = [keys.index(k) for k in uniq]
    q = np.tile(m0.neutral_q(), (len(uniq), 1))
    rms = None
    if not (init == "nominal" and m0.root != "floating"):
        dyn = Dynamics(models, trials=len(uniq), model_id=[k[0] for k in uniq], dtype="float64", device=device)
        targets = first_goals[[k[1] for k in uniq]]  # (U, M, 3)
        use = first_valid[[k[1] for k in uniq]].copy()  # (U, M)
        controlled = np.zeros_like(use)
        for u, t in enumerate(first):
            tr = trials[t]
            controlled[u, [m0.marker_names.index(m) for lev in tr.tasks.levels for m in lev]] = True
        weights = use.astype(float)
        if init in ("nominal", "lsq_controlled"):
            use &= controlled
            weights = use.astype(float)
        else:  # every marker places the joints; the controlled ones weigh most, so that the
            # hierarchy starts on its goals (a start error there is corrected at full gain, often
            # through the weakest direction of a level)
            weights = weights * np.where(controlled, CONTROLLED_WEIGHT, 1.0)
        if m0.root == "floating":  # turn and move the root onto the markers used (rigid, about the vertical)
            q = rigid_yaw_start(dyn, targets, use.astype(float))
        if init != "nominal":
            q, rms = least_squares_posture(dyn, targets, weights, q)
            if log is not None:
                log.info("start posture: least squares on the first frame (%s markers), weighted RMS residual %.2f mm (median "
                         "over %d distinct start(s))", "controlled" if init == "lsq_controlled" else f"all present, the controlled x{CONTROLLED_WEIGHT:g}",
                         1e3 * float(np.median(rms)), len(uniq))
    return q[[uniq.index(k) for k in keys]], rms
