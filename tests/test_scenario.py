"""Scenario validation: each rule gives one line naming the field and the rule."""

import pytest

import ppcrl
from ppcrl.errors import ScenarioError
from ppcrl.scenario import builtin_names, load_scenario, scenario_toml
from ppcrl.scenario.load import parse_value


def _err(overrides: dict, name: str = "paper") -> str:
    with pytest.raises(ScenarioError) as info:
        load_scenario(name, overrides)
    msg = str(info.value)
    assert "\n" not in msg
    return msg


@pytest.mark.parametrize(
    ("overrides", "expected"),
    [
        ({"sim.dt": 0}, "sim.dt: Input should be greater than 0"),
        ({"sim.dt": "fast"}, "sim.dt: Input should be a valid number"),
        ({"sim.duration": -1}, "sim.duration: Input should be greater than 0"),
        ({"sim.bogus": 1}, "sim.bogus: unknown key (not part of the schema)"),
        ({"bogus": 1}, "bogus: unknown key"),
        ({"controller.kind": "pid"}, "controller.kind: Input should be 'ppc-rl', 'no-rl'"),
        ({"controller.k_c": 0.4}, "controller: gain condition (24) k_a > 1/2 and k_a > k_c"),
        ({"controller.k_c": 1.2}, "allow_gain_violation"),
        ({"funnel.mu_inf": 0}, "funnel.mu_inf: Input should be greater than 0"),
        ({"funnel.mu0": 0.1}, "funnel: mu0 must be at least mu_inf"),
        ({"funnel.mu0": [4, 4]}, "funnel.mu0"),
        ({"leader.speed": 0}, "leader.speed: Input should be greater than 0"),
        ({"autopilot.eta": [1, 0, 10]}, "autopilot.eta.1: Input should be greater than 0"),
        ({"autopilot.delta_eta_range": [1, 0, 0]}, "delta_eta_range[0] must be smaller"),
        ({"envelope.speed_min": 50, "envelope.speed_max": 40}, "envelope: speed_min must be"),
        ({"link.loss_probability": 1.0}, "link.loss_probability: Input should be less than 1"),
        ({"faults.loss": [{"uav": 9, "time_s": 1}]}, "faults.loss uav 9 does not exist"),
        ({"controller.rbf.centres": [[0, 0, 0]]}, "centres must list 7 points"),
        ({"followers.uavs.0.actor_w0": [1, 2]}, "followers.uavs.0.actor_w0 must be a number or 7"),
        ({"followers.uavs.0.position": [0, 0, 0]}, "give position or initial_error, not both"),
        ({"followers.uavs.0.initial_error": [4.0, 0, 0]}, "UAV 1 starts outside its funnel on x"),
        ({"followers.pattern": {"kind": "vee", "count": 3, "spacing": 5}}, "exactly one of uavs"),
        ({"followers.uavs.7.offset": [0, 0, 0]}, "followers.uavs.7: no list item 7"),
        ({"sim.dt.x": 1}, "sim.dt: is not a table"),
    ],
)
def test_rule_messages(overrides: dict, expected: str) -> None:
    assert expected in _err(overrides)


def test_paper_printed_is_rejected_with_uav_axis_error_and_bound() -> None:
    msg = _err({}, "paper-printed")
    assert msg.startswith("followers.uavs.0: UAV 1 starts outside its funnel on x")
    assert "-45.00 m" in msg and "4.00 m" in msg and "funnel.size_from_initial" in msg


def test_paper_printed_runs_with_a_funnel_sized_from_the_initial_errors() -> None:
    sized = {"funnel.size_from_initial": True}
    # ρ = 0.08 shrinks the 125 m vertical funnel faster than the 4 m/s climb closes it
    with pytest.raises(ScenarioError, match="UAV 2 cannot follow its funnel on z") as info:
        load_scenario("paper-printed", {**sized, "funnel.rho": 0.08})
    assert info.value.field == "funnel.rho"
    sc = load_scenario("paper-printed", {**sized, "funnel.rho": "auto"})
    rho = sc._resolved[sc.controller.kind].rho
    assert 0.01 < rho < 0.08
    res = ppcrl.simulate(sc, log_every=0)
    assert not res.metrics["diverged"]
    assert res.metrics["max_funnel_ratio"] < 1.0
    # and the check is what keeps it: run anyway at 0.08, the run leaves the funnel
    rushed = {**sized, "funnel.rho": 0.08, "funnel.check_feasibility": False}
    assert (
        ppcrl.simulate(load_scenario("paper-printed", rushed), log_every=0).metrics[
            "max_funnel_ratio"
        ]
        > 1.0
    )


def test_gain_violation_override() -> None:
    sc = load_scenario("paper", {"controller.k_c": 0.4, "controller.allow_gain_violation": True})
    assert sc.controller.k_c == 0.4


def test_bad_override_syntax() -> None:
    with pytest.raises(ScenarioError, match=r"--set: 'sim\.dt' must look like dotted\.path=VALUE"):
        load_scenario("paper", ["sim.dt"])
    assert parse_value("[1, 2]") == [1, 2] and parse_value("vee") == "vee"
    assert parse_value("true") is True and parse_value("0.5") == 0.5


def test_unknown_scenario_and_bad_toml(tmp_path) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(ScenarioError, match="scenario: 'nope' is neither a built-in"):
        load_scenario("nope")
    bad = tmp_path / "bad.toml"
    bad.write_text("name = [unclosed\n")
    with pytest.raises(ScenarioError, match="not valid TOML"):
        load_scenario(str(bad))


def test_show_round_trips_every_builtin(tmp_path) -> None:  # type: ignore[no-untyped-def]
    for name in builtin_names():
        sc = load_scenario(
            name,
            {"funnel.size_from_initial": True, "funnel.rho": "auto"}
            if name == "paper-printed"
            else None,
        )
        text = scenario_toml(sc)
        assert "[controller.rbf]" in text and "dt = 0.01" in text
        path = tmp_path / f"{name}.toml"
        path.write_text(text)
        assert load_scenario(str(path)) == sc


def test_patterns() -> None:
    sc = load_scenario("vee-manoeuvre")
    from ppcrl.engine.setup import resolve

    r = resolve(sc)
    assert r.count == 6
    assert (r.offsets[:, 0] < 0).all()  # behind a north-bound leader
    assert abs(r.init[:, :3] - (r.offsets + sc.leader.position)).max() < 0.9 * 4.0
    for kind in ("line", "grid"):
        sc2 = load_scenario(
            "vee-manoeuvre", {"followers.pattern.kind": kind, "followers.pattern.count": 9}
        )
        offs = resolve(sc2).offsets
        d = ((offs[:, None] - offs[None]) ** 2).sum(-1) ** 0.5
        assert d[~(d == 0)].min() == pytest.approx(15.0)


def test_a_scenario_is_resolved_once() -> None:
    import pydantic

    from ppcrl.engine.setup import resolve

    sc = load_scenario("vee-manoeuvre")  # resolved here, to check the funnel
    r = resolve(sc)
    assert resolve(sc) is r and sc._resolved[sc.controller.kind] is r
    other = resolve(sc, "no-rl")
    assert other.kind == "no-rl" and other.init is r.init  # the same draws, not redrawn
    assert not r.init.flags.writeable  # shared, so read-only
    with pytest.raises(pydantic.ValidationError, match="frozen"):
        sc.sim.seed = 3  # type: ignore[misc]
    assert load_scenario("vee-manoeuvre") == sc  # what was derived is not compared


def test_overrides_never_edit_the_callers_values() -> None:
    segs = [{"start": 1.0, "speed": 8.0}]
    load_scenario("paper", {"leader.segments": segs, "leader.segments.0.speed": 9.0})
    assert segs == [{"start": 1.0, "speed": 8.0}]


def test_every_public_function_documents_its_parameters_and_returns() -> None:
    import inspect

    import ppcrl

    missing = []
    for name in ppcrl.__all__:
        obj = getattr(ppcrl, name)
        if inspect.isfunction(obj):
            members = [(name, obj)]
        elif obj is ppcrl.Result:
            members = [
                (f"Result.{m}", f)
                for m, f in vars(obj).items()
                if not m.startswith("_") and inspect.isfunction(f)
            ]
        else:
            continue
        for label, f in members:
            doc = inspect.getdoc(f) or ""
            takes = [p for p in inspect.signature(f).parameters if p != "self"]
            if takes and "Parameters\n----------" not in doc:
                missing.append(f"{label}: Parameters")
            if "Returns\n-------" not in doc:
                missing.append(f"{label}: Returns")
    assert missing == []
