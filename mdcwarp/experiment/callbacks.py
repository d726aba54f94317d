"""Hydra callbacks of the experiments."""

from __future__ import annotations

import logging

from hydra.experimental.callback import Callback

__all__ = ["WarmKernels"]

log = logging.getLogger("mdcwarp")


class WarmKernels(Callback):
    """Before a multirun launches its jobs, compile (or load from the cache) the Warp kernels once
    in the parent process, so parallel jobs do not all compile the same modules at once."""

    def on_multirun_start(self, config, **kwargs) -> None:
        from omegaconf import OmegaConf

        from .track import model_from_config
        from .warm import warm_kernels

        dtype = str(config.get("dtype", "float32"))
        device = str(config.get("device", "auto"))
        model = model_from_config(OmegaConf.to_container(config.get("model", {}), resolve=True) or {})
        code = str(config.get("solver", {}).get("kernel_code", "auto"))
        fast = bool(config.get("solver", {}).get("fast_math", True))
        secs = warm_kernels(dtype, device, model, code, fast)
        log.info("kernel cache warm (%s on %s): %.1f s", dtype, device, secs)
