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
) -> dict[str, object]:
    """Reads a sensor log as `magswarm calibrate` does (same checks, same
    messages). The keys are calibrate's keywords, so that
    ``magswarm.calibrate(**magswarm.read_log(path))`` works:

    mag (n, 3) in unit; t_s (n,); unit (str: --mag-unit, the header's suffix,
    or inferred); and where the log has them start_utc (numpy.datetime64, the
    UTC of t_s = 0), lat_deg, lon_deg, height_m (NaN: no fix in that row),
    accel (n, 3) m/s^2, speed_mps, course_deg (NaN: empty), section (str).
    """

class Params:
    """A calibration's parameters, the CLI's --save-params file:
    m_cal = soft_iron @ (m - bias), in unit."""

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
    def apply(self, mag: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """The parameters applied to other samples, (m, 3) in the same unit."""
    def save(self, path: _Path) -> None:
        """Writes the params file, as --save-params does."""
    def to_json(self) -> str:
        """The params file's JSON text."""

def load_params(path: _Path) -> Params:
    """Reads and checks a params file, as `magswarm apply --params` does."""
