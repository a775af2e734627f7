"""The campaign directory: manifest, one Parquet file per finished chunk, combined results.

Every file is written to a temporary name in the same directory, flushed and fsynced, then
moved into place with ``os.replace`` (atomic), so a chunk file either exists complete or
not at all, whenever the process dies. Each chunk file carries, in its Parquet metadata, a
digest of (campaign digest, chunk index, rows): on resume a chunk is trusted only when the
digest checks out, so a corrupt file, a chunk copied from another index or another
campaign is run again. Only files ppcrl names (the manifest, chunks, results, summaries and
their temporaries) are ever replaced or removed.
"""

import hashlib
import json
import re
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from ppcrl.campaign.plan import Plan

import pyarrow as pa
import pyarrow.parquet as pq

from ppcrl import atomic
from ppcrl.errors import ScenarioError

MANIFEST = "manifest.json"
CHUNKS = "chunks"
RESULTS = "results.parquet"
DIGEST_KEY = b"ppcrl.chunk"
#: the temporaries `ppcrl.atomic` makes for the files above (`.<name>.<8 hex>.tmp`)
OUR_TEMPORARY = re.compile(
    r"^\.(chunk-\d{6}\.parquet|manifest\.json|results\.parquet|summary\.(md|json))"
    r"\.[0-9a-f]{8}\.tmp$"
)


def chunk_path(out: Path, chunk: int) -> Path:
    return out / CHUNKS / f"chunk-{chunk:06d}.parquet"


def write_bytes_atomic(path: Path, data: bytes) -> None:
    atomic.write_bytes(path, data)


def write_text_atomic(path: Path, text: str) -> None:
    atomic.write_text(path, text)


def write_table_atomic(path: Path, table: pa.Table) -> None:
    atomic.write_with(path, lambda tmp: pq.write_table(table, tmp))


def clean_temporaries(out: Path) -> None:
    """Remove the temporaries of ppcrl's own files a killed process may have left."""
    for folder in (out, out / CHUNKS):
        if folder.is_dir():
            for p in folder.glob(".*.tmp"):
                if OUR_TEMPORARY.match(p.name) and p.is_file():
                    p.unlink(missing_ok=True)


def _rows_digest(campaign: str, chunk: int, table: pa.Table) -> str:
    """sha256 of the campaign's digest, the chunk index and the rows' values, column by
    column (values, not bytes: the same rows read back from Parquet give the same digest)."""
    h = hashlib.sha256(f"{campaign}:{chunk}:{table.num_rows}".encode())
    for name in table.column_names:
        values = table.column(name).to_pylist()
        h.update(json.dumps([name, values]).encode())
    return h.hexdigest()


def write_chunk(out: Path, plan: "Plan", chunk: int, table: pa.Table) -> None:
    """Write one finished chunk atomically, its digest in the file's metadata."""
    meta = {
        DIGEST_KEY: json.dumps(
            {
                "campaign": plan.digest,
                "chunk": chunk,
                "rows": _rows_digest(plan.digest, chunk, table),
            }
        ).encode()
    }
    write_table_atomic(chunk_path(out, chunk), table.replace_schema_metadata(meta))


def _check_chunk(path: Path, campaign: str, chunk: int, rows: int) -> str | None:
    """None if the file is this chunk of this campaign, complete; else why it is not."""
    try:
        table = pq.read_table(path)
    except (OSError, pa.ArrowException) as err:
        return f"its file cannot be read ({type(err).__name__})"
    raw = (table.schema.metadata or {}).get(DIGEST_KEY)
    try:
        meta = json.loads(raw) if raw else {}
    except ValueError:
        meta = {}
    if meta.get("campaign") != campaign:
        return "its file belongs to another campaign"
    if meta.get("chunk") != chunk:
        return f"its file holds chunk {meta.get('chunk')}"
    if table.num_rows != rows or meta.get("rows") != _rows_digest(campaign, chunk, table):
        return "its rows do not match their digest"
    return None


def finished_chunks(
    out: Path, plan: "Plan", expected_rows: dict[int, int]
) -> tuple[set[int], dict[int, str]]:
    """(chunks whose file checks out, {chunk: why its file does not}).

    A path that is there but not a file (a folder, say) is the user's: ScenarioError."""
    done: set[int] = set()
    redo: dict[int, str] = {}
    for chunk, rows in expected_rows.items():
        path = chunk_path(out, chunk)
        if path.exists() and not path.is_file():
            raise ScenarioError("--out", f"{path} is not a chunk file; move it away and resume")
        if not path.is_file():
            continue
        why = _check_chunk(path, plan.digest, chunk, rows)
        if why is None:
            done.add(chunk)
        else:
            redo[chunk] = why
    return done, redo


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
    if out.is_symlink() or (out.exists() and not out.is_dir()):
        raise ScenarioError("--out", f"{out} is not a folder (or is a symbolic link)")
    if out.is_dir() and any(out.iterdir()):
        raise ScenarioError(
            "--out",
            f"{out} holds files but no campaign ({MANIFEST}); give a new or empty folder",
        )
    out.mkdir(parents=True, exist_ok=True)
    clean_temporaries(out)
    write_text_atomic(path, json.dumps(manifest, indent=2, sort_keys=True, default=str))


def combine(out: Path, chunks: list[int], schema: pa.Schema) -> pa.Table:
    """Concatenate the given (finished) chunks' files in chunk order into results.parquet
    (an empty table of the campaign's schema when none finished)."""
    tables = [
        pq.read_table(chunk_path(out, c)).replace_schema_metadata(None) for c in sorted(chunks)
    ]
    table = pa.concat_tables(tables) if tables else schema.empty_table()
    write_table_atomic(out / RESULTS, table)
    return table
