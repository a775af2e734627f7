"""What a real aircraft allows: plant limits, the limits-aware law, the funnel check
(docs/limits.md)."""

import math

import numpy as np
import pytest
from typer.testing import CliRunner

import ppcrl
from ppcrl.cli import app
from ppcrl.errors import InfeasibleFunnel, ScenarioError

#: the paper's four followers with errors drawn inside 99% of ζ(0)
START99 = {"followers.initial_error_fraction": 0.99, "sim.seed": 3}
UNSET = ("followers.uavs.*.initial_error",)
LIMITS = {"plant.accel_max": 2.0, "actuators.speed_rate": 2.0, "plant.bank_max_deg": 35.0}


def _paper(over: dict, unset: tuple = ()) -> ppcrl.Result:
    return ppcrl.simulate(ppcrl.load_scenario("paper", over, unset=unset), log_every=0)


def test_a_rate_limited_speed_command_holds_the_funnel_only_with_the_aware_law() -> None:
    aware = _paper({"actuators.speed_rate": 2.0}).metrics
    ignore = _paper({"actuators.speed_rate": 2.0, "controller.limits": "ignore"}).metrics
    assert aware["funnel_violations"] == 0 and aware["max_funnel_ratio"] < 1
    assert aware["steady_rmse"] < 1e-3
    # without it the loop falls into a limit cycle: metres of error, most samples outside
    assert ignore["funnel_violations"] > 10_000 and ignore["steady_rmse"] > 1.0


def test_without_limits_the_aware_law_is_the_plain_one_bit_for_bit() -> None:
    a = ppcrl.simulate(ppcrl.load_scenario("paper", {"sim.duration": 10.0}))
    b = ppcrl.simulate(
        ppcrl.load_scenario("paper", {"sim.duration": 10.0, "controller.limits": "ignore"})
    )
    for name in ("x", "y", "z", "v_cmd", "psi_cmd", "theta_cmd"):
        assert np.array_equal(a.series(name), b.series(name))


def test_the_plant_limits_bound_acceleration_and_turn_rate() -> None:
    over = {"plant.accel_max": 1.0, "plant.bank_max_deg": 20.0, "sim.duration": 10.0}
    r = ppcrl.simulate(ppcrl.load_scenario("paper", over))
    v, psi = r.series("v"), r.series("psi")
    assert np.abs(np.diff(v, axis=0)).max() / r.dt <= 1.0 + 1e-9
    turn = np.abs(np.diff(psi, axis=0)) / r.dt
    bound = 9.80665 * math.tan(math.radians(20.0)) / v[:-1]
    assert (turn <= bound * (1 + 1e-6) + 1e-9).all()
    free = ppcrl.simulate(ppcrl.load_scenario("paper", {"sim.duration": 10.0}))
    assert np.abs(np.diff(free.series("v"), axis=0)).max() / free.dt > 1.5  # it binds


def test_a_start_the_aircraft_cannot_follow_is_rejected_naming_uav_axis_and_rho() -> None:
    with pytest.raises(InfeasibleFunnel) as info:
        ppcrl.load_scenario("paper", {**START99, **LIMITS}, unset=UNSET)
    err = info.value
    assert isinstance(err, ScenarioError) and err.field == "funnel.rho"
    assert err.rule.startswith("UAV ") and "cannot follow its funnel on " in err.rule
    assert "ρ ≤ " in err.rule or "no ρ meets it" in err.rule
    assert "\n" not in str(err)


def test_auto_picks_a_rate_that_holds_and_the_check_is_what_keeps_it() -> None:
    # seed 3's draw: the check accepts it under the limits at the rate "auto" picks
    over = {**START99, **LIMITS, "sim.seed": 5, "funnel.rho": "auto"}
    sc = ppcrl.load_scenario("paper", over, unset=UNSET)
    rho = sc._resolved[sc.controller.kind].rho
    assert 0.0 < rho < 0.5
    again = ppcrl.load_scenario("paper", over, unset=UNSET)
    assert again._resolved[again.controller.kind].rho == rho  # a function of the draw
    held = ppcrl.simulate(sc, log_every=0).metrics
    assert held["funnel_violations"] == 0 and held["funnel_rho"] == rho
    # the same start with the paper's ρ, run anyway: it leaves the funnel
    rushed = {**over, "funnel.rho": 0.5, "funnel.check_feasibility": False}
    assert _paper(rushed, UNSET).metrics["funnel_violations"] > 0


def test_the_check_draws_the_line_where_the_run_leaves_the_funnel() -> None:
    """The paper's pattern with UAV 4's vertical error raised: at 98.5% of ζ(0) the check
    refuses it, and run anyway it leaves the funnel; at 98% both say it holds."""
    edge = {"followers.uavs.3.initial_error": [-2.016, -0.252, 3.94]}
    with pytest.raises(InfeasibleFunnel, match="UAV 4 cannot follow its funnel on z"):
        ppcrl.load_scenario("paper", edge)
    assert _paper({**edge, "funnel.check_feasibility": False}).metrics["funnel_violations"] > 0
    inside = _paper({"followers.uavs.3.initial_error": [-2.016, -0.252, 3.92]}).metrics
    assert inside["funnel_violations"] == 0 and inside["max_funnel_ratio"] < 1


def test_the_cli_refuses_in_one_line_and_runs_auto(tmp_path) -> None:  # type: ignore[no-untyped-def]
    runner = CliRunner()
    bad = runner.invoke(
        app,
        ["validate", "paper", "--set", "followers.uavs.3.initial_error=[-2.016, -0.252, 3.94]"],
    )
    assert bad.exit_code == 2
    lines = [line for line in bad.output.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: funnel.rho: UAV 4")
    assert "Traceback" not in bad.output
    out = tmp_path / "run"
    ok = runner.invoke(
        app,
        [*("run", "paper", "--no-figures", "--out", str(out)), *("--set", "funnel.rho=auto")],
    )
    assert ok.exit_code == 0, ok.output
    import json

    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["funnel_rho"] > 0.0 and metrics["funnel_violations"] == 0


def test_the_python_plant_driver_refuses_plant_limits() -> None:
    from ppcrl.engine.python_driver import FirstOrderPlant

    sc = ppcrl.load_scenario("paper", {"plant.accel_max": 2.0, "sim.duration": 1.0})
    with pytest.raises(ScenarioError, match=r"plant\.\* limits belong to the compiled"):
        ppcrl.simulate(sc, plant=FirstOrderPlant())


@pytest.mark.parametrize(
    ("setting", "field", "rule"),
    [
        ("funnel.rho=fast", "funnel.rho", "must be a number ≥ 0 (1/s) or 'auto'"),
        ("plant.bank_max_deg=95", "plant.bank_max_deg", "must be below 90"),
        ("controller.limits=maybe", "controller.limits", "aware"),
    ],
)
def test_bad_limits_are_one_line_naming_the_field(setting: str, field: str, rule: str) -> None:
    res = CliRunner().invoke(app, ["validate", "paper", "--set", setting])
    assert res.exit_code == 2
    lines = [line for line in res.output.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith(f"error: {field}: ") and rule in lines[0]
