"""What the reality gap does per scan and per move (:mod:`sim2real.robots.gap` draws the field itself).

Every function draws from the episode's gap generator and draws nothing when its setting is zero, so a field
without a gap leaves the simulator's own random sequence, and its rows, unchanged.
"""

from __future__ import annotations

import numpy as np

from sim2real.core.types import Pose2D, Scan
from sim2real.robots.gap import Field
from sim2real.sensing.lidar import ExtraNoise, perturb_ranges, simulate_scan


def field_scan(scan: Scan, field: Field, rng: np.random.Generator) -> Scan:
    """The true scan of ``field``: range bias, extra noise and dropout, clutter blobs. No draws when all are zero.

    Args:
        scan: the simulated scan (true LiDAR in the true scene; NaN = no return).
        field: the drawn field.
        rng: the episode's gap generator.
    """
    if not _has_scan_effects(field):
        return scan
    blobs = int(rng.poisson(field.params.clutter_rate)) if field.params.clutter_rate else 0
    return _field_effects(scan, field, rng, blobs)


def sense_field(
    field: Field, robot: Pose2D, rng: np.random.Generator, gap_rng: np.random.Generator
) -> tuple[Scan, np.ndarray]:
    """What the robot's LiDAR reports on ``field`` from its true pose ``robot``: :func:`simulate_scan` then
    :func:`field_scan`, with the same draws from each generator in the same order, in one kernel call unless a
    clutter blob is drawn (whose draws depend on the ranges before the field's noise). Returns the scan and the box
    each noise-free beam hit (-1: none)."""
    if not _has_scan_effects(field):
        return simulate_scan(field.lidar, robot, field.scene, rng)
    p, beams = field.params, field.lidar.beams
    blobs = int(gap_rng.poisson(p.clutter_rate)) if p.clutter_rate else 0
    if blobs:
        scan, hits = simulate_scan(field.lidar, robot, field.scene, rng)
        return _field_effects(scan, field, gap_rng, blobs), hits
    return simulate_scan(field.lidar, robot, field.scene, rng, then=_field_noise(field, gap_rng, beams))


def _has_scan_effects(field: Field) -> bool:
    p = field.params
    return bool(field.range_bias_m or p.range_noise or p.dropout or p.clutter_rate)


def _field_noise(field: Field, rng: np.random.Generator, beams: int) -> ExtraNoise:
    """The field's per-scan noise, drawn in the old order (normal draws, then dropout draws)."""
    p = field.params
    z = rng.standard_normal(beams) if p.range_noise else None
    u = rng.random(beams) if p.dropout else None
    return ExtraNoise(z=z, u=u, noise=p.range_noise, dropout=p.dropout, bias=field.range_bias_m)


def _field_effects(scan: Scan, field: Field, rng: np.random.Generator, blobs: int) -> Scan:
    """``blobs`` clutter blobs, then the field's noise, dropout and bias on ``scan``."""
    ranges = add_clutter(scan.ranges, scan.range_min, blobs, field.params.clutter_beams, rng)
    noise = _field_noise(field, rng, int(ranges.shape[0]))
    ranges = perturb_ranges(
        ranges,
        z=noise.z,
        u=noise.u,
        noise=noise.noise,
        dropout=noise.dropout,
        bias=noise.bias,
        range_min=scan.range_min,
        range_max=scan.range_max,
    )
    return Scan(ranges, scan.angle_min, scan.angle_increment, scan.range_min, scan.range_max, scan.stamp)


def add_clutter(ranges: np.ndarray, range_min: float, blobs: int, beams: int, rng: np.random.Generator) -> np.ndarray:
    """``blobs`` blobs (a Poisson draw of the field's clutter rate), each ``beams`` consecutive beams returning from
    one random distance in front of the nearest true surface among them (at least 0.3 m beyond ``range_min``).
    Ranges in metres, NaN = none. Returns a new array, or ``ranges`` itself when there are no blobs."""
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
