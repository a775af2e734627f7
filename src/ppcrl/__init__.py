"""ppcrl: safe learning-based formation control of fixed-wing UAV swarms.

Prescribed performance control with a simplified actor–critic (Qiang, Han, Sun, Machines
2026), made to regulate position, batched and compiled.

    >>> import ppcrl
    >>> sc = ppcrl.load_scenario("paper")
    >>> res = ppcrl.simulate(sc)
    >>> res.metrics["max_funnel_ratio"] < 1
    True
"""

from typing import TYPE_CHECKING, Any

from ppcrl._cache_dir import use_user_cache
from ppcrl._vector_width import prefer_wide_vectors

use_user_cache()
prefer_wide_vectors()

from ppcrl.errors import DivergenceError, PpcrlError, ScenarioError  # noqa: E402

if TYPE_CHECKING:
    from ppcrl.engine.simulate import simulate, simulate_runs
    from ppcrl.result import Result
    from ppcrl.run_folder import load_run
    from ppcrl.scenario import Scenario, builtin_names, load_scenario, scenario_toml

__version__ = "0.1.0"
__all__ = [
    "DivergenceError",
    "PpcrlError",
    "Result",
    "Scenario",
    "ScenarioError",
    "builtin_names",
    "load_run",
    "load_scenario",
    "scenario_toml",
    "simulate",
    "simulate_runs",
]

#: the public names imported on first use, so that `import ppcrl.core` (the compiled core
#: alone, as the cold-cache compile helper needs it) does not load the engine, SciPy and
#: the scenario schema
_LAZY = {
    "simulate": "ppcrl.engine.simulate",
    "simulate_runs": "ppcrl.engine.simulate",
    "Result": "ppcrl.result",
    "Scenario": "ppcrl.scenario",
    "builtin_names": "ppcrl.scenario",
    "load_run": "ppcrl.run_folder",
    "load_scenario": "ppcrl.scenario",
    "scenario_toml": "ppcrl.scenario",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        import importlib

        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'ppcrl' has no attribute {name!r}")
