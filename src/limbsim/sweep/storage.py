"""A sweep directory on disk: the manifest ``sweep.json`` (which sweep it holds, so that only the
same sweep resumes there), one Parquet part file per chunk written atomically, and reading the
rows back.

Every part carries in its Parquet metadata the digest of the sweep it belongs to, its chunk and
its row count. A resume trusts no file name: it keeps a part only if its footer reads, its
digest is this sweep's, and its rows and columns are the chunk's; a truncated or otherwise
broken part is computed again, and a part of another sweep is refused (with or without
``sweep.json``), never adopted."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from limbsim._extras import require
from limbsim.errors import InputError
from limbsim.sweep.plan import SweepPlan


def part_path(out_dir: str | os.PathLike[str], index: int) -> Path:
    """The Parquet file of chunk ``index``."""
    return Path(out_dir) / "runs" / f"part-{index:06d}.parquet"


#: Keys of a part's Parquet metadata.
DIGEST, CHUNK, ROWS = b"limbsim.sweep.digest", b"limbsim.sweep.chunk", b"limbsim.sweep.rows"


def _write_atomic(table: Any, path: Path, plan: SweepPlan, index: int) -> None:
    """Write chunk ``index`` of ``plan`` to ``path`` (with the sweep's digest, the chunk and its
    row count in the metadata) through a temporary file in the same folder and os.replace."""
    import pyarrow.parquet as pq

    table = table.replace_schema_metadata({
        **(table.schema.metadata or {}), DIGEST: plan.digest.encode(),
        CHUNK: str(index).encode(), ROWS: str(table.num_rows).encode()})
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    with open(tmp, "wb") as fh:
        pq.write_table(table, fh)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def _prepare(plan: SweepPlan, out_dir: Path) -> list[int]:
    """Create or check ``out_dir``; return the chunks already finished there."""
    manifest = out_dir / "sweep.json"
    info = {"digest": plan.digest, "n_runs": plan.n_runs, "n_chunks": plan.n_chunks,
            "chunk_size": plan.chunk_size, "columns": plan.schema().names,
            "spec": _jsonable(plan.spec), "base_scenario": _jsonable(plan.base)}
    readable = True
    if manifest.exists():
        try:
            old = json.loads(manifest.read_text())
        except (OSError, json.JSONDecodeError):
            old, readable = {}, False  # the parts say which sweep they hold (below)
        if readable and (not isinstance(old, dict) or old.get("digest") != plan.digest):
            raise InputError("--out", str(out_dir), "a new directory, or the directory of this "
                             "same sweep (to resume it)",
                             "it holds the results of a different spec; choose another --out "
                             "or delete it")
    (out_dir / "runs").mkdir(parents=True, exist_ok=True)
    for stale in (out_dir / "runs").glob(".part-*.tmp-*"):
        stale.unlink(missing_ok=True)  # an interrupted write: its chunk is recomputed
    done = [i for i in range(plan.n_chunks) if _part_is_done(plan, out_dir, i)]
    if not manifest.exists() or not readable:
        tmp = manifest.with_name(".sweep.json.tmp")
        tmp.write_text(json.dumps(info, indent=2) + "\n")
        os.replace(tmp, manifest)
    return done


def _part_is_done(plan: SweepPlan, out_dir: Path, index: int) -> bool:
    """Whether chunk ``index``'s part is there and whole; a broken one is removed (it is
    computed again). A part of another sweep is an error: its results are not adopted."""
    import pyarrow.parquet as pq

    path = part_path(out_dir, index)
    if not path.exists():
        return False
    try:
        meta = pq.read_schema(path).metadata or {}
        rows = pq.read_metadata(path).num_rows
        names = pq.read_schema(path).names
    except (OSError, ValueError):  # a truncated file (no footer): computed again
        path.unlink()
        return False
    if meta.get(DIGEST) != plan.digest.encode():
        raise InputError("--out", str(out_dir), "a new directory, or the directory of this "
                         "same sweep (to resume it)",
                         f"{path.name} holds the results of a different spec (or of a limbsim "
                         "that did not mark its parts); choose another --out or delete it")
    lo, hi = plan.chunk_range(index)
    if rows != hi - lo or meta.get(ROWS) != str(rows).encode() or names != plan.schema().names:
        path.unlink()  # not the whole chunk: computed again
        return False
    return True


def _jsonable(obj: Any) -> Any:
    return json.loads(json.dumps(obj, default=str))


def read_sweep(out_dir: str | os.PathLike[str]) -> Any:
    """All finished rows of a sweep directory as one :class:`pyarrow.Table`, sorted by run."""
    require("pyarrow", "read_sweep")
    import pyarrow as pa
    import pyarrow.parquet as pq

    files = sorted((Path(out_dir) / "runs").glob("part-*.parquet"))
    if not files:
        raise InputError("out_dir", str(out_dir), "a sweep directory with runs/part-*.parquet")
    table = pa.concat_tables([pq.read_table(f) for f in files])
    return table.sort_by("run")
