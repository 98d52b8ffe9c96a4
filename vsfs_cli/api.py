"""vsfs from Python: analyse a log or a DataFrame in memory, look at the result, write what the CLI writes.

    import vsfs_cli

    result = vsfs_cli.analyze("walk.mcap", mass=42.0, com_height=0.8, start=10, end=70)
    result.events                   # one row per slip event
    result.slip["slip_left_x"]      # per grid step, indexed by time_s
    result.write("vsfs_out")        # the CLI's files, byte for byte

`vsfs analyze` runs exactly this: `analyze_log` below is `analyze` then `Result.write`. Errors are the
CLI's: `ConfigError` (a bad option or config file: exit 2 in the CLI) and `InputError` (a log that
cannot be analysed: exit 3), both `VsfsError`s with the same one-line messages. Nothing here prints
or exits.
"""

from __future__ import annotations

import dataclasses
import uuid
from collections.abc import Mapping, Sequence
from datetime import datetime
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING, Any

from vsfs_cli.config.loading import Config, RobotConfig, load_config
from vsfs_cli.config.options import Options
from vsfs_cli.engine.compute import Computed, OnPhase, compute, compute_raw
from vsfs_cli.engine.outputs import plan_outputs
from vsfs_cli.engine.write import Written, output_job, summary_of, write_outputs
from vsfs_cli.errors import ConfigError, InputError, VsfsError
from vsfs_cli.version import __version__
from vsfs_cli.writers import DEFAULT_FORMATS, output_stem, recording_writer

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.figure import Figure

    from vsfs_cli.model.meter import ReadMeter
    from vsfs_cli.model.params import Detector, RobotParams, Split, TimeSource
    from vsfs_cli.model.signals import Analysis, Signals

# the public API, the same list as the package's (vsfs_cli.__all__, which loads these lazily)
__all__ = ["ConfigError", "InputError", "Result", "VsfsError", "__version__", "analyze", "analyze_frame"]

TimeLike = str | float | int | datetime


class Result:
    """One analysed log, in memory. Nothing is written until `write`.

    Tables (pandas; forces in N, positions in m, velocities in m/s, accelerations in m/s², times in s,
    world frame, x and y horizontal):

    - `slip`: one row per grid step (1 ms), indexed by `time_s` (s since the first row); its columns are
      the other columns of `<stem>.slip.csv`, in its order, at full float64 precision where the CSV
      is fixed point. See README, Outputs, for each column.
    - `events`: `<stem>.events.csv` (one row per slip event, by start).
    - `steps`: `<stem>.steps.csv` (one row per stance of each leg, by start).

    Example (a short simulated walk, made on the spot):

        >>> import vsfs_cli
        >>> from vsfs_cli.sim.logfiles import example_log
        >>> r = vsfs_cli.analyze(example_log(), mass=114.0, com_height=0.8)
        >>> r.slip.index.name, list(r.slip.reset_index().columns[:3])
        ('time_s', ['time_s', 'stamp_ns', 'com_x'])
        >>> list(r.events.columns[:3]), list(r.steps.columns[:2])
        (['leg', 'start_stamp_ns', 'end_stamp_ns'], ['leg', 'step'])
    """

    def __init__(self, computed: Computed, on_phase: OnPhase | None = None) -> None:
        self._c = computed
        self._on_phase = on_phase  # told each phase of writing, as of computing
        self._warnings = computed.warnings
        self._outputs: tuple[Path, ...] = ()
        self._kept: tuple[Path, ...] = ()
        self._written: dict[str, Any] | None = None

    def __repr__(self) -> str:
        n = len(self._c.analysis.events)
        return f"<vsfs Result {self._c.stem}: {len(self._c.signals)} rows, {n} slip events>"

    # --- what went in --------------------------------------------------------------------------

    @property
    def log_path(self) -> Path:
        return self._c.log_path

    @property
    def stem(self) -> str:
        """The name the output files carry (`<stem>.slip.csv`, ...)."""
        return self._c.stem

    @property
    def config(self) -> Config:
        """The configuration used (file, then options); its robot is `robot`, as resolved."""
        robot = self._c.robot
        resolved = RobotConfig(robot.mass, robot.com_height, robot.c_ymax, robot.ft_sensor_height)
        return dataclasses.replace(self._c.config, robot=resolved)

    @property
    def robot(self) -> RobotParams:
        """Mass (kg), CoM height (m), c_ymax: as resolved (options, config, then the log's metadata);
        the same values as `config.robot`."""
        return self._c.robot

    # --- what came out -------------------------------------------------------------------------

    @property
    def analysis(self) -> Analysis:
        """The numpy result the writers take (`vsfs_cli.model.signals.Analysis`)."""
        return self._c.analysis

    @property
    def signals(self) -> Signals:
        """The inputs on the 1 ms grid (`vsfs_cli.model.signals.Signals`)."""
        return self._c.signals

    @property
    def warnings(self) -> tuple[str, ...]:
        """What the CLI prints as warnings (clock trouble, gaps, a short log, ...; after `write`, also
        what it found of earlier runs in the output folder)."""
        return self._warnings

    @property
    def outputs(self) -> tuple[Path, ...]:
        """The files the last `write` wrote, the summary last; () before."""
        return self._outputs

    @property
    def kept(self) -> tuple[Path, ...]:
        """The files of an earlier run of the same input and configuration that the last `write` kept
        beside its own (the summary and the run record list them too); () before."""
        return self._kept

    @cached_property
    def slip(self) -> pd.DataFrame:
        """The slip table (see the class docstring), indexed by `time_s`."""
        import pandas as pd

        from vsfs_cli.writers.csv_writer import slip_columns

        frame = pd.DataFrame(slip_columns(self._c.analysis.estimate))
        return frame.set_index("time_s")

    @cached_property
    def events(self) -> pd.DataFrame:
        """The slip events as `<stem>.events.csv` holds them (empty, with its columns, if none)."""
        import pandas as pd

        from vsfs_cli.writers.csv_writer import EVENT_COLUMNS, event_rows

        stamps = self._c.analysis.estimate.stamp_ns
        rows = event_rows(self._c.analysis.events, int(stamps[0]) if len(stamps) else 0)
        return pd.DataFrame(rows, columns=list(EVENT_COLUMNS)).astype({"leg": str})  # str even when empty

    @cached_property
    def steps(self) -> pd.DataFrame:
        """One row per stance of each leg, as `<stem>.steps.csv` has it."""
        import pandas as pd

        from vsfs_cli.writers import csv_writer

        stamps = self._c.analysis.estimate.stamp_ns
        t0 = int(stamps[0]) if len(stamps) else 0
        rows = []
        for step in self._c.analysis.steps:
            row = dataclasses.asdict(step)
            row["start_stamp_ns"], row["end_stamp_ns"] = row.pop("start_ns"), row.pop("end_ns")
            row["start_s"] = (row["start_stamp_ns"] - t0) / 1e9
            row["end_s"] = (row["end_stamp_ns"] - t0) / 1e9
            rows.append(row)
        return pd.DataFrame(rows, columns=list(csv_writer.STEP_COLUMNS))

    @property
    def summary(self) -> dict[str, Any]:
        """What `<stem>.summary.json` holds; its `outputs` are those of the last `write` ([] before)."""
        if self._written is None:
            return summary_of(self._c)
        return self._written

    # --- views ---------------------------------------------------------------------------------

    def plot(self) -> Figure:
        """The PNG report's figure (`--format png`) as a matplotlib Figure, e.g. for a notebook.

        >>> import vsfs_cli
        >>> from vsfs_cli.sim.logfiles import example_log
        >>> fig = vsfs_cli.analyze(example_log(), mass=114.0, com_height=0.8).plot()
        >>> len(fig.axes)
        5
        """
        import matplotlib.pyplot as plt

        from vsfs_cli.writers.png_writer import figure

        fig: Figure = figure(output_job(self._c, Path(".")), plt)
        return fig

    def to_rerun(self, recording: Any = None) -> Any:
        """Log the `.rrd` recording (blueprint included) into a live Rerun recording: `recording`, else
        the current one (`rr.init`), else a new one named "vsfs"; in a notebook `rr.notebook_show()` then
        shows it. Returns the recording used.

            >>> import rerun as rr, vsfs_cli
            >>> from vsfs_cli.sim.logfiles import example_log
            >>> rec = rr.RecordingStream("walks")
            >>> memory = rec.memory_recording()  # in a notebook: rr.init("walks"), then rr.notebook_show()
            >>> vsfs_cli.analyze(example_log(), mass=114.0, com_height=0.8).to_rerun(rec) is rec
            True
            >>> len(memory.drain_as_bytes()) > 100_000
            True
        """
        # through the writer registry, as every output: only the rrd writer knows rerun
        return recording_writer().log_into(output_job(self._c, Path(".")), recording)

    def write(
        self,
        out_dir: Path | str = "vsfs_out",
        formats: Sequence[str] | str = DEFAULT_FORMATS,
        *,
        compression: str = "zstd",
        include_input: bool = False,
    ) -> list[Path]:
        """Write the CLI's files for `formats` (csv, mcap, rrd, png, parquet, foxglove, plotjuggler) and
        `<stem>.summary.json` into out_dir; the same bytes as `vsfs analyze --format ...`. Returns the
        files, the summary last. `include_input` is `--mcap-include-input`.

            >>> import vsfs_cli
            >>> from vsfs_cli.sim.logfiles import example_log
            >>> r = vsfs_cli.analyze(example_log(), mass=114.0, com_height=0.8)
            >>> [p.name for p in r.write("vsfs_out", formats="csv,mcap,foxglove")][-3:]
            ['walk.slip.mcap', 'walk.foxglove.json', 'walk.summary.json']
        """
        c = self._c
        plan = plan_outputs(c.log_path if c.from_file else None, out_dir, c.stem, formats, compression,
                            include_input)  # fmt: skip
        self._record(write_outputs(c, plan, on_phase=self._on_phase))
        return list(self._outputs)

    def _record(self, done: Written) -> None:
        self._written, self._warnings = done.summary, done.warnings
        self._outputs, self._kept = tuple(done.files), tuple(done.kept)


def analyze(
    log: Path | str,
    *,
    mass: float | None = None,
    com_height: float | None = None,
    config: Path | str | None = None,
    start: TimeLike | None = None,
    end: TimeLike | None = None,
    c_ymax: float | None = None,
    slip_threshold: float | None = None,
    min_slip_duration: float | None = None,
    split: Split | None = None,
    detector: Detector | None = None,
    imu: str | None = None,
    left: str | None = None,
    right: str | None = None,
    zmp: str | None = None,
    time_source: TimeSource | None = None,
    include_input: bool = False,
) -> Result:
    """Analyse one log (.mcap, .bag, ROS 2 bag directory, .csv) in memory; write nothing.

    mass (kg) and com_height (m) may also come from the config file or the log's metadata. config: a
    vsfs.toml (None: the one beside the log, else in the working directory). start / end: the time
    window, seconds since the log's first message or an absolute time (ns since the epoch, ISO 8601,
    a datetime), as `--start` / `--end`. The other keywords are the flags of `vsfs analyze` of the same
    name (`slip_threshold` is `--slip-threshold`, ...; README, Parameters); `c_ymax` (m) fixes the
    largest lateral CoM excursion. include_input: keep the decoded channels for
    `write(..., include_input=True)` (`--mcap-include-input`).

        >>> import vsfs_cli
        >>> from vsfs_cli.sim.logfiles import example_log
        >>> r = vsfs_cli.analyze(example_log(), mass=114.0, com_height=0.8, start=1.0, end=4.0,
        ...                      slip_threshold=20.0)
        >>> float(r.slip.index[-1]) <= 3.0, r.summary["parameters"]["detect"]["slip_threshold"]
        (True, 20.0)
    """
    options = Options(
        config=None if config is None else Path(config), mass=mass, com_height=com_height,
        start=_bound(start), end=_bound(end), c_ymax=c_ymax, slip_threshold=slip_threshold,
        min_slip_duration=min_slip_duration, split=split, detector=detector, imu=imu, left=left,
        right=right, zmp=zmp, time_source=time_source,
    )  # fmt: skip
    return Result(compute(Path(log), options, include_input=include_input))


def analyze_frame(
    df: pd.DataFrame,
    *,
    mass: float,
    com_height: float,
    time_column: str = "time_s",
    columns: Mapping[str, str] | None = None,
    config: Path | str | None = None,
    start: TimeLike | None = None,
    end: TimeLike | None = None,
    name: str = "frame",
    c_ymax: float | None = None,
    slip_threshold: float | None = None,
    min_slip_duration: float | None = None,
    split: Split | None = None,
    detector: Detector | None = None,
    imu: str | None = None,
    left: str | None = None,
    right: str | None = None,
    zmp: str | None = None,
    time_source: TimeSource | None = None,
) -> Result:
    """`analyze` on a pandas DataFrame in memory, in the CSV input layout (README, Inputs).

    time_column: the time in seconds (or "stamp_ns", integer nanoseconds), a column or the index. Without
    such a column the index is the time: a DatetimeIndex (absolute; naive is UTC), a TimedeltaIndex, or
    a numeric index in seconds (not pandas' default row numbers).
    columns: vsfs names to the frame's (e.g. {"left_fx": "Fx_L"}), as `[channels.columns]`. name: what
    the outputs are named after (`<name>.slip.csv`). config: a vsfs.toml (None: the defaults; a frame
    has no folder to find one in). The other keywords are those of `analyze`.

        >>> import pandas as pd, vsfs_cli
        >>> from vsfs_cli.sim.logfiles import example_log
        >>> df = pd.read_csv(example_log()).rename(columns={"left_fx": "Fx_L"})
        >>> r = vsfs_cli.analyze_frame(df, mass=114.0, com_height=0.8, columns={"left_fx": "Fx_L"})
        >>> r.stem, len(r.slip) > 6000
        ('frame', True)
    """
    options = Options(
        mass=mass, com_height=com_height, start=_bound(start), end=_bound(end), c_ymax=c_ymax,
        slip_threshold=slip_threshold, min_slip_duration=min_slip_duration, split=split, detector=detector,
        imu=imu, left=left, right=right, zmp=zmp, time_source=time_source,
    )  # fmt: skip
    mapped = dict(columns or {})
    frame = df
    if time_column in frame.columns or (time_column == "time_s" and "stamp_ns" in frame.columns):
        if time_column not in ("stamp_ns", "time_s") and time_column not in mapped.values():
            mapped.setdefault("time_s", time_column)  # seconds; a ns column: columns={"stamp_ns": name}
    else:
        frame = _time_from_index(df, time_column, name)
    base = load_config(None if config is None else Path(config))
    if mapped:
        merged = {**dict(base.channels.columns), **mapped}
        base = dataclasses.replace(
            base, channels=dataclasses.replace(base.channels, columns=tuple(sorted(merged.items())))
        )
    cfg = base.with_options(options)
    from vsfs_cli.readers import read_frame

    raw = read_frame(frame, cfg.channels, name)
    # a table has no file to hash: a fresh id, so its outputs never count as those of an earlier run
    unique = uuid.uuid4().hex
    return Result(
        compute_raw(raw, cfg, Path(name), output_stem(name), unique, from_file=False, options=options)
    )


def _time_from_index(df: pd.DataFrame, time_column: str, name: str) -> pd.DataFrame:
    """The frame with its index as the time column the CSV reader takes: `stamp_ns` from a
    DatetimeIndex (ns since the epoch) or a TimedeltaIndex, `time_s` from a numeric index (seconds;
    `stamp_ns` if it is named so)."""
    import pandas as pd

    index = df.index
    default = time_column == "time_s"
    if index.name != time_column and not default:
        raise InputError(f"{name}: no column or index named {time_column!r}; pass time_column=")
    if isinstance(index, pd.DatetimeIndex | pd.TimedeltaIndex):
        column, values = "stamp_ns", index.as_unit("ns").asi8  # tz-aware: UTC; naive: taken as UTC
    elif (
        pd.api.types.is_numeric_dtype(index.dtype)
        and not pd.api.types.is_bool_dtype(index.dtype)
        and not (isinstance(index, pd.RangeIndex) and index.name is None)
    ):
        column = "stamp_ns" if "stamp_ns" in (index.name, time_column) else "time_s"
        values = index.to_numpy()
    else:
        kind = (
            "pandas' default row numbers" if isinstance(index, pd.RangeIndex) else f"a {type(index).__name__}"
        )
        raise InputError(
            f"{name}: no time column (time_s in seconds, or stamp_ns) and the index is {kind}; give the"
            " time as a column (time_column=) or as the index: a DatetimeIndex, a TimedeltaIndex, or a"
            " numeric index in seconds"
        )
    frame = df.reset_index(drop=True)
    frame.insert(0, column, values)
    return frame


def analyze_log(
    log: Path | str, options: Options, *, on_phase: OnPhase | None = None, meter: ReadMeter | None = None,
    input_sha256: str | None = None,
) -> Result:  # fmt: skip
    """What `vsfs analyze` (and each log of `vsfs batch`) does: the outputs are planned and checked
    first (formats, --out writable, no log overwritten), then the log is analysed and written
    (engine/run.py), as a `Result`. Not in `__all__`: the CLI's and batch's way in.

        >>> from vsfs_cli.config.options import Options
        >>> from vsfs_cli.sim.logfiles import example_log
        >>> options = Options(out_dir="vsfs_out", formats=("csv",), start="1")
        >>> [p.name for p in analyze_log(example_log(), options).outputs]
        ['walk.slip.csv', 'walk.events.csv', 'walk.steps.csv', 'walk.summary.json']
    """
    from vsfs_cli.engine.run import run_log

    done = run_log(log, options, on_phase=on_phase, meter=meter, input_sha256=input_sha256)
    result = Result(done.computed, on_phase)
    result._record(done.written)
    return result


def _bound(value: TimeLike | None) -> str | float | None:
    """A window bound as `Options` takes it: a datetime as ISO 8601 text, the rest as given."""
    return value.isoformat() if isinstance(value, datetime) else value
