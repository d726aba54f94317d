"""Main job: direct marker control of marker data (default: synthetic tai chi, the paper's subsets).

    python experiments/track.py                     # embedded default on CPU (or GPU if present)
    python experiments/track.py device=cpu dtype=float64 gains.kp=900 gains.kv=60
    python experiments/track.py markers=full41 data.noise_mm=5 solver.cutoff_hz=4
    python experiments/track.py +sweep=gains        # 64 gain pairs as one batch
    python experiments/track.py --multirun hydra/launcher=local gains.kp=100,400
"""

import os

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

from mdcwarp.experiment.cli import CommandLine, blas_threads, job_number, job_threads
from mdcwarp.experiment.config import register_configs

register_configs()
cli = CommandLine(full_traceback=os.environ.get("HYDRA_FULL_ERROR") == "1")


@hydra.main(version_base=None, config_path="../conf", config_name="track")
def main(cfg: DictConfig):
    with cli.job(job_number()):
        from mdcwarp.experiment import run_track

        hc = HydraConfig.get()
        share = job_threads()  # parallel jobs of a multirun share the cores (None: a single run)
        if cfg.solver.threads is None:
            cfg.solver.threads = share
        with blas_threads(share):
            summary = run_track(OmegaConf.to_container(cfg, resolve=True), hc.runtime.output_dir, OmegaConf.to_yaml(cfg),
                                overrides=list(hc.overrides.task))
    best = summary.get("best")
    return None if best is None else best["rms_controlled_mm"]


if __name__ == "__main__":
    with cli:
        main()
