"""magswarm.read_log: logio's reader as columns, with the CLI's messages on bad input."""

import numpy as np
import pytest

import magswarm
from conftest import REPO, cli_error, columns

# PX4's sample log in pyulog's repository (../shared/realdata; README.md there).
ULOG = REPO.parent / "shared" / "realdata" / "px4_ulog_pyulog" / "sample_log_small.ulg"

LOG = """utc,t_s,mx_uT,my_uT,mz_uT,lat_deg,lon_deg,height_m,ax,ay,az,speed_mps,course_deg,section
2015-05-25T14:00:00Z,0.0,20.5,-3.25,45.0,45.5,-73.57,24.5,0.1,0.2,-9.8,3.5,90,
2015-05-25T14:00:00.5Z,0.5,20.0,-3.5,45.5,,,,,,,,,tunnel
2015-05-25T14:00:01Z,1.0,19.5,-3.0,44.75,0,0,0,0.0,0.1,-9.7,,,tunnel
"""


def test_columns_come_back_per_row(tmp_path):
    path = tmp_path / "log.csv"
    path.write_text(LOG)
    log = magswarm.read_log(path)
    assert log["unit"] == "uT"
    assert log["mag"].shape == (3, 3) and log["mag"].dtype == np.float64
    assert log["mag"][2].tolist() == [19.5, -3.0, 44.75]
    assert log["t_s"].tolist() == [0.0, 0.5, 1.0]
    assert log["start_utc"] == np.datetime64("2015-05-25T14:00:00", "ns")
    # Empty GPS cells and a receiver's 0, 0 are "no fix" (NaN).
    assert log["lat_deg"][0] == 45.5 and np.isnan(log["lat_deg"][1:]).all()
    assert log["height_m"][0] == 24.5
    assert log["accel"][0].tolist() == [0.1, 0.2, -9.8] and np.isnan(log["accel"][1]).all()
    assert log["speed_mps"][0] == 3.5 and np.isnan(log["speed_mps"][1])
    assert log["section"].tolist() == ["", "tunnel", "tunnel"]


def test_the_unit_and_start_can_be_given(tmp_path):
    path = tmp_path / "log.csv"
    path.write_text("t_s,mx,my,mz\n0,0.2,0.1,0.4\n1,0.3,0.1,0.4\n")
    log = magswarm.read_log(path, mag_unit="gauss", start_utc="2015-05-25T14:00:00Z")
    assert log["unit"] == "gauss"
    assert log["start_utc"] == np.datetime64("2015-05-25T14:00:00", "ns")
    assert set(log) == {"mag", "t_s", "unit", "name", "start_utc"}
    assert log["name"] == str(path)
    with pytest.raises(ValueError, match="gauss, mG, uT, nT"):
        magswarm.read_log(path, mag_unit="tesla")
    with pytest.raises(ValueError, match="--start"):
        magswarm.read_log(path, mag_unit="gauss", start_utc="yesterday")


BAD_LOGS = {
    "a_bad_number": "t_s,mx,my,mz\n0,0.2,0.1,0.4\n1,0.3,abc,0.4\n",
    "time_going_back": "t_s,mx,my,mz\n1,0.2,0.1,0.4\n0.5,0.3,0.1,0.4\n",
    "no_mz": "t_s,mx,my\n0,0.2,0.1\n",
    "header_only": "t_s,mx,my,mz\n",
    "half_a_fix": "t_s,mx,my,mz,lat_deg,lon_deg\n0,0.2,0.1,0.4,45,\n",
}


@pytest.mark.parametrize("name", sorted(BAD_LOGS))
def test_bad_logs_raise_the_clis_message(tmp_path, cli, name):
    path = tmp_path / f"{name}.csv"
    path.write_text(BAD_LOGS[name])
    with pytest.raises(ValueError) as e:
        magswarm.read_log(path, mag_unit="gauss")
    done = cli("calibrate", "--input", path, "--output", tmp_path / "out.csv", "--mag-unit", "gauss", expect=2)
    assert str(e.value) == cli_error(done)


def test_a_missing_file_raises_the_clis_message(tmp_path, cli):
    path = tmp_path / "nosuch.csv"
    with pytest.raises(ValueError) as e:
        magswarm.read_log(path)
    done = cli("calibrate", "--input", path, "--output", tmp_path / "out.csv", expect=2)
    assert str(e.value) == cli_error(done)


@pytest.mark.skipif(not ULOG.is_file(), reason=f"{ULOG} absent (../shared/realdata)")
def test_a_ulog_reads_as_convert_writes_it(tmp_path, cli):
    log = magswarm.read_log(ULOG)
    cli("convert", "--raw-field", "--input", ULOG, "--output", tmp_path / "ulg.csv")
    csv = columns(tmp_path / "ulg.csv")
    n = len(csv["t_s"])
    # A v1.11 log holds no raw field: vehicle_magnetometer (319 samples) is
    # taken over the sparser sensor_mag (6), as convert does.
    assert n == 319 and log["mag"].shape == (n, 3) and log["unit"] == "uT"
    assert log["name"] == f"{ULOG} (as CSV)"
    for k, c in enumerate(["mx_uT", "my_uT", "mz_uT"]):
        assert log["mag"][:, k].tolist() == csv[c].tolist(), c
    for c in ["t_s", "lat_deg", "lon_deg", "height_m", "speed_mps", "course_deg"]:
        assert np.array_equal(log[c], csv[c], equal_nan=True), c
    assert np.array_equal(log["accel"], np.column_stack([csv["ax"], csv["ay"], csv["az"]]))
    # The UTC of t_s = 0 goes through f64 Unix seconds: to the microsecond
    # that convert writes (the first sample's, 2021-04-21T06:30:58.452545Z).
    first = np.datetime64(csv["utc"][0].rstrip("Z"), "ns")
    assert str(first) == "2021-04-21T06:30:58.452545000"
    assert abs(log["start_utc"] - first) < np.timedelta64(1, "us")
    fixes = log["lat_deg"][np.isfinite(log["lat_deg"])]
    assert len(fixes) == 32 and 63.41 < fixes[0] < 63.42


def test_mag_topic_picks_the_topic_as_convert_does(tmp_path, cli):
    if not ULOG.is_file():
        pytest.skip(f"{ULOG} absent (../shared/realdata)")
    log = magswarm.read_log(ULOG, mag_topic="sensor_mag")
    cli("convert", "--raw-field", "--mag-topic", "sensor_mag", "--input", ULOG,
        "--output", tmp_path / "ulg.csv")
    csv = columns(tmp_path / "ulg.csv")
    assert len(csv["t_s"]) == 6 and log["mag"].shape == (6, 3)
    for k, c in enumerate(["mx_uT", "my_uT", "mz_uT"]):
        assert log["mag"][:, k].tolist() == csv[c].tolist(), c


def test_a_missing_magnetometer_instance_raises_the_clis_message(tmp_path, cli):
    if not ULOG.is_file():
        pytest.skip(f"{ULOG} absent (../shared/realdata)")
    with pytest.raises(ValueError) as e:
        magswarm.read_log(ULOG, mag_instance=7)
    done = cli("convert", "--raw-field", "--mag-instance", 7, "--input", ULOG,
               "--output", tmp_path / "ulg.csv", expect=2)
    assert str(e.value) == cli_error(done)
