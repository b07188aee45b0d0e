"""The figure of ``limbsim inverse``: per joint, the joint moment the motion needs and its
inertial, gravity and passive parts (N m) against time."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np

from limbsim.views.style import TIME_LABEL, add_grid, add_legend, heading, label_axes, new_figure


def inverse_figure(cols: Mapping[str, np.ndarray], joints: tuple[str, ...], path: Path,
                   title: str | None = None) -> Path:
    """One panel per joint of :func:`limbsim.analysis.inverse.inverse_dynamics`'s columns."""
    fig = new_figure((9.0, 2.6 + 2.4 * len(joints)))
    axes = np.atleast_1d(fig.subplots(len(joints), 1, sharex=True))
    t = cols["time_s"]
    for ax, joint in zip(axes, joints, strict=True):
        ax.plot(t, cols[f"{joint}_moment_n_m"], color="k", lw=1.8, label="joint moment")
        for part, colour in (("inertial", "tab:blue"), ("gravity", "tab:green"),
                             ("passive", "tab:orange")):
            values = cols[f"{joint}_{part}_n_m"]
            if np.any(values):
                # the passive part is subtracted: drawn as it enters the joint moment
                sign, name = (-1.0, "- passive") if part == "passive" else (1.0, part)
                ax.plot(t, sign * values, color=colour, lw=1.1, ls="--", label=name)
        label_axes(ax, f"{joint.capitalize()}: moment = inertial + gravity - passive",
                   "moment (N m)", TIME_LABEL if ax is axes[-1] else None)
        add_grid(ax)
        add_legend(ax)
    fig.suptitle(heading("Inverse dynamics", title))
    fig.savefig(path, dpi=110)
    return path


__all__ = ["inverse_figure"]
