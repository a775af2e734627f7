"""ppcrl: safe learning-based formation control of fixed-wing UAV swarms.

Prescribed performance control with a simplified actor–critic (Qiang, Han, Sun, Machines
2026), made to regulate position, batched and compiled.

    >>> import ppcrl
    >>> sc = ppcrl.load_scenario("paper")
    >>> res = ppcrl.simulate(sc)
    >>> res.metrics["max_funnel_ratio"] < 1
    True
"""

from ppcrl._vector_width import prefer_wide_vectors

prefer_wide_vectors()

from ppcrl.engine.simulate import simulate, simulate_runs  # noqa: E402
from ppcrl.errors import DivergenceError, PpcrlError, ScenarioError  # noqa: E402
from ppcrl.result import Result  # noqa: E402
from ppcrl.scenario import Scenario, builtin_names, load_scenario, scenario_toml  # noqa: E402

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
