"""Figures: the positional scale map (the paper's Fig. 4)."""

from __future__ import annotations

import os

import numpy as np

from telescale.board import BOARD_SIZE, PEG_RADIUS, PEG_XY, peg_tops
from telescale.io import atomic_path
from telescale.scaling import PositionalScaling

__all__ = ["plot_scale_map", "save_figure_atomic"]


def save_figure_atomic(fig, path: str, **kwargs) -> str:
    """Save a matplotlib figure to path via a temporary file and an atomic rename."""
    with atomic_path(path, os.path.splitext(path)[1] or ".png") as tmp:
        fig.savefig(tmp, **kwargs)
    return path


def plot_scale_map(
    path: str, *, k: float = 100.0, min_scale: float = 0.5, max_scale: float = 1.0
) -> str:
    """Write Fig. 4, scale_s over the board seen from above, to a PNG; return the path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ps = PositionalScaling(peg_tops=peg_tops(), k=k, min_scale=min_scale, max_scale=max_scale)
    xs = np.linspace(0, BOARD_SIZE[0], 401)
    ys = np.linspace(0, BOARD_SIZE[1], 401)
    grid = ps.scale_map(xs, ys)
    fig, ax = plt.subplots(figsize=(5.6, 4.6), dpi=150)
    im = ax.imshow(
        grid,
        origin="lower",
        extent=(0, BOARD_SIZE[0] * 1e3, 0, BOARD_SIZE[1] * 1e3),
        cmap="viridis",
        vmin=min_scale,
        vmax=max_scale,
    )
    for name, (x, y) in PEG_XY.items():
        ax.add_patch(
            plt.Circle((x * 1e3, y * 1e3), PEG_RADIUS * 1e3, fill=False, color="w", lw=1.0)
        )
        ax.annotate(
            name.removeprefix("peg_"), (x * 1e3, y * 1e3 - 6), color="w", ha="center", fontsize=7
        )
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_title(f"Positional scaling $scale_s$ (k={k:g}/m, min={min_scale:g}, max={max_scale:g})")
    fig.colorbar(im, ax=ax, label="$scale_s$")
    fig.tight_layout()
    save_figure_atomic(fig, path)
    plt.close(fig)
    return path
