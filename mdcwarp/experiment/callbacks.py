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

        from .._warp import available_cores
        from .cli import threads_share
        from .sweep import expand_trials
        from .track import job_config, model_from_config
        from .warm import warm_kernels

        cfg = job_config(OmegaConf.masked_copy(config, [k for k in config if k != "hydra"]))
        trials = len(expand_trials(cfg.markers.levels, cfg.gains, cfg.sweep)[0])  # one recording of the base job (several multiply it)
        cores = cfg.solver.threads or threads_share(available_cores(), dict(config.hydra.launcher))  # a job's share
        secs = warm_kernels(cfg.dtype, cfg.device, model_from_config(cfg.model), cfg.solver.kernel_code,
                            cfg.solver.fast_math, trials=trials, cores=cores)
        log.info("kernel cache warm (%s on %s): %.1f s", cfg.dtype, cfg.device, secs)
