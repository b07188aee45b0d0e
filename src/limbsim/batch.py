"""Deprecated path of :mod:`limbsim.sim.batch` (kept for a deprecation period): use
``limbsim.Batch`` or ``from limbsim.sim.batch import Batch``."""

import warnings

from limbsim.sim.batch import Batch, BatchResult, batch_torques

warnings.warn("limbsim.batch moved to limbsim.sim.batch; use limbsim.Batch",
              DeprecationWarning, stacklevel=2)

__all__ = ["Batch", "BatchResult", "batch_torques"]
