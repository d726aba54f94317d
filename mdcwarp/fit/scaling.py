"""The subject from a static trial: stature, segment length factors, posture and marker offsets.

:func:`fit_subject` needs only each marker's segment; an offset the marker set gives is a prior.
One regularised least-squares problem over the static posture, the stature factor and one length
factor per segment places the model in the (time-averaged) static frame. Each marker's position in
its segment frame then has to look plausible:

- a marker with a prior offset should sit near that offset (scaled with its segment): this is the
  marker-pair scaling of OpenSim's Scale tool written for every pair at once, since the distances
  between the markers on one segment, or on two segments joined by a joint, are matched together;
- a marker without one should sit on the skin around its segment's long axis (``Model.segment_axes``):
  at a common distance from the axis for all markers of the segment (the segment's radius, fitted),
  and not beyond the joints that end the axis by more than a small margin; the farthest marker of a
  long bone marks its distal joint (every protocol puts a landmark there). These joints are what
  carry the stature and the segment lengths without priors.

The length factors are pulled toward de Leva's proportions (factor 1), left and right toward each
other, and bounded; the posture toward the upright zero pose (a standing trial's trunk and legs
firmly: ``STANDING_SD``); a robust loss keeps a bad prior or an off-surface marker from dominating.
Each marker's offset is then registered (``register_markers``, the "marker placer"): set to where
the static frames put it, at the posture that fits the markers best with each weighted by how well
its offset is known.

One static pose leaves open, without priors, how far below the pelvis markers the hip centres sit
and the turn of a segment about its own axis when its markers surround it: the fitted set places
markers centimetres from where an atlas would (benchmarks/markerset.py). Motion registration or
priors close most of that gap; a functional trial's joint centres and knee axes (``centres``, from
``fit.functional``) fix the first and, where the thigh carries a marker frame, the knee's place.
"""

from __future__ import annotations

import logging
import warnings
from dataclasses import dataclass, field, replace

import numpy as np

from ..data.markerdata import MarkerData
from ..dynamics import Dynamics
from ..model.human import MarkerSet, Model, build_human
from ..model.segments import segment_factor
from ..model.skeleton import BALL, FIT_RANGE
from .functional import marker_segments, with_centres
from .initial import least_squares_posture, levelled_feet, rigid_yaw_start

__all__ = ["SubjectFit", "fit_subject", "register_markers", "scaled_copy", "fitted_markerset", "plausibility",
           "prior_bound"]

log = logging.getLogger("mdcwarp")

PRIOR_SD = 0.02
"""[m] how far a marker may sit from its prior offset (skin, placement by hand), unless the marker
set gives the marker its own ``offset_sd`` (a cluster placed by guess, say; three lengths along
the segment frame's axes for a marker placed anywhere along its segment)."""
SURFACE_SD = 0.015
"""[m] spread of the marker-to-axis distances of one segment's markers about the segment's radius."""
AXIS_MARGIN = 0.08
"""How far beyond the joint at either end of its axis a marker may sit, as a fraction of the axis."""
AXIS_MARGIN_SD = 0.005
"""[m] softness of that bound."""
SCALE_SD = 0.08
"""Standard deviation of a segment's log length factor about de Leva's proportions."""
SIDES_SD = 0.03
"""Standard deviation of the log ratio of a left and a right segment's factors."""
REACH_GROUPS = ("upper_arm", "forearm", "thigh", "shank")
"""Long bones whose markers reach their distal joint: every marker protocol puts a landmark there
(epicondyles, styloids, malleoli), so such a segment is no longer than its farthest marker by more
than ``REACH_SLACK``, nor shorter by more than that. This is what bounds the segment lengths, and
so the stature, on a static trial."""
REACH_SLACK = 0.03
"""Fraction of the axis the farthest marker of a long bone may stop short of, or pass, its distal joint."""
REACH_SD = 0.005
"""[m] softness of that bound."""
SHOULDER_RHYTHM = 0.2
"""Clavicle elevation per unit of the upper arm's elevation from the trunk beyond the first 30
degrees, in the static posture: the shoulder girdle rises with the arm (scapulohumeral rhythm;
Inman et al. 1944 report 4 degrees per 10 up to 90, bone-pin studies such as Ludewig et al. 2009
about half that). Without it a static trial with the arms raised, where nothing else fixes the
girdle, is fitted with the clavicles on their depression bound."""
SHOULDER_RHYTHM_SD = 0.17
"""[rad] spread of the static clavicle elevation about that rhythm (about 10 degrees: it covers the
studies' range)."""
POSTURE_SD = 1.0
"""[rad] pull of the static posture toward the upright zero pose (fixes turns the markers leave free)."""
STANDING_SD = 0.3
"""[rad] that pull on the trunk, hips and knees of a standing static trial: markers without priors
can trade a crouch for stature and segment lengths, the upright stance they stood in cannot."""
STANDING_DOFS = ("lumbar_", "hip_", "knee_")
FACTOR_BOUNDS = (0.6, 1.6)
"""Bounds of every fitted factor (the plausibility warnings start well inside them)."""
LOSS = "soft_l1"
"""Robust loss of the fit: a marker whose prior is wrong (a cluster placed by guess) or that sits
off its segment's surface costs linearly, not quadratically, beyond one standard deviation."""
FEET_FLAT_WARN = 20.0
"""[deg] a foot levelled by more than this on a static trial is reported (it may not have stood flat)."""
STATURE_BOUNDS = (1.0, 2.4)
"""[m] bounds of the fitted stature."""

PLAUSIBLE_STATURE = (1.4, 2.1)
"""[m] statures outside this range are reported."""
PLAUSIBLE_FACTOR = (0.7, 1.4)
"""Segment factors outside this range are reported."""
PLAUSIBLE_ASYMMETRY = 0.10
"""Left/right factor differences above this fraction are reported."""
PLAUSIBLE_PRIOR_DISTANCE = 0.05
"""[m] markers registered farther than this from their prior offset are reported..."""
PRIOR_WARN_SDS = 2.0
"""... or farther than this many of the marker's ``offset_sd`` where that is larger (along each of
the segment frame's axes: the bound is an ellipsoid)."""


@dataclass
class SubjectFit:
    """What :func:`fit_subject` found. Lengths in metres."""

    stature: float  # [m]
    segment_scale: dict  # segment -> length factor (relative to de Leva's proportions at that stature)
    fitted_on: str  # which data the scaling and the offsets were fitted on
    rms_before: float = float("nan")  # [m] static-fit residual of the markers with prior offsets (NaN: none)
    rms_after: float = float("nan")  # [m] static-fit marker RMS after registering the offsets
    registered: list = field(default_factory=list)  # markers whose offsets were registered
    prior_distance: dict = field(default_factory=dict)  # marker -> [m] registered offset minus its prior
    prior_limit: dict = field(default_factory=dict)  # marker -> [m] distance beyond which that is reported
    warnings: list = field(default_factory=list)  # plausibility messages
    static_posture: np.ndarray | None = None  # (nq,) the fitted static posture (on the fitted model)
    centres: dict = field(default_factory=dict)  # "parent-child" joint -> [m] standard error of its functional centre held in the fit
    feet_levelled: dict = field(default_factory=dict)  # side -> [rad] the static ankles' turn that levelled the feet (median over frames)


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
    for i, sname in enumerate(marker_segments(model)):
        offs[i] = offs[i] * k * rel[sname]
    return replace(new, marker_names=list(model.marker_names), marker_link=model.marker_link.copy(), marker_offset=offs,
                   marker_offset_sd=model.marker_offset_sd.copy())


def register_markers(model: Model, static: MarkerData, markers=None, q0: np.ndarray | None = None,
                     feet_flat: bool = False) -> tuple[Model, float, float, dict]:
    """Fit the model to the static frames and move each marker's offset to the data.
    ``feet_flat``: the frames stand with the feet flat on a level floor; each foot is levelled
    there (``levelled_feet``) before its markers are placed, which sets the ankle angle's zero.
    Each marker weighs in the posture fit by (PRIOR_SD / its largest offset_sd)^2, so markers placed
    by guess count less than landmarks; markers without an offset (NaN) are left out of it and placed
    by it. ``q0`` (nq,): a posture known to be close (the subject fit's), from which an unbounded
    Levenberg-Marquardt fit of all frames at once suffices; else each frame is fitted inside the
    joint limits from a rigid start.
    Returns (registered model, RMS before [m], RMS after [m] over the static frames, the feet's
    turn per side [rad] (median over the frames; empty without ``feet_flat``))."""
    names = [m for m in (markers or model.marker_names) if m in static.labels]
    idx_model = model.marker_index(names)
    F = static.nframes
    frames = np.linspace(0, F - 1, min(F, 10)).astype(int)
    tgt = np.full((len(frames), model.nmarkers, 3), np.nan)
    tgt[:, idx_model] = static.xyz[frames][:, static.index(names)]
    w = np.all(np.isfinite(tgt), axis=2).astype(float)
    placed = np.all(np.isfinite(model.marker_offset), axis=1)
    fit_model = replace(model, marker_offset=np.where(placed[:, None], model.marker_offset, 0.0))
    dyn = Dynamics(fit_model, trials=len(frames), dtype="float64", device="cpu")
    # each marker counts by how well its offset is known: a cluster placed by guess (offset_sd
    # 50 mm) must not turn its segment away from where the landmarks put it
    wp = w * placed[None] * (PRIOR_SD / _prior_sd(model).max(axis=1))[None] ** 2
    if q0 is None:
        q, rms_before = least_squares_posture(dyn, tgt, wp, rigid_yaw_start(dyn, tgt, wp), prior=1e-4)
    else:
        q, rms_before = least_squares_posture(dyn, tgt, wp, np.tile(q0, (len(frames), 1)), prior=1e-4, limits=False)
    q, turns = levelled_feet(model, q, dyn) if feet_flat else (q, {})
    turn = {side: float(np.median(t)) for side, t in turns.items()}  # [rad]
    if turn:
        deg = {side: round(float(np.degrees(v)), 1) for side, v in turn.items()}
        log.info("feet levelled on %s: ankle dorsiflexion changed by %s deg", static.source, deg)
        if any(abs(v) > FEET_FLAT_WARN for v in deg.values()):
            log.warning("the feet of %s are %s deg from level: if the subject did not stand with the feet flat, set "
                        "data.feet_flat=false", static.source, deg)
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
    x = Dynamics(replace(reg, marker_offset=np.nan_to_num(offs)), trials=len(frames), dtype="float64", device="cpu").marker_positions(q)
    r = np.where(w[..., None] > 0, x - np.nan_to_num(tgt), 0.0)
    rms_after = float(np.sqrt((r ** 2).sum() / max(w.sum(), 1)))
    return reg, float(np.median(rms_before)), rms_after, turn


class _Problem:
    """The static fit's residuals r(x), x = (posture step [n], log stature factor, log segment
    factors [nseg], the radii of the segments that carry markers without priors); finite-difference
    Jacobians batched in Warp launches."""

    def __init__(self, generic: Model, targets: np.ndarray, mass: float, standing: bool = False):
        self.g = generic
        self.mass = mass
        self.X = targets  # (K, 3) [m] static positions of the markers used (model order)
        self.used = np.flatnonzero(np.all(np.isfinite(targets), axis=1))
        self.seg_of = np.array([generic.segment_names.index(s) for s in marker_segments(generic)])
        self.prior = np.all(np.isfinite(generic.marker_offset), axis=1)
        self.prior_sd = _prior_sd(generic)
        self.nseg = len(generic.segment_names)
        self.n = generic.n
        self.sides = [(generic.segment_names.index(a), generic.segment_names.index(a[:-2] + "_r"))
                      for a in generic.segment_names if a.endswith("_l")]
        carried = set(self.seg_of[self.used][~self.prior[self.used]])
        self.radius_segments = sorted(carried)  # segments whose radius is fitted
        self.radius_of = np.array([self.radius_segments.index(s) if s in carried else -1 for s in self.seg_of])
        self.generic_factor = np.array([_factor(generic, s) for s in range(self.nseg)])
        groups = [n[:-2] if n.endswith(("_l", "_r")) else n for n in generic.segment_names]
        self.reach_segments = sorted({int(s) for s in self.seg_of[self.used] if groups[s] in REACH_GROUPS})
        self.q_base = generic.neutral_q()
        self.lin = lin = (generic.dof_type != BALL) & ~generic.root_dofs
        lo = np.where(lin, generic.q_lower, -np.inf)
        hi = np.where(lin, generic.q_upper, np.inf)
        for name, (lo_deg, hi_deg) in FIT_RANGE.items():
            if name in generic.dof_names:
                j = generic.dof_names.index(name)
                lo[j], hi[j] = max(lo[j], np.deg2rad(lo_deg)), min(hi[j], np.deg2rad(hi_deg))
        self.q_lo, self.q_hi = lo, hi
        sd = [STANDING_SD if standing and n.startswith(STANDING_DOFS) else POSTURE_SD for n in generic.dof_names]
        self.posture_sd = np.array(sd)[~generic.root_dofs]
        # (clavicle elevation DoF, torso segment, upper-arm segment) of each side with a girdle
        names = generic.segment_names
        self.girdles = [(generic.dof_names.index(f"clavicle_elevation_{s}"), names.index("torso"), names.index(f"upper_arm_{s}"))
                        for s in ("r", "l") if f"clavicle_elevation_{s}" in generic.dof_names]

    # parameters ------------------------------------------------------------------------------
    def split(self, x):
        n, S = self.n, self.nseg
        return x[:n], x[n], x[n + 1: n + 1 + S], x[n + 1 + S:]

    def model(self, logk: float, logf: np.ndarray) -> Model:
        seg = {name: float(np.exp(v)) for name, v in zip(self.g.segment_names, logf)}
        return build_human(self.g.stature * float(np.exp(logk)), self.mass, self.g.sex, self.g.root, seg, markerset=None)

    def frames(self, models: list[Model], qs: np.ndarray):
        """Segment rotations (B, nseg, 3, 3) and origins (B, nseg, 3) of posture qs[b] on models[b]."""
        if all(m is models[0] for m in models):  # one model: one upload
            dyn = Dynamics(models[0], trials=len(models), dtype="float64", device="cpu")
        else:
            dyn = Dynamics(models, trials=len(models), model_id=np.arange(len(models)), dtype="float64", device="cpu")
        R, p = dyn.forward_kinematics(qs)
        links = models[0].segment_link
        return R[:, links], p[:, links]

    def residuals_of(self, models, qs, logf, radii, dq):
        """(B, nres) residuals of B parameter sets: models[b] in posture qs[b] with log factors
        logf (B, nseg), radii (B, nradius) and posture steps dq (B, n)."""
        R, p = self.frames(models, qs)
        B = len(models)
        used, seg = self.used, self.seg_of[self.used]
        U = np.einsum("bkji,bkj->bki", R[:, seg], self.X[used][None] - p[:, seg])  # markers in their segment frames
        axes = np.array([m.segment_axes() for m in models])  # (B, nseg, 2, 3)
        a, e = axes[:, seg, 0], axes[:, seg, 1] - axes[:, seg, 0]
        length = np.linalg.norm(e, axis=2)  # (B, K)
        e = e / length[..., None]
        d = U - a
        t = np.einsum("bki,bki->bk", d, e)
        rho = np.linalg.norm(d - t[..., None] * e, axis=2)
        k_rel = np.array([m.stature for m in models]) / self.g.stature
        f_rel = np.exp(logf) / self.generic_factor[None]  # (B, nseg)
        pr = self.prior[used]
        prior_res = ((U[:, pr] - self.g.marker_offset[used][pr][None] * (k_rel[:, None] * f_rel[:, seg[pr]])[..., None])
                     / self.prior_sd[used][pr][None])
        free = ~pr
        surface = (rho[:, free] - radii[:, self.radius_of[used][free]]) / SURFACE_SD
        far = np.where(np.isin(seg, self.reach_segments), REACH_SLACK, AXIS_MARGIN)[free]
        L = length[:, free]
        over = np.maximum(0.0, -t[:, free] - AXIS_MARGIN * L) + np.maximum(0.0, t[:, free] - (1.0 + far) * L)
        reach = []
        for s in self.reach_segments:
            on = seg == s
            tmax = (t[:, on] / length[:, on]).max(1)
            reach.append(np.maximum(0.0, (1.0 - REACH_SLACK) - tmax) * length[:, on][:, 0] / REACH_SD)
        reach = np.array(reach).T.reshape(B, -1)
        sides = (logf[:, [i for i, _ in self.sides]] - logf[:, [j for _, j in self.sides]]) / SIDES_SD
        rhythm = [(qs[:, self.g.dof_qadr[d]] - SHOULDER_RHYTHM * np.maximum(0.0, arm_elevation(R, t, ua) - np.radians(30.0)))
                  / SHOULDER_RHYTHM_SD for d, t, ua in self.girdles]
        return np.concatenate([prior_res.reshape(B, -1), surface, over / AXIS_MARGIN_SD, reach, logf / SCALE_SD, sides,
                               np.array(rhythm).T.reshape(B, -1), dq[:, ~self.g.root_dofs] / self.posture_sd], axis=1)

    def evaluate(self, x):
        dq, logk, logf, radii = self.split(x)
        q = self.g.integrate(self.q_base, dq)
        return self.residuals_of([self.model(logk, logf)], q[None], logf[None], radii[None], dq[None])[0]

    def jacobian(self, x, h: float = 1e-6):
        dq, logk, logf, radii = self.split(x)
        n, S = self.n, self.nseg
        m0 = self.model(logk, logf)
        q = self.g.integrate(self.q_base, dq)
        r0 = self.residuals_of([m0], q[None], logf[None], radii[None], dq[None])[0]
        J = np.zeros((r0.size, x.size))
        # posture columns: one model, n postures
        steps = dq[None] + h * np.eye(n)
        qs = self.g.integrate(np.tile(self.q_base, (n, 1)), steps)
        rows = self.residuals_of([m0] * n, qs, np.tile(logf, (n, 1)), np.tile(radii, (n, 1)), steps)
        J[:, :n] = ((rows - r0) / h).T
        # stature and segment-factor columns: 1 + S models, one posture
        lfs = np.tile(logf, (1 + S, 1))
        lks = np.full(1 + S, logk)
        lks[0] += h
        lfs[np.arange(1, 1 + S), np.arange(S)] += h
        models = [self.model(lk, lf) for lk, lf in zip(lks, lfs)]
        rows = self.residuals_of(models, np.tile(q, (1 + S, 1)), lfs, np.tile(radii, (1 + S, 1)), np.tile(dq, (1 + S, 1)))
        J[:, n: n + 1 + S] = ((rows - r0) / h).T
        # radius columns: each surface row depends on its segment's radius alone, with slope -1/SURFACE_SD
        free = ~self.prior[self.used]
        first = 3 * int(self.prior[self.used].sum())
        for row, c in enumerate(self.radius_of[self.used][free]):
            J[first + row, n + 1 + S + c] = -1.0 / SURFACE_SD
        return J


def arm_elevation(R: np.ndarray, torso: int, upper_arm: int) -> np.ndarray:
    """(B,) [rad] the upper arm's elevation from the trunk: the angle between its long axis and the
    torso's, 0 with the arm hanging (segment rotations R (B, nseg, 3, 3); both axes are z at q = 0)."""
    c = np.einsum("bi,bi->b", R[:, torso, :, 2], R[:, upper_arm, :, 2])
    return np.arccos(np.clip(-c, -1.0, 1.0))


def prior_bound(d: np.ndarray, sd: np.ndarray) -> float:
    """[m] how far a marker may sit from its prior offset in the direction of ``d`` (3,) [m, segment
    frame] before it is reported: the radius along d of the ellipsoid whose semi-axes are
    max(PLAUSIBLE_PRIOR_DISTANCE, PRIOR_WARN_SDS x sd) along the segment frame's axes."""
    semi = np.maximum(PLAUSIBLE_PRIOR_DISTANCE, PRIOR_WARN_SDS * np.asarray(sd, float))
    norm = float(np.linalg.norm(d))
    if norm == 0.0:  # on its prior: no direction, nothing to report
        return float("inf")
    return float(1.0 / np.sqrt(np.sum((np.asarray(d, float) / norm / semi) ** 2)))


def _prior_sd(model: Model) -> np.ndarray:
    """(M, 3) [m] each marker's prior standard deviation along its segment frame's axes (the set's
    ``offset_sd``, else PRIOR_SD)."""
    sd = model.marker_offset_sd
    if sd.shape != (model.nmarkers, 3):
        sd = np.full((model.nmarkers, 3), np.nan)
    return np.where(np.isfinite(sd), sd, PRIOR_SD)


def _factor(model: Model, si: int) -> float:
    return segment_factor(model.segment_scale, model.segment_names[si])


def fit_subject(generic: Model, static: MarkerData, mass: float | None = None, fitted_on: str = "",
                centres: list | None = None, feet_flat: bool = True, standing: bool = True) -> tuple[Model, SubjectFit]:
    """The subject scaled and its markers placed from a static trial (see the module docstring).

    Args:
        generic: the unscaled model with its marker set (offsets NaN where only the segment is known).
        static: static frames (their mean position per marker is fitted; markers never valid are left out).
        mass: body mass [kg] (default: the generic model's).
        fitted_on: description of ``static`` for the report.
        centres: joint centres in ``static``'s coordinates (``fit.functional.functional_centres``):
            each child segment's origin is held on its centre, within the centre's spread.
        feet_flat: the static frames stand with the feet flat on a level floor: the feet are levelled
            there, so ankle dorsiflexion 0 means the foot flat under a vertical shank (see ``levelled_feet``).
        standing: the static frames are a standing trial: the trunk and legs are pulled toward upright
            (STANDING_SD), unless ``centres`` hold the joints; false for frames of a motion.

    Returns:
        (fitted model with registered offsets, :class:`SubjectFit`). Markers the static frames lack
        keep their prior offset; a marker with neither is dropped with a warning.
    """
    from scipy.optimize import least_squares  # noqa: PLC0415 (set-up only)

    mass = float(generic.body_mass if mass is None else mass)
    generic, static, virtual = with_centres(generic, static, centres or [])
    names = [m for m in generic.marker_names if m in static.labels]
    if len(names) < 3:
        raise ValueError(f"{static.source}: only {len(names)} of the marker set's labels are in the static trial "
                         f"(it has {static.labels}); the marker set must name the file's labels")
    X = np.full((generic.nmarkers, 3), np.nan)
    with warnings.catch_warnings():  # a marker never seen in the static frames stays NaN: left out
        warnings.simplefilter("ignore", RuntimeWarning)
        X[generic.marker_index(names)] = np.nanmean(static.xyz[:, static.index(names)], axis=0)
    prob = _Problem(generic, X, mass, standing=standing and not centres)  # joint centres fix the stance better
    start = _start(generic, prob)
    S = prob.nseg
    x0 = np.concatenate([start, [0.0], np.zeros(S), np.full(len(prob.radius_segments), 0.05)])
    lo = np.concatenate([np.where(prob.lin, prob.q_lo - prob.q_base[generic.dof_qadr], -np.inf),
                         [np.log(STATURE_BOUNDS[0] / generic.stature)], np.full(S, np.log(FACTOR_BOUNDS[0])),
                         np.zeros(len(prob.radius_segments))])
    hi = np.concatenate([np.where(prob.lin, prob.q_hi - prob.q_base[generic.dof_qadr], np.inf),
                         [np.log(STATURE_BOUNDS[1] / generic.stature)], np.full(S, np.log(FACTOR_BOUNDS[1])),
                         np.full(len(prob.radius_segments), 0.3)])
    x0 = np.clip(x0, lo + 1e-9, hi - 1e-9)
    sol = least_squares(prob.evaluate, x0, jac=prob.jacobian, bounds=(lo, hi), method="trf", max_nfev=200, x_scale="jac",
                        loss=LOSS)
    dq, logk, logf, _ = prob.split(sol.x)
    q_static = generic.integrate(prob.q_base, dq)
    seg = {name: round(float(np.exp(v)), 4) for name, v in zip(generic.segment_names, logf)}
    fitted = prob.model(logk, logf)
    # the prior offsets move with their segments; the others wait for registration
    k_rel = fitted.stature / generic.stature
    offs = generic.marker_offset.copy()
    for i, s in enumerate(prob.seg_of):
        offs[i] = offs[i] * k_rel * seg[generic.segment_names[s]] / _factor(generic, s)
    # markers without a prior go where the static posture puts them, then every marker is registered
    R, p = prob.frames([fitted], q_static[None])
    for i, s in zip(prob.used, prob.seg_of[prob.used]):
        if not prob.prior[i]:
            offs[i] = R[0, s].T @ (X[i] - p[0, s])
    fitted = replace(fitted, marker_names=list(generic.marker_names), marker_link=generic.marker_link.copy(), marker_offset=offs,
                     marker_offset_sd=generic.marker_offset_sd.copy())
    registered, before, after, turn = register_markers(fitted, static, names, q0=q_static, feet_flat=feet_flat)
    q_static = levelled_feet(registered, q_static[None])[0][0] if feet_flat else q_static  # as the offsets were placed
    unplaced = registered.unplaced_markers
    if unplaced:
        log.warning("marker(s) %s have no offset in the marker set and no sample in the static trial: dropped", unplaced)
    if unplaced or virtual:  # the joint centres were markers of the fit only
        keep = [i for i, m in enumerate(registered.marker_names) if m not in unplaced + virtual]
        registered = replace(registered, marker_names=[registered.marker_names[i] for i in keep],
                             marker_link=registered.marker_link[keep], marker_offset=registered.marker_offset[keep],
                             marker_offset_sd=registered.marker_offset_sd[keep] if registered.marker_offset_sd.size else registered.marker_offset_sd)
    prior_distance, prior_limit = {}, {}
    names = [m for m in names if m not in virtual]
    for i, m in enumerate(fitted.marker_names):
        if prob.prior[i] and m in names:
            j = registered.marker_names.index(m)
            d = registered.marker_offset[j] - offs[i]
            prior_distance[m] = float(np.linalg.norm(d))
            prior_limit[m] = prior_bound(d, prob.prior_sd[i])
    report = SubjectFit(stature=registered.stature, segment_scale=seg, fitted_on=fitted_on or static.source,
                        rms_before=before if prob.prior[prob.used].any() else float("nan"), rms_after=after,
                        registered=names, prior_distance=prior_distance, prior_limit=prior_limit, static_posture=q_static,
                        centres={f"{c.parent}-{c.segment}": c.sd for c in centres or []}, feet_levelled=turn)
    report.warnings = plausibility(report)
    for w in report.warnings:
        log.warning("implausible subject fit: %s", w)
    log.info("subject fitted on %s: stature %.3f m, segment factors %s; static marker RMS %.1f mm after placing %d markers",
             report.fitted_on, report.stature, {k: round(v, 3) for k, v in seg.items()}, 1e3 * after, len(names))
    return registered, report


def _start(generic: Model, prob: _Problem) -> np.ndarray:
    """Posture step from the zero pose toward the static markers: each marker stands in for its
    prior position, or for the middle of its segment's axis; the root is turned about the vertical
    and shifted onto them (as the reconstruction's start does), and where markers lack a prior the
    joints are then fitted to the stand-ins by least squares."""
    axes = generic.segment_axes()
    proxy = generic.marker_offset.copy()
    for i in range(generic.nmarkers):
        if not prob.prior[i]:
            proxy[i] = axes[prob.seg_of[i]].mean(0)
    m = replace(generic, marker_offset=proxy)
    dyn = Dynamics(m, trials=1, dtype="float64", device="cpu")
    w = np.all(np.isfinite(prob.X), axis=1).astype(float)[None]
    q = rigid_yaw_start(dyn, prob.X[None], w)
    if not prob.prior[prob.used].all():  # turn the limbs toward their markers (arms raised in a T-pose)
        q, _ = least_squares_posture(dyn, prob.X[None], w, q, prior=1e-2)
    return generic.difference(q[0], prob.q_base)


def plausibility(fit: SubjectFit) -> list[str]:
    """Messages for a fitted stature, segment factor, left/right asymmetry or marker placement
    outside the plausible ranges (each names the segment or marker)."""
    out = []
    lo, hi = PLAUSIBLE_STATURE
    if not lo <= fit.stature <= hi:
        out.append(f"stature {fit.stature:.3f} m is outside {lo}-{hi} m: check the file's units and the marker set's segments")
    flo, fhi = PLAUSIBLE_FACTOR
    for seg, f in fit.segment_scale.items():
        if not flo <= f <= fhi:
            out.append(f"segment {seg} is scaled x{f:.2f} (outside {flo}-{fhi}): check the segment of its markers")
        if seg.endswith("_l") and seg[:-2] + "_r" in fit.segment_scale:
            g = fit.segment_scale[seg[:-2] + "_r"]
            if abs(f - g) / max(min(f, g), 1e-9) > PLAUSIBLE_ASYMMETRY:
                out.append(f"segment {seg[:-2]}: left x{f:.2f} and right x{g:.2f} differ by more than "
                           f"{100 * PLAUSIBLE_ASYMMETRY:.0f} %: check left and right labels")
    for m, d in fit.prior_distance.items():
        if d > fit.prior_limit.get(m, PLAUSIBLE_PRIOR_DISTANCE):
            out.append(f"marker {m} sits {1e3 * d:.0f} mm from its offset in the marker set: check its label and segment")
    return out


def fitted_markerset(model: Model, name: str) -> MarkerSet:
    """The registered markers of a fitted model as a marker set at its stature (segment factors
    divided out), ready to be written with ``MarkerSet.to_yaml`` and reused as priors."""
    segs = marker_segments(model)
    offs = np.array([o / _factor(model, model.segment_names.index(s)) for o, s in zip(model.marker_offset, segs)])
    return MarkerSet(name, model.stature, list(model.marker_names), segs, offs.reshape(-1, 3))
