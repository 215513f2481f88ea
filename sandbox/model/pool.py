"""Every chute of an experiment, each in its own world with its own random stream,
serially or in a pool of spawned processes: the results do not depend on which.

The pool knows checkpoints and progress displays only by what they do
(:class:`CheckpointStore`, :class:`ProgressSink`): the run folder's checkpoints live in
:mod:`sandbox.store`, the progress display in :mod:`sandbox.app.progress`.
"""

from __future__ import annotations

import math
import multiprocessing as mp
import os
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from typing import Any, Protocol

import numpy as np

from ..config import ExperimentConfig
from .records import ChuteResult, Progress
from .run import simulate_chute
from .stop import stop_pool, submit_all, worker_started


class CheckpointStore(Protocol):
    """Where a chute's loop state and finished result are kept while a run goes."""

    every_s: float

    def state(self, chute: str) -> bytes | None: ...
    def result(self, chute: str) -> ChuteResult | None: ...
    def save_state(self, chute: str, blob: bytes) -> None: ...
    def save_result(self, r: ChuteResult) -> None: ...


class ProgressSink(Protocol):
    """What shows the chutes' progress."""

    def update(self, p: Progress | None = None) -> None: ...
    def done(self, name: str) -> None: ...


def chute_streams(seed: int, n: int) -> list[np.random.SeedSequence]:
    """Independent random streams, one per chute, spawned from the run's seed.

    >>> [s.spawn_key for s in chute_streams(1, 2)]
    [(0,), (1,)]
    """
    return np.random.SeedSequence(seed).spawn(n)


_queue: Any = None


def _init_worker(queue: Any, parent_pid: int) -> None:
    global _queue
    _queue = queue
    worker_started(parent_pid)


def simulate_one(
    config: ExperimentConfig,
    index: int,
    stream: np.random.SeedSequence,
    progress: Callable[[Progress], None] | None = None,
    checkpoints: CheckpointStore | None = None,
) -> ChuteResult:
    """Chute ``index`` of ``config`` from its stream; with ``checkpoints``, a chute that
    finished before is not run again and one that did not continues from its state."""
    name = config.chutes[index].name
    ck = checkpoints
    if ck is not None and (done := ck.result(name)) is not None:
        return done  # finished before the run was interrupted
    r = simulate_chute(
        config,
        config.chutes[index],
        np.random.default_rng(stream),
        progress=progress,
        checkpoint=(lambda blob: ck.save_state(name, blob)) if ck is not None else None,
        checkpoint_every_s=ck.every_s if ck is not None else math.inf,
        resume=ck.state(name) if ck is not None else None,
    )
    if ck is not None:
        ck.save_result(r)
    return r


def _simulate_in_worker(
    config: ExperimentConfig,
    index: int,
    stream: np.random.SeedSequence,
    checkpoints: CheckpointStore | None = None,
) -> ChuteResult:
    report = _queue.put if _queue is not None else None
    return simulate_one(config, index, stream, report, checkpoints)


def simulate_all(
    config: ExperimentConfig,
    workers: int | None = None,
    progress: ProgressSink | None = None,
    checkpoints: CheckpointStore | None = None,
) -> list[ChuteResult]:
    """Simulate every chute, in parallel processes when ``workers > 1``.

    Each chute's result depends only on the configuration and its own
    stream, so serial and parallel runs give identical records. With
    ``checkpoints``, chutes checkpoint as they run and continue from what
    the folder holds (a finished chute's result, or its last state).
    """
    n = len(config.chutes)
    streams = chute_streams(config.seed, n)
    workers = min(n, os.cpu_count() or 1) if workers is None else max(1, min(workers, n))
    if workers == 1:
        out = []
        for i in range(n):
            report = progress.update if progress else None
            r = simulate_one(config, i, streams[i], report, checkpoints)
            if progress:
                progress.done(r.chute)
            out.append(r)
        return out
    return _simulate_in_pool(config, streams, workers, progress, checkpoints)


def _simulate_in_pool(
    config: ExperimentConfig,
    streams: list[np.random.SeedSequence],
    workers: int,
    progress: ProgressSink | None,
    checkpoints: CheckpointStore | None,
) -> list[ChuteResult]:
    """The chutes in a pool of spawned processes, their progress passed back through
    a queue; any error or interrupt stops the whole pool."""
    ctx = mp.get_context("spawn")
    queue = ctx.Queue()
    pool = ProcessPoolExecutor(
        workers, mp_context=ctx, initializer=_init_worker, initargs=(queue, os.getpid())
    )
    try:
        calls = [(_simulate_in_worker, config, i, s, checkpoints) for i, s in enumerate(streams)]
        futures: dict[Future[ChuteResult], int] = {
            f: i for i, f in enumerate(submit_all(pool, calls))
        }
        pending = set(futures)
        while pending:
            finished, pending = wait(pending, timeout=0.5, return_when=FIRST_COMPLETED)
            while not queue.empty():
                msg = queue.get_nowait()
                if progress:
                    progress.update(msg)
            for f in finished:
                f.result()  # raise a worker's error here
                if progress:
                    progress.done(config.chutes[futures[f]].name)
        return [f.result() for f in sorted(futures, key=futures.__getitem__)]
    except BaseException:
        stop_pool(pool, wait=False)
        raise
    finally:
        pool.shutdown(wait=True)
