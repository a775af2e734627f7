"""The JSBSim plant: trim, the autopilot's step responses, failure detection, outputs."""

import math
from pathlib import Path

import numpy as np
import pytest

import ppcrl
import ppcrl.plants.jsbsim_plant
from ppcrl.acmi import read_acmi
from ppcrl.plants import steps
from ppcrl.plants.jsbsim_plant import JSBSimPlant, trim
from ppcrl.writers import write_acmi_file


def test_the_aerosonde_trims_at_cruise_and_refuses_a_speed_it_cannot_hold() -> None:
    tr = trim("aerosonde", None, 25.0, 0.0, 500)
    # Beard & McLain's Aerosonde at 25 m/s: α ≈ 5.5°, δe ≈ −6.8°, δt ≈ 0.33 (by hand
    # from its tables: C_L = W/(qS) = 0.61 with C_m = 0)
    assert math.degrees(tr["alpha"]) == pytest.approx(5.5, abs=0.3)
    assert math.degrees(tr["elevator"]) == pytest.approx(-6.8, abs=0.5)
    assert tr["throttle"] == pytest.approx(0.334, abs=0.01)
    with pytest.raises(ppcrl.ScenarioError, match="cannot be trimmed at 8 m/s"):
        trim("aerosonde", None, 8.0, 0.0, 500)  # below its stall speed


@pytest.mark.parametrize("aircraft", ["aerosonde", "J3Cub"])
@pytest.mark.parametrize(
    ("channel", "size"),
    [
        ("speed", 2.0),
        ("speed", -2.0),
        ("course", math.radians(30.0)),
        ("course", -math.radians(30.0)),
        ("pitch", math.radians(5.0)),
        ("pitch", -math.radians(5.0)),
    ],
)
def test_the_autopilot_steps_settle_without_overshoot_above_ten_percent(
    aircraft: str, channel: str, size: float
) -> None:
    t, x, x0 = steps.response(channel, size, aircraft=aircraft)
    assert steps.overshoot(x, x0, size) <= 0.10
    late = t >= t[-1] - 2.0
    assert np.abs(x[late] - (x0 + size)).max() <= 0.05 * abs(size)  # settled
    assert 0.3 < steps.first_order(t, x, x0, size) < 5.0


def test_a_non_finite_state_is_caught_in_the_step_it_appears() -> None:
    plant = JSBSimPlant()
    state = np.array([[0.0], [0.0], [500.0], [25.0], [0.0], [0.0]])
    agents = np.zeros(1, dtype=np.int64)
    cmd = state[3:6].copy()
    for _ in range(3):
        state = plant.step(state, cmd, np.ones((3, 1)), np.zeros((3, 1)), 0.01, agents)
    assert np.isfinite(state).all() and plant.events.items == []
    # poison the aircraft's air: every force turns NaN in JSBSim's next step
    plant.fdms[0]["atmosphere/wind-north-fps"] = math.nan
    state = plant.step(state, cmd, np.ones((3, 1)), np.zeros((3, 1)), 0.01, agents)
    assert not np.isfinite(state).any()
    assert plant.events.items == [(0, pytest.approx(0.04), "non-finite state")]


def test_a_six_dof_run_holds_its_funnel_and_logs_the_aircraft() -> None:
    res = ppcrl.simulate(ppcrl.load_scenario("paper-6dof", {"sim.duration": 15.0}), log_every=10)
    m = res.metrics
    assert m["funnel_violations"] == 0 and not m["diverged"] and m["max_funnel_ratio"] < 1.0
    assert m["plant_events"] == []
    df = res.to_pandas()
    for col in ("roll", "pitch", "heading", "alpha", "beta", "throttle", "elevator"):
        assert df[col].notna().all(), col
    # trimmed at the start: α ≈ 5.5°, and the throttle moves as the controller asks
    first = df[df.t == 0.0]
    assert np.allclose(np.degrees(first.alpha), 5.5, atol=0.5)
    assert df.throttle.std() > 0.01


def test_the_acmi_of_a_turn_carries_the_aircraft_s_bank(tmp_path: Path) -> None:
    res = ppcrl.simulate(ppcrl.load_scenario("vee-6dof", {"sim.duration": 20.0}), log_every=10)
    path = write_acmi_file(res, tmp_path / "flight.acmi", rate_hz=10.0, compress=False)
    acmi = read_acmi(path)  # the strict reader
    uavs = [tr for tr in acmi.objects.values() if tr.properties.get("Name", "").startswith("UAV")]
    assert len(uavs) == 6
    for tr in uavs:
        a = tr.array()
        turning = a[a[:, 0] >= 14.0]  # the leader turns from 10 s (2°/s after a ramp)
        assert np.abs(turning[:, 4]).max() > 2.0  # degrees of roll, from JSBSim's attitude


def test_an_unknown_aircraft_is_one_line_naming_the_field() -> None:
    sc = ppcrl.load_scenario("paper-6dof", {"plant.aircraft": "no-such-plane", "sim.duration": 1.0})
    with pytest.raises(ppcrl.ScenarioError, match=r"^plant\.aircraft: no aircraft 'no-such-plane'"):
        ppcrl.simulate(sc, log_every=0)


SPEC = """
name = "six-dof-tiny"
scenario = "paper-6dof"
controllers = ["ppc-rl", "no-ppc"]
runs = 4
seed = 3
chunk_size = 2
unset = ["followers.uavs.*.initial_error"]

[set]
"sim.duration" = 3.0
"followers.initial_error_fraction" = 0.75
"""


def test_a_six_dof_campaign_runs_on_workers_and_does_not_depend_on_them(tmp_path: Path) -> None:
    import pyarrow.parquet as pq

    from ppcrl.campaign import run_campaign

    spec = tmp_path / "six.toml"
    spec.write_text(SPEC)
    one = run_campaign(str(spec), tmp_path / "one", workers=1)
    run_campaign(str(spec), tmp_path / "two", workers=2)
    a = pq.read_table(tmp_path / "one" / "results.parquet")
    b = pq.read_table(tmp_path / "two" / "results.parquet")
    assert a.equals(b)
    df = a.to_pandas()
    assert len(df) == 8 and (df.status == "ok").all()
    assert one["failed_total"] == 0


def test_a_wheel_aircraft_flies_the_formation_by_name() -> None:
    # J3Cub (439 kg, 10.7 m span) through the wheel's interface: JSBSim's own trim, its
    # engine, normalized commands; its slow speed authority given to the law
    sets = {
        "plant.aircraft": "J3Cub",
        "plant.accel_max": 0.5,
        "autopilot.eta": [0.4, 0.6, 1.46],
        "sim.duration": 30.0,
        "followers.pattern": {"kind": "vee", "count": 4, "spacing": 40.0},
        "followers.initial_error_fraction": 0.5,
        "funnel.mu_inf": 2.0,
        "funnel.rho": "auto",
    }
    sc = ppcrl.load_scenario("paper-6dof", sets, unset=["followers.uavs"])
    res = ppcrl.simulate(sc, log_every=10)
    m = res.metrics
    assert m["funnel_violations"] == 0 and not m["diverged"] and m["plant_events"] == []
    df = res.to_pandas()
    assert df.throttle.between(0.0, 1.0).all() and df.throttle.std() > 0.01


def test_an_aircraft_without_either_interface_is_refused_in_one_line(tmp_path: Path) -> None:
    folder = tmp_path / "aircraft" / "glider"
    folder.mkdir(parents=True)
    src = Path(ppcrl.plants.jsbsim_plant.AIRCRAFT_ROOT) / "aircraft" / "aerosonde"
    text = (src / "aerosonde.xml").read_text().replace("fcs/rudder-cmd-rad", "fcs/yaw-cmd-rad")
    (folder / "glider.xml").write_text(text)
    sets = {"plant.aircraft": "glider", "plant.aircraft_root": str(tmp_path), "sim.duration": 1.0}
    sc = ppcrl.load_scenario("paper-6dof", sets)
    with pytest.raises(ppcrl.ScenarioError, match=r"^plant\.aircraft: 'glider' has no fcs/rudder"):
        ppcrl.simulate(sc, log_every=0)


def test_runs_of_different_aircraft_fly_in_one_call_and_report_events_unlogged() -> None:
    short = {"sim.duration": 0.5}
    aero = ppcrl.load_scenario("paper-6dof", short)
    cub = ppcrl.load_scenario("paper-6dof", {**short, "plant.aircraft": "J3Cub"})
    a, c = ppcrl.simulate_runs([aero, cub])  # batched apart: one aircraft per batch
    for res in (a, c):
        assert res.metrics["plant_events"] == [] and not res.metrics["diverged"]
