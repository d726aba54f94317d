"""The launch plan: which step kernels a run builds and how each control step launches them.

One place decides it for the run (:class:`~mdcwarp.sim.reconstruct.Reconstruction`), the
multirun warm-up (:mod:`mdcwarp.experiment.warm`) and the benchmarks, so what is compiled ahead
of time, what is timed and what runs are the same kernels.

- generic kernel code: one fused kernel advances every trial by a whole chunk of steps;
- native kernel code on the CPU: the same fused kernel, compiled for the skeleton;
- native kernel code on a GPU: a few kernels per control step (``SPLIT_KERNELS``), each with its
  own register allocation (fused, the straight-line tree solves spill), replayed from a CUDA
  graph of one capture frame, compiled with CUDA fast math when ``SimSettings.fast_math``;
- on a GPU, thread blocks sized to the batch (:func:`gpu_block_dim`): one thread carries a trial,
  so a small batch in blocks of 256 would sit on a few multiprocessors and leave the rest idle;
- on a GPU, a small batch's task levels (most of a step's serial work) with one trial per block
  of ``lanes`` threads (:func:`level_lanes`): the lanes share each level's rows.
"""

from __future__ import annotations

from dataclasses import dataclass

import warp as wp

from .._warp import load_module, trial_major
from ..model.human import Model
from . import kernels as SK

__all__ = ["LaunchPlan", "native_key", "gpu_block_dim", "level_lanes", "BLOCK_DIMS", "LEVEL_LANES"]


def native_key(model: Model) -> tuple:
    """What the native step kernels are compiled for: (parent tuple, links that carry markers)."""
    return (tuple(int(p) for p in model.dof_parent), tuple(sorted({int(b) for b in model.marker_link if b >= 0})))


BLOCK_DIMS = (256, 128, 64, 32)
"""Thread-block sizes the step may launch with on a GPU, largest first (each is its own build)."""


def gpu_block_dim(trials: int | None, sm_count: int | None) -> int:
    """Threads per block for a batch of ``trials`` on a GPU of ``sm_count`` multiprocessors: the
    largest of ``BLOCK_DIMS`` that still gives every multiprocessor a block; the smallest, 32,
    where even that cannot; 256 where the batch or the GPU is unknown. With the step's 255 registers per thread a
    multiprocessor holds at most 256 threads, so smaller blocks spread a small batch over more of
    them instead of queueing its warps on a few."""
    if not trials or not sm_count:
        return BLOCK_DIMS[0]
    for bd in BLOCK_DIMS:
        if -(-int(trials) // bd) >= int(sm_count):
            return bd
    return BLOCK_DIMS[-1]


LEVEL_LANES = 32
"""Threads per trial of the task levels when a batch is small (one warp: its lanes share a
level's rows)."""


def level_lanes(trials: int | None, sm_count: int | None, max_trials_per_sm: int = 4) -> int:
    """Threads per trial of the split task-level kernel: ``LEVEL_LANES`` while the batch puts at
    most ``max_trials_per_sm`` trials on each multiprocessor (then one thread per trial leaves
    most of the GPU idle and the step is as slow as one trial's serial work), else 1: beyond
    that the lanes' extra warps cost more than the shorter serial chain saves (on an H100, one
    thread per trial is ahead for the paper's subsets from about 8 trials per multiprocessor)."""
    if not trials or not sm_count:
        return 1
    return LEVEL_LANES if int(trials) <= max_trials_per_sm * int(sm_count) else 1


@dataclass(frozen=True)
class LaunchPlan:
    """Kernels of one configuration: scalar type, device, skeleton key (empty: generic code),
    fast math (GPU only), whether each control step runs as the split kernels, the
    threads per block of the step's launches (GPU only; each size is its own build) and the
    threads per trial of the split task levels (``lanes``; 1: one thread per trial)."""

    scalar: type
    device: str
    key: tuple
    fast_math: bool
    split: bool
    block_dim: int = BLOCK_DIMS[0]
    lanes: int = 1

    @classmethod
    def of(cls, scalar, device: str, model: Model, kernel_code: str = "auto", fast_math: bool = True,
           trials: int | None = None) -> LaunchPlan:
        """The plan a run of ``model`` with these settings (``SimSettings``) uses on ``device``
        for a batch of ``trials`` (None: unknown, blocks of 256)."""
        native = kernel_code in ("native", "auto")
        gpu = not trial_major(device)
        sm_count = wp.get_device(device).sm_count if gpu else None
        block_dim = gpu_block_dim(trials, sm_count) if gpu and trials else BLOCK_DIMS[0]
        lanes = level_lanes(trials, sm_count) if native and gpu else 1
        return cls(scalar=scalar, device=device, key=native_key(model) if native else (),
                   fast_math=bool(fast_math) and gpu, split=native and gpu, block_dim=block_dim, lanes=lanes)

    @property
    def kernel_code(self) -> str:
        return "native" if self.key else "generic"

    @property
    def namespace(self):
        """The step kernels and functions of this plan (built once per key, then cached)."""
        return SK.step_kernels(self.scalar, self.key, self.fast_math)

    def launches(self, split: bool | None = None) -> list:
        """(kernel, threads per block) of each launch in order: the split kernels of a
        control step (the task levels with ``lanes`` threads per trial where lanes > 1) or the
        fused one (``split`` None: as the plan runs them)."""
        ns = self.namespace
        split = self.split if split is None else split
        if not split:
            return [(ns.step_kernel, self.block_dim)]
        out = []
        for name in SK.SPLIT_KERNELS:
            if name in SK.LANES_KERNELS and self.lanes > 1:
                out.append((getattr(ns, SK.LANES_KERNELS[name]), self.lanes))
            else:
                out.append((getattr(ns, name), self.block_dim))
        return out

    def launch(self, kernel, block_dim: int, trials: int, inputs: list) -> None:
        """One launch of a split kernel over ``trials`` trials (a trial per block of lanes for
        the lanes kernel)."""
        if any(kernel is getattr(self.namespace, name) for name in SK.LANES_KERNELS.values()):
            wp.launch(kernel, dim=(trials, block_dim), inputs=inputs, device=self.device, block_dim=block_dim)
        else:
            wp.launch(kernel, dim=trials, inputs=inputs, device=self.device, block_dim=block_dim)

    def load(self, split: bool | None = None) -> None:
        """Compile (or load from the kernel cache) the kernels this plan launches."""
        for kern, bd in self.launches(split):
            load_module(kern.module, self.device, bd)
