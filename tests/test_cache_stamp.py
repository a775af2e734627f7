"""The compiled cache is keyed by the package's content, not its path (`core/jit.py`):
a copy elsewhere reuses it, an edit to a callee's module recompiles."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import ppcrl

#: one cached core function called from Python; its cache hits and misses printed
PROBE = """
import json, numpy as np
from ppcrl.core.rbf import basis
out = np.zeros(3)
basis(np.zeros(3), np.zeros((3, 3)), np.ones(3), out)
stats = basis.stats
print(json.dumps([sum(stats.cache_hits.values()), sum(stats.cache_misses.values())]))
"""


def _probe(src: Path, cache: Path) -> list[int]:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env.update(PYTHONPATH=str(src), NUMBA_CACHE_DIR=str(cache))
    res = subprocess.run(
        [sys.executable, "-c", PROBE], env=env, capture_output=True, text=True, timeout=300
    )
    assert res.returncode == 0, res.stderr
    return json.loads(res.stdout.strip().splitlines()[-1])


def test_a_copy_elsewhere_hits_the_cache_and_an_edit_misses_it(tmp_path: Path) -> None:
    package = Path(ppcrl.__file__).parent
    copies = []
    for name in ("a", "b"):
        dest = tmp_path / name / "ppcrl"
        shutil.copytree(package, dest, ignore=shutil.ignore_patterns("__pycache__"))
        copies.append(dest.parent)
    cache = tmp_path / "cache"
    assert _probe(copies[0], cache) == [0, 1]  # compiled
    assert _probe(copies[1], cache) == [1, 0]  # the copy elsewhere: loaded
    assert [p.name for p in cache.iterdir()] == ["ppcrl-core"]
    funnel = copies[1] / "ppcrl" / "core" / "funnel.py"  # not rbf.py: a callee's module
    funnel.write_text(funnel.read_text() + "\n# edited\n")
    assert _probe(copies[1], cache) == [0, 1]  # stale: compiled again
    assert _probe(copies[1], cache) == [1, 0]
    assert _probe(copies[0], cache) == [0, 1]  # the other sources: told apart by the stamp
