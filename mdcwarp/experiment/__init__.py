"""Jobs behind the experiment scripts (config dict in, files out), configs, sweeps, gathering."""

from .config import TrackConf, register_configs
from .sweep import expand_trials, hierarchy_label, ordered_partitions
from .track import build_job, data_from_config, model_from_config, run_track, settings_from_config, summarize

__all__ = ["run_track", "build_job", "model_from_config", "data_from_config", "settings_from_config", "summarize",
           "TrackConf", "register_configs", "expand_trials", "hierarchy_label", "ordered_partitions"]
