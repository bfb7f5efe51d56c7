"""Compiled numeric kernels: numba's ``njit``, cached on disk, with the function's type kept.

The EKF baselines run about 120 epochs per second of data (a 1 h mission is
~450 000 epochs), each a few products of 16-25 dimensional matrices. As numpy
calls those cost their call overhead (0.3-1 us each), not their arithmetic; the
per-epoch arithmetic is therefore compiled with numba (no Python objects, the
BLAS of scipy for the products).

Kernels compile on first use and are cached (numba's cache: ``__pycache__``
next to the module, or the user's cache directory when that is read-only, or
``NUMBA_CACHE_DIR`` when set), so later processes load them in a fraction of a
second. Where no cache directory is writable the kernels still work, compiled
anew in every process (a warning says so once). A kernel may call only kernels
of its own module: numba invalidates a cached kernel when its own source file
changes, not when a callee's file does. ``NUMBA_DISABLE_JIT=1`` runs every
kernel as plain Python (for debugging; much slower).
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from typing import Any, TypeVar, cast

import numba

Function = TypeVar("Function", bound=Callable[..., Any])

_LOG = logging.getLogger(__name__)
_uncached_modules: set[str] = set()


def compiled(function: Function) -> Function:
    """``numba.njit(cache=True, nogil=True)``: compiled in nopython mode, without the GIL.

    Without a writable cache location numba refuses ``cache=True``; the kernel is then
    compiled per process instead.
    """
    try:
        kernel = numba.njit(cache=True, nogil=True)(function)
    except RuntimeError as refused:  # numba: "cannot cache function ...: no locator available"
        if function.__module__ not in _uncached_modules:
            _uncached_modules.add(function.__module__)
            _LOG.warning(
                "%s: no writable cache directory for the compiled kernels (%s); every process "
                "compiles them again (about 25 s). Set NUMBA_CACHE_DIR to a writable directory.",
                function.__module__,
                refused,
            )
        kernel = numba.njit(nogil=True)(function)
    return cast(Function, kernel)
