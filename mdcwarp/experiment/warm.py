"""Compile the reconstruction kernels ahead of parallel jobs (the kernel cache is shared)."""

from __future__ import annotations

import time

__all__ = ["warm_kernels"]


def warm_kernels(dtype: str = "float32", device: str = "auto", model=None, kernel_code: str = "auto",
                 fast_math: bool = True) -> float:
    """Load (compiling if needed) the step and dynamics kernels for ``dtype`` on ``device``: the
    generic step, and unless ``kernel_code == 'generic'`` the native step kernels compiled for
    ``model``'s skeleton (default: the default human); on a GPU with CUDA fast math when
    ``fast_math`` (as ``SimSettings.fast_math`` builds them). Returns the seconds it took."""
    import warp as wp

    from .._warp import init, resolve_device, scalar_type
    from ..dynamics import kernels as DK
    from ..model import build_human
    from ..sim import kernels as SK
    from ..sim.reconstruct import native_key

    init()
    t0 = time.perf_counter()
    dev = resolve_device(device)
    keys = [()] if kernel_code == "generic" else [(), native_key(model or build_human())]
    for s in {scalar_type(dtype), wp.float64}:
        devs = {dev, "cpu"} if s == wp.float64 else {dev}
        for d in devs:
            wp.load_module(DK.get(s).kinematics_kernel.module, device=d)
            for key in keys:
                K = SK.step_kernels(s, key, fast_math and d.startswith("cuda"))
                names = ("step_kernel",) + (SK.SPLIT_MODES[SK.split_mode()] if key and d.startswith("cuda") else ())
                for name in names:
                    wp.load_module(getattr(K, name).module, device=d)
    return time.perf_counter() - t0
