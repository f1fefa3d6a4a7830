"""Configuration: frozen dataclasses hold every default once (`schema.py`); TOML presets in `configs/`
and `--set section.key=value` override them (`loader.py`)."""

from vad.config.loader import ConfigError, config_to_dict, load_config, resolve_config
from vad.config.schema import Config

__all__ = ["Config", "ConfigError", "config_to_dict", "load_config", "resolve_config"]
