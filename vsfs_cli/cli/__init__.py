"""The typer command-line interface, the only layer that knows every other (docs/ARCHITECTURE.md)."""

from vsfs_cli.cli.app import main

__all__ = ["main"]
