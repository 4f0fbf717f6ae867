"""The standing band: the first-contact tilts from which the box ends upright, per spin and impact speed.

The paper's window (0 <= theta0 <= atan(W/H)) says where the centre lies over the support corner; the
cell shows a narrower band that rises with impact speed (a fast box hitting low in the window
over-rotates) and, past the window's top, a little room before it tips back. Measured in the cell for
the default box by ``tools/standing_band.py`` (``docs/results/standing/band.csv``; the measured
values are below and a test checks them against that file), and scaled by the window's top for other
boxes (an approximation: the band was measured for one box).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from flipopt.errors import InvalidValueError

BAND_SPINS_RAD_S = (3.0, 4.0, 5.0, 6.0)
"""Spins of the measured grid [rad/s] (the planners' flips release at 3.7-4.9 rad/s)."""

BAND_IMPACTS_M_S = (1.5, 2.0, 2.5, 3.0, 3.5)
"""Impact speeds of the measured grid [m/s] (quarter flips land at about 1.8, half flips about 3)."""

MEASURED_WINDOW_TOP_DEG = math.degrees(math.atan2(0.08, 0.20))
"""The window's top for the box the band was measured with (the default box) [deg]."""

_BAND_DEG: dict[tuple[float, float], tuple[float, float]] = {
    (3.0, 1.5): (9.99, 23.99),
    (3.0, 2.0): (13.99, 23.49),
    (3.0, 2.5): (15.99, 22.99),
    (3.0, 3.0): (16.99, 22.99),
    (3.0, 3.5): (18.0, 23.0),
    (4.0, 1.5): (11.98, 24.48),
    (4.0, 2.0): (15.49, 23.99),
    (4.0, 2.5): (16.99, 23.99),
    (4.0, 3.0): (17.99, 23.49),
    (4.0, 3.5): (18.49, 23.49),
    (5.0, 1.5): (14.48, 25.48),
    (5.0, 2.0): (16.49, 24.99),
    (5.0, 2.5): (17.99, 24.49),
    (5.0, 3.0): (18.99, 23.99),
    (5.0, 3.5): (18.99, 23.49),
    (6.0, 1.5): (16.48, 25.98),
    (6.0, 2.0): (18.48, 25.48),
    (6.0, 2.5): (18.99, 24.99),
    (6.0, 3.0): (19.49, 24.49),
    (6.0, 3.5): (19.99, 23.99),
}
"""(spin [rad/s], impact [m/s]) -> (lowest, highest) first-contact tilt that stood [deg], measured by
``python tools/standing_band.py`` (``docs/results/standing/band.csv``, 0.5 deg steps of tilt, the
table a box; a test checks these against that file)."""


@dataclass(frozen=True)
class StandingBand:
    """The first-contact tilts that stand at one spin and impact speed [rad], from the measured grid.

    Attributes:
        lowest, highest: the band's edges [rad] (nan where nothing stood).
        extrapolated: the spin or impact speed lay outside the measured grid (the edges are the nearest
            grid point's).
    """

    lowest: float
    highest: float
    extrapolated: bool = False

    @property
    def empty(self) -> bool:
        """No tilt stands (or the band is unknown)."""
        return not (self.lowest <= self.highest)

    def contains(self, tilt: float) -> bool:
        """Whether a first contact at ``tilt`` [rad] stands."""
        return (not self.empty) and self.lowest <= tilt <= self.highest

    def distance(self, tilt: float) -> float:
        """How far ``tilt`` [rad] lies inside the band: the distance to the nearer edge (negative
        outside, -inf for an empty band)."""
        if self.empty:
            return -math.inf
        return min(tilt - self.lowest, self.highest - tilt)


def standing_band(spin: float, impact: float, window_top: float = math.radians(MEASURED_WINDOW_TOP_DEG)
                  ) -> StandingBand:
    """The measured standing band at ``spin`` [rad/s] and ``impact`` speed [m/s], bilinear in the grid,
    scaled to a box whose window top is ``window_top`` [rad]."""
    for name, value in (("spin", spin), ("impact", impact), ("window_top", window_top)):
        if not (math.isfinite(value) and value > 0):
            raise InvalidValueError(f"standing_band: {name} must be positive and finite, got {value!r}")
    spins, impacts = np.array(BAND_SPINS_RAD_S), np.array(BAND_IMPACTS_M_S)
    s = float(np.clip(spin, spins[0], spins[-1]))
    v = float(np.clip(impact, impacts[0], impacts[-1]))
    extrapolated = s != spin or v != impact
    i = int(np.clip(np.searchsorted(spins, s) - 1, 0, len(spins) - 2))
    j = int(np.clip(np.searchsorted(impacts, v) - 1, 0, len(impacts) - 2))
    fs = (s - spins[i]) / (spins[i + 1] - spins[i])
    fv = (v - impacts[j]) / (impacts[j + 1] - impacts[j])
    edges = []
    for k in (0, 1):
        corner = [[_BAND_DEG[(float(spins[i + a]), float(impacts[j + b]))][k] for b in (0, 1)] for a in (0, 1)]
        value = ((1 - fs) * ((1 - fv) * corner[0][0] + fv * corner[0][1])
                 + fs * ((1 - fv) * corner[1][0] + fv * corner[1][1]))
        edges.append(math.radians(value) * window_top / math.radians(MEASURED_WINDOW_TOP_DEG))
    return StandingBand(edges[0], edges[1], extrapolated)
