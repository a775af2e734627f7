"""3-D trajectory views: PNG and self-contained HTML, including thinning of large swarms."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from ppcrl.viewer import POINT_BUDGET, RING_BUDGET, write_trajectories_html
from ppcrl.views3d import plot_trajectories_png


def _swarm(m: int, steps: int = 301, seed: int = 0):
    """Leader (index 0) in a climbing right turn; m - 1 followers at fixed random offsets."""
    t = np.linspace(0.0, 30.0, steps)
    psi = 0.1 * t
    lead = np.stack([200 * np.sin(psi), 200 * (1 - np.cos(psi)), 50 + 2 * t], axis=-1)
    off = np.random.default_rng(seed).normal(size=(m, 3)) * [40.0, 40.0, 5.0]
    off[0] = 0.0
    return t, lead[:, None, :] + off[None], [f"UAV{k}" for k in range(m)]


def _data(html: str) -> dict:
    """The view's data: the JSON inside its <script id="data">."""
    m = re.search(r'<script id="data" type="application/json">(.*?)</script>', html, re.S)
    assert m is not None
    return json.loads(m.group(1))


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
    assert not re.search(r"<(script|link|img)[^>]*(src|href)=", html)  # nothing fetched
    data = _data(html)
    assert len(data["frames"]) == 50 and data["frames"][0] == 0
    assert data["frames"][-1] == len(data["t"]) - 1 and data["t"][-1] == 30.0
    assert [tr["name"] for tr in data["traces"]] == [*names[1:], "UAV0 (leader)"]
    assert 'id="slider"' in html and 'id="play"' in html
    assert '"East", "North", "Up"' in html
    assert "evenly thinned" not in data["title"]


def test_html_positions_are_the_logged_ones_east_north_up(tmp_path):
    t, pos, names = _swarm(3, steps=101)
    data = _data(
        write_trajectories_html(tmp_path / "v.html", t=t, positions=pos, names=names).read_text()
    )
    assert data["t"] == list(np.round(t, 3))  # 101 samples: none thinned
    p = np.array(data["traces"][0]["p"]).reshape(-1, 3)  # UAV1, east/north/up
    np.testing.assert_allclose(p, pos[:, 1][:, [1, 0, 2]], atol=0.005)
    lead = np.array(data["traces"][-1]["p"]).reshape(-1, 3)
    np.testing.assert_allclose(lead, pos[:, 0][:, [1, 0, 2]], atol=0.005)
    lo = np.array(data["lo"])
    np.testing.assert_allclose(lo, np.nanmin(pos[:, :, [1, 0, 2]], axis=(0, 1)))


def test_html_thins_1000_uavs_within_its_budget(tmp_path):
    t, pos, names = _swarm(1001, steps=600)
    ref, zeta = pos + 0.5, np.full_like(pos, 2.0)
    ref[:, 0], zeta[:, 0] = np.nan, np.nan
    out = write_trajectories_html(
        tmp_path / "big.html",
        t=t,
        positions=pos,
        names=names,
        max_uavs=300,
        max_frames=200,
        references=ref,
        funnels=zeta,
    )
    html = out.read_text(encoding="utf-8")
    data = _data(html)
    assert "showing 300 of 1000, evenly thinned" in data["title"]
    assert len(data["traces"]) == 301
    rows = len(data["t"])  # 301 traces share the budget: fewer samples, every one a frame
    assert rows == POINT_BUDGET // 301 and data["frames"] == list(range(rows))
    assert sum(len(tr["p"]) // 3 for tr in data["traces"]) <= POINT_BUDGET
    assert {tr["group"] for tr in data["traces"][:-1]} == {"followers"}  # one legend entry
    assert len(data["tubes"]) == 300 and not data["tubes_on"]  # there, hidden at first
    assert sum(len(tb["c"]) // 3 for tb in data["tubes"]) <= RING_BUDGET
    assert out.stat().st_size < 1_000_000
    assert [p.name for p in tmp_path.iterdir()] == ["big.html"]


def test_html_funnel_tubes_are_the_slot_and_its_half_widths(tmp_path):
    t, pos, names = _swarm(3, steps=101)
    ref = pos + 0.5  # slots half a metre off
    zeta = np.broadcast_to(np.array([1.0, 2.0, 3.0]) * (1 + t)[:, None, None], pos.shape).copy()
    ref[:, 0], zeta[:, 0] = np.nan, np.nan  # the leader has none
    data = _data(
        write_trajectories_html(
            tmp_path / "v.html", t=t, positions=pos, names=names, references=ref, funnels=zeta
        ).read_text()
    )
    assert [tb["group"] for tb in data["tubes"]] == names[1:] and data["tubes_on"]
    c = np.array(data["tubes"][1]["c"]).reshape(-1, 3)
    h = np.array(data["tubes"][1]["h"]).reshape(-1, 3)
    np.testing.assert_allclose(c, ref[:, 2][:, [1, 0, 2]], atol=0.005)  # 101 ≤ rings: all
    np.testing.assert_allclose(h, zeta[:, 2][:, [1, 0, 2]], atol=0.0005)
    with pytest.raises(ValueError, match="give both or neither"):
        write_trajectories_html(tmp_path / "x.html", t=t, positions=pos, names=names, funnels=zeta)
    with pytest.raises(ValueError, match="funnels must be ≥ 0"):
        write_trajectories_html(
            tmp_path / "x.html", t=t, positions=pos, names=names, references=ref, funnels=-zeta
        )
    assert not (tmp_path / "x.html").exists()


def test_html_cannot_be_closed_early_by_a_name(tmp_path):
    t, pos, names = _swarm(2)
    names = ["</script><b>lead", "UAV & 1"]
    html = write_trajectories_html(tmp_path / "v.html", t=t, positions=pos, names=names)
    text = html.read_text()
    assert _data(text)["traces"][-1]["name"] == "</script><b>lead (leader)"
    assert text.count("</script>") == 2  # the data's and the code's


def test_thinning_is_even_and_keeps_the_ends():
    from ppcrl.trajectories import prepare

    t, pos, names = _swarm(1001, steps=3)
    _, _, leader, shown, n_followers = prepare(t, pos, names, 0, 300)
    assert (leader, n_followers, len(shown), len(set(shown))) == (0, 1000, 300, 300)
    assert shown[0] == 1 and shown[-1] == 1000 and 0 not in shown
    gaps = np.diff(shown)
    assert gaps.min() >= 3 and gaps.max() <= 4
    _, _, _, shown, _ = prepare(t, pos[:, :20], names[:20], 7, 300)
    assert shown == [j for j in range(20) if j != 7]


def test_an_absent_uav_is_a_gap_not_an_error(tmp_path):
    t, pos, names = _swarm(4)
    pos[40:, 2, :] = np.nan  # follower 2 lost at sample 40
    png = plot_trajectories_png(tmp_path / "lost.png", t=t, positions=pos, names=names)
    html = write_trajectories_html(tmp_path / "lost.html", t=t, positions=pos, names=names)
    assert png.stat().st_size > 10_000
    p = _data(html.read_text())["traces"][1]["p"]
    assert None not in p[: 40 * 3] and set(p[40 * 3 :]) == {None}
    pos[10, 0, :] = np.nan  # the leader must be there throughout
    with pytest.raises(ValueError, match="leader must be present"):
        plot_trajectories_png(tmp_path / "x.png", t=t, positions=pos, names=names)


def test_html_names_each_follower_and_fills_the_page(tmp_path):
    t, pos, names = _swarm(5)
    html = write_trajectories_html(tmp_path / "v.html", t=t, positions=pos, names=names)
    data = _data(html.read_text())
    assert {tr["group"] for tr in data["traces"]} == {*names[1:], "leader"}
    text = html.read_text()
    assert "100vh" in text and "function hover(" in text
    # one scale on all three axes: each coordinate divided by the same half-extent
    assert all(f"({c} - mid[{k}]) / half" in text for k, c in enumerate("enu"))


def test_html_of_a_leader_alone(tmp_path):
    t, pos, names = _swarm(1)
    none = np.full_like(pos, np.nan)
    html = write_trajectories_html(
        tmp_path / "v.html", t=t, positions=pos, names=names, references=none, funnels=none
    )
    data = _data(html.read_text())
    assert [tr["name"] for tr in data["traces"]] == ["UAV0 (leader)"] and data["tubes"] == []
