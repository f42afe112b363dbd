"""Choosing a backend from its config (``backend.kind``): the simulator here, ROS through rosbridge lazily."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from sim2real.core.errors import ConfigError
from sim2real.experiment.config.presets import build_params
from sim2real.robots.base import Backend
from sim2real.robots.sim import SimBackend, SimParams
from sim2real.sensing.detection import DetectionParams
from sim2real.world.build import World


def make_backend(
    values: Mapping[str, Any] | Any, world: World, detection: DetectionParams, instance: Backend | None = None
) -> tuple[Backend, Any]:
    """Build the backend named by ``values["kind"]`` (``sim`` or ``ros``); returns it and its parameters."""
    kind = values.get("kind", "sim") if isinstance(values, Mapping) else getattr(values, "kind", "sim")
    if kind == "sim":
        params = build_params(SimParams, values, "backend")
        boxes = world.case.enemy_boxes(world.enemy_size)
        backend = instance or SimBackend(
            world.arena, world.grid, boxes, params, detection.min_points, start_xy=tuple(world.case.start)
        )
        return backend, params
    if kind == "ros":
        from sim2real.robots.ros.backend import RosBackend, RosParams  # needs roslibpy; imported only when used

        params = build_params(RosParams, values, "backend")
        return instance or RosBackend(params, world), params
    raise ConfigError(f"backend.kind = {kind!r} is unknown; use 'sim' or 'ros'")
