"""``python -m validation --out docs/validation.md [--duration S]``, run from the repository root
by ``make validate``: :func:`validation.report.main`."""

import sys

from validation.report import main

sys.exit(main())
