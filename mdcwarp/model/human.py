"""The anthropometrically scaled human model (host side, float64 numpy arrays).

A :class:`Model` is a kinematic tree of single-DoF *links*: each anatomical joint of
:mod:`mdcwarp.model.skeleton` becomes a chain of 1-3 links sharing one origin; the last link of
a chain carries the segment's mass. Shapes below use ``n`` = number of DoFs (32 with a fixed
pelvis, 38 with a floating one), ``nseg`` = 15 segments, ``M`` = number of markers.

Geometry and inertia follow de Leva (1996) scaled by stature and body mass, with optional
per-segment length factors (``segment_scale``), so sweeps can vary limb lengths.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from importlib import resources

import numpy as np
import yaml

from .anthropometry import REFERENCE_MASS, REFERENCE_STATURE, deleva
from .skeleton import HINGE, HUMAN_SEGMENTS, ROOT_FLOATING, SLIDE

__all__ = ["Model", "MarkerSet", "build_human", "load_markerset", "SEGMENT_GROUPS", "PAPER_MARKERS"]

SEGMENT_GROUPS = ("pelvis", "torso", "head", "upper_arm", "forearm", "hand", "thigh", "shank", "foot")
"""Keys accepted by ``segment_scale``; ``upper_arm`` scales both sides, ``upper_arm_r`` one side."""

PAPER_MARKERS = ("RSHO", "LWRA", "LELB", "RWRA")
"""The four markers controlled in Demircan et al.: level 1 {RSHO, LWRA}, level 2 {LELB, RWRA}."""


@dataclass
class MarkerSet:
    """Marker placements: label -> (segment name, offset [m] in the segment frame at the reference stature)."""

    name: str
    reference_stature: float
    labels: list[str]
    segments: list[str]
    offsets: np.ndarray  # (M, 3) [m]


def load_markerset(name_or_path: str = "cmu41") -> MarkerSet:
    """Load a marker-set YAML file, by bundled name (``cmu41``) or by path."""
    if name_or_path.endswith((".yaml", ".yml")):
        with open(name_or_path) as f:
            doc = yaml.safe_load(f)
    else:
        try:
            text = resources.files("mdcwarp.model").joinpath(f"markersets/{name_or_path}.yaml").read_text()
        except FileNotFoundError:
            raise ValueError(f"unknown marker set {name_or_path!r}: bundled sets are cmu41, delaware; or pass a .yaml path") from None
        doc = yaml.safe_load(text)
    labels, segs, offs = [], [], []
    for label, spec in doc["markers"].items():
        labels.append(str(label))
        segs.append(spec["segment"])
        offs.append([float(v) for v in spec["offset"]])
    return MarkerSet(doc.get("name", name_or_path), float(doc.get("reference_stature", 1.741)), labels, segs, np.asarray(offs, float))


@dataclass
class Model:
    """A scaled human. All arrays float64 (host); :mod:`mdcwarp.dynamics` uploads them.

    Attributes (``n`` DoFs, ``nseg`` segments, ``M`` markers):
        dof_names: (n,) DoF names.
        dof_type: (n,) int, 0 hinge [rad], 1 slide [m].
        dof_axis: (n, 3) unit axis in the link frame.
        dof_parent: (n,) int, parent link index (-1: world).
        dof_pos: (n, 3) [m] link origin in the parent link frame at q = 0.
        dof_segment: (n,) int, segment the link belongs to.
        q_lower, q_upper: (n,) joint limits [rad or m] (+-inf for the floating root).
        link_mass: (n,) [kg] (non-zero on the last link of each segment).
        link_com: (n, 3) [m] CoM in the link frame.
        link_inertia: (n, 3, 3) [kg m^2] inertia about the CoM in the link frame.
        segment_names: (nseg,) names; segment_link: (nseg,) int, link that carries the segment frame.
        segment_length: (nseg,) [m] characteristic length (de Leva endpoints).
        marker_names: (M,) labels; marker_link: (M,) int (-1: on the fixed base);
        marker_offset: (M, 3) [m] in the link frame (world frame for the fixed base).
        root: 'fixed' or 'floating'; stature [m]; body_mass [kg]; sex; segment_scale (dict).
    """

    dof_names: list[str]
    dof_type: np.ndarray
    dof_axis: np.ndarray
    dof_parent: np.ndarray
    dof_pos: np.ndarray
    dof_segment: np.ndarray
    q_lower: np.ndarray
    q_upper: np.ndarray
    link_mass: np.ndarray
    link_com: np.ndarray
    link_inertia: np.ndarray
    segment_names: list[str]
    segment_link: np.ndarray
    segment_parent: np.ndarray
    segment_length: np.ndarray
    marker_names: list[str]
    marker_link: np.ndarray
    marker_offset: np.ndarray
    root: str
    stature: float
    body_mass: float
    sex: str
    segment_scale: dict = field(default_factory=dict)
    root_height: float = 0.0  # [m] height of the pelvis origin (mid hip joint centres) at q = 0

    @property
    def n(self) -> int:
        """Number of DoFs."""
        return len(self.dof_names)

    @property
    def nmarkers(self) -> int:
        return len(self.marker_names)

    @property
    def total_mass(self) -> float:
        return float(self.link_mass.sum())

    def marker_index(self, labels) -> np.ndarray:
        """Indices of marker ``labels``; raises ValueError naming any unknown label."""
        lookup = {m: i for i, m in enumerate(self.marker_names)}
        missing = [m for m in labels if m not in lookup]
        if missing:
            raise ValueError(f"unknown marker(s) {missing}: the model's marker set has {self.marker_names}")
        return np.array([lookup[m] for m in labels], dtype=np.int32)

    def dof_index(self, names) -> np.ndarray:
        lookup = {m: i for i, m in enumerate(self.dof_names)}
        missing = [m for m in names if m not in lookup]
        if missing:
            raise ValueError(f"unknown DoF(s) {missing}: the model has {self.dof_names}")
        return np.array([lookup[m] for m in names], dtype=np.int32)

    @property
    def root_dofs(self) -> np.ndarray:
        """(n,) bool: the six floating-root coordinates (all False for a fixed root)."""
        return np.array([s == 0 and self.root == "floating" for s in self.dof_segment])

    def neutral_q(self) -> np.ndarray:
        """(n,) zero pose: upright, feet on the ground plane z = 0 (the root's offset holds the hip height)."""
        return np.zeros(self.n)

    def with_markers(self, markerset: MarkerSet) -> Model:
        """A copy carrying ``markerset`` (placed and scaled for this model)."""
        return _place_markers(self, markerset)


def _segment_frames(H: float, sex: str, scale: dict[str, float]):
    """Per-segment origin offsets (parent frame), CoM, principal inertia factors and lengths."""
    t = deleva(sex)

    def s(seg: str) -> float:
        group = seg[:-2] if seg.endswith(("_l", "_r")) else seg
        return float(scale.get(seg, scale.get(group, 1.0)))

    L = {}
    for seg in [x.name for x in HUMAN_SEGMENTS]:
        g = seg[:-2] if seg.endswith(("_l", "_r")) else seg
        row = {"pelvis": ("lower_trunk",), "torso": ("upper_trunk", "middle_trunk"), "head": ("head2",)}.get(g, (g,))
        L[seg] = sum(t[r].length for r in row) * H * s(seg)
    hip_half = 0.052 * H * s("pelvis")
    sh_half = 0.090 * H * s("torso")
    sh_drop = (t["trunk"].length - t["trunk3"].length) * H * s("torso")  # MIDS below SUPR
    origin = {}
    for seg in HUMAN_SEGMENTS:
        n = seg.name
        if seg.parent is None:
            origin[n] = np.zeros(3)
        elif n == "torso":
            origin[n] = np.array([0.0, 0.0, L["pelvis"]])
        elif n == "head":
            origin[n] = np.array([0.0, 0.0, L["torso"]])
        elif n.startswith("upper_arm"):
            sign = 1.0 if seg.side == "l" else -1.0
            origin[n] = np.array([0.0, sign * sh_half, L["torso"] - sh_drop])
        elif n.startswith("thigh"):
            sign = 1.0 if seg.side == "l" else -1.0
            origin[n] = np.array([0.0, sign * hip_half, 0.0])
        else:  # distal segment: at the parent's distal end, straight down
            origin[n] = np.array([0.0, 0.0, -L[seg.parent]])
    # ankle height: what de Leva's stacked lengths leave of the stature (about 0.06 H), scaled with the foot
    stack = sum(t[r].length for r in ("thigh", "shank", "lower_trunk", "upper_trunk", "middle_trunk", "head2"))
    ankle_h = (1.0 - stack) * H * s("foot")
    return L, origin, ankle_h


def _segment_inertia(seg: str, L: dict, ankle_h: float, sex: str, M: float):
    """Mass [kg], CoM [m] (segment frame), inertia about the CoM [kg m^2] (segment frame)."""
    t = deleva(sex)
    g = seg[:-2] if seg.endswith(("_l", "_r")) else seg

    def cyl(p, length, down=True):
        # principal moments about the CoM: x (sagittal/AP), y (transverse/ML), z (long axis)
        m = p.mass * M
        rx, ry, rz = (r * length for r in p.rg)
        return m, np.diag([m * rx * rx, m * ry * ry, m * rz * rz])

    if g == "torso":
        up, mid = t["upper_trunk"], t["middle_trunk"]
        lm, lu = mid.length / (mid.length + up.length) * L[seg], up.length / (mid.length + up.length) * L[seg]
        m1, I1 = cyl(mid, lm)
        c1 = np.array([0, 0, (1 - mid.com) * lm])  # XYPH-OMPH measured from XYPH (top)
        m2, I2 = cyl(up, lu)
        c2 = np.array([0, 0, lm + (1 - up.com) * lu])  # SUPR-XYPH measured from SUPR (top)
        m = m1 + m2
        c = (m1 * c1 + m2 * c2) / m
        I = I1 + I2
        for mi, ci in ((m1, c1), (m2, c2)):
            d = ci - c
            I = I + mi * (np.dot(d, d) * np.eye(3) - np.outer(d, d))
        return m, c, I
    if g == "pelvis":
        p = t["lower_trunk"]  # OMPH-MIDH, origin OMPH (top)
        m, I = cyl(p, L[seg])
        return m, np.array([0, 0, (1 - p.com) * L[seg]]), I
    if g == "head":
        p = t["head2"]  # VERT-CERV, origin VERT (top)
        m, I = cyl(p, L[seg])
        return m, np.array([0, 0, (1 - p.com) * L[seg]]), I
    if g == "foot":
        p = t["foot"]  # HEEL-TTIP, long axis horizontal (x)
        m = p.mass * M
        rs, rt, rl = (r * L[seg] for r in p.rg)
        I = np.diag([m * rl * rl, m * rt * rt, m * rs * rs])
        heel_x = -0.25 * L[seg]
        return m, np.array([heel_x + p.com * L[seg], 0, -0.5 * ankle_h]), I
    p = t[g]  # long segments hanging down from the proximal joint
    m, I = cyl(p, L[seg])
    return m, np.array([0, 0, -p.com * L[seg]]), I


def build_human(
    stature: float = REFERENCE_STATURE["male"],
    mass: float = REFERENCE_MASS["male"],
    sex: str = "male",
    root: str = "floating",
    segment_scale: dict[str, float] | None = None,
    markerset: str | MarkerSet | None = "cmu41",
) -> Model:
    """Build the default human scaled to ``stature`` [m] and body ``mass`` [kg].

    Args:
        stature: standing height [m], > 0.
        mass: body mass [kg], > 0 (segment masses are de Leva fractions of it).
        sex: 'male' or 'female' (which de Leva column).
        root: 'floating' (6 pelvis coordinates: 3 slides then yaw, pitch, roll) or 'fixed'.
        segment_scale: optional length factors by segment group (``SEGMENT_GROUPS``) or by side
            (``thigh_l``); lengths, CoM positions and marker offsets of that segment scale with it.
        markerset: bundled name, path, :class:`MarkerSet`, or None for no markers.
    """
    if not np.isfinite(stature) or stature <= 0:
        raise ValueError(f"stature must be a positive length in metres, got {stature!r}")
    if not np.isfinite(mass) or mass <= 0:
        raise ValueError(f"body mass must be positive in kg, got {mass!r}")
    if root not in ("fixed", "floating"):
        raise ValueError(f"root must be 'fixed' or 'floating', got {root!r}")
    scale = dict(segment_scale or {})
    valid = set(SEGMENT_GROUPS) | {s.name for s in HUMAN_SEGMENTS}
    for k, v in scale.items():
        if k not in valid:
            raise ValueError(f"unknown segment {k!r} in segment_scale: use one of {sorted(valid)}")
        if not np.isfinite(v) or v <= 0:
            raise ValueError(f"segment_scale[{k!r}] must be a positive factor, got {v!r}")
    L, origin, ankle_h = _segment_frames(stature, sex, scale)
    hip_height = L["thigh_r"] + L["shank_r"] + ankle_h

    names, typ, axis, parent, pos, segid, lo, hi = [], [], [], [], [], [], [], []
    mass_l, com_l, inert_l = [], [], []
    seg_link, seg_parent, seg_len = [], [], []
    seg_index = {}
    base = np.array([0.0, 0.0, hip_height])  # pelvis origin (mid hip joint centres) in the zero pose
    for si, seg in enumerate(HUMAN_SEGMENTS):
        seg_index[seg.name] = si
        if seg.parent is None:
            joint = ROOT_FLOATING if root == "floating" else None
            plink, o = -1, base.copy()
        else:
            joint = seg.joint
            plink = int(seg_link[seg_index[seg.parent]])
            o = origin[seg.name] + (base if plink < 0 else 0.0)  # a fixed pelvis is the world frame shifted to `base`
        m, c, I = _segment_inertia(seg.name, L, ankle_h, sex, mass)
        for k, d in enumerate(joint.dofs if joint is not None else ()):
            names.append(d.name)
            typ.append(SLIDE if d.kind == SLIDE else HINGE)
            axis.append(np.asarray(d.axis, float))
            parent.append(plink)
            pos.append(o if k == 0 else np.zeros(3))
            segid.append(si)
            lo.append(d.lower)
            hi.append(d.upper)
            last = k == len(joint.dofs) - 1
            mass_l.append(m if last else 0.0)
            com_l.append(c if last else np.zeros(3))
            inert_l.append(I if last else np.zeros((3, 3)))
            plink = len(names) - 1
        seg_link.append(plink)  # -1: the segment is the (fixed) base
        seg_parent.append(-1 if seg.parent is None else seg_index[seg.parent])
        seg_len.append(L[seg.name])
    model = Model(
        dof_names=names,
        dof_type=np.array(typ, np.int32),
        dof_axis=np.array(axis),
        dof_parent=np.array(parent, np.int32),
        dof_pos=np.array(pos),
        dof_segment=np.array(segid, np.int32),
        q_lower=np.array(lo),
        q_upper=np.array(hi),
        link_mass=np.array(mass_l),
        link_com=np.array(com_l),
        link_inertia=np.array(inert_l),
        segment_names=[s.name for s in HUMAN_SEGMENTS],
        segment_link=np.array(seg_link, np.int32),
        segment_parent=np.array(seg_parent, np.int32),
        segment_length=np.array(seg_len),
        marker_names=[],
        marker_link=np.zeros(0, np.int32),
        marker_offset=np.zeros((0, 3)),
        root=root,
        stature=float(stature),
        body_mass=float(mass),
        sex=sex,
        segment_scale=scale,
        root_height=hip_height,
    )
    if markerset is not None:
        ms = load_markerset(markerset) if isinstance(markerset, str) else markerset
        model = _place_markers(model, ms)
    return model


def _place_markers(model: Model, ms: MarkerSet) -> Model:
    seg_index = {n: i for i, n in enumerate(model.segment_names)}
    links, offs = [], []
    for label, seg, off in zip(ms.labels, ms.segments, ms.offsets):
        if seg not in seg_index:
            raise ValueError(f"marker {label!r} is placed on segment {seg!r}, which the model lacks: segments are {model.segment_names}")
        si = seg_index[seg]
        group = seg[:-2] if seg.endswith(("_l", "_r")) else seg
        k = model.stature / ms.reference_stature * float(model.segment_scale.get(seg, model.segment_scale.get(group, 1.0)))
        links.append(model.segment_link[si])
        o = np.asarray(off) * k
        if model.segment_link[si] < 0:  # on the fixed base: store the world position
            o = o + np.array([0.0, 0.0, model.root_height])
        offs.append(o)
    if len(set(ms.labels)) != len(ms.labels):
        dup = sorted({x for x in ms.labels if ms.labels.count(x) > 1})
        raise ValueError(f"marker set {ms.name!r} repeats labels {dup}")
    return replace(model, marker_names=list(ms.labels), marker_link=np.array(links, np.int32), marker_offset=np.array(offs).reshape(-1, 3))
