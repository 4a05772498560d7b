"""magswarm.load_params: the --save-params file, applied as `magswarm apply` does."""

import json

import numpy as np
import pytest

import magswarm
from conftest import cli_error

PARAMS = {
    "bias": [0.1, -0.2, 0.05],
    "soft_iron": [[1.1, 0.02, 0.0], [0.02, 0.9, -0.01], [0.0, -0.01, 1.05]],
    "unit": "gauss",
    "method": "batch",
    "reference": "igrf14",
    "model": "sym",
}


def test_load_apply_and_save(tmp_path):
    path = tmp_path / "params.json"
    path.write_text(json.dumps(PARAMS))
    p = magswarm.load_params(path)
    assert (p.unit, p.method, p.reference) == ("gauss", "batch", "igrf14")
    assert p.bias.tolist() == PARAMS["bias"] and p.soft_iron.tolist() == PARAMS["soft_iron"]
    mag = np.array([[0.3, 0.1, 0.5], [-0.2, 0.25, 0.45]])
    want = (np.array(PARAMS["soft_iron"]) @ (mag - PARAMS["bias"]).T).T
    assert np.allclose(p.apply(mag), want, rtol=0, atol=1e-15)
    p.save(tmp_path / "again.json")
    again = json.loads((tmp_path / "again.json").read_text())
    # Written again, a file from before "format" gains it and keeps the rest.
    assert again == {"format": 1, **PARAMS}
    assert json.loads(p.to_json()) == again
    assert (p.model, p.disturbance_limit, p.mounting) == ("sym", None, None)


def test_the_typed_keys(tmp_path):
    path = tmp_path / "params.json"
    turn = [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
    mounting = {"roll_pitch_yaw_deg": [0.0, 0.0, 90.0], "sensor_to_vehicle": turn}
    path.write_text(json.dumps({"format": 1, **PARAMS, "method": "vector",
                                "disturbance_limit": 0.0125, "mounting": mounting}))
    p = magswarm.load_params(path)
    assert (p.model, p.disturbance_limit) == ("sym", 0.0125)
    assert p.mounting.tolist() == turn


def test_apply_wants_rows_of_three(tmp_path):
    path = tmp_path / "params.json"
    path.write_text(json.dumps(PARAMS))
    with pytest.raises(ValueError, match=r"mag: expected an array of shape \(n, 3\), got \(4,\)"):
        magswarm.load_params(path).apply(np.zeros(4))


@pytest.mark.parametrize("change", [
    {"soft_iron": [[1, 0, 0], [0, 0, 0], [0, 0, 1]]},
    {"unit": "tesla"},
    {"reference": "sphere"},
    {"bias": [0, 0]},
    {"format": 2},
    {"model": "full"},
    {"disturbance_limit": -1.0},
    {"mounting": {"roll_pitch_yaw_deg": [0, 0, 0], "sensor_to_vehicle": [[2, 0, 0], [0, 1, 0], [0, 0, 1]]}},
])
def test_bad_params_raise_the_clis_message(tmp_path, cli, change):
    path = tmp_path / "params.json"
    path.write_text(json.dumps({**PARAMS, **change}))
    with pytest.raises(ValueError) as e:
        magswarm.load_params(path)
    log = tmp_path / "log.csv"
    log.write_text("t_s,mx,my,mz\n0,0.2,0.1,0.4\n")
    done = cli("apply", "--params", path, "--input", log, "--output", tmp_path / "out.csv", expect=2)
    assert str(e.value) == cli_error(done)
