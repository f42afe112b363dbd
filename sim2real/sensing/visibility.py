"""What the LiDAR can see in a known world: the ray-casting scene and the ground-truth count of visible enemies."""

from __future__ import annotations

import numpy as np

from sim2real.world.arena import Arena
from sim2real.world.geometry import Boxes


def visible_enemies(beam_hits: np.ndarray, n_static: int, n_enemies: int, min_points: int) -> int:
    """Ground truth: enemies hit by at least ``min_points`` noise-free beams (box indices after the static ones)."""
    beams_per_box = np.bincount(beam_hits + 1, minlength=n_static + n_enemies + 1)  # index 0: no hit
    return int(np.count_nonzero(beams_per_box[n_static + 1 :] >= min_points))


def static_scene(arena: Arena) -> Boxes:
    """The field (rays from inside it stop at the perimeter wall) and its obstacles, as boxes."""
    return Boxes.from_rects([arena.bounds, *arena.obstacles])


def world_scene(arena: Arena, enemy_boxes: list[np.ndarray]) -> tuple[Boxes, int]:
    """The ray-casting scene: static boxes first, then one box per enemy; also the number of static boxes."""
    static = static_scene(arena)
    return static + Boxes.from_corners(enemy_boxes), len(static)
