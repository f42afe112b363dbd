"""ROS map_server maps (YAML + PGM/PNG) to and from :class:`~sim2real.world.arena.Arena`.

The loader follows map_server's rules: a pixel value v gives occupancy p = (255 - v) / 255 (p = v / 255 with
``negate: 1``); p > occupied_thresh is occupied, p < free_thresh is free, anything between is unknown and is
treated as blocked. Row 0 of the image is the top of the map; ``origin`` is the map-frame pose of the lower-left
pixel's corner. The field bounds are the bounding box of the free pixels; occupied pixels inside them are merged
into axis-aligned rectangles (runs of equal rows), which become the arena's obstacles.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import yaml
from PIL import Image, UnidentifiedImageError

from sim2real.world.arena import Arena, ArenaError
from sim2real.world.geometry import Rect

_REQUIRED_KEYS = ("image", "resolution", "origin")
#: Largest image the loader accepts, pixels: a 5 cm map of a 250 m x 250 m site. PIL refuses far larger images
#: (its decompression-bomb guard) only after reading their header; this bound also keeps the obstacle merge fast.
MAX_MAP_PIXELS = 25_000_000
_FLAG_VALUES = {0: False, 1: True, "0": False, "1": True}  # bools compare equal to 0 and 1


#: Largest map YAML read, bytes: map_server's YAML is a few lines; anything far larger is not one.
MAX_MAP_YAML_BYTES = 1_000_000


def _read_map_yaml(path: Path) -> dict:
    if path.is_dir():
        raise ArenaError(f"map file {path} is a directory: arena.map_yaml must name the map's .yaml file")
    if not path.exists():
        raise ArenaError(f"map file {path} does not exist")
    if not path.is_file():  # a device (/dev/zero), a pipe, a socket: reading it could block or never end
        raise ArenaError(f"map file {path} is not a regular file: arena.map_yaml must name the map's .yaml file")
    if path.stat().st_size > MAX_MAP_YAML_BYTES:
        raise ArenaError(
            f"map file {path} is {path.stat().st_size:,} bytes, not a map_server YAML (a few lines): arena.map_yaml "
            "must name the map's .yaml file"
        )
    try:
        meta = yaml.safe_load(path.read_text(encoding="utf-8"))
    except OSError as err:
        raise ArenaError(f"map file {path} cannot be read ({err.strerror})") from err
    except UnicodeDecodeError as err:
        raise ArenaError(
            f"map file {path} is not a text (YAML) file: arena.map_yaml must name the map's .yaml file, not its image"
        ) from err
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f" (line {mark.line + 1}, column {mark.column + 1})" if mark is not None else ""
        problem = getattr(err, "problem", None) or str(err).splitlines()[0]
        raise ArenaError(f"map file {path} is not valid YAML{where}: {problem}") from err
    if not isinstance(meta, dict):
        raise ArenaError(f"map file {path} must hold a mapping with keys {_REQUIRED_KEYS} (is it the map's .yaml?)")
    missing = [k for k in _REQUIRED_KEYS if k not in meta]
    if missing:
        raise ArenaError(f"map file {path} lacks key(s) {missing}")
    return meta


def _finite(value: object, what: str, path: Path) -> float:
    """``value`` as a finite float; ``what`` names it in the error (``resolution``, ``origin[0]``)."""
    try:
        number = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError) as err:
        raise ArenaError(f"map file {path}: {what} = {value!r} is not a number") from err
    if not math.isfinite(number):
        raise ArenaError(f"map file {path}: {what} = {value!r} must be a finite number")
    return number


def _number(meta: dict, key: str, path: Path, default: float | None = None) -> float:
    return _finite(meta.get(key, default), key, path)


def _flag(meta: dict, key: str, path: Path) -> bool:
    """map_server's 0/1 flags (``negate``); anything else is refused rather than guessed."""
    value = meta.get(key, 0)
    if isinstance(value, int | str) and value in _FLAG_VALUES:
        return _FLAG_VALUES[value]
    raise ArenaError(f"map file {path}: {key} = {value!r} must be 0 or 1")


def _origin(meta: dict, path: Path) -> tuple[float, float]:
    origin = meta["origin"]
    if not isinstance(origin, list | tuple) or len(origin) != 3:
        raise ArenaError(f"map file {path}: origin = {origin!r} must be [x, y, yaw] (metres, radians)")
    x, y, yaw = (_finite(v, f"origin[{i}]", path) for i, v in enumerate(origin))
    if abs(yaw) > 1e-9:
        raise ArenaError(f"map file {path}: origin yaw = {yaw} is not supported (only 0)")
    return x, y


def _read_pixels(image_path: Path, path: Path) -> np.ndarray:
    """The image as 8-bit grey levels, refusing images over :data:`MAX_MAP_PIXELS` before decoding them."""
    try:
        with Image.open(image_path) as image:
            width, height = image.size
            if width * height > MAX_MAP_PIXELS:
                raise ArenaError(
                    f"map file {path}: image {image_path} is {width} x {height} px, more than the "
                    f"{MAX_MAP_PIXELS:,} pixels this loader accepts"
                )
            return np.asarray(image.convert("L"))
    except Image.DecompressionBombError as err:
        raise ArenaError(
            f"map file {path}: image {image_path} is larger than the {MAX_MAP_PIXELS:,} pixels this loader accepts "
            f"({err})"
        ) from err
    except (FileNotFoundError, UnidentifiedImageError, OSError) as err:
        raise ArenaError(f"map file {path}: image {image_path} cannot be read: {err}") from err


def occupancy_from_image(pixels: np.ndarray, negate: bool, occupied: float, free: float) -> np.ndarray:
    """Map_server trinary rule: int8 grid with 100 occupied, 0 free, -1 unknown (rows as in the image)."""
    p = pixels.astype(float) / 255.0 if negate else (255.0 - pixels.astype(float)) / 255.0
    grid = np.full(pixels.shape, -1, dtype=np.int8)
    grid[p > occupied] = 100
    grid[p < free] = 0
    return grid


def _merge_runs(blocked: np.ndarray) -> list[tuple[int, int, int, int]]:
    """Cover a boolean raster (rows bottom-up) with rectangles (row0, row1, col0, col1), end-exclusive."""
    open_runs: dict[tuple[int, int], int] = {}
    rects: list[tuple[int, int, int, int]] = []
    for row in range(blocked.shape[0] + 1):
        runs: set[tuple[int, int]] = set()
        if row < blocked.shape[0]:
            padded = np.concatenate([[False], blocked[row], [False]])
            edges = np.flatnonzero(np.diff(padded.astype(np.int8)))
            runs = {(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2], strict=True)}
        for run in list(open_runs):
            if run not in runs:
                rects.append((open_runs.pop(run), row, run[0], run[1]))
        for run in runs:
            open_runs.setdefault(run, row)
    return rects


def load_ros_map(yaml_path: str | Path, name: str | None = None) -> Arena:
    """Load a map_server map into an :class:`Arena` in the map frame.

    Raises:
        ArenaError: the file or image is missing or malformed; the message names the file and the key.
    """
    path = Path(yaml_path)
    meta = _read_map_yaml(path)
    resolution = _number(meta, "resolution", path)
    if resolution <= 0:
        raise ArenaError(f"map file {path}: resolution = {resolution} must be positive (metres per pixel)")
    origin = _origin(meta, path)
    negate = _flag(meta, "negate", path)
    occupied = _number(meta, "occupied_thresh", path, 0.65)
    free = _number(meta, "free_thresh", path, 0.196)
    if not 0 <= free < occupied <= 1:
        raise ArenaError(f"map file {path}: need 0 <= free_thresh < occupied_thresh <= 1, got {free}, {occupied}")
    image_path = (path.parent / str(meta["image"])).resolve()
    pixels = _read_pixels(image_path, path)
    grid = occupancy_from_image(pixels, negate, occupied, free)[::-1]  # rows bottom-up
    return arena_from_occupancy(grid, resolution, origin, name or path.stem, path)


def arena_from_occupancy(
    grid: np.ndarray, resolution: float, origin: tuple[float, float], name: str, source: Path | str = "map"
) -> Arena:
    """Arena from an occupancy grid (rows bottom-up, 0 free, else blocked) with its lower-left corner at origin."""
    free_rows, free_cols = np.nonzero(grid == 0)
    if free_rows.size == 0:
        raise ArenaError(f"map {source} has no free pixel")
    r0, r1, c0, c1 = free_rows.min(), free_rows.max() + 1, free_cols.min(), free_cols.max() + 1
    ox, oy = origin

    def to_rect(row0: int, row1: int, col0: int, col1: int, label: str) -> Rect:
        return Rect(
            ox + col0 * resolution,
            oy + row0 * resolution,
            ox + col1 * resolution,
            oy + row1 * resolution,
            label,
        )

    bounds = to_rect(r0, r1, c0, c1, "field")
    inner = grid[r0:r1, c0:c1] != 0
    pieces = _merge_runs(inner)
    obstacles = tuple(
        to_rect(r0 + a, r0 + b, c0 + c, c0 + d, f"M{i + 1}") for i, (a, b, c, d) in enumerate(sorted(pieces))
    )
    return Arena(name=name, bounds=bounds, obstacles=obstacles)


def write_ros_map(arena: Arena, directory: str | Path, resolution: float = 0.05, wall_px: int = 2) -> Path:
    """Rasterise an arena into a map_server map (PGM + YAML) with a ``wall_px`` thick perimeter wall.

    The map origin is placed so that the arena keeps its own coordinates. Returns the YAML path.
    """
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    cols = round(arena.width / resolution) + 2 * wall_px
    rows = round(arena.height / resolution) + 2 * wall_px
    origin = (arena.bounds.x_min - wall_px * resolution, arena.bounds.y_min - wall_px * resolution)
    xs = origin[0] + (np.arange(cols) + 0.5) * resolution
    ys = origin[1] + (np.arange(rows) + 0.5) * resolution
    gx, gy = np.meshgrid(xs, ys)
    blocked = ~arena.in_field(gx, gy) | arena.in_obstacle(gx, gy)
    image = np.where(blocked, 0, 254).astype(np.uint8)[::-1]
    Image.fromarray(image, mode="L").save(directory / f"{arena.name}.pgm")
    meta = {
        "image": f"{arena.name}.pgm",
        "resolution": resolution,
        "origin": [float(origin[0]), float(origin[1]), 0.0],
        "negate": 0,
        "occupied_thresh": 0.65,
        "free_thresh": 0.196,
    }
    yaml_path = directory / f"{arena.name}.yaml"
    yaml_path.write_text(yaml.safe_dump(meta, sort_keys=False))
    return yaml_path
