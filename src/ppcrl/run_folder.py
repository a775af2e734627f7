"""The run folder: what `--out` may be, how ppcrl marks its own, and putting a run in place.

`--out` may name a folder that does not exist yet, an empty folder, or a folder holding a
previous ppcrl run and nothing else (its marker, MARKER, lists every path ppcrl wrote
there); that last one is replaced in one atomic step. Anything else (a file, a symbolic
link, a folder with other files, the working folder or one above it) is refused with one
line before the run starts, so ppcrl never deletes or replaces what it did not write.

A run is written into a temporary sibling ``.<name>.XXXX`` and moved onto `--out` at the
end; interrupted, it leaves nothing behind.
"""

import json
import os
import re
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from ppcrl import atomic
from ppcrl.errors import ScenarioError

if TYPE_CHECKING:
    from ppcrl.result import Result

MARKER = ".ppcrl-run"
RUNS = Path("runs")


def _absolute(path: Path) -> Path:
    return Path(os.path.abspath(path))


def default_out(scenario_name: str, controller: str, root: Path = RUNS) -> Path:
    """`runs/<scenario>-<controller>-<n>` with the first n ≥ 1 not yet taken."""
    stem = re.sub(r"[^A-Za-z0-9._-]+", "_", f"{scenario_name}-{controller}").strip("._") or "run"
    n = 1
    while (root / f"{stem}-{n}").exists() or (root / f"{stem}-{n}").is_symlink():
        n += 1
    return root / f"{stem}-{n}"


def _relative_paths(folder: Path) -> set[str]:
    return {p.relative_to(folder).as_posix() for p in folder.rglob("*")}


def ours(folder: Path) -> bool:
    """True when `folder` holds a ppcrl run and nothing but what ppcrl wrote there."""
    marker = folder / MARKER
    if not marker.is_file() or marker.is_symlink():
        return False
    try:
        listed = set(json.loads(marker.read_text(encoding="utf-8"))["files"])
    except (OSError, ValueError, KeyError, TypeError):
        return False
    return _relative_paths(folder) <= listed | {MARKER}


def check_target(out: Path) -> None:
    """ScenarioError naming --out unless `out` may receive a run (see the module doc)."""
    shown = str(out)
    out = _absolute(out)
    if out.is_symlink():
        if not out.exists():
            raise ScenarioError("--out", f"{shown} is a dangling symbolic link")
        raise ScenarioError("--out", f"{shown} is a symbolic link; give the folder itself")
    cwd = _absolute(Path.cwd())
    if out == cwd or out in cwd.parents:
        raise ScenarioError("--out", f"{shown} is the working folder or holds it")
    if not out.exists():
        return
    if not out.is_dir():
        raise ScenarioError("--out", f"{shown} exists and is not a folder")
    if any(out.iterdir()) and not ours(out):
        raise ScenarioError(
            "--out",
            f"{shown} holds files ppcrl did not write; give a new or empty folder, or a "
            "previous ppcrl run folder",
        )


@dataclass
class Reservation:
    """A run on its way to `out`: `tmp` is written, then moved onto `out`."""

    out: Path
    tmp: Path
    created: list[Path] = field(default_factory=list)


def reserve(out: Path) -> Reservation:
    """Check `out` and make its temporary sibling (and any missing parent folders)."""
    try:
        return _reserve(Path(out))
    except OSError as err:  # e.g. a name too long to look up
        raise ScenarioError("--out", f"{out} cannot be written ({err.strerror or err})") from None


def _reserve(out: Path) -> Reservation:
    check_target(out)
    base = _absolute(out).parent
    missing: list[Path] = []
    while not base.exists():
        if base.is_symlink():
            raise ScenarioError("--out", f"{base} is a dangling symbolic link")
        missing.append(base)
        base = base.parent
    if not base.is_dir():
        raise ScenarioError("--out", f"{base} is not a directory")
    if not os.access(base, os.W_OK | os.X_OK):
        raise ScenarioError("--out", f"{base} is not writable")
    created: list[Path] = []
    try:
        for d in reversed(missing):
            d.mkdir()
            created.append(d)
        tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=_absolute(out).parent))
    except OSError as err:
        _remove_created(created)
        raise ScenarioError("--out", f"{out} cannot be written ({err.strerror or err})") from None
    tmp.chmod(0o755)
    return Reservation(out=out, tmp=tmp, created=created)


def _remove_created(created: list[Path]) -> None:
    for d in reversed(created):
        try:
            d.rmdir()
        except OSError:
            break


def discard(r: Reservation) -> None:
    """Remove what the reservation made (the temporary folder, the parents it created)."""
    shutil.rmtree(r.tmp, ignore_errors=True)
    _remove_created(r.created)


def mark(folder: Path) -> None:
    """Write the marker listing every path now in `folder` as ppcrl's."""
    files = sorted(_relative_paths(folder) - {MARKER})
    atomic.write_text(folder / MARKER, json.dumps({"files": files}, indent=1) + "\n")


def put_in_place(r: Reservation) -> None:
    """Mark `tmp` as a ppcrl run and move it onto `out` (replacing a previous run there)."""
    mark(r.tmp)
    out = _absolute(r.out)
    check_target(r.out)  # again: the folder may have changed while the run ran
    if out.exists() and atomic.exchange(r.tmp, out):
        shutil.rmtree(r.tmp, ignore_errors=True)  # it holds the previous run now
    elif out.exists() and not any(out.iterdir()):
        out.rmdir()
        os.replace(r.tmp, out)
    elif out.exists():  # no atomic exchange here: two renames
        old = Path(tempfile.mkdtemp(prefix=f".{out.name}.old.", dir=out.parent))
        os.replace(out, old / "previous")
        os.replace(r.tmp, out)
        shutil.rmtree(old, ignore_errors=True)
    else:
        os.replace(r.tmp, out)


def load_run(folder: str | os.PathLike[str]) -> "Result":
    """A run folder written by `ppcrl run`, back as a Result (metrics, time series).

    Parameters
    ----------
    folder : path
        The run folder (holds scenario.toml, metrics.json and, logged, timeseries.parquet).

    Returns
    -------
    Result
        As the run returned it: the same log, bit for bit.

    The scenario comes from DIR/scenario.toml (what ran, controller included), the metrics
    out of metrics.json and the time series out of timeseries.parquet; samples the run did not
    write (after a divergence) are NaN, as in the Result the run had.
    """
    import numpy as np
    import pyarrow.parquet as pq

    from ppcrl.core import layout as L
    from ppcrl.engine.setup import resolve
    from ppcrl.result import LEADER_NAMES, Result
    from ppcrl.scenario import load_scenario

    path = Path(folder)
    for name in ("scenario.toml", "metrics.json"):
        if not (path / name).is_file():
            raise ScenarioError("run folder", f"{path} has no {name} (not a ppcrl run)")
    scenario = load_scenario(path / "scenario.toml")
    resolved = resolve(scenario)
    metrics = json.loads((path / "metrics.json").read_text(encoding="utf-8"))
    every = scenario.sim.log_every
    series = path / "timeseries.parquet"
    if every == 0 or not series.is_file():
        return Result(resolved, metrics, None, None, scenario.sim.dt, every)
    df = pq.read_table(series).to_pandas()
    m, nodes = resolved.count, resolved.centres.shape[0]
    names = (
        *L.LOG_NAMES_FIXED,
        *(f"wa_{j + 1}" for j in range(nodes)),
        *(f"wc_{j + 1}" for j in range(nodes)),
    )
    n = int(metrics["steps"]) // every + 1
    log = np.full((n, len(names), m), np.nan)
    lead = np.full((n, len(LEADER_NAMES)), np.nan)
    k = np.rint(df["t"].to_numpy() / (scenario.sim.dt * every)).astype(int)
    i = df["uav"].to_numpy() - 1
    for j, name in enumerate(names):
        log[k, j, i] = df[name].to_numpy()
    for j, name in enumerate(LEADER_NAMES):
        lead[k, j] = df[f"leader_{name}"].to_numpy()
    return Result(resolved, metrics, log, lead, scenario.sim.dt, every)
