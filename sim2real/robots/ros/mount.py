"""The LiDAR mount check of a real robot: do its first scans fit the map at the localised pose?

A wrong ``backend.lidar.mount_yaw`` (RoboRTS mounts the laser at 1.57 rad; a forward-facing one is at 0) turns
every detection around without any error: learning silently gets nothing. So before the first move the backend
projects a few scans into the field with the configured mount, from the pose the localisation reports, and counts
the beams whose end point lies on a mapped wall or obstacle (within :data:`ON_WALL_M`). When too few do, it
searches the mounts that would fit (every yaw in :data:`YAW_STEP_DEG` steps, then offsets around the best yaw) and
names the best one. Beams that end on something the map does not hold (the enemy robots, people) count against
every mount alike.

Distances to the map come from a Euclidean distance transform of the map rasterised at :data:`RASTER_M`, so the
search costs the same for a hand-written field and a map of thousands of pieces.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from sim2real.core.types import Pose2D, Scan
from sim2real.sensing.lidar import LidarSpec
from sim2real.world.arena import Arena

#: a beam that ends this close to a mapped surface lands on it, metres (localisation noise and the raster included)
ON_WALL_M = 0.15
#: the configured mount passes when at least this fraction of the valid beams lands on the map
MIN_FIT = 0.6
#: ... or when no mount fits better by more than this
MARGIN = 0.1
#: resolution of the map raster the distances are read from, metres
RASTER_M = 0.05
#: the yaws searched, degrees apart; then offsets of up to :data:`OFFSET_SPAN_M` in :data:`OFFSET_STEP_M` steps
YAW_STEP_DEG = 1.0
OFFSET_SPAN_M = 0.3
OFFSET_STEP_M = 0.05
#: an offset is suggested only when it raises the fit by more than this over the best yaw alone
OFFSET_GAIN = 0.1


@dataclass(frozen=True)
class Mount:
    """A LiDAR mount on the robot: ``x`` ahead and ``y`` left of the robot centre (metres), ``yaw`` (radians)."""

    x: float
    y: float
    yaw: float

    @classmethod
    def of(cls, lidar: LidarSpec) -> Mount:
        return cls(lidar.mount_x, lidar.mount_y, lidar.mount_yaw)

    def __str__(self) -> str:
        degrees = math.degrees(self.yaw)
        return f"mount_yaw = {self.yaw:.3f} rad ({degrees:.0f} deg), mount_x = {self.x:.2f} m, mount_y = {self.y:.2f} m"


@dataclass(frozen=True)
class MountFit:
    """How well scans fit the map.

    Attributes:
        configured: the fraction of valid beams landing on the map with the configured mount.
        best: the best-fitting mount found (the configured one when nothing fits better).
        best_fit: its fraction.
        beams: valid beams compared.
    """

    configured: float
    best: Mount
    best_fit: float
    beams: int

    @property
    def passes(self) -> bool:
        """The configured mount fits, or nothing fits clearly better."""
        return self.configured >= MIN_FIT or self.best_fit - self.configured <= MARGIN

    @property
    def another_mount_fits(self) -> bool:
        """The configured mount does not fit and :attr:`best` does: the mount keys are wrong (else the scans fit
        no mount: the robot is not where its localisation says, or the map is not its map)."""
        return not self.passes and self.best_fit >= MIN_FIT


class MapDistance:
    """Distance (metres) from field-frame points to the nearest mapped wall or obstacle; 0 inside them."""

    def __init__(self, arena: Arena, margin_m: float = 1.0) -> None:
        b = arena.bounds
        self.x0, self.y0 = b.x_min - margin_m, b.y_min - margin_m
        cols = math.ceil((b.x_max - b.x_min + 2 * margin_m) / RASTER_M)
        rows = math.ceil((b.y_max - b.y_min + 2 * margin_m) / RASTER_M)
        xs = self.x0 + (np.arange(cols) + 0.5) * RASTER_M
        ys = self.y0 + (np.arange(rows) + 0.5) * RASTER_M
        gx, gy = np.meshgrid(xs, ys)
        occupied = ~arena.in_field(gx, gy) | arena.in_obstacle(gx, gy)
        self.field = ndimage.distance_transform_edt(~occupied) * RASTER_M  # (rows, cols)

    def __call__(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        col = np.floor((x - self.x0) / RASTER_M).astype(int)
        row = np.floor((y - self.y0) / RASTER_M).astype(int)
        inside = (row >= 0) & (row < self.field.shape[0]) & (col >= 0) & (col < self.field.shape[1])
        out = np.full(np.shape(x), np.inf)
        out[inside] = self.field[row[inside], col[inside]]
        return out


def _beams(scans: list[Scan]) -> tuple[np.ndarray, np.ndarray]:
    """Valid beams of all scans: (m,) ranges and (m,) angles in the laser frame."""
    ranges = np.concatenate([s.ranges[s.valid()] for s in scans])
    angles = np.concatenate([s.angles()[s.valid()] for s in scans])
    return ranges, angles


def _fits(
    distance: MapDistance, pose: Pose2D, ranges: np.ndarray, angles: np.ndarray, mounts: np.ndarray
) -> np.ndarray:
    """Fraction of beams on the map for each mount row (x, y, yaw) of ``mounts`` (k, 3); returns (k,)."""
    c, s = math.cos(pose.yaw), math.sin(pose.yaw)
    lx = pose.x + c * mounts[:, 0] - s * mounts[:, 1]  # (k,) laser positions, field frame
    ly = pose.y + s * mounts[:, 0] + c * mounts[:, 1]
    heading = pose.yaw + mounts[:, 2, None] + angles[None, :]  # (k, m)
    ex, ey = lx[:, None] + ranges * np.cos(heading), ly[:, None] + ranges * np.sin(heading)
    return (distance(ex, ey) <= ON_WALL_M).mean(axis=1)


def fit_mount(scans: list[Scan], pose: Pose2D, arena: Arena, lidar: LidarSpec) -> MountFit:
    """Compare ``scans`` (laser frame) taken at ``pose`` (field frame) with ``arena``: the configured mount's fit
    and, when it is poor, the best-fitting mount. At least one scan with valid beams is needed."""
    ranges, angles = _beams(scans)
    distance = MapDistance(arena)
    configured = Mount.of(lidar)
    here = np.array([[configured.x, configured.y, configured.yaw]])
    fit = float(_fits(distance, pose, ranges, angles, here)[0])
    if fit >= MIN_FIT:
        return MountFit(fit, configured, fit, int(ranges.size))
    yaws = np.deg2rad(np.arange(0.0, 360.0, YAW_STEP_DEG))
    candidates = np.column_stack([np.full_like(yaws, configured.x), np.full_like(yaws, configured.y), yaws])
    by_yaw = _fits(distance, pose, ranges, angles, candidates)
    yaw = math.remainder(float(yaws[int(np.argmax(by_yaw))]), 2 * math.pi)  # in [-pi, pi]
    steps = np.arange(-OFFSET_SPAN_M, OFFSET_SPAN_M + 1e-9, OFFSET_STEP_M)
    ox, oy = np.meshgrid(configured.x + steps, configured.y + steps)
    shifted = np.column_stack([ox.ravel(), oy.ravel(), np.full(ox.size, yaw)])
    by_offset = _fits(distance, pose, ranges, angles, shifted)
    best = int(np.argmax(by_offset))
    # an offset is named only when it clearly helps: a few centimetres of offset also absorb localisation error
    if by_offset[best] - float(by_yaw.max()) > OFFSET_GAIN:
        mount, best_fit = Mount(float(ox.ravel()[best]), float(oy.ravel()[best]), yaw), float(by_offset[best])
    else:
        mount, best_fit = Mount(configured.x, configured.y, yaw), float(by_yaw.max())
    if best_fit <= fit:
        mount, best_fit = configured, fit
    return MountFit(fit, mount, best_fit, int(ranges.size))


def mount_problem(found: MountFit, lidar: LidarSpec) -> str:
    """The error message for a mount that does not fit ("" when it passes)."""
    if found.passes:
        return ""
    configured = Mount.of(lidar)
    seen = f"{found.configured:.0%} of {found.beams} beams of the first scans land on the map's walls"
    if not found.another_mount_fits:
        return (
            f"the LiDAR's first scans do not fit the map at the localised pose with the configured mount ({seen}; "
            f"the best of any mount: {found.best_fit:.0%}, {found.best}): is the robot localised where it stands "
            "(its initial pose), and is arena the robot's map? backend.check_mount=false skips this check"
        )
    keys = [f"backend.lidar.mount_yaw={found.best.yaw:.3f}"]
    if (found.best.x, found.best.y) != (configured.x, configured.y):
        keys += [f"backend.lidar.mount_x={found.best.x:.2f}", f"backend.lidar.mount_y={found.best.y:.2f}"]
    return (
        f"backend.lidar.mount_* do not fit the robot's LiDAR: with the configured {configured}, {seen}; with "
        f"{found.best}, {found.best_fit:.0%} do. Set {' '.join(keys)} (RoboRTS mounts it at 1.57; a forward-facing "
        "LiDAR is at 0), or backend.check_mount=false to skip this check"
    )
