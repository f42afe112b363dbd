"""Columns of the CSV files every run writes (units in the README's "Output files" section)."""

#: episodes.csv: one row per episode, flushed when the episode ends.
EPISODE_COLUMNS: tuple[str, ...] = (
    "episode",  # 0-based index within its phase
    "phase",  # train | test
    "reward",  # episodic reward: sum of the iteration rewards
    "optimal_reward",  # the oracle's optimum for this case (noise-free simulator)
    "n_iterations",  # iterations in the episode
    "failed_moves",  # iterations whose move did not reach its goal (steps.csv outcome other than reached)
    "compute_s",  # s, measured learning + decision time of the episode
    "exec_s",  # s, execution time (simulators: modelled robot clock / real_time_factor; robots: measured)
    "reset_s",  # s, bringing the robot back to the start (not part of exec_s)
    "wall_s",  # s, cumulative compute_s + exec_s since training began
    "algo",
    "case",
    "backend",
    "seed",
)

#: steps.csv: one row per iteration.
STEP_COLUMNS: tuple[str, ...] = (
    "episode",
    "phase",
    "t",  # iteration within the episode, 0-based
    "action",  # 0 east, 1 north, 2 west, 3 south
    "est_x",  # m, map frame: the robot's estimated position after the move
    "est_y",
    "true_x",  # m, map frame: ground truth (empty on a real robot)
    "true_y",
    "detected",  # N_E detected by the LiDAR detector
    "true_visible",  # ground-truth visible enemies (-1 on a real robot)
    "reward",
    "reached",  # 1 if the robot reached the goal cell
    "outcome",  # why: reached, blocked, off_field, refused, nav_failed, aborted, timeout, disconnected
    "exec_s",  # s, execution time of this iteration
)

#: <run dir>/field.json (simulated backends): the reality gap, the drawn field and its optima (README, "field.json").
FIELD_RECORD = "field.json"
#: <run dir>/transfer.json (fine-tune and zero-shot runs): the run whose final agent this one started from.
TRANSFER_RECORD = "transfer.json"
