"""The interactive 3-D view of a run: one self-contained HTML page (no library, no network).

The page (template ``viewer.html`` beside this file) draws the trajectories on a canvas with
one scale on all three axes: drag to rotate, shift-drag to pan, the wheel to zoom; hovering
a trajectory shows the UAV, the time and its east/north/up position; a legend entry per UAV
(one for all followers above ``MAX_LEGEND_UAVS``) hides or shows it; a slider and a play
button move a marker per UAV in time. With ``references`` and ``funnels`` it also draws each
follower's funnel: the box |ω| < ζ around its slot, cut across the slot's direction of travel,
at evenly spaced instants and joined along the path (a tube).

The data travels as JSON inside the page: positions in metres rounded to 1 cm, funnel
half-widths to 1 mm, times to 1 ms; at most ``POINT_BUDGET`` trajectory samples and
``RING_BUDGET`` funnel cross-sections in all, so a page stays under 1 MB whatever the
formation's size.
"""

from __future__ import annotations

import html
import json
import os
from collections.abc import Sequence
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from ppcrl.atomic import write_bytes
from ppcrl.trajectories import MAX_LEGEND_UAVS, even_indices, palette, prepare, title

POINT_BUDGET = 24_000
"""Trajectory samples in one page at most (all traces together)."""

MAX_ROWS = 2000
"""Samples per trajectory at most."""

TUBE_RINGS = 120
"""Funnel cross-sections drawn per follower at most."""

RING_BUDGET = 4_800
"""Funnel cross-sections in one page at most (all followers together)."""


def write_trajectories_html(
    path: str | os.PathLike[str],
    *,
    t: npt.ArrayLike,
    positions: npt.ArrayLike,
    names: Sequence[str],
    leader_index: int = 0,
    max_uavs: int = 300,
    max_frames: int = 200,
    references: npt.ArrayLike | None = None,
    funnels: npt.ArrayLike | None = None,
) -> Path:
    """Write the interactive 3-D view of a formation as one HTML file.

    Parameters
    ----------
    path : str or path-like
        The file to write (atomically: a temporary file, then a rename).
    t : array_like, shape (T,)
        Sample times (s).
    positions : array_like, shape (T, M, 3)
        Positions (m), columns north, east, up; NaN on all three where a UAV is absent.
    names : sequence of str, length M
        One name per UAV, shown in the legend and on hover.
    leader_index : int
        The leader's column of `positions` (drawn black and thick).
    max_uavs : int
        Followers drawn at most (evenly thinned above; the title says so).
    max_frames : int
        Instants on the time slider at most (evenly spaced, first and last included; no
        more than the samples drawn).
    references, funnels : array_like, shape (T, M, 3), optional
        Each UAV's slot (m; north, east, up) and the funnel's half-widths ζ there (m; same
        columns): the tube drawn around the slot. NaN where a UAV has none (the leader).

    Returns
    -------
    Path
        The file written.

    Raises
    ------
    ValueError
        On inputs of the wrong shape or values (the message names the argument).
    """
    tt, pos, leader, shown, n_followers = prepare(t, positions, names, leader_index, max_uavs)
    if isinstance(max_frames, bool) or not isinstance(max_frames, int) or max_frames < 1:
        raise ValueError(f"max_frames must be a positive int, got {max_frames!r}")
    if (references is None) != (funnels is None):
        raise ValueError("references and funnels go together: give both or neither")
    per = max(2, min(MAX_ROWS, POINT_BUDGET // (len(shown) + 1)))
    rows = even_indices(tt.size, per)
    frames = even_indices(rows.size, max_frames)
    many = len(shown) + 1 > MAX_LEGEND_UAVS
    colours = [_css(c) for c in palette(len(shown))]
    enu = pos[rows][:, :, [1, 0, 2]]
    traces = [
        _trace(names[j], "followers" if many else names[j], colours[i], enu[:, j], 1.6)
        for i, j in enumerate(shown)
    ]
    traces.append(
        {
            **_trace(f"{names[leader]} (leader)", "leader", "#000000", enu[:, leader], 3.0),
            "leader": True,
        }
    )
    if many:
        traces[0]["label"] = f"followers ({len(shown)} drawn)"
    tubes = []
    if references is not None and funnels is not None:
        ref, zeta = _funnel_arrays(references, funnels, pos.shape)
        rings = even_indices(tt.size, max(2, min(TUBE_RINGS, RING_BUDGET // max(1, len(shown)))))
        for i, j in enumerate(shown):
            c, h = ref[rings, j][:, [1, 0, 2]], zeta[rings, j][:, [1, 0, 2]]
            ok = np.isfinite(c).all(axis=1) & np.isfinite(h).all(axis=1)
            if ok.any():
                tubes.append(
                    {
                        "group": "followers" if many else names[j],
                        "color": colours[i],
                        "c": _flat(c[ok], 2),
                        "h": _flat(h[ok], 3),
                    }
                )
    lo, hi = (
        np.nanmin(pos[:, :, [1, 0, 2]], axis=(0, 1)),
        np.nanmax(pos[:, :, [1, 0, 2]], axis=(0, 1)),
    )
    data = {
        "title": title(n_followers, len(shown)),
        "t": np.round(tt[rows], 3).tolist(),
        "frames": frames.tolist(),
        "lo": lo.tolist(),
        "hi": hi.tolist(),
        "traces": traces,
        "tubes": tubes,
        "tubes_on": not many,
    }
    text = json.dumps(data, separators=(",", ":"), allow_nan=False).replace("</", "<\\/")
    page = (
        resources.files("ppcrl")
        .joinpath("viewer.html")
        .read_text(encoding="utf-8")
        .replace("__TITLE__", html.escape(data["title"]))
        .replace("__DATA__", text)
    )
    out = Path(path)
    write_bytes(out, page.encode("utf-8"))
    return out


def _trace(name: str, group: str, colour: str, p: np.ndarray, width: float) -> dict[str, Any]:
    """One trajectory: p (R, 3) east, north, up (m), NaN where absent."""
    return {
        "name": name,
        "label": name,
        "group": group,
        "color": colour,
        "width": width,
        "p": _flat(p, 2),
    }


def _flat(a: np.ndarray, decimals: int) -> list[float | None]:
    """(R, 3) → [x0, y0, z0, x1, …] rounded, NaN as None (JSON null)."""
    flat = np.round(np.asarray(a, dtype=float), decimals).reshape(-1)
    out: list[float | None] = flat.tolist()
    if np.isnan(flat).any():
        out = [None if v != v else v for v in out]
    return out


def _funnel_arrays(
    references: npt.ArrayLike, funnels: npt.ArrayLike, shape: tuple[int, ...]
) -> tuple[np.ndarray, np.ndarray]:
    ref = np.asarray(references, dtype=float)
    zeta = np.asarray(funnels, dtype=float)
    for name, a in (("references", ref), ("funnels", zeta)):
        if a.shape != shape:
            raise ValueError(f"{name} must have the shape of positions {shape}, got {a.shape}")
        if np.isinf(a).any():
            raise ValueError(f"{name} must be finite or NaN")
    if (zeta < 0).any():
        raise ValueError("funnels must be ≥ 0 (half-widths)")
    return ref, zeta


def _css(rgba: tuple[float, float, float, float]) -> str:
    r, g, b = (round(255 * x) for x in rgba[:3])
    return f"#{r:02x}{g:02x}{b:02x}"
