"""The reference route in the style of the paper's Fig. 2.

Five straights and four turns of different radii, each turn a clothoid-arc-clothoid so that
curvature (and hence yaw rate) is continuous. Radii are at least 250 m so that the paper's
zero-sideslip model can fly it (model notes 3). The straights were fitted, with the rolling
coefficient, the 20 kt straight speed limit and the heat budget, to all eight numbers of
Table II (benchmarks/fit_table2.py; docs/calibration.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ReferenceRoute:
    """Straight lengths (m), turn radii (m), signed turn angles (deg), clothoid length (m)."""

    straights: tuple[float, ...] = (621.0, 705.0, 547.0, 668.0, 584.0)
    radii: tuple[float, ...] = (300.0, 450.0, 260.0, 600.0)
    angles_deg: tuple[float, ...] = (90.0, -60.0, 110.0, -75.0)
    clothoid: float = 60.0

    def curvature_pieces(self) -> list[tuple[float, float, float]]:
        """(length m, curvature at start 1/m, curvature at end 1/m) of each piece in order."""
        pieces = [(self.straights[0], 0.0, 0.0)]
        for radius, angle, straight in zip(self.radii, self.angles_deg, self.straights[1:]):
            k = np.sign(angle) / radius
            arc = radius * np.deg2rad(abs(angle)) - self.clothoid
            if arc <= 0:
                raise ValueError(f"turn of R = {radius} m is too short for its clothoids")
            pieces += [(self.clothoid, 0.0, k), (arc, k, k), (self.clothoid, k, 0.0),
                       (straight, 0.0, 0.0)]
        return pieces

    @property
    def length(self) -> float:
        return float(sum(p[0] for p in self.curvature_pieces()))

    def curvature(self, s: np.ndarray) -> np.ndarray:
        """Exact curvature kappa(s) in 1/m."""
        starts = np.cumsum([0.0] + [p[0] for p in self.curvature_pieces()])
        k0 = np.array([p[1] for p in self.curvature_pieces()] + [0.0])
        k1 = np.array([p[2] for p in self.curvature_pieces()] + [0.0])
        lengths = np.diff(starts)
        idx = np.clip(np.searchsorted(starts, s, side="right") - 1, 0, lengths.size - 1)
        frac = np.clip((s - starts[idx]) / lengths[idx], 0.0, 1.0)
        return k0[idx] + (k1[idx] - k0[idx]) * frac

    def points(self, spacing: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
        """(x, y) samples every `spacing` m, from integrating the exact curvature."""
        fine = 0.05
        s = np.linspace(0.0, self.length, int(np.ceil(self.length / fine)) + 1)
        kappa = self.curvature(s)
        heading = np.concatenate([[0.0], np.cumsum(0.5 * (kappa[1:] + kappa[:-1]) * np.diff(s))])
        dx, dy = np.cos(heading), np.sin(heading)
        x = np.concatenate([[0.0], np.cumsum(0.5 * (dx[1:] + dx[:-1]) * np.diff(s))])
        y = np.concatenate([[0.0], np.cumsum(0.5 * (dy[1:] + dy[:-1]) * np.diff(s))])
        out = np.linspace(0.0, self.length, int(np.ceil(self.length / spacing)) + 1)
        return np.interp(out, s, x), np.interp(out, s, y)
