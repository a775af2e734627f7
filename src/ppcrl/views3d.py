"""3-D views of formation trajectories: a static PNG (matplotlib) and an interactive HTML (plotly).

Both take ``t`` (T,) seconds, ``positions`` (T, M, 3) local metres with columns north, east, up,
and ``names`` (M strings); ``leader_index`` picks the leader (usually the virtual leader). A
follower that is not flying at a sample (lost) has NaN for all three coordinates there; the
leader is always present and nothing may be infinite. Plots
put east on x, north on y and up on z. Above ``max_uavs`` followers an evenly spaced subset is
drawn and the title says so. Files are written atomically (temporary file, then ``os.replace``).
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

MAX_LEGEND_UAVS = 12
"""Above this many drawn UAVs the legend lists no individual followers."""

MAX_LINE_POINTS = 2000
HOVER = "<br>east %{x} m<br>north %{y} m<br>up %{z} m<extra></extra>"
"""Hover text of a trajectory (plotly template), after the UAV's name."""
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
    tt, pos, leader, shown, n_followers = _prepare(t, positions, names, leader_index, max_uavs)
    if isinstance(snapshots, bool) or not isinstance(snapshots, int) or snapshots < 0:
        raise ValueError(f"snapshots must be a non-negative int, got {snapshots!r}")
    fig = Figure(figsize=(9.0, 7.0), dpi=110)
    FigureCanvasAgg(fig)
    ax = cast(Axes3D, fig.add_subplot(projection="3d"))
    ax.computed_zorder = False  # draw in zorder: followers, snapshots, leader, markers
    rows = _even_indices(tt.size, MAX_LINE_POINTS)
    enu = pos[:, :, [1, 0, 2]]  # east, north, up
    colors = _colors(len(shown))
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
    for k in _even_indices(tt.size, snapshots) if snapshots else []:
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
    ax.set_title(_title(n_followers, len(shown)), fontsize=10)
    handles, _ = ax.get_legend_handles_labels()
    handles += _legend_proxies(many, snapshots > 0, len(shown))
    ax.legend(handles=handles, fontsize=7, loc="upper left")
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    out = Path(path)
    write_bytes(out, buf.getvalue())
    return out


def write_trajectories_html(
    path: str | os.PathLike[str],
    *,
    t: npt.ArrayLike,
    positions: npt.ArrayLike,
    names: Sequence[str],
    leader_index: int = 0,
    max_uavs: int = 300,
    max_frames: int = 200,
) -> Path:
    """Write a self-contained interactive plotly 3-D view; returns the path written.

    plotly.js is embedded (opens with no network). Trajectories are drawn as lines; a time
    slider (plotly frames, at most ``max_frames`` evenly spaced instants) and a play button move
    one marker per drawn UAV along them.
    """
    import plotly.graph_objects as go

    tt, pos, leader, shown, n_followers = _prepare(t, positions, names, leader_index, max_uavs)
    if isinstance(max_frames, bool) or not isinstance(max_frames, int) or max_frames < 1:
        raise ValueError(f"max_frames must be a positive int, got {max_frames!r}")
    rows = _even_indices(tt.size, max(max_frames, 500))
    frames_at = _even_indices(tt.size, max_frames)
    enu = np.round(pos[:, :, [1, 0, 2]], 2)
    fol = np.asarray(shown, dtype=int)
    palette = "Turbo"
    if fol.size <= MAX_LEGEND_UAVS:  # one named trace per follower, with hover
        colours = [f"rgba{tuple(round(255 * c) for c in rgba[:3])}" for rgba in _colors(fol.size)]
        traces = [
            go.Scatter3d(
                x=_gaps(enu[rows, j, 0]),
                y=_gaps(enu[rows, j, 1]),
                z=_gaps(enu[rows, j, 2]),
                mode="lines",
                name=names[j],
                line={"width": 3, "color": colours[k]},
                hovertemplate=names[j] + HOVER,
                connectgaps=False,
            )
            for k, j in enumerate(fol)
        ]
    else:  # many: one line trace, separated by NaN gaps, coloured per UAV
        gap = np.full((fol.size, 1, 3), np.nan)
        lines = np.concatenate([enu[rows][:, fol].transpose(1, 0, 2), gap], axis=1)
        xyz = [[None if np.isnan(v) else v for v in col] for col in lines.reshape(-1, 3).T.tolist()]
        traces = [
            go.Scatter3d(
                x=xyz[0],
                y=xyz[1],
                z=xyz[2],
                mode="lines",
                name=f"followers ({fol.size} drawn)",
                line={
                    "width": 2,
                    "color": np.repeat(np.arange(fol.size), rows.size + 1),
                    "colorscale": palette,
                },
                hoverinfo="skip",
                connectgaps=False,
            )
        ]
    traces += [
        go.Scatter3d(
            x=enu[rows, leader, 0],
            y=enu[rows, leader, 1],
            z=enu[rows, leader, 2],
            mode="lines",
            name=f"{names[leader]} (leader)",
            line={"width": 6, "color": "black"},
            hoverinfo="name",
        ),
    ]
    moving = [len(traces), len(traces) + 1]  # the two marker traces the frames move

    def moved(k: int) -> list[go.Scatter3d]:
        """Marker positions at sample ``k``; frames carry only these, styles stay."""
        return [
            go.Scatter3d(x=_gaps(enu[k, fol, 0]), y=_gaps(enu[k, fol, 1]), z=_gaps(enu[k, fol, 2])),
            go.Scatter3d(x=enu[k, [leader], 0], y=enu[k, [leader], 1], z=enu[k, [leader], 2]),
        ]

    k0 = int(frames_at[0])
    traces += [
        go.Scatter3d(
            x=_gaps(enu[k0, fol, 0]),
            y=_gaps(enu[k0, fol, 1]),
            z=_gaps(enu[k0, fol, 2]),
            mode="markers",
            marker={"size": 4, "color": np.arange(fol.size), "colorscale": palette},
            text=[names[j] for j in fol],
            hoverinfo="text",
            name="followers now",
        ),
        go.Scatter3d(
            x=enu[k0, [leader], 0],
            y=enu[k0, [leader], 1],
            z=enu[k0, [leader], 2],
            mode="markers",
            marker={"size": 7, "color": "black", "symbol": "diamond"},
            name="leader now",
            hoverinfo="name",
        ),
    ]
    frames = [
        go.Frame(data=moved(int(k)), traces=moving, name=f"f{i}") for i, k in enumerate(frames_at)
    ]
    redraw = {"duration": 0, "redraw": True}  # 3-D traces only animate with redraw
    steps = [
        {
            "method": "animate",
            "label": f"{tt[k]:.1f}",
            "args": [[f"f{i}"], {"mode": "immediate", "frame": redraw}],
        }
        for i, k in enumerate(frames_at)
    ]
    play = {
        "method": "animate",
        "label": "Play",
        "args": [None, {"frame": {"duration": 50, "redraw": True}, "fromcurrent": True}],
    }
    pause = {
        "method": "animate",
        "label": "Pause",
        "args": [[None], {"mode": "immediate", "frame": redraw}],
    }
    fig = go.Figure(data=traces, frames=frames)
    fig.update_layout(
        title=_title(n_followers, len(shown)),
        scene={
            "xaxis_title": "East (m)",
            "yaxis_title": "North (m)",
            "zaxis_title": "Up (m)",
            "aspectmode": "data",  # one scale on all three axes
        },
        sliders=[
            {
                "steps": steps,
                "x": 0.15,
                "len": 0.85,
                "currentvalue": {"prefix": "t = ", "suffix": " s", "xanchor": "right"},
            }
        ],
        updatemenus=[
            {"type": "buttons", "buttons": [play, pause], "x": 0.0, "y": 0.0, "xanchor": "left"}
        ],
        margin={"l": 0, "r": 0, "t": 40, "b": 0},
    )
    html = fig.to_html(
        include_plotlyjs=True, full_html=True, default_width="100%", default_height="100vh"
    )
    if '<script src="http' in html or "<script src='http" in html:
        raise RuntimeError("plotly output references an external script; expected it inline")
    out = Path(path)
    write_bytes(out, html.encode("utf-8"))
    return out


def _prepare(
    t: npt.ArrayLike,
    positions: npt.ArrayLike,
    names: Sequence[str],
    leader_index: int,
    max_uavs: int,
) -> tuple[np.ndarray, np.ndarray, int, list[int], int]:
    """Validate; return t, positions, leader, drawn follower indices, total follower count."""
    tt = np.asarray(t, dtype=float)
    pos = np.asarray(positions, dtype=float)
    if tt.ndim != 1 or tt.size == 0:
        raise ValueError(f"t must be a non-empty 1-D array of seconds, got shape {tt.shape}")
    if pos.ndim != 3 or pos.shape[0] != tt.size or pos.shape[2] != 3 or pos.shape[1] == 0:
        raise ValueError(f"positions must have shape (T={tt.size}, M, 3), got {pos.shape}")
    m = pos.shape[1]
    if len(names) != m:
        raise ValueError(f"names must hold M={m} strings, got {len(names)}")
    if not np.all(np.isfinite(tt)):
        raise ValueError("t must be finite (found NaN or inf)")
    if not 0 <= leader_index < m:
        raise ValueError(f"leader_index must be in [0, {m}), got {leader_index}")
    absent = np.isnan(pos).all(axis=2)
    if np.isinf(pos).any() or (np.isnan(pos).any(axis=2) & ~absent).any():
        raise ValueError("positions must be finite, or NaN on all three axes where a UAV is absent")
    if absent[:, leader_index].any() or absent.all(axis=0).any():
        raise ValueError("the leader must be present at every sample and each UAV at one at least")
    if max_uavs < 1:
        raise ValueError(f"max_uavs must be at least 1, got {max_uavs}")
    followers = [j for j in range(m) if j != leader_index]
    shown = [followers[i] for i in _even_indices(len(followers), max_uavs)]
    return tt, pos, leader_index, shown, len(followers)


def _even_indices(n: int, k: int) -> np.ndarray:
    """Up to ``k`` evenly spaced indices into ``range(n)``, first and last included."""
    if n <= k:
        return np.arange(n)
    return np.unique(np.round(np.linspace(0, n - 1, k)).astype(int))


def _colors(n: int) -> list[tuple[float, float, float, float]]:
    from matplotlib import colormaps

    cmap = colormaps["tab10" if n <= 10 else "turbo"]
    if n <= 10:
        return [cmap(i) for i in range(n)]
    return [cmap(x) for x in np.linspace(0.05, 0.95, n)]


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


def _gaps(values: np.ndarray) -> list[float | None]:
    """Values for plotly, NaN (an absent UAV) as None."""
    return [None if np.isnan(v) else float(v) for v in values]


def _legend_proxies(many: bool, snaps: bool, n_shown: int) -> list[Line2D]:
    proxies = []
    if many:
        proxies.append(Line2D([], [], color="tab:blue", label=f"followers ({n_shown} drawn)"))
    proxies.append(Line2D([], [], ls="", marker="o", color="0.3", label="start"))
    proxies.append(Line2D([], [], ls="", marker="^", color="0.3", label="end"))
    if snaps:
        proxies.append(Line2D([], [], ls="--", color="0.35", label="formation snapshots"))
    return proxies


def _title(n_followers: int, n_shown: int) -> str:
    title = f"Formation trajectories: leader + {n_followers} followers"
    if n_shown < n_followers:
        title += f" (showing {n_shown} of {n_followers}, evenly thinned)"
    return title
