"""Batch assembly (trial grid), the stepping loop, recording."""

from .reconstruct import Reconstruction, Result, SimSettings, Trial, reconstruct

__all__ = ["Reconstruction", "Result", "SimSettings", "Trial", "reconstruct"]
