"""The separation filter: a control barrier on the desired velocity (docs/safety.md)."""

import numpy as np
import pytest

import ppcrl
from ppcrl.errors import ScenarioError

UNSET = ("followers.uavs.*.initial_error",)
#: a draw of the paper's four followers inside 90% of ζ(0) that starts 2.6 m apart at the
#: closest and, without the filter, brings two of them to 0.04 m (found by a seed search)
CLOSE = {
    "followers.initial_error_fraction": 0.9,
    "sim.seed": 1052,
    "safety.min_separation_m": 1.0,
}


def _run(over: dict) -> ppcrl.Result:
    return ppcrl.simulate(ppcrl.load_scenario("paper", over, unset=UNSET))


def test_the_filter_keeps_the_separation_a_draw_would_break() -> None:
    off = _run(CLOSE).metrics
    on = _run({**CLOSE, "safety.filter": True})
    assert off["min_separation_m"] < 0.1 and off["safety_active_s"] == 0.0
    assert on.metrics["min_separation_m"] >= 1.0
    assert on.metrics["safety_active_s"] > 0.0  # and it says how long it acted
    per = [u["safety_active_s"] for u in on.metrics["per_uav"]]
    assert per[1] > 0.0 and per[2] > 0.0  # UAVs 2 and 3 gave way
    # the logged distances agree with the metric
    p = np.stack([on.series(c) for c in "xyz"], axis=-1)
    d23 = np.linalg.norm(p[:, 1] - p[:, 2], axis=-1)
    assert d23.min() >= 1.0


def test_off_it_changes_nothing() -> None:
    a = ppcrl.simulate(ppcrl.load_scenario("paper", {"sim.duration": 10.0}))
    far = {"sim.duration": 10.0, "safety.filter": True, "safety.min_separation_m": 0.01}
    b = ppcrl.simulate(ppcrl.load_scenario("paper", far))
    # the paper's own start: no pair comes near 0.51 m, so the barriers never bind
    assert b.metrics["safety_active_s"] == 0.0
    assert np.array_equal(a.series("x"), b.series("x"))


def test_a_start_inside_the_separation_is_refused_naming_the_pair() -> None:
    over = {"followers.uavs.2.initial_error": [-3.2, -3.6, 3.2], "safety.filter": True}
    with pytest.raises(ScenarioError, match=r"UAV 2 and UAV 3 start 0\.") as info:
        ppcrl.load_scenario("paper", over)
    assert info.value.field == "followers.uavs.2"
    ppcrl.load_scenario("paper", {**over, "safety.filter": False})  # only the filter needs it


def test_slots_whose_steady_funnels_overlap_the_separation_are_refused() -> None:
    over = {"followers.uavs.2.offset": [48.0, 29.0, 0.0], "safety.min_separation_m": 0.5}
    with pytest.raises(ScenarioError, match=r"UAV 2 and UAV 3 have slots 1\.00 m apart"):
        ppcrl.load_scenario("paper", over)


def test_the_literal_law_has_no_filter() -> None:
    with pytest.raises(ScenarioError, match="no filter seam"):
        ppcrl.load_scenario("paper", {"safety.filter": True, "controller.kind": "literal"})


def test_the_filter_has_its_own_variant_and_the_same_bits_when_it_never_binds() -> None:
    """The barrier's selects keep LLVM from vectorizing the lane loop, so only batches
    with the filter compile it in; with no barrier binding it flies the plain bits."""
    from ppcrl.engine import driver
    from ppcrl.engine.batch import build_batch
    from ppcrl.engine.setup import resolve

    plain = resolve(ppcrl.load_scenario("paper", {"sim.duration": 5.0}))
    far = {"sim.duration": 5.0, "safety.filter": True, "safety.min_separation_m": 0.01}
    guarded = resolve(ppcrl.load_scenario("paper", far))
    assert driver.choose_kernel(build_batch([plain])).key[4] is False
    assert driver.choose_kernel(build_batch([guarded])).key[4] is True
    a, b = ppcrl.simulate_runs([plain, guarded], log_every=1)
    assert b.metrics["safety_active_s"] == 0.0
    assert np.array_equal(a.series("x"), b.series("x"))
