"""Exit statuses and the exceptions of ``scripts/tune``."""

from __future__ import annotations

__all__ = [
    'EXIT_APPLY_FAILED',
    'EXIT_INTERRUPTED',
    'EXIT_STOPPED',
    'EXIT_USAGE',
    'StopRequestedError',
    'TuneError',
]

#: ``--apply`` could not set every gain on the node.
EXIT_APPLY_FAILED = 1
#: Bad arguments or input files.
EXIT_USAGE = 2
#: Stopped by ``--stop-after`` (resumable).
EXIT_STOPPED = 3
#: Interrupted (Ctrl-C).
EXIT_INTERRUPTED = 130


class TuneError(Exception):
    """A failure the user must see as one message on stderr (exit status 2), no traceback."""


class StopRequestedError(Exception):
    """Raised by the progress callback after ``--stop-after`` iterations."""

