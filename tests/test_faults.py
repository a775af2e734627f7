"""Faults and disturbances: each one changes the metrics the way its physics says it must.

Every comparison is against the clean `paper` run over the same (short) horizon; the
metrics are on the *true* errors, `max_funnel_ratio_measured` on what the controller saw.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

import ppcrl
from ppcrl.engine.setup import resolve

SHORT = 15.0


def _run(
    overrides: dict[str, Any] | None = None,
    kind: str | None = None,
    duration: float = SHORT,
    log_every: int = 0,
) -> ppcrl.Result:
    # the fault models themselves: the funnel check against navigation (tests/
    # test_navigation.py) would refuse most of these settings
    over = {"sim.duration": duration, "navigation.check": False, **(overrides or {})}
    sc = ppcrl.load_scenario("paper", over)
    return ppcrl.simulate_runs([resolve(sc, kind)], log_every=log_every)[0]


def _m(
    overrides: dict[str, Any] | None = None, kind: str | None = None, duration: float = SHORT
) -> dict[str, Any]:
    return _run(overrides, kind, duration).metrics


@pytest.fixture(scope="module")
def clean() -> dict[str, Any]:
    return _m()


def _same(a: dict[str, Any], b: dict[str, Any]) -> None:
    for key in ("rmse", "steady_rmse", "max_funnel_ratio", "funnel_violations"):
        assert a[key] == b[key], key


# ---- wind ---------------------------------------------------------------------------------


def test_constant_wind_breaks_no_ppc_but_ppc_rl_holds_its_funnel() -> None:
    wind = {"wind.constant": [0.0, 2.0, 0.5]}
    ppc, no_ppc = _m(wind, "ppc-rl"), _m(wind, "no-ppc")
    clean_no_ppc = _m({}, "no-ppc")
    assert no_ppc["steady_rmse"] > 20 * ppc["steady_rmse"]
    assert no_ppc["steady_rmse"] > 10 * clean_no_ppc["steady_rmse"]
    assert ppc["max_funnel_ratio"] < 1.0 and ppc["funnel_violations"] == 0
    assert ppc["steady_rmse"] > 1e-3  # the wind is felt, just bounded


def test_gusts_and_turbulence_disturb_and_are_seeded(clean: dict[str, Any]) -> None:
    gust = _m({"wind.gust_amplitude": [1.0, 1.0, 0.5]})
    assert gust["steady_rmse"] > 1e-3 > clean["steady_rmse"]
    turb = {"wind.turbulence_sigma": [1.0, 1.0, 0.5]}
    a, b, c = _m(turb), _m(turb), _m({**turb, "sim.seed": 7})
    assert a["steady_rmse"] > 1e-3 > clean["steady_rmse"]
    _same(a, b)
    assert a["rmse"] != c["rmse"]


# ---- autopilot uncertainty ------------------------------------------------------------------


def test_delta_eta_drawn_per_uav_within_range_and_felt(clean: dict[str, Any]) -> None:
    rng = [0.5, 5.0, 5.0]
    sc = ppcrl.load_scenario("paper", {"sim.duration": SHORT, "autopilot.delta_eta_range": rng})
    d = resolve(sc).delta_eta
    assert d.shape == (4, 3)
    assert np.all(np.abs(d) <= np.array(rng))
    assert len({tuple(row) for row in d}) == 4  # every UAV its own draw
    assert np.all(np.abs(d).max(axis=0) > 0.2 * np.array(rng))
    other = resolve(
        ppcrl.load_scenario("paper", {"autopilot.delta_eta_range": rng, "sim.seed": 3})
    ).delta_eta
    assert not np.array_equal(d, other)
    assert np.array_equal(resolve(ppcrl.load_scenario("paper")).delta_eta, np.zeros((4, 3)))
    m = ppcrl.simulate_runs([resolve(sc)])[0].metrics
    assert m["rmse"] != clean["rmse"]
    per = [u["rmse"] for u in m["per_uav"]]
    base = [u["rmse"] for u in clean["per_uav"]]
    assert all(a != b for a, b in zip(per, base, strict=True))


# ---- position measurement -------------------------------------------------------------------


def test_noise_sigma_01_makes_true_violations_appear() -> None:
    clean60 = _m(duration=60.0)
    noisy = _m({"sensors.noise_sigma_m": 0.1}, duration=60.0)
    assert clean60["funnel_violations"] == 0
    assert noisy["max_funnel_ratio"] > 1.0 > clean60["max_funnel_ratio"]
    assert noisy["funnel_violations"] > 0
    assert noisy["max_funnel_ratio_measured"] > 2.0  # the controller saw far worse
    assert noisy["steady_rmse"] > 100 * clean60["steady_rmse"]
    small = _m({"sensors.noise_sigma_m": 0.03}, duration=60.0)
    assert small["funnel_violations"] == 0  # notes §4: σ = 0.03 m holds
    # and the check refuses σ = 0.1 m against μ∞ = 0.2 m, accepts 0.02 m (8 σ = 0.16 m)
    with pytest.raises(ppcrl.ScenarioError, match=r"widen it to μ∞ ≥ 0\.8 m"):
        ppcrl.load_scenario("paper", {"sensors.noise_sigma_m": 0.1})
    ppcrl.load_scenario("paper", {"sensors.noise_sigma_m": 0.02})


def test_bias_shows_as_measured_versus_true(clean: dict[str, Any]) -> None:
    m = _m({"sensors.bias_m": [0.5, 0.0, 0.0]})
    # the controller nulls the *measured* error, so the true one settles at −bias on x
    assert m["max_funnel_ratio_measured"] == pytest.approx(clean["max_funnel_ratio"], rel=0.05)
    assert m["max_funnel_ratio_measured"] < 1.0 < m["max_funnel_ratio"]
    assert m["steady_rmse"] == pytest.approx(0.5 / math.sqrt(3.0), rel=0.02)


def test_drift_shows_as_measured_versus_true(clean: dict[str, Any]) -> None:
    m = _m({"sensors.drift_sigma_m": 0.5, "sensors.drift_tau_s": 20.0})
    assert m["max_funnel_ratio"] > 2.0 * m["max_funnel_ratio_measured"]
    assert m["steady_rmse"] > 0.1 > clean["steady_rmse"]
    other = _m({"sensors.drift_sigma_m": 0.5, "sensors.drift_tau_s": 20.0, "sim.seed": 9})
    assert other["steady_rmse"] != m["steady_rmse"]  # a seeded random walk


def test_measurement_delay_increases_steady_rmse(clean: dict[str, Any]) -> None:
    d1 = _m({"sensors.delay_s": 0.02})
    d2 = _m({"sensors.delay_s": 0.05})
    # a stale own position lags by v·delay along track: 8 m/s · 0.02 s = 0.16 m
    assert clean["steady_rmse"] < 1e-4
    assert d1["steady_rmse"] == pytest.approx(0.16 / math.sqrt(3.0), rel=0.02)
    # a longer delay adds more lag and (with c = 0.4) a limit cycle on top of it
    assert d2["steady_rmse"] > 0.4 / math.sqrt(3.0) > 2 * d1["steady_rmse"]
    assert d2["max_funnel_ratio"] > 1.0 > d1["max_funnel_ratio"]


# ---- leader link ----------------------------------------------------------------------------


def test_link_delay_increases_steady_rmse_unseen_by_the_controller(clean: dict[str, Any]) -> None:
    d = _m({"link.delay_s": 0.05})
    # the follower tracks where the leader was: 8 m/s · 0.05 s = 0.4 m behind
    assert d["steady_rmse"] == pytest.approx(0.4 / math.sqrt(3.0), rel=0.02)
    assert d["steady_rmse"] > 1000 * clean["steady_rmse"]
    assert d["max_funnel_ratio"] > 1.0 > d["max_funnel_ratio_measured"]
    # dead reckoning the (delayed) packet compensates a straight, steady leader
    ext = _m({"link.delay_s": 0.05, "link.extrapolate": True})
    assert ext["steady_rmse"] < 1e-3


def test_packet_loss_with_hold_is_worse_than_extrapolate(clean: dict[str, Any]) -> None:
    hold = _m({"link.loss_probability": 0.9})
    extra = _m({"link.loss_probability": 0.9, "link.extrapolate": True})
    assert hold["steady_rmse"] > 100 * max(extra["steady_rmse"], 1e-6)
    assert hold["rmse"] > extra["rmse"]
    assert hold["funnel_violations"] > 0 == extra["funnel_violations"]
    assert hold["max_funnel_ratio_measured"] > hold["max_funnel_ratio"]
    mild = _m({"link.loss_probability": 0.5})
    assert clean["steady_rmse"] < mild["steady_rmse"] < hold["steady_rmse"]


# ---- actuators ------------------------------------------------------------------------------


def test_saturation_slows_convergence(clean: dict[str, Any]) -> None:
    speed = _m({"actuators.speed_max": 8.5})
    pitch = _m({"actuators.pitch_max_deg": 5.0})
    for m in (speed, pitch):
        assert m["convergence_time_s"] is not None
        assert m["convergence_time_s"] > 1.5 * clean["convergence_time_s"]
        assert m["max_funnel_ratio"] > clean["max_funnel_ratio"]


def test_rate_limits_slow_convergence_and_bind_the_commands(clean: dict[str, Any]) -> None:
    course = _m({"actuators.course_rate_deg_s": 2.0})
    assert course["convergence_time_s"] > clean["convergence_time_s"]
    assert course["rmse"] > clean["rmse"]
    # 0.5°/s: the law that ignores the limit never converges in the horizon and leaves the
    # funnel; the limits-aware one (the default) holds it and converges
    hard = _m({"actuators.course_rate_deg_s": 0.5, "controller.limits": "ignore"})
    assert hard["convergence_time_s"] is None and hard["funnel_violations"] > 0
    assert hard["steady_rmse"] > 0.1
    aware = _m({"actuators.course_rate_deg_s": 0.5})
    assert aware["convergence_time_s"] is not None and aware["funnel_violations"] == 0
    assert aware["steady_rmse"] < 1e-3
    # pitch and speed: the commands themselves respect the limits in the time series
    lim = {
        "actuators.pitch_rate_deg_s": 8.0,
        "actuators.speed_rate": 5.0,
        "actuators.course_rate_deg_s": 2.0,
        # 8°/s of pitch cannot meet the paper's funnel from its start (the check says
        # ρ ≤ 0.197): run it anyway, the commands' rates are the point here
        "funnel.check_feasibility": False,
    }
    res = _run(lim, log_every=1)
    dt = res.dt
    dv = np.abs(np.diff(res.series("v_cmd"), axis=0))
    dpsi = np.abs(np.diff(res.series("psi_cmd"), axis=0))
    dth = np.abs(np.diff(res.series("theta_cmd"), axis=0))
    assert dv.max() <= 5.0 * dt * (1 + 1e-9)
    assert dpsi.max() <= math.radians(2.0) * dt * (1 + 1e-9)
    assert dth.max() <= math.radians(8.0) * dt * (1 + 1e-9)
    assert res.metrics["steady_rmse"] > clean["steady_rmse"]
    free = _run(log_every=1)
    assert np.abs(np.diff(free.series("v_cmd"), axis=0)).max() > 5.0 * dt


# ---- loss of a follower ---------------------------------------------------------------------


def test_lost_follower_stops_being_counted_and_others_fly_on(clean: dict[str, Any]) -> None:
    lost = {"faults.loss": [{"uav": 2, "time_s": 5.0}]}  # UAV 2: per_uav[1]
    m = _m(lost)
    assert m["lost_uavs"] == [2]
    assert m["per_uav"][1]["lost_time_s"] == 5.0
    assert all(m["per_uav"][i]["lost_time_s"] is None for i in (0, 2, 3))
    # the others are exactly the clean run (no coupling between followers)
    for i in (0, 2, 3):
        assert m["per_uav"][i] == {**clean["per_uav"][i]}
    # its metrics stop at 5 s: what happens later (a leader turn at 8 s) leaves them alone
    turn = {**lost, "leader.segments": [{"start": 8.0, "speed": 8.0, "course_rate_deg_s": 5.0}]}
    m2 = _m(turn)
    assert m2["per_uav"][1] == m["per_uav"][1]
    assert m2["per_uav"][0]["rmse"] != m["per_uav"][0]["rmse"]
    # and it no longer enters the separation: UAVs 2 and 3 (indices 1, 2) start 11 m apart
    # and close to 4.5 m within seconds; lose one at 0.5 s (8.7 m apart by then): no closer
    apart = {
        "followers.uavs.1.initial_error": [0.0, -3.5, 0.0],
        "followers.uavs.2.initial_error": [0.0, 3.5, 0.0],
    }
    both = _m(apart)
    one = _m({**apart, "faults.loss": [{"uav": 3, "time_s": 0.5}]})
    assert one["lost_uavs"] == [3]
    assert both["min_separation_m"] < 4.6
    assert one["min_separation_m"] > 8.0
