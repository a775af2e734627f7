"""Slots in the leader's frame: the formation turns with the leader (docs/design.md, 15)."""

import numpy as np
import pytest

import ppcrl

TURNS = {
    "leader.segments": [
        {"start": 10.0, "speed": 20.0, "course_rate_deg_s": 9.0},  # 90° in 10 s
        {"start": 20.0, "speed": 20.0},
        {"start": 35.0, "speed": 20.0, "course_rate_deg_s": 6.0},  # a full circle in 60 s
        {"start": 95.0, "speed": 20.0},
    ],
    "sim.duration": 110.0,
    "followers.pattern.count": 7,
    "disturbance.kind": "none",
    "funnel.mu_inf": 2.0,
}


def _in_leader_frame(r: ppcrl.Result, t: float) -> np.ndarray:
    """(M, 2) forward, right of each follower from the leader at time t (m)."""
    k = round(t / r.dt)
    psi = r.leader("psi")[k]
    d = np.stack([r.series(c)[k] - r.leader(c)[k] for c in "xy"], axis=-1)
    c, s = np.cos(psi), np.sin(psi)
    return np.column_stack([d[:, 0] * c + d[:, 1] * s, -d[:, 0] * s + d[:, 1] * c])


@pytest.fixture(scope="module")
def runs() -> dict[str, ppcrl.Result]:
    return {
        f: ppcrl.simulate(ppcrl.load_scenario("vee-manoeuvre", {**TURNS, "formation.frame": f}))
        for f in ("world", "leader")
    }


def test_the_vee_stays_behind_the_leader_through_a_turn_and_a_circle(
    runs: dict[str, ppcrl.Result],
) -> None:
    r = runs["leader"]
    slots = r.resolved.offsets[:, :2]  # forward, right
    assert (slots[:, 0] < 0).all()
    for t in (30.0, 105.0):  # 10 s after the 90° turn, 10 s after the circle
        assert np.abs(_in_leader_frame(r, t) - slots).max() < 0.05
    for t in (19.9, 60.0):  # in the turns: inside the 2 m funnel
        assert np.abs(_in_leader_frame(r, t) - slots).max() < 2.0
    assert r.metrics["funnel_violations"] == 0 and r.metrics["max_funnel_ratio"] < 1


def test_world_slots_keep_pointing_north(runs: dict[str, ppcrl.Result]) -> None:
    r = runs["world"]
    after = _in_leader_frame(r, 30.0)  # leader flies east: the vee is now beside it
    assert np.abs(after[:, 0]).max() > 50 and (np.abs(after[:, 1]) > 10).all()


def test_world_frame_is_the_default_and_unchanged() -> None:
    sc = ppcrl.load_scenario("vee-manoeuvre")
    assert sc.formation.frame == "world" and not ppcrl.engine.setup.resolve(sc).frame_leader
