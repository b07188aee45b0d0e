"""A sweep's chunks as tasks of a dask.distributed cluster; the rows come back to this process,
which alone writes them (so a task rerun after a lost worker writes nothing twice)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from limbsim._extras import require
from limbsim.errors import InputError, LimbsimError
from limbsim.progress import Progress
from limbsim.sweep.compute import compute_chunk
from limbsim.sweep.plan import SweepPlan


def _run_dask(plan: SweepPlan, pending: list[int], scheduler: str | None, client: Any,
              bar: Progress, finished: Callable[[int, Any], None]) -> None:
    """Each pending chunk as a task of a dask.distributed cluster; results written here."""
    require("distributed", "a sweep on a dask cluster")
    from distributed import Client, as_completed

    own = client is None
    if own:
        try:
            client = Client(scheduler, timeout="30s")
        except (OSError, TimeoutError) as exc:
            raise InputError("--scheduler", scheduler, "the address of a running "
                             "dask.distributed scheduler, e.g. tcp://10.0.0.5:8786",
                             str(exc)) from None
    try:
        token = plan.digest[:16]
        futures = {client.submit(compute_chunk, plan, i, key=f"limbsim-sweep-{token}-{i:06d}",
                                 retries=2): i for i in pending}
        for fut in as_completed(list(futures)):
            index = futures[fut]
            try:
                table = fut.result()
            except Exception as exc:  # a chunk that failed on every try: keep the others
                raise LimbsimError(f"chunk {index} failed on the cluster: {exc!r}; finished "
                                   "chunks are kept, run the sweep again to resume") from exc
            finished(index, table)
            bar.update(table.num_rows)
            fut.release()
    finally:
        if own:
            client.close()
