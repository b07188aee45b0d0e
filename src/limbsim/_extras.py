"""Optional dependencies: the features that need them, and the error that names the extra.

The core install (``pip install limbsim``) simulates, analyses, fits, draws and exports. The other
features need packages of their own, installed by an extra (``pip install 'limbsim[app]'``;
``make setup`` installs all of them from the lock):

========== ==================================== ==============================================
extra      packages                             features
========== ==================================== ==============================================
app        fastapi, uvicorn, plotly             ``limbsim gui`` (the browser app)
sweep      pyarrow, distributed                 ``limbsim sweep``, :mod:`limbsim.sweep`
symbolic   sympy                                ``limbsim model --verify``, the derivations
peers      opensim, mujoco                      ``limbsim import``, the validation peers
notebook   pandas, xarray                       ``Result.to_pandas()``, ``Result.to_xarray()``
c3d        ezc3d                                reading ``.c3d`` motion files
docs       mkdocs, mkdocs-material, mkdocstrings ``make docs``
========== ==================================== ==============================================
"""

from __future__ import annotations

import importlib
from types import ModuleType

from limbsim.errors import LimbsimError

#: The extra that installs each optional top-level package.
EXTRA_OF = {"fastapi": "app", "uvicorn": "app", "plotly": "app", "pyarrow": "sweep",
            "distributed": "sweep", "sympy": "symbolic", "opensim": "peers", "mujoco": "peers",
            "pandas": "notebook", "xarray": "notebook", "ezc3d": "c3d"}


class MissingExtra(LimbsimError, ImportError):
    """A feature's optional package is not installed; the message names the extra."""


def require(module: str, feature: str) -> ModuleType:
    """Import ``module`` (a top-level package of :data:`EXTRA_OF`, or a submodule of one) for
    ``feature``, or raise :class:`MissingExtra` saying which extra installs it."""
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        top = module.partition(".")[0]
        if exc.name is not None and exc.name.partition(".")[0] != top:
            raise  # the package is there; something it needs is broken
        extra = EXTRA_OF[top]
        raise MissingExtra(f"{feature} needs the '{top}' package, which is not installed: "
                           f"pip install 'limbsim[{extra}]' (or 'limbsim[all]')") from None
