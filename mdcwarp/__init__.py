"""mdcwarp: human motion reconstruction by direct marker control, batched in Warp.

Public API (everything else is internal):

- model: :func:`build_human`, :class:`Model`, :func:`load_markerset`, :func:`to_mjcf`
- data: :class:`MarkerData`, :func:`tai_chi`, :func:`read_markers`
- dynamics: :class:`Dynamics`
- control: :class:`TaskSpec`, :class:`ControllerSettings`
- simulation: :class:`Reconstruction`, :class:`Trial`, :class:`SimSettings`, :class:`Result`,
  :class:`InverseKinematics` (baseline)
- results: :func:`write_result`, :func:`read_result`, :class:`ResultWriter`
"""

__version__ = "0.1.0"

from .control import ControllerSettings, TaskSpec
from .data import MarkerData, read_markers, tai_chi
from .dynamics import Dynamics
from .io import ResultWriter, read_result, write_result
from .model import Model, build_human, load_markerset, to_mjcf
from .sim import Reconstruction, Result, SimSettings, Trial
from .sim.ik import IKSettings, InverseKinematics

__all__ = [
    "build_human", "Model", "load_markerset", "to_mjcf", "MarkerData", "tai_chi", "read_markers", "Dynamics",
    "TaskSpec", "ControllerSettings", "Reconstruction", "Trial", "SimSettings", "Result", "InverseKinematics",
    "IKSettings", "write_result", "read_result", "ResultWriter", "__version__",
]
