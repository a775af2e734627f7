"""The engine against its baselines: bitwise against the interpreted per-UAV loop, within
1e-6 m against solve_ivp; and invariance of the results to how the engine runs."""

import numpy as np
import pytest

import ppcrl
from ppcrl.bench.naive import run_naive
from ppcrl.bench.pure import pure
from ppcrl.bench.reference import run_reference
from ppcrl.core import layout as L
from ppcrl.core import step
from ppcrl.engine import driver
from ppcrl.engine.batch import build_batch
from ppcrl.engine.driver import run_batch, run_groups
from ppcrl.engine.padding import padded
from ppcrl.engine.setup import resolve


def _paper(duration: float):  # type: ignore[no-untyped-def]
    return resolve(ppcrl.load_scenario("paper", [f"sim.duration={duration}"]))


def test_pure_functions_are_interpreted() -> None:
    f = pure(step.control)
    assert f.__code__ is step.control.py_func.__code__
    assert not hasattr(f.__globals__["_position_law"], "signatures")
    assert pure(step.control, constants={"NN": 5}).__globals__["NN"] == 5


def test_naive_loop_gives_the_engine_bits() -> None:
    r = _paper(0.3)
    b = build_batch([r])
    exact = run_naive(b, r.steps, exact=True)
    ported = run_naive(b, r.steps)  # Python's math instead of ppcrl.core.libm
    run_batch(b)
    assert np.array_equal(exact.T, np.asarray(b.state[0]))
    assert not np.array_equal(ported, exact)
    assert np.max(np.abs(ported - exact)) < 1e-9


def test_naive_loop_gives_the_engine_bits_for_the_literal_law() -> None:
    r = resolve(ppcrl.load_scenario("paper", ["sim.duration=0.2"]), "literal")
    b = build_batch([r])
    exact = run_naive(b, r.steps, exact=True)
    run_batch(b)
    assert np.array_equal(exact.T, np.asarray(b.state[0]))


def test_engine_agrees_with_solve_ivp() -> None:
    r = _paper(1.0)
    b = build_batch([r])
    ref, nfev = run_reference(b, r.steps)
    run_batch(b)
    err = np.abs(np.asarray(b.state[0])[:3] - ref[:, :3].T).max()
    assert err < 1e-6
    assert nfev >= r.steps


def _state(b):  # type: ignore[no-untyped-def]
    return [np.array(a) for a in (*b.state, *b.acc)]


def _faulty(seed: int) -> ppcrl.Scenario:
    return ppcrl.load_scenario(
        "vee-manoeuvre",
        {
            "sim.duration": 2.0,
            "sim.seed": seed,
            "sensors.noise_sigma_m": 0.02,
            "sensors.delay_s": 0.03,
            "link.loss_probability": 0.1,
            "wind.gust_amplitude": [0.3, 0.2, 0.0],
        },
    )


@pytest.mark.parametrize("faulty", [False, True])
def test_threads_chunks_and_groups_do_not_change_bits(faulty: bool) -> None:
    runs = [resolve(_faulty(s)) for s in range(5)] if faulty else [_paper(2.0) for _ in range(5)]
    ref = build_batch(runs)
    run_batch(ref, parallel=False)
    want = _state(ref)
    thr = build_batch(runs)
    run_batch(thr, parallel=True)
    assert all(np.array_equal(x, y, equal_nan=True) for x, y in zip(want, _state(thr), strict=True))
    # one run per group, the steps in uneven chunks, one kernel call per chunk
    b = build_batch(runs)
    driver.pad_batch(b)
    RIP = b.params[3]
    groups = run_groups(RIP[L.R_FIRST], RIP[L.R_COUNT], 1)
    kern = driver.choose_kernel(b)
    log, llog = padded(np.zeros((1, 37, 1))), padded(np.zeros((1, 6, 1)))
    n = b.steps
    steady = int(np.ceil(0.8 * n))
    k = 0
    for c in (1, 7, 50, 10**6):
        k1 = min(n + 1, k + c)
        kern(k, k1, n, b.dt, steady, 0, 1, b.params, b.state, b.acc, (log, llog), groups)
        k = k1
    assert all(np.array_equal(x, y, equal_nan=True) for x, y in zip(want, _state(b), strict=True))


def test_padding_keeps_values_and_shapes() -> None:
    a = np.arange(24.0).reshape(3, 8)
    p = padded(a)
    assert p.shape == a.shape and np.array_equal(p, a) and not p.flags.c_contiguous
    assert (p.strides[0] // 64) % 2 == 1
