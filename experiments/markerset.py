"""Fit a marker set (labels and segments; offsets optional) to a static trial and write it.

    python experiments/markerset.py data=trc data.path=static.trc model.markerset=mine.yaml
    python experiments/markerset.py data=c3d data.path=static.c3d model.markerset=mine.yaml out=mine_fitted.yaml

The written YAML is a marker set like the bundled ones: pass it as model.markerset=FILE.
"""

import os

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

from mdcwarp.experiment.cli import CommandLine, job_number
from mdcwarp.experiment.config import register_configs

register_configs()
cli = CommandLine(full_traceback=os.environ.get("HYDRA_FULL_ERROR") == "1")


@hydra.main(version_base=None, config_path="../conf", config_name="markerset")
def main(cfg: DictConfig):
    with cli.job(job_number()):
        from mdcwarp.experiment.markerset import run_markerset

        run_markerset(OmegaConf.to_container(cfg, resolve=True), HydraConfig.get().runtime.output_dir)


if __name__ == "__main__":
    with cli:
        main()
