"""Scenarios from TOML: one table per scenario under [scenario.<name>], keys as Scenario's fields;
patches and pushes as arrays of tables ([[scenario.<name>.patches]] mu = 0.05, stance = 3).

The bench's scenarios ship inside the package (scenarios.toml beside this module, package data), read
through importlib.resources: an installed vsfs has them whatever the working directory.
"""

from __future__ import annotations

import dataclasses
from importlib import resources
from pathlib import Path
from typing import Any

from vsfs_cli.config.rules import parse_toml
from vsfs_cli.errors import ConfigError
from vsfs_cli.sim.physics.spec import PatchSpec, PushSpec, Scenario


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
        for key in ("imu_bias", "gyro_bias", "tags"):
            if key in values:
                values[key] = tuple(values[key])
        return Scenario(name=name, **values)
    except TypeError as err:
        raise ConfigError(f"{where}: scenario {name}: {err}") from err


# how messages name the packaged file (no path on disk: it may sit inside a wheel or a zip)
PACKAGED = "vsfs's scenarios.toml"


def packaged_text() -> str:
    """The text of the scenarios shipped with vsfs."""
    return resources.files("vsfs_cli.sim.physics").joinpath("scenarios.toml").read_text(encoding="utf-8")


def load_scenarios(path: Path | None = None) -> dict[str, Scenario]:
    """All scenarios of the file (None: those shipped with vsfs), in file order."""
    try:
        text = packaged_text() if path is None else Path(path).read_text(encoding="utf-8")
    except OSError as err:
        raise ConfigError(f"cannot read scenarios {path}: {err.strerror}; pass --scenarios FILE") from err
    where = PACKAGED if path is None else str(path)
    data = parse_toml(text, where)
    tables = data.get("scenario")
    if not isinstance(tables, dict) or not tables:
        raise ConfigError(f"{where}: no [scenario.<name>] tables")
    scenarios = {name: _build(name, t, where) for name, t in tables.items()}
    for name, scn in scenarios.items():
        if scn.same_events_as and scn.same_events_as not in scenarios:
            raise ConfigError(f"{where}: scenario {name}: same_events_as = {scn.same_events_as!r} names no "
                              f"scenario of the file; scenarios: {', '.join(scenarios)}")  # fmt: skip
    return scenarios


def load_scenario(path: Path | None, name: str) -> Scenario:
    """The scenario `name` of the file (None: of those shipped with vsfs)."""
    scenarios = load_scenarios(path)
    if name not in scenarios:
        where = PACKAGED if path is None else str(path)
        raise ConfigError(f"{where}: no scenario {name!r}; scenarios: {', '.join(scenarios)}")
    return scenarios[name]
