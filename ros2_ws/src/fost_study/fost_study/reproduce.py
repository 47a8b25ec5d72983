"""Entry point of ``scripts/reproduce`` (console script ``reproduce``): :mod:`.reproduction`."""

from __future__ import annotations

import sys
from collections.abc import Sequence

from fost_study.reproduction import cli

__all__ = ['main']


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point: parse ``argv`` (default ``sys.argv[1:]``), run the campaign, exit status."""
    return cli.main(argv)


if __name__ == '__main__':
    sys.exit(main())
