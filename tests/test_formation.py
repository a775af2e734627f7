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
}
#: a step in the course rate, flown in the leader frame, needs a wide funnel and no
#: disturbance (docs/design.md, 15)
STEPPED = {**TURNS, "disturbance.kind": "none", "funnel.mu_inf": 2.0}
#: with the course rate ramped the default funnel holds, disturbances and all
RAMPED = {**TURNS, "leader.course_accel_deg_s2": 2.0}


def _in_leader_frame(r: ppcrl.Result, t: float) -> np.ndarray:
    """(M, 2) forward, right of each follower from the leader at time t (m)."""
    k = round(t / r.dt)
    psi = r.leader("psi")[k]
    d = np.stack([r.series(c)[k] - r.leader(c)[k] for c in "xy"], axis=-1)
    c, s = np.cos(psi), np.sin(psi)
    return np.column_stack([d[:, 0] * c + d[:, 1] * s, -d[:, 0] * s + d[:, 1] * c])


@pytest.fixture(scope="module")
def runs() -> dict[str, ppcrl.Result]:
    cases = {
        "world": {**STEPPED, "formation.frame": "world"},
        "leader": {**STEPPED, "formation.frame": "leader"},
        "ramped": {**RAMPED, "formation.frame": "leader"},
        "stepped-default-funnel": {**TURNS, "formation.frame": "leader"},
    }
    return {k: ppcrl.simulate(ppcrl.load_scenario("vee-manoeuvre", v)) for k, v in cases.items()}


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


def test_a_ramped_course_rate_holds_the_default_funnel_in_the_leader_frame(
    runs: dict[str, ppcrl.Result],
) -> None:
    r = runs["ramped"]
    assert r.scenario.funnel.mu_inf == 0.2 and r.scenario.disturbance.kind == "random"
    assert r.metrics["funnel_violations"] == 0 and r.metrics["max_funnel_ratio"] < 1
    slots = r.resolved.offsets[:, :2]
    for t in (32.0, 107.0):  # after the 90° turn and the circle (ramps end 4.5 s later)
        assert np.abs(_in_leader_frame(r, t) - slots).max() < 0.5
    psi = np.degrees(r.leader("psi"))
    assert psi[round(30 / r.dt)] == pytest.approx(90.0, abs=1.0)
    assert psi[-1] == pytest.approx(450.0, abs=1.0)
    # the same path with steps leaves the default funnel: the ramp is what holds it
    assert runs["stepped-default-funnel"].metrics["funnel_violations"] > 0


def test_the_ramp_is_a_bounded_staircase() -> None:
    from ppcrl.engine import path

    sc = ppcrl.load_scenario("vee-manoeuvre", RAMPED)
    rows = path.segments(sc.leader, sc.sim.duration)
    rates = np.degrees([r[2] for r in rows])
    starts = np.array([r[0] for r in rows])
    assert (np.diff(starts) > 0).all() and rates.max() == pytest.approx(9.0)
    assert np.abs(np.diff(rates)).max() <= 2.0 * path.RAMP_STEP + 1e-9
    flat = ppcrl.load_scenario("vee-manoeuvre", TURNS)
    assert len(path.segments(flat.leader, 110.0)) == 5  # inf: the segments as stated


# ---- waypoint missions -----------------------------------------------------------------

WAYPOINTS = [
    {"position": p, "speed": 20.0, "turn_radius_m": 80.0}
    for p in ([400.0, 0.0], [400.0, 400.0], [0.0, 400.0], [0.0, 0.0])
]
MISSION = {
    "leader.segments": [],
    "leader.waypoints": WAYPOINTS,
    "leader.loiter": {"radius_m": 150.0},
    "sim.duration": 120.0,
}


def test_a_rectangle_then_a_loiter_flown_by_a_vee_holds_the_funnel() -> None:
    r = ppcrl.simulate(ppcrl.load_scenario("vee-manoeuvre", MISSION))
    assert r.resolved.count == 6
    assert r.metrics["funnel_violations"] == 0 and r.metrics["max_funnel_ratio"] < 1
    lead = np.column_stack([r.leader("x"), r.leader("y")])
    closest = [np.hypot(*(lead - np.array(w["position"])).T).min() for w in WAYPOINTS]
    # fly-by: a 90° turn of radius R passes R(√2 − 1) = 33.1 m inside the corner
    assert closest[:3] == pytest.approx([80 * (2**0.5 - 1)] * 3, abs=1.0)
    assert closest[3] < 0.5  # the last waypoint is flown through, then the loiter
    # the loiter: a right-hand circle of 150 m from the last waypoint (heading west)
    tail = lead[-2000:]
    assert np.hypot(tail[:, 0] - 150.0, tail[:, 1]).max() == pytest.approx(150.0, abs=1.0)


@pytest.mark.parametrize(
    ("change", "field", "rule"),
    [
        (
            {"leader.waypoints.1.turn_radius_m": 30.0},
            "leader.waypoints.1.turn_radius_m",
            "30 m is below the 58.3 m a 20 m/s turn needs at 35° bank",
        ),
        ({"leader.loiter.radius_m": 20.0}, "leader.loiter.radius_m", "20 m is below"),
        ({"leader.course_deg": 90.0}, "leader.waypoints.0", "the leader must start heading"),
        ({"leader.waypoints.2.position": [400.0, 420.0]}, "leader.waypoints.2", "its turn starts"),
    ],
)
def test_an_infeasible_mission_is_rejected_naming_the_waypoint(
    change: dict, field: str, rule: str
) -> None:
    from ppcrl.errors import ScenarioError

    with pytest.raises(ScenarioError) as info:
        ppcrl.load_scenario("vee-manoeuvre", {**MISSION, **change})
    assert info.value.field == field and rule in info.value.rule


# ---- slots that pitch with the leader (`formation.pitch`) ------------------------------

CLIMB = {
    "leader.segments": [
        {"start": 10.0, "speed": 20.0, "pitch_deg": 10.0},
        {"start": 30.0, "speed": 20.0, "course_rate_deg_s": 6.0, "pitch_deg": 10.0},
        {"start": 45.0, "speed": 20.0},
    ],
    "sim.duration": 60.0,
    "followers.pattern.count": 7,
    "formation.frame": "leader",
    "leader.course_accel_deg_s2": 2.0,
}


def _in_pitched_frame(r: ppcrl.Result, t: float) -> np.ndarray:
    """(M, 3) forward, right, up of each follower from the leader at t, in the leader's
    frame pitched by its θ (m)."""
    k = round(t / r.dt)
    psi, th = r.leader("psi")[k], r.leader("theta")[k]
    d = np.stack([r.series(c)[k] - r.leader(c)[k] for c in "xyz"], axis=-1)
    fwd = np.array([np.cos(th) * np.cos(psi), np.cos(th) * np.sin(psi), np.sin(th)])
    right = np.array([-np.sin(psi), np.cos(psi), 0.0])
    up = np.array([-np.sin(th) * np.cos(psi), -np.sin(th) * np.sin(psi), np.cos(th)])
    return d @ np.column_stack([fwd, right, up])


@pytest.fixture(scope="module")
def climbs() -> dict[str, ppcrl.Result]:
    cases = {
        "pitched": {**CLIMB, "formation.pitch": True, "leader.pitch_slew_deg_s": 2.0},
        "level": {**CLIMB, "leader.pitch_slew_deg_s": 2.0},
        "pitched-stepped": {**CLIMB, "formation.pitch": True},
    }
    return {k: ppcrl.simulate(ppcrl.load_scenario("vee-manoeuvre", v)) for k, v in cases.items()}


def test_slots_pitch_with_the_leader_through_a_climbing_turn(
    climbs: dict[str, ppcrl.Result],
) -> None:
    r = climbs["pitched"]
    assert r.metrics["funnel_violations"] == 0 and r.metrics["max_funnel_ratio"] < 1
    slots = r.resolved.offsets
    for t in (28.0, 43.0):  # a steady climb at 10°, then a climbing turn
        assert np.degrees(r.leader("theta")[round(t / r.dt)]) == pytest.approx(10.0, abs=0.01)
        assert np.abs(_in_pitched_frame(r, t) - slots).max() < 0.05
    # the last pair sits 60 m behind: 60 sin 10° = 10.4 m below the leader in the climb
    k = round(28.0 / r.dt)
    assert r.series("z")[k][-1] - r.leader("z")[k] == pytest.approx(
        -60 * np.sin(np.radians(10)), abs=0.05
    )
    assert np.abs(_in_pitched_frame(r, 58.0) - slots).max() < 0.05  # level again


def test_level_slots_stay_level_in_a_climb(climbs: dict[str, ppcrl.Result]) -> None:
    r = climbs["level"]
    k = round(28.0 / r.dt)
    assert np.abs(r.series("z")[k] - r.leader("z")[k]).max() < 0.05
    assert r.metrics["funnel_violations"] == 0


def test_a_stepped_pitch_leaves_the_funnel_the_slew_is_what_holds_it(
    climbs: dict[str, ppcrl.Result],
) -> None:
    assert climbs["pitched-stepped"].metrics["funnel_violations"] > 0


def test_pitching_slots_need_the_leader_frame() -> None:
    from ppcrl.errors import ScenarioError

    with pytest.raises(ScenarioError) as info:
        ppcrl.load_scenario("vee-manoeuvre", {"formation.pitch": True})
    assert info.value.field.startswith("formation") and "frame = 'leader'" in info.value.rule


def test_neighbours_fly_pitching_slots(climbs: dict[str, ppcrl.Result]) -> None:
    pitched = {**CLIMB, "formation.pitch": True, "leader.pitch_slew_deg_s": 2.0}
    nb = {"communication.information": "neighbours", "communication.velocity": "estimate"}
    star = ppcrl.simulate(ppcrl.load_scenario("vee-manoeuvre", {**pitched, **nb}))
    ref = climbs["pitched"]
    for a, b in zip(star.metrics["per_uav"], ref.metrics["per_uav"], strict=True):
        assert a["rmse"] == pytest.approx(b["rmse"], rel=1e-9)  # a star is leader information
    # a tree: each follower's mean slot pitches with its neighbours' mean velocity
    tree = {**pitched, **nb, "communication.graph": "tree", "followers.initial_error_fraction": 0.4}
    r = ppcrl.simulate(ppcrl.load_scenario("vee-manoeuvre", tree))
    assert r.metrics["funnel_violations"] == 0 and r.metrics["max_funnel_ratio"] < 1
    assert np.abs(_in_pitched_frame(r, 28.0) - r.resolved.offsets).max() < 0.1


def test_own_velocities_in_the_leader_frame_are_refused() -> None:
    from ppcrl.errors import ScenarioError

    over = {"formation.frame": "leader", "communication.information": "neighbours"}
    with pytest.raises(ScenarioError, match="use 'estimate' in the leader frame") as info:
        ppcrl.load_scenario("vee-manoeuvre", over)
    assert info.value.field == "communication.velocity"
    ppcrl.load_scenario("vee-manoeuvre", {**over, "communication.velocity": "estimate"})
