"""The numba shim of the numerical core: :func:`njit`, stack scratch and the hot-kernel options.

Numba is an accelerator, not a requirement: when it cannot be imported (or ``NUMBA_DISABLE_JIT``
is set) :func:`njit` returns the decorated function unchanged and every kernel runs as plain
Python with the same results, only slower. The kernels themselves live in ``kernels_*.py``
(layout in :mod:`.kernel_layout`).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

_numba_njit: Callable[..., Any] | None  # None: numba is absent
# numba (typed, py.typed) sets numba.core.config's options through globals() at import time,
# so mypy sees no DISABLE_JIT there: the one ignore below
try:
    from numba import njit as _numba_njit
    from numba import types as _nb_types
    from numba.core import cgutils as _nb_cgutils
    from numba.core.config import DISABLE_JIT as _NB_DISABLE_JIT  # type: ignore[attr-defined]
    from numba.extending import intrinsic as _nb_intrinsic

    HAVE_NUMBA = True
except ImportError:  # pragma: no cover - exercised only where numba is absent
    _numba_njit = None
    HAVE_NUMBA = False
    _NB_DISABLE_JIT = True


def _no_nrt_option() -> dict[str, bool]:
    """``{'_nrt': False}`` where numba has that (internal, long-standing) option, else ``{}``.

    A kernel compiled without the numba runtime emits no reference counting (otherwise every
    array argument whose last use numba cannot pair up costs an atomic ``NRT_incref`` /
    ``NRT_decref`` call per invocation: ~20 per controller step, ~10 % of its time) and fails
    to compile if it ever allocates. Without the option the kernels are the same, only slower.
    """
    if not HAVE_NUMBA:
        return {}
    try:
        from numba.core.cpu import CPUTargetOptions
    except ImportError:  # pragma: no cover - numba reorganised
        return {}
    return {'_nrt': False} if hasattr(CPUTargetOptions, '_nrt') else {}


#: Extra ``njit`` options of the allocation-free hot kernels.
HOT = _no_nrt_option()

__all__ = ['HAVE_NUMBA', 'HOT', 'njit', 'stack_f64', 'unsigned_index']


def njit(*args: Any, **kwargs: Any) -> Any:
    """Compile with ``numba.njit`` when numba is importable, else return the function unchanged.

    Accepts both the bare form ``@njit`` and the called form ``@njit(cache=True, ...)``.
    """
    if _numba_njit is not None:
        return _numba_njit(*args, **kwargs)
    if len(args) == 1 and callable(args[0]) and not kwargs:
        return args[0]

    def _identity(func: Callable[..., Any]) -> Callable[..., Any]:
        return func

    return _identity


def stack_f64(n: int) -> Any:
    """Uninitialised float64 scratch of ``n`` elements (``n`` a literal int) on the stack.

    Compiled: an ``alloca`` in the entry block of the calling kernel, typed as a raw pointer
    (``p[k]`` loads/stores, no bounds or negative-index handling, nothing allocated on the heap,
    private to the calling thread). It lives until the *calling function* returns, so only use
    it in the function that calls it (or in helpers inlined into it with ``inline='always'``).
    Plain Python (no numba, or ``NUMBA_DISABLE_JIT=1``): a numpy array of zeros.
    """
    return np.zeros(n)


if HAVE_NUMBA and not _NB_DISABLE_JIT:

    def _make_stack_intrinsic(nbtype: Any) -> Any:
        @_nb_intrinsic
        def _stack(typingctx: Any, n: Any) -> Any:
            if not isinstance(n, _nb_types.IntegerLiteral):
                return None
            size = n.literal_value

            def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
                ty = context.get_value_type(nbtype)
                count = context.get_constant(_nb_types.intp, size)
                return _nb_cgutils.alloca_once(builder, ty, size=count)

            return _nb_types.CPointer(nbtype)(n), codegen

        return _stack

    stack_f64 = _make_stack_intrinsic(_nb_types.float64)  # noqa: F811


@njit(cache=True, nogil=True, inline='always')
def unsigned_index(k: int) -> Any:
    """``k`` (known to be >= 0) as an unsigned index: numba then skips negative-index fix-ups."""
    return np.uint64(k)
