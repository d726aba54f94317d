"""Jobs behind the experiment scripts (config dict in, files out)."""

from .track import data_from_config, model_from_config, run_track, settings_from_config, summarize

__all__ = ["run_track", "model_from_config", "data_from_config", "settings_from_config", "summarize"]
