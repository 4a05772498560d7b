"""Shared fixtures: the repository's paths and the magswarm binary to compare with."""

import csv
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

import magswarm

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def cli():
    """Runs the magswarm binary: $MAGSWARM_BIN, else the workspace's release build.

    CI sets MAGSWARM_BIN, so there a missing binary fails instead of skipping.
    """
    path = os.environ.get("MAGSWARM_BIN")
    if path is None:
        path = REPO / "target" / "release" / "magswarm"
        if not path.is_file():
            pytest.skip("no magswarm binary: run `cargo build --release` or set MAGSWARM_BIN")
    elif not Path(path).is_file():
        pytest.fail(f"MAGSWARM_BIN={path} is not a file")

    def run(*args, expect=0):
        done = subprocess.run([str(path), *map(str, args)], capture_output=True, text=True)
        if expect is not None:
            assert done.returncode == expect, f"magswarm {args}: exit {done.returncode}\n{done.stderr}"
        return done

    return run


def cli_error(done):
    """The CLI's exit-2 message, without its `magswarm: error: ` prefix."""
    prefix = "magswarm: error: "
    lines = [l for l in done.stderr.splitlines() if l.startswith(prefix)]
    assert len(lines) == 1, done.stderr
    return lines[0][len(prefix):]


TEXT_COLUMNS = ("utc", "section")


def columns(path):
    """A CSV as numpy columns parsed by Python itself: float64 (NaN for an
    empty cell), the text columns as str."""
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    return {
        name: np.array([r[name] for r in rows]) if name in TEXT_COLUMNS
        else np.array([float(r[name]) if r[name] else np.nan for r in rows])
        for name in rows[0]
    }


@pytest.fixture(scope="session")
def route(tmp_path_factory, cli):
    """The simulated route (seed 1) and the CLI's calibration of it."""
    d = tmp_path_factory.mktemp("route")
    cli("simulate", "route", "--seed", 1, "--output", d / "route.csv", "--truth", d / "truth.json")
    cli("calibrate", "--input", d / "route.csv", "--output", d / "cal.csv", "--seed", 1,
        "--summary", d / "summary.json", "--save-params", d / "params.json")
    return d, columns(d / "route.csv"), columns(d / "cal.csv")


def by_arrays(log, method="auto", seed=1, **kw):
    """The log's columns (as `columns` gives them) calibrated from arrays."""
    xyz = lambda p: np.column_stack([log[p + "x"], log[p + "y"], log[p + "z"]])
    return magswarm.calibrate(
        xyz("m"), t_s=log["t_s"], start_utc=str(log["utc"][0]),
        lat_deg=log["lat_deg"], lon_deg=log["lon_deg"], height_m=log["height_m"],
        accel=xyz("a"), speed_mps=log["speed_mps"], course_deg=log["course_deg"],
        section=log["section"], unit="gauss", method=method, reference="igrf14", seed=seed, **kw)


def same_bits(a, b):
    """The same shape and the same f64 bits (NaN included)."""
    a, b = np.ascontiguousarray(a, dtype=np.float64), np.ascontiguousarray(b, dtype=np.float64)
    return a.shape == b.shape and np.array_equal(a.view(np.uint64), b.view(np.uint64))
