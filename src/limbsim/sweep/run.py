"""Running a sweep: the chunks not yet on disk computed in this process or on a dask cluster,
each written as it finishes, with a progress bar; and the ``limbsim sweep`` command."""

from __future__ import annotations

import math
import os
import sys
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from limbsim._extras import require
from limbsim.errors import InputError
from limbsim.progress import Progress
from limbsim.sweep.cluster import _run_dask
from limbsim.sweep.compute import compute_chunk
from limbsim.sweep.plan import SweepPlan
from limbsim.sweep.spec import load_spec
from limbsim.sweep.storage import _prepare, _write_atomic, part_path


@dataclass
class SweepReport:
    """What :func:`run_sweep` did.

    Attributes
    ----------
    out_dir
        The output directory.
    n_runs, n_chunks
        Size of the sweep.
    computed, skipped
        Chunk indices computed now, and found finished on disk (a resumed sweep).
    wall_time_s
        Time of this call.
    notes
        :meth:`SweepPlan.describe`.
    """

    out_dir: Path
    n_runs: int
    n_chunks: int
    computed: list[int]
    skipped: list[int]
    wall_time_s: float
    notes: list[str]

    @property
    def runs_per_s(self) -> float:
        """Runs computed per second in this call."""
        return self.computed_runs / self.wall_time_s if self.wall_time_s > 0 else math.inf

    computed_runs: int = 0


def run_sweep(spec: str | os.PathLike[str] | Mapping[str, Any] | SweepPlan,
              out_dir: str | os.PathLike[str], *, workers: int | None = None,
              scheduler: str | None = None, client: Any = None, progress: bool | None = None,
              on_chunk: Callable[[int, Path], None] | None = None,
              log: Callable[[str], None] | None = None) -> SweepReport:
    """Run (or resume) a sweep; every chunk's rows go to ``out_dir/runs/part-NNNNNN.parquet``.

    Parameters
    ----------
    spec
        A spec path, a parsed spec, or a :class:`SweepPlan`.
    out_dir
        Output directory (created). If it holds this same sweep, finished chunks are kept and
        only the others are computed; a different sweep there is an error.
    workers
        In-process: cores of the batch kernel (default all).
    scheduler, client
        A dask.distributed scheduler address (``tcp://HOST:PORT``) or a connected
        ``distributed.Client``: each chunk is one task of the cluster, returned to this process,
        which writes it. A worker lost mid-task has its chunk rerun by dask elsewhere; since only
        this process writes, every row is written exactly once.
    progress
        Draw a progress bar on stderr (default: when stderr is a terminal).
    on_chunk
        Called with (chunk index, file) after each chunk file is written.
    log
        Where the plan's notes go (default: stderr when the progress bar is on).
    """
    require("pyarrow", "limbsim sweep")
    start = time.perf_counter()
    plan = spec if isinstance(spec, SweepPlan) else load_spec(spec)
    if workers is not None and (not isinstance(workers, int) or workers < 1):
        raise InputError("--workers", workers, "an integer >= 1")
    if workers is not None and (scheduler is not None or client is not None):
        raise InputError("--workers", workers, "either --workers (in-process) or --scheduler")
    out = Path(out_dir)
    done = _prepare(plan, out)
    pending = [i for i in range(plan.n_chunks) if i not in set(done)]
    if progress is None:
        progress = sys.stderr.isatty()
    notes = plan.describe()
    emit = log or ((lambda s: print(s, file=sys.stderr)) if progress else None)
    if emit:
        for line in notes:
            emit(line)
        if done:
            emit(f"resuming: {len(done)} of {plan.n_chunks} chunk(s) already in {out}")
    already = sum(plan.chunk_range(i)[1] - plan.chunk_range(i)[0] for i in done)
    bar = Progress(plan.n_runs, "sweep", already=already, enabled=bool(progress))
    computed: list[int] = []
    new_runs = 0

    def finished(index: int, table: Any) -> None:
        nonlocal new_runs
        path = part_path(out, index)
        _write_atomic(table, path, plan, index)
        computed.append(index)
        new_runs += table.num_rows
        if on_chunk:
            on_chunk(index, path)

    try:
        if scheduler is None and client is None:
            for index in pending:
                table = compute_chunk(plan, index, threads=workers, on_runs=bar.update)
                finished(index, table)
        else:
            _run_dask(plan, pending, scheduler, client, bar, finished)
    finally:
        bar.close()
    return SweepReport(out_dir=out, n_runs=plan.n_runs, n_chunks=plan.n_chunks,
                       computed=computed, skipped=done, wall_time_s=time.perf_counter() - start,
                       notes=notes, computed_runs=new_runs)


def cli_run(args: Any) -> int:
    """``limbsim sweep SPEC.toml --out DIR [--workers N | --scheduler ADDR]``."""
    if args.workers is not None and args.scheduler is not None:
        raise InputError("--workers", args.workers, "either --workers or --scheduler, not both")
    report = run_sweep(args.spec, args.out, workers=args.workers, scheduler=args.scheduler,
                       progress=not getattr(args, "no_progress", False),
                       log=lambda s: print(s, file=sys.stderr))
    rate = report.runs_per_s
    print(f"{report.computed_runs:,} runs in {len(report.computed)} chunk(s) computed in "
          f"{report.wall_time_s:.1f} s ({rate:,.0f} runs/s); {len(report.skipped)} chunk(s) "
          "were already done")
    print(f"wrote {report.out_dir / 'runs'} ({report.n_chunks} Parquet file(s), "
          f"{report.n_runs:,} rows) and {report.out_dir / 'sweep.json'}")
    return 0
