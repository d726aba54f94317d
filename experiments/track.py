"""Main job: direct marker control of marker data (default: synthetic tai chi, the paper's subsets).

    python experiments/track.py                     # embedded default on CPU (or GPU if present)
    python experiments/track.py device=cpu dtype=float64 gains.kp=900 gains.kv=60
    python experiments/track.py markers=full41 data.noise_mm=5
"""

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf


@hydra.main(version_base=None, config_path="../conf", config_name="track")
def main(cfg: DictConfig):
    from mdcwarp.experiment import run_track

    return run_track(OmegaConf.to_container(cfg, resolve=True), HydraConfig.get().runtime.output_dir,
                     OmegaConf.to_yaml(cfg))


if __name__ == "__main__":
    main()
