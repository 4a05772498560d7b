"""Shared fixtures: the repository's paths and the magswarm binary to compare with."""

import os
import subprocess
from pathlib import Path

import pytest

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
        assert done.returncode == expect, f"magswarm {args}: exit {done.returncode}\n{done.stderr}"
        return done

    return run


def cli_error(done):
    """The CLI's exit-2 message, without its `magswarm: error: ` prefix."""
    prefix = "magswarm: error: "
    lines = [l for l in done.stderr.splitlines() if l.startswith(prefix)]
    assert len(lines) == 1, done.stderr
    return lines[0][len(prefix):]
