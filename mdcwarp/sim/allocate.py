"""Device arrays of a batch: tasks and gains, controller scratch, goals, record ring, state.

Every array carries the trial axis first (``dynamics.batch.alloc``: trial-minor on a GPU, each
row padded by ``pad`` trials). Shapes and units of each field: :mod:`mdcwarp.types`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import warp as wp

from .._warp import np_dtype
from ..control.tasks import ControllerSettings, range_choice
from ..data.trajectory import spline_goals
from ..dynamics.batch import alloc
from ..model.human import Model
from ..types import POSTURE_METRICS

__all__ = ["upload_tasks", "alloc_controller_work", "upload_goals", "alloc_record", "make_params", "alloc_state",
           "RECORD_FIELDS"]

RECORD_FIELDS = (("q", "q"), ("qd", "qd"), ("torque", "torque"), ("dq", "dq"), ("x", "marker_tracked"),
                 ("goal", "marker_goal"), ("level_err", "level_error"), ("cond", "level_cond"),
                 ("bound", "dq_bound"), ("rank", "rank"))
"""(``Record`` field, ``Result`` field) of the recorded frames."""


def upload_tasks(S, packed: dict, model: Model, ctrl: ControllerSettings, nominal: str, device: str):
    """``Tasks`` from ``control.tasks.pack_tasks`` output; the nominal posture is set by
    ``Reconstruction.reset``. ``nominal`` 'zero' leaves the floating root only damped."""
    s, nd = S.scalar, np_dtype(S.scalar)
    n = model.n
    tk = S.Tasks()
    tk.slot_marker = wp.array(packed["slot_marker"], dtype=wp.int32, device=device)
    tk.level_start = wp.array(packed["level_start"], dtype=wp.int32, device=device)
    tk.n_levels = wp.array(packed["n_levels"], dtype=wp.int32, device=device)
    for name in ("kp", "kv", "post_kp", "post_kv"):
        setattr(tk, name, wp.array(packed[name].astype(nd), dtype=s, device=device))
    mask = np.ones(n) if nominal == "initial" else (~model.root_dofs).astype(float)
    tk.post_mask = wp.array(mask.astype(nd), dtype=s, device=device)
    tk.q_nominal = wp.array(model.neutral_q()[None].astype(nd), dtype=s, device=device)
    tk.vmax, tk.sr_eps, tk.sr_damp = s(ctrl.vmax), s(ctrl.sr_eps), s(ctrl.sr_damp)
    tk.sr_threshold = s(ctrl.sr_threshold)
    tk.post_metric = int(POSTURE_METRICS[ctrl.posture_metric])
    tk.jl_on = int(range_choice(ctrl.joint_limits) != "none")
    tk.jl_margin, tk.jl_kp, tk.jl_kv = s(ctrl.jl_margin), s(ctrl.jl_kp), s(ctrl.jl_kv)
    return tk


def alloc_controller_work(S, T: int, R: int, n: int, joint_posture: bool, device: str, pad: int):
    """``CWork`` for T trials, at most R task rows per level, n DoFs."""
    s = S.scalar
    cw = S.CWork()
    cw.Jr = alloc((T, R, n), s, device, pad=pad)
    cw.U = alloc((T, n, n), s, device, pad=pad)
    cw.lev_start = alloc((T, n + 1), wp.int32, device, pad=pad)
    cw.Minv = alloc((T, n, n), s, device, pad=pad)
    for name in ("Rc", "G", "E", "V"):
        setattr(cw, name, alloc((T, R, R), s, device, pad=pad))
    for name in ("rn", "eacc", "epos", "ya", "yp"):
        setattr(cw, name, alloc((T, R), s, device, pad=pad))
    for name in ("z", "zq", "qdd", "dq", "post_acc", "post_acc_w"):
        setattr(cw, name, alloc((T, n), s, device, pad=pad))
    cw.Bw = alloc((T, max(R, n), n), s, device, pad=pad)
    cw.nb = wp.zeros(T, dtype=wp.int32, device=device)
    cw.Vq = alloc((T, n, n) if joint_posture else (T, 1, 1), s, device, pad=pad)
    cw.nv = wp.full(T, -1, dtype=wp.int32, device=device)
    cw.range_on = alloc((T, n), wp.int32, device, pad=pad)
    cw.range_solve = wp.zeros(T, dtype=wp.int32, device=device)
    cw.sup = alloc((T, n), wp.int32, device, pad=pad)
    cw.insup = alloc((T, n), wp.int32, device, pad=pad)
    cw.rlo = alloc((T, R), wp.int32, device, pad=pad)
    cw.rhi = alloc((T, R), wp.int32, device, pad=pad)
    cw.ulo = alloc((T, n), wp.int32, device, pad=pad)
    cw.uhi = alloc((T, n), wp.int32, device, pad=pad)
    cw.nsup = wp.zeros(T, dtype=wp.int32, device=device)
    cw.nsat = wp.zeros(T, dtype=wp.int32, device=device)
    cw.dx2 = alloc((T,), s, device, pad=pad)
    # last, so that every other array keeps the place it had before the torque got its own: on a
    # GPU the 41-marker step's speed depends on where the allocator puts the scratch rows
    cw.torque = alloc((T, n), s, device, pad=pad)
    cw.nr = wp.zeros(T, dtype=wp.int32, device=device)
    cw.err2 = alloc((T, R), s, device, pad=pad)
    return cw


def upload_goals(S, data: Sequence, data_id: np.ndarray, marker_names: list, cutoffs: Sequence, max_gap: float,
                 device: str):
    """``Goals``: every data item splined onto the model's marker list, low-passed at its cut-off
    (``cutoffs``, one [Hz] or None per item, ``goal_cutoffs``); its ``qd_bound`` and ``amax``,
    derived from these goals, are set by ``Reconstruction``. Returns (goals, valid (D, F, M) bool,
    coefficients (D, F - 1, M, 4, 3))."""
    nd = np_dtype(S.scalar)
    F = max(d.nframes for d in data)
    M = len(marker_names)
    coef = np.zeros((len(data), F - 1, M, 4, 3), nd)
    valid = np.zeros((len(data), F, M), np.uint8)
    for i, d in enumerate(data):
        cf, v = spline_goals(d, marker_names, cutoffs[i], max_gap)
        coef[i, : d.nframes - 1] = cf
        valid[i, : d.nframes] = v
    g = S.Goals()
    g.coef = wp.array(coef, dtype=S.vec3, device=device)
    g.valid = wp.array(valid, dtype=wp.uint8, device=device)
    g.nframes = wp.array(np.array([d.nframes for d in data], np.int32), dtype=wp.int32, device=device)
    g.rate = wp.array(np.array([d.rate for d in data], nd), dtype=S.scalar, device=device)
    g.data_id = wp.array(np.asarray(data_id, np.int32), dtype=wp.int32, device=device)
    return g, valid.astype(bool), coef


def alloc_record(S, T: int, C: int, n: int, nq: int, M: int, L: int, device: str, pad: int):
    """``Record`` ring of C frames for T trials (L levels at least 1)."""
    s = S.scalar
    rec = S.Record()
    rec.q = alloc((T, C, nq), s, device, pad=pad)
    for name in ("qd", "torque", "dq"):
        setattr(rec, name, alloc((T, C, n), s, device, pad=pad))
    rec.x = alloc((T, C, M), S.vec3, device, pad=pad)
    rec.goal = alloc((T, C, M), S.vec3, device, pad=pad)
    rec.level_err = alloc((T, C, max(L, 1)), s, device, pad=pad)
    rec.cond = alloc((T, C, max(L, 1)), s, device, pad=pad)
    rec.bound = alloc((T, C), s, device, pad=pad)
    rec.rank = alloc((T, C), wp.int32, device, pad=pad)
    rec.chunk = C
    return rec


def make_params(S, dt: float, spf: int, settle_steps: int):
    prm = S.Params()
    prm.dt = S.scalar(dt)
    prm.spf = spf
    prm.settle_steps = settle_steps
    return prm


def alloc_state(S, T: int, n: int, nq: int, model_id: np.ndarray, device: str, pad: int):
    st = S.State()
    st.q = alloc((T, nq), S.scalar, device, pad=pad)
    st.qd = alloc((T, n), S.scalar, device, pad=pad)
    st.step = wp.zeros(T, dtype=wp.int32, device=device)
    st.status = wp.zeros(T, dtype=wp.int32, device=device)
    st.stop = wp.zeros(T, dtype=wp.int32, device=device)
    st.trip = wp.full(T, -1, dtype=wp.int32, device=device)
    st.model_id = wp.array(np.asarray(model_id, np.int32), dtype=wp.int32, device=device)
    return st
