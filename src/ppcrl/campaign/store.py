"""The campaign directory: manifest, one Parquet file per finished chunk, combined results.

Every file is written to a temporary name in the same directory, flushed and fsynced, then
moved into place with ``os.replace`` (atomic), so a chunk file either exists complete or
not at all, whenever the process dies.
"""

import json
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from ppcrl import atomic
from ppcrl.errors import ScenarioError

MANIFEST = "manifest.json"
CHUNKS = "chunks"
RESULTS = "results.parquet"


def chunk_path(out: Path, chunk: int) -> Path:
    return out / CHUNKS / f"chunk-{chunk:06d}.parquet"


def write_bytes_atomic(path: Path, data: bytes) -> None:
    atomic.write_bytes(path, data)


def write_text_atomic(path: Path, text: str) -> None:
    atomic.write_text(path, text)


def write_table_atomic(path: Path, table: pa.Table) -> None:
    atomic.write_with(path, lambda tmp: pq.write_table(table, tmp))


def clean_temporaries(out: Path) -> None:
    """Remove temporary files a killed process may have left (never a finished chunk)."""
    for folder in (out, out / CHUNKS):
        if folder.is_dir():
            for p in folder.glob(".*.tmp"):
                p.unlink(missing_ok=True)


def finished_chunks(out: Path, expected_rows: dict[int, int]) -> set[int]:
    """Chunks whose file exists with the expected number of rows."""
    done = set()
    for chunk, rows in expected_rows.items():
        path = chunk_path(out, chunk)
        if not path.is_file():
            continue
        try:
            if pq.read_metadata(path).num_rows == rows:
                done.add(chunk)
        except (OSError, pa.ArrowException):
            continue
    return done


def open_directory(out: Path, manifest: dict[str, Any], resume: bool) -> None:
    """Create or check DIR: a new campaign needs an empty one, a resumed one the same spec."""
    path = out / MANIFEST
    if path.is_file():
        if not resume:
            raise ScenarioError(
                "--out",
                f"{out} already holds a campaign; pass --resume to "
                "continue it or choose another directory",
            )
        try:
            old = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            old = {}
        if old.get("digest") != manifest["digest"]:
            raise ScenarioError(
                "--resume",
                f"{out} holds a different campaign (its spec or "
                "base scenario changed); use another --out",
            )
        clean_temporaries(out)
        return
    if (out / CHUNKS).is_dir() and any((out / CHUNKS).glob("chunk-*.parquet")):
        raise ScenarioError(
            "--out", f"{out} holds chunk files but no {MANIFEST}; choose another directory"
        )
    out.mkdir(parents=True, exist_ok=True)
    clean_temporaries(out)
    write_text_atomic(path, json.dumps(manifest, indent=2, sort_keys=True, default=str))


def combine(out: Path, chunks: int) -> pa.Table:
    """Concatenate the chunk files in chunk order into DIR/results.parquet."""
    tables = [
        pq.read_table(chunk_path(out, c)) for c in range(chunks) if chunk_path(out, c).is_file()
    ]
    table = pa.concat_tables(tables) if tables else pa.table({})
    write_table_atomic(out / RESULTS, table)
    return table
