"""Export of limbsim models and trajectories to other simulators.

- :mod:`limbsim.export.mjcf`: MuJoCo's MJCF (:func:`~limbsim.export.mjcf.chain_to_mjcf`) and a
  passive-moment callback for MuJoCo (:func:`~limbsim.export.mjcf.mujoco_passive_callback`).
- :mod:`limbsim.export.osim`: OpenSim models (:func:`~limbsim.export.osim.chain_to_osim`).
- :mod:`limbsim.export.storage`: a run's trajectory as an OpenSim storage file
  (:func:`~limbsim.export.storage.write_sto`).
- :mod:`limbsim.export.cli_export`: the ``limbsim export`` command
  (:func:`~limbsim.export.cli_export.export_file`).

Writing a file needs only the standard library; running it needs the ``mujoco`` or ``opensim``
package. The names below are imported on first use, so that importing this package (as the
command line does) stays cheap.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from limbsim.export.cli_export import export_file
    from limbsim.export.mjcf import (
        PassiveElasticMoment,
        chain_to_mjcf,
        installed_passive_callback,
        mujoco_passive_callback,
    )
    from limbsim.export.osim import chain_to_osim
    from limbsim.export.storage import write_sto

_LAZY = {
    "PassiveElasticMoment": "limbsim.export.mjcf",
    "chain_to_mjcf": "limbsim.export.mjcf",
    "installed_passive_callback": "limbsim.export.mjcf",
    "mujoco_passive_callback": "limbsim.export.mjcf",
    "chain_to_osim": "limbsim.export.osim",
    "write_sto": "limbsim.export.storage",
    "export_file": "limbsim.export.cli_export",
}

__all__ = ["PassiveElasticMoment", "chain_to_mjcf", "chain_to_osim", "export_file",
           "installed_passive_callback", "mujoco_passive_callback", "write_sto"]


def __getattr__(name: str) -> Any:
    """Import the public names of the submodules on first access (PEP 562)."""
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value
