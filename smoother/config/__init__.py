"""Configuration: TOML files (schema in docs/config.md) loaded into typed records."""

from smoother.config.loader import config_to_toml_dict, load_config, parse_config
from smoother.config.model import Config

__all__ = ["Config", "config_to_toml_dict", "load_config", "parse_config"]
