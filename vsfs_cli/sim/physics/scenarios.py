"""Scenarios from TOML: one table per scenario under [scenario.<name>], keys as Scenario's fields;
patches and pushes as arrays of tables ([[scenario.<name>.patches]] mu = 0.05, stance = 3)."""

from __future__ import annotations

import dataclasses
import tomllib
from pathlib import Path
from typing import Any

from vsfs_cli.errors import ConfigError
from vsfs_cli.sim.physics.scenario import PatchSpec, PushSpec, Scenario


def _build(name: str, table: dict[str, Any], where: str) -> Scenario:
    known = {f.name for f in dataclasses.fields(Scenario)} - {"name"}
    unknown = sorted(set(table) - known)
    if unknown:
        raise ConfigError(
            f"{where}: scenario {name}: unknown keys {', '.join(unknown)}; known: {', '.join(sorted(known))}"
        )
    values = dict(table)
    try:
        values["patches"] = tuple(PatchSpec(**p) for p in table.get("patches", ()))
        values["pushes"] = tuple(PushSpec(**p) for p in table.get("pushes", ()))
        for key in ("imu_bias", "tags"):
            if key in values:
                values[key] = tuple(values[key])
        return Scenario(name=name, **values)
    except TypeError as err:
        raise ConfigError(f"{where}: scenario {name}: {err}") from err


def load_scenarios(path: Path) -> dict[str, Scenario]:
    """All scenarios of the file, in file order."""
    try:
        data = tomllib.loads(Path(path).read_text(encoding="utf-8"))
    except OSError as err:
        raise ConfigError(f"cannot read scenarios {path}: {err.strerror}; pass --scenarios FILE") from err
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"{path}: not valid TOML: {err}") from err
    tables = data.get("scenario")
    if not isinstance(tables, dict) or not tables:
        raise ConfigError(f"{path}: no [scenario.<name>] tables")
    return {name: _build(name, t, str(path)) for name, t in tables.items()}


def load_scenario(path: Path, name: str) -> Scenario:
    scenarios = load_scenarios(path)
    if name not in scenarios:
        raise ConfigError(f"{path}: no scenario {name!r}; scenarios: {', '.join(scenarios)}")
    return scenarios[name]
