"""magswarm.calibrate: the simulated route given as numpy arrays calibrates to
the CLI's bits on the same log and seed, and bad input raises the CLI's message."""

import json

import numpy as np
import pytest

import magswarm
from conftest import by_arrays, cli_error, columns, same_bits

# The README's figure is 1.3 deg outside the distorted sections.
HEADING_RMS_MAX_DEG = 1.5


@pytest.fixture(scope="module")
def cal(route):
    """The route calibrated from arrays, named as the CLI names the file."""
    d, log, _ = route
    return by_arrays(log, name=str(d / "route.csv"))


def wrap180(d):
    return (d + 180.0) % 360.0 - 180.0


def test_arrays_calibrate_to_the_clis_bits(route, cal):
    d, log, cli_out = route
    cli_cal = np.column_stack([cli_out["mx_cal"], cli_out["my_cal"], cli_out["mz_cal"]])
    assert cal.calibrated.shape == (len(log["t_s"]), 3)
    assert same_bits(cal.calibrated, cli_cal)
    for ours, theirs in [(cal.F_ref, "F_ref"), (cal.err, "err"), (cal.heading_deg, "heading_deg"),
                         (cal.heading_true_deg, "heading_true_deg")]:
        assert same_bits(ours, cli_out[theirs]), theirs
    assert cal.summary == json.loads((d / "summary.json").read_text())
    assert json.loads(cal.to_json()) == json.loads((d / "params.json").read_text())
    assert (cal.method, cal.verdict) == ("vector", "pass")
    assert cal.bias.shape == (3,) and cal.soft_iron.shape == (3, 3)


def test_heading_against_the_simulated_truth(route, cal):
    _, log, _ = route
    clean = log["section"] == ""  # outside the two distorted sections
    assert 0.5 * len(clean) < clean.sum() < len(clean)
    rms = np.sqrt(np.mean(wrap180(cal.heading_true_deg - log["true_heading_deg"])[clean] ** 2))
    assert rms <= HEADING_RMS_MAX_DEG, rms


def test_read_log_feeds_calibrate(route):
    d, log, cli_out = route
    cal = magswarm.calibrate(**magswarm.read_log(d / "route.csv"), seed=1)
    cli_cal = np.column_stack([cli_out["mx_cal"], cli_out["my_cal"], cli_out["mz_cal"]])
    assert same_bits(cal.calibrated, cli_cal)


def test_apply_save_and_load_give_the_same_parameters(route, cal, tmp_path):
    _, log, _ = route
    mag = np.column_stack([log["mx"], log["my"], log["mz"]])
    assert same_bits(cal.apply(mag), cal.calibrated)
    cal.save(tmp_path / "params.json")
    again = magswarm.load_params(tmp_path / "params.json")
    assert same_bits(again.bias, cal.bias) and same_bits(again.soft_iron, cal.soft_iron)
    assert same_bits(again.apply(mag[:10]), cal.calibrated[:10])


def test_the_clis_apply_gives_the_same_bits(route, cli):
    # The params file reads back to the bits it was written from.
    d, _, cli_out = route
    cli("apply", "--params", d / "params.json", "--input", d / "route.csv", "--output", d / "applied.csv")
    applied = columns(d / "applied.csv")
    for c in ["mx_cal", "my_cal", "mz_cal"]:
        assert same_bits(applied[c], cli_out[c]), c


def test_per_sample_equals_the_cli_and_has_no_single_set(route, cli, tmp_path):
    d, log, _ = route
    rows = 2000
    lines = (d / "route.csv").read_text().splitlines(keepends=True)[: rows + 1]
    (tmp_path / "head.csv").write_text("".join(lines))
    done = cli("calibrate", "--input", tmp_path / "head.csv", "--output", tmp_path / "cal.csv",
               "--method", "per-sample", "--seed", 1, "--mag-unit", "gauss", expect=None)
    assert done.returncode in (0, 1), done.stderr  # 1: the verdict failed
    cli_out = columns(tmp_path / "cal.csv")
    cal = by_arrays({k: v[:rows] for k, v in log.items()}, method="per-sample")
    assert cal.method == "per-sample"
    assert same_bits(cal.calibrated, np.column_stack([cli_out[c] for c in ["mx_cal", "my_cal", "mz_cal"]]))
    assert cal.verdict == ("pass" if done.returncode == 0 else "fail")
    with pytest.raises(ValueError, match="no single parameter set"):
        cal.bias


def test_a_fixed_place_and_a_sphere(route):
    _, log, _ = route
    rows = slice(0, 3000)
    mag = np.column_stack([log["mx"], log["my"], log["mz"]])[rows]
    t = log["t_s"][rows]
    fixed = magswarm.calibrate(mag, t_s=t, start_utc="2015-05-25T14:00:00Z",
                               lat_deg=45.5, lon_deg=-73.57, height_m=50.0, method="ellipsoid")
    assert fixed.method == "ellipsoid" and np.isfinite(fixed.calibrated).all()
    assert fixed.summary["reference"] == "igrf14"
    sphere = magswarm.calibrate(mag, t_s=t, reference="sphere", method="ellipsoid")
    assert sphere.reference == "sphere" and np.ptp(sphere.F_ref) == 0.0


def test_bad_input_raises_value_error(route):
    _, log, _ = route
    mag = np.column_stack([log["mx"], log["my"], log["mz"]])[:100]
    t = log["t_s"][:100]
    cases = [
        (dict(mag=mag[:, :2], t_s=t), r"mag: expected an array of shape \(n, 3\), got \(100, 2\)"),
        (dict(mag=mag, t_s=t[:99]), r"t_s: expected 100 values"),
        (dict(mag=mag, t_s=t[::-1].copy()), r"samples: row 1: t_s .* is not after the previous row's"),
        (dict(mag=mag, t_s=t, method="best"), r"unknown method \"best\""),
        (dict(mag=mag, t_s=t, unit="tesla"), r"gauss, mG, uT, nT"),
        (dict(mag=mag, t_s=t, model="full"), r"bias, diag or sym"),
        (dict(mag=mag, t_s=t, pso="fast"), r"improved, standard"),
        (dict(mag=mag, t_s=t, start_utc="noon"), r"start \"noon\""),
        (dict(mag=mag, t_s=t, lat_deg=91.0, lon_deg=0.0, start_utc="2015-05-25T14:00:00Z"), r"latitude 91 deg"),
        (dict(mag=mag, t_s=t, lat_deg=log["lat_deg"][:100]), r"lat_deg and lon_deg together"),
        (dict(mag=mag, t_s=t, reference="nosuch.cof"), r"neither igrf14, wmm2025 nor an existing"),
    ]
    for kw, message in cases:
        with pytest.raises(ValueError, match=message):
            magswarm.calibrate(**kw)


def test_no_location_says_what_the_cli_says(tmp_path, cli):
    path = tmp_path / "still.csv"
    k = np.arange(400)
    mag = np.column_stack([0.2 * np.cos(k * 0.1), 0.2 * np.sin(k * 0.1), 0.45 + 0 * k])
    with open(path, "w") as f:
        f.write("t_s,mx,my,mz\n")
        for i in k:
            f.write(",".join(repr(float(v)) for v in [i * 0.1, *mag[i]]) + "\n")
    done = cli("calibrate", "--input", path, "--output", tmp_path / "out.csv",
               "--mag-unit", "gauss", "--start", "2015-05-25T14:00:00Z", expect=2)
    with pytest.raises(ValueError) as e:
        magswarm.calibrate(mag, t_s=k * 0.1, start_utc="2015-05-25T14:00:00Z", name=str(path))
    assert str(e.value) == cli_error(done)
