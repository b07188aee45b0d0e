"""Figures of the arm and the leg (and any chain of joints): angle and velocity of every joint,
and every moment term acting on it.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from limbsim.errors import InputError
from limbsim.model.chain import MODEL_JOINTS
from limbsim.views.style import (
    TIME_LABEL,
    TORQUE_TERMS,
    add_grid,
    add_legend,
    heading,
    label_axes,
    new_figure,
    plot_column,
)


def joints_of(cols: Mapping[str, Any], kind: str) -> tuple[str, ...]:
    """The joints of a ``kind`` (arm, leg) whose angle is among the columns, proximal first."""
    joints = tuple(j for j in MODEL_JOINTS[kind] if f"{j}_deg" in cols)
    if not joints:
        raise InputError("columns", ", ".join(list(cols)[:6]), f"joint angles of the {kind}")
    return joints


def joints_figure(cols: Mapping[str, np.ndarray], joints: Sequence[str], *,
                  title: str | None = None) -> Figure:
    """Angle and angular velocity of every joint, one row per joint (panels ``<joint>_angle``
    and ``<joint>_velocity``)."""
    t = cols["time_s"]
    fig = new_figure((12.0, 2.9 * len(joints) + 0.8))
    grid = fig.add_gridspec(len(joints), 2)
    first: Axes | None = None
    for i, joint in enumerate(joints):
        colour = f"C{i}"
        ax = fig.add_subplot(grid[i, 0], sharex=first)
        first = first or ax
        ax.set_gid(f"{joint}_angle")
        plot_column(ax, t, cols, f"{joint}_deg", f"{joint} angle", colour, 1.8)
        if f"{joint}_active_target_deg" in cols:
            plot_column(ax, t, cols, f"{joint}_active_target_deg", "PD target", "black", 1.0, style="--")
        label_axes(ax, f"{_joint_title(joint)} angle", f"{_angle_word(joint)} (deg)", TIME_LABEL)
        add_grid(ax)
        add_legend(ax)
        ax = fig.add_subplot(grid[i, 1], sharex=first)
        ax.set_gid(f"{joint}_velocity")
        plot_column(ax, t, cols, f"{joint}_vel_deg_s", f"{joint} angular velocity", colour, 1.8)
        label_axes(ax, f"{_joint_title(joint)} velocity", "Angular velocity (deg/s)", TIME_LABEL)
        add_grid(ax)
        add_legend(ax)
    fig.suptitle(heading("Joint angles and velocities", title), fontsize=13)
    return fig


def torques_figure(cols: Mapping[str, np.ndarray], joints: Sequence[str], *,
                   title: str | None = None) -> Figure:
    """Every moment term acting on every joint (panels ``<joint>_torques``), flexion positive."""
    t = cols["time_s"]
    fig = new_figure((12.0, 3.0 * len(joints) + 0.8))
    first: Axes | None = None
    for i, joint in enumerate(joints):
        ax = fig.add_subplot(len(joints), 1, i + 1, sharex=first)
        first = first or ax
        ax.set_gid(f"{joint}_torques")
        for suffix, label, colour, width in TORQUE_TERMS:
            name = f"{joint}_{suffix}"
            if name in cols:
                plot_column(ax, t, cols, name, label, colour, width)
        label_axes(ax, f"{_joint_title(joint)} moments", "Moment (N m)", TIME_LABEL)
        add_grid(ax)
        ax.legend(loc="center left", bbox_to_anchor=(1.01, 0.5), fontsize=8, frameon=False)
    fig.suptitle(heading("Joint moments (positive: towards flexion / dorsiflexion)", title),
                 fontsize=13)
    return fig

def _joint_title(joint: str) -> str:
    return joint.capitalize()


def _angle_word(joint: str) -> str:
    return "Dorsiflexion" if joint == "ankle" else "Flexion"
