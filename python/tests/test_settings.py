"""Every `magswarm calibrate` setting as a keyword: each one changes the
result as the CLI's flag does (the same bits and the same summary), and the
result is not the one without it (so that the keyword is not ignored)."""

import json

import numpy as np
import pytest

import magswarm
from conftest import cli_error, columns, same_bits

# The head of the route: 600 rows (12 s) for the per-sample PSO, 6000 (2 min,
# enough turns for one parameter set) for the other methods; each run takes
# a fraction of a second.
SHORT, LONG = 600, 6000


def write_head(path, header, cols, rows):
    """The columns as a sensor-log CSV, each number as Python's repr."""
    names = header.rstrip("\n").split(",")
    with open(path, "w") as f:
        f.write(header)
        for r in range(rows):
            cells = [v if isinstance(v, str) else ("" if np.isnan(v) else repr(float(v)))
                     for v in (cols[n][r] for n in names)]
            f.write(",".join(cells) + "\n")


@pytest.fixture(scope="module")
def head(route, tmp_path_factory):
    """The route's first rows as logs of their own: (path, columns) of each
    length in gauss, and the short one in uT."""
    d, log, _ = route
    out = tmp_path_factory.mktemp("head")
    lines = (d / "route.csv").read_text().splitlines(keepends=True)
    heads = {}
    for rows in (SHORT, LONG):
        (out / f"gauss{rows}.csv").write_text("".join(lines[: rows + 1]))
        heads[rows] = (out / f"gauss{rows}.csv", {k: v[:rows] for k, v in log.items()})
    cols = heads[SHORT][1]
    ut = dict(cols, mx=cols["mx"] * 100.0, my=cols["my"] * 100.0, mz=cols["mz"] * 100.0)
    write_head(out / "uT.csv", lines[0], ut, SHORT)
    return heads, (out / "uT.csv", ut)


def python_run(path, cols, unit, **kw):
    xyz = lambda p: np.column_stack([cols[p + "x"], cols[p + "y"], cols[p + "z"]])
    return magswarm.calibrate(
        xyz("m"), t_s=cols["t_s"], start_utc=str(cols["utc"][0]),
        lat_deg=cols["lat_deg"], lon_deg=cols["lon_deg"], height_m=cols["height_m"],
        accel=xyz("a"), speed_mps=cols["speed_mps"], course_deg=cols["course_deg"],
        section=cols["section"], unit=unit, name=str(path), **kw)


def cli_run(cli, path, out, unit, flags):
    done = cli("calibrate", "--input", path, "--output", out / "cal.csv", "--mag-unit", unit,
               "--summary", out / "summary.json", *flags, expect=None)
    assert done.returncode in (0, 1), done.stderr  # 1: the verdict failed
    cal = columns(out / "cal.csv")
    return (np.column_stack([cal["mx_cal"], cal["my_cal"], cal["mz_cal"]]),
            json.loads((out / "summary.json").read_text()))


# (CLI flags, the keywords, the keywords of the run it must differ from)
PER_SAMPLE = dict(method="per-sample")
WINDOW = dict(method="window")
CASES = {
    "method": (["--method", "batch"], dict(method="batch"), dict()),
    "model": (["--method", "batch", "--model", "sym"], dict(method="batch", model="sym"),
              dict(method="batch")),
    "seed": (["--method", "per-sample", "--seed", 7], dict(PER_SAMPLE, seed=7), PER_SAMPLE),
    "pso": (["--method", "per-sample", "--pso", "standard"], dict(PER_SAMPLE, pso="standard"),
            PER_SAMPLE),
    "particles": (["--method", "per-sample", "--particles", 9], dict(PER_SAMPLE, particles=9),
                  PER_SAMPLE),
    "iterations": (["--method", "per-sample", "--iterations", 20],
                   dict(PER_SAMPLE, iterations=20), PER_SAMPLE),
    "w": (["--method", "per-sample", "--w", 0.7], dict(PER_SAMPLE, w=0.7), PER_SAMPLE),
    "c1": (["--method", "per-sample", "--c1", 1.5], dict(PER_SAMPLE, c1=1.5), PER_SAMPLE),
    "c2": (["--method", "per-sample", "--c2", 1.5], dict(PER_SAMPLE, c2=1.5), PER_SAMPLE),
    "inertial_control": (["--method", "per-sample", "--inertial-control", 0.5],
                         dict(PER_SAMPLE, inertial_control=0.5), PER_SAMPLE),
    # Positions do not depend on dt in eq. 3-8 (it scales the velocities):
    # 0.3 changes the result only by rounding, which shows it is passed on.
    "dt": (["--method", "per-sample", "--dt", 0.3], dict(PER_SAMPLE, dt=0.3), PER_SAMPLE),
    "bias_box_gauss": (["--method", "per-sample", "--bias-box-gauss", 0.5],
                       dict(PER_SAMPLE, bias_box_gauss=0.5), PER_SAMPLE),
    "carry_over": (["--method", "per-sample", "--carry-over"], dict(PER_SAMPLE, carry_over=True),
                   PER_SAMPLE),
    "window_s": (["--method", "window", "--window-s", 20], dict(WINDOW, window_s=20.0), WINDOW),
    "disturbance_k": (["--method", "window", "--disturbance-k", 1.5],
                      dict(WINDOW, disturbance_k=1.5), WINDOW),
    "sphere": (["--method", "ellipsoid", "--reference", "sphere"],
               dict(method="ellipsoid", reference="sphere"), dict(method="ellipsoid")),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_a_keyword_does_what_the_flag_does(head, cli, tmp_path, case):
    flags, kw, base = CASES[case]
    path, cols = head[0][SHORT if kw.get("method") == "per-sample" else LONG]
    cli_cal, cli_summary = cli_run(cli, path, tmp_path, "gauss", flags)
    cal = python_run(path, cols, "gauss", **kw)
    assert same_bits(cal.calibrated, cli_cal)
    assert cal.summary == cli_summary
    assert not same_bits(cal.calibrated, python_run(path, cols, "gauss", **base).calibrated)


def test_the_limits_keyword_does_what_the_flag_does(head, cli, tmp_path):
    # The limits judge the fit; they change the verdict's thresholds, not the fit.
    path, cols = head[0][LONG]
    cli_cal, cli_summary = cli_run(cli, path, tmp_path, "gauss", ["--limits", "autopilot"])
    cal = python_run(path, cols, "gauss", limits="autopilot")
    assert same_bits(cal.calibrated, cli_cal)
    assert cal.summary == cli_summary
    limits = cal.summary["thresholds"]["fit_limits"]
    assert limits["soft_iron_elementwise"] is True and limits["bias_max_f"] == 4.0
    sensor = python_run(path, cols, "gauss").summary["thresholds"]["fit_limits"]
    assert sensor["soft_iron_elementwise"] is False and sensor["bias_max_f"] is None
    with pytest.raises(ValueError, match="sensor, autopilot"):
        python_run(path, cols, "gauss", limits="loose")


def test_the_unit_keyword_does_what_mag_unit_does(head, cli, tmp_path):
    # The per-sample bias box is 2 G in the data's unit: 200 uT.
    (heads, (path, ut)) = head
    gauss_path, cols = heads[SHORT]
    cli_cal, cli_summary = cli_run(cli, path, tmp_path, "uT", ["--method", "per-sample"])
    cal = python_run(path, ut, "uT", **PER_SAMPLE)
    assert same_bits(cal.calibrated, cli_cal)
    assert cal.summary == cli_summary and cal.summary["unit"] == "uT"
    gauss = python_run(gauss_path, cols, "gauss", **PER_SAMPLE)
    assert np.allclose(cal.F_ref, 100.0 * gauss.F_ref, rtol=1e-12, atol=0.0)
    assert not same_bits(cal.calibrated, python_run(path, ut, "gauss", **PER_SAMPLE).calibrated)


@pytest.mark.parametrize("kw, flags, text", [
    (dict(particles=0), ["--particles", 0], "setting particles = 0 is invalid"),
    (dict(w=1.5), ["--w", 1.5], "setting w_start = 1.5 is invalid"),
    (dict(dt=0.0), ["--dt", 0], "setting dt = 0 is invalid"),
    (dict(window_s=-1.0), ["--window-s=-1"], "--window-s -1 must be a positive number of seconds"),
])
def test_a_bad_setting_raises_the_clis_message(head, cli, tmp_path, kw, flags, text):
    path, cols = head[0][SHORT]
    with pytest.raises(ValueError) as e:
        python_run(path, cols, "gauss", **kw)
    done = cli("calibrate", "--input", path, "--output", tmp_path / "cal.csv",
               "--mag-unit", "gauss", *flags, expect=2)
    assert text in str(e.value)
    assert str(e.value) == cli_error(done)


def test_the_stubs_defaults_are_the_clis(cli):
    # The stubs spell the defaults out for a reader; the CLI's help shows the
    # engine's (CalibrateSettings::default), which the module takes too.
    import ast
    from conftest import REPO
    tree = ast.parse((REPO / "python" / "magswarm.pyi").read_text())
    (fn,) = [n for n in tree.body if isinstance(n, ast.FunctionDef) and n.name == "calibrate"]
    names = [a.arg for a in fn.args.args]
    stub = dict(zip(names[len(names) - len(fn.args.defaults):],
                    (ast.literal_eval(d) for d in fn.args.defaults)))
    help_text = " ".join(cli("calibrate", "--help").stdout.split())
    settings = ["method", "pso", "seed", "particles", "iterations", "w", "c1", "c2",
                "inertial_control", "dt", "bias_box_gauss", "window_s", "disturbance_k",
                "limits"]
    for k in settings:
        flag = "--" + k.replace("_", "-")
        after = help_text.split(flag + " <", 1)[1]
        shown = after.split("[default: ", 1)[1].split("]", 1)[0]
        assert str(stub[k]) == shown or float(stub[k]) == float(shown), (k, stub[k], shown)
    assert stub["carry_over"] is False and stub["model"] is None
    assert "--carry-over" in help_text and "--model <MODEL>" in help_text
