"""The static 3-D view of formation trajectories: a PNG (matplotlib); `ppcrl.viewer` writes
the interactive one. Inputs as `ppcrl.trajectories` describes; east on x, north on y, up on
z, one scale on all three. Written atomically (temporary file, then ``os.replace``).
"""

from __future__ import annotations

import io
import os
from collections.abc import Sequence
from pathlib import Path
from typing import cast

import numpy as np
import numpy.typing as npt
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from mpl_toolkits.mplot3d import Axes3D
from mpl_toolkits.mplot3d.art3d import Line3DCollection

from ppcrl.atomic import write_bytes
from ppcrl.trajectories import MAX_LEGEND_UAVS, even_indices, palette, prepare, title

MAX_LINE_POINTS = 2000
"""Trajectories are drawn with at most this many evenly spaced samples."""


def plot_trajectories_png(
    path: str | os.PathLike[str],
    *,
    t: npt.ArrayLike,
    positions: npt.ArrayLike,
    names: Sequence[str],
    leader_index: int = 0,
    max_uavs: int = 300,
    snapshots: int = 4,
) -> Path:
    """Save a 3-D PNG of the trajectories; returns the path written.

    The leader is a thick black line, followers are coloured; circles mark starts, triangles
    ends. At ``snapshots`` evenly spaced instants (0 for none) a grey segment joins each drawn
    follower to the leader, showing the formation shape.
    """
    tt, pos, leader, shown, n_followers = prepare(t, positions, names, leader_index, max_uavs)
    if isinstance(snapshots, bool) or not isinstance(snapshots, int) or snapshots < 0:
        raise ValueError(f"snapshots must be a non-negative int, got {snapshots!r}")
    fig = Figure(figsize=(9.0, 7.0), dpi=110)
    FigureCanvasAgg(fig)
    ax = cast(Axes3D, fig.add_subplot(projection="3d"))
    ax.computed_zorder = False  # draw in zorder: followers, snapshots, leader, markers
    rows = even_indices(tt.size, MAX_LINE_POINTS)
    enu = pos[:, :, [1, 0, 2]]  # east, north, up
    colors = palette(len(shown))
    many = len(shown) + 1 > MAX_LEGEND_UAVS
    if many:
        segments = [enu[rows, j] for j in shown]
        ax.add_collection3d(
            Line3DCollection(segments, colors=colors, linewidths=0.6, alpha=0.7, zorder=1)
        )
    else:
        for c, j in zip(colors, shown, strict=True):
            e, n, u = enu[rows, j].T
            ax.plot(e, n, u, color=c, linewidth=1.2, label=names[j], zorder=1)
    e, n, u = enu[rows, leader].T
    ax.plot(e, n, u, color="black", linewidth=2.8, label=f"{names[leader]} (leader)", zorder=4)
    _markers(ax, enu, leader, shown, colors, small=many)
    for k in even_indices(tt.size, snapshots) if snapshots else []:
        segs = [np.stack([enu[k, leader], enu[k, j]]) for j in shown if _present(enu[k, j])]
        ax.add_collection3d(
            Line3DCollection(
                segs, colors="0.35", linewidths=0.7 if not many else 0.3, linestyles="--", zorder=2
            )
        )
        ax.text(*enu[k, leader], f" t={tt[k]:.1f} s", fontsize=7, color="0.25")
    ax.set_xlabel("East (m)")
    ax.set_ylabel("North (m)")
    ax.set_zlabel("Up (m)")
    lo, hi = np.nanmin(enu, axis=(0, 1)), np.nanmax(enu, axis=(0, 1))
    # one scale on all three axes, so that a 3 m climb does not look like a dive
    half = max(0.525 * float(np.max(hi - lo)), 1.0)
    mid = (lo + hi) / 2
    ax.set_xlim(mid[0] - half, mid[0] + half)
    ax.set_ylim(mid[1] - half, mid[1] + half)
    ax.set_zlim(mid[2] - half, mid[2] + half)
    ax.set_box_aspect((1.0, 1.0, 1.0))
    ax.set_title(title(n_followers, len(shown)), fontsize=10)
    handles, _ = ax.get_legend_handles_labels()
    handles += _legend_proxies(many, snapshots > 0, len(shown))
    ax.legend(handles=handles, fontsize=7, loc="upper left")
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    out = Path(path)
    write_bytes(out, buf.getvalue())
    return out


def _markers(
    ax: Axes3D,
    enu: np.ndarray,
    leader: int,
    shown: list[int],
    colors: list[tuple[float, float, float, float]],
    *,
    small: bool,
) -> None:
    """Start (circle) and end (triangle) markers; the leader's are black and drawn last."""
    size = 6.0 if small else 22.0
    present = ~np.isnan(enu[:, :, 0])
    first = np.argmax(present, axis=0)
    last = enu.shape[0] - 1 - np.argmax(present[::-1], axis=0)
    for rows, marker in ((first, "o"), (last, "^")):
        if shown:
            e, n, u = enu[rows[shown], shown].T
            ax.scatter(e, n, u, c=colors, marker=marker, s=size, depthshade=False, zorder=5)
        e, n, u = enu[rows[leader], leader]
        ax.scatter([e], [n], [u], c="black", marker=marker, s=40, depthshade=False, zorder=6)


def _present(point: np.ndarray) -> bool:
    return bool(np.isfinite(point).all())


def _legend_proxies(many: bool, snaps: bool, n_shown: int) -> list[Line2D]:
    proxies = []
    if many:
        proxies.append(Line2D([], [], color="tab:blue", label=f"followers ({n_shown} drawn)"))
    proxies.append(Line2D([], [], ls="", marker="o", color="0.3", label="start"))
    proxies.append(Line2D([], [], ls="", marker="^", color="0.3", label="end"))
    if snaps:
        proxies.append(Line2D([], [], ls="--", color="0.35", label="formation snapshots"))
    return proxies
