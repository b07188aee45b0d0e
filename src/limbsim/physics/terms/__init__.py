"""The force terms, one module each, found and ordered by :data:`TERMS`.

Every term module holds a ``TERM`` (:class:`limbsim.physics.terms.base.Term`) that declares its
parameters, when it is present, its compiled helpers and code, its signals, its energy slot and
its states. The registry finds the modules of this package itself, so adding a term means adding
its module (and its test), nothing else. ``Term.order`` is the order in which the joint moments
are summed and the energy-account states laid out.
"""

from __future__ import annotations

import importlib
import pkgutil

from limbsim.physics.terms.base import Term, energy_terms, moment_terms


def _discover() -> tuple[Term, ...]:
    found = []
    for info in pkgutil.iter_modules(__path__):
        if info.name != "base":
            module = importlib.import_module(f"{__name__}.{info.name}")
            found.append(module.TERM)
    return tuple(sorted(found, key=lambda t: t.order))


#: Every term, in summation order (gravity and the velocity products are the chain's mechanics,
#: :mod:`limbsim.physics.dynamics`, present in every model).
TERMS: tuple[Term, ...] = _discover()
#: Terms with one parameter row per joint, side by side in ``KernelModel.joints``.
JOINT_TERMS = tuple(t for t in TERMS if t.scope == "joint")
#: Terms with one row for the whole chain, side by side in ``KernelModel.model``.
MODEL_TERMS = tuple(t for t in TERMS if t.scope == "model")


#: (term, signal, label) of every joint moment column, then gravity and net.
MOMENTS = moment_terms(TERMS)
#: (column, label) of the energy account's columns, the total last.
ENERGY = energy_terms(TERMS)


def by_name(name: str) -> Term:
    """The registered term called ``name``."""
    for t in TERMS:
        if t.name == name:
            return t
    raise KeyError(f"no term {name!r}; terms: {', '.join(t.name for t in TERMS)}")


__all__ = ["ENERGY", "JOINT_TERMS", "MODEL_TERMS", "MOMENTS", "TERMS", "Term", "by_name"]
