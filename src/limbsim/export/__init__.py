"""Export of limbsim models to other simulators.

- :mod:`limbsim.export.mjcf`: MuJoCo's MJCF (:func:`~limbsim.export.mjcf.chain_to_mjcf`) and a
  passive-moment callback for MuJoCo (:func:`~limbsim.export.mjcf.mujoco_passive_callback`).

Writing a file needs only the standard library; running it needs the ``mujoco`` package.
"""

from limbsim.export.mjcf import (
    PassiveElasticMoment,
    chain_to_mjcf,
    installed_passive_callback,
    mujoco_passive_callback,
)

__all__ = ["PassiveElasticMoment", "chain_to_mjcf", "installed_passive_callback",
           "mujoco_passive_callback"]
