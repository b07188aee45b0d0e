"""``python -m limbsim`` is the ``limbsim`` command."""

from limbsim.cli import main

raise SystemExit(main())
