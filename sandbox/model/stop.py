"""Stopping a run cleanly on a signal: SIGTERM and Ctrl-C become exceptions that reach
the run loop even from inside a pymunk callback, and a process pool is stopped now."""

from __future__ import annotations

import contextlib
import ctypes
import os
import signal
import sys
import threading
import time
from collections.abc import Iterable, Iterator
from concurrent.futures import ProcessPoolExecutor
from typing import Any


class Terminated(Exception):
    """A SIGTERM, raised in a command's main thread so that what it writes says
    ``interrupted``."""


class StopRequest:
    """A stop asked for by a signal. The signal handler raises at once, but an
    exception raised while pymunk runs a Python callback (the restitution handlers)
    is printed and dropped by pymunk; so the handler also leaves the exception here
    and the run loop raises it at its next step."""

    exc: type[BaseException] | None = None
    signals = 0  # how many have come, the first included


STOP = StopRequest()


class _Held:
    depth = 0
    pending: type[BaseException] | None = None


_HELD = _Held()


@contextlib.contextmanager
def signals_held() -> Iterator[None]:
    """Inside, a stop that a signal asks for (through :func:`sigterm_raises`'
    handlers) waits, and is raised once the block is done: a manifest being written
    when it comes is written whole. (Blocking the signal would not do: a process's
    signal may be taken by any of its threads, and Python runs the handler in the main
    thread at once.)"""
    _HELD.depth += 1
    try:
        yield
    finally:
        _HELD.depth -= 1
    if _HELD.depth == 0 and _HELD.pending is not None:
        exc, _HELD.pending = _HELD.pending, None
        raise exc


@contextlib.contextmanager
def sigterm_raises(exc: type[BaseException]) -> Iterator[None]:
    """Inside, a SIGTERM raises ``exc`` instead of ending the process unrecorded, and
    Ctrl-C raises KeyboardInterrupt as usual; either also stops a running chute at its
    next step (:class:`StopRequest`: pymunk drops exceptions raised in its callbacks).
    In the main thread only: other threads cannot set signal handlers."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, frame: Any) -> None:
        _asked(exc)

    def interrupt(signum: int, frame: Any) -> None:
        _asked(KeyboardInterrupt)

    def quiet(unraisable: Any) -> None:
        # pymunk's cffi callbacks report an exception they drop ("Exception ignored from
        # cffi callback") with a traceback; a stop asked for by a signal is not an error
        if not isinstance(unraisable.exc_value, exc | KeyboardInterrupt):
            old_hook(unraisable)

    old_hook = sys.unraisablehook
    sys.unraisablehook = quiet
    old = signal.signal(signal.SIGTERM, handler)
    old_int = signal.getsignal(signal.SIGINT)
    if old_int is signal.default_int_handler:  # not where interrupts are ignored (workers)
        signal.signal(signal.SIGINT, interrupt)
    try:
        yield
    finally:
        sys.unraisablehook = old_hook
        signal.signal(signal.SIGTERM, old)
        if old_int is signal.default_int_handler:
            signal.signal(signal.SIGINT, old_int)
        STOP.exc, STOP.signals = None, 0


def _asked(exc: type[BaseException]) -> None:
    """A signal's stop: raised now, or when the block that holds signals ends. The
    second signal is not raised: it is the other half of a pair (GNU ``timeout`` sends
    SIGTERM to the process and then to its group; a quick double Ctrl-C), and would
    land in the clean-up the first started, which is already stopping the run. A third
    raises again, for one who insists."""
    STOP.exc = STOP.exc or exc
    STOP.signals += 1
    if STOP.signals == 2 and _HELD.pending is None:
        return  # the first has been raised
    if _HELD.depth:
        _HELD.pending = _HELD.pending or exc
        return
    raise exc


STOP_WAIT_S = 10.0
"""How long a stopped pool's workers have to end on their SIGTERM before they are
killed: a run in a sweep's worker records its end in it (measured: 0.4-2.8 s on two
busy cores); a worker that does not end is one whose handler cannot run."""


def stop_pool(pool: ProcessPoolExecutor, *, wait: bool) -> None:
    """Stop a process pool now: SIGTERM to its workers (a running chute or run marks
    itself interrupted), queued work cancelled; a worker still there
    :data:`STOP_WAIT_S` later is killed, so that no exit waits on it. The workers are
    watched through their sentinels, not reaped: the pool's own thread reaps them, and
    with ``wait`` that thread is given as long again to end."""
    from multiprocessing.connection import wait as wait_for

    procs = list((getattr(pool, "_processes", None) or {}).values())
    manager = getattr(pool, "_executor_manager_thread", None)
    for proc in procs:
        proc.terminate()
    pool.shutdown(wait=False, cancel_futures=True)  # idle workers are told to end
    deadline = time.monotonic() + STOP_WAIT_S
    left = {proc.sentinel: proc for proc in procs}
    while left and time.monotonic() < deadline:
        for sentinel in wait_for(list(left), max(0.0, deadline - time.monotonic())):
            left.pop(sentinel)
    for proc in left.values():
        proc.kill()
    if left:
        wait_for(list(left), STOP_WAIT_S)  # a killed process ends at once
    if wait and manager is not None:
        manager.join(STOP_WAIT_S)


def worker_started(parent_pid: int) -> None:
    """A pool worker's first act (its ``initializer``): Ctrl-C ignored, for the parent
    stops the pool, and the worker ends with its parent (:func:`die_with_parent`)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    die_with_parent(parent_pid)


def submit_all(pool: Any, calls: Iterable[tuple[Any, ...]], **extra: Any) -> list[Any]:
    """Each ``(fn, *args)`` of ``calls`` submitted to ``pool``, their futures in order,
    with a signal's stop held until all are in (:func:`signals_held`): a stop inside
    the executor's bookkeeping could leave a worker started but not yet on its books,
    which no stop reaches and the interpreter's exit waits for."""
    with signals_held():
        return [pool.submit(fn, *args, **extra) for fn, *args in calls]


_PR_SET_PDEATHSIG = 1


def die_with_parent(parent_pid: int) -> None:
    """In a worker process: be sent SIGTERM when the parent ``parent_pid`` dies (Linux
    ``prctl(PR_SET_PDEATHSIG)``; elsewhere a thread that watches the parent), so that
    killing only the parent of ``chute run`` or ``chute sweep`` ends its workers too,
    instead of leaving them to write checkpoints that race a later resume."""
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0)
        except (OSError, AttributeError):
            _watch_parent(parent_pid)
    else:
        _watch_parent(parent_pid)
    if os.getppid() != parent_pid:  # the parent died before the signal was armed
        os.kill(os.getpid(), signal.SIGTERM)


def _watch_parent(parent_pid: int) -> None:
    def watch() -> None:
        while os.getppid() == parent_pid:
            threading.Event().wait(1.0)
        os.kill(os.getpid(), signal.SIGTERM)

    threading.Thread(target=watch, name="parent-watch", daemon=True).start()
