"""Marker tasks and the prioritized operational-space controller (kernels in control.kernels)."""

from .tasks import PAPER_LEVELS, ControllerSettings, TaskSpec, pack_tasks

__all__ = ["TaskSpec", "ControllerSettings", "PAPER_LEVELS", "pack_tasks"]
