"""What the reality gap does per scan and per move (:mod:`sim2real.robots.gap` draws the field itself).

Every function draws from the episode's gap generator and draws nothing when its setting is zero, so a field
without a gap leaves the simulator's own random sequence, and its rows, unchanged.
"""

from __future__ import annotations

import numpy as np

from sim2real.core.types import Scan
from sim2real.robots.gap import Field
from sim2real.sensing.lidar import perturb_ranges


def field_scan(scan: Scan, field: Field, rng: np.random.Generator) -> Scan:
    """The true scan of ``field``: range bias, extra noise and dropout, clutter blobs. No draws when all are zero.

    Args:
        scan: the simulated scan (true LiDAR in the true scene; NaN = no return).
        field: the drawn field.
        rng: the episode's gap generator.
    """
    p = field.params
    if not (field.range_bias_m or p.range_noise or p.dropout or p.clutter_rate):
        return scan
    ranges = scan.ranges
    n = int(ranges.shape[0])
    if p.clutter_rate:
        ranges = add_clutter(ranges, scan.range_min, p.clutter_rate, p.clutter_beams, rng)
    z = rng.standard_normal(n) if p.range_noise else None
    u = rng.random(n) if p.dropout else None
    ranges = perturb_ranges(
        ranges,
        z=z,
        u=u,
        noise=p.range_noise,
        dropout=p.dropout,
        bias=field.range_bias_m,
        range_min=scan.range_min,
        range_max=scan.range_max,
    )
    return Scan(ranges, scan.angle_min, scan.angle_increment, scan.range_min, scan.range_max, scan.stamp)


def add_clutter(ranges: np.ndarray, range_min: float, rate: float, beams: int, rng: np.random.Generator) -> np.ndarray:
    """Poisson(``rate``) blobs, each ``beams`` consecutive beams returning from one random distance in front of
    the nearest true surface among them (at least 0.3 m beyond ``range_min``). Ranges in metres, NaN = none.
    Returns a new array, or ``ranges`` itself when no blob was drawn."""
    blobs = int(rng.poisson(rate))
    if not blobs:
        return ranges
    out = ranges.copy()
    n = out.shape[0]
    for _ in range(blobs):
        first = int(rng.integers(n))
        index = (first + np.arange(beams)) % n
        behind = np.nanmin(np.where(np.isfinite(out[index]), out[index], 12.0))
        near = range_min + 0.3
        if behind - 0.2 > near:
            out[index] = rng.uniform(near, behind - 0.2)
    return out


def step_drift(field: Field, drift: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """One move of the localisation drift's random walk (unchanged, no draw, when the drift std is zero)."""
    if not field.params.localisation_drift_m:
        return drift
    return drift + field.params.localisation_drift_m * rng.standard_normal(2)


def move_seconds(*, planning_s: float, travel_s: float, field: Field, rng: np.random.Generator) -> float:
    """Planning plus travel time of one move on the field (speed error, log-normal spreads), robot seconds."""
    p = field.params
    if p.planning_spread:
        planning_s *= float(np.exp(p.planning_spread * rng.standard_normal() - 0.5 * p.planning_spread**2))
    travel_s /= field.speed_factor
    if p.travel_spread and travel_s > 0:
        travel_s *= float(np.exp(p.travel_spread * rng.standard_normal() - 0.5 * p.travel_spread**2))
    return planning_s + travel_s


def fails_on_field(field: Field, rng: np.random.Generator) -> bool:
    """The gap's own chance of a failed move (no draw when it is zero)."""
    return bool(field.params.nav_failure_prob) and bool(rng.random() < field.params.nav_failure_prob)
