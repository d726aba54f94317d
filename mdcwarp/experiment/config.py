"""Structured Hydra schemas (dataclasses in the ConfigStore).

``register_configs()`` stores ``track_schema`` and one schema per config group; ``conf/track.yaml``
lists ``track_schema`` first in its defaults, so every group file is merged into a typed node and a
mistyped key or a value of the wrong type fails at start-up with Hydra's own message.
``settings_from_config`` turns the solver group into the library's settings, and
``check_solver_settings`` checks them before a job reads any data.
"""

from __future__ import annotations

import re
from dataclasses import asdict, dataclass, field, fields
from typing import Any, Optional

from ..baselines.ik import IKSettings
from ..control.tasks import ControllerSettings, TaskSpec
from ..model.anthropometry import REFERENCE_MASS, REFERENCE_STATURE
from ..sim.settings import SimSettings

__all__ = ["ModelConf", "MarkersConf", "GainsConf", "DataConf", "SolverConf", "SweepConf", "TrackConf", "MarkersetConf",
           "register_configs", "settings_from_config", "check_solver_settings"]


@dataclass
class ModelConf:
    stature: float = REFERENCE_STATURE["male"]  # [m]
    mass: float = REFERENCE_MASS["male"]  # [kg]
    sex: str = "male"
    root: str = "floating"
    markerset: str = "cmu41"
    segment_scale: dict[str, float] = field(default_factory=dict)


@dataclass
class MarkersConf:
    levels: list[list[str]] = field(default_factory=lambda: [["RSHO", "LWRA"], ["LELB", "RWRA"]])


@dataclass
class GainsConf:
    """Defaults are TaskSpec's."""

    kp: Any = TaskSpec.kp  # [1/s^2] one value or one per level
    kv: Any = TaskSpec.kv  # [1/s]
    posture_kp: float = TaskSpec.posture_kp
    posture_kv: float = TaskSpec.posture_kv


@dataclass
class DataConf:
    kind: str = "tai_chi"  # tai_chi | rom | c3d | trc
    duration: float = 20.0
    rate: float = 60.0
    period: float = 8.0
    noise_mm: float = 0.0
    gaps: int = 0
    gap_length: float = 0.3
    seed: int = 0
    gen_scale: float = 1.0
    path: Optional[str] = None  # noqa: UP045  marker file (c3d / trc); OmegaConf needs typing.Optional
    up: Optional[str] = None  # noqa: UP045  vertical axis of the file (default: y for TRC, from C3D)
    first_frame: int = 0
    last_frame: Optional[int] = None  # noqa: UP045
    paths: Any = None  # several recordings in one job: files, glob patterns or entries (mdcwarp.experiment.recordings)
    static: Any = None  # static trial for scaling (default: the first frames); with data.paths also several, matched by folder
    functional: Optional[str] = None  # noqa: UP045  functional trial (hip, trunk, head circles, knee bends): joint centres and knee axes for the subject fit
    scale: bool = True  # estimate the subject's scaling and register the markers before tracking
    opensim_model: Optional[str] = None  # noqa: UP045  .osim model for OpenSim's IK in the comparison
    drop_outliers: bool = True  # file data: samples that break their segment's marker distances (swaps, ghosts) become gaps
    feet_flat: bool = True  # the static frames stand with the feet flat: the feet are levelled there (ankle angle 0 = foot flat under a vertical shank)
    standing: bool = True  # data.static stands upright: the subject fit leans its trunk, hips and knees toward upright (false for a seated or lying static trial)
    register: str = "auto"  # offsets from: static (the static trial only) | motion (then re-registered on the motion's first second) | auto (static when data.static is given)


@dataclass
class SolverConf:
    """Defaults are SimSettings', ControllerSettings' and (iterations, ik_damping) IKSettings'."""

    name: str = "dmc"
    dt: float = SimSettings.dt
    settle: float = SimSettings.settle
    chunk: int = SimSettings.chunk
    cutoff_hz: Optional[float] = SimSettings.cutoff_hz  # noqa: UP045
    max_gap: float = SimSettings.max_gap
    vmax: float = ControllerSettings.vmax
    sr_eps: float = ControllerSettings.sr_eps
    sr_damp: float = ControllerSettings.sr_damp
    sr_threshold: float = ControllerSettings.sr_threshold
    amax: Optional[float] = ControllerSettings.amax  # noqa: UP045
    lever: Optional[float] = ControllerSettings.lever  # noqa: UP045  [m/rad] null: from the data's noise
    posture_metric: str = ControllerSettings.posture_metric
    joint_limits: str = ControllerSettings.joint_limits  # none | forearm | limbs | all (true / false: all / none)
    qd_limit: Optional[float] = SimSettings.qd_limit  # noqa: UP045
    divergence_factor: float = SimSettings.divergence_factor
    max_reseats: int = SimSettings.max_reseats
    init: str = SimSettings.init
    nominal: str = SimSettings.nominal
    kernel_code: str = SimSettings.kernel_code
    fast_math: bool = SimSettings.fast_math  # GPU step with CUDA fast math
    trial_pad: int = SimSettings.trial_pad  # [trials] GPU: padding of the trial-minor scratch rows
    threads: Optional[int] = SimSettings.threads  # noqa: UP045  CPU threads over the trial axis (null: every available core; a multirun's jobs share them)
    iterations: int = IKSettings.iters  # IK baseline: Gauss-Newton iterations per frame
    ik_damping: float = IKSettings.damping


@dataclass
class SweepConf:
    """Values swept inside one job (their cartesian product becomes the trial axis)."""

    kp: Optional[list[float]] = None  # noqa: UP045  [1/s^2], every level
    kv: Optional[list[float]] = None  # noqa: UP045  [1/s]
    kv_ratio: Optional[list[float]] = None  # noqa: UP045  kv = ratio * sqrt(kp) (2 = critical damping)
    posture_kp: Optional[list[float]] = None  # noqa: UP045
    posture_kv: Optional[list[float]] = None  # noqa: UP045
    orderings: Optional[str] = None  # noqa: UP045  'permutations': every order of markers.levels
    groupings: Optional[str] = None  # noqa: UP045  'ordered_partitions': every grouping+order of the markers
    alternatives: Optional[list[list[list[str]]]] = None  # noqa: UP045  explicit hierarchies
    stature_scale: Optional[list[float]] = None  # noqa: UP045  global scale of the reconstruction model
    segment_scale: Optional[dict[str, list[float]]] = None  # noqa: UP045  per-segment length factors
    seeds: Optional[list[int]] = None  # noqa: UP045  noise/gap seeds of synthetic data


@dataclass
class TrackConf:
    model: ModelConf = field(default_factory=ModelConf)
    markers: MarkersConf = field(default_factory=MarkersConf)
    gains: GainsConf = field(default_factory=GainsConf)
    data: DataConf = field(default_factory=DataConf)
    solver: SolverConf = field(default_factory=SolverConf)
    sweep: SweepConf = field(default_factory=SweepConf)
    device: str = "auto"  # auto: a GPU when present for batches of >= 32 trials per CPU thread (mdcwarp._warp.GPU_TRIALS_PER_CORE), else the CPU | cpu | cuda[:N]
    dtype: str = "float32"
    plots: bool = True
    plot_trial: int = 0
    animate: bool = False
    animate_fps: float = 15.0
    results: str = "results.h5"
    stream: str = "auto"  # stream recorded frames to the file chunk by chunk: auto (when > 2 GiB) | true | false


@dataclass
class MarkersetConf:
    """experiments/markerset.py: fit a marker set's offsets (and the subject) to a static trial."""

    model: ModelConf = field(default_factory=ModelConf)
    data: DataConf = field(default_factory=DataConf)
    out: Optional[str] = None  # noqa: UP045  the fitted set's YAML (default: <set name>_fitted.yaml in the output folder)
    name: Optional[str] = None  # noqa: UP045  the fitted set's name (default: <set name>_fitted)


def register_configs() -> None:
    """Put the schemas into Hydra's ConfigStore (idempotent)."""
    from pathlib import Path

    from hydra.core.config_store import ConfigStore
    from omegaconf import OmegaConf

    if not OmegaConf.has_resolver("mdcwarp_root"):  # ${mdcwarp_root:} = the project folder (data paths)
        OmegaConf.register_new_resolver("mdcwarp_root", lambda: str(Path(__file__).resolve().parents[2]))
    cs = ConfigStore.instance()
    cs.store(name="track_schema", node=TrackConf)
    cs.store(name="markerset_schema", node=MarkersetConf)
    for group, node in (("model", ModelConf), ("markers", MarkersConf), ("gains", GainsConf), ("data", DataConf),
                        ("solver", SolverConf), ("sweep", SweepConf)):
        cs.store(group=group, name="schema", node=node)


def _pick(cls, values: dict):
    """An instance of dataclass ``cls`` from the entries of ``values`` it has fields for."""
    names = {f.name for f in fields(cls)}
    return cls(**{k: v for k, v in values.items() if k in names})


def settings_from_config(sc: SolverConf) -> tuple[SimSettings, ControllerSettings]:
    """Solver config group -> (SimSettings, ControllerSettings)."""
    values = asdict(sc)
    return _pick(SimSettings, values), _pick(ControllerSettings, values)


def check_solver_settings(sc: SolverConf) -> None:
    """Check the direct-marker-control settings before any data is read, and name a bad one as the
    job spells it (``solver.<name>``; the library's messages say ``sim.`` or ``controller.``)."""
    if sc.name != "dmc":
        return
    sim, ctrl = settings_from_config(sc)
    try:
        sim.validate()
        ctrl.validate()
    except ValueError as e:
        raise ValueError(re.sub(r"^(sim|controller)\.", "solver.", str(e))) from None
