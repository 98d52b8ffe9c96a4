"""Configuration: `vsfs.toml` loading and validation with clear messages, and discovery of logs and
configuration files (docs/ARCHITECTURE.md)."""
