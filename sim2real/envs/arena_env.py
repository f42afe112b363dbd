"""The paper's decision problem as a Gymnasium environment, ``sim2real/Arena-v0``."""

from __future__ import annotations

import copy
import logging
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from sim2real.core.types import Pose2D
from sim2real.envs.oracle import (
    OracleResult,
    expected_reward_map,
    solve_expected,
    solve_field,
    solve_field_truth,
    solve_visibility,
    visibility_map,
)
from sim2real.robots.base import Backend, MoveOutcome, SimulatedField
from sim2real.sensing.detection import Detection, DetectionParams, detect_enemies
from sim2real.world.arena import ArenaError
from sim2real.world.build import World
from sim2real.world.grid import MOVE_NAMES, MOVES

PAD = -1.0  #: value of an empty enemy slot in the observation
LOG = logging.getLogger("sim2real.env")


class ArenaEnv(gym.Env[np.ndarray, int]):
    """A robot chooses one of four neighbouring grid cells per iteration and is rewarded for seeing n enemies.

    ## Observation (Box, float32, map frame, metres)
    | index | meaning |
    |---|---|
    | 0, 1 | estimated robot x, y (the robot's own localisation) |
    | 2 .. 2k+1 | detected enemy centres x, y, sorted by x; empty slots hold -1 |
    | 2k+2 | N_E, enemies detected (clipped at k slots) |

    ## Actions (Discrete(4))
    0 east (+x), 1 north (+y), 2 west (-x), 3 south (-y): the goal is the neighbouring cell's centre. A goal that
    is blocked or off the field leaves the robot where it is (``info["reached"]`` False, ``info["message"]`` why).

    ## Reward
    1 when N_E equals the case's target n, else 0 (the paper's eq. 1), after every move.

    ## Episode end
    Truncated after ``episode_length`` iterations (10, as in the paper); never terminated early.

    ## Info
    ``est_x``, ``est_y``, ``detected`` (observation indices 0, 1 and N_E, for the runner's steps.csv), ``true_x``,
    ``true_y`` (ground truth, NaN on a real robot), ``true_visible`` (-1 when unknown), ``true_reward`` (after a
    move: the reward ground truth gives, 1.0 when ``true_visible`` equals the target; NaN when unknown), ``robot_s``
    (robot-clock seconds of the iteration), ``exec_s`` (= robot_s / real_time_factor, or measured), ``reached``,
    ``message``, ``outcome`` (why: reached, blocked, off_field, refused, nav_failed, aborted, timeout,
    disconnected; :data:`sim2real.robots.base.Outcome`), ``cell`` (row, col of the commanded cell).
    Failed moves are logged (logger ``sim2real.env``): at INFO on a real robot, at DEBUG on the simulators.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": []}  # type: ignore[misc]  # gym.Env: an instance field
    observation_space: spaces.Box
    action_space: spaces.Discrete  # type: ignore[assignment]  # gym types it Space[ActType]; Discrete is one

    def __init__(
        self,
        *,
        world: World,
        backend: Backend,
        backend_params: Any,
        detection: DetectionParams,
        detection_slots: int = 3,
    ) -> None:
        """The env over ``world`` driven through ``backend`` (built from ``backend_params``: ``SimParams`` or
        ``RosParams``, whose ``lidar`` the detector uses). From presets or config values:
        :func:`sim2real.experiment.factory.build_arena_env` (``gym.make("sim2real/Arena-v0", ...)``)."""
        case_params = world.case
        self.world = world
        self.detection_params = detection
        self.backend, self.backend_params = backend, backend_params
        self.lidar = self.backend_params.lidar
        self.nominal_oracle = self._solve_oracle()
        field = self.backend.field if isinstance(self.backend, SimulatedField) else None
        #: the optimum of the world the robot really is in: the nominal one, or that of the gap's field
        self.oracle = (
            solve_field(self.world, field, self.lidar, self.detection_params)
            if field is not None and field.params.active
            else self.nominal_oracle
        )
        if detection_slots < max(1, self.target):
            raise ArenaError(f"detection_slots = {detection_slots} must be at least case.target = {self.target}")
        self.slots = detection_slots
        b = self.world.arena.bounds
        low = np.array([b.x_min - 1, b.y_min - 1] + [PAD] * 2 * self.slots + [0], dtype=np.float32)
        high = np.array(
            [b.x_max + 1, b.y_max + 1] + [max(b.x_max, b.y_max) + 1] * 2 * self.slots + [self.slots],
            dtype=np.float32,
        )
        self.observation_space = spaces.Box(low, high, dtype=np.float32)
        self.action_space = spaces.Discrete(len(MOVES))
        self._cell = self.world.grid.cell_of(*case_params.start)
        self._t = 0

    @property
    def episode_length(self) -> int:
        return self.world.case.episode_length

    @property
    def measures_time(self) -> bool:
        """Whether the backend measures time on a wall clock (a real robot): :class:`MeasuredClock`."""
        return self.backend.measures_time

    @property
    def target(self) -> int:
        """n: the number of detected enemies that earns reward 1."""
        target = self.world.case.target
        assert target is not None  # Case resolves null to its number of enemies
        return target

    def _solve_oracle(self) -> OracleResult:
        """The best possible episode; fails when no rewarding cell can be reached from the start."""
        visible = visibility_map(self.world, self.lidar, self.detection_params.min_points)
        start = self.world.grid.cell_of(*self.world.case.start)
        if not any(visible[c] == self.world.case.target for c in self.world.grid.reachable(start)):
            cell_size = self.world.grid.cell_size
            raise ArenaError(
                f"arena.cell_size = {cell_size} m leaves no cell reachable from case.start = "
                f"{list(self.world.case.start)} that sees case.target = {self.world.case.target} enemies"
            )
        return solve_visibility(self.world, visible)

    def expected_optimum(self, scans_per_cell: int = 32, seed: int = 0) -> OracleResult:
        """The best expected episodic reward under the backend's own noise (simulators with a ``field`` only).

        Each reachable cell is probed ``scans_per_cell`` times with a copy of the backend (every noise and the
        gap's clutter included, one move's drift); the oracle then maximises the summed reward probabilities. This
        is what a perfect policy earns on average; ``self.oracle`` is the noise-free optimum.
        """
        if not isinstance(self.backend, SimulatedField):
            raise TypeError(f"{type(self.backend).__name__} has no simulated field to probe")
        field = self.backend.field
        probe_backend = copy.deepcopy(self.backend)
        probe_backend.reset(self.world.case.start_pose, seed=seed)

        def probe(cell):
            return self.detect(probe_backend.sense_in(cell)).count == self.target

        cells = field.nav_grid.free_cells()
        return solve_expected(self.world, field.nav_grid, expected_reward_map(self.world, probe, cells, scans_per_cell))

    def true_optimum(self) -> OracleResult:
        """The best episodic reward by ground truth on the backend's field (simulators with a ``field`` only):
        noise-free, the truly visible count instead of the detector's (:func:`.oracle.solve_field_truth`)."""
        field = getattr(self.backend, "field", None)
        if field is None:
            raise TypeError(f"{type(self.backend).__name__} has no simulated field")
        return solve_field_truth(self.world, field, self.detection_params.min_points)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        self._t = 0
        self._cell = self.world.grid.cell_of(*self.world.case.start)
        outcome = self.backend.reset(self.world.case.start_pose, seed=int(self.np_random.integers(2**63 - 1)))
        obs, _, info = self._observe(outcome)
        return obs, info

    def step(self, action: int):
        if not (isinstance(action, int | np.integer) and 0 <= action < len(MOVES)):
            raise ValueError(f"action {action!r} is not in {self.action_space}")
        goal_cell = self.world.grid.neighbour(self._cell, int(action))
        gx, gy = self.world.grid.centre(goal_cell)
        outcome = self.backend.move_to(Pose2D(gx, gy, 0.0))
        if outcome.reached:
            self._cell = goal_cell
        else:
            level = logging.INFO if self.backend.measures_time else logging.DEBUG
            LOG.log(level, "iteration %d, move %s to cell %s: %s (%s)", self._t, MOVE_NAMES[int(action)], goal_cell,
                    outcome.outcome, outcome.message)  # fmt: skip
        self._t += 1
        obs, n_detected, info = self._observe(outcome)
        reward = float(n_detected == self.target)
        known = info["true_visible"] >= 0
        info["true_reward"] = float(info["true_visible"] == self.target) if known else float("nan")
        return obs, reward, False, self._t >= self.episode_length, info

    def close(self) -> None:
        self.backend.close()

    def detect(self, outcome: MoveOutcome) -> Detection:
        """Run the paper's enemy detection on what the robot reported."""
        return detect_enemies(outcome.scan, outcome.estimated_pose, self.world.arena, self.lidar, self.detection_params)

    def _observe(self, outcome: MoveOutcome) -> tuple[np.ndarray, int, dict[str, Any]]:
        detection = self.detect(outcome)
        n_detected = min(detection.count, self.slots)
        obs = np.full(self.observation_space.shape, PAD, dtype=np.float32)
        pose = outcome.estimated_pose
        obs[0], obs[1], obs[-1] = pose.x, pose.y, n_detected
        if detection.count:
            order = np.argsort(detection.positions[:, 0], kind="stable")[: self.slots]
            obs[2 : 2 + 2 * order.size] = detection.positions[order].ravel()
        np.minimum(np.maximum(obs, self.observation_space.low, out=obs), self.observation_space.high, out=obs)
        truth = outcome.true_pose
        info = {
            "est_x": float(obs[0]),
            "est_y": float(obs[1]),
            "detected": int(obs[-1]),
            "true_x": float(truth.x) if truth else float("nan"),
            "true_y": float(truth.y) if truth else float("nan"),
            "true_visible": -1 if outcome.true_visible is None else int(outcome.true_visible),
            "robot_s": float(outcome.robot_s),
            "exec_s": float(outcome.robot_s / self.backend.real_time_factor),
            "reached": bool(outcome.reached),
            "message": outcome.message,
            "outcome": outcome.outcome,
            "cell": self._cell,
        }
        return obs, n_detected, info
