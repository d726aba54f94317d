"""What a batch is made of: the trials and the stepping settings (host data only)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..control.tasks import TaskSpec
from ..dynamics.batch import TRIAL_PAD
from ..types import KERNEL_CODES

__all__ = ["Trial", "SimSettings", "START_POSTURES", "NOMINAL_POSTURES"]

START_POSTURES = ("lsq", "lsq_controlled", "nominal")
NOMINAL_POSTURES = ("initial", "zero")


@dataclass
class Trial:
    """One trial of a batch: which model variant, which data item, which hierarchy and gains.
    ``params`` holds the sweep coordinates of the trial (written to the results)."""

    tasks: TaskSpec = field(default_factory=TaskSpec)
    model: int = 0
    data: int = 0
    params: dict = field(default_factory=dict)


@dataclass
class SimSettings:
    """Stepping settings (every one is recorded with the results).

    Attributes:
        dt: target control step [s]; the step used divides the capture period exactly
            (1/60 s -> 17 steps of 0.980 ms for dt = 1 ms).
        settle: settle phase before t = 0 [s].
        chunk: capture frames recorded per launch (device memory for records scales with it).
        qd_limit: one joint speed bound for every DoF [rad/s | m/s] beyond which a trial has
            diverged; None (default): per DoF from the data's own marker speeds and the DoF's
            lever arm on its markers, times ``divergence_factor`` (``sim.recovery``).
        divergence_factor: safety factor of those bounds.
        max_reseats: a diverged trial is re-seated on the markers of the next frame and goes on,
            at most this many times; then it stays frozen (status 'diverged').
        cutoff_hz: low-pass cut-off of the goal trajectories [Hz]. None (default): from each data
            item's own noise, by residual analysis (``data.trajectory.residual_cutoff``), so that
            the goal's velocity and acceleration are ones a body can follow; 0: interpolate the
            samples unfiltered.
        max_gap: gaps up to this long [s] are spline-filled; longer ones drop their task rows.
        gravity: [m/s^2].
        init: start posture: 'lsq' (one-off least squares on every marker of the first frame),
            'lsq_controlled' (only the controlled markers) or 'nominal' (zero pose, root moved
            onto the controlled markers' centroid).
        nominal: target of the posture task: 'initial' (the start posture; all coordinates) or
            'zero' (the upright zero pose; the floating root only damped).
        kernel_code: how the step walks the skeleton in its tree solves (mass-matrix factor and
            solve, whitening, marker rows): 'native' compiles them for this skeleton (and the
            links that carry markers) as straight-line code and unrolls the support loops (one
            kernel build per skeleton; on a GPU the step then runs as a few kernels per control
            step, replayed from a CUDA graph); 'generic' walks the parent array at run time in one
            fused kernel (one build for every skeleton). 'auto' = 'native'. Same results to
            rounding. Throughput of both: ``benchmarks/README.md``.
        fast_math: on a GPU, compile the step with CUDA fast math (single precision: denormals
            flushed to zero, division and square root to about 2 ulp instead of exactly rounded);
            the motion differs by float32 rounding (tests/test_gpu.py). The CPU step never uses it.
        trial_pad: on a GPU, unused trials at the end of each trial-minor row of the scratch
            arrays, so that rows are not a power of two apart (see ``dynamics.batch.TRIAL_PAD``).
        threads: on the CPU, the trial axis is cut into this many contiguous parts, each stepped
            by its own thread (Warp runs a CPU launch on the calling thread, without the GIL).
            None (default): the cores this process may run on (``_warp.available_cores``); 1: one
            thread. Results are bit-identical whatever the count (trials share no state). The
            GPU ignores it.
    """

    dt: float = 1e-3
    settle: float = 1.0
    chunk: int = 256
    qd_limit: float | None = None
    divergence_factor: float = 5.0
    max_reseats: int = 20
    cutoff_hz: float | None = None
    max_gap: float = 0.1
    gravity: float = 9.81
    init: str = "lsq"
    nominal: str = "initial"
    kernel_code: str = "auto"
    fast_math: bool = True
    trial_pad: int = TRIAL_PAD
    threads: int | None = None

    def validate(self) -> None:
        """Raise ValueError naming the first setting out of its range."""
        if not (self.dt > 0 and np.isfinite(self.dt)):
            raise ValueError(f"sim.dt must be a positive step [s], got {self.dt!r}")
        if self.settle < 0:
            raise ValueError(f"sim.settle must be >= 0 [s], got {self.settle!r}")
        if self.init not in START_POSTURES:
            raise ValueError(f"sim.init={self.init!r}: use one of {', '.join(START_POSTURES)}")
        if self.nominal not in NOMINAL_POSTURES:
            raise ValueError(f"sim.nominal={self.nominal!r}: use one of {', '.join(NOMINAL_POSTURES)}")
        if self.kernel_code not in KERNEL_CODES:
            raise ValueError(f"sim.kernel_code={self.kernel_code!r}: use one of {', '.join(KERNEL_CODES)}")
        if not isinstance(self.fast_math, (bool, np.bool_)):
            raise ValueError(f"sim.fast_math={self.fast_math!r}: use true or false")
        if self.qd_limit is not None and not (np.isfinite(self.qd_limit) and self.qd_limit > 0):
            raise ValueError(f"sim.qd_limit={self.qd_limit!r}: give a speed > 0 [rad/s | m/s], or null for bounds from the data")
        if not (np.isfinite(self.divergence_factor) and self.divergence_factor > 0):
            raise ValueError(f"sim.divergence_factor={self.divergence_factor!r} must be > 0")
        if not isinstance(self.max_reseats, (int, np.integer)) or self.max_reseats < 0:
            raise ValueError(f"sim.max_reseats={self.max_reseats!r}: use a count >= 0")
        if self.chunk < 1:
            raise ValueError(f"sim.chunk must be >= 1 frame, got {self.chunk!r}")
        if self.threads is not None and (not isinstance(self.threads, (int, np.integer)) or self.threads < 1):
            raise ValueError(f"sim.threads={self.threads!r}: use a count >= 1, or null for every available core")
        if not isinstance(self.trial_pad, (int, np.integer)) or self.trial_pad < 0:
            raise ValueError(f"sim.trial_pad={self.trial_pad!r}: use a count of trials >= 0")
