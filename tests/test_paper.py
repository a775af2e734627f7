"""The paper scenario and a harder manoeuvre hold their funnel and converge; determinism."""

from dataclasses import replace

import numpy as np
import pytest

import ppcrl
from ppcrl.engine.batch import build_batch
from ppcrl.engine.driver import run_batch
from ppcrl.engine.setup import resolve


def _no_wall(m: dict) -> dict:
    return {k: v for k, v in m.items() if k != "wall_time_s"}


def test_paper_holds_its_funnel_and_converges(paper_result: ppcrl.Result) -> None:
    m = paper_result.metrics
    assert m["max_funnel_ratio"] < 1 and m["funnel_violations"] == 0
    assert m["steady_rmse"] < 0.2 and not m["diverged"]
    assert m["convergence_time_s"] is not None and m["convergence_time_s"] < 20
    assert m["steps"] == 6000 and len(m["per_uav"]) == 4
    # streaming metrics agree with the logged time series
    w = np.stack([paper_result.series(f"omega_{a}") for a in "xyz"])
    assert np.isclose(m["mse"], float(np.mean(w**2)), rtol=1e-12)
    z = np.stack([paper_result.series(f"zeta_{a}") for a in "xyz"])
    assert np.isclose(m["max_funnel_ratio"], float(np.max(np.abs(w) / z)), rtol=1e-12)


def test_six_followers_turn_and_climb_with_disturbances() -> None:
    sc = ppcrl.load_scenario("vee-manoeuvre")
    assert sc.leader.speed == 20.0 and sc.followers.count() == 6
    assert sc.disturbance.kind == "random"
    res = ppcrl.simulate(sc)
    m = res.metrics
    assert m["max_funnel_ratio"] < 1 and m["funnel_violations"] == 0
    assert m["steady_rmse"] < 0.2
    # the leader really turned and climbed
    assert abs(np.unwrap(res.leader("psi"))[-1]) > np.radians(60)
    assert res.leader("z")[-1] - res.leader("z")[0] > 20


def test_same_seed_same_bits_other_seed_other_draws() -> None:
    over = {"sim.duration": 10.0, "followers.initial_error_fraction": 0.9}
    sc = ppcrl.load_scenario("vee-manoeuvre", over)
    a, b = ppcrl.simulate(sc), ppcrl.simulate(sc)
    assert _no_wall(a.metrics) == _no_wall(b.metrics)
    assert np.array_equal(a.log, b.log, equal_nan=True)
    c = ppcrl.simulate(ppcrl.load_scenario("vee-manoeuvre", {**over, "sim.seed": 8}))
    assert c.metrics["mse"] != a.metrics["mse"]


def test_batched_equals_single_and_parallel_equals_serial() -> None:
    scs = [
        ppcrl.load_scenario(
            "vee-manoeuvre", {"sim.duration": 5.0, "sim.seed": s, "sensors.noise_sigma_m": 0.02}
        )
        for s in range(3)
    ]
    single = [ppcrl.simulate(s, log_every=0).metrics for s in scs]
    batched = [r.metrics for r in ppcrl.simulate_runs([resolve(s) for s in scs])]
    assert [_no_wall(m) for m in single] == [_no_wall(m) for m in batched]
    runs = [resolve(s) for s in scs]
    serial = build_batch(runs)
    run_batch(serial, parallel=False)
    par = build_batch(runs)
    run_batch(par, parallel=True)
    for x, y in zip(serial.state + serial.acc, par.state + par.acc, strict=True):
        assert np.array_equal(x, y, equal_nan=True)


def test_ablation_variants_run_and_differ(paper_result: ppcrl.Result) -> None:
    sc = ppcrl.load_scenario("paper")
    no_ppc = ppcrl.simulate(sc, "no-ppc", log_every=0).metrics
    no_rl = ppcrl.simulate(sc, "no-rl", log_every=0).metrics
    assert no_ppc["max_funnel_ratio"] > 1  # the raw-error law with the same c leaves the funnel
    assert no_rl["mse"] != paper_result.metrics["mse"]


def test_runs_with_different_steady_windows_are_not_batched_together() -> None:
    a = ppcrl.load_scenario("paper", {"sim.duration": 5.0})
    b = ppcrl.load_scenario("paper", {"sim.duration": 5.0, "sim.steady_fraction": 0.9})
    alone = ppcrl.simulate(b, log_every=0).metrics
    both = ppcrl.simulate_runs([resolve(a), resolve(b)])
    assert _no_wall(both[1].metrics) == _no_wall(alone)
    assert both[0].metrics["steady_rmse"] != alone["steady_rmse"]


@pytest.mark.parametrize("count", [4, 80])  # exact pairs and the k-d tree path
def test_a_follower_lost_at_t0_never_counts_in_the_separation(count: int) -> None:
    over = {
        "sim.duration": 2.0,
        "followers.pattern.count": count,
        "followers.pattern.spacing": 30.0,
        "followers.initial_error_fraction": 0.5,
    }
    sc = ppcrl.load_scenario("vee-manoeuvre", over)
    # put follower 1 on top of follower 0, then lose it at t = 0
    from ppcrl.engine.setup import resolve as _resolve

    def stacked(r):  # type: ignore[no-untyped-def]
        init = r.init.copy()  # a resolved run is read-only: change a copy
        init[1, :3] = init[0, :3] + [0.01, 0.0, 0.0]
        return replace(r, init=init)

    r = stacked(_resolve(sc))
    clean = ppcrl.simulate_runs([r])[0].metrics["min_separation_m"]
    assert clean < 0.1
    sc_lost = ppcrl.load_scenario(
        "vee-manoeuvre", {**over, "faults.loss": [{"uav": 1, "time_s": 0.0}]}
    )
    r2 = stacked(_resolve(sc_lost))
    m = ppcrl.simulate_runs([r2])[0].metrics
    assert m["lost_uavs"] == [1]
    assert m["min_separation_m"] > 5.0
