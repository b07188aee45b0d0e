"""What a run leaves on disk: trajectory, summary, analysis and figures, in one place.

    DIR/trajectory.csv   time_s, <joint>_deg, <joint>_vel_deg_s, then every signal (units in names)
    DIR/summary.json     the scenario as run, status, solver statistics, final state, energy
                         account, settle time, pendulum metrics (passive knee runs)
    DIR/*.png            the figures (skipped with figures=False)
    DIR/animation.gif    on request

The CLI, the demo, the GUI and sweeps all write through :func:`write_run`, so a diverged run is
written exactly like a finished one (its summary says where it stopped).

A run folder is written atomically. Everything goes first into a staging folder beside it
(``.DIR.partial-<pid>``), then each file is moved into ``DIR`` (an atomic rename), with
``summary.json`` last. ``summary.json`` lists the run's files (``files``) with the SHA-256 of each
(``checksums``), so a run killed before its files are moved leaves the previous run complete, and
one killed while they are moved leaves a folder whose files disagree with its summary, which
:func:`check_run_folder` (and so ``limbsim plot``) refuses. Of an earlier run in the folder, only
the files its summary lists *and* whose checksums still match are removed when this run does not
write them again: files limbsim did not write itself (or that were changed since) are never
touched, whatever a ``summary.json`` says.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from limbsim.errors import InputError
from limbsim.sim.result import Result


def is_pendulum_run(result: Result) -> bool:
    """A seated-knee run without a muscle: the pendulum test, whose metrics are computed."""
    return result.joints == ("knee",) and "muscle_work_j" not in result.columns


def analyse(result: Result) -> Any:
    """Add the pendulum metrics of a passive knee run to ``result.extra['pendulum']`` (a dict)
    and return them (a :class:`limbsim.analysis.pendulum.PendulumMetrics`), or None for other runs."""
    if not is_pendulum_run(result):
        return None
    if result.t.shape[0] < 10:  # say why there are no metrics (a huge save_every)
        result.extra["pendulum"] = {"error": f"only {result.t.shape[0]} saved samples: too few "
                                             "for the pendulum metrics (lower "
                                             "simulation.save_every)"}
        return None
    from limbsim.analysis.pendulum import pendulum_metrics
    from limbsim.errors import InputError

    try:
        metrics = pendulum_metrics(result.t, result["knee_deg"])
    except InputError as exc:  # e.g. a run too short to swing: say so, keep everything else
        result.extra["pendulum"] = {"error": str(exc)}
        return None
    result.extra["pendulum"] = metrics.to_dict()
    return metrics


def write_run(result: Result, out_dir: str | Path, *, figures: bool = True,
              formats: Sequence[str] = ("png",), animate: str | None = None, fps: int = 30,
              more: Sequence[tuple[str, Callable[[Path], Any]]] = (),
              progress: bool = False) -> list[Path]:
    """Write ``result`` into ``out_dir`` (created), atomically as the module docstring says;
    returns the files written. ``more``: (file name, writer of that path) of files that belong
    to the run (``limbsim optimize``'s controls and history), staged and listed with the others;
    ``progress`` shows the animation's frames on stderr.
    A failing figure or animation loses nothing: the files staged so far are published with the
    summary, then the error is raised."""
    if not str(out_dir):
        raise InputError("--out", "", "a folder name", "the run needs a folder of its own")
    out_dir = Path(out_dir)
    metrics = analyse(result)
    stage = _stage(out_dir)
    names: list[str] = []
    try:
        result.write_csv(stage / "trajectory.csv")
        names.append("trajectory.csv")
        if "sto" in formats:
            from limbsim.io.export.storage import write_sto

            names.append(write_sto(result, stage / "trajectory.sto").name)
        for name, write in more:
            write(stage / name)
            names.append(name)
        image_formats = [f for f in formats if f not in ("csv", "sto")]
        model: dict[str, Any] = result.extra["model"]
        if figures and image_formats:
            from limbsim.views.draw import write_result_figures

            # titled with the scenario and subject, the muscle's own curves: as `limbsim plot`
            names += [p.name for p in write_result_figures(
                result, stage, formats=tuple(image_formats), pendulum=metrics)]
        if animate:
            from limbsim.views.animation import animate as make_animation

            names.append(make_animation(result.columns, model, stage / f"animation.{animate}",
                                        fmt=animate, fps=fps, progress=progress).name)
    finally:
        _publish(result, stage, out_dir, names)
    return [out_dir / name for name in [*names[:1], "summary.json", *names[1:]]]


def check_run_folder(out_dir: str | Path) -> None:
    """Raise :class:`~limbsim.errors.InputError` if the files of run folder ``out_dir`` are not
    the ones its ``summary.json`` lists (a run killed while its files were being moved in, or a
    file changed since). A folder without checksums (written before they existed) passes."""
    out_dir = Path(out_dir)
    for name, same in _checked_files(out_dir).items():
        if not same:
            raise InputError("run folder", str(out_dir), "a folder whose files are one run's",
                             f"{name} is not the file summary.json lists (a run stopped while "
                             "writing, or the file was changed): run it again")


def _stage(out_dir: Path) -> Path:
    """A new, empty staging folder beside ``out_dir`` (stale ones of dead processes removed)."""
    out_dir = out_dir.resolve()
    parent = out_dir.parent
    parent.mkdir(parents=True, exist_ok=True)
    for old in parent.glob(f".{out_dir.name}.partial-*"):
        pid = old.name.rsplit("-", 1)[1]
        if pid.isdigit() and not _alive(int(pid)):
            shutil.rmtree(old, ignore_errors=True)
    stage = parent / f".{out_dir.name}.partial-{os.getpid()}"
    shutil.rmtree(stage, ignore_errors=True)
    stage.mkdir()
    return stage


def _publish(result: Result, stage: Path, out_dir: Path, names: list[str]) -> None:
    """Write the summary (with the checksums of ``names``) into ``stage``, move every file into
    ``out_dir``, the summary last, and remove the earlier run's verified files this run lacks."""
    try:
        earlier = _verified_files(out_dir)
        result.extra["files"] = [*names[:1], "summary.json", *names[1:]]
        result.extra["checksums"] = {name: _sha256(stage / name) for name in names}
        result.write_summary(stage)
        out_dir.mkdir(parents=True, exist_ok=True)
        for name in [*names, "summary.json"]:
            os.replace(stage / name, out_dir / name)
        for name in earlier - set(result.extra["files"]):
            (out_dir / name).unlink(missing_ok=True)
    finally:
        shutil.rmtree(stage, ignore_errors=True)


def _summary_of(out_dir: Path) -> dict[str, Any]:
    try:
        summary = json.loads((out_dir / "summary.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
    return summary if isinstance(summary, dict) else {}


def _checked_files(out_dir: Path) -> dict[str, bool]:
    """Each file the checksums of ``out_dir/summary.json`` list, and whether it is there with
    that checksum (never for a name that is not a plain file name inside the folder): empty
    without a readable summary."""
    listed = _summary_of(out_dir).get("checksums")
    if not isinstance(listed, dict):
        return {}
    out = {}
    for name, digest in listed.items():
        plain = isinstance(name, str) and name == Path(name).name and name not in ("", ".", "..")
        path = out_dir / str(name)
        out[str(name)] = plain and path.is_file() and _sha256(path) == digest
    return out


def _verified_files(out_dir: Path) -> set[str]:
    """The files of the earlier run in ``out_dir`` that limbsim wrote and nobody changed since
    (with its summary, when there are any)."""
    same = {name for name, ok in _checked_files(out_dir).items() if ok}
    return same | {"summary.json"} if same else same


def _sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with path.open("rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True
