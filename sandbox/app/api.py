"""The Python API: configure, simulate, score, save, load and draw, for scripts and
notebooks.

Nothing here prints or writes a file unless asked, and :func:`simulate` runs the
chutes one after another by default, so a plain script needs no
``if __name__ == "__main__":`` guard (``workers > 1`` uses spawned processes, which
do). The same configuration and seed give the records ``chute run`` writes, bit for
bit.

>>> import sandbox
>>> config = sandbox.configure(
...     feed={"batches": 4},
...     score={"frames": 4, "box_m": 0.005},
...     chutes=[sandbox.StraightChute(width_m=0.05, length_m=0.3)],
... )
>>> result = sandbox.simulate(config)
>>> result.exits["straight"]["grain_id"][:3], result.exits["straight"].dtype["t"]
(array([13,  8, 23]), dtype('float64'))
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from analysis.scores import FeedScore

from .. import config as cfgmod
from ..config import ExperimentConfig
from ..errors import ConfigError
from ..geometry import Chute
from ..model.pool import simulate_all
from ..model.records import EXIT_COLUMNS, TRAJECTORY_COLUMNS
from ..store.folder import (
    ResultsError,
    column_names,
    load_run,
    read_exits,
    read_json,
    read_snapshots,
    read_trajectories,
)
from . import experiment, scoring
from .progress import ChuteProgress

INTEGER_COLUMNS = ("grain_id", "batch")

EXIT_DTYPE = np.dtype(
    [(c, np.int64 if c in INTEGER_COLUMNS else np.float64) for c in EXIT_COLUMNS[:-1]]
    + [("type", "U32")]
)
"""One exit record: ids as whole numbers, SI floats, and the grain type's name."""

TRAJECTORY_DTYPE = np.dtype(
    [(c, np.int64 if c in INTEGER_COLUMNS else np.float64) for c in TRAJECTORY_COLUMNS]
)
"""One trajectory sample of one grain."""


def configure(data: Mapping[str, Any] | None = None, /, **settings: Any) -> ExperimentConfig:
    """A checked configuration from a dict shaped like the TOML file and/or keywords
    (a section as a dict, a top-level value, or ``chutes`` as a list of tables or
    :class:`~sandbox.geometry.Chute` objects); missing keys take their defaults.
    The checks and messages are those of a TOML file.

    Parameters
    ----------
    data : mapping, optional
        A configuration shaped like the TOML file: tables as dicts, ``chutes`` a list.
    **settings
        Tables or top-level values that take precedence over ``data``'s.

    Returns
    -------
    ExperimentConfig
        The checked, resolved configuration.

    Raises
    ------
    ConfigError
        A key that is unknown, or a value out of its bounds: one line naming the key,
        the value and what is allowed.

    Examples
    --------
    >>> configure(seed=3, feed={"batches": 4}).feed.batches
    4
    >>> configure(feed={"batches": 0})
    Traceback (most recent call last):
    ...
    sandbox.errors.ConfigError: feed.batches = 0 is not allowed: a whole number >= 1 and <= 10000
    """
    merged: dict[str, Any] = {k: _table(v) for k, v in dict(data or {}).items()}
    for key, value in settings.items():
        value = _table(value)
        if isinstance(value, dict) and isinstance(merged.get(key), dict):
            merged[key] = {**merged[key], **value}
        else:
            merged[key] = value
    return cfgmod.from_dict(merged)


def _table(value: Any) -> Any:
    """A section or chute object as the table a TOML file would hold; numpy scalars
    (``np.int64(3)``, ``np.float32``, ``np.bool_``) as the Python values they hold."""
    if isinstance(value, Chute):
        return {"kind": value.kind, **dataclasses.asdict(value)}
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return dataclasses.asdict(value)
    if isinstance(value, list | tuple):
        return [_table(v) for v in value]
    if isinstance(value, dict):
        return {k: _table(v) for k, v in value.items()}
    if isinstance(value, np.generic):
        return value.item()
    return value


def _workers(workers: Any) -> int:
    """``workers`` checked: a whole number >= 1 (a numpy integer too)."""
    if isinstance(workers, np.integer):
        workers = int(workers)
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ConfigError(f"workers = {workers!r} is not allowed: a whole number >= 1")
    return workers


@dataclass(frozen=True)
class RunResult:
    """What one run produced, in memory: per chute its exit records and trajectories
    (numpy structured arrays, ``EXIT_DTYPE`` and ``TRAJECTORY_DTYPE`` of
    ``sandbox.app.api``), its
    snapshots (time -> rows x, y, angle), and the summary ``summary.json`` holds
    (counts, invariants, scores)."""

    config: ExperimentConfig
    exits: dict[str, NDArray[Any]]
    trajectories: dict[str, NDArray[Any]]
    snapshots: dict[str, dict[float, NDArray[np.float64]]]
    summary: dict[str, Any]

    @property
    def chutes(self) -> list[str]:
        """The chute names, in the configuration's order (``result.chutes``)."""
        return [c.name for c in self.config.chutes]

    def _check_savable(self) -> None:
        """The records as a run folder can hold them: finite, and as many exits per chute
        as the summary counts (arrays changed after the run would be saved beside a
        summary that no longer describes them)."""
        for name, ex in self.exits.items():
            _finite_columns(name, ex, "exit")
            counted = self.summary.get("chutes", {}).get(name, {}).get("exited")
            if counted is not None and int(counted) != len(ex):
                raise ResultsError(
                    f"chute {name!r}: {len(ex)} exit records, and its summary counts "
                    f"{counted}: the records were changed after the run; simulate again, "
                    "or score the records with sandbox.score"
                )
        for name, tr in self.trajectories.items():
            _finite_columns(name, tr, "trajectory")

    @property
    def scores(self) -> dict[str, dict[str, Any]]:
        """Per chute, its scores (the keys of ``summary.json``'s ``scores``); a chute that
        could not be scored is left out (its summary says why, in ``score_error``)."""
        return scoring.scored(self.summary)

    def to_pandas(self, what: str = "exits") -> Any:
        """The exit records (or ``what="trajectories"``) of every chute as one pandas
        DataFrame with a ``chute`` column; needs pandas.

        Parameters
        ----------
        what : str
            ``exits`` (one row per grain that left) or ``trajectories`` (one row per
            recorded grain and time).

        Returns
        -------
        pandas.DataFrame
            Every chute's records, with a ``chute`` column.

        Raises
        ------
        ImportError
            Without pandas.
        ValueError
            For ``what`` other than those two.

        Examples
        --------
        >>> import sandbox
        >>> small = {"feed": {"batches": 4}, "score": {"frames": 4, "box_m": 0.005},
        ...          "chutes": [{"kind": "straight", "width_m": 0.05, "length_m": 0.3}]}
        >>> df = sandbox.simulate(sandbox.configure(small)).to_pandas()
        >>> len(df), str(df["grain_id"].dtype), sorted(set(df["chute"]))
        (100, 'int64', ['straight'])
        """
        try:
            import pandas as pd
        except ImportError:
            raise ImportError("to_pandas needs pandas: pip install pandas") from None
        if what not in ("exits", "trajectories"):
            raise ValueError(f"what = {what!r} is not allowed: 'exits' or 'trajectories'")
        tables = getattr(self, what)
        frames = [pd.DataFrame(tables[n]).assign(chute=n) for n in self.chutes if n in tables]
        return pd.concat(frames, ignore_index=True)

    def save(self, folder: str | Path, *, images: bool = False) -> Path:
        """Write the result as a run folder (``chute score``, ``render``, ``report`` and
        :func:`load_result` read it); ``folder`` must not exist or be empty. With
        ``images``, the PNGs of ``chute run`` too. Returns the folder.

        Parameters
        ----------
        folder : str or Path
            The run folder to write; it must not exist or be empty.
        images : bool
            Also draw the PNG images.

        Returns
        -------
        Path
            The folder written.

        Raises
        ------
        ResultsError
            When the folder holds files, or the records are not finite or no longer
            the ones the run made (their summary would not match).

        Examples
        --------
        >>> import tempfile
        >>> import sandbox
        >>> small = {"feed": {"batches": 4}, "score": {"frames": 4, "box_m": 0.005},
        ...          "chutes": [{"kind": "straight", "width_m": 0.05, "length_m": 0.3}]}
        >>> with tempfile.TemporaryDirectory() as tmp:
        ...     folder = sandbox.simulate(sandbox.configure(small)).save(Path(tmp) / "run")
        ...     sorted(p.name for p in folder.iterdir())
        ['config.toml', 'exits.csv', 'manifest.json', 'snapshots.npz', 'summary.json',
         'trajectories.npz']
        """
        self._check_savable()
        return experiment.write_run_folder(
            self.config,
            Path(folder),
            self.exits,
            self.snapshots,
            self.trajectories,
            self.summary,
            images=images,
            command=["python", "sandbox.simulate"],
        )


def _finite_columns(name: str, records: NDArray[Any], what: str) -> None:
    """Every number of a chute's records finite (a :class:`ResultsError` naming it)."""
    for column in column_names(records):
        values = np.asarray(records[column])
        if values.dtype.kind in "fi" and not np.all(np.isfinite(values)):
            raise ResultsError(
                f"chute {name!r}: its {what} column {column!r} holds values that are not "
                "finite; a run folder of them could not be read back"
            )


def simulate(
    config: ExperimentConfig | None = None, *, workers: int = 1, progress: bool = False
) -> RunResult:
    """Run every chute of ``config`` (default: the built-in experiment) in memory and
    score it; nothing is printed (``progress=True`` shows a bar on stderr) and no file
    is written. ``workers > 1`` runs the chutes in spawned processes: a script doing
    that needs an ``if __name__ == "__main__":`` guard.

    Parameters
    ----------
    config : ExperimentConfig, optional
        What to run; the built-in default experiment without it.
    workers : int
        Processes to run the chutes in (1: in this process, one after another); the
        results do not depend on it.
    progress : bool
        Show a progress bar on stderr.

    Returns
    -------
    RunResult
        The exit records, trajectories, snapshots and summary (with the scores).

    Examples
    --------
    >>> import sandbox
    >>> small = {"feed": {"batches": 4}, "score": {"frames": 4, "box_m": 0.005},
    ...          "chutes": [{"kind": "straight", "width_m": 0.05, "length_m": 0.3}]}
    >>> result = simulate(sandbox.configure(small))
    >>> result.summary["chutes"]["straight"]["exited"], result.chutes
    (100, ['straight'])
    """
    config = config if config is not None else ExperimentConfig()
    if not isinstance(config, ExperimentConfig):
        raise ConfigError(
            f"config = a {type(config).__name__} is not allowed: an ExperimentConfig "
            "(sandbox.configure(...) makes one from a dict)"
        )
    workers = _workers(workers)
    bar = None
    if progress:
        from ..model.run import planned_grains

        bar = ChuteProgress({c.name: planned_grains(config, c) for c in config.chutes})
    try:
        sims = simulate_all(config, workers, bar, None)
    finally:
        if bar is not None:
            bar.close()
    exits = {r.chute: r.exits for r in sims}
    scores, reasons = scoring.scores_or_reasons(config, exits)
    return RunResult(
        config=config,
        exits={r.chute: _records(r.exits, EXIT_DTYPE) for r in sims},
        trajectories={r.chute: _records(r.trajectories, TRAJECTORY_DTYPE) for r in sims},
        snapshots={r.chute: r.snapshots for r in sims},
        summary=experiment.summarise(sims, scores, reasons, config),
    )


def _records(columns: Mapping[str, NDArray[Any]], dtype: np.dtype) -> NDArray[Any]:
    """Columns by name as one structured array of ``dtype``."""
    n = len(next(iter(columns.values()))) if columns else 0
    out = np.zeros(n, dtype=dtype)
    for name in dtype.names or ():
        if name in columns:
            out[name] = columns[name]
    return out


def load_result(folder: str | Path) -> RunResult:
    """A run folder (``chute run``'s or :meth:`RunResult.save`'s) read back, with the
    manifest checks of the command line; trajectories are as stored (float32).

    Parameters
    ----------
    folder : str or Path
        The run folder.

    Returns
    -------
    RunResult
        What the folder holds, as :func:`simulate` returns it.

    Raises
    ------
    ResultsError
        A folder that is not a complete run, or a file missing, torn or changed.

    Examples
    --------
    >>> import tempfile
    >>> import sandbox
    >>> small = {"feed": {"batches": 4}, "score": {"frames": 4, "box_m": 0.005},
    ...          "chutes": [{"kind": "straight", "width_m": 0.05, "length_m": 0.3}]}
    >>> config = sandbox.configure(small)
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     saved = sandbox.simulate(config).save(Path(tmp) / "run")
    ...     back = sandbox.load_result(saved)
    >>> back.chutes, int(back.exits["straight"].size)
    (['straight'], 100)
    """
    folder = Path(folder)
    config, _ = load_run(folder)
    exits = read_exits(folder / "exits.csv")
    traj_path = folder / "trajectories.npz"
    trajectories = read_trajectories(traj_path) if traj_path.is_file() else {}
    summary = read_json(folder / "summary.json")
    if not isinstance(summary, dict) or not isinstance(summary.get("chutes"), dict):
        raise ResultsError(f"{folder / 'summary.json'} holds no per-chute summary")
    return RunResult(
        config=config,
        exits={n: _records(c, EXIT_DTYPE) for n, c in exits.items()},
        trajectories={n: _records(c, TRAJECTORY_DTYPE) for n, c in trajectories.items()},
        snapshots=read_snapshots(folder / "snapshots.npz"),
        summary=summary,
    )


def score(
    exits: Mapping[str, NDArray[Any]],
    config: ExperimentConfig | None = None,
    *,
    chute: str | None = None,
) -> FeedScore:
    """Score one chute's exit records (a structured array or columns by name: ``t``,
    ``x``, ``vy``, ``angle`` and, for a mixture, ``type``) with the frames, boxes,
    grains and ejector of ``config`` (default: the built-in one); ``chute`` names the
    configuration's chute they left (needed when it has several: its exit width is
    the image's).

    Parameters
    ----------
    exits : structured array or mapping of arrays
        One chute's exit records.
    config : ExperimentConfig, optional
        The frames, boxes, grains and ejector to score with; the built-in default
        without it.
    chute : str, optional
        The configuration's chute the records left.

    Returns
    -------
    analysis.scores.FeedScore
        Every score of ``summary.json``'s ``scores``.

    Raises
    ------
    ConfigError
        ``chute`` missing where the configuration has several.
    ResultsError
        Records that lack a column, or a chute the configuration does not have.

    Examples
    --------
    >>> import sandbox
    >>> small = {"feed": {"batches": 4}, "score": {"frames": 4, "box_m": 0.005},
    ...          "chutes": [{"kind": "straight", "width_m": 0.05, "length_m": 0.3}]}
    >>> config = sandbox.configure(small)
    >>> result = sandbox.simulate(config)
    >>> s = sandbox.score(result.exits["straight"], config)
    >>> s.n, s.yield_loss == result.scores["straight"]["yield_loss"]
    (100, True)
    """
    config = config if config is not None else ExperimentConfig()
    names = [c.name for c in config.chutes]
    if chute is None:
        if len(names) != 1:
            raise ConfigError(
                f"chute = None is not allowed: the configuration has {len(names)} chutes "
                f"({names}); name the one the records left"
            )
        chute = names[0]
    columns = {n: np.asarray(exits[n]) for n in column_names(exits)}
    missing = [c for c in SCORED_COLUMNS if c not in columns]
    if missing:
        raise ResultsError(
            f"the exit records lack the columns {missing}: the scores need {list(SCORED_COLUMNS)}"
        )
    columns.setdefault("type", np.full(len(columns["t"]), config.grains.name))
    return scoring.score_records(config, {chute: columns}, chutes=[chute])[chute]


SCORED_COLUMNS = ("t", "x", "vy", "angle")
"""The exit records' columns the scores read (``type`` too, for a mixture)."""
