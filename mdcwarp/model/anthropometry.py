"""Segment inertia parameters of de Leva (1996), Table 4.

Numbers (facts) from: de Leva P., "Adjustments to Zatsiorsky-Seluyanov's segment inertia parameters",
J. Biomech. 29(9):1223-1230, 1996 (as compiled in ``shared/data/anthropometry/deleva.md``).

All values are fractions:

- ``mass``: segment mass / body mass,
- ``com``: distance of the centre of mass from the segment's *origin* endpoint / segment length,
- ``rg``: radii of gyration about the CoM / segment length, ordered (sagittal, transverse,
  longitudinal), i.e. about the antero-posterior, medio-lateral and long axes,
- ``length``: mean segment length / stature (mean lengths 1741 mm male, 1735 mm female subjects).
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["SegmentParams", "DELEVA", "REFERENCE_STATURE", "REFERENCE_MASS", "deleva"]

REFERENCE_STATURE = {"male": 1.741, "female": 1.735}
"""Stature of de Leva's reference subjects [m]."""
REFERENCE_MASS = {"male": 73.0, "female": 61.9}
"""Body mass of de Leva's reference subjects [kg]."""


@dataclass(frozen=True)
class SegmentParams:
    """One row of de Leva's Table 4 for one sex (all fractions, see module docstring)."""

    endpoints: str
    mass: float
    com: float
    rg: tuple[float, float, float]
    length: float


# segment: endpoints, (mass M, F), (com M, F), (rg sag M, F), (rg trans M, F), (rg long M, F), (len/stature M, F)
_TABLE = {
    "head": ("VERT-MIDG", (0.0694, 0.0668), (0.5976, 0.5894), (0.362, 0.33), (0.376, 0.359), (0.312, 0.318), (0.1168, 0.1154)),
    "trunk": ("SUPR-MIDH", (0.4346, 0.4257), (0.4486, 0.4151), (0.372, 0.357), (0.347, 0.339), (0.191, 0.171), (0.3055, 0.3051)),
    "upper_trunk": ("SUPR-XYPH", (0.1596, 0.1545), (0.2999, 0.2077), (0.716, 0.746), (0.454, 0.502), (0.659, 0.718), (0.0980, 0.0821)),
    "middle_trunk": ("XYPH-OMPH", (0.1633, 0.1465), (0.4502, 0.4512), (0.482, 0.433), (0.383, 0.354), (0.468, 0.415), (0.1238, 0.1183)),
    "lower_trunk": ("OMPH-MIDH", (0.1117, 0.1247), (0.6115, 0.492), (0.615, 0.433), (0.551, 0.402), (0.587, 0.444), (0.0837, 0.1046)),
    "upper_arm": ("SJC-EJC", (0.0271, 0.0255), (0.5772, 0.5754), (0.285, 0.278), (0.269, 0.26), (0.158, 0.148), (0.1618, 0.1586)),
    "forearm": ("EJC-WJC", (0.0162, 0.0138), (0.4574, 0.4559), (0.276, 0.261), (0.265, 0.257), (0.121, 0.094), (0.1545, 0.1523)),
    "hand": ("WJC-MET3", (0.0061, 0.0056), (0.79, 0.7474), (0.628, 0.531), (0.513, 0.454), (0.401, 0.335), (0.0495, 0.0450)),
    "thigh": ("HJC-KJC", (0.1416, 0.1478), (0.4095, 0.3612), (0.329, 0.369), (0.329, 0.364), (0.149, 0.162), (0.2425, 0.2124)),
    "shank": ("KJC-AJC", (0.0433, 0.0481), (0.4395, 0.4352), (0.251, 0.267), (0.246, 0.263), (0.102, 0.092), (0.2529, 0.2528)),
    "foot": ("HEEL-TTIP", (0.0137, 0.0129), (0.4415, 0.4014), (0.257, 0.299), (0.245, 0.279), (0.124, 0.139), (0.1482, 0.1316)),
    "head2": ("VERT-CERV", (0.0694, 0.0668), (0.5002, 0.4841), (0.303, 0.271), (0.315, 0.295), (0.261, 0.261), (0.1395, 0.1405)),
    "trunk3": ("MIDS-MIDH", (0.4346, 0.4257), (0.431, 0.3782), (0.384, 0.379), (0.358, 0.361), (0.197, 0.182), (0.2961, 0.2870)),
}


def _rows(sex_index: int) -> dict[str, SegmentParams]:
    out = {}
    for name, (ends, m, c, rs, rt, rl, ln) in _TABLE.items():
        out[name] = SegmentParams(ends, m[sex_index], c[sex_index], (rs[sex_index], rt[sex_index], rl[sex_index]), ln[sex_index])
    return out


DELEVA = {"male": _rows(0), "female": _rows(1)}
"""de Leva Table 4 by sex, then by segment name."""


def deleva(sex: str) -> dict[str, SegmentParams]:
    """Return de Leva's table for ``sex`` ('male' or 'female')."""
    try:
        return DELEVA[sex]
    except KeyError:
        raise ValueError(f"unknown sex {sex!r}: use 'male' or 'female'") from None
