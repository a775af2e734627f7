"""The vectorized tile kernel against the general kernel: the same bits on every batch it
takes, the hand-over after a divergence, and the batches it must leave alone."""

import numpy as np
import pytest

import ppcrl
from ppcrl.core import layout as L
from ppcrl.core import tile
from ppcrl.core.kernel import run_groups
from ppcrl.engine import driver
from ppcrl.engine.batch import build_batch
from ppcrl.engine.driver import run_batch
from ppcrl.engine.padding import padded
from ppcrl.engine.setup import resolve


def _arrays(b, raw):  # type: ignore[no-untyped-def]
    out = [np.array(a) for a in (*b.state, *b.acc)]
    if raw.log is not None:
        out += [np.array(raw.log), np.array(raw.leader_log)]
    return out


def _both(runs, log_every=1, poke=None, share=1.0):  # type: ignore[no-untyped-def]
    """Run the same batch with and without the tile kernel; return both sets of arrays.

    share: the part of the work the tile kernel must have done (so that equal results
    cannot come from the tile kernel refusing everything)."""
    res = []
    for tiles in (True, False):
        b = build_batch(runs)
        if poke is not None:
            poke(b)
        raw = run_batch(b, log_every=log_every, use_tiles=tiles)
        assert raw.tile_share == (share if tiles else 0.0)
        res.append(_arrays(b, raw))
    return res


def _same(a, b) -> bool:  # type: ignore[no-untyped-def]
    return all(np.array_equal(x, y, equal_nan=True) for x, y in zip(a, b, strict=True))


def _sc(name: str, **sets):  # type: ignore[no-untyped-def]
    return ppcrl.load_scenario(name, {"sim.duration": 1.5, **sets})


def test_every_controller_kind_wind_and_manoeuvre_give_the_general_bits() -> None:
    vee = _sc("vee-manoeuvre", **{"disturbance.kind": "none", "wind.constant": [2.0, -1.0, 0.3],
                                  "sim.duration": 12.0})  # turns from t = 10 s
    runs = [resolve(_sc("paper", **{"sim.seed": s, "sim.duration": 12.0}), kind)
            for s, kind in enumerate(["ppc-rl", "no-rl", "no-ppc", "ppc-rl", "no-rl"])]
    runs += [resolve(vee)] * 3  # 6 followers per run
    b = build_batch(runs)
    assert driver.tiles_apply(b) and b.n_agents == 38  # one tile, 26 lanes of padding
    fast, general = _both(runs)
    assert _same(fast, general)


def test_many_tiles_and_threads_give_the_general_bits() -> None:
    # 280 agents: groups of 66+ agents, so runs straddle tiles
    runs = [resolve(_sc("paper", **{"sim.seed": s, "sim.duration": 0.6})) for s in range(70)]
    fast, general = _both(runs, log_every=7)
    assert _same(fast, general)


def test_more_runs_than_lanes_in_a_group() -> None:
    # 150 one-follower runs on one thread: one group, its leaders in three run tiles
    sc = _sc("vee-manoeuvre", **{"followers.pattern.count": 1, "disturbance.kind": "none",
                                 "sim.duration": 0.5})
    runs = [resolve(sc)] * 150
    res = []
    for tiles in (True, False):
        b = build_batch(runs)
        raw = run_batch(b, log_every=3, parallel=False, use_tiles=tiles)
        assert raw.tile_share == (1.0 if tiles else 0.0)
        res.append(_arrays(b, raw))
    assert _same(*res)


def test_loss_limits_and_uneven_chunks_give_the_general_bits() -> None:
    # actuator limits, b = 0, a width per node, one follower lost mid-run (its group then
    # goes to the general kernel), steps in uneven chunks with log samples on the boundaries
    sets = {"sim.duration": 1.0, "actuators.speed_rate": 2.0, "actuators.course_rate_deg_s": 20,
            "actuators.pitch_max_deg": 5.0, "controller.b": 0.0,
            "controller.rbf.width": [1.5, 2.0, 2.5, 2.0, 1.8, 2.2, 2.0]}
    runs = [resolve(_sc("paper", **sets, **{"sim.seed": s})) for s in range(5)]
    runs.append(resolve(_sc("paper", **sets, **{"faults.loss": [{"uav": 2, "time_s": 0.33}]})))
    res = []
    for tiles in (True, False):
        b = build_batch(runs)
        driver.pad_batch(b)
        n, RIP = b.steps, b.params[3]
        groups = run_groups(RIP[L.R_FIRST], RIP[L.R_COUNT], 4 * 6)  # one group
        log = padded(np.full((n // 3 + 1, L.NLOG_FIXED + 14, b.n_agents), np.nan))
        llog = padded(np.full((n // 3 + 1, 6, b.n_runs), np.nan))
        kern = driver.choose_kernel(b)
        k, done = 0, 0
        for k1 in (1, 8, 33, 34, 64, 97, n, n + 1):
            args = (k, k1, n, b.dt, int(np.ceil(0.8 * n)), 3, 4, True, b.params, b.state, b.acc,
                    (log, llog))
            done += driver._advance(kern, tile.T if tiles else 0, args, groups)
            k = k1
        assert done == (3 if tiles else 0)  # the three chunks before the loss at step 33
        res.append([*(np.array(a) for a in (*b.state, *b.acc)), np.array(log), np.array(llog)])
    assert _same(*res)


def test_divergence_hands_the_group_to_the_general_kernel() -> None:
    # 800 steps = two chunks; after the first, one follower's speed is made non-finite
    runs = [resolve(_sc("paper", **{"sim.seed": s, "sim.duration": 8.0})) for s in range(6)]
    res = []
    for tiles in (True, False):
        b = build_batch(runs)

        def poke(done: int, total: int, b=b) -> None:
            if done == 500:
                b.state[0][3, 5] = np.inf  # the second run's second follower

        raw = run_batch(b, log_every=10, use_tiles=tiles, progress=poke)
        res.append(_arrays(b, raw))
        # 24 agents: tiles of SMALL_T = 8 lanes, three groups of two runs; the diverged
        # run's group leaves the tile kernel for the second chunk, the other two do not
        assert raw.tile_share == (5 / 6 if tiles else 0.0)
        assert b.acc[1][1, 1] == 501 and (b.acc[1][1, [0, 2, 3, 4, 5]] == -1).all()
    assert _same(*res)


def test_other_node_counts_compile_their_own_variant() -> None:
    sc = _sc("vee-manoeuvre", **{"controller.rbf.nodes": 5, "controller.rbf.spacing": 1.5,
                                 "disturbance.kind": "none"})
    runs = [resolve(sc)] * 3
    fast, general = _both(runs)
    assert _same(fast, general)
    assert tile.tiles_for(5) is not tile.tiles_for(7)


@pytest.mark.parametrize("sets", [
    {"controller.kind": "literal"},
    {"sensors.noise_sigma_m": 0.01},
    {"link.loss_probability": 0.1},
])
def test_batches_with_faults_or_the_literal_law_stay_on_the_general_kernel(sets) -> None:  # type: ignore[no-untyped-def]
    b = build_batch([resolve(_sc("paper", **sets))] * 5)
    assert not driver.tiles_apply(b)


def test_large_formations_use_tiles_only_between_sparse_separation_checks() -> None:
    # 70 followers: separation by k-d tree between chunks of separation_every steps
    sets = {"followers.pattern.count": 70, "disturbance.kind": "none", "sim.duration": 0.4}
    for every, share in ((1, 0.0), (20, 1.0)):
        runs = [resolve(_sc("vee-manoeuvre", **sets, **{"sim.separation_every": every}))]
        res = []
        for tiles in (True, False):
            b = build_batch(runs)
            raw = run_batch(b, log_every=5, separation_every=every, use_tiles=tiles)
            assert raw.tile_share == (share if tiles else 0.0)
            res.append(_arrays(b, raw))
        assert _same(*res)


def test_small_batches_take_one_vector_tiles_and_give_the_general_bits() -> None:
    # a lone paper run (what `ppcrl run paper` simulates), a lone one-follower run, and a
    # five-follower run whose agents straddle two 8-lane tiles
    lone = [resolve(_sc("paper", **{"sim.duration": 3.0}))]
    one = [resolve(_sc("vee-manoeuvre", **{"followers.pattern.count": 1,
                                             "disturbance.kind": "none"}))]
    five = [resolve(_sc("vee-manoeuvre", **{"followers.pattern.count": 5,
                                              "disturbance.kind": "none"}))] * 2
    for runs in (lone, one, five):
        b = build_batch(runs)
        assert driver.tiles_apply(b) and driver.tile_lanes(b) == tile.SMALL_T
        fast, general = _both(runs)
        assert _same(fast, general)
    assert driver.tile_lanes(build_batch(lone * 16)) == tile.T  # 64 agents
    assert tile.tiles_for(7, tile.SMALL_T) is not tile.tiles_for(7, tile.T)
    with pytest.raises(ValueError, match="lanes: must be 64 or 8"):
        tile.tiles_for(7, 16)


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
print(raw.tile_share, h.hexdigest())
"""


def test_vector_width_does_not_change_bits(tmp_path) -> None:  # type: ignore[no-untyped-def]
    import os
    import subprocess
    import sys

    out = []
    for width, cache in (("512", "a"), ("256", "b")):
        env = {k: v for k, v in os.environ.items() if k != "NUMBA_CPU_FEATURES"}
        env.update(NUMBA_CACHE_DIR=str(tmp_path / cache), PPCRL_VECTOR_WIDTH=width)
        res = subprocess.run([sys.executable, "-c", _HASH], env=env, capture_output=True,
                             text=True, check=True)
        out.append(res.stdout.split())
    assert out[0][0] == out[1][0] == "1.0"
    assert out[0][1] == out[1][1]
