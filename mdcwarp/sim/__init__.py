"""The step: batch assembly (trials, settings, device arrays), the launch plan, the run loop."""

from ..result import Result
from .kernels import SPLIT_KERNELS
from .plan import LaunchPlan, native_key
from .reconstruct import Reconstruction, reconstruct
from .settings import SimSettings, Trial

__all__ = ["Reconstruction", "Result", "SimSettings", "Trial", "reconstruct", "LaunchPlan", "native_key",
           "SPLIT_KERNELS"]
