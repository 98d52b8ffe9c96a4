"""Whether the flags, the config file and the log's own records describe one robot: one warning per
disagreement, naming both values, where each came from and which one the analysis uses (README,
Parameters: flags > a vsfs.toml at the log > the log's metadata > a vsfs.toml further up).

What is compared: mass, com_height and c_ymax (a flag against the file it overrides, and whichever
is used against the log's MCAP metadata record "vsfs"), `--urdf` against `[channels] urdf`, and
`[channels] imu_frame` against the IMU messages' own frame_id, and `[robot] ft_sensor_height` against
the sensor's height above the sole in the log's TF (align/sensor_height.py). A URDF file against the log's
/robot_description is compared where the reader reads both (readers/kinematics_source.py). The
simulator's second record ("vsfs_simulation": generator, seed, scenario, tf_layout, slips) holds
nothing a config sets; the foot frames are the soles, which a wrench's frame_id (the F/T sensor's)
need not name, so they are not compared."""

from __future__ import annotations

from collections.abc import Mapping

from vsfs_cli.config.loading import Config
from vsfs_cli.config.options import Options
from vsfs_cli.model.signals import SensorHeight

TOLERANCE = 0.03  # a few percent: more than rounding, less than a different robot
# ft_sensor_height against TF, in metres (a sensor 4 cm above the sole: a percentage would be nothing):
# more than a sensor's mounting or a CAD rounding, and the CoP it moves, 5 mm x f_x/f_z, stays ~1 mm
FT_HEIGHT_TOLERANCE_M = 0.005
# each robot value, the option that gives it (c_ymax has no flag: the API's keyword) and its unit
ROBOT_KEYS = (
    ("mass", "--mass", "kg"),
    ("com_height", "--com-height", "m"),
    ("c_ymax", "the c_ymax option", "m"),
)


def disagreements(
    config: Config, options: Options, metadata: Mapping[str, str], imu_frame_id: str
) -> list[str]:
    """Every disagreement of `config` (the file with the options on top) with the file it came from,
    with the log's metadata and with the IMU's frame_id, as warnings."""
    return [
        *_flags_against_file(config),
        *_against_metadata(config, options, metadata),
        *_imu_frame(config, imu_frame_id),
    ]


def _differ(a: float, b: float) -> bool:
    return abs(a - b) > TOLERANCE * max(abs(a), abs(b))


def _flags_against_file(config: Config) -> list[str]:
    """A flag that overrides a robot value or the URDF the config file gives otherwise."""
    out = []
    units = {key: unit for key, _, unit in ROBOT_KEYS}
    flags = {key: flag for key, flag, _ in ROBOT_KEYS}
    for key, file_value in config.replaced:
        if key == "urdf":
            used = str(config.channels.urdf)
            if used != file_value:
                out.append(f"--urdf {used} disagrees with [channels] urdf = {file_value} in {config.source};"
                           f" the analysis uses --urdf {used}")  # fmt: skip
            continue
        given, file_value = getattr(config.robot, key), float(file_value)
        if _differ(given, file_value):
            unit = units[key]
            out.append(
                f"{key} {given:g} {unit} from {flags[key]} disagrees with {file_value:g} {unit} in"
                f" {config.source}; the analysis uses {flags[key]}'s {given:g} {unit}: check that the file"
                " belongs to this robot"
            )
    return out


def _against_metadata(config: Config, options: Options, metadata: Mapping[str, str]) -> list[str]:
    """A robot value from an option or a config file that differs from the log's own metadata by more
    than a few percent: one of them describes another robot. A file above the log's folder yields."""
    out = []
    for key, flag, unit in ROBOT_KEYS:
        given = getattr(config.robot, key)
        if given is None or key not in metadata:
            continue
        try:
            logged = float(metadata[key])
        except ValueError:
            continue
        if not (logged > 0 and _differ(given, logged)):
            continue
        if key in config.below_metadata:
            out.append(
                f"{key} {given:g} {unit} from {config.source}, found above the log's folder, disagrees with"
                f" the log's metadata ({logged:g} {unit}); the analysis uses the metadata's {logged:g} {unit}"
                f" (a vsfs.toml beside the log, --config or {flag} would win)"
            )
            continue
        source = flag if getattr(options, key) is not None else str(config.source or "the config")
        out.append(
            f"{key} {given:g} {unit} from {source} disagrees with the log's metadata ({logged:g} {unit});"
            f" the analysis uses {given:g} {unit}: check that the config belongs to this robot"
        )
    return out


def ft_sensor_height(config: Config, heights: tuple[SensorHeight, ...]) -> list[str]:
    """[robot] ft_sensor_height (the default 0 when no file sets it) against the height of the F/T
    sensor frame above the sole frame in the log's TF, per leg TF gives it: one warning for the legs
    off by more than FT_HEIGHT_TOLERANCE_M. The analysis keeps the configured height."""
    used = config.robot.ft_sensor_height
    off = [h for h in heights if abs(h.height_m - used) > FT_HEIGHT_TOLERANCE_M]
    if not off:
        return []
    source = f"[robot] ft_sensor_height in {config.source}" if config.source else "the default"
    logged = ", ".join(f"{h.sole} -> {h.sensor} {h.height_m:.3f} m" for h in off)
    return [
        f"ft_sensor_height {used:g} m from {source} disagrees with the log's TF ({logged}); the analysis"
        f" uses {used:g} m, which places the feet's centres of pressure: check that the config belongs to"
        " this robot"
    ]


def _imu_frame(config: Config, imu_frame_id: str) -> list[str]:
    """[channels] imu_frame naming another frame than the IMU messages' header does."""
    configured = config.channels.imu_frame
    if not configured or not imu_frame_id or configured.lstrip("/") == imu_frame_id.lstrip("/"):
        return []
    return [
        f"[channels] imu_frame = {configured!r} in {config.source or 'the config'} disagrees with the IMU"
        f" messages' frame_id {imu_frame_id!r}; the analysis uses {configured!r}"
    ]
