"""What a run leaves on disk: trajectory, summary, analysis and figures, in one place.

    DIR/trajectory.csv   time_s, <joint>_deg, <joint>_vel_deg_s, then every signal (units in names)
    DIR/summary.json     the scenario as run, status, solver statistics, final state, energy
                         account, settle time, pendulum metrics (passive knee runs)
    DIR/*.png            the figures (skipped with figures=False)
    DIR/animation.gif    on request

The CLI, the demo, the GUI and sweeps all write through :func:`write_run`, so a diverged run is
written exactly like a finished one (its summary says where it stopped).

``summary.json`` lists the run's files (``files``). A run into a directory that holds an earlier
run removes the files that run listed and this one does not write (its figures, when this run
has ``--no-figures``; a pendulum figure, when this run is no pendulum test), so that a directory
never shows two runs' outputs mixed. No other file is touched.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from limbsim.sim.result import Result


def is_pendulum_run(result: Result) -> bool:
    """A seated-knee run without a muscle: the pendulum test, whose metrics are computed."""
    return result.joints == ("knee",) and "activation_a" not in result.columns


def analyse(result: Result) -> Any:
    """Add the pendulum metrics of a passive knee run to ``result.extra['pendulum']`` (a dict)
    and return them (a :class:`limbsim.analysis.pendulum.PendulumMetrics`), or None for other runs."""
    if not is_pendulum_run(result) or result.t.shape[0] < 10:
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
              formats: Sequence[str] = ("png",), animate: str | None = None, fps: int = 30
              ) -> list[Path]:
    """Write ``result`` into ``out_dir`` (created); returns the files written."""
    out_dir = Path(out_dir)
    earlier = _listed_files(out_dir)
    metrics = analyse(result)
    result.write(out_dir)  # the data first: a failing figure loses nothing
    written = [out_dir / "trajectory.csv", out_dir / "summary.json"]
    if "sto" in formats:
        from limbsim.io.export.storage import write_sto

        written.append(write_sto(result, out_dir / "trajectory.sto"))
    image_formats = [f for f in formats if f not in ("csv", "sto")]
    model: dict[str, Any] = result.extra["model"]
    if figures and image_formats:
        from limbsim.views.draw import write_result_figures

        # titled with the scenario and subject, the muscle's own curves: as `limbsim plot` draws
        written += write_result_figures(result, out_dir, formats=tuple(image_formats),
                                        pendulum=metrics)
    if animate:
        from limbsim.views.animation import animate as make_animation

        written.append(make_animation(result.columns, model, out_dir / f"animation.{animate}",
                                      fmt=animate, fps=fps))
    result.extra["files"] = [p.name for p in written]
    result.write_summary(out_dir)
    for name in earlier - set(result.extra["files"]):
        (out_dir / name).unlink(missing_ok=True)
    return written


def _listed_files(out_dir: Path) -> set[str]:
    """The files an earlier run listed in ``out_dir/summary.json`` (plain names inside
    ``out_dir`` only; none if there is no readable summary)."""
    try:
        files = json.loads((out_dir / "summary.json").read_text()).get("files", [])
    except (OSError, ValueError, AttributeError):
        return set()
    return {f for f in files if isinstance(f, str) and f == Path(f).name and f not in ("", ".", "..")}
