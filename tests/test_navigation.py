"""The navigation filter and the check of the funnel against navigation (docs/navigation.md)."""

from typing import Any

import numpy as np
import pytest

import ppcrl
from ppcrl.core.navigation import covariance_step
from ppcrl.engine import navigation
from ppcrl.errors import ScenarioError

UNSET = ["followers.uavs.*.initial_error"]
DISTURBED = {
    "disturbance.kind": "sinusoidal",
    "disturbance.amplitude": [1.0, 1.0, 0.5],
    "disturbance.frequency_hz": 0.1,
    "followers.initial_error_fraction": 0.9,
    "sim.duration": 30.0,
}
GNSS = {"sensors.noise_sigma_m": 0.5, "sensors.gnss_rate_hz": 10.0}


def _scenario(over: dict[str, Any]) -> Any:
    return ppcrl.load_scenario("paper", {**DISTURBED, **over}, unset=UNSET)


def _estimate_error(over: dict[str, Any], seeds: int = 2) -> np.ndarray:
    """ε = ω̂ − ω over the second half of logged runs, (samples·axes·UAVs·runs,): ω̂ from
    the logged transformed error, ζ tanh(e/2)."""
    scs = [_scenario({**over, "sim.seed": k}) for k in range(seeds)]
    out = []
    for res in ppcrl.simulate_runs(scs, log_every=1):
        names = list(res.var_names)
        late = res.t >= 15.0
        for ax in "xyz":
            w, z, e = (res.log[:, names.index(f"{q}_{ax}"), :] for q in ("omega", "zeta", "e"))
            out.append((z * np.tanh(e / 2.0) - w)[late].ravel())
    return np.concatenate(out)


def _wide(over: dict[str, Any]) -> dict[str, Any]:
    return {**over, "funnel.mu_inf": 3.0, "safety.min_separation_m": 0.0, "navigation.check": False}


def test_the_filter_beats_its_fixes_and_its_sigma_is_honest() -> None:
    kal = {**GNSS, "navigation.estimator": "kalman"}
    eps = _estimate_error(_wide(kal))
    sc = _scenario(_wide(kal))
    sigma = navigation.error_sigma(sc, round(sc.sim.duration / sc.sim.dt))[-200:].max()
    rms = float(np.sqrt(np.mean(eps**2)))
    # ten fixes a second of σ 0.5 m filtered to about half that; the σ the check uses is
    # what the errors show (neither far above nor below)
    assert rms < 0.3
    assert 0.7 * sigma < rms < 1.2 * sigma
    # the same fixes held between fixes, unfiltered, are much worse
    held = _estimate_error(_wide({**GNSS, "navigation.check": False}))
    assert np.sqrt(np.mean(held**2)) > 2.0 * rms


def test_the_filter_compensates_a_known_sensor_delay() -> None:
    late = {**GNSS, "sensors.delay_s": 0.2}
    raw = _estimate_error(_wide({**late, "navigation.check": False}), seeds=1)
    kal = _estimate_error(_wide({**late, "navigation.estimator": "kalman"}), seeds=1)
    # a fix 0.2 s old is 1.6 m behind at 8 m/s; the filter predicts it forward
    assert np.sqrt(np.mean(raw**2)) > 0.6
    assert np.sqrt(np.mean(kal**2)) < 0.35


def test_a_filtered_run_is_the_same_bit_for_bit() -> None:
    over = _wide({**GNSS, "navigation.estimator": "kalman", "sim.duration": 5.0})
    a, b = (ppcrl.simulate(_scenario(over), log_every=10) for _ in range(2))
    assert a.log is not None and b.log is not None
    assert np.array_equal(a.log, b.log, equal_nan=True)
    other = ppcrl.simulate(_scenario({**over, "sim.seed": 3}), log_every=10)
    assert other.log is not None and not np.array_equal(a.log, other.log)


def test_the_check_refuses_a_funnel_narrower_than_the_filter_allows() -> None:
    with pytest.raises(ScenarioError) as err:
        _scenario({**GNSS, "navigation.estimator": "kalman"})
    assert err.value.field == "funnel.mu_inf"
    rule = err.value.rule
    assert "the filter's σ is" in rule and "widen it to μ∞ ≥" in rule
    need = float(rule.split("μ∞ ≥ ")[1].split(" m")[0])
    # the bounds it quotes are accepted, and that run holds its funnel
    ok = {**GNSS, "navigation.estimator": "kalman", "funnel.mu_inf": need}
    if "μ₀ ≥ " in rule:
        ok["funnel.mu0"] = float(rule.split("μ₀ ≥ ")[1].split(" m")[0])
    ok["safety.min_separation_m"] = 0.0
    m = ppcrl.simulate(_scenario(ok), log_every=0).metrics
    assert m["funnel_violations"] == 0 and not m["diverged"]
    # just below it is refused; with the check off it runs
    with pytest.raises(ScenarioError):
        _scenario({**ok, "funnel.mu_inf": 0.95 * need})
    _scenario({**ok, "funnel.mu_inf": 0.95 * need, "navigation.check": False})


def test_the_check_counts_bias_held_fixes_and_delay() -> None:
    with pytest.raises(ScenarioError, match=r"8 σ \+ \|bias\|"):
        _scenario({"sensors.bias_m": [0.0, 0.0, 0.25]})
    with pytest.raises(ScenarioError, match="funnel on z is"):
        _scenario({"sensors.bias_m": [0.0, 0.0, 0.25]})
    with pytest.raises(ScenarioError, match="of delay and held fixes at 8 m/s"):
        _scenario({"sensors.noise_sigma_m": 0.01, "sensors.gnss_rate_hz": 10.0})
    with pytest.raises(ScenarioError, match="of delay and held fixes"):
        _scenario({"sensors.delay_s": 0.05})
    # fixes every step of σ 0.02 m: 8 σ = 0.16 m fits the paper's μ∞ = 0.2 m
    _scenario({"sensors.noise_sigma_m": 0.02})


def test_the_covariance_update_lowers_the_variance_and_the_gains_sum_as_a_filter() -> None:
    c = (0.25, 0.0, 0.0, 4.0, 0.0, 0.0)
    pred, none = covariance_step.py_func(c, 0.01, 0.25, 1.0, 0.0, False, 0.25, 0.0)
    assert none == (0.0, 0.0, 0.0) and pred[0] > c[0] and pred[3] > c[3]
    upd, gains = covariance_step.py_func(c, 0.01, 0.25, 1.0, 0.0, True, 0.25, 0.0)
    assert upd[0] < pred[0] and 0.0 < gains[0] < 1.0
    # equal prior and fix variance: the gain on the position is about one half
    assert gains[0] == pytest.approx(pred[0] / (pred[0] + 0.25))


def test_a_converged_start_begins_at_the_steady_error_and_a_cold_one_at_the_fix() -> None:
    def start_error(start: str) -> float:
        over = _wide({**GNSS, "navigation.estimator": "kalman", "navigation.start": start})
        over["sim.duration"] = 1.0
        scs = [_scenario({**over, "sim.seed": k}) for k in range(8)]
        eps = []
        for res in ppcrl.simulate_runs(scs, log_every=1):
            names = list(res.var_names)
            for ax in "xyz":
                w, z, e = (res.log[0, names.index(f"{q}_{ax}"), :] for q in ("omega", "zeta", "e"))
                eps.append(z * np.tanh(e / 2.0) - w)
        return float(np.sqrt(np.mean(np.concatenate(eps) ** 2)))

    steady = navigation.error_sigma(
        _scenario(_wide({**GNSS, "navigation.estimator": "kalman"})), 10
    )[0]
    warm, cold = start_error("converged"), start_error("first-fix")
    assert 0.5 * steady < warm < 1.6 * steady  # about the filter's steady σ (0.26 m)
    assert 0.35 < cold < 0.7  # the fix's own σ of 0.5 m
    # and the check knows which: σ 2 m fixes fit a 6 m start converged, not cold
    over = {"sensors.noise_sigma_m": 2.0, "sensors.gnss_rate_hz": 10.0}
    over |= {"navigation.estimator": "kalman", "funnel.mu_inf": 5.9, "funnel.mu0": 6.0}
    over["safety.min_separation_m"] = 0.0
    _scenario(over)
    with pytest.raises(ScenarioError, match="μ₀"):
        _scenario({**over, "navigation.start": "first-fix"})
