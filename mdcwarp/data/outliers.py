"""Samples that break a rigid body: a marker swapped with a neighbour, relabelled or ghosted for a
few frames. The distances between markers on one segment stay nearly constant; a sample that moves
its marker far from its partners' usual distances is set missing, so the goals bridge it as a gap
instead of sending the model after it (a 10 cm jump of one pelvis marker spins a hip).

Each pair's tolerance comes from the pair's own spread over the recording (skin motion, a toe
marker on a rigid foot), so a segment that is not rigid in the data is left alone; the spread is
the 99th percentile, so a fault is found while it covers less than 1 % of the pair's frames."""

from __future__ import annotations

import logging
from dataclasses import dataclass, replace

import numpy as np

from .markerdata import MarkerData

__all__ = ["RIGID_FLOOR", "RIGID_SPREAD", "RigidOutliers", "rigid_outliers", "drop_rigid_outliers"]

log = logging.getLogger("mdcwarp")

RIGID_FLOOR = 0.025
"""[m] a pair's distance may move this far from its median at least before a sample is suspect."""
RIGID_SPREAD = 2.0
"""A pair's tolerance is at least this times the 99th percentile of its own distance changes."""
MIN_PAIR_FRAMES = 10
"""Pairs seen together in fewer frames have no reliable median distance and are not judged."""


@dataclass
class RigidOutliers:
    """What :func:`rigid_outliers` found: ``mask`` (F, M) bool, True where a sample breaks its
    segment; per marker label, the frames set missing."""

    mask: np.ndarray
    labels: list[str]

    @property
    def count(self) -> int:
        return int(self.mask.sum())

    def frames(self) -> dict[str, np.ndarray]:
        return {lb: np.flatnonzero(self.mask[:, i]) for i, lb in enumerate(self.labels) if self.mask[:, i].any()}

    def describe(self) -> str:
        """One line: each marker's count and frame span."""
        parts = [f"{lb} {len(fr)} (frames {fr[0]}-{fr[-1]})" for lb, fr in self.frames().items()]
        return ", ".join(parts)


def _pair_excess(xyz: np.ndarray, a: int, b: int, floor: float, spread: float) -> np.ndarray:
    """(F,) how far the distance of markers ``a`` and ``b`` is from its median, in units of the
    pair's tolerance (> 1: off; NaN where either is missing or the pair is seldom seen together)."""
    d = np.linalg.norm(xyz[:, a] - xyz[:, b], axis=1)
    if np.count_nonzero(np.isfinite(d)) < MIN_PAIR_FRAMES:
        return np.full(len(d), np.nan)
    e = np.abs(d - np.nanmedian(d))
    return e / max(floor, spread * float(np.nanpercentile(e, 99)))


def rigid_outliers(data: MarkerData, groups, floor: float = RIGID_FLOOR, spread: float = RIGID_SPREAD) -> RigidOutliers:
    """The samples of ``data`` that break the rigid bodies ``groups`` (lists of labels on one
    segment; groups of fewer than three present markers cannot say which marker is wrong and are
    skipped). In each frame where a pair is off, the marker in the most off pairs (then the
    farthest off) is taken as wrong and its pairs dropped, until no off pair is left."""
    xyz = data.xyz
    mask = np.zeros(xyz.shape[:2], bool)
    lookup = {m: i for i, m in enumerate(data.labels)}
    for group in groups:
        g = [lookup[m] for m in dict.fromkeys(group) if m in lookup]
        if len(g) < 3:
            continue
        pairs = [(i, j) for k, i in enumerate(g) for j in g[k + 1:]]
        excess = np.stack([_pair_excess(xyz, i, j, floor, spread) for i, j in pairs], axis=1)
        off = np.nan_to_num(excess, nan=0.0) > 1.0
        for f in np.flatnonzero(off.any(axis=1)):
            live = [k for k in range(len(pairs)) if np.isfinite(excess[f, k])]
            while True:
                count, depth = {}, {}
                for k in live:
                    if off[f, k]:
                        for m in pairs[k]:
                            count[m] = count.get(m, 0) + 1
                            depth[m] = depth.get(m, 0.0) + excess[f, k]
                if not count:
                    break
                worst = max(count, key=lambda m: (count[m], depth[m]))
                mask[f, worst] = True
                live = [k for k in live if worst not in pairs[k]]
    return RigidOutliers(mask=mask, labels=list(data.labels))


def drop_rigid_outliers(data: MarkerData, groups, floor: float = RIGID_FLOOR,
                        spread: float = RIGID_SPREAD) -> tuple[MarkerData, RigidOutliers]:
    """``data`` with the samples of :func:`rigid_outliers` set missing (NaN), and what was found;
    the finding is logged."""
    found = rigid_outliers(data, groups, floor, spread)
    if not found.count:
        return data, found
    xyz = data.xyz.copy()
    xyz[found.mask] = np.nan
    log.info("%s: %d sample(s) break their segment's marker distances (beyond %.0f mm and %.0fx the pair's own "
             "99th percentile) and are treated as gaps: %s", data.source or "marker data", found.count, 1e3 * floor,
             spread, found.describe())
    meta = {**data.meta, "rigid_outliers": found.count}
    return replace(data, xyz=xyz, meta=meta), found
