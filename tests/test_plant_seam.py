"""The plant seam: the Python-level driver runs the same step with a plant written in
Python, and gives the compiled driver's bits with the compiled first-order plant."""

import math

import numpy as np
import pytest

import ppcrl
from ppcrl.engine.python_driver import FirstOrderPlant
from ppcrl.engine.setup import resolve
from ppcrl.engine.simulate import simulate_runs
from ppcrl.errors import ScenarioError


class PlainPythonFirstOrder:
    """Eqs. (1)–(2) by RK4 in plain Python (`math`, one follower at a time): what a user's
    own plant looks like behind the interface."""

    def __init__(self) -> None:
        self.calls = 0

    @staticmethod
    def rhs(s, cmd, eta, wind):  # type: ignore[no-untyped-def]
        v, psi, th = s[3], s[4], s[5]
        vc, pc, tc = cmd
        return [
            v * math.cos(psi) * math.cos(th) + wind[0],
            v * math.sin(psi) * math.cos(th) + wind[1],
            v * math.sin(th) + wind[2],
            eta[0] * (vc - v),
            eta[1] * math.remainder(pc - psi, 2 * math.pi),
            eta[2] * (tc - th),
        ]

    def step(self, state, command, eta, wind, dt, agents):  # type: ignore[no-untyped-def]
        self.calls += 1
        out = np.empty_like(state)
        for i in range(state.shape[1]):
            x = list(state[:, i])
            args = (command[:, i], eta[:, i], wind[:, i])
            k1 = self.rhs(x, *args)
            k2 = self.rhs([a + 0.5 * dt * b for a, b in zip(x, k1, strict=True)], *args)
            k3 = self.rhs([a + 0.5 * dt * b for a, b in zip(x, k2, strict=True)], *args)
            k4 = self.rhs([a + dt * b for a, b in zip(x, k3, strict=True)], *args)
            out[:, i] = [
                a + dt / 6 * (p + 2 * q + 2 * r + s)
                for a, p, q, r, s in zip(x, k1, k2, k3, k4, strict=True)
            ]
        return out


def _sc(name: str, **sets):  # type: ignore[no-untyped-def]
    return ppcrl.load_scenario(name, {"sim.duration": 3.0, **sets})


def _metrics(res):  # type: ignore[no-untyped-def]
    m = dict(res.metrics)
    m.pop("wall_time_s")
    return m


CASES = {
    "paper": (_sc("paper"), None),
    "wind and a turn": (
        _sc(
            "vee-manoeuvre",
            **{"disturbance.kind": "none", "wind.constant": [1.0, -2.0, 0.2], "sim.duration": 12.0},
        ),
        None,
    ),
    "lost follower": (_sc("paper", **{"faults.loss": [{"uav": 1, "time_s": 1.0}]}), None),
    "literal": (_sc("paper"), "literal"),
    "diverges": (_sc("paper", **{"autopilot.eta": [300.0, 300.0, 300.0]}), "no-ppc"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_the_compiled_plant_behind_the_seam_gives_the_compiled_bits(case: str) -> None:
    sc, kind = CASES[case]
    runs = [resolve(sc, kind)]
    compiled = simulate_runs(runs, log_every=1)[0]
    seam = simulate_runs(runs, log_every=1, plant=FirstOrderPlant())[0]
    assert _metrics(seam) == _metrics(compiled)
    assert np.array_equal(seam.log, compiled.log, equal_nan=True)
    assert np.array_equal(seam.leader_log, compiled.leader_log, equal_nan=True)
    if case == "diverges":
        assert seam.metrics["diverged"]


def test_a_plain_python_plant_matches_the_compiled_one() -> None:
    runs = [resolve(_sc("paper", **{"sim.duration": 2.0}))]
    plant = PlainPythonFirstOrder()
    python = simulate_runs(runs, log_every=1, plant=plant)[0]
    compiled = simulate_runs(runs, log_every=1)[0]
    assert plant.calls == runs[0].steps  # it advanced every step
    diff = np.abs(python.log[:, :6] - compiled.log[:, :6])  # x … θ
    assert diff.max() > 0  # another plant: math's sin/cos, its own RK4 sums
    assert diff[:, :3].max() < 1e-9  # the same model: positions agree to rounding
    assert python.metrics["rmse"] == pytest.approx(compiled.metrics["rmse"], rel=1e-9)
    assert python.metrics["max_funnel_ratio"] == pytest.approx(
        compiled.metrics["max_funnel_ratio"], rel=1e-9
    )


def test_a_python_plant_refuses_faults() -> None:
    runs = [resolve(_sc("paper", **{"sensors.noise_sigma_m": 0.05}))]
    with pytest.raises(ScenarioError, match="plant"):
        simulate_runs(runs, plant=FirstOrderPlant())
