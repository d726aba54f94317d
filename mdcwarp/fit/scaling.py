"""Subject scaling from a static trial and marker registration (as OpenSim's Scale tool does).

1. ``estimate_scaling``: per segment group, the ratio of marker-pair distances measured in the
   static frames to the same distances on the generic model in its standing (zero) pose gives a
   length factor; the stature follows from their median, per-segment factors from the rest.
2. ``register_markers``: with the scaled model fitted to the static frames by least squares, each
   marker's offset on its segment is set to where the data put it (the "marker placer"), and the
   residual before and after is reported.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, replace

import numpy as np

from ..data.markerdata import MarkerData
from ..dynamics import Dynamics
from ..model.human import Model, build_human
from .initial import least_squares_posture, rigid_yaw_start

__all__ = ["SCALE_PAIRS", "ScalingReport", "estimate_scaling", "register_markers", "scale_and_register", "scaled_copy"]

log = logging.getLogger("mdcwarp")

SCALE_PAIRS = {
    "cmu41": {
        "pelvis": [("LFWT", "RFWT"), ("LBWT", "RBWT")],
        "torso": [("CLAV", "STRN"), ("C7", "T10")],
        "head": [("LFHD", "LBHD"), ("RFHD", "RBHD")],
        "upper_arm": [("LSHO", "LELB"), ("RSHO", "RELB")],
        "forearm": [("LELB", "LWRA"), ("RELB", "RWRA")],
        "hand": [("LWRA", "LFIN"), ("RWRA", "RFIN")],
        "thigh": [("LFWT", "LKNE"), ("RFWT", "RKNE")],
        "shank": [("LKNE", "LANK"), ("RKNE", "RANK")],
        "foot": [("LHEE", "LTOE"), ("RHEE", "RTOE")],
    },
    "delaware": {
        "pelvis": [("R.ASIS", "L.ASIS")],
        "torso": [("R.Acromium", "R.ASIS"), ("L.Acromium", "L.ASIS")],
        "head": [("R.Temple", "L.Temple"), ("Top.Head", "Sternum")],
        "upper_arm": [("R.Acromium", "R.Elbow"), ("L.Acromium", "L.Elbow")],
        "forearm": [("R.Elbow", "R.Wrist.Lat"), ("L.Elbow", "L.Wrist.Lat")],
        "thigh": [("R.ASIS", "R.Knee.Lat"), ("L.ASIS", "L.Knee.Lat")],
        "shank": [("R.Knee.Lat", "R.Ankle.Lat"), ("L.Knee.Lat", "L.Ankle.Lat")],
        "foot": [("R.Heel", "R.Toe.Tip"), ("L.Heel", "L.Toe.Tip")],
    },
}
"""Marker pairs per segment group and marker set (pairs missing from the data are skipped)."""


@dataclass
class ScalingReport:
    stature: float  # [m]
    segment_scale: dict  # group -> factor
    pair_ratios: dict  # group -> list of measured/model distance ratios
    rms_before: float = float("nan")  # [m] static-fit marker RMS with generic offsets
    rms_after: float = float("nan")  # [m] after registering the offsets
    registered: list | None = None  # markers whose offsets were registered


def _mean_static(data: MarkerData, labels) -> np.ndarray:
    idx = data.index(labels)
    with np.errstate(invalid="ignore"):
        return np.nanmean(data.xyz[:, idx], axis=0)  # (K, 3)


def estimate_scaling(generic: Model, static: MarkerData, markerset: str, mass: float | None = None,
                     sex: str | None = None) -> tuple[Model, ScalingReport]:
    """Scaled model from marker-pair distances of the static frames (mean over frames)."""
    pairs = SCALE_PAIRS.get(markerset, {})
    if not pairs:
        raise ValueError(f"no scaling marker pairs for marker set {markerset!r}: known {sorted(SCALE_PAIRS)}")
    dyn = Dynamics(generic, trials=1, dtype="float64", device="cpu")
    x0 = dyn.marker_positions(generic.neutral_q()[None])[0]
    ratios = {}
    for group, plist in pairs.items():
        r = []
        for a, b in plist:
            if a in static.labels and b in static.labels and a in generic.marker_names and b in generic.marker_names:
                pa, pb = _mean_static(static, [a, b])
                ia, ib = generic.marker_index([a, b])
                dm = np.linalg.norm(x0[ia] - x0[ib])
                dd = np.linalg.norm(pa - pb)
                if np.isfinite(dd) and dm > 1e-6:
                    r.append(float(dd / dm))
        if r:
            ratios[group] = r
    if not ratios:
        raise ValueError(f"{static.source}: none of the scaling marker pairs of {markerset!r} are present")
    factors = {g: float(np.mean(r)) for g, r in ratios.items()}
    k = float(np.median(list(factors.values())))
    seg = {g: f / k for g, f in factors.items()}
    model = scaled_copy(generic, k, seg, mass=mass)
    if sex and sex != generic.sex:
        raise ValueError("estimate_scaling keeps the generic model's sex; build the generic model with the other sex")
    return model, ScalingReport(model.stature, seg, ratios)


def scaled_copy(model: Model, stature_factor: float = 1.0, segment_scale: dict | None = None,
                mass: float | None = None) -> Model:
    """``model`` with stature x ``stature_factor``, segment factors overridden and body mass
    ``mass`` [kg] (default: the model's x factor^3); its (possibly registered) marker offsets move
    with their segments."""
    seg = {**model.segment_scale, **dict(segment_scale or {})}
    k = float(stature_factor)
    new = build_human(model.stature * k, mass if mass is not None else model.body_mass * k ** 3, model.sex, model.root,
                      seg, markerset=None)
    rel = {}
    for name in model.segment_names:
        group = name[:-2] if name.endswith(("_l", "_r")) else name
        old = model.segment_scale.get(name, model.segment_scale.get(group, 1.0))
        rel[name] = seg.get(name, seg.get(group, 1.0)) / old
    offs = model.marker_offset.copy()
    for i, link in enumerate(model.marker_link):
        sname = model.segment_names[model.dof_segment[link]] if link >= 0 else "pelvis"
        offs[i] = offs[i] * k * rel[sname]
    return replace(new, marker_names=list(model.marker_names), marker_link=model.marker_link.copy(), marker_offset=offs)


def register_markers(model: Model, static: MarkerData, markers=None) -> tuple[Model, float, float]:
    """Fit the model to the static frames and move each marker's offset to the data.
    Returns (registered model, RMS before [m], RMS after [m]) over the static frames."""
    names = [m for m in (markers or model.marker_names) if m in static.labels]
    idx_model = model.marker_index(names)
    F = static.nframes
    frames = np.linspace(0, F - 1, min(F, 10)).astype(int)
    tgt = np.full((len(frames), model.nmarkers, 3), np.nan)
    tgt[:, idx_model] = static.xyz[frames][:, static.index(names)]
    w = np.all(np.isfinite(tgt), axis=2).astype(float)
    dyn = Dynamics(model, trials=len(frames), dtype="float64", device="cpu")
    q0 = rigid_yaw_start(dyn, tgt, w)
    q, rms_before = least_squares_posture(dyn, tgt, w, q0, prior=1e-4)
    R, p = dyn.forward_kinematics(q)
    offs = model.marker_offset.copy()
    for i in idx_model:
        link = model.marker_link[i]
        ok = w[:, i] > 0
        if link < 0 or not ok.any():
            continue
        local = np.einsum("fji,fj->fi", R[ok, link], tgt[ok, i] - p[ok, link])  # R^T (x - p)
        offs[i] = local.mean(0)
    reg = replace(model, marker_offset=offs)
    dyn2 = Dynamics(reg, trials=len(frames), dtype="float64", device="cpu")
    x = dyn2.marker_positions(q)
    r = np.where(w[..., None] > 0, x - np.nan_to_num(tgt), 0.0)
    rms_after = float(np.sqrt((r ** 2).sum() / max(w.sum(), 1)))
    return reg, float(np.median(rms_before)), rms_after


def scale_and_register(generic: Model, static: MarkerData, markerset: str, mass: float | None = None):
    """estimate_scaling then register_markers; logs and returns (model, ScalingReport)."""
    model, rep = estimate_scaling(generic, static, markerset, mass)
    model, rep.rms_before, rep.rms_after = register_markers(model, static)
    rep.registered = [m for m in model.marker_names if m in static.labels]
    log.info("scaled to stature %.3f m (segment factors %s); static fit RMS %.1f mm with generic offsets, %.1f mm "
             "after registering %d markers", rep.stature, {k: round(v, 3) for k, v in rep.segment_scale.items()},
             1e3 * rep.rms_before, 1e3 * rep.rms_after, len(rep.registered))
    return model, rep
