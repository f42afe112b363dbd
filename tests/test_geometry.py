import numpy as np
import pytest

from sim2real.world.geometry import (
    OVERLAP_TOLERANCE_M,
    Rect,
    box_corners,
    convex_polygons_overlap,
    points_in_convex_polygon,
)


def test_rect_contains_inflate_and_overlap():
    r = Rect(1.0, 2.0, 3.0, 2.5, "r")
    assert r.centre == (2.0, 2.25)
    assert r.contains(1.0, 2.0) and r.contains(3.0, 2.5) and not r.contains(3.01, 2.2)
    grown = r.inflated(0.5)
    assert (grown.x_min, grown.y_min, grown.x_max, grown.y_max) == (0.5, 1.5, 3.5, 3.0)
    assert r.overlaps(Rect(2.9, 2.4, 4.0, 4.0))
    assert not r.overlaps(Rect(3.0, 2.0, 4.0, 2.5))  # touching edges do not overlap


@pytest.mark.parametrize("depth_m", [0.0, 1e-12, 0.5 * OVERLAP_TOLERANCE_M, 2 * OVERLAP_TOLERANCE_M, 1e-6, 0.3])
@pytest.mark.parametrize("turned", [False, True])
def test_both_overlap_tests_use_one_tolerance(depth_m: float, turned: bool) -> None:
    """Two unit squares overlapping by ``depth_m`` (along x, or along y): the same answer from both tests."""
    a = Rect(0.0, 0.0, 1.0, 1.0)
    b = Rect(0.0, 1.0 - depth_m, 1.0, 2.0 - depth_m) if turned else Rect(1.0 - depth_m, 0.0, 2.0 - depth_m, 1.0)
    expected = depth_m > OVERLAP_TOLERANCE_M
    assert a.overlaps(b) is expected and b.overlaps(a) is expected
    assert convex_polygons_overlap(a.corners(), b.corners()) is expected
    assert convex_polygons_overlap(b.corners(), a.corners()) is expected


def test_rect_rejects_negative_size():
    with pytest.raises(ValueError, match="non-positive size"):
        Rect(1.0, 0.0, 0.5, 1.0, "bad")


def test_box_corners_rotated_quarter_turn():
    corners = box_corners(1.0, 1.0, np.pi / 2, 0.6, 0.4)
    # length 0.6 now along y, width 0.4 along x
    assert np.allclose(corners[:, 0].min(), 0.8) and np.allclose(corners[:, 0].max(), 1.2)
    assert np.allclose(corners[:, 1].min(), 0.7) and np.allclose(corners[:, 1].max(), 1.3)


def test_polygon_overlap_and_inside():
    a = box_corners(0.0, 0.0, 0.0, 1.0, 1.0)
    assert convex_polygons_overlap(a, box_corners(0.8, 0.0, np.pi / 4, 0.5, 0.5))
    assert not convex_polygons_overlap(a, box_corners(2.0, 0.0, np.pi / 4, 0.5, 0.5))
    inside = points_in_convex_polygon(np.array([[0.0, 0.0], [0.49, -0.49], [0.6, 0.0]]), a)
    assert inside.tolist() == [True, True, False]
