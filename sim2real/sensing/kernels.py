"""Compiled kernels of the simulated LiDAR and the enemy detector (numba generalized ufuncs).

Why gufuncs: numba compiles its ufunc targets even when ``NUMBA_DISABLE_JIT`` is set (sim2real-train and the
tests set it so that tianshou's own kernels are not compiled), so the simulator is compiled in every process, and
the tests check the very code the runs use. A gufunc cannot call other jitted helpers under that setting, so each
kernel is one self-contained loop nest. :func:`compiled` builds them on first use (set-up, not import) and caches
the machine code on disk (numba's ``cache=True``: ``__pycache__`` beside this file, or ``NUMBA_CACHE_DIR``), so only
the first process after an install compiles (seconds); later ones load it (a fraction of a second).

Arithmetic: every kernel does the operations of the vectorised numpy code it replaced, in the same order (no
fast-math, no fused multiply-add), so its results are bit for bit those of that code (``tests/support/
reference_sensing.py`` keeps it; the tests compare). Trigonometry stays in numpy, outside the kernels. Two sums
follow numpy's own order: a group's centroid is its first point plus numpy's pairwise sum of the rest (what
``np.add.reduceat`` does). One comparison cannot: the old merge test used ``np.linalg.norm``, which goes through
BLAS (a fused multiply-add on this machine, a plain one elsewhere); the kernel uses ``sqrt(dx*dx + dy*dy)``, within
one ulp of it, which decides a merge differently only for circles within about 1e-16 m of ``merge_distance``.

Shapes: n beams, k boxes, p obstacles. Frames: map frame, metres, radians.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass
from typing import Any

import numpy as np

#: entries of the scan kernel's ``settings``: laser x, y (m), max range (m), whether to perturb (0: the raw
#: distances), the LiDAR's noise, dropout, bias (m) and range_min (m), whether the field's stage follows, and its
#: noise, dropout and bias (m)
SCAN_SETTINGS = (
    "x", "y", "range_max", "perturb", "noise", "dropout", "bias", "range_min",
    "field_stage", "field_noise", "field_dropout", "field_bias",
)  # fmt: skip
#: entries of the perturb kernel's ``settings``
PERTURB_SETTINGS = ("noise", "dropout", "bias", "range_min", "range_max")
#: entries of the detect kernel's ``settings`` (see :func:`detect_settings`)
DETECT_SETTINGS = (
    "x", "y", "range_min", "range_max", "increment", "wraps", "min_points", "gap_base", "gap_factor",
    "radius_factor", "half_depth", "max_radius", "field_x_min", "field_y_min", "field_x_max", "field_y_max",
    "obstacle_margin", "merge_distance",
)  # fmt: skip


#: metres: a box is skipped for a beam only when the beam passes its bounding circle by more than this
_CULL_MARGIN = 1e-6
#: squared lengths compare as the lengths do only where they differ by more than these relative factors (hypot
#: is correctly rounded to within an ulp, a sum of squares to within two) and lie far from under- and overflow
_BELOW, _ABOVE = 1.0 - 1e-9, 1.0 + 1e-9
_TINY, _HUGE = 1e-290, 1e290


def _scan(ca, sa, table, settings, z, u, z_field, u_field, ranges, index):  # pragma: no cover - compiled; checked
    """Slab-method ray casting of beams (cos ``ca``, sin ``sa``, (n,)) against the boxes of ``table``
    (:attr:`sim2real.world.geometry.Boxes.ray_table`), then the LiDAR's noise (draws z, u) and, when asked, the
    field's own per-scan noise after it (draws z_field, u_field), each as :func:`_perturb` does it.

    settings: :data:`SCAN_SETTINGS`. ranges (n,): to the nearest box surface (inf, or NaN once perturbed: none
    within range_max); index (n,): the box hit by the noise-free beam (-1: none). Boxes are tried in order and a
    later one wins only when strictly nearer (``np.argmin``'s first minimum). A box whose bounding circle the beam
    misses by more than :data:`_CULL_MARGIN` (beside it, behind the laser, beyond range_max or beyond the nearest
    hit so far) cannot be hit, so its slab test, which would give no hit, is skipped; every other box gets the
    full test, in the old code's arithmetic.
    """
    ox, oy, max_range, perturb = settings[0], settings[1], settings[2], settings[3] != 0
    n, k = ca.shape[0], table.shape[1]
    for i in range(n):
        ranges[i] = np.inf
        index[i] = -1
    for j in range(k):
        c, s, hx, hy = table[0, j], table[1, j], table[4, j], table[5, j]
        rel_x, rel_y = ox - table[2, j], oy - table[3, j]
        local_x, local_y = c * rel_x + s * rel_y, c * rel_y - s * rel_x  # the laser in the box's frame
        reach = table[6, j] + _CULL_MARGIN
        for i in range(n):
            along = -rel_x * ca[i] - rel_y * sa[i]  # the box centre along and across the beam
            across = -rel_x * sa[i] + rel_y * ca[i]
            if across > reach or across < -reach or along < -reach or along - reach > max_range:
                continue
            if along - reach > ranges[i]:
                continue
            inv_x = 1.0 / (ca[i] * c + sa[i] * s)
            inv_y = 1.0 / (sa[i] * c - ca[i] * s)
            tx1 = (-hx - local_x) * inv_x
            tx2 = (hx - local_x) * inv_x
            ty1 = (-hy - local_y) * inv_y
            ty2 = (hy - local_y) * inv_y
            # np.minimum / np.maximum: a NaN operand gives NaN
            min_x = tx1 if (tx1 < tx2 or tx1 != tx1) else tx2
            max_x = tx1 if (tx1 > tx2 or tx1 != tx1) else tx2
            min_y = ty1 if (ty1 < ty2 or ty1 != ty1) else ty2
            max_y = ty1 if (ty1 > ty2 or ty1 != ty1) else ty2
            near = min_x if (min_x > min_y or min_x != min_x) else min_y
            far = max_x if (max_x < max_y or max_x != max_x) else max_y
            t = near if near > 0 else far  # from inside a box (the field): where the ray leaves it
            if far < near or far <= 0 or t > max_range or t != t:
                continue
            if t < ranges[i]:
                ranges[i] = t
                index[i] = j
    if perturb:
        range_min = settings[7]
        for stage in range(2 if settings[8] != 0 else 1):
            base = 4 if stage == 0 else 9
            noise, dropout, bias = settings[base], settings[base + 1], settings[base + 2]
            draws_z, draws_u = (z, u) if stage == 0 else (z_field, u_field)
            for i in range(n):
                r = ranges[i]
                if noise != 0:
                    r = r * (1.0 + noise * draws_z[i])
                if draws_u[i] < dropout:
                    r = np.nan
                if bias != 0:
                    r = r + bias
                if not (r >= range_min and r <= max_range and r < np.inf):
                    r = np.nan
                ranges[i] = r


def _perturb(ranges, z, u, settings, out):  # pragma: no cover - compiled; checked against the reference
    """Range noise ``ranges x (1 + noise x z)``, dropout where ``u < dropout``, plus ``bias``; NaN where the result
    is not finite or outside [range_min, range_max]. noise 0 multiplies nothing, bias 0 adds nothing."""
    noise, dropout, bias, range_min, range_max = settings[0], settings[1], settings[2], settings[3], settings[4]
    for i in range(ranges.shape[0]):
        r = ranges[i]
        if noise != 0:
            r = r * (1.0 + noise * z[i])
        if u[i] < dropout:
            r = np.nan
        if bias != 0:
            r = r + bias
        if not (r >= range_min and r <= range_max and r < np.inf):
            r = np.nan
        out[i] = r


def _detect(ranges, cos_a, sin_a, settings, rects, work, index_work, count):  # noqa: C901  # one compiled kernel
    """The detector (:mod:`sim2real.sensing.detection`) on one scan: group, fit circles, filter, merge.

    ranges (n,): the scan (NaN: no return); cos_a, sin_a (n,): of each beam's map-frame angle; settings: see
    :data:`DETECT_SETTINGS`; rects (p, 4): known obstacles x_min, y_min, x_max, y_max; work (9, n) and index_work
    (5, n): scratch (a gufunc cannot allocate when ``NUMBA_DISABLE_JIT`` is set). Writes the ``count[0]`` enemies'
    centres to work row 7 (x0, y0, x1, y1, ...: at most n / 2 groups have min_points >= 2 points) and their radii
    to row 8.
    """
    lx, ly, range_min, range_max = settings[0], settings[1], settings[2], settings[3]
    increment, wraps, min_points = abs(settings[4]), settings[5] != 0, settings[6]
    gap_base, gap_factor, radius_factor, half_depth = settings[7], settings[8], settings[9], settings[10]
    max_radius, fx0, fy0, fx1, fy1 = settings[11], settings[12], settings[13], settings[14], settings[15]
    margin, merge_distance = settings[16], settings[17]
    n = ranges.shape[0]
    # valid points in the map frame, beam order
    px, py, pr, qx, qy, stack_x, stack_y = work[0], work[1], work[2], work[3], work[4], work[5], work[6]
    centres, radius = work[7], work[8]  # centres: x0, y0, x1, y1, ...
    breaks, ends, stack_lo, stack_n, stack_state = (
        index_work[0],
        index_work[1],
        index_work[2],
        index_work[3],
        index_work[4],
    )
    m = 0
    for i in range(n):
        r = ranges[i]
        if r < np.inf and r > -np.inf and r >= range_min and r <= range_max:
            px[m] = lx + r * cos_a[i]
            py[m] = ly + r * sin_a[i]
            pr[m] = r
            m += 1
    count[0] = 0
    if m < min_points:
        return
    # breaks between neighbours (the last point's neighbour is the first)
    last_break = -1
    for i in range(m):
        breaks[i] = 0
        j = i + 1 if i + 1 < m else 0
        dx, dy = px[j] - px[i], py[j] - py[i]
        spacing = (pr[i] if pr[i] < pr[j] else pr[j]) * increment
        threshold = gap_base + gap_factor * spacing
        # hypot(dx, dy) > threshold, decided on the squares where they are clearly apart (hypot is within an ulp
        # of the exact length), by hypot itself where they are within 1e-9 of each other
        square, limit = dx * dx + dy * dy, threshold * threshold
        if _TINY < limit < _HUGE and square < _HUGE and not (limit * _BELOW <= square <= limit * _ABOVE):
            apart = square > limit
        else:
            apart = math.hypot(dx, dy) > threshold
        if apart:
            breaks[i] = 1
            last_break = i
    if not wraps or last_break < 0:
        breaks[m - 1] = 1
        last_break = m - 1
    shift = (last_break + 1) % m  # rotate so that no group crosses the scan's seam
    n_groups = 0
    for q in range(m):
        i = q + shift if q + shift < m else q + shift - m
        qx[q] = px[i]
        qy[q] = py[i]
        if breaks[i] != 0:
            ends[n_groups] = q
            n_groups += 1
    found = 0
    start = 0
    for g in range(n_groups):
        end = ends[g]
        size = end - start + 1
        if size >= min_points:
            first_x, first_y, last_x, last_y = qx[start], qy[start], qx[end], qy[end]
            # centroid: np.add.reduceat's order, the first point plus numpy's pairwise sum of the others (blocks of
            # at most 128 summed with 8 accumulators, larger spans halved), its recursion run on the stack_* rows
            sum_x, sum_y = qx[start], qy[start]
            if size > 1:
                top = 0
                stack_lo[0], stack_n[0], stack_state[0] = start + 1, size - 1, 0
                value_x = 0.0
                value_y = 0.0
                while top >= 0:
                    lo, cnt = stack_lo[top], stack_n[top]
                    if cnt <= 128:
                        if cnt < 8:
                            value_x, value_y = -0.0, -0.0
                            for a in range(lo, lo + cnt):
                                value_x += qx[a]
                                value_y += qy[a]
                        else:
                            x0, x1, x2, x3 = qx[lo], qx[lo + 1], qx[lo + 2], qx[lo + 3]
                            x4, x5, x6, x7 = qx[lo + 4], qx[lo + 5], qx[lo + 6], qx[lo + 7]
                            y0, y1, y2, y3 = qy[lo], qy[lo + 1], qy[lo + 2], qy[lo + 3]
                            y4, y5, y6, y7 = qy[lo + 4], qy[lo + 5], qy[lo + 6], qy[lo + 7]
                            a = 8
                            blocks_end = cnt - cnt % 8
                            while a < blocks_end:
                                x0 += qx[lo + a]
                                x1 += qx[lo + a + 1]
                                x2 += qx[lo + a + 2]
                                x3 += qx[lo + a + 3]
                                x4 += qx[lo + a + 4]
                                x5 += qx[lo + a + 5]
                                x6 += qx[lo + a + 6]
                                x7 += qx[lo + a + 7]
                                y0 += qy[lo + a]
                                y1 += qy[lo + a + 1]
                                y2 += qy[lo + a + 2]
                                y3 += qy[lo + a + 3]
                                y4 += qy[lo + a + 4]
                                y5 += qy[lo + a + 5]
                                y6 += qy[lo + a + 6]
                                y7 += qy[lo + a + 7]
                                a += 8
                            value_x = ((x0 + x1) + (x2 + x3)) + ((x4 + x5) + (x6 + x7))
                            value_y = ((y0 + y1) + (y2 + y3)) + ((y4 + y5) + (y6 + y7))
                            while a < cnt:
                                value_x += qx[lo + a]
                                value_y += qy[lo + a]
                                a += 1
                        top -= 1
                        # hand the value up: a left half waits for its right half, a right half completes the sum
                        while top >= 0:
                            if stack_state[top] == 1:
                                stack_x[top], stack_y[top] = value_x, value_y
                                stack_state[top] = 2
                                half = stack_n[top] // 2
                                half -= half % 8
                                right_lo, right_n = stack_lo[top] + half, stack_n[top] - half
                                top += 1
                                stack_lo[top], stack_n[top], stack_state[top] = right_lo, right_n, 0
                                break
                            value_x = stack_x[top] + value_x
                            value_y = stack_y[top] + value_y
                            top -= 1
                    else:
                        half = cnt // 2
                        half -= half % 8
                        stack_state[top] = 1
                        top += 1
                        stack_lo[top], stack_n[top], stack_state[top] = lo, half, 0
                sum_x = sum_x + value_x
                sum_y = sum_y + value_y
            centroid_x, centroid_y = sum_x / size, sum_y / size
            chord_x, chord_y = last_x - first_x, last_y - first_y
            # the chord's normal on the side away from the sensor
            normal_x, normal_y = -chord_y, chord_x
            length = math.hypot(normal_x, normal_y)
            length = length if length > 1e-9 else 1e-9
            normal_x, normal_y = normal_x / length, normal_y / length
            if normal_x * (centroid_x - lx) + normal_y * (centroid_y - ly) < 0:
                normal_x, normal_y = normal_x * -1.0, normal_y * -1.0
            middle_x, middle_y = 0.5 * (first_x + last_x), 0.5 * (first_y + last_y)
            # sagitta: how far the group bulges toward the sensor; reach: farthest point from the chord's middle
            sagitta = -np.inf
            farthest = 0.0  # the largest squared distance from the middle
            for a in range(start, end + 1):
                bulge = -((qx[a] - first_x) * normal_x + (qy[a] - first_y) * normal_y)
                sagitta = bulge if bulge > sagitta else sagitta
                dx, dy = qx[a] - middle_x, qy[a] - middle_y
                square = dx * dx + dy * dy
                farthest = square if square > farthest else farthest
            # reach = the largest hypot: only points whose square is within 1e-9 of the largest can have it
            candidate = farthest * _BELOW if _TINY < farthest < _HUGE else -1.0
            reach = -np.inf
            for a in range(start, end + 1):
                dx, dy = qx[a] - middle_x, qy[a] - middle_y
                if dx * dx + dy * dy >= candidate:
                    distance = math.hypot(dx, dy)
                    reach = distance if distance > reach else reach
            sagitta = sagitta if sagitta > 0.0 else 0.0
            depth = half_depth - sagitta
            depth = depth if depth > 0.0 else 0.0
            cx, cy = middle_x + depth * normal_x, middle_y + depth * normal_y
            r = radius_factor * math.hypot(chord_x, chord_y)
            r = r if r > reach else reach
            # known structure: too large, at the wall or outside the field, inside a (grown) known obstacle
            keep = r <= max_radius and cx >= fx0 and cx <= fx1 and cy >= fy0 and cy <= fy1
            for o in range(rects.shape[0]):
                if not keep:
                    break
                if (
                    cx >= rects[o, 0] - margin
                    and cx <= rects[o, 2] + margin
                    and cy >= rects[o, 1] - margin
                    and cy <= rects[o, 3] + margin
                ):
                    keep = False
            if keep:  # merge into the first earlier enemy nearer than merge_distance
                merged = False
                for e in range(found):
                    dx, dy = cx - centres[2 * e], cy - centres[2 * e + 1]
                    if math.sqrt(dx * dx + dy * dy) < merge_distance:
                        centres[2 * e] = 0.5 * (centres[2 * e] + cx)
                        centres[2 * e + 1] = 0.5 * (centres[2 * e + 1] + cy)
                        radius[e] = r if r > radius[e] else radius[e]
                        merged = True
                        break
                if not merged:
                    centres[2 * found], centres[2 * found + 1], radius[found] = cx, cy, r
                    found += 1
        start = end + 1
    count[0] = found


@dataclass(frozen=True)
class Kernels:
    """The compiled kernels (numpy generalized ufuncs). Call them with C-contiguous float64 arrays.

    Attributes:
        scan: ``scan(cos (n,), sin (n,), table (7, k), settings (12,), z, u, z_field, u_field (n,)) -> ranges (n,),
            index (n,)``.
        perturb: ``perturb(ranges (n,), z (n,), u (n,), settings (5,)) -> ranges (n,)``.
        detect: ``detect(ranges (n,), cos (n,), sin (n,), settings (18,), rects (p, 4), work (9, n) float64,
            index_work (5, n) int64) -> count ()``; the enemies' centres in ``work[7, :2 count]``, radii in
            ``work[8, :count]``.
    """

    scan: Any
    perturb: Any
    detect: Any


_lock = threading.Lock()
_compiled: Kernels | None = None


def compiled() -> Kernels:
    """The kernels, compiled (or loaded from numba's cache) on the first call in this process."""
    global _compiled
    with _lock:
        if _compiled is None:
            from numba import guvectorize

            def build(signature: str, layout: str, function: Any) -> Any:
                gufunc = guvectorize([signature], layout, nopython=True, cache=True)(function)
                return getattr(gufunc, "ufunc", gufunc)  # the numpy gufunc itself: no Python wrapper per call

            _compiled = Kernels(
                scan=build(
                    "void(float64[:], float64[:], float64[:, :], float64[:], float64[:], float64[:], float64[:], "
                    "float64[:], float64[:], int64[:])",
                    "(n),(n),(r,k),(s),(n),(n),(n),(n)->(n),(n)",
                    _scan,
                ),
                perturb=build(
                    "void(float64[:], float64[:], float64[:], float64[:], float64[:])", "(n),(n),(n),(s)->(n)", _perturb
                ),
                detect=build(
                    "void(float64[:], float64[:], float64[:], float64[:], float64[:, :], float64[:, :], int64[:, :], "
                    "int64[:])",
                    "(n),(n),(n),(s),(p,c),(w,n),(v,n)->()",
                    _detect,
                ),
            )
        return _compiled
