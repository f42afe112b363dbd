from pathlib import Path

import numpy as np
import pytest
import yaml
from PIL import Image

from sim2real.config.presets import preset
from sim2real.world.arena import ArenaError, arena_from_spec
from sim2real.world.build import ArenaParams, make_arena
from sim2real.world.geometry import Rect
from sim2real.world.rosmap import load_ros_map, occupancy_from_image, write_ros_map

SHARED_MAP = Path(__file__).resolve().parents[1].parent / "shared" / "maps" / "icra2019.yaml"
RES = 0.05


def _components(rects: tuple[Rect, ...]) -> list[Rect]:
    """Bounding boxes of groups of touching rectangles (a map obstacle decodes into several runs)."""
    groups: list[list[Rect]] = []
    for rect in rects:
        touching = [g for g in groups if any(rect.inflated(1e-6).overlaps(o) for o in g)]
        merged = [rect] + [r for g in touching for r in g]
        groups = [g for g in groups if g not in touching] + [merged]
    return [
        Rect(min(r.x_min for r in g), min(r.y_min for r in g), max(r.x_max for r in g), max(r.y_max for r in g))
        for g in groups
    ]


def _matches(a: Rect, b: Rect, tol: float) -> bool:
    return np.allclose([a.x_min, a.y_min, a.x_max, a.y_max], [b.x_min, b.y_min, b.x_max, b.y_max], atol=tol)


def test_trinary_rule_and_negate():
    pixels = np.array([[0, 254, 205, 100]], dtype=np.uint8)
    assert occupancy_from_image(pixels, False, 0.65, 0.196).tolist() == [[100, 0, -1, -1]]
    assert occupancy_from_image(pixels, True, 0.65, 0.196).tolist() == [[0, 100, 100, -1]]


def test_round_trip_of_a_generated_map(tmp_path):
    arena = arena_from_spec("toy", [3.0, 2.0], {"A": [1.0, 0.5, 1.5, 1.5], "B": [2.2, 0.0, 2.4, 0.6]})
    loaded = load_ros_map(write_ros_map(arena, tmp_path, resolution=RES))
    assert _matches(loaded.bounds, arena.bounds, 1e-9)
    found = _components(loaded.obstacles)
    assert len(found) == 2
    for rect in arena.obstacles:
        assert any(_matches(rect, f, 1e-9) for f in found), rect


def test_png_map_with_negate_and_origin(tmp_path):
    image = np.zeros((20, 40), dtype=np.uint8)  # negate: 0 is free
    image[[0, -1], :] = 255
    image[:, [0, -1]] = 255
    image[5:10, 10:15] = 255  # rows 5..9 from the top
    Image.fromarray(image).save(tmp_path / "m.png")
    (tmp_path / "m.yaml").write_text(
        yaml.safe_dump({"image": "m.png", "resolution": 0.1, "origin": [-1.0, 2.0, 0.0], "negate": 1})
    )
    arena = load_ros_map(tmp_path / "m.yaml")
    assert _matches(arena.bounds, Rect(-0.9, 2.1, 2.9, 3.9), 1e-9)
    (box,) = _components(arena.obstacles)
    # columns 10..14 -> x -1 + 1.0 .. -1 + 1.5; rows 5..9 from the top of 20 -> 10..14 from the bottom
    assert _matches(box, Rect(0.0, 3.0, 0.5, 3.5), 1e-9)


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ("image: m.pgm\nresolution: 0.05\n", r"lacks key\(s\) \['origin'\]"),
        ("image: m.pgm\nresolution: fast\norigin: [0, 0, 0]\n", "resolution = 'fast' is not a number"),
        ("image: m.pgm\nresolution: -1\norigin: [0, 0, 0]\n", "resolution = -1.0 must be positive"),
        ("image: m.pgm\nresolution: 0.05\norigin: [0, 0]\n", r"origin = \[0, 0\] must be \[x, y, yaw\]"),
        ("image: missing.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n", "missing.pgm cannot be read"),
        ("image: [unclosed\n", "is not valid YAML"),
        ("image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nfree_thresh: 0.9\n", "free_thresh < occupied_thresh"),
    ],
)
def test_malformed_map_files_are_named(tmp_path, content, message):
    path = tmp_path / "bad.yaml"
    path.write_text(content)
    Image.fromarray(np.full((4, 4), 254, dtype=np.uint8)).save(tmp_path / "m.pgm")
    with pytest.raises(ArenaError, match=message) as info:
        load_ros_map(path)
    assert str(path) in str(info.value)


def test_missing_map_file_is_named(tmp_path):
    with pytest.raises(ArenaError, match="does not exist"):
        load_ros_map(tmp_path / "nowhere.yaml")


@pytest.mark.skipif(not SHARED_MAP.is_file(), reason="the shared ICRA 2019 map is not beside the project")
def test_real_icra2019_map_agrees_with_the_config():
    """The RoboRTS map (map frame = field frame + 0.10 m) decodes to our obstacle table within one pixel."""
    arena = load_ros_map(SHARED_MAP)
    config = make_arena(ArenaParams(**preset("arena", "icra2019")))
    offset = 0.10
    assert _matches(arena.bounds, Rect(0.10, 0.10, 8.10, 5.10), RES + 1e-6)
    found = _components(arena.obstacles)
    for rect in config.obstacles:
        shifted = Rect(rect.x_min + offset, rect.y_min + offset, rect.x_max + offset, rect.y_max + offset)
        # one pixel, plus half a pixel where the table's edge is off the pixel grid (O4's y = 2.375)
        assert any(_matches(shifted, f, 1.5 * RES + 1e-6) for f in found), f"{rect.name} not found in the map"
    # everything else in the map is a sliver of at most one pixel's thickness (scanning artefacts)
    unmatched = [f for f in found if not any(_matches(f, r.inflated(0), 0.2) for r in config.obstacles)]
    assert all(min(f.x_max - f.x_min, f.y_max - f.y_min) <= RES + 1e-6 for f in unmatched), unmatched
