"""mdcwarp: human motion reconstruction by direct marker control, batched in Warp.

Public API (everything else is internal):

- model: :func:`build_human`, :class:`Model`, :func:`load_markerset`, :func:`to_mjcf`
- data: :class:`MarkerData`, :func:`read_markers`
- dynamics: :class:`Dynamics`
- control: :class:`TaskSpec`, :class:`ControllerSettings`
- fit: :func:`tai_chi` (synthetic ground truth), :func:`fit_subject`
- simulation: :class:`Reconstruction`, :class:`Trial`, :class:`SimSettings`, :class:`Result`
- baselines: :class:`InverseKinematics`, :class:`IKSettings`
- results: :func:`write_result`, :func:`read_result`, :class:`ResultWriter`
"""

__version__ = "0.1.0"

from .baselines import IKSettings, InverseKinematics
from .control import ControllerSettings, TaskSpec
from .data import MarkerData, read_markers
from .dynamics import Dynamics
from .fit import fit_subject, tai_chi
from .io import ResultWriter, read_result, write_result
from .model import Model, build_human, load_markerset, to_mjcf
from .result import Result
from .sim import Reconstruction, SimSettings, Trial

__all__ = [
    "build_human", "Model", "load_markerset", "to_mjcf", "MarkerData", "tai_chi", "read_markers", "Dynamics",
    "TaskSpec", "ControllerSettings", "Reconstruction", "Trial", "SimSettings", "Result", "InverseKinematics",
    "IKSettings", "write_result", "read_result", "ResultWriter", "fit_subject", "__version__",
]
