"""3-D trajectory views: PNG and self-contained HTML, including thinning of large swarms."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from ppcrl.views3d import plot_trajectories_png, write_trajectories_html


def _swarm(m: int, steps: int = 301, seed: int = 0):
    """Leader (index 0) in a climbing right turn; m - 1 followers at fixed random offsets."""
    t = np.linspace(0.0, 30.0, steps)
    psi = 0.1 * t
    lead = np.stack([200 * np.sin(psi), 200 * (1 - np.cos(psi)), 50 + 2 * t], axis=-1)
    off = np.random.default_rng(seed).normal(size=(m, 3)) * [40.0, 40.0, 5.0]
    off[0] = 0.0
    return t, lead[:, None, :] + off[None], [f"UAV{k}" for k in range(m)]


def _plotly_json_calls(html: str) -> str:
    return html[html.index("Plotly.newPlot(") :]


def test_png_written_and_non_trivial(tmp_path):
    t, pos, names = _swarm(5)
    out = plot_trajectories_png(tmp_path / "traj.png", t=t, positions=pos, names=names)
    data = out.read_bytes()
    assert data.startswith(b"\x89PNG\r\n\x1a\n")
    assert len(data) > 10_000
    assert [p.name for p in tmp_path.iterdir()] == ["traj.png"]  # atomic: no temp left


def test_png_thins_1000_uavs(tmp_path):
    t, pos, names = _swarm(1001)
    out = plot_trajectories_png(tmp_path / "big.png", t=t, positions=pos, names=names)
    assert out.stat().st_size > 10_000


def test_png_rejects_bad_input(tmp_path):
    t, pos, names = _swarm(3)
    with pytest.raises(ValueError, match="names must hold M=3"):
        plot_trajectories_png(tmp_path / "x.png", t=t, positions=pos, names=names[:2])
    with pytest.raises(ValueError, match="positions must have shape"):
        plot_trajectories_png(tmp_path / "x.png", t=t, positions=pos[:, :, :2], names=names)
    pos[5, 1, 0] = np.nan  # one axis only: not an absent UAV
    with pytest.raises(ValueError, match="finite"):
        plot_trajectories_png(tmp_path / "x.png", t=t, positions=pos, names=names)
    assert not list(tmp_path.iterdir())


def test_html_self_contained_with_slider_and_frames(tmp_path):
    t, pos, names = _swarm(5)
    out = write_trajectories_html(
        tmp_path / "traj.html", t=t, positions=pos, names=names, max_frames=50
    )
    html = out.read_text(encoding="utf-8")
    assert "Plotly" in html and "Plotly.addFrames" in html
    assert not re.search(r"<script[^>]*src=[\"']?https?:", html)
    assert '"sliders"' in html
    frames = re.findall(r'"name":"f\d+"', html)
    assert len(set(frames)) == 50
    assert "UAV3" in html and "UAV0 (leader)" in html
    assert "East (m)" in html and "North (m)" in html and "Up (m)" in html
    assert "evenly thinned" not in html


def test_html_thins_1000_uavs_and_frames(tmp_path):
    t, pos, names = _swarm(1001, steps=600)
    out = write_trajectories_html(
        tmp_path / "big.html", t=t, positions=pos, names=names, max_uavs=300, max_frames=200
    )
    html = out.read_text(encoding="utf-8")
    assert not re.search(r"<script[^>]*src=[\"']?https?:", html)
    assert "showing 300 of 1000, evenly thinned" in html
    assert len(set(re.findall(r'"name":"f\d+"', html))) == 200
    text = re.search(r'"name":"followers now","text":(\[[^\]]*\])', _plotly_json_calls(html))
    assert text is not None and len(json.loads(text.group(1))) == 300
    assert [p.name for p in tmp_path.iterdir()] == ["big.html"]


def test_thinning_is_even_and_keeps_the_ends():
    from ppcrl.views3d import _prepare

    t, pos, names = _swarm(1001, steps=3)
    _, _, leader, shown, n_followers = _prepare(t, pos, names, 0, 300)
    assert (leader, n_followers, len(shown), len(set(shown))) == (0, 1000, 300, 300)
    assert shown[0] == 1 and shown[-1] == 1000 and 0 not in shown
    gaps = np.diff(shown)
    assert gaps.min() >= 3 and gaps.max() <= 4
    _, _, _, shown, _ = _prepare(t, pos[:, :20], names[:20], 7, 300)
    assert shown == [j for j in range(20) if j != 7]


def test_an_absent_uav_is_a_gap_not_an_error(tmp_path):
    t, pos, names = _swarm(4)
    pos[40:, 2, :] = np.nan  # follower 2 lost at sample 40
    png = plot_trajectories_png(tmp_path / "lost.png", t=t, positions=pos, names=names)
    html = write_trajectories_html(tmp_path / "lost.html", t=t, positions=pos, names=names)
    assert png.stat().st_size > 10_000
    assert "NaN" not in _plotly_json_calls(html.read_text()) and "null" in html.read_text()
    pos[10, 0, :] = np.nan  # the leader must be there throughout
    with pytest.raises(ValueError, match="leader must be present"):
        plot_trajectories_png(tmp_path / "x.png", t=t, positions=pos, names=names)


def test_html_names_each_follower_with_hover_and_fills_the_page(tmp_path):
    t, pos, names = _swarm(5)
    html = write_trajectories_html(tmp_path / "v.html", t=t, positions=pos, names=names)
    calls = _plotly_json_calls(html.read_text())
    for name in names[1:]:
        assert f'"name":"{name}"' in calls
    assert calls.count("north %{y} m") == 4  # hover on every follower's trace
    assert '"aspectmode":"data"' in calls and "100vh" in html.read_text()
