"""``trajectories.png``: the arena with the greedy path of each algorithm's final policy (the paper's Fig. 4).

One panel per case x backend. The arena comes from the run's own config (``cfg.arena``, ``cfg.case``) through
:func:`sim2real.world.build.make_world`: field walls, obstacles (dark grey), zones (light red / blue / grey),
enemies as rotated boxes, the start (star). A run on a field with a reality gap is drawn on **its drawn field**
(``field.json``): the obstacles and enemies where they really are, the map's obstacles and enemies as dashed
outlines where they differ, a map obstacle missing on the field as a red dashed outline, boxes the map does not
know hatched brown. Each algorithm's path is the first test episode of its lowest seed (the same seed, so the same
field, for every algorithm of a panel where they share one), ground truth (``true_x``, ``true_y``) when logged,
else the estimate, with the start prepended; paths of different algorithms are shifted by a few centimetres so
that shared moves stay visible. The dotted black line is the best path: the oracle's (noise-free simulator), on a
gapped field the path of its expected optimum (``field.json``).
"""

from __future__ import annotations

import itertools
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.lines import Line2D
from matplotlib.patches import Patch, Polygon, Rectangle

from sim2real.analysis.groups import RunGroup, primary_groups
from sim2real.analysis.measures import run_gap
from sim2real.analysis.options import FigureSkipped, PlotOptions
from sim2real.analysis.runs import Run
from sim2real.analysis.style import algo_colour, algo_name, backend_name, backend_order, save_figure
from sim2real.envs.gym_task import GYM_BACKEND
from sim2real.experiment.factory import build_backend_params, build_world
from sim2real.world.build import World

_PATH_OFFSET_M = 0.07


def greedy_path(run: Run) -> tuple[np.ndarray, float] | None:
    """(points (n + 1, 2) in metres, map frame, start first; test reward) of the first test episode, or None."""
    if run.steps is None:
        return None
    test = run.steps[run.steps["phase"] == "test"]
    if test.empty:
        return None
    episode = test["episode"].min()
    moves = test[test["episode"] == episode].sort_values("t")
    use_truth = moves[["true_x", "true_y"]].notna().all().all()
    xy = moves[["true_x", "true_y"] if use_truth else ["est_x", "est_y"]].to_numpy(dtype=float)
    start = np.asarray(world_of(run).case.start, dtype=float)[None, :]  # the config holds only what differs
    return np.vstack([start, xy]), float(moves["reward"].sum())


def world_of(run: Run) -> World:
    """The world of a run, rebuilt from its config."""
    return build_world(arena=run.config["arena"], case=run.config["case"])


def oracle_path(run: Run, world: World) -> tuple[np.ndarray, float]:
    """Cell-centre path (start first, metres) and reward of the oracle for this run's world and LiDAR."""
    from sim2real.envs.oracle import solve_case

    result = solve_case(world, build_backend_params(run.config["backend"]).lidar)
    return np.array([world.grid.centre(cell) for cell in result.path]), float(result.reward)


def _outline(ax: Axes, corners, colour: str, label: str | None = None, width: float = 1.2) -> None:
    ax.add_patch(Polygon(np.asarray(corners), closed=True, fill=False, edgecolor=colour, linestyle="--",
                         linewidth=width, zorder=3, label=label))  # fmt: skip


def draw_field(ax: Axes, world: World, record: dict) -> None:
    """The drawn field of a run (``field.json``'s ``field``) over the nominal map: true obstacles and enemies
    filled, the map's where they differ as dashed outlines, missing map obstacles red dashed, unknown boxes."""
    field = record.get("field", {})
    missing = {name for group in field.get("missing_obstacles", []) for name in str(group).split("+")}
    for rect in world.arena.obstacles:
        _outline(
            ax,
            rect.corners(),
            "#d62728" if rect.name in missing else "0.55",
            width=1.6 if rect.name in missing else 0.9,
        )
    for corners in field.get("obstacles", []):
        ax.add_patch(Polygon(np.asarray(corners), closed=True, color="0.35", zorder=1))
    for corners in field.get("extra_boxes", []):
        ax.add_patch(Polygon(np.asarray(corners), closed=True, facecolor="#c49c6b", edgecolor="#6b4423", hatch="///",
                             zorder=2))  # fmt: skip
    for box in world.case.enemy_boxes(world.enemy_size):
        _outline(ax, box, "0.3")
    for corners in field.get("enemies", []):
        ax.add_patch(Polygon(np.asarray(corners), closed=True, facecolor="black", edgecolor="black", zorder=2))


def gap_active(run: Run) -> bool:
    """Whether the run's field differs from the map (``field.json``'s ``gap_active``)."""
    return bool((run.field_record or {}).get("gap_active"))


def draw_arena(ax: Axes, world: World, record: dict | None = None) -> None:
    """Field, zones, obstacles, enemies and start, map frame in metres; ``record`` (a gapped run's
    ``field.json``): its drawn field instead of the map's obstacles and enemies."""
    b = world.arena.bounds
    for zone in world.arena.zones:
        colour = "#f4cccc" if zone.name.startswith("red") else "#cfe2f3" if zone.name.startswith("blue") else "#eeeeee"
        ax.add_patch(
            Rectangle(
                (zone.x_min, zone.y_min), zone.x_max - zone.x_min, zone.y_max - zone.y_min, color=colour, zorder=0
            )
        )
    if record is not None:
        draw_field(ax, world, record)
    else:
        for rect in world.arena.obstacles:
            corner, size = (rect.x_min, rect.y_min), (rect.x_max - rect.x_min, rect.y_max - rect.y_min)
            ax.add_patch(Rectangle(corner, *size, color="0.35", zorder=1))
        for box in world.case.enemy_boxes(world.enemy_size):
            ax.add_patch(Polygon(box, closed=True, facecolor="black", edgecolor="black", zorder=2))
    ax.add_patch(
        Rectangle((b.x_min, b.y_min), b.x_max - b.x_min, b.y_max - b.y_min, fill=False, linewidth=3, edgecolor="black")
    )
    ax.plot(*world.case.start, marker="*", markersize=16, color="gold", markeredgecolor="black", zorder=6, linestyle="")
    ax.set_xlim(b.x_min - 0.15, b.x_max + 0.15)
    ax.set_ylim(b.y_min - 0.15, b.y_max + 0.15)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m] (map frame)")
    ax.set_ylabel("y [m]")


def _draw_path(ax: Axes, points: np.ndarray, colour: str, style: str, label: str, offset: float) -> None:
    shifted = points + offset
    ax.plot(
        shifted[:, 0],
        shifted[:, 1],
        color=colour,
        linestyle=style,
        linewidth=2.2,
        marker="o",
        markersize=4,
        label=label,
        zorder=4,
    )
    for (x0, y0), (x1, y1) in itertools.pairwise(shifted):
        if np.hypot(x1 - x0, y1 - y0) > 0.05:
            ax.annotate(
                "",
                (x1, y1),
                ((x0 + x1) / 2, (y0 + y1) / 2),
                arrowprops=dict(arrowstyle="->", color=colour, lw=1.5),
                zorder=5,
            )
    ax.plot(*shifted[-1], marker="s", markersize=9, color=colour, markeredgecolor="black", zorder=5)


def _panel_runs(groups: list[RunGroup]) -> list[Run]:
    """One run with a test episode per group: the lowest seed that every group has, else each group's lowest."""
    with_path = [[r for r in g.runs if greedy_path(r) is not None] for g in groups]
    shared = set.intersection(*({r.seed for r in runs} for runs in with_path))
    if shared:
        return [next(r for r in runs if r.seed == min(shared)) for runs in with_path]
    return [runs[0] for runs in with_path]


def best_path(run: Run, world: World) -> tuple[np.ndarray, str]:
    """(cell-centre path, label) of the best episode: on a gapped field its expected optimum's path, else the
    oracle's."""
    record = run.field_record or {}
    if gap_active(run) and record.get("expected_optimum_path"):
        cells = [tuple(c) for c in record["expected_optimum_path"]]
        value = record.get("expected_optimum", float("nan"))
        return np.array([world.grid.centre(c) for c in cells]), f"best path on this field (expected {value:.3g})"
    path, reward = oracle_path(run, world)
    return path, f"oracle optimum (reward {reward:g})"


def _draw_panel(ax: Axes, groups: list[RunGroup], warn: list[str]) -> bool:
    """Draw one panel; returns whether it shows a gapped field."""
    runs = _panel_runs(groups)
    first = runs[0]
    world = world_of(first)
    on_field = gap_active(first)
    draw_arena(ax, world, first.field_record if on_field else None)
    if on_field and len({r.seed for r in runs}) > 1:
        warn.append(f"trajectories: {world.case.name} {first.backend}: the algorithms share no seed; the field drawn "
                    f"is seed {first.seed}'s, the other paths ran on their own fields")  # fmt: skip
    try:
        path, label = best_path(first, world)
        _draw_path(ax, path, "black", ":", label, 0.0)
    except Exception as err:  # the oracle is a reference only; a failure must not lose the figure
        warn.append(f"trajectories: no oracle path for {first.path} ({err})")
    for i, (group, run) in enumerate(zip(groups, runs, strict=True)):
        points, reward = greedy_path(run) or (np.zeros((1, 2)), 0.0)
        offset = _PATH_OFFSET_M * (i + 1 - (len(groups) + 1) / 2) if len(groups) > 1 else _PATH_OFFSET_M
        stays = ", stays at start" if np.all(np.hypot(*(points - points[0]).T) < 0.2) else ""
        label = f"{algo_name(group.key.algo)}, seed {run.seed} (test reward {reward:g}{stays})"
        _draw_path(ax, points, algo_colour(group.key.algo), "-", label, offset)
    where = f", gap {run_gap(first)} field of seed {first.seed}" if on_field else ""
    ax.set_title(f"case {world.case.name}, {backend_name(groups[0].key.backend)}{where}")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=2, fontsize=9)
    return on_field


def _arena_handles(field: bool) -> list:
    handles = [
        Patch(color="0.35", label="obstacle"),
        Patch(color="black", label="enemy robot"),
        Patch(color="#f4cccc", label="red zone"),
        Patch(color="#cfe2f3", label="blue zone"),
        Line2D([], [], marker="*", color="gold", markeredgecolor="black", markersize=12, linestyle="", label="start"),
    ]
    if field:
        handles += [
            Patch(fill=False, edgecolor="0.4", linestyle="--", label="the map's obstacle / enemy"),
            Patch(fill=False, edgecolor="#d62728", linestyle="--", label="map obstacle missing on the field"),
            Patch(facecolor="#c49c6b", edgecolor="#6b4423", hatch="///", label="box the map does not know"),
        ]
    return handles


def make_trajectories(groups: list[RunGroup], options: PlotOptions, warn: list[str] | None = None) -> list[Path]:
    """Write ``trajectories``: one panel per arena case x backend with a logged test episode."""
    warn = [] if warn is None else warn
    arena = [g for g in primary_groups(groups) if g.key.backend != GYM_BACKEND]  # a Gymnasium task has no field
    chosen = [g for g in arena if any(greedy_path(r) is not None for r in g.runs)]
    if not chosen:
        raise FigureSkipped("no arena run with a test episode in its steps.csv")
    slots = sorted({(g.key.case, g.key.backend) for g in chosen}, key=lambda s: (s[0], backend_order(s[1])))
    cols = min(2, len(slots))
    rows = int(np.ceil(len(slots) / cols))
    # constrained layout keeps each panel's legend (below it) clear of the next row's title, with equal aspect
    fig, axes = plt.subplots(rows, cols, figsize=(7.6 * cols, 6.0 * rows + 1.0), squeeze=False, layout="constrained")
    fields = False
    for ax, (case, backend) in zip(axes.flat, slots, strict=False):
        in_slot = [g for g in chosen if (g.key.case, g.key.backend) == (case, backend)]
        try:
            fields = _draw_panel(ax, in_slot, warn) or fields
        except Exception as err:  # a config the world builder rejects: name it, keep the other panels
            warn.append(f"trajectories: cannot draw case {case}, backend {backend}: {err}")
            ax.set_axis_off()
    for ax in list(axes.flat)[len(slots) :]:
        ax.set_axis_off()
    fig.suptitle("Greedy path of each final policy (first test episode; start ★, end ■)")
    fig.legend(handles=_arena_handles(fields), loc="outside lower center", ncol=5)
    return save_figure(fig, options.out_dir, "trajectories", options.formats)
