"""CSV reader: the README's columns, column map, optional groups, and errors that say where and how to fix."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from vsfs_cli import readers
from vsfs_cli.errors import ConfigError, InputError
from vsfs_cli.model.params import ChannelParams

P = ChannelParams()
BASE = ["imu_ax", "imu_ay", "imu_az", "left_fx", "left_fy", "left_fz", "right_fx", "right_fy", "right_fz",
        "zmp_x", "zmp_y"]  # fmt: skip


def frame(n: int = 50, time: str = "time_s", extra: tuple[str, ...] = ()) -> pd.DataFrame:
    k = np.arange(n, dtype=np.float64)
    data = {time: k * 1e-3 if time == "time_s" else 1_700_000_000_000_000_001 + np.arange(n) * 1_000_000}
    for i, col in enumerate(BASE + list(extra)):
        data[col] = k + 100 * i
    return pd.DataFrame(data)


def write(tmp_path: Path, df: pd.DataFrame, name: str = "log.csv") -> Path:
    path = tmp_path / name
    df.to_csv(path, index=False)
    return path


def test_design_columns_become_channels(tmp_path) -> None:
    raw = readers.read_log(write(tmp_path, frame()), P)
    assert set(raw.channels) == {"imu", "left", "right", "zmp"}
    imu = raw.channels["imu"]
    assert imu.topic == "csv:imu"
    assert imu.msgtype == "csv"
    np.testing.assert_array_equal(imu.header_ns, np.arange(50) * 1_000_000)
    np.testing.assert_array_equal(imu.log_ns, imu.header_ns)
    assert set(imu.fields) == {"ax", "ay", "az"}
    np.testing.assert_array_equal(imu.fields["az"], np.arange(50) + 200)
    assert set(raw.channels["left"].fields) == {"fx", "fy", "fz"}
    np.testing.assert_array_equal(raw.channels["zmp"].fields["y"], np.arange(50) + 1000)


def test_stamp_ns_is_exact_int64(tmp_path) -> None:
    raw = readers.read_log(write(tmp_path, frame(time="stamp_ns")), P)
    assert raw.channels["zmp"].header_ns[0] == 1_700_000_000_000_000_001  # beyond float64 precision


def test_optional_quaternion_and_torques(tmp_path) -> None:
    df = frame(extra=("left_tx", "left_ty", "left_tz"))
    df["imu_qw"], df["imu_qx"], df["imu_qy"], df["imu_qz"] = 1.0, 0.0, 0.0, 0.0
    df.loc[3, ["imu_qw", "imu_qx", "imu_qy", "imu_qz"]] = 0.0  # invalid orientation in one row
    raw = readers.read_log(write(tmp_path, df), P)
    imu = raw.channels["imu"]
    assert {"qw", "qx", "qy", "qz"} <= set(imu.fields)
    assert np.isnan(imu.fields["qw"][3])
    assert imu.fields["qw"][4] == 1
    assert set(raw.channels["left"].fields) == {"fx", "fy", "fz", "tx", "ty", "tz"}
    assert "tx" not in raw.channels["right"].fields


def test_column_map(tmp_path) -> None:
    df = frame().rename(columns={"left_fz": "Fz_L", "time_s": "t", "zmp_x": "copX"})
    columns = (("left_fz", "Fz_L"), ("time_s", "t"), ("zmp_x", "copX"))
    raw = readers.read_log(write(tmp_path, df), ChannelParams(columns=columns))
    np.testing.assert_array_equal(raw.channels["left"].fields["fz"], np.arange(50) + 500)
    np.testing.assert_array_equal(raw.channels["zmp"].fields["x"], np.arange(50) + 900)


def test_feet_can_be_swapped_with_flags(tmp_path) -> None:
    raw = readers.read_log(write(tmp_path, frame()), ChannelParams(left="csv:right", right="csv:left"))
    assert raw.channels["left"].topic == "csv:right"
    np.testing.assert_array_equal(raw.channels["left"].fields["fx"], np.arange(50) + 600)


def test_empty_cells_are_missing_samples(tmp_path) -> None:
    path = write(tmp_path, frame())
    lines = path.read_text().splitlines()
    cells = lines[5].split(",")
    cells[1] = ""
    lines[5] = ",".join(cells)
    path.write_text("\n".join(lines) + "\n")
    ax = readers.read_log(path, P).channels["imu"].fields["ax"]
    assert np.isnan(ax[4])
    assert np.isfinite(np.delete(ax, 4)).all()


def test_inventory(tmp_path) -> None:
    infos = readers.inventory(write(tmp_path, frame()), P)
    assert [(t.topic, t.role, t.count) for t in infos] == [
        ("csv:imu", "imu", 50), ("csv:left", "left", 50), ("csv:right", "right", 50), ("csv:zmp", "zmp", 50)
    ]  # fmt: skip
    assert infos[0].end_ns == 49_000_000


def test_missing_columns_named_with_the_config_key(tmp_path) -> None:
    df = frame().drop(columns=["zmp_x", "zmp_y"])
    with pytest.raises(InputError) as err:
        readers.read_log(write(tmp_path, df), P)
    msg = str(err.value)
    assert "log.csv: missing column(s) zmp_x, zmp_y" in msg
    assert "columns found: time_s, imu_ax" in msg
    assert "[channels.columns]" in msg


def test_missing_mapped_column_says_what_it_was_mapped_to(tmp_path) -> None:
    with pytest.raises(InputError, match=r"missing column\(s\) left_fz \(as 'Fz_L'\)"):
        readers.read_log(write(tmp_path, frame()), ChannelParams(columns=(("left_fz", "Fz_L"),)))


def test_missing_time_column(tmp_path) -> None:
    with pytest.raises(InputError, match=r"missing column\(s\) time_s or stamp_ns"):
        readers.read_log(write(tmp_path, frame().drop(columns=["time_s"])), P)


def test_non_numeric_cell_named_by_column_and_line(tmp_path) -> None:
    df = frame().astype({"right_fy": object})
    df.loc[7, "right_fy"] = "12,5"  # a decimal comma: quoted by pandas, so one cell
    with pytest.raises(InputError, match=r"log.csv: column 'right_fy', line 9: '12,5' is not a number"):
        readers.read_log(write(tmp_path, df), P)


def test_non_numeric_in_a_mapped_column(tmp_path) -> None:
    df = frame().rename(columns={"imu_az": "AccZ"}).astype({"AccZ": object})
    df.loc[0, "AccZ"] = "n/a?"
    with pytest.raises(InputError, match=r"column 'AccZ' \(imu_az\), line 2"):
        readers.read_log(write(tmp_path, df), ChannelParams(columns=(("imu_az", "AccZ"),)))


def test_missing_time_in_a_row(tmp_path) -> None:
    df = frame(time="stamp_ns").astype({"stamp_ns": object})
    df.loc[2, "stamp_ns"] = ""
    with pytest.raises(
        InputError, match=r"column 'stamp_ns', line 4: '' is not a number; every row needs a time"
    ):
        readers.read_log(write(tmp_path, df), P)


def test_partial_quaternion(tmp_path) -> None:
    df = frame()
    df["imu_qw"] = 1.0
    with pytest.raises(InputError, match=r"has imu_qw but not imu_qx, imu_qy, imu_qz"):
        readers.read_log(write(tmp_path, df), P)


def test_unknown_column_map_key_is_a_config_error(tmp_path) -> None:
    with pytest.raises(ConfigError, match=r"\[channels.columns\]: unknown column name\(s\) left_fxx"):
        readers.read_log(write(tmp_path, frame()), ChannelParams(columns=(("left_fxx", "a"),)))


def test_not_a_csv(tmp_path) -> None:
    path = tmp_path / "log.csv"
    path.write_bytes(b"")
    with pytest.raises(InputError, match="cannot read as CSV"):
        readers.read_log(path, P)
