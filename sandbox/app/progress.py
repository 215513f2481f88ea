"""Progress on stderr, one module for every long command, built on ``tqdm``.

Three displays, each a thin layer over one ``tqdm`` bar (redrawn in place on a
terminal; written at most every 10 s otherwise, so that logs stay short):

- :class:`ChuteProgress`: the chutes of one run, grains out of those planned;
- :class:`SweepProgress`: the runs of a sweep, with failures and the time left;
- :class:`MarchProgress`: a continuum march, simulated time out of the end time;
- :class:`TrialProgress`: the trials of a study, with the best so far and the time left.
"""

from __future__ import annotations

import sys
from typing import Any

from tqdm import tqdm

from ..model.records import Progress


def _bar(stream: Any, **options: Any) -> tqdm:
    stream = stream or sys.stderr
    tty = bool(getattr(stream, "isatty", lambda: False)())
    return tqdm(
        file=stream,
        mininterval=0.5 if tty else 10.0,
        dynamic_ncols=tty,
        ncols=None if tty else 100,
        leave=True,
        **options,
    )


class ChuteProgress:
    """Per chute, simulated time and grains out of those planned; the bar counts the
    grains out over every chute. Satisfies :class:`sandbox.model.pool.ProgressSink`."""

    def __init__(self, planned: dict[str, int], stream: Any = None) -> None:
        self.state = {n: "waiting" for n in planned}
        self.planned = dict(planned)
        self.exited = dict.fromkeys(planned, 0)
        total = sum(planned.values())
        self.bar = _bar(stream, desc="grains out", unit=" grains", total=total)

    def update(self, p: Progress | None = None) -> None:
        if p is not None:
            self.state[p.chute] = f"t={p.t_s:.2f} s"
            self.planned[p.chute], self.exited[p.chute] = p.planned, p.exited
        self._show(refresh=False)

    def done(self, name: str) -> None:
        self.state[name] = "done"
        self._show(refresh=True)

    def _show(self, *, refresh: bool) -> None:
        self.bar.total = sum(self.planned.values())
        self.bar.set_postfix_str(" | ".join(f"{n}: {s}" for n, s in self.state.items()), False)
        self.bar.update(sum(self.exited.values()) - self.bar.n)
        if refresh:
            self.bar.refresh()

    def close(self) -> None:
        self.bar.close()


class SweepProgress:
    """Runs finished out of the sweep's, those done before counted from the start."""

    def __init__(self, total: int, skipped: int, stream: Any = None) -> None:
        self.skipped, self.failed = skipped, 0
        self.bar = _bar(stream, desc="runs", unit=" runs", total=total, initial=skipped)
        self._postfix()

    def finished(self, ok: bool) -> None:
        """One more run ended, complete (``ok``) or not."""
        self.failed += not ok
        self._postfix()
        self.bar.update(1)
        self.bar.refresh()

    def _postfix(self) -> None:
        self.bar.set_postfix_str(f"{self.skipped} already done, {self.failed} failed", False)

    def close(self) -> None:
        self.bar.close()


class MarchProgress:
    """A continuum march: called with the simulated time and the end time."""

    def __init__(self, stream: Any = None) -> None:
        self.bar = _bar(stream, desc="t", unit=" s", total=None, bar_format=None)

    def __call__(self, t: float, t_end: float) -> None:
        if self.bar.total != t_end:
            self.bar.total = t_end
        self.bar.update(t - self.bar.n)

    def close(self) -> None:
        self.bar.close()


class TrialProgress:
    """Trials told out of the study's, those told before counted from the start, with
    the best feasible objective so far."""

    def __init__(self, total: int, done: int, stream: Any = None) -> None:
        self.bar = _bar(stream, desc="trials", unit=" trials", total=total, initial=done)

    def told(self, done: int, best: str) -> None:
        """``done`` trials told now; ``best``: the best so far, in words."""
        self.bar.set_postfix_str(f"best {best}", False)
        self.bar.update(done - self.bar.n)
        self.bar.refresh()

    def close(self) -> None:
        self.bar.close()
