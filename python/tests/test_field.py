"""magswarm.field against the developer test sets of crates/geomag/tests/data
(pyIGRF14 on the exact WGS84 ellipsoid, pygeomag for WMM2025) and the CLI."""

import json

import numpy as np
import pytest

import magswarm
from conftest import REPO, cli_error

DATA = REPO / "crates" / "geomag" / "tests" / "data"
COLUMNS = ["X_nT", "Y_nT", "Z_nT", "F_nT", "H_nT", "D_deg", "I_deg",
           "dX_nT_per_yr", "dY_nT_per_yr", "dZ_nT_per_yr", "dF_nT_per_yr"]
# The tolerances of crates/geomag/tests/reference_values.rs.
FIELD_TOL_NT = 0.01
ANGLE_TOL_DEG = 1e-3
SV_TOL_NT_PER_YR = 1e-3
TOLERANCES = [FIELD_TOL_NT] * 5 + [ANGLE_TOL_DEG] * 2 + [SV_TOL_NT_PER_YR] * 4


def reference(name):
    table = np.genfromtxt(DATA / f"{name}_testvalues.csv", delimiter=",", names=True)
    assert len(table) >= 20
    return table


@pytest.mark.parametrize("model", ["igrf14", "wmm2025"])
def test_field_matches_the_reference_values(model):
    ref = reference(model)
    got = magswarm.field(ref["lat_deg"], ref["lon_deg"], ref["height_km"],
                         ref["date_decimal_year"], model=model)
    for name, tol in zip(COLUMNS, TOLERANCES):
        assert got[name].shape == ref.shape
        err = np.abs(got[name] - ref[name])
        assert err.max() <= tol, f"{model} {name}: max |err| {err.max():.3g} at row {err.argmax() + 2}"


def test_montreal_on_the_papers_day():
    # data/README.md: 45.50 N, 73.57 W, 0.05 km, 2015-05-25 00:00 UT -> F = 54043.44 nT.
    for date in [2015 + 144 / 365, "2015-05-25", np.datetime64("2015-05-25T00:00:00")]:
        f = magswarm.field(45.5, -73.57, 0.05, date)
        assert f["F_nT"].shape == ()
        assert abs(float(f["F_nT"]) - 54043.44) < FIELD_TOL_NT


def test_datetime64_and_strings_equal_decimal_years():
    times = np.array(["2015-05-25T13:45:00", "2024-02-29T23:59:59.5"], dtype="datetime64[ms]")
    years = [magswarm.field(45.5, -73.57, 0.05, str(t) + "Z")["X_nT"] for t in times]
    by_datetime = magswarm.field(45.5, -73.57, 0.05, times)["X_nT"]
    assert np.array_equal(by_datetime, np.array(years))


def test_scalars_and_arrays_broadcast():
    lat = np.array([[10.0], [-30.0]])          # (2, 1)
    lon = np.array([0.0, 90.0, -120.0])        # (3,)
    f = magswarm.field(lat, lon, 0.0, 2020.0)
    assert set(COLUMNS) <= set(f) and all(v.shape == (2, 3) for v in f.values())
    one = magswarm.field(-30.0, 90.0, 0.0, 2020.0)
    assert all(f[k][1, 1] == one[k] for k in f)
    x, y, z = f["X_nT"], f["Y_nT"], f["Z_nT"]
    assert np.allclose(np.sqrt(x * x + y * y + z * z), f["F_nT"], rtol=1e-12)


def test_a_coefficient_file_gives_the_builtin_model():
    path = REPO / "crates" / "geomag" / "data" / "WMM2025.COF"
    ref = reference("wmm2025")
    a = magswarm.field(ref["lat_deg"], ref["lon_deg"], ref["height_km"], ref["date_decimal_year"], model=path)
    b = magswarm.field(ref["lat_deg"], ref["lon_deg"], ref["height_km"], ref["date_decimal_year"], model="wmm2025")
    for name in COLUMNS:
        assert np.allclose(a[name], b[name], rtol=0, atol=1e-9)


def test_the_cli_gives_the_same_point(cli):
    done = cli("field", "--lat", 45.5, "--lon", -73.57, "--height-km", 0.05, "--date", "2015-05-25", "--json")
    want = json.loads(done.stdout)
    got = magswarm.field(45.5, -73.57, 0.05, "2015-05-25")
    for name, value in got.items():
        assert float(value) == want[name], name


@pytest.mark.parametrize("args, message", [
    ((91.0, 0.0, 0.0, 2020.0), "latitude 91 deg is outside -90 to 90"),
    ((0.0, 0.0, 7000.0, 2020.0), "height 7000 km is outside -20 to 6000 km"),
    ((0.0, float("nan"), 0.0, 2020.0), "longitude is not a finite number"),
    ((0.0, 0.0, 0.0, 2035.0), "date 2035 is outside the model's validity 1900 to 2030"),
    ((0.0, 0.0, 0.0, "25 May 2015"), "cannot read the date"),
    ((0.0, 0.0, 0.0, np.datetime64("NaT")), "NaT is not a time"),
    (([0.0, 91.0], 0.0, 0.0, 2020.0), "point 1: latitude 91 deg is outside -90 to 90"),
    (([0.0, 1.0, 2.0], [0.0, 1.0], 0.0, 2020.0), "do not broadcast together"),
    ((0.0, 0.0, 0.0, "2020"), None),  # a good one among the bad
])
def test_bad_input_raises_value_error(args, message):
    if message is None:
        assert magswarm.field(*args)["F_nT"] > 0
        return
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)")):
        magswarm.field(*args)


def test_bad_points_say_what_the_cli_says(cli):
    done = cli("field", "--lat", 91, "--lon", 0, "--height-km", 0, "--date", 2020, expect=2)
    with pytest.raises(ValueError) as e:
        magswarm.field(91.0, 0.0, 0.0, 2020.0)
    # The CLI puts which flags in front: "bad position (--lat, --lon, --height-km): ...".
    assert cli_error(done).endswith(": " + str(e.value))
    done = cli("field", "--lat", 0, "--lon", 0, "--height-km", 0, "--date", 2020, "--model", "nosuch", expect=2)
    with pytest.raises(ValueError) as e:
        magswarm.field(0.0, 0.0, 0.0, 2020.0, model="nosuch")
    assert str(e.value) == cli_error(done)
