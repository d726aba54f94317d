"""The launch plan: which step kernels a run builds and how each control step launches them.

One place decides it for the run (:class:`~mdcwarp.sim.reconstruct.Reconstruction`), the
multirun warm-up (:mod:`mdcwarp.experiment.warm`) and the benchmarks, so what is compiled ahead
of time, what is timed and what runs are the same kernels.

- generic kernel code: one fused kernel advances every trial by a whole chunk of steps;
- native kernel code on the CPU: the same fused kernel, compiled for the skeleton;
- native kernel code on a GPU: four kernels per control step (``SPLIT_KERNELS``), each with its
  own register allocation (fused, the straight-line tree solves spill), replayed from a CUDA
  graph of one capture frame, compiled with CUDA fast math when ``SimSettings.fast_math``.
"""

from __future__ import annotations

from dataclasses import dataclass

from .._warp import load_module, trial_major
from ..model.human import Model
from . import kernels as SK

__all__ = ["LaunchPlan", "native_key"]


def native_key(model: Model) -> tuple:
    """What the native step kernels are compiled for: (parent tuple, links that carry markers)."""
    return (tuple(int(p) for p in model.dof_parent), tuple(sorted({int(b) for b in model.marker_link if b >= 0})))


@dataclass(frozen=True)
class LaunchPlan:
    """Kernels of one configuration: scalar type, device, skeleton key (empty: generic code),
    fast math (GPU only) and whether each control step runs as the four split kernels."""

    scalar: type
    device: str
    key: tuple
    fast_math: bool
    split: bool

    @classmethod
    def of(cls, scalar, device: str, model: Model, kernel_code: str = "auto", fast_math: bool = True) -> LaunchPlan:
        """The plan a run of ``model`` with these settings (``SimSettings``) uses on ``device``."""
        native = kernel_code in ("native", "auto")
        gpu = not trial_major(device)
        return cls(scalar=scalar, device=device, key=native_key(model) if native else (),
                   fast_math=bool(fast_math) and gpu, split=native and gpu)

    @property
    def kernel_code(self) -> str:
        return "native" if self.key else "generic"

    @property
    def namespace(self):
        """The step kernels and functions of this plan (built once per key, then cached)."""
        return SK.step_kernels(self.scalar, self.key, self.fast_math)

    def kernels(self, split: bool | None = None) -> list:
        """The kernels in launch order: the four split kernels or the fused one (``split``
        None: as the plan runs them)."""
        ns = self.namespace
        split = self.split if split is None else split
        return [getattr(ns, k) for k in SK.SPLIT_KERNELS] if split else [ns.step_kernel]

    def load(self, split: bool | None = None) -> None:
        """Compile (or load from the kernel cache) the kernels this plan launches."""
        for kern in self.kernels(split):
            load_module(kern.module, self.device)
