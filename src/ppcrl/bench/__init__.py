"""`ppcrl bench`: the engine against a naive per-UAV Python loop and SciPy solve_ivp.

The baselines live in this sub-package (`naive`, `reference`), which `import ppcrl` never
imports; they run the interpreted versions of the same core functions as the engine.
"""

from pathlib import Path
from typing import Any

from rich.console import Console


def run_bench(quick: bool, json_path: Path | None, console: Console) -> dict[str, Any]:
    """Measure, print a table, optionally write JSON; returns the results dict."""
    from ppcrl.bench.harness import measure, print_table, write_json

    results = measure(quick=quick, console=console)
    print_table(results, console)
    if json_path is not None:
        write_json(results, json_path)
        console.print(f"wrote {json_path}", markup=False)
    return results
