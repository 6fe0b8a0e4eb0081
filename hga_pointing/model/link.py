"""Predicted boresight signal level at DSS-14 versus Earth range (memo Section III).

z11 is the signal-level parameter: "DC bias drift in AGC electronics, time
averaging error of signal strength measurement, and discrepancy of radio
signal space loss constant from its nominal value" (Section III).  Table 3
prints its a priori as 0.00 +- 1.00 dBm but its estimates as -119.50 dBm
(calibration 1), -133.39 (5) and -148.14 (11): the prior is a *deviation*
from a predicted link level, re-centred at every calibration
(the z11 reading in the README's "How the emulation maps the memo").  This module gives that prediction::

    S_pred(R) = C_band - L_space(R),    L_space = 20 log10(4 pi R / lambda)

with ``C_band`` = transmitter power + spacecraft HGA gain + DSS-14 gain -
fixed losses, in dBm, one constant per band.  The memo prints none of the
link budget terms, so ``C_band`` is a configuration value
(``config/models.yaml``, section ``link``), not a memo number:

* X band: chosen so that at calibration 1 (day 19, Earth range 7.2567e9 m
  from :mod:`hga_pointing.model.trajectory`) the prediction equals Table 3's
  z11 estimate of -119.50 dBm.  :func:`constant_for_level` re-derives it if the
  trajectory changes.
* S band: a nominal link budget (20 W, ~28 dBi HGA, ~61 dBi DSS-14, ~2 dB
  losses); no S-band level is given in the memo.

The Earth range is an argument (``range_m``): it comes from the trajectory
module, which this module does not import.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hga_pointing.constants import S_BAND_HZ, X_BAND_HZ
from hga_pointing.errors import HgaError

SPEED_OF_LIGHT_M_PER_S = 299_792_458.0
"""Speed of light in vacuum (exact, SI definition)."""


def _checked_range_m(range_m: ArrayLike) -> NDArray[np.float64]:
    ranges = np.asarray(range_m, dtype=float)
    bad = ~np.isfinite(ranges) | (ranges <= 0.0)
    if np.any(bad):
        raise HgaError(f"link: range_m must be finite and > 0, got {np.atleast_1d(ranges)[np.atleast_1d(bad)][0]!r}")
    return ranges


def space_loss_db(range_m: ArrayLike, frequency_hz: float) -> NDArray[np.float64]:
    """Free-space loss 20 log10(4 pi R / lambda), dB (positive).

    Args:
        range_m: spacecraft-Earth range(s), m, > 0.
        frequency_hz: carrier frequency, Hz, > 0.

    Raises:
        HgaError: a non-positive or non-finite range or frequency.
    """
    if not (math.isfinite(frequency_hz) and frequency_hz > 0.0):
        raise HgaError(f"link: frequency_hz must be finite and > 0, got {frequency_hz!r}")
    wavelength_m = SPEED_OF_LIGHT_M_PER_S / frequency_hz
    return np.asarray(20.0 * np.log10(4.0 * np.pi * _checked_range_m(range_m) / wavelength_m))


def constant_for_level(level_dbm: float, range_m: float, frequency_hz: float = X_BAND_HZ) -> float:
    """The band constant C that makes the prediction equal ``level_dbm`` at ``range_m``.

    This is how the X-band default was set: C_X = z11(cal 1) + L_space(R_cal1).
    """
    return float(level_dbm + space_loss_db(range_m, frequency_hz))


@dataclass(frozen=True)
class LinkModel:
    """The predicted boresight signal level for X and S band (Section III, z11).

    Attributes:
        x_band_constant_dbm: P_tx + G_HGA + G_DSS14 - losses at 8.415 GHz, dBm.
        s_band_constant_dbm: the same at 2.295 GHz, dBm.
    """

    x_band_constant_dbm: float
    s_band_constant_dbm: float

    def __post_init__(self) -> None:
        """Refuse non-finite constants."""
        for name in ("x_band_constant_dbm", "s_band_constant_dbm"):
            value = getattr(self, name)
            if isinstance(value, bool) or not math.isfinite(value):
                raise HgaError(f"LinkModel: {name} must be a finite number, got {value!r}")

    def predicted_x_dbm(self, range_m: ArrayLike) -> NDArray[np.float64] | float:
        """X-band boresight level at DSS-14, dBm: C_X - L_space(R, 8.415 GHz)."""
        return _scalar_or_array(self.x_band_constant_dbm - space_loss_db(range_m, X_BAND_HZ))

    def predicted_s_dbm(self, range_m: ArrayLike) -> NDArray[np.float64] | float:
        """S-band boresight level at DSS-14, dBm: C_S - L_space(R, 2.295 GHz)."""
        return _scalar_or_array(self.s_band_constant_dbm - space_loss_db(range_m, S_BAND_HZ))

    def absolute_z11_dbm(self, z11_deviation_dbm: float, range_m: float) -> float:
        """Table 3's z11 (absolute level) from the deviation the filter carries."""
        return float(self.predicted_x_dbm(range_m)) + float(z11_deviation_dbm)


def _scalar_or_array(values: NDArray[np.float64]) -> NDArray[np.float64] | float:
    return float(values) if values.ndim == 0 else values
