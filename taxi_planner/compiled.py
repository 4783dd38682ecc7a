"""Optional compilation of scalar inner loops with numba (the `fast` extra).

`compiled(fn)` is numba's `njit(cache=True, error_model="numpy")(fn)` where numba is
installed, else `fn` itself: the same Python runs either way (numba keeps it as `.py_func`,
which the tests compare). With numpy's error model a division by zero gives inf or nan, as
numpy arrays do, instead of raising.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar, cast

F = TypeVar("F", bound=Callable[..., Any])

try:
    from numba import njit

    HAVE_NUMBA = True
except ImportError:  # plain Python: the same results, slower
    HAVE_NUMBA = False


def compiled(fn: F) -> F:
    """fn compiled to machine code (cached on disk) if numba is installed, else fn."""
    if not HAVE_NUMBA:
        return fn
    return cast(F, njit(cache=True, error_model="numpy")(fn))
