"""The cascade's array code compiled by numba, as written: no second, faster copy to keep equal.

`compiled` compiles a function of numpy arrays on its first call and caches the machine code on
disk (`__pycache__`), so later processes start at once. numba checks only the compiled function's
own file: after editing a compiled function that it calls from another file, delete the
`__pycache__` folders (or touch the caller's file). With the environment variable
``NUMBA_DISABLE_JIT=1`` the same functions run as plain Python, to step through in a debugger.
Division by zero gives inf or nan as in numpy (``error_model="numpy"``), not an exception.
"""

from __future__ import annotations

from numba import njit

__all__ = ["compiled"]


def compiled(function):
    """`function` compiled to machine code on its first call (numba's ``njit``)."""
    return njit(cache=True, error_model="numpy")(function)
