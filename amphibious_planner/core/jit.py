"""
Compiled kernels where numba imports; the numpy forms where it does not.

A few of the planner's per-cycle steps are loops over points, objects and rollouts that
numpy runs as hundreds of small array calls (the tracker's objects, the moving-object
critic): compiled (numba: ``python3-numba`` on a robot, the ``pypi`` extra here) they
take a fraction of the time.  Each kernel keeps its numpy form beside it, the reference
its tests compare with, and what runs where numba is missing (:data:`COMPILED` False).

A :func:`kernel` is compiled for its signature on its first call, or by
:func:`compile_kernels` (the planner calls it when it is built, so no control cycle
waits for a compiler), and cached on disk: ``__pycache__`` beside the module, or numba's
per-user cache where that is not writable.  The first build after an install compiles
for about 20 s; later ones load the cache in well under a second.  ``make setup``
compiles them once.  :func:`helper` marks the functions only kernels call.
"""

import functools
import time
from typing import Callable, List

try:                                    # pragma: no cover - which branch depends on the host
    import numba
except ImportError:                     # a robot without python3-numba: the numpy forms run
    numba = None

#: Whether the compiled kernels are there (numba imported).
COMPILED = numba is not None

_KERNELS: List[Callable] = []


def helper(f: Callable) -> Callable:
    """Mark a function only kernels call (compiled with the first kernel that calls it)."""
    if numba is None:
        return f
    return numba.njit(cache=True, nogil=True)(f)


def kernel(signature: str) -> Callable:
    """Compile ``f`` for ``signature`` on its first call (or :func:`compile_kernels`)."""
    def wrap(f: Callable) -> Callable:
        if numba is None:
            return f
        compiled = []

        def compile_now() -> None:
            if not compiled:
                compiled.append(numba.njit(signature, cache=True, nogil=True)(f))

        @functools.wraps(f)
        def call(*args):
            compile_now()
            return compiled[0](*args)

        call.compile = compile_now
        _KERNELS.append(call)
        return call
    return wrap


def compile_kernels() -> float:
    """Compile (or load from the cache) every kernel not yet compiled; return the seconds taken."""
    start = time.monotonic()
    if numba is not None:
        from . import mover_distances, tracking_kernels     # noqa: F401 - they register
        for k in _KERNELS:
            k.compile()
    return time.monotonic() - start
