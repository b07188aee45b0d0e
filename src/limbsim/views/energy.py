"""The energy figure of a run: the energy account, term by term, and the drift of its total."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from matplotlib.figure import Figure

from limbsim.physics.terms import ENERGY
from limbsim.views.style import TIME_LABEL, add_grid, heading, label_axes, new_figure, plot_column

#: Energy-account columns: name, legend label, colour.
#: Colours of the energy columns, in the order of limbsim.physics.terms.ENERGY.
_ENERGY_COLOURS = ("tab:blue", "tab:orange", "tab:purple", "tab:brown", "tab:red", "tab:pink",
                   "teal", "tab:olive", "tab:cyan", "tab:gray")
#: The energy account's columns: name, legend label, colour (the registry's, the total black).
ENERGY_TERMS = tuple((name, label, "black" if name == "total_energy_j"
                      else _ENERGY_COLOURS[k % len(_ENERGY_COLOURS)])
                     for k, (name, label) in enumerate(ENERGY))


def energy_figure(cols: Mapping[str, np.ndarray], *, title: str | None = None) -> Figure:
    """The energy account (panel ``energy``; work terms that stay zero are left out) and the
    drift of its total (panel ``energy_drift``), which is zero for an exact solution."""
    t = cols["time_s"]
    fig = new_figure((12.0, 7.5))
    ax = fig.add_subplot(2, 1, 1)
    ax.set_gid("energy")
    for name, label, colour in ENERGY_TERMS:
        if name in cols and not (name.endswith("_work_j") and not np.any(cols[name])):
            plot_column(ax, t, cols, name, label, colour, 2.0 if name == "total_energy_j" else 1.4)
    label_axes(ax, "Energy account", "Energy (J)", TIME_LABEL)
    add_grid(ax)
    ax.legend(loc="center left", bbox_to_anchor=(1.01, 0.5), fontsize=8, frameon=False)
    ax2 = fig.add_subplot(2, 1, 2, sharex=ax)
    ax2.set_gid("energy_drift")
    total = cols["total_energy_j"]
    drift = total - total[0]
    ax2.plot(t, drift, color="black", lw=1.4, gid="total_energy_j-drift",
             label=f"total - initial (max |drift| {np.nanmax(np.abs(drift)):.3g} J)")
    label_axes(ax2, "Energy-account drift (integration error)", "Energy (J)", TIME_LABEL)
    add_grid(ax2)
    ax2.legend(loc="center left", bbox_to_anchor=(1.01, 0.5), fontsize=8, frameon=False)
    fig.suptitle(heading("Energy: T + V + U + dissipated - work done on the limb = constant",
                         title), fontsize=13)
    return fig
