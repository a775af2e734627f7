"""`ppcrl bench`: the engine against a naive per-UAV Python loop and SciPy solve_ivp.

The baselines live in this sub-package (`naive`, `reference`), which `import ppcrl` never
imports; they run the interpreted versions of the same core functions as the engine.
"""

from pathlib import Path
from typing import Any

from rich.console import Console

#: the key every bench JSON carries: an existing file is replaced only if it has it
MARK = "ppcrl_bench"


def check_json_path(path: Path) -> None:
    """ScenarioError (--json) unless `path` is new or a bench JSON ppcrl wrote."""
    import json

    from ppcrl.errors import ScenarioError

    if path.is_symlink() or (path.exists() and not path.is_file()):
        raise ScenarioError("--json", f"{path} is not a plain file")
    if path.exists():
        try:
            ours = MARK in json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError, TypeError):
            ours = False
        if not ours:
            raise ScenarioError("--json", f"{path} exists and is not a ppcrl bench file")


def run_bench(quick: bool, json_path: Path | None, console: Console) -> dict[str, Any]:
    """Measure, print a table, optionally write JSON (a new file, or a previous bench
    JSON, replaced atomically); returns the results dict."""
    from ppcrl.bench.harness import measure, print_table, write_json

    if json_path is not None:
        check_json_path(json_path)
    results = {MARK: 1, **measure(quick=quick, console=console)}
    print_table(results, console)
    if json_path is not None:
        write_json(results, json_path)
        console.print(f"wrote {json_path}", markup=False)
    return results
