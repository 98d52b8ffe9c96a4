"""The `vsfs` command line: thin typer commands over the library, and the only place errors become
exit codes (0 ok, 1 check failed, 2 usage or configuration, 3 input that cannot be analysed).

Heavy modules (numpy, pandas, readers, writers) are imported inside the commands, so `vsfs --help`
stays fast.
"""

from __future__ import annotations

import contextlib
import sys
import traceback
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Optional

import typer

from vsfs_cli import __version__
from vsfs_cli.cli.compat_typer import FastGroup
from vsfs_cli.errors import ConfigError, VsfsError

if TYPE_CHECKING:
    from vsfs_cli.analyze import AnalyzeResult
    from vsfs_cli.model.signals import TopicInfo

app = typer.Typer(
    name="vsfs",
    cls=FastGroup,  # values coerced without importing pydantic: ~0.1 s off every start
    help="Virtual Slip Force Sensor: find foot slip in walking-biped logs (MCAP, ROS 1/2 bags, CSV).",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    context_settings={"help_option_names": ["-h", "--help"]},
    epilog="Exit codes: 0 ok, 1 a check failed, 2 usage or configuration error, 3 input that cannot be"
    " analysed. Add --debug (before or after the command) to see the traceback of an error.",
)

# --- shared options ---------------------------------------------------------------------------------

LogArg = Annotated[Path, typer.Argument(help="Log: .mcap, ROS 1 .bag, ROS 2 bag directory or .csv.")]
ConfigOpt = Annotated[
    Optional[Path],  # noqa: UP045 - typer reads the annotation at runtime
    typer.Option("--config", help="vsfs.toml to use (default: next to the log, else in the working dir)."),
]
DebugOpt = Annotated[bool, typer.Option("--debug", help="Show the traceback of an error.")]
MassOpt = Annotated[Optional[float], typer.Option("--mass", metavar="KG", help="Robot mass.")]  # noqa: UP045
ComHeightOpt = Annotated[
    Optional[float],  # noqa: UP045
    typer.Option("--com-height", metavar="M", help="CoM height z_c of the inverted pendulum."),
]
ThresholdOpt = Annotated[
    Optional[float],  # noqa: UP045
    typer.Option("--slip-threshold", metavar="N", help="|F_slip| that starts a slip event."),
]
MinSlipOpt = Annotated[
    Optional[float],  # noqa: UP045
    typer.Option("--min-slip-duration", metavar="S", help="Shortest slip event kept."),
]
JsonOpt = Annotated[bool, typer.Option("--json", help="Print JSON instead of text.")]
ImuOpt = Annotated[Optional[str], typer.Option("--imu", metavar="TOPIC", help="IMU channel.")]  # noqa: UP045
LeftOpt = Annotated[Optional[str], typer.Option("--left", metavar="TOPIC", help="Left foot wrench.")]  # noqa: UP045
RightOpt = Annotated[Optional[str], typer.Option("--right", metavar="TOPIC", help="Right foot wrench.")]  # noqa: UP045
ZmpOpt = Annotated[Optional[str], typer.Option("--zmp", metavar="TOPIC", help="Measured ZMP channel.")]  # noqa: UP045
TimeSourceOpt = Annotated[
    Optional[str],  # noqa: UP045
    typer.Option("--time-source", metavar="header|log", help="Message header stamps or log receive times."),
]


def _version(value: bool) -> None:
    if value:
        typer.echo(f"vsfs {__version__}")
        raise typer.Exit()


@app.callback()
def _main(
    ctx: typer.Context,
    debug: DebugOpt = False,
    version: Annotated[
        bool, typer.Option("--version", callback=_version, is_eager=True, help="Print the version.")
    ] = False,
) -> None:
    ctx.obj = {"debug": debug}


# --- error handling ---------------------------------------------------------------------------------


def _error(message: str) -> None:
    line = " ".join(message.split()) or "failed"
    typer.echo(f"vsfs: error: {line}", err=True)


def _warn(message: str) -> None:
    typer.echo(f"vsfs: warning: {' '.join(message.split())}", err=True)


@contextlib.contextmanager
def _handled(ctx: typer.Context, debug: bool, unexpected_code: int = 3) -> Iterator[None]:
    """VsfsError -> its exit code with one line on stderr; anything else -> one line and exit 3."""
    debug = debug or bool((ctx.obj or {}).get("debug"))
    try:
        yield
    except (typer.Exit, typer.Abort, BrokenPipeError):
        raise
    except VsfsError as err:
        if debug:
            traceback.print_exc(file=sys.stderr)
        _error(str(err))
        raise typer.Exit(err.exit_code) from None
    except KeyboardInterrupt:
        _error("interrupted")
        raise typer.Exit(130) from None
    except Exception as err:
        if debug:
            traceback.print_exc(file=sys.stderr)
            _error(f"unexpected {type(err).__name__}: {err}")
        else:
            _error(f"unexpected {type(err).__name__}: {err} (rerun with --debug for the traceback)")
        raise typer.Exit(unexpected_code) from None


# --- analyze --------------------------------------------------------------------------------------


@app.command()
def analyze(
    ctx: typer.Context,
    log: LogArg,
    out: Annotated[Path, typer.Option("--out", "-o", help="Output directory.")] = Path("vsfs_out"),
    config: ConfigOpt = None,
    mass: MassOpt = None,
    com_height: ComHeightOpt = None,
    formats: Annotated[
        Optional[list[str]],  # noqa: UP045
        typer.Option(
            "--format",
            "-f",
            metavar="FMT[,FMT]",
            help="Output formats, any of csv,mcap,rrd,png,parquet (default: csv,mcap,rrd).",
        ),
    ] = None,
    compression: Annotated[
        str, typer.Option("--compression", metavar="zstd|lz4|none", help="MCAP chunk compression.")
    ] = "zstd",
    mcap_include_input: Annotated[
        bool,
        typer.Option(
            "--mcap-include-input", help="Copy the input's channels into the .slip.mcap with the estimates."
        ),
    ] = False,
    slip_threshold: ThresholdOpt = None,
    min_slip_duration: MinSlipOpt = None,
    split: Annotated[
        Optional[str],  # noqa: UP045
        typer.Option("--split", metavar="alpha|fz", help="How m·c̈ is shared between the legs."),
    ] = None,
    imu: ImuOpt = None,
    left: LeftOpt = None,
    right: RightOpt = None,
    zmp: ZmpOpt = None,
    time_source: TimeSourceOpt = None,
    as_json: JsonOpt = False,
    debug: DebugOpt = False,
) -> None:
    """Estimate the slip force of each foot and write the results (by default CSV, MCAP and Rerun)."""
    with _handled(ctx, debug):
        from vsfs_cli.analyze import AnalyzeOptions, analyze_log
        from vsfs_cli.config.loading import Overrides
        from vsfs_cli.writers import DEFAULT_FORMATS

        options = AnalyzeOptions(
            out_dir=out,
            formats=tuple(formats) if formats else DEFAULT_FORMATS,
            config_path=config,
            compression=compression,
            mcap_include_input=mcap_include_input,
            overrides=Overrides(
                mass=mass,
                com_height=com_height,
                slip_threshold=slip_threshold,
                min_slip_duration=min_slip_duration,
                split=split,
                imu=imu,
                left=left,
                right=right,
                zmp=zmp,
                time_source=time_source,
            ),
        )
        result = analyze_log(log, options)
        for warning in result.warnings:
            _warn(warning)
        if as_json:
            from vsfs_cli.writers.summary import dumps

            typer.echo(dumps(result.summary))
        else:
            typer.echo(_analysis_text(result))


def _analysis_text(result: AnalyzeResult) -> str:
    s = result.summary
    segments = len(s["segments"])
    bias = s["bias"]
    lines = [
        f"{result.log_path}: {s['duration_s']:.2f} s, {s['samples']} samples in {segments} segment"
        f"{'s' if segments != 1 else ''}; split {s['split']}, mass {result.robot.mass:g} kg,"
        f" CoM height {result.robot.com_height:g} m, bias ({bias['x']:.3g}, {bias['y']:.3g}) m/s²",
    ]
    for leg, facts in s["legs"].items():
        n = facts["events"]
        peak = f"peak {facts['peak_slip_n']:.1f} N" if facts["peak_slip_n"] is not None else "no slip"
        lines.append(
            f"  {leg:<5} {n:>3} slip event{'s' if n != 1 else ' '}  {peak:<15}"
            f"  in contact {facts['time_in_contact_s']:.2f} s, slipping {facts['slip_time_s']:.3f} s"
        )
    lines.append("wrote:")
    lines.extend(f"  {p}" for p in result.outputs)
    return "\n".join(lines)


# --- info -----------------------------------------------------------------------------------------


@app.command()
def info(
    ctx: typer.Context,
    log: LogArg,
    config: ConfigOpt = None,
    imu: ImuOpt = None,
    left: LeftOpt = None,
    right: RightOpt = None,
    zmp: ZmpOpt = None,
    as_json: JsonOpt = False,
    debug: DebugOpt = False,
) -> None:
    """List every channel of a log: type, count, rate, span, and the role it maps to (or why not)."""
    with _handled(ctx, debug):
        from vsfs_cli.analyze import AnalyzeOptions, log_inspection
        from vsfs_cli.config.loading import Overrides

        options = AnalyzeOptions(
            config_path=config, overrides=Overrides(imu=imu, left=left, right=right, zmp=zmp)
        )
        found = log_inspection(log, options)
        topics = list(found.topics)
        if as_json:
            import json

            typer.echo(json.dumps([_topic_dict(t) for t in topics], indent=2))
        else:
            typer.echo(_topics_table(topics))
        if found.salvage is not None:
            # stdout keeps its shape (the table, or the JSON list): the salvage note goes beside it
            typer.echo(f"{log}: {found.salvage.describe()}", err=as_json)


def _topic_dict(t: TopicInfo) -> dict[str, Any]:
    return {
        "topic": t.topic,
        "msgtype": t.msgtype,
        "count": t.count,
        "rate_hz": round(t.rate_hz, 3),
        "start_ns": t.start_ns,
        "end_ns": t.end_ns,
        "span_s": (t.end_ns - t.start_ns) / 1e9,
        "role": t.role,
        "reason": t.reason,
    }


def _topics_table(topics: list[TopicInfo]) -> str:
    if not topics:
        return "no channels"
    header = ("CHANNEL", "TYPE", "COUNT", "RATE Hz", "SPAN s", "ROLE", "WHY")
    rows = [
        (
            t.topic,
            t.msgtype,
            str(t.count),
            f"{t.rate_hz:.1f}",
            f"{(t.end_ns - t.start_ns) / 1e9:.2f}",
            t.role or "-",
            t.reason,
        )
        for t in topics
    ]
    widths = [max(len(r[i]) for r in (header, *rows)) for i in range(len(header))]
    right_aligned = {2, 3, 4}

    def fmt(row: tuple[str, ...]) -> str:
        cells = [
            c.rjust(w) if i in right_aligned else c.ljust(w)
            for i, (c, w) in enumerate(zip(row, widths, strict=True))
        ]
        return "  ".join(cells).rstrip()

    return "\n".join(fmt(r) for r in (header, *rows))


# --- simulate -------------------------------------------------------------------------------------


@app.command()
def simulate(
    ctx: typer.Context,
    out: Annotated[Path, typer.Argument(help="Log to write, format by suffix: .mcap or .csv.")],
    clean: Annotated[bool, typer.Option("--clean", help="No slips at all.")] = False,
    slips: Annotated[
        Optional[list[str]],  # noqa: UP045
        typer.Option(
            "--slip",
            metavar="LEG:START:DUR:N[:DEG]",
            help="Inject a slip (repeatable): leg, start s, duration s, force N, direction deg.",
        ),
    ] = None,
    heading_deg: Annotated[Optional[float], typer.Option("--heading-deg", help="Walking direction.")] = None,  # noqa: UP045
    imu_bias: Annotated[
        Optional[str],  # noqa: UP045
        typer.Option("--imu-bias", metavar="AX,AY,AZ", help="IMU accelerometer bias, m/s²."),
    ] = None,
    steps: Annotated[Optional[int], typer.Option("--steps", help="Number of steps.")] = None,  # noqa: UP045
    mass: Annotated[Optional[float], typer.Option("--mass", metavar="KG", help="Robot mass.")] = None,  # noqa: UP045
    com_height: Annotated[
        Optional[float], typer.Option("--com-height", metavar="M", help="CoM height.")  # noqa: UP045
    ] = None,
    seed: Annotated[Optional[int], typer.Option("--seed", help="Noise seed.")] = None,  # noqa: UP045
    engine: Annotated[
        str, typer.Option("--engine", help="lipm (slips injected as force deficits) or physics (MuJoCo).")
    ] = "lipm",
    scenario: Annotated[
        Optional[str],  # noqa: UP045
        typer.Option("--scenario", help="physics: a scenario of --scenarios (default: one low-μ patch)."),
    ] = None,
    scenarios: Annotated[Path, typer.Option("--scenarios", help="physics: the scenario file.")] = Path(
        "benchmarks/physics/scenarios.toml"
    ),
    debug: DebugOpt = False,
) -> None:
    """Write a simulated walking log with known slips, its ground truth and a vsfs.toml.

    lipm: without --clean or --slip, one slip is injected in each single support of the first four
    steps. physics: the slips come from MuJoCo's contact physics (low-μ patches, pushes); without
    --clean or --scenario, the left foot starts on a patch of μ = 0.04 (it slides in the second step).
    """
    with _handled(ctx, debug):
        if clean and slips:
            raise ConfigError("--clean and --slip contradict each other; use one")
        if engine not in ("lipm", "physics"):
            raise ConfigError(f"--engine {engine!r}: use lipm or physics")
        changes: dict[str, Any] = {}
        if imu_bias is not None:
            changes["imu_bias"] = _triple(imu_bias, "--imu-bias")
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
            _simulate_physics(out, clean, scenario, scenarios, changes)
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

        from vsfs_cli.sim.gait import GaitSpec, parse_slip
        from vsfs_cli.sim.lipm import simulate as run_simulation
        from vsfs_cli.sim.logfiles import LOG_WRITERS, write_simulation

        if out.suffix.lower() not in LOG_WRITERS:
            raise ConfigError(
                f"cannot simulate into {out.name!r}: name OUT with one of {', '.join(sorted(LOG_WRITERS))}"
            )
        if slips:
            changes["slips"] = tuple(_slip(text, parse_slip) for text in slips)
        try:
            spec = replace(GaitSpec(), **changes)
            if not clean and not slips:
                spec = replace(spec, slips=tuple(parse_slip(t) for t in default_slips(spec)))
        except (TypeError, ValueError) as err:
            raise ConfigError(f"invalid simulation settings: {err}") from err
        paths = write_simulation(run_simulation(spec), out)
        typer.echo("wrote:")
        for p in paths:
            typer.echo(f"  {p}")
        typer.echo(f"analyse it with: vsfs analyze {out}")


def _simulate_physics(
    out: Path, clean: bool, scenario: str | None, path: Path, changes: dict[str, Any]
) -> None:
    from dataclasses import replace

    from vsfs_cli.sim.logfiles import LOG_WRITERS
    from vsfs_cli.sim.physics import PatchSpec, Scenario, simulate_physics, write_physics
    from vsfs_cli.sim.physics.scenarios import load_scenario

    if out.suffix.lower() not in LOG_WRITERS:
        raise ConfigError(
            f"cannot simulate into {out.name!r}: name OUT with one of {', '.join(sorted(LOG_WRITERS))}"
        )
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
    sim = simulate_physics(scn)
    paths = write_physics(sim, out)
    typer.echo(f"simulated {scn.name}: {len(sim.events)} slips, {sim.generation_s:.1f} s" +
               (" (the robot fell)" if sim.record.fell else ""))  # fmt: skip
    typer.echo("wrote:")
    for p in paths:
        typer.echo(f"  {p}")
    typer.echo(f"analyse it with: vsfs analyze {out}")


def default_slips(spec: Any) -> list[str]:
    """Slips for `vsfs simulate` without --clean or --slip: one in each single-support phase of the
    first four steps (two per leg), alternating forward and sideways, 4 % of the robot's weight.

    Step j (1-based) swings the left foot when j is odd, so the right foot is the stance foot; its
    single support starts at stand_start + double_support + (j - 1)·(single_support + double_support).
    """
    from vsfs_cli.model.signals import GRAVITY

    force = max(30.0, round(0.04 * spec.mass * GRAVITY))
    cycle = spec.single_support + spec.double_support
    out = []
    for j in range(1, min(spec.steps, 4) + 1):
        start = spec.stand_start + spec.double_support + (j - 1) * cycle + 0.2 * spec.single_support
        leg = "right" if j % 2 else "left"
        direction = 0 if j <= 2 else 90
        out.append(f"{leg}:{start:.3f}:{0.5 * spec.single_support:.3f}:{force:g}:{direction}")
    return out


def _triple(text: str, flag: str) -> tuple[float, float, float]:
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != 3:
        raise ConfigError(f"{flag} {text!r}: give three numbers separated by commas, e.g. 0.05,-0.02,0")
    return values[0], values[1], values[2]


def _slip(text: str, parse: Any) -> Any:
    try:
        return parse(text)
    except VsfsError:
        raise
    except (TypeError, ValueError) as err:
        raise ConfigError(
            f"--slip {text!r}: {err}; write leg:start_s:duration_s:force_n[:direction_deg],"
            " e.g. left:3.2:0.1:40"
        ) from err


# --- view -----------------------------------------------------------------------------------------


@app.command()
def view(
    ctx: typer.Context,
    target: Annotated[
        Path, typer.Argument(help="A log (analysed first unless its .rrd is up to date) or a .rrd.")
    ],
    out: Annotated[Path, typer.Option("--out", "-o", help="Output directory.")] = Path("vsfs_out"),
    config: ConfigOpt = None,
    mass: MassOpt = None,
    com_height: ComHeightOpt = None,
    web: Annotated[
        bool, typer.Option("--web", help="Serve the web viewer on 127.0.0.1 for a browser.")
    ] = False,
    web_port: Annotated[
        Optional[int],  # noqa: UP045
        typer.Option("--web-port", metavar="PORT", help="Port of the web viewer (default: a free one)."),
    ] = None,
    no_open: Annotated[bool, typer.Option("--no-open", help="Only write the .rrd; open no viewer.")] = False,
    debug: DebugOpt = False,
) -> None:
    """Open the analysis of a log in the Rerun viewer (servers bind 127.0.0.1 only)."""
    with _handled(ctx, debug):
        from vsfs_cli.analyze import AnalyzeOptions, analyze_log
        from vsfs_cli.cli import view as viewing
        from vsfs_cli.config.loading import Overrides

        def run_analysis(log: Path) -> Path:
            options = AnalyzeOptions(
                out_dir=out,
                formats=("rrd",),
                config_path=config,
                overrides=Overrides(mass=mass, com_height=com_height),
            )
            result = analyze_log(log, options)
            for warning in result.warnings:
                _warn(warning)
            return next(p for p in result.outputs if p.suffix == ".rrd")

        p = viewing.plan(
            target, out, run_analysis, web=web, open_viewer=not no_open, config_path=config, web_port=web_port
        )
        typer.echo(f"{'reusing' if p.reused else 'wrote'} {p.rrd}")
        if p.url:
            typer.echo(f"web viewer: {p.url}  (Ctrl-C to stop)", err=False)
        raise typer.Exit(viewing.run(p))


# --- batch and check ------------------------------------------------------------------------------

PathsArg = Annotated[
    list[Path], typer.Argument(help="Directories searched recursively for logs (or log files).")
]
BatchOutOpt = Annotated[
    Path,
    typer.Option("--out", "-o", help="Output root: the input tree mirrored, and batch_summary.csv/json."),
]
GlobOpt = Annotated[
    Optional[str],  # noqa: UP045
    typer.Option("--glob", metavar="PATTERN", help="Only logs whose path (under DIR) or name matches."),
]
JobsOpt = Annotated[
    Optional[int],  # noqa: UP045
    typer.Option("--jobs", "-j", metavar="N", help="Worker processes (default: all cores)."),
]
SchedulerOpt = Annotated[
    Optional[str],  # noqa: UP045
    typer.Option(
        "--scheduler",
        metavar="tcp://HOST:PORT",
        help='Run on a Dask cluster (pip install "vsfs-cli[dask]"); workers must see the same paths.',
    ),
]
NoProgressOpt = Annotated[bool, typer.Option("--no-progress", help="No progress bar on stderr.")]


def _batch_settings(
    config: Path | None,
    mass: float | None,
    com_height: float | None,
    slip_threshold: float | None,
    min_slip_duration: float | None,
    formats: list[str] | None = None,
) -> Any:
    from vsfs_cli.batch.settings import BATCH_FORMATS, BatchSettings
    from vsfs_cli.writers import parse_formats

    if config is not None and not config.is_file():
        raise ConfigError(f"config file {config} not found; check the --config path")
    for flag, value in (
        ("--mass", mass),
        ("--com-height", com_height),
        ("--slip-threshold", slip_threshold),
        ("--min-slip-duration", min_slip_duration),
    ):
        if value is not None and not value > 0:
            raise ConfigError(f"{flag} {value}: must be greater than 0")
    return BatchSettings(
        mass=mass,
        com_height=com_height,
        slip_threshold=slip_threshold,
        min_slip_duration=min_slip_duration,
        config=config,
        formats=parse_formats(formats) if formats else BATCH_FORMATS,
    )


@app.command()
def batch(
    ctx: typer.Context,
    dirs: PathsArg,
    out: BatchOutOpt = Path("vsfs_out"),
    glob: GlobOpt = None,
    jobs: JobsOpt = None,
    force: Annotated[
        bool, typer.Option("--force", help="Analyse even the logs that are up to date.")
    ] = False,
    scheduler: SchedulerOpt = None,
    config: Annotated[
        Optional[Path],  # noqa: UP045
        typer.Option("--config", help="One vsfs.toml for every log (default: the nearest up the tree)."),
    ] = None,
    mass: MassOpt = None,
    com_height: ComHeightOpt = None,
    slip_threshold: ThresholdOpt = None,
    min_slip_duration: MinSlipOpt = None,
    formats: Annotated[
        Optional[list[str]],  # noqa: UP045
        typer.Option("--format", "-f", metavar="FMT[,FMT]", help="Output formats per log (default: csv)."),
    ] = None,
    no_progress: NoProgressOpt = False,
    debug: DebugOpt = False,
) -> None:
    """Analyse every log under DIRS in parallel; write per-log outputs and batch_summary.csv/json.

    Logs: .mcap, .bag, .csv, bare .db3 and ROS 2 bag directories. Parameters come from the nearest
    vsfs.toml up the tree from each log, then from the flags. Logs whose outputs are up to date (same
    content, same configuration) are skipped unless --force. Exit 1 if any log failed.
    """
    with _handled(ctx, debug):
        from vsfs_cli.batch.run import execute
        from vsfs_cli.batch.tasks import SUMMARY_CSV

        settings = _batch_settings(config, mass, com_height, slip_threshold, min_slip_duration, formats)
        result = execute(
            dirs, out, settings, glob=glob, force=force, jobs=jobs, scheduler=scheduler,
            show_progress=not no_progress,
        )  # fmt: skip
        for row in result.rows:
            if row["status"] != "ok":
                error = row["error"]
                _error(error if error.startswith(row["log"]) else f"{row['log']}: {error}")
        ok = len(result.rows) - result.failed
        typer.echo(
            f"{len(result.rows)} logs: {ok} ok ({result.skipped} up to date), {result.failed} failed;"
            f" table: {out / SUMMARY_CSV}"
        )
        if result.exit_code:
            raise typer.Exit(result.exit_code)


@app.command()
def check(
    ctx: typer.Context,
    paths: PathsArg,
    rules: Annotated[Path, typer.Option("--rules", metavar="RULES.toml", help="The [rules] to apply.")],
    junit: Annotated[
        Optional[Path],  # noqa: UP045
        typer.Option("--junit", metavar="FILE", help="Write JUnit XML: one testcase per log."),
    ] = None,
    out: Annotated[Path, typer.Option("--out", "-o", help="Where results are (re)used and written.")] = Path(
        "vsfs_out"
    ),
    output_format: Annotated[
        str, typer.Option("--format", metavar="text|github", help="github: workflow ::error annotations.")
    ] = "text",
    glob: GlobOpt = None,
    jobs: JobsOpt = None,
    scheduler: SchedulerOpt = None,
    config: Annotated[
        Optional[Path],  # noqa: UP045
        typer.Option("--config", help="One vsfs.toml for every log (default: the nearest up the tree)."),
    ] = None,
    mass: MassOpt = None,
    com_height: ComHeightOpt = None,
    slip_threshold: ThresholdOpt = None,
    min_slip_duration: MinSlipOpt = None,
    no_progress: NoProgressOpt = False,
    debug: DebugOpt = False,
) -> None:
    """Apply slip rules to logs, for CI: exit 1 if any log breaks a rule or cannot be analysed.

    Reuses up-to-date results in --out, analysing the rest."""
    with _handled(ctx, debug):
        from vsfs_cli.batch.check import format_github, format_text, run_check
        from vsfs_cli.batch.junit import write_junit

        if output_format not in ("text", "github"):
            raise ConfigError(f"--format {output_format!r}: choose text or github")
        settings = _batch_settings(config, mass, com_height, slip_threshold, min_slip_duration)
        report = run_check(
            paths, rules, out, settings, glob=glob, jobs=jobs, scheduler=scheduler,
            show_progress=not no_progress,
        )  # fmt: skip
        if junit is not None:
            write_junit(junit, report.verdicts)
        lines = format_github(report.verdicts) if output_format == "github" else format_text(report.verdicts)
        for line in lines:
            typer.echo(line)
        if report.exit_code:
            raise typer.Exit(report.exit_code)


def main() -> None:
    app(prog_name="vsfs")
