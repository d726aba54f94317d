"""Direct marker control vs per-frame inverse kinematics on the same trials.

    python experiments/compare.py markers=full41 data.noise_mm=5 solver.cutoff_hz=4
    python experiments/compare.py data=hamner_running model.markerset=delaware markers=delaware solver.cutoff_hz=8
"""

import os

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

from mdcwarp.experiment.cli import CommandLine, job_number
from mdcwarp.experiment.config import register_configs

register_configs()
cli = CommandLine(full_traceback=os.environ.get("HYDRA_FULL_ERROR") == "1")


@hydra.main(version_base=None, config_path="../conf", config_name="track")
def main(cfg: DictConfig):
    with cli.job(job_number()):
        from mdcwarp.experiment.compare import run_compare

        run_compare(OmegaConf.to_container(cfg, resolve=True), HydraConfig.get().runtime.output_dir, OmegaConf.to_yaml(cfg))


if __name__ == "__main__":
    with cli:
        main()
