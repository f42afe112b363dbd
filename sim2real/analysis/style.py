"""Shared look of every figure (colours, names, fonts) and writing a figure in the requested formats."""

from __future__ import annotations

from pathlib import Path
from typing import TypeAlias

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
from matplotlib.figure import Figure

#: a matplotlib colour: a name or hex string, or an RGB(A) tuple of floats in [0, 1]
Colour: TypeAlias = str | tuple[float, float, float] | tuple[float, float, float, float]
#: One colour per algorithm (the paper draws Deep PILCO red).
ALGO_COLOURS = {"pilco": "#d62728", "dqn": "#1f77b4", "random": "#7f7f7f"}
ALGO_NAMES = {"pilco": "Deep PILCO", "dqn": "DQL", "random": "random policy"}
BACKEND_NAMES = {
    "sim": "simulator (sim)",
    "twin": "real-robot twin (twin)",
    "ros": "real robot (ros)",
    "gym": "Gymnasium task",
}
FORMATS = ("png", "pdf", "svg")
_FALLBACK_COLOURS = ("#2ca02c", "#9467bd", "#8c564b", "#e377c2", "#bcbd22", "#17becf")

plt.rcParams.update(
    {
        "font.size": 11,
        "axes.titlesize": 12,
        "axes.labelsize": 11,
        "legend.fontsize": 9.5,
        "xtick.labelsize": 10,
        "ytick.labelsize": 10,
        "figure.dpi": 110,
        "savefig.dpi": 150,
        "axes.grid": True,
        "grid.alpha": 0.3,
    }
)


def algo_colour(algo: str) -> str:
    """The colour of ``algo`` (a stable fallback colour for algorithms without one)."""
    if algo in ALGO_COLOURS:
        return ALGO_COLOURS[algo]
    return _FALLBACK_COLOURS[sum(map(ord, algo)) % len(_FALLBACK_COLOURS)]


def algo_name(algo: str, variant_label: str = "") -> str:
    """``DQL`` or ``DQL (lr=0.01)``."""
    name = ALGO_NAMES.get(algo, algo)
    return f"{name} ({variant_label})" if variant_label else name


def backend_name(backend: str) -> str:
    return BACKEND_NAMES.get(backend, backend)


def save_figure(fig: Figure, out_dir: Path, stem: str, formats: tuple[str, ...]) -> list[Path]:
    """Write ``out_dir/stem.<format>`` for every format, close the figure, and return the paths."""
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for fmt in formats:
        path = out_dir / f"{stem}.{fmt}"
        fig.savefig(path, bbox_inches="tight")
        paths.append(path)
    plt.close(fig)
    return paths


def backend_order(backend: str) -> tuple[int, str]:
    """Sort key: sim, twin, ros, then others by name."""
    return ({"sim": 0, "twin": 1, "ros": 2}.get(backend, 3), backend)
