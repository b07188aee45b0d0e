"""A sweep directory on disk: the manifest ``sweep.json`` (which sweep it holds, so that only the
same sweep resumes there), one Parquet part file per chunk written atomically, and reading the
rows back."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from limbsim.errors import InputError
from limbsim.sweep.plan import SweepPlan


def part_path(out_dir: str | os.PathLike[str], index: int) -> Path:
    """The Parquet file of chunk ``index``."""
    return Path(out_dir) / "runs" / f"part-{index:06d}.parquet"


def _write_atomic(table: Any, path: Path) -> None:
    """Write ``table`` to ``path`` through a temporary file in the same folder and os.replace."""
    import pyarrow.parquet as pq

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
    if manifest.exists():
        try:
            old = json.loads(manifest.read_text())
        except (OSError, json.JSONDecodeError):
            old = {}
        if old.get("digest") != plan.digest:
            raise InputError("--out", str(out_dir), "a new directory, or the directory of this "
                             "same sweep (to resume it)",
                             "it holds the results of a different spec; choose another --out "
                             "or delete it")
    (out_dir / "runs").mkdir(parents=True, exist_ok=True)
    if not manifest.exists():
        tmp = manifest.with_name(".sweep.json.tmp")
        tmp.write_text(json.dumps(info, indent=2) + "\n")
        os.replace(tmp, manifest)
    for stale in (out_dir / "runs").glob(".part-*.tmp-*"):
        stale.unlink(missing_ok=True)  # an interrupted write: its chunk is recomputed
    return [i for i in range(plan.n_chunks) if part_path(out_dir, i).exists()]


def _jsonable(obj: Any) -> Any:
    return json.loads(json.dumps(obj, default=str))


def read_sweep(out_dir: str | os.PathLike[str]) -> Any:
    """All finished rows of a sweep directory as one :class:`pyarrow.Table`, sorted by run."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    files = sorted((Path(out_dir) / "runs").glob("part-*.parquet"))
    if not files:
        raise InputError("out_dir", str(out_dir), "a sweep directory with runs/part-*.parquet")
    table = pa.concat_tables([pq.read_table(f) for f in files])
    return table.sort_by("run")
