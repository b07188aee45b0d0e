"""The ``limbsim`` command."""

from limbsim.cli.main import main

__all__ = ["main"]
