"""The one policy of every compiled path of :mod:`continuum`: the Godunov fluxes of
:class:`continuum.wave.godunov.GodunovScheme` (:mod:`continuum.wave.compiled`) and the
class model's loops (:mod:`continuum.kinetic.compiled`).

- **Automatic.** Where numba is installed (the ``jit`` and ``test`` extras bring it; it
  is not a dependency) a compiled loop is used; without it, the numpy path.
- **One switch.** ``CHUTE_NO_JIT=1`` in the environment keeps every numpy path
  (:func:`enabled`); ``GodunovScheme(jit=False)`` does so for one scheme.
- **The same numbers.** Each loop repeats its numpy path's arithmetic operation for
  operation and in its order, so the two agree bit for bit, not only to round-off
  (``tests/continuum/wave/test_compiled.py`` and
  ``tests/continuum/kinetic/test_compiled.py`` assert equality). Where that cannot hold
  (a fundamental diagram whose curve uses ``exp`` or a power, which numba's library and
  numpy's compute to different last bits), the numpy path is kept: a curve's compiled
  values are checked bit for bit against numpy's on :data:`PROBES` densities before
  its loop is used.
- **Caching.** A loop that takes only arrays and numbers is cached on disk where numba
  finds a writable place (compiling costs seconds a process, loading a fraction of
  one), and compiled uncached where it finds none (a read-only install and home).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any

try:  # optional
    import numba
except ImportError:  # pragma: no cover - the numpy path is the fallback
    numba = None  # type: ignore[assignment]

SWITCH = "CHUTE_NO_JIT"
"""The environment variable that keeps every numpy path (any value but "" and "0")."""

PROBES = 4097
"""Densities at which a curve's compiled values must equal numpy's, bit for bit."""


def enabled() -> bool:
    """numba is installed and not switched off by :data:`SWITCH`.

    Returns
    -------
    bool
        Whether the compiled paths are used.
    """
    return numba is not None and os.environ.get(SWITCH, "") in ("", "0")


def compile_loop(fn: Callable[..., Any], cache: bool = True) -> Callable[..., Any]:
    """``fn`` compiled by numba at its first call (cached on disk where numba finds a
    place to, with ``cache``); ``fn`` itself without numba.

    Parameters
    ----------
    fn : callable
        A function numba can compile in nopython mode.
    cache : bool
        Cache the compiled code on disk.

    Returns
    -------
    callable
        The compiled function, or ``fn``.
    """
    if numba is None:  # pragma: no cover - without numba the loops are not used
        return fn
    if not cache:
        return numba.njit(cache=False)(fn)
    try:
        return numba.njit(cache=True)(fn)
    except RuntimeError:  # pragma: no cover - no writable cache folder anywhere
        return numba.njit(cache=False)(fn)


__all__ = ["PROBES", "SWITCH", "compile_loop", "enabled", "numba"]
