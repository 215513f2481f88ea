"""``chute optimize STUDY.toml``: the search, its check on fresh seeds, and the files a
person reads (the driver is :mod:`sandbox.app.optimize`)."""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ..errors import ConfigError


def _relative(check: dict[str, Any], out_dir: Path) -> dict[str, Any]:
    """The validation's run folders as paths inside the study folder."""

    def rel(folders: list[str]) -> list[str]:
        return [Path(f).relative_to(out_dir).as_posix() for f in folders
                if Path(f).is_relative_to(out_dir)]  # fmt: skip

    out = dict(check)
    if "base_folders" in out:
        out["base_folders"] = rel(out["base_folders"])
    out["designs"] = [dict(r, folders=rel(r.get("folders", []))) for r in out.get("designs", [])]
    return out


def best_words(study: Any, trials: list[Any]) -> str:
    """The best feasible value so far, for the progress bar."""
    from . import study_file as sf
    from .optimize import best_trials

    best = best_trials(study, trials, 1)
    if not best:
        return "none yet"
    key = study.objectives[0][0]
    scale, unit = (100.0, "%") if key in sf.FRACTIONS else (1.0, "")
    return f"{key} {scale * best[0].values[0]:.4g}{unit} (trial {best[0].number})"


def _answer(args: argparse.Namespace, study: Any, trials: list[Any], out: Path, executor: Any,
            workers: int) -> tuple[str, dict[str, Any] | None, list[Any]]:  # fmt: skip
    """After the search: ``trials.csv``, the check on fresh seeds (``validation.json``)
    and ``best.toml``; the answer in words, the check, and the best trial."""
    from .. import config as cfgmod
    from ..store.folder import folder_inside, write_atomic, write_json
    from . import optimize as opt
    from . import optimize_check as chk
    from . import study_file as sf

    opt.write_trials(study, trials, out / "trials.csv")
    check = None
    if not args.no_validate:
        fresh = opt.SweepEvaluator(1 if executor is None else workers, executor,
                                   seed_offset=sf.VALIDATION_OFFSET)  # fmt: skip
        runs = folder_inside(out, out / "validation")
        check = _relative(chk.validate(study, trials, fresh, runs), out)
        write_json(out / "validation.json", check)
    words = chk.headline(study, check) if check else (
        "Not validated on fresh seeds (--no-validate): the best in the search is trial "
        + best_words(study, trials) + ".")  # fmt: skip
    best = opt.best_trials(study, trials, 1)
    if best:
        cfg = chk.best_config(study, study.settings_of(best[0].params))
        write_atomic(out / "best.toml", cfgmod.to_toml(cfg))
    return words, check, best


def cmd_optimize(args: argparse.Namespace, argv: Sequence[str]) -> int:
    """``chute optimize``: search, check and report a design study."""
    from ..model.stop import stop_pool
    from . import optimize as opt
    from . import study_file as sf
    from . import sweep as sw
    from .optimize_report import write_page
    from .progress import TrialProgress

    if args.workers is not None and args.workers < 1:
        raise ConfigError(f"--workers = {args.workers} is not allowed: a whole number >= 1")
    study = sf.load(args.study)
    out = Path(args.out or Path("studies") / study.name)
    address = args.scheduler or os.environ.get(sw.SCHEDULER_ENV)
    if address:
        sw.check_scheduler(address)
    workers = args.workers or (os.cpu_count() or 1)
    where = f"Dask scheduler {address}" if address else f"{workers} local processes"
    print(f"chute optimize: {study.name!r}, {study.trials} designs x {study.replicates} "
          f"replicates, {study.batch} at a time on {where} -> {out}", file=sys.stderr)  # fmt: skip
    client = executor = pool = None
    if address:
        executor, client = sw.dask_executor(address)
    elif workers > 1:
        executor = pool = sw.local_pool(workers, warm=True)  # ready by the first round
    bar: TrialProgress | None = None
    try:
        evaluator = opt.SweepEvaluator(1 if executor is None else workers, executor)
        if not args.quiet:
            bar = TrialProgress(study.trials, 0)

        def told(round_no: int, trials: list[Any]) -> None:
            if bar is not None:
                done = sum(t.state.name in ("COMPLETE", "FAIL") for t in trials)
                bar.told(done, best_words(study, trials))

        outcome = opt.run_study(study, out, evaluator, on_round=told)
        if bar is not None:
            bar.close()
            bar = None
        trials = outcome.trials
        words, check, best = _answer(args, study, trials, out, executor, workers)
        with opt.quiet_optuna():
            ostudy = opt.open_study(study, out)
        page = write_page(study, ostudy, trials, check, words, out)
    except BaseException:
        if pool is not None:
            stop_pool(pool, wait=True)
            pool = None
        raise
    finally:
        if bar is not None:
            bar.close()
        if pool is not None:
            pool.shutdown(wait=True)
        if client is not None:
            client.close()
        opt.release(out)
    print(words)
    n_ok = sum(opt.feasible(t) for t in trials)
    print(f"{len(trials)} trials ({n_ok} feasible); {outcome.told} told now, "
          f"{outcome.asked_before} asked before")  # fmt: skip
    print(f"files: {out / 'trials.csv'}, {page}" + (f", {out / 'best.toml'}" if best else ""))
    if best:
        print(f"run the best design: chute run {out / 'best.toml'}")
    return 0
