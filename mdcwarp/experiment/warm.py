"""Compile the reconstruction kernels ahead of parallel jobs (the kernel cache is shared)."""

from __future__ import annotations

import time

__all__ = ["warm_kernels"]


def warm_kernels(dtype: str = "float32", device: str = "auto") -> float:
    """Load (compiling if needed) the step and dynamics kernels for ``dtype`` on ``device``.
    Returns the seconds it took."""
    import warp as wp

    from .._warp import init, resolve_device, scalar_type
    from ..dynamics import kernels as DK
    from ..sim import kernels as SK

    init()
    t0 = time.perf_counter()
    dev = resolve_device(device)
    for s in {scalar_type(dtype), wp.float64}:
        devs = {dev, "cpu"} if s == wp.float64 else {dev}
        for d in devs:
            wp.load_module(SK.get(s).step_kernel.module, device=d)
            wp.load_module(DK.get(s).kinematics_kernel.module, device=d)
    return time.perf_counter() - t0
