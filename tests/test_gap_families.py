"""The gap taken apart: one preset per family, each the strong preset's values of that family and nothing else."""

import dataclasses

import numpy as np
import pytest

from sim2real.experiment.config.presets import build_params, preset
from sim2real.experiment.factory import build_arena_env
from sim2real.robots.gap_params import _NOT_A_GAP, GAP_FAMILIES, GapParams

FAMILIES = tuple(GAP_FAMILIES)


def test_the_families_split_every_field_that_makes_a_gap():
    gap_fields = {f.name for f in dataclasses.fields(GapParams)} - _NOT_A_GAP
    listed = [name for names in GAP_FAMILIES.values() for name in names]
    assert sorted(listed) == sorted(gap_fields)  # each field in exactly one family


@pytest.mark.parametrize("family", FAMILIES)
def test_a_family_preset_is_the_strong_preset_restricted_to_its_family(family):
    strong = build_params(GapParams, preset("gap", "strong"), "backend.gap")
    one = build_params(GapParams, preset("gap", f"strong_{family}"), "backend.gap")
    assert one.name == f"strong_{family}" and one.active
    for name in {f.name for f in dataclasses.fields(GapParams)} - _NOT_A_GAP:
        expected = getattr(strong, name) if name in GAP_FAMILIES[family] else getattr(GapParams(), name)
        assert getattr(one, name) == expected, name


def test_a_family_field_is_the_strong_fields_own_components():
    """Each component draws from its own generator: the map family of seed 3 is the strong field of seed 3 with
    only its map errors (same moved obstacles, same missing one, same unknown boxes)."""
    backend = preset("backend", "twin")
    strong = build_arena_env(case="1v2", backend={**backend, "gap": {**preset("gap", "strong"), "seed": 3}})
    only_map = build_arena_env(case="1v2", backend={**backend, "gap": {**preset("gap", "strong_map"), "seed": 3}})
    a, b = strong.backend.field, only_map.backend.field
    assert a.missing == b.missing and len(a.extra) == len(b.extra) == 2
    for mine, theirs in zip((*a.obstacles, *a.extra, *a.enemies), (*b.obstacles, *b.extra, *b.enemies), strict=True):
        assert np.allclose(mine, theirs)
    assert dataclasses.astuple(b.localisation) == (0.0, 0.0, 0.0) and b.lidar == only_map.lidar
    sensing = build_arena_env(case="1v2", backend={**backend, "gap": {**preset("gap", "strong_sensing"), "seed": 3}})
    assert sensing.backend.field.lidar == strong.backend.field.lidar  # the same mount error
    assert sensing.backend.field.range_bias_m == strong.backend.field.range_bias_m
