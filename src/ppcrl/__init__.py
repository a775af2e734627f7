"""ppcrl: safe learning-based formation control of fixed-wing UAV swarms.

Prescribed performance control with a simplified actor–critic (Qiang, Han, Sun, Machines
2026), made to regulate position, batched and compiled.

    >>> import ppcrl
    >>> sc = ppcrl.load_scenario("paper")
    >>> res = ppcrl.simulate(sc)
    >>> res.metrics["max_funnel_ratio"] < 1
    True
"""

from ppcrl.engine.simulate import simulate, simulate_runs
from ppcrl.errors import DivergenceError, PpcrlError, ScenarioError
from ppcrl.result import Result
from ppcrl.scenario import Scenario, builtin_names, load_scenario, scenario_toml

__version__ = "0.1.0"
__all__ = [
    "DivergenceError",
    "PpcrlError",
    "Result",
    "Scenario",
    "ScenarioError",
    "builtin_names",
    "load_scenario",
    "scenario_toml",
    "simulate",
    "simulate_runs",
]
