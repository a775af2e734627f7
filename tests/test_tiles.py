"""The one compiled driver: the same bits whatever the lanes per tile, the grouping, the
threads or the batch a run shares, with faults, the literal law, lost followers and
diverged runs; and the step written once (`ppcrl.core.step`) behind every path."""

import numpy as np
import pytest

import ppcrl
from ppcrl.core import step, tile, variants
from ppcrl.engine import driver
from ppcrl.engine.batch import build_batch
from ppcrl.engine.driver import run_batch
from ppcrl.engine.setup import resolve
from ppcrl.engine.simulate import simulate_runs


def _arrays(b, raw):  # type: ignore[no-untyped-def]
    out = [np.array(a) for a in (*b.state, *b.acc)]
    if raw.log is not None:
        out += [np.array(raw.log), np.array(raw.leader_log)]
    return out


def _same(a, b) -> bool:  # type: ignore[no-untyped-def]
    return all(np.array_equal(x, y, equal_nan=True) for x, y in zip(a, b, strict=True))


def _sc(name: str, **sets):  # type: ignore[no-untyped-def]
    return ppcrl.load_scenario(name, {"sim.duration": 1.5, **sets})


def _lanes_agree(runs, log_every=1, **kw):  # type: ignore[no-untyped-def]
    """Run the batch with 8-lane and 64-lane tiles, on one thread and on several."""
    res = []
    for lanes, parallel in ((tile.SMALL_T, False), (tile.T, True)):
        b = build_batch(runs)
        raw = run_batch(b, log_every=log_every, lanes=lanes, parallel=parallel, **kw)
        res.append(_arrays(b, raw))
    assert _same(*res)
    return res[0]


def _alone_equals_batched(runs, log_every=1) -> list:  # type: ignore[no-untyped-def]
    """Each run simulated alone gives the bits it gets inside the batch."""
    together = simulate_runs(runs, log_every=log_every)
    for j, r in enumerate(runs):
        alone = simulate_runs([r], log_every=log_every)[0]
        a, b = dict(alone.metrics), dict(together[j].metrics)
        a.pop("wall_time_s")
        b.pop("wall_time_s")
        assert a == b
        assert np.array_equal(alone.log, together[j].log, equal_nan=True)
    return together


FAULTS = {
    "wind": {
        "wind.constant": [2.0, -1.0, 0.3],
        "wind.gust_amplitude": [1.0, 0.5, 0.2],
        "wind.turbulence_sigma": [0.5, 0.5, 0.2],
    },
    "sensors": {
        "sensors.noise_sigma_m": 0.05,
        "sensors.bias_m": [0.1, -0.05, 0.02],
        "sensors.drift_sigma_m": 0.1,
        "sensors.drift_tau_s": 5.0,
        "sensors.delay_s": 0.03,
    },
    "link": {"link.delay_s": 0.05, "link.loss_probability": 0.2, "link.extrapolate": True},
}


def test_every_controller_kind_wind_and_manoeuvre() -> None:
    vee = _sc(
        "vee-manoeuvre",
        **{"disturbance.kind": "none", "wind.constant": [2.0, -1.0, 0.3], "sim.duration": 12.0},
    )  # turns from t = 10 s
    runs = [
        resolve(_sc("paper", **{"sim.seed": s, "sim.duration": 12.0}), kind)
        for s, kind in enumerate(["ppc-rl", "no-rl", "no-ppc", "ppc-rl", "no-rl"])
    ]
    runs += [resolve(vee)] * 3  # 6 followers per run
    b = build_batch(runs)
    assert not driver.has_faults(b) and b.n_agents == 38
    _lanes_agree(runs)
    _alone_equals_batched(runs[:4])


def test_many_tiles_and_threads() -> None:
    # 280 agents: groups of 66+ agents, so runs straddle tiles
    runs = [resolve(_sc("paper", **{"sim.seed": s, "sim.duration": 0.6})) for s in range(70)]
    _lanes_agree(runs, log_every=7)


@pytest.mark.parametrize("fault", sorted(FAULTS))
def test_faults_run_on_the_tiles_with_the_same_bits(fault: str) -> None:
    runs = [resolve(_sc("vee-manoeuvre", **{"sim.seed": s, **FAULTS[fault]})) for s in range(3)]
    b = build_batch(runs)
    assert driver.has_faults(b)
    assert driver.choose_kernel(b).key == (7, tile.SMALL_T, True, False, False, False)
    out = _lanes_agree(runs)
    _alone_equals_batched(runs)
    clean = build_batch([resolve(_sc("vee-manoeuvre", **{"sim.seed": 0}))])
    run_batch(clean)
    assert not np.array_equal(out[0][:, :6], np.array(clean.state[0]))  # the faults act


def test_runs_with_faults_are_batched_apart_and_flagged_as_the_kernel_reads_them() -> None:
    from ppcrl.engine.batch import run_has_faults, structure_key

    cases = [{}, {"wind.constant": [1.0, 2.0, 0.0]}, *FAULTS.values()]
    cases += [{"link.extrapolate": True}, {"sensors.bias_m": [0.0, 0.1, 0.0]}]
    for sets in cases:
        for name in ("paper", "vee-manoeuvre"):
            r = resolve(_sc(name, **sets))
            assert run_has_faults(r) == driver.has_faults(build_batch([r])), (name, sets)
    clean, noisy = resolve(_sc("paper")), resolve(_sc("paper", **FAULTS["sensors"]))
    assert structure_key(clean) != structure_key(noisy)


def test_the_literal_law_has_its_own_variant() -> None:
    runs = [resolve(_sc("paper", **{"sim.seed": s}), "literal") for s in range(3)]
    key = driver.choose_kernel(build_batch(runs)).key
    assert key == (7, tile.SMALL_T, False, True, False, False)
    _lanes_agree(runs)
    faulty = [resolve(_sc("paper", **FAULTS["sensors"]), "literal")] * 2
    key = driver.choose_kernel(build_batch(faulty)).key
    assert key == (7, tile.SMALL_T, True, True, False, False)
    _lanes_agree(faulty)


def test_a_lost_follower_leaves_the_tiles_and_the_others_go_on() -> None:
    sets = {
        "sim.duration": 1.0,
        "actuators.speed_rate": 2.0,
        "actuators.course_rate_deg_s": 20,
        "actuators.pitch_max_deg": 5.0,
        "controller.b": 0.0,
        "controller.rbf.width": [1.5, 2.0, 2.5, 2.0, 1.8, 2.2, 2.0],
    }
    runs = [resolve(_sc("paper", **sets, **{"sim.seed": s})) for s in range(5)]
    runs.append(resolve(_sc("paper", **sets, **{"faults.loss": [{"uav": 3, "time_s": 0.33}]})))
    res = _alone_equals_batched(runs, log_every=3)
    lost = res[-1]
    assert lost.metrics["lost_uavs"] == [3]  # UAV 3: column 2
    assert lost.metrics["per_uav"][2]["lost_time_s"] == pytest.approx(0.33)
    # its log stops at the loss (t = 0.33 s is step 33, sample 11), the others' do not
    assert np.isnan(lost.log[11:, 0, 2]).all() and np.isfinite(lost.log[:11, 0, 2]).all()
    assert np.isfinite(lost.log[:, 0, [0, 1, 3]]).all()
    _lanes_agree(runs, log_every=3)


def test_a_diverged_run_stops_and_the_others_go_on() -> None:
    runs = [resolve(_sc("paper", **{"sim.seed": s, "sim.duration": 8.0})) for s in range(5)]
    runs.insert(
        1,
        resolve(
            _sc("paper", **{"autopilot.eta": [300.0, 300.0, 300.0], "sim.duration": 8.0}), "no-ppc"
        ),
    )
    res = _alone_equals_batched(runs, log_every=10)
    assert res[1].metrics["diverged"] and not any(r.metrics["diverged"] for r in res[2:])
    steps = res[1].metrics["steps"]
    assert 0 < steps < res[0].metrics["steps"]
    _lanes_agree(runs, log_every=10)


def test_uneven_chunks_give_the_same_bits() -> None:
    runs = [resolve(_sc("vee-manoeuvre", **{"sim.seed": s, **FAULTS["link"]})) for s in range(3)]
    want = build_batch(runs)
    run_batch(want, log_every=0)
    b = build_batch(runs)
    driver.pad_batch(b)
    from ppcrl.engine.driver import run_groups
    from ppcrl.engine.padding import padded

    RIP = b.params[3]
    groups = run_groups(RIP[ppcrl.core.layout.R_FIRST], RIP[ppcrl.core.layout.R_COUNT], 1)
    kern = driver.choose_kernel(b)
    log, llog = padded(np.zeros((1, 37, 1))), padded(np.zeros((1, 6, 1)))
    n, k = b.steps, 0
    for c in (1, 7, 50, 10**6):
        k1 = min(n + 1, k + c)
        kern(
            k,
            k1,
            n,
            b.dt,
            int(np.ceil(0.8 * n)),
            0,
            1,
            b.params,
            b.state,
            b.acc,
            (log, llog),
            groups,
        )
        k = k1
    assert _same(
        [np.array(a) for a in (*want.state, *want.acc)], [np.array(a) for a in (*b.state, *b.acc)]
    )


def test_other_node_counts_compile_their_own_variant() -> None:
    sc = _sc(
        "vee-manoeuvre",
        **{"controller.rbf.nodes": 5, "controller.rbf.spacing": 1.5, "disturbance.kind": "none"},
    )
    _lanes_agree([resolve(sc)] * 3)
    assert variants.tiles_for(5) is not variants.tiles_for(7)


def test_small_batches_take_one_vector_tiles() -> None:
    lone = build_batch([resolve(_sc("paper", **{"sim.duration": 3.0}))])
    assert driver.tile_lanes(lone) == tile.SMALL_T
    assert driver.tile_lanes(build_batch([resolve(_sc("paper"))] * 16)) == tile.T  # 64 agents
    assert variants.tiles_for(7, tile.SMALL_T) is not variants.tiles_for(7, tile.T)
    with pytest.raises(ValueError, match="lanes: must be 64 or 8"):
        variants.tiles_for(7, 16)


def test_the_lane_loops_only_call_the_step() -> None:
    # every phase of the closed loop lives in ppcrl.core.step; the lane loops name it
    for name in ("_control", "_integrate", "_measure", "_log"):
        names = vars(tile)[name].__code__.co_names
        assert any(hasattr(step, n) and callable(getattr(step, n)) for n in names), name
    assert "_advance" not in vars(driver) and not hasattr(ppcrl.core, "kernel")


_HASH = """
import hashlib, numpy as np, ppcrl
from ppcrl.engine.batch import build_batch
from ppcrl.engine.driver import run_batch
from ppcrl.engine.padding import padded
from ppcrl.engine.setup import resolve
runs = [resolve(ppcrl.load_scenario("paper", {"sim.duration": 0.3, "sim.seed": s}))
        for s in range(8)]
b = build_batch(runs)
raw = run_batch(b, log_every=1)
h = hashlib.sha256()
for a in (*b.state, *b.acc, raw.log):
    h.update(np.ascontiguousarray(a).tobytes())
print(h.hexdigest())
"""


def test_vector_width_does_not_change_bits(tmp_path) -> None:  # type: ignore[no-untyped-def]
    import os
    import subprocess
    import sys

    # the user's cache serves both: Numba keys its entries by the CPU features compiled
    # for (the 256-bit one adds none), and ppcrl's stamp by the sources (core/jit.py)
    out = []
    for width in ("512", "256"):
        env = {k: v for k, v in os.environ.items() if k != "NUMBA_CPU_FEATURES"}
        env.update(PPCRL_VECTOR_WIDTH=width)
        res = subprocess.run(
            [sys.executable, "-c", _HASH], env=env, capture_output=True, text=True, check=True
        )
        out.append(res.stdout.split())
    assert out[0] == out[1]
