"""Human model: skeleton tree, de Leva anthropometric scaling, marker sets, MJCF export (host data only)."""

from .human import PAPER_MARKERS, SEGMENT_GROUPS, MarkerSet, Model, build_human, load_markerset
from .mjcf import to_mjcf

__all__ = ["Model", "MarkerSet", "build_human", "load_markerset", "to_mjcf", "SEGMENT_GROUPS", "PAPER_MARKERS"]
