"""Calibrate low-cost magnetometers against the IGRF field: the magswarm Rust
library from Python. numpy float64 arrays in and out; bad input raises
ValueError with the message the magswarm CLI prints before its exit 2."""

import os
from typing import Optional, Union

import numpy as np
import numpy.typing as npt

__version__: str

_Path = Union[str, os.PathLike[str]]
_Floats = npt.ArrayLike

def field(
    lat_deg: _Floats,
    lon_deg: _Floats,
    height_km: _Floats,
    date: Union[_Floats, np.datetime64, str, npt.NDArray[np.datetime64]],
    model: _Path = "igrf14",
) -> dict[str, npt.NDArray[np.float64]]:
    """The geomagnetic field where the inputs broadcast together.

    lat_deg, lon_deg: geodetic WGS84 degrees; height_km above the WGS84
    ellipsoid; date: decimal years, numpy datetime64 (UTC), or strings as the
    CLI's --date (2015.394, 2015-05-25, 2015-05-25T13:45:00Z). model:
    "igrf14", "wmm2025" or a .shc / .COF coefficient file.

    Returns arrays of the broadcast shape keyed as the CLI's CSV columns:
    X_nT, Y_nT, Z_nT (north, east, down), F_nT, H_nT, D_deg, I_deg,
    dX_nT_per_yr, dY_nT_per_yr, dZ_nT_per_yr, dF_nT_per_yr, and the secular
    variation dH_nT_per_yr, dD_deg_per_yr, dI_deg_per_yr.
    """

def read_log(
    path: _Path,
    mag_unit: Optional[str] = None,
    start_utc: Optional[str] = None,
    mag_instance: int = 0,
    mag_topic: Optional[str] = None,
    raw_field: bool = True,
) -> dict[str, object]:
    """Reads a log as `magswarm calibrate` does (same checks, same
    messages): the sensor-log CSV, a PX4 ULog (.ulg), an ArduPilot DataFlash
    log (.bin) or a Sensor Logger export (folder or .zip), recognised by
    content. The keys are calibrate's keywords, so that
    ``magswarm.calibrate(**magswarm.read_log(path))`` works:

    mag (n, 3) in unit; t_s (n,); unit (str: --mag-unit, the header's suffix,
    or inferred; uT for a vehicle or phone log); name (the file, as messages
    call it); and where the log has them start_utc (numpy.datetime64, the
    UTC of t_s = 0), lat_deg, lon_deg, height_m (NaN: no fix in that row),
    accel (n, 3) m/s^2, speed_mps, course_deg (NaN: empty), section (str).

    mag_instance, mag_topic and raw_field pick the magnetometer of a vehicle
    or phone log as `magswarm convert`'s --mag-instance, --mag-topic and
    --raw-field do; the raw field is the default, as calibrate's.
    """

class Params:
    """A calibration's parameters, the CLI's --save-params file:
    m_cal = soft_iron @ (m - bias), in unit. As the base of a Calibration
    whose method gives no single set (per-sample), each raises ValueError."""

    @property
    def bias(self) -> npt.NDArray[np.float64]:
        """Hard-iron bias, shape (3,), in unit."""
    @property
    def soft_iron(self) -> npt.NDArray[np.float64]:
        """Soft-iron matrix W, shape (3, 3), row-major."""
    @property
    def unit(self) -> str:
        """gauss, mG, uT or nT."""
    @property
    def method(self) -> str:
        """The method that produced the parameters."""
    @property
    def reference(self) -> str:
        """igrf14, wmm2025, a model file, or sphere."""
    @property
    def model(self) -> Optional[str]:
        """The soft-iron model fitted (bias, diag, sym); None when the method
        fits none (ellipsoid)."""
    @property
    def disturbance_limit(self) -> Optional[float]:
        """Beyond this |err| (in unit) a row is scored as disturbed; None: no limit."""
    @property
    def mounting(self) -> Optional[npt.NDArray[np.float64]]:
        """The vector fit's mounting, sensor to vehicle, (3, 3); None without one."""
    def apply(self, mag: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """The parameters applied to other samples, (m, 3) in the same unit."""
    def save(self, path: _Path) -> None:
        """Writes the params file, as --save-params does."""
    def to_json(self) -> str:
        """The params file's JSON text."""

def load_params(path: _Path) -> Params:
    """Reads and checks a params file, as `magswarm apply --params` does."""

class Calibration(Params):
    """What calibrate returns: the parameters (see Params), the per-row
    columns of the CLI's calibrated log, the --summary JSON and the verdict."""

    @property
    def method(self) -> str:
        """The method that ran (auto resolved: batch, vector, ...)."""
    @property
    def verdict(self) -> str:
        """pass or fail, as the CLI's exit code 0 or 1."""
    @property
    def reasons(self) -> list[str]:
        """One sentence per broken threshold of the verdict."""
    @property
    def summary(self) -> dict[str, object]:
        """The --summary JSON."""
    @property
    def calibrated(self) -> npt.NDArray[np.float64]:
        """(n, 3), the data unit: the CLI's mx_cal, my_cal, mz_cal."""
    @property
    def F_ref(self) -> npt.NDArray[np.float64]:
        """(n,), the reference magnitude, data unit."""
    @property
    def err(self) -> npt.NDArray[np.float64]:
        """(n,), |calibrated| - F_ref, data unit."""
    @property
    def heading_deg(self) -> npt.NDArray[np.float64]:
        """(n,), magnetic heading, degrees in [0, 360); NaN where undefined."""
    @property
    def heading_true_deg(self) -> npt.NDArray[np.float64]:
        """(n,), true heading: magnetic plus the model's declination."""

def calibrate(
    mag: npt.ArrayLike,
    t_s: npt.ArrayLike,
    start_utc: Union[str, np.datetime64, None] = None,
    lat_deg: Optional[_Floats] = None,
    lon_deg: Optional[_Floats] = None,
    height_m: Optional[_Floats] = None,
    accel: Optional[npt.ArrayLike] = None,
    speed_mps: Optional[npt.ArrayLike] = None,
    course_deg: Optional[npt.ArrayLike] = None,
    section: Optional[npt.ArrayLike] = None,
    unit: Optional[str] = "gauss",
    method: str = "auto",
    reference: _Path = "igrf14",
    seed: int = 1,
    model: Optional[str] = None,
    pso: str = "improved",
    name: str = "samples",
    particles: int = 18,
    iterations: int = 45,
    w: float = 0.9,
    c1: float = 2.0,
    c2: float = 2.0,
    inertial_control: float = 0.74,
    dt: float = 1.0,
    bias_box_gauss: float = 2.0,
    carry_over: bool = False,
    window_s: float = 60.0,
    disturbance_k: float = 4.0,
    limits: str = "sensor",
) -> Calibration:
    """Calibrates with the library the CLI uses: the same samples and seed
    give the CLI's mx_cal, my_cal, mz_cal to the bit.

    mag: (n, 3), sensor frame, in unit (gauss, mG, uT, nT; None: inferred
    from the data as the CLI does). t_s: (n,) seconds, increasing.
    start_utc: the UTC of t_s = 0 (RFC 3339 text or datetime64), needed by a
    model reference. lat_deg, lon_deg, height_m: (n,) GPS fixes (WGS84,
    metres above the ellipsoid; NaN: no fix in that row), or scalars for a
    fixed place (--lat --lon --height-m). accel: (n, 3) m/s^2, sensor frame
    (NaN row: none). speed_mps, course_deg: (n,) GPS ground speed and course
    (NaN: none). section: (n,) labels; errors are also given per label.
    method: auto, per-sample, batch, window, ellipsoid, vector. reference:
    igrf14, wmm2025, a .shc / .COF file, or sphere (a fitted constant
    radius). name: what messages call the samples.

    The rest are `magswarm calibrate`'s flags (`_` for `-`), with its
    defaults, and do what they do there: seed (of every random choice),
    model (soft iron: bias, diag, sym; None: diag for batch and window, sym
    for vector), pso (improved, standard), and the per-sample PSO's
    particles, iterations, w, c1, c2, inertial_control (m of the improved
    rule), dt, bias_box_gauss (the half-width of the bias box, gauss, in
    any data unit) and carry_over (each sample's swarm carried to the next,
    sequential); window_s and disturbance_k (robust sigmas) of the window
    method; limits (the fit's plausibility limits: sensor, judged by the
    sensor's own field, or autopilot, a trimmed drone compass's). A setting
    out of range raises the CLI's ValueError.
    """
