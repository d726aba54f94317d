"""Joint centres from a functional trial: the subject moves a joint through a spread of directions
(hip circles, a "star" of leg swings) and the centre is where the child segment's markers keep
their distances.

For each ball joint (and each one-axis hinge: the knee) whose parent segment carries three or
more markers (enough for a frame) and whose child carries one or more, every functional frame's
child markers are expressed in the
parent's frame (a rigid fit of the parent's markers to their static-trial positions), and one
centre common to all of them is fitted by least squares on the spheres they move on (Gamage and
Lasenby, J Biomech 35:87, 2002, the multi-marker sphere fit; the per-marker radius is eliminated
in closed form, which leaves a 3x3 linear system). The centre comes out in the static trial's
coordinates, as a point of the parent segment: ``fit.scaling.fit_subject`` then holds the child
segment's origin (the joint centre in this model) on it, with the fit's standard error as the
spread, which fixes what one static pose leaves open (how far below the pelvis markers the hips
sit, where along the leg the knee bends). A hinge leaves its centre free along its axis: the
fit gives the axis, and the child's origin is held on that line only.

A motion that swings a joint in one plane only (running, walking) leaves the centre's position
along the swing's axis undetermined, and one that swings it little lets skin motion, which the
statistical error does not see, move the centre by centimetres. A joint is therefore left out,
with the reason in the log, where its standard error exceeds ``MAX_CENTRE_SD``, where its child
markers swing through less than ``MIN_SWING_DEG`` in their least-moved direction, where the
centre lands within ``MIN_RADIUS`` of them (markers that slide about a point of their own), or
where their distances from it vary by more than ``MAX_RADIUS_SD`` (markers that do not move
rigidly with the joint: skin, a loose cluster, a frame from markers that slide).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, replace

import numpy as np

from ..data.markerdata import MarkerData
from ..model.human import Model
from ..model.skeleton import BALL, HINGE

__all__ = ["JointCentre", "functional_centres", "with_centres", "marker_segments", "rigid_transforms", "sphere_centre",
           "hinge_axis", "swing", "hinge_swing", "AXIS_SD", "AXIS_POINT",
           "MAX_CENTRE_SD", "MIN_CENTRE_SD", "MIN_SWING_DEG", "MIN_RADIUS", "MAX_RADIUS_SD"]

log = logging.getLogger("mdcwarp")

MAX_CENTRE_SD = 0.01
"""[m] a fitted centre whose standard error (largest over directions) exceeds this is not used:
the trial did not move the joint through enough directions."""
MIN_CENTRE_SD = 0.005
"""[m] the least spread a centre is given in the subject fit: skin moves over the bone, so the
sphere fit's own error understates how far the centre may be from the joint."""
MIN_SWING_DEG = 25.0
"""[deg] the least swing (1st to 99th percentile of a child marker's direction from the centre, in
the direction it moves least, median over the markers) a joint's centre is fitted from: below it
skin motion, which the standard error does not see, decides the centre (running's hips swing
17-19 degrees out of the sagittal plane: benchmarks/markerset.py, hamner_running_as_functional)."""
MIN_RADIUS = 0.08
"""[m] the least median distance of the child markers from a fitted centre."""
MAX_RADIUS_SD = 0.01
"""[m] the most the child markers' distances from the centre may vary (standard deviation over the
frames, median over the markers)."""
AXIS_SD = 1.0
"""[m] the spread a hinge's centre is given along its axis in the subject fit: none to speak of
(the functional trial does not place it there; the static fit's priors do)."""
AXIS_POINT = 0.1
"""[m] how far along a hinge's axis the second point that holds its direction lies."""
MIN_FRAMES = 20
"""Functional frames in which the parent's frame and a child marker are seen, below which a joint is left out."""


@dataclass
class JointCentre:
    """A joint centre fitted from a functional trial."""

    segment: str  # the child segment, whose origin is the joint centre
    parent: str  # the segment whose markers carry the frame
    position: np.ndarray  # (3,) [m] in the static trial's coordinates
    sd: float  # [m] standard error of the fit (largest over directions)
    frames: int  # functional frames used
    markers: int  # child markers used
    swing_deg: float  # [deg] the child markers' swing in their least-moved direction (see MIN_SWING_DEG)
    axis: np.ndarray | None = None  # (3,) a hinge's unit axis in the static trial's coordinates; None: a ball joint


def marker_segments(model: Model) -> list[str]:
    """The segment each of ``model``'s markers sits on."""
    return [model.segment_names[model.dof_segment[link]] if link >= 0 else model.segment_names[0]
            for link in model.marker_link]


def rigid_transforms(ref: np.ndarray, frames: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Least-squares rigid motions (Kabsch) taking the reference points ``ref`` (K, 3) onto each
    frame's ``frames`` (F, K, 3): R (F, 3, 3), t (F, 3) with frames[f] ~ ref @ R[f].T + t[f], and
    the RMS residual per frame (F,) [m]."""
    c_ref = ref.mean(0)
    c = frames.mean(1)
    H = np.einsum("ki,fkj->fij", ref - c_ref, frames - c[:, None])
    U, _, Vt = np.linalg.svd(H)
    d = np.sign(np.linalg.det(np.einsum("fij,fjk->fik", U, Vt)))
    D = np.tile(np.eye(3), (len(frames), 1, 1))
    D[:, 2, 2] = d
    R = np.einsum("fji,fjk,fkl->fil", Vt, D, np.transpose(U, (0, 2, 1)))
    t = c - np.einsum("fij,j->fi", R, c_ref)
    res = frames - (np.einsum("fij,kj->fki", R, ref) + t[:, None])
    return R, t, np.sqrt((res ** 2).sum(2).mean(1))


def _sphere_system(points: list[np.ndarray], noise: list[np.ndarray] | None):
    """The multi-marker sphere fit's rows A, right-hand side y and normal equations M c = b, with
    the noise bias removed from M and b where ``noise`` is given (see :func:`sphere_centre`)."""
    rows, rhs = [], []
    M_bias, b_bias = np.zeros((3, 3)), np.zeros(3)
    for i, x in enumerate(points):
        mean = x.mean(0)
        s = (x ** 2).sum(1)
        rows.append(2.0 * (x - mean))
        rhs.append(s - s.mean())
        if noise is not None:
            M_bias += 4.0 * len(x) * noise[i]
            b_bias += 4.0 * len(x) * noise[i] @ mean
    A = np.concatenate(rows)
    y = np.concatenate(rhs)
    return A, y, A.T @ A - M_bias, A.T @ y - b_bias


def _residual_variance(A, y, c, points) -> float:
    # the algebraic residual is about 2 r_i times the geometric one; the covariance is that of c
    r = y - A @ c
    return float(r @ r) / max(len(y) - 3 - len(points), 1)


def sphere_centre(points: list[np.ndarray], noise: list[np.ndarray] | None = None) -> tuple[np.ndarray, float]:
    """The common centre of spheres that each marker's positions ``points[i]`` (F_i, 3) [m] lie on
    (radii free), and its standard error [m] (the largest over directions; inf where the points
    leave a direction undetermined).

    ``noise[i]`` (3, 3) [m^2], the covariance of marker i's position noise, removes the bias that
    noise puts into the least-squares sphere (it pulls the centre towards the markers, by about the
    noise variance over the spread of the positions; Halvorsen, J Biomech 36:999, 2003)."""
    A, y, M, b = _sphere_system(points, noise)
    w, V = np.linalg.eigh(M)
    if w[0] <= 1e-12 * max(w[-1], 1e-30):
        return np.full(3, np.nan), float("inf")
    c = V @ ((V.T @ b) / w)
    return c, float(np.sqrt(_residual_variance(A, y, c, points) / w[0]))


def hinge_axis(points: list[np.ndarray], noise: list[np.ndarray] | None = None) -> tuple[np.ndarray, np.ndarray, float]:
    """A hinge's axis from markers ``points[i]`` (F_i, 3) [m] turning about it on circles: the point
    of the axis level with the markers' centroid, the unit axis (the direction the sphere fit leaves
    undetermined), and the standard error [m] of the point across the axis (inf where the markers
    do not turn)."""
    A, y, M, b = _sphere_system(points, noise)
    w, V = np.linalg.eigh(M)
    if w[1] <= 1e-12 * max(w[-1], 1e-30):
        return np.full(3, np.nan), np.full(3, np.nan), float("inf")
    x0 = np.concatenate(points).mean(0)
    across = V[:, 1:]
    c = x0 + across @ ((across.T @ (b - M @ x0)) / w[1:])
    return c, V[:, 0], float(np.sqrt(_residual_variance(A, y, c, points) / w[1]))


def swing(points: list[np.ndarray], centre: np.ndarray) -> tuple[float, float, float]:
    """How markers ``points[i]`` (F_i, 3) [m] move about ``centre`` (3,), each a median over the
    markers: the 1st-99th percentile range [deg] of their direction in the direction it varies
    least (across the mean direction), their distance from the centre [m] and its standard
    deviation over the frames [m]."""
    ranges, radii, spreads = [], [], []
    for x in points:
        u = x - centre
        r = np.linalg.norm(u, axis=1)
        u = u / r[:, None]
        _, V = np.linalg.eigh(np.cov(u.T))
        minor = u @ V[:, 1]  # unit vectors vary least along their mean (V[:, 0]); V[:, 2] is the main swing
        ranges.append(np.degrees(np.arcsin(np.clip(np.percentile(minor, 99), -1, 1))
                                 - np.arcsin(np.clip(np.percentile(minor, 1), -1, 1))))
        radii.append(np.median(r))
        spreads.append(np.std(r))
    return float(np.median(ranges)), float(np.median(radii)), float(np.median(spreads))


def hinge_swing(points: list[np.ndarray], point: np.ndarray, axis: np.ndarray) -> tuple[float, float, float]:
    """As :func:`swing` for a hinge through ``point`` along ``axis``: the 1st-99th percentile range
    [deg] of the markers' angle about the axis, their distance from it [m] and its standard
    deviation over the frames [m] (medians over the markers)."""
    e1 = np.linalg.svd(np.eye(3) - np.outer(axis, axis))[0][:, 0]
    e2 = np.cross(axis, e1)
    ranges, radii, spreads = [], [], []
    for x in points:
        d = x - point
        d = d - np.outer(d @ axis, axis)
        ang = np.arctan2(d @ e2, d @ e1)
        ang = np.angle(np.exp(1j * (ang - np.angle(np.exp(1j * ang).mean()))))  # about the mean angle
        r = np.linalg.norm(d, axis=1)
        ranges.append(np.degrees(np.percentile(ang, 99) - np.percentile(ang, 1)))
        radii.append(np.median(r))
        spreads.append(np.std(r))
    return float(np.median(ranges)), float(np.median(radii)), float(np.median(spreads))


def position_noise(x: np.ndarray) -> np.ndarray:
    """(3, 3) [m^2] covariance of the white noise on a smooth trajectory x (F, 3): from its fourth
    differences, in which a motion slow against the frame rate vanishes and white noise keeps
    70 times its variance."""
    d4 = x[4:] - 4 * x[3:-1] + 6 * x[2:-2] - 4 * x[1:-3] + x[:-4]
    d4 = d4[np.all(np.isfinite(d4), axis=1)]
    return d4.T @ d4 / (70.0 * max(len(d4), 1))


def functional_centres(model: Model, static: MarkerData, functional: MarkerData,
                       min_swing_deg: float = MIN_SWING_DEG) -> list[JointCentre]:
    """Centres of the ball joints and hinges the functional trial moves (see the module
    docstring), in the coordinates of ``static`` (whose mean marker positions define each
    parent's frame)."""
    segs = marker_segments(model)
    out = []
    for si, name in enumerate(model.segment_names):
        pi = int(model.segment_parent[si])
        link = int(model.segment_link[si])
        hinge = link >= 0 and model.dof_type[link] == HINGE and np.count_nonzero(model.dof_segment == si) == 1
        if pi < 0 or link < 0 or not (model.dof_type[link] == BALL or hinge):
            continue
        parent = model.segment_names[pi]
        pm = [m for m, s in zip(model.marker_names, segs) if s == parent and m in static.labels and m in functional.labels]
        cm = [m for m, s in zip(model.marker_names, segs) if s == name and m in static.labels and m in functional.labels]
        if len(pm) < 3 or not cm:
            continue
        with np.errstate(invalid="ignore"):
            ref = np.nanmean(static.xyz[:, static.index(pm)], axis=0)
        if not np.all(np.isfinite(ref)) or np.linalg.matrix_rank(ref - ref.mean(0), tol=1e-3) < 2:
            continue
        P = functional.xyz[:, functional.index(pm)]
        ok = np.all(np.isfinite(P), axis=(1, 2))
        if ok.sum() < MIN_FRAMES:
            continue
        R, t, _ = rigid_transforms(ref, P[ok])
        C = functional.xyz[ok][:, functional.index(cm)]
        local = np.einsum("fji,fkj->fki", R, C - t[:, None])  # R^T (x - t): in the static parent frame
        tracks = [local[:, k] for k in range(len(cm)) if np.isfinite(local[:, k]).all(1).sum() >= MIN_FRAMES]
        if not tracks:
            continue
        noise = [position_noise(x) for x in tracks]
        points = [x[np.isfinite(x).all(1)] for x in tracks]
        if hinge:
            c, axis, sd = hinge_axis(points, noise)
            swing_deg, radius, radius_sd = hinge_swing(points, c, axis) if np.isfinite(sd) else (0.0, 0.0, np.inf)
        else:
            (c, sd), axis = sphere_centre(points, noise), None
            swing_deg, radius, radius_sd = swing(points, c) if np.isfinite(sd) else (0.0, 0.0, np.inf)
        why = (f"standard error {1e3 * sd:.0f} mm > {1e3 * MAX_CENTRE_SD:.0f} mm" if not sd <= MAX_CENTRE_SD else
               f"swing {swing_deg:.0f} deg < {min_swing_deg:.0f} deg" if swing_deg < min_swing_deg else
               f"centre {1e3 * radius:.0f} mm from its markers < {1e3 * MIN_RADIUS:.0f} mm" if radius < MIN_RADIUS else
               f"distances from the centre vary by {1e3 * radius_sd:.0f} mm > {1e3 * MAX_RADIUS_SD:.0f} mm"
               if radius_sd > MAX_RADIUS_SD else "")
        if why:
            log.info("functional trial %s: no centre for the %s-%s joint (%s): left to the static fit",
                     functional.source, parent, name, why)
            continue
        out.append(JointCentre(name, parent, c, sd, int(ok.sum()), len(points), swing_deg, axis))
        log.info("functional trial %s: %s-%s joint %s from %d frames and %d markers swinging %.0f deg, standard "
                 "error %.1f mm", functional.source, parent, name, "axis" if hinge else "centre", int(ok.sum()),
                 len(points), swing_deg, 1e3 * sd)
    return out


def with_centres(model: Model, static: MarkerData, centres: list[JointCentre]) -> tuple[Model, MarkerData, list[str]]:
    """``model`` and ``static`` with each centre as a marker at its child segment's origin (offset
    0, spread its standard error, at least ``MIN_CENTRE_SD``), and the names given to them. A
    hinge gets two, its centre and a point ``AXIS_POINT`` along its axis, both free along the
    joint's axis in the child's frame (``AXIS_SD``): the fit then holds that axis on the fitted line,
    which places the joint across the axis and turns both segments about their long axes."""
    names, links, spreads, points = [], [], [], []
    for c in centres:
        link = int(model.segment_link[model.segment_names.index(c.segment)])
        sd = np.full(3, max(c.sd, MIN_CENTRE_SD))
        on_line = [("centre", c.position)]
        if c.axis is not None:
            sd[int(np.argmax(np.abs(model.dof_axis[link])))] = AXIS_SD
            on_line.append(("axis", c.position + AXIS_POINT * c.axis))
        for what, x in on_line:
            names.append(f"functional {what} {c.parent}-{c.segment}")
            links.append(link)
            spreads.append(sd)
            points.append(x)
    if not names:
        return model, static, names
    sd0 = model.marker_offset_sd if model.marker_offset_sd.shape == (model.nmarkers, 3) else np.full((model.nmarkers, 3), np.nan)
    m = replace(model, marker_names=list(model.marker_names) + names,
                marker_link=np.concatenate([model.marker_link, np.array(links, model.marker_link.dtype)]),
                marker_offset=np.concatenate([model.marker_offset, np.zeros((len(names), 3))]),
                marker_offset_sd=np.concatenate([sd0, np.array(spreads)]))
    xyz = np.concatenate([static.xyz, np.broadcast_to(np.array(points), (static.nframes, len(names), 3))], axis=1)
    return m, replace(static, labels=list(static.labels) + names, xyz=xyz), names
