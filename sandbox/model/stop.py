"""Stopping a run cleanly on a signal: SIGTERM and Ctrl-C become exceptions that reach
the run loop even from inside a pymunk callback, and a process pool is stopped now."""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor
from typing import Any


class StopRequest:
    """A stop asked for by a signal. The signal handler raises at once, but an
    exception raised while pymunk runs a Python callback (the restitution handlers)
    is printed and dropped by pymunk; so the handler also leaves the exception here
    and the run loop raises it at its next step."""

    exc: type[BaseException] | None = None


STOP = StopRequest()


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
        STOP.exc = exc
        raise exc

    def interrupt(signum: int, frame: Any) -> None:
        STOP.exc = KeyboardInterrupt
        raise KeyboardInterrupt

    old = signal.signal(signal.SIGTERM, handler)
    old_int = signal.getsignal(signal.SIGINT)
    if old_int is signal.default_int_handler:  # not where interrupts are ignored (workers)
        signal.signal(signal.SIGINT, interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)
        if old_int is signal.default_int_handler:
            signal.signal(signal.SIGINT, old_int)
        STOP.exc = None


def stop_pool(pool: ProcessPoolExecutor, *, wait: bool) -> None:
    """Stop a process pool now: SIGTERM to its workers (a running chute or run marks
    itself interrupted), queued work cancelled."""
    for proc in list(getattr(pool, "_processes", {}).values()):
        proc.terminate()
    pool.shutdown(wait=wait, cancel_futures=True)
