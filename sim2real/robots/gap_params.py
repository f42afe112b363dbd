"""Settings of the reality gap between the nominal arena and a simulated field (``backend.gap``).

Presets: ``conf/gap/{none,mild,strong}.yaml`` (``sim2real-train backend=twin gap=strong``) and one family of the
gap at a time, ``conf/gap/strong_{map,sensing,localisation,navigation}.yaml`` (:data:`GAP_FAMILIES`); every value
is overridable as ``backend.gap.<key>=...``. Standard deviations ("std") are of values drawn **once** from
``seed`` and then fixed for the whole run, as on a real field; rates and probabilities act per scan, beam or move.
The detector, the grid and the agents keep the nominal arena; only the simulated world differs
(:mod:`sim2real.robots.gap`). A light module (no heavy imports): the config schema reads it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

from sim2real.core.checks import at_least, non_negative, pair, require

#: Fields that do not make a gap (labels, the seed, settings that only matter once something else is non-zero).
_NOT_A_GAP = frozenset({"name", "seed", "extra_box_size_m", "clutter_beams", "map_offset"})

#: The families of the gap: each field that makes a gap belongs to exactly one. The presets
#: ``conf/gap/strong_<family>.yaml`` apply one family at the strong preset's magnitudes and leave the others zero.
GAP_FAMILIES: dict[str, tuple[str, ...]] = {
    # the map (and the case) is wrong: obstacles moved, turned, missing or unknown, the field's scale, enemies moved
    "map": (
        "obstacle_shift_m", "obstacle_rotation_deg", "field_scale", "extra_boxes", "missing_obstacles", "map_yaml",
        "enemy_shift_m", "enemy_rotation_deg",
    ),
    # the LiDAR: its mount, a range offset, noise, dropout and clutter
    "sensing": ("lidar_offset_m", "lidar_yaw_deg", "range_bias_m", "range_noise", "dropout", "clutter_rate"),
    # where the robot believes it is: a fixed bias and a drift per move
    "localisation": ("localisation_bias_m", "localisation_yaw_bias_deg", "localisation_drift_m"),
    # the navigation stack: failed moves, speed and the spread of planning and travel times
    "navigation": ("nav_failure_prob", "speed_error", "planning_spread", "travel_spread"),
}  # fmt: skip


@dataclass
class GapParams:
    """The reality gap of a simulated field. All zero (``gap=none``): the simulator's own world.

    Attributes:
        name: the preset's name (``none``, ``mild``, ``strong``); labels runs in plots.
        seed: draws the field (every std below); the same seed gives the same field (the transfer study uses
            ``backend.gap.seed=${seed}``).
        obstacle_shift_m: std of each map obstacle's displacement along x and along y, m (obstacles butted against
            the perimeter wall only slide along it).
        obstacle_rotation_deg: std of each obstacle's rotation about its centre, degrees (none for those on the
            wall).
        field_scale: std of the field's relative scale error about its centre (0.01: 1 %; obstacle positions and
            walls move, their sizes do not).
        extra_boxes: boxes the map does not know, at uniform positions and yaws, clear of the start, obstacles and
            enemies.
        extra_box_size_m: [smallest, largest] side of an extra box, m (each side uniform in the range).
        missing_obstacles: map obstacles that are not on the field (chosen at random).
        map_yaml: the field's walls and obstacles from this ROS map_server map instead of the nominal arena
            (the real map as a gap); null = the nominal arena.
        map_offset: the map's frame is the field frame shifted by this, m; null: the map's inner wall corner (the
            lower-left corner of its free interior) is the field's origin (the RoboRTS map: 0.10, 0.10).
        lidar_offset_m: std of the LiDAR mount's position error along x and y of the robot, m.
        lidar_yaw_deg: std of the LiDAR mount's yaw error, degrees.
        range_bias_m: std of a fixed offset added to every range, m.
        range_noise: extra per-beam range noise, fraction of distance (adds to ``lidar.range_noise``).
        dropout: extra probability that a beam returns nothing.
        clutter_rate: mean number of clutter blobs per scan (Poisson): runs of ``clutter_beams`` beams that
            return from a random point in front of the true surface (people, cables, reflections); the detector
            may count one as an enemy.
        clutter_beams: consecutive beams one clutter blob covers.
        enemy_shift_m: std of each enemy's displacement from its case position, m.
        enemy_rotation_deg: std of each enemy's yaw error, degrees.
        localisation_bias_m: std of the fixed localisation error along x and y, m (the robot believes it is at
            the truth plus this, so it stops off the cell centre by it; halved until the robot fits at its start).
        localisation_yaw_bias_deg: std of the fixed yaw error of the localisation, degrees.
        localisation_drift_m: std per move of a random walk added to the localisation error, m; it restarts at
            every episode's start (the robot is re-localised there).
        nav_failure_prob: extra probability that a move fails (besides ``backend.nav_failure_prob`` and goals the
            field blocks).
        speed_error: std of the robot's fixed relative speed error (0.1: about 10 % slower or faster).
        planning_spread: per-move log-normal spread (sigma) of the planning time.
        travel_spread: per-move log-normal spread (sigma) of the travel time.
    """

    name: str = "none"
    seed: int = 0
    obstacle_shift_m: float = 0.0
    obstacle_rotation_deg: float = 0.0
    field_scale: float = 0.0
    extra_boxes: int = 0
    extra_box_size_m: list[float] = field(default_factory=lambda: [0.25, 0.60])
    missing_obstacles: int = 0
    map_yaml: str | None = None
    map_offset: list[float] | None = None
    lidar_offset_m: float = 0.0
    lidar_yaw_deg: float = 0.0
    range_bias_m: float = 0.0
    range_noise: float = 0.0
    dropout: float = 0.0
    clutter_rate: float = 0.0
    clutter_beams: int = 6
    enemy_shift_m: float = 0.0
    enemy_rotation_deg: float = 0.0
    localisation_bias_m: float = 0.0
    localisation_yaw_bias_deg: float = 0.0
    localisation_drift_m: float = 0.0
    nav_failure_prob: float = 0.0
    speed_error: float = 0.0
    planning_spread: float = 0.0
    travel_spread: float = 0.0

    def __post_init__(self) -> None:
        limits = {"field_scale": 0.2, "dropout": 0.9, "nav_failure_prob": 1.0, "speed_error": 0.3}
        for f in fields(self):
            if f.type not in ("float", "int") or f.name == "seed":
                continue
            key, value = f"backend.gap.{f.name}", getattr(self, f.name)
            require(isinstance(value, int | float) and math.isfinite(value), f"{key} = {value} must be a finite number")
            non_negative(key, value)
            if f.name in limits:
                require(value <= limits[f.name], f"{key} = {value} must not exceed {limits[f.name]}")
        at_least("backend.gap.clutter_beams", self.clutter_beams, 2)
        low_high = [float(v) for v in self.extra_box_size_m]
        require(
            len(low_high) == 2 and 0 < low_high[0] <= low_high[1] < 3,
            f"backend.gap.extra_box_size_m = {list(self.extra_box_size_m)} must be [smallest, largest] side "
            "in metres with 0 < smallest <= largest < 3",
        )
        pair("backend.gap.map_offset", self.map_offset, "null or [x, y] in metres", optional=True)

    @property
    def active(self) -> bool:
        """Whether the field differs from the nominal arena at all (``gap=none``: False)."""
        if self.map_yaml:
            return True
        return any(getattr(self, f.name) for f in fields(self) if f.name not in _NOT_A_GAP and f.name != "map_yaml")
