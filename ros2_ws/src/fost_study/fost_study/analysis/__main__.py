"""``python -m fost_study.analysis BAG... --out DIR`` (see :mod:`.cli`)."""

from __future__ import annotations

import sys

from .cli import main

sys.exit(main())
