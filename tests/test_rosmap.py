import re
from pathlib import Path

import numpy as np
import pytest
import yaml
from PIL import Image

from sim2real.world.arena import ArenaError, arena_from_spec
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


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ("negate: maybe\n", "negate = 'maybe' must be 0 or 1"),
        ("negate: 2\n", "negate = 2 must be 0 or 1"),  # was read as 1, then the error blamed the start
        ("origin: [a, b, c]\n", "origin[0] = 'a' is not a number"),
        ("origin: [.nan, 0.0, 0.0]\n", "origin[0] = nan must be a finite number"),
        ("resolution: .nan\n", "resolution = nan must be a finite number"),
        ("resolution: .inf\n", "resolution = inf must be a finite number"),
    ],
)
def test_map_values_map_server_would_misread_are_named(tmp_path, content, message):
    write_ros_map(arena_from_spec("toy", [3.0, 2.0], {}), tmp_path)
    meta = yaml.safe_load((tmp_path / "toy.yaml").read_text())
    meta.update(yaml.safe_load(content))
    (tmp_path / "toy.yaml").write_text(yaml.safe_dump(meta))
    with pytest.raises(ArenaError, match=re.escape(message)):
        load_ros_map(tmp_path / "toy.yaml")


def test_map_yaml_pointing_at_the_image_or_a_folder_is_named(tmp_path):
    write_ros_map(arena_from_spec("toy", [3.0, 2.0], {}), tmp_path)
    with pytest.raises(ArenaError, match=r"is not a text \(YAML\) file: arena.map_yaml must name the map's .yaml"):
        load_ros_map(tmp_path / "toy.pgm")
    with pytest.raises(ArenaError, match="is a directory"):
        load_ros_map(tmp_path)


@pytest.mark.parametrize(("width", "height"), [(20000, 12000), (6000, 5000)])
def test_a_huge_image_is_refused_before_it_is_decoded(tmp_path, width, height):
    """A 20000 x 12000 px map made PIL raise its decompression-bomb error (a traceback); 6000 x 5000 px is below
    PIL's guard but above the loader's bound. Only the header is needed: the image is refused before decoding."""
    (tmp_path / "huge.yaml").write_text("image: huge.pgm\nresolution: 0.05\norigin: [0.0, 0.0, 0.0]\n")
    (tmp_path / "huge.pgm").write_bytes(f"P5\n{width} {height}\n255\n".encode())
    with pytest.raises(ArenaError, match=r"more than the 25,000,000 pixels this loader accepts|is larger than"):
        load_ros_map(tmp_path / "huge.yaml")
