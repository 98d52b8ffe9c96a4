"""`vsfs simulate OUT`: a simulated walking log with known slips, its ground truth and a vsfs.toml."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any, Optional

import typer

from vsfs_cli.cli.common import (
    DebugOpt,
    echo,
    handled,
)
from vsfs_cli.errors import ConfigError


def simulate(
    ctx: typer.Context,
    out: Annotated[
        Path,
        typer.Argument(
            metavar="OUT", help="Log to write, format by suffix: .mcap, .csv, .bag (ROS 1) or .db3 (ROS 2)."
        ),
    ],
    clean: Annotated[bool, typer.Option("--clean", help="No slips at all.")] = False,
    slips: Annotated[
        Optional[list[str]],  # noqa: UP045
        typer.Option(
            "--slip",
            metavar="LEG:START:DUR:N[:DEG]",
            help="Inject a slip (repeatable): leg, start s, duration s, force N, direction deg.",
        ),
    ] = None,
    heading_deg: Annotated[
        float | None,
        typer.Option(
            "--heading-deg", metavar="DEG", help="Walking direction, degrees from world x (default: 0)."
        ),
    ] = None,
    imu_bias: Annotated[
        Optional[str],  # noqa: UP045
        typer.Option("--imu-bias", metavar="AX,AY,AZ", help="IMU accelerometer bias, m/s² (default: 0,0,0)."),
    ] = None,
    steps: Annotated[
        int | None,
        typer.Option("--steps", metavar="N", help="Number of steps (default: 4; physics: the scenario's)."),
    ] = None,
    mass: Annotated[
        float | None,
        typer.Option("--mass", metavar="KG", help="Robot mass, kg (default: 114; physics: the scenario's)."),
    ] = None,
    com_height: Annotated[
        Optional[float], typer.Option("--com-height", metavar="M", help="CoM height, m (default: 0.8).")  # noqa: UP045
    ] = None,
    seed: Annotated[
        int | None, typer.Option("--seed", metavar="SEED", help="Noise seed (default: 0).")
    ] = None,
    engine: Annotated[
        str,
        typer.Option(
            "--engine",
            metavar="ENGINE",
            show_default=False,
            help="lipm (slips injected as force deficits) or physics (MuJoCo contacts) (default: lipm).",
        ),
    ] = "lipm",
    scenario: Annotated[
        str | None,
        typer.Option(
            "--scenario",
            metavar="NAME",
            help="physics: a scenario of --scenarios (default: the left foot starts on a mu 0.04 patch).",
        ),
    ] = None,
    scenarios: Annotated[
        Optional[Path],  # noqa: UP045
        typer.Option(
            "--scenarios",
            metavar="FILE",
            show_default=False,
            help="physics: your own scenario file (default: the bench's scenarios, shipped with vsfs).",
        ),
    ] = None,
    tf_layout: Annotated[
        str | None,
        typer.Option(
            "--tf-layout",
            metavar="LAYOUT",
            show_default=False,
            help="physics: simple (base -> feet on /tf), robot (as robot_state_publisher: joint chains, "
            "turned IMU and F/T frames) or joints (the robot's /joint_states and /robot_description, "
            "no joint TF; its URDF also as a .urdf file beside the log) (default: the scenario's "
            "tf_layout, else simple).",
        ),
    ] = None,
    tf_transforms: Annotated[
        int,
        typer.Option(
            "--tf-transforms",
            metavar="N",
            help="physics, --tf-layout robot: transforms a /tf message (at least 11; more add arm, "
            "finger and camera links).",
        ),
    ] = 11,
    debug: DebugOpt = False,
) -> None:
    """Write a simulated walking log with known slips, its ground truth and a vsfs.toml.

    lipm: without --clean or --slip, one slip is injected in each single support of the first four
    steps. physics: the slips come from MuJoCo's contact physics (low-μ patches, pushes); without
    --clean or --scenario, the left foot starts on a patch of μ = 0.04 (it slides in the second step).
    """
    with handled(ctx, debug):
        if clean and slips:
            raise ConfigError("--clean and --slip contradict each other; use one")
        if engine not in ("lipm", "physics"):
            raise ConfigError(f"--engine {engine!r}: use lipm or physics")
        changes: dict[str, Any] = {}
        if imu_bias is not None:
            changes["imu_bias"] = _triple(imu_bias, "--imu-bias")
        if engine != "physics" and (tf_layout is not None or tf_transforms != 11):
            raise ConfigError("--tf-layout and --tf-transforms are for --engine physics")
        if engine == "physics":
            if slips or com_height is not None:
                raise ConfigError(
                    "--slip and --com-height are for --engine lipm; physics slips come from --scenario"
                )
            for name, value in (
                ("heading_deg", heading_deg),
                ("steps", steps),
                ("mass", mass),
                ("seed", seed),
            ):
                if value is not None:
                    changes[name] = value
            _simulate_physics(out, clean, scenario, scenarios, changes, (tf_layout, tf_transforms))
            return
        for name, value, positive in (
            ("heading_deg", heading_deg, False),
            ("steps", steps, True),
            ("mass", mass, True),
            ("com_height", com_height, True),
            ("seed", seed, False),
        ):
            if value is not None:
                if positive and value <= 0:
                    raise ConfigError(f"--{name.replace('_', '-')} {value}: must be greater than 0")
                changes[name] = value
        from dataclasses import replace

        from vsfs_cli.config.loading import CONFIG_NAME
        from vsfs_cli.sim.gait import GaitSpec, default_slips, parse_slip
        from vsfs_cli.sim.lipm import simulate as run_simulation
        from vsfs_cli.sim.logfiles import refuse_disagreeing_config, require_log_name, write_simulation

        require_log_name(out)
        if slips:
            changes["slips"] = tuple(parse_slip(text) for text in slips)
        try:
            spec = replace(GaitSpec(), **changes)
            if not clean and not slips:
                spec = replace(spec, slips=default_slips(spec))
        except (TypeError, ValueError) as err:
            raise ConfigError(f"invalid simulation settings: {err}") from err
        refuse_disagreeing_config(out.parent / CONFIG_NAME, spec.mass, spec.com_height, out)
        paths = write_simulation(run_simulation(spec), out)
        echo("wrote:")
        for p in paths:
            echo(f"  {p}")
        echo(f"analyse it with: vsfs analyze {out}")


def _simulate_physics(
    out: Path,
    clean: bool,
    scenario: str | None,
    path: Path | None,
    changes: dict[str, Any],
    tf: tuple[str | None, int],
) -> None:
    from dataclasses import replace

    from vsfs_cli.config.loading import CONFIG_NAME
    from vsfs_cli.sim.logfiles import refuse_disagreeing_config, require_log_name
    from vsfs_cli.sim.physics import PatchSpec, Scenario, simulate_physics, write_physics
    from vsfs_cli.sim.physics.logs import check_layout
    from vsfs_cli.sim.physics.run import robot_of
    from vsfs_cli.sim.physics.scenarios import load_scenario

    require_log_name(out)
    if clean and scenario:
        raise ConfigError("--clean and --scenario contradict each other; use one")
    if scenario:
        scn = load_scenario(path, scenario)
    elif clean:
        scn = Scenario(name="clean", expect_slip=False)
    else:
        scn = Scenario(name="patch", patches=(PatchSpec(mu=0.04, stance=0),))
    try:
        scn = replace(scn, **changes)
    except (TypeError, ValueError) as err:
        raise ConfigError(f"invalid simulation settings: {err}") from err
    check_layout(tf[0] or scn.tf_layout, tf[1])  # --tf-layout outranks the scenario's
    # a vsfs.toml for another robot is refused now, not after the seconds of simulating
    refuse_disagreeing_config(out.parent / CONFIG_NAME, *robot_of(scn), out)
    sim = simulate_physics(scn, *tf)
    paths = write_physics(sim, out)
    fell = ", the robot fell" if sim.record.fell else ""
    echo(
        f"simulated {scn.name}: log of {sim.duration_s:.1f} s, {len(sim.events)} slips{fell}"
        f" (simulating took {sim.generation_s:.1f} s)"
    )
    echo("wrote:")
    for p in paths:
        echo(f"  {p}")
    echo(f"analyse it with: vsfs analyze {out}")


def _triple(text: str, flag: str) -> tuple[float, float, float]:
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != 3:
        raise ConfigError(f"{flag} {text!r}: give three numbers separated by commas, e.g. 0.05,-0.02,0")
    return values[0], values[1], values[2]
