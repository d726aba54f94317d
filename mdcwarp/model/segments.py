"""Segment geometry and inertia of the default human: de Leva (1996) lengths, centres of mass
and radii of gyration scaled by stature and body mass, joint-centre offsets, and the shoulder
girdle that de Leva counts in the trunk. Host side, float64; used by :func:`.human.build_human`."""

from __future__ import annotations

import numpy as np

from .anthropometry import deleva
from .skeleton import HUMAN_SEGMENTS

__all__ = ["segment_factor", "segment_frames", "segment_inertia", "GIRDLE_MASS_FRACTION"]


def segment_factor(scale: dict, seg: str) -> float:
    """Length factor of segment ``seg`` in ``segment_scale``: its own, its group's, else 1 (the
    clavicles, which de Leva counts in the trunk, follow the torso)."""
    group = seg[:-2] if seg.endswith(("_l", "_r")) else seg
    default = float(scale.get("torso", 1.0)) if group == "clavicle" else 1.0
    return float(scale.get(seg, scale.get(group, default)))


def segment_frames(H: float, sex: str, scale: dict[str, float]):
    """Per-segment origin offsets (parent frame), CoM, principal inertia factors and lengths."""
    t = deleva(sex)

    def s(seg: str) -> float:
        return segment_factor(scale, seg)

    hip_half = 0.052 * H * s("pelvis")
    sh_half = 0.090 * H * s("torso")
    sh_drop = (t["trunk"].length - t["trunk3"].length) * H * s("torso")  # MIDS below SUPR
    # sternoclavicular joint: beside the midline, in front of and a little above the shoulder
    # centre; the clavicle runs from it back and out to the glenohumeral centre
    sc = {side: np.array([0.025, sign * 0.015, 0.010]) * H for side, sign in (("r", -1.0), ("l", 1.0))}
    L = {}
    for seg in [x.name for x in HUMAN_SEGMENTS]:
        g = seg[:-2] if seg.endswith(("_l", "_r")) else seg
        if g == "clavicle":
            continue
        row = {"pelvis": ("lower_trunk",), "torso": ("upper_trunk", "middle_trunk"), "head": ("head2",)}.get(g, (g,))
        L[seg] = sum(t[r].length for r in row) * H * s(seg)
    clav = {}
    for side, sign in (("r", -1.0), ("l", 1.0)):
        gh = np.array([0.0, sign * sh_half, L["torso"] - sh_drop])  # glenohumeral centre, torso frame
        sc_pos = np.array([sc[side][0] * s(f"clavicle_{side}"), sc[side][1] * s("torso"), gh[2] + sc[side][2] * s("torso")])
        clav[side] = (sc_pos, (gh - sc_pos) * s(f"clavicle_{side}") / s("torso"))
        L[f"clavicle_{side}"] = float(np.linalg.norm(clav[side][1]))
    origin = {}
    for seg in HUMAN_SEGMENTS:
        n = seg.name
        if seg.parent is None:
            origin[n] = np.zeros(3)
        elif n == "torso":
            origin[n] = np.array([0.0, 0.0, L["pelvis"]])
        elif n == "head":
            origin[n] = np.array([0.0, 0.0, L["torso"]])
        elif n.startswith("clavicle"):
            origin[n] = clav[seg.side][0]
        elif n.startswith("upper_arm"):
            origin[n] = clav[seg.side][1]
        elif n.startswith("thigh"):
            sign = 1.0 if seg.side == "l" else -1.0
            origin[n] = np.array([0.0, sign * hip_half, 0.0])
        else:  # distal segment: at the parent's distal end, straight down
            origin[n] = np.array([0.0, 0.0, -L[seg.parent]])
    # ankle height: what de Leva's stacked lengths leave of the stature (about 0.06 H), scaled with the foot
    stack = sum(t[r].length for r in ("thigh", "shank", "lower_trunk", "upper_trunk", "middle_trunk", "head2"))
    ankle_h = (1.0 - stack) * H * s("foot")
    return L, origin, ankle_h


GIRDLE_MASS_FRACTION = 0.0115
"""Mass of one shoulder girdle (clavicle and scapula) as a fraction of body mass: 0.16 + 0.70 kg,
the clavicle and scapula of the OpenSim upper-limb model of Holzbaur et al. (Ann. Biomed. Eng.
33(6), 2005), taken for a 75 kg body (an assumption: that model gives no body mass). de Leva
counts this mass in the trunk, so the torso gives it up."""


def segment_inertia(seg: str, L: dict, ankle_h: float, sex: str, M: float, origin: dict):
    """Mass [kg], CoM [m] (segment frame), inertia about the CoM [kg m^2] (segment frame)."""
    t = deleva(sex)
    g = seg[:-2] if seg.endswith(("_l", "_r")) else seg
    if g == "clavicle":  # a thin rod from the sternoclavicular joint to the glenohumeral centre
        m = GIRDLE_MASS_FRACTION * M
        v = origin[f"upper_arm_{seg[-1]}"]
        u = v / np.linalg.norm(v)
        I = m * float(v @ v) / 12.0 * (np.eye(3) - np.outer(u, u)) + 1e-3 * m * float(v @ v) * np.outer(u, u)
        return m, 0.5 * v, I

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
        keep = 1.0 - 2.0 * GIRDLE_MASS_FRACTION * M / m  # the two shoulder girdles are their own segments
        return m * keep, c, I * keep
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
