"""Nothing ppcrl runs writes outside --out, the user cache folder and the system temp folder.

Each command runs in a fresh interpreter with a Python audit hook (PEP 578) that records the
path of every write: files opened for writing, folders made, renames, removals and mode
changes. The working directory is an empty folder that must stay empty.
"""

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from ppcrl._cache_dir import cache_root

HOOK = r"""
import atexit, json, os, sys
LOG = os.environ["PPCRL_AUDIT_LOG"]
WRITES = (os.O_WRONLY | os.O_RDWR | os.O_CREAT | os.O_APPEND | os.O_TRUNC)
seen, done = [], []

def hook(event, args):
    if done:
        return
    paths = []
    if event == "open":
        path, mode, flags = args
        writing = (isinstance(mode, str) and any(c in mode for c in "wax+")) or (
            isinstance(flags, int) and flags & WRITES)
        if writing:
            paths = [path]
    elif event in ("os.mkdir", "os.remove", "os.rmdir", "os.chmod", "os.truncate",
                   "shutil.rmtree", "os.symlink", "os.link"):
        paths = [args[0]]
    elif event in ("os.rename", "os.replace"):
        paths = [args[0], args[1]]
    for p in paths:
        if isinstance(p, (str, bytes, os.PathLike)):
            p = os.fsdecode(p)
            if event == "os.mkdir" and os.path.isdir(p):
                continue  # makedirs(exist_ok=True) of a folder that is there: no write
            seen.append([event, os.path.abspath(p)])

def dump():
    done.append(1)
    with open(LOG, "w") as fh:
        json.dump(seen, fh)

atexit.register(dump)
sys.addaudithook(hook)
from ppcrl.cli import main
sys.argv = ["ppcrl", *sys.argv[1:]]
try:
    main()
except SystemExit:
    dump()
    raise
"""

SPEC = """
name = "audit"
scenario = "paper"
controllers = ["ppc-rl"]
runs = 4
chunk_size = 2
[set]
"sim.duration" = 2.0
"""


def _writes(tmp_path: Path, *args: str) -> tuple[list[tuple[str, Path]], Path]:
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    log = tmp_path / "audit.json"
    env = dict(os.environ, PPCRL_AUDIT_LOG=str(log), MPLBACKEND="Agg")
    proc = subprocess.run(
        [sys.executable, "-c", HOOK, *args],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert not list(cwd.iterdir()), "wrote into the working directory"
    return [(e, Path(p)) for e, p in json.loads(log.read_text())], log


def _allowed(path: Path, out: Path, tmp_path: Path, log: Path) -> bool:
    if path == log:
        return False  # the hook's own log is written after it stops recording
    if path.is_relative_to(out) or (path in out.parents and path.is_relative_to(tmp_path)):
        return True  # --out and the parent folders made for it
    if any(a.parent == out.parent and a.name.startswith(f".{out.name}.") for a in path.parents):
        return True  # its temporary sibling, moved onto --out at the end
    if path.parent == out.parent and path.name.startswith(f".{out.name}."):
        return True
    if path.is_relative_to(tmp_path):
        return False  # beside --out, in the working directory, next to the spec
    if path == Path(os.devnull):
        return True
    return path.is_relative_to(cache_root()) or path.is_relative_to(tempfile.gettempdir())


def test_run_writes_only_out_cache_and_temp(tmp_path: Path) -> None:
    out = tmp_path / "runs" / "paper"
    writes, log = _writes(tmp_path, "run", "paper", "--out", str(out), "--set", "sim.duration=2")
    assert (out / "flight.acmi").is_file()
    assert any(p.is_relative_to(out.parent) for _, p in writes)  # the hook saw the run write
    bad = [(e, str(p)) for e, p in writes if not _allowed(p, out, tmp_path, log)]
    assert not bad


def test_campaign_writes_only_out_cache_and_temp(tmp_path: Path) -> None:
    spec = tmp_path / "audit.toml"
    spec.write_text(SPEC)
    out = tmp_path / "campaign"
    writes, log = _writes(tmp_path, "campaign", str(spec), "--out", str(out), "--workers", "1")
    assert (out / "results.parquet").is_file()
    bad = [(e, str(p)) for e, p in writes if not _allowed(p, out, tmp_path, log)]
    assert not bad
