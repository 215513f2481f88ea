"""``chute optimize``: the driver against an analytic objective with a known optimum,
kill-and-resume, bad study files, and the physics case whose answer is known."""

from __future__ import annotations

import copy
import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import tomli_w

from sandbox.app import optimize as opt
from sandbox.app import study_file as sf
from sandbox.app.cli import main
from tests.helpers import ROOT
from tests.sandbox.app.analytic import NOISE, OPTIMUM, STUDY, Analytic, value


def test_an_analytic_noisy_objective_is_found(tmp_path: Path) -> None:
    """Validation case 1: a quadratic with noise (standard deviation NOISE a replicate,
    so about 0.012 on a three-replicate mean) in two parameters. Within 30 trials TPE
    ends at a design whose true value is below 0.05: within a fifth of the range of
    each parameter of the optimum, where the range's corners reach 1 to 2."""
    study = sf.from_dict(STUDY)
    ev = Analytic()
    out = opt.run_study(study, tmp_path / "s", ev)
    assert len(out.trials) == 30 and sorted(ev.evaluated) == sorted(set(ev.evaluated))
    best = opt.best_trials(study, out.trials, 1)[0]
    assert value(best.params) < 0.05, best.params
    assert best.user_attrs["yield_loss_se"] < 3 * NOISE
    # the constraint: designs wider than 0.11 remove nothing, and are never the best
    bad = [t for t in out.trials if t.params["chutes.straight.width_m"] > 0.11]
    assert all(not opt.feasible(t) for t in bad)
    rows = opt.trial_rows(study, out.trials)
    assert [r["trial"] for r in rows] == list(range(30))
    assert all(r["state"] == "complete" for r in rows)
    assert OPTIMUM  # the optimum is inside the bounds (it is what the test looks for)


def test_the_first_trial_is_the_base_design_where_the_bounds_hold_it(tmp_path: Path) -> None:
    """Trial 0 is the chute one has (the base's own values), so that the search never
    ends worse than it on its seeds; where a bound leaves the base outside, trial 0 is
    the sampler's, within the bounds."""
    study = sf.from_dict(dict(STUDY, trials=3))
    assert study.base_design() == {"ejector.open_time_s": 0.002, "chutes.straight.width_m": 0.05}
    out = opt.run_study(study, tmp_path / "s", Analytic())
    first = min(out.trials, key=lambda t: t.number)
    assert first.number == 0 and first.params == study.base_design()
    params = dict(STUDY["parameters"], **{"chutes.straight.width_m": {"low": 0.06, "high": 0.12}})
    outside = sf.from_dict(dict(STUDY, trials=3, parameters=params))
    assert outside.base_design() is None
    out = opt.run_study(outside, tmp_path / "t", Analytic())
    first = min(out.trials, key=lambda t: t.number)
    assert 0.06 <= first.params["chutes.straight.width_m"] <= 0.12
    whole = sf.Parameter("k", "int", 1, 3)  # what a base value can be, and not be
    assert [whole.holds(v) for v in (2, 2.0, 2.5, float("inf"), True, 4)] == [
        True, True, False, False, False, False]  # fmt: skip


RESUME_SCRIPT = """
import sys
from pathlib import Path
from sandbox.app import optimize as opt, study_file as sf
from tests.sandbox.app.analytic import STUDY, Analytic
study = sf.from_dict(dict(STUDY, trials=30))
print("started", flush=True)
opt.run_study(study, Path(sys.argv[1]), Analytic())
print("done", flush=True)
"""


def _finished(folder: Path) -> list[tuple[int, str, tuple[float, ...]]]:
    study = sf.from_dict(dict(STUDY, trials=30))
    with opt.quiet_optuna():
        trials = opt.open_study(study, folder).get_trials()
    return [(t.number, json.dumps(t.params, sort_keys=True), tuple(t.values or ()))
            for t in trials if t.state.name == "COMPLETE"]  # fmt: skip


def test_a_study_killed_at_random_moments_ends_with_the_trials_of_an_unbroken_one(
    tmp_path: Path,
) -> None:
    """Validation case 3: SIGKILL at random moments, then the same command again, until
    it ends: the same finished trials (numbers, parameters, values) as an unbroken
    study with the same seed and batch, none duplicated."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    argv = [sys.executable, "-c", RESUME_SCRIPT]
    whole = tmp_path / "whole"
    assert subprocess.run([*argv, str(whole)], env=env, capture_output=True).returncode == 0
    rng = random.Random(2)
    for attempt in range(4):  # a fast machine may finish before three kills land: again
        broken = tmp_path / f"broken{attempt}"
        kills = 0
        for _ in range(60):
            proc = subprocess.Popen([*argv, str(broken)], env=env, stdout=subprocess.PIPE,
                                    stderr=subprocess.PIPE)  # fmt: skip
            assert proc.stdout is not None and proc.stdout.readline() == b"started\n"
            time.sleep(rng.uniform(0.3, 1.5))  # opening the study takes ~0.7 s, a round ~0.25 s
            if proc.poll() is None:
                proc.send_signal(signal.SIGKILL)
                kills += 1
            out, err = proc.communicate()
            assert proc.returncode in (0, -signal.SIGKILL), err.decode()[-2000:]
            if b"done" in out:
                break
        if kills >= 3:
            break
    assert kills >= 3, "too few kills landed for this test to mean anything"
    finished = _finished(broken)
    assert finished == _finished(whole)
    assert [n for n, *_ in finished] == list(range(30))


def _write(path: Path, data: dict) -> Path:  # type: ignore[type-arg]
    path.write_text(tomli_w.dumps(data))
    return path


BAD = {
    "unknown key": ({"trails": 4}, "trails is not a known study key"),
    "reversed bounds": ({"parameters": {"ejector.open_time_s": {"low": 0.004, "high": 0.001}}},
                        "parameters.ejector.open_time_s.high = 0.001 is not allowed"),
    "choice not a list": ({"parameters": {"ejector.valves_per_defect": {"choice": 2}}},
                          "parameters.ejector.valves_per_defect.choice = 2 is not allowed"),
    "one replicate": ({"replicates": 1}, "replicates = 1 is not allowed: a whole number from 2"),
    "a score constraint no design meets": (
        {"constraints": [{"score": "removal_efficiency", "min": 1.2}]},
        "no design can meet removal_efficiency"),
    "a parameter constraint outside the bounds": (
        {"constraints": [{"parameter": "ejector.open_time_s", "max": 0.0001}]},
        "no design can meet ejector.open_time_s"),
    "a bound the configuration refuses": (
        {"parameters": {"chutes.straight.width_m": {"low": 0.03, "high": 9.0}}},
        "parameters.chutes.straight.width_m = 9"),
    "an unknown setting": ({"parameters": {"ejector.valve_speed": {"low": 1.0, "high": 2.0}}},
                           "valve_speed"),
}  # fmt: skip


@pytest.mark.parametrize("case", list(BAD))
def test_a_bad_study_file_is_one_line_before_any_run(
    case: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Validation case 4."""
    change, words = BAD[case]
    data = copy.deepcopy(STUDY)
    for k, v in change.items():
        data[k] = v
    out = tmp_path / "out"
    assert main(["optimize", str(_write(tmp_path / "s.toml", data)), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "error" in err[0] and words in err[0], err
    assert not out.exists()


def test_list_elements_and_spline_walls_are_parameters() -> None:
    base = {"chutes": [{"kind": "spline", "name": "s", "width_m": 0.1, "length_m": 0.3,
                        "left_m": [0.0, 0.0, 0.0], "right_m": [0.0, 0.0, 0.0]}]}  # fmt: skip
    study = sf.from_dict({"base": base, "parameters": {
        "chutes.s.left_m[1]": {"low": 0.0, "high": 0.03},
        "chutes.s.right_m[2]": {"low": 0.0, "high": 0.03}}})  # fmt: skip
    cfg = study.config({"chutes.s.left_m[1]": 0.02, "chutes.s.right_m[2]": 0.01}, 0)
    assert cfg.chutes[0].left_m == (0.0, 0.02, 0.0) and cfg.chutes[0].right_m == (0.0, 0.0, 0.01)
    settings = opt.expanded(study, {"chutes.s.left_m[1]": 0.02})
    assert settings == {"chutes.s.left_m": [0.0, 0.02, 0.0]}
    with pytest.raises(Exception, match="chute would close"):
        sf.from_dict({"base": base, "parameters": {
            "chutes.s.left_m[1]": {"low": 0.0, "high": 0.095}}})  # fmt: skip


@pytest.mark.slow
def test_the_taper_study_ends_at_the_widest_outlet(tmp_path: Path) -> None:
    """Validation case 2, a physics answer known in advance: at one feed rate (the
    inlet, and so the feed line, is the same for every design) a wider outlet spreads
    the grains and loses fewer good ones, so the search over the outlet width must end
    within a fifth of its range of the widest the bounds allow (the straight chute's
    width is the limit). 10 trials, 2 replicates each, under a minute on 2 cores."""
    text = (ROOT / "examples" / "optimize_taper.toml").read_text()
    text = text.replace("trials = 20", "trials = 10").replace("replicates = 3", "replicates = 2")
    text = text.replace('"ejector.open_time_s" = { low = 0.0004, high = 0.004, log = true }\n', "")
    study = tmp_path / "taper.toml"
    study.write_text(text)
    out = tmp_path / "out"
    assert main(["optimize", str(study), "--out", str(out), "--quiet", "--no-validate"]) == 0
    spec = sf.load(study)
    with opt.quiet_optuna():
        trials = opt.open_study(spec, out).get_trials()
    best = opt.best_trials(spec, trials, 1)[0]
    lo, hi = 0.03, 0.079
    assert best.params["chutes.tapered.outlet_width_m"] >= hi - 0.2 * (hi - lo), best.params
    assert (out / "best.toml").is_file() and (out / "optimize.html").is_file()


def test_two_objectives_give_a_pareto_front_and_its_figure(tmp_path: Path) -> None:
    """Yield loss against throughput: the front's members dominate no one of each other
    and every trial off it is dominated by one of them."""
    from sandbox.app import optimize_report

    data = dict(copy.deepcopy(STUDY), trials=16, sampler="nsga2")
    data.pop("objective", None)
    data["objectives"] = [{"minimize": "yield_loss"}, {"maximize": "feed_rate_t_h"}]
    study = sf.from_dict(data)
    out = opt.run_study(study, tmp_path / "s", Analytic())
    front = opt.best_trials(study, out.trials, 100)
    ok = [t for t in out.trials if opt.feasible(t)]

    def dominates(a, b) -> bool:  # type: ignore[no-untyped-def]
        return a.values[0] <= b.values[0] and a.values[1] >= b.values[1] and a.values != b.values

    assert front and not any(dominates(a, b) for a in front for b in front)
    assert all(any(dominates(f, t) for f in front) for t in ok if t not in front)
    assert optimize_report.pareto_figure(study, out.trials) is not None
    with opt.quiet_optuna():
        ostudy = opt.open_study(study, tmp_path / "s")
    page = optimize_report.page(study, ostudy, out.trials, None, "words", tmp_path / "s")
    assert "Pareto front" in page and page.count("data:image/png") >= 3


@pytest.mark.parametrize("link", ["rounds", "rounds/0000", "study.db", "study.db-journal"])
def test_a_study_folder_that_links_out_is_refused_and_its_target_untouched(
    tmp_path: Path, link: str
) -> None:
    """A study folder may come from someone else: its round folders, its database and
    SQLite's journal beside it are never followed out of it (a link there would have
    the study write, or SQLite read, wherever it points)."""
    from sandbox.errors import ResultsError
    from sandbox.store.folder import unlock_folder

    study = sf.from_dict(dict(STUDY, trials=4))
    folder = tmp_path / "s"
    opt.prepare(study, folder)
    unlock_folder(folder)
    if (folder / link).is_dir():
        (folder / link).rmdir()
    outside = tmp_path / "outside"
    outside.mkdir()
    (outside / "keep.txt").write_text("mine")
    target = outside if link.startswith("rounds") else outside / "keep.txt"
    (folder / link).parent.mkdir(parents=True, exist_ok=True)
    (folder / link).symlink_to(target)
    with pytest.raises(ResultsError, match="is a symbolic link"):
        opt.run_study(study, folder, Analytic())
    assert sorted(p.name for p in outside.iterdir()) == ["keep.txt"]
    assert (outside / "keep.txt").read_text() == "mine"


class _Died(BaseException):
    """The process dying at a storage write: nothing after it is written."""


@pytest.mark.parametrize(
    "method,k",
    [("set_trial_state_values", 1), ("set_trial_state_values", 14),
     ("set_trial_state_values", 15), ("set_trial_user_attr", 20),
     ("set_trial_system_attr", 2), ("enqueue_trial", 8)],
)  # fmt: skip
def test_a_stop_at_any_write_of_the_study_resumes_to_the_unbroken_trials(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, method: str, k: int
) -> None:
    """Validation case 3 at chosen moments: the study dies just before its k-th call of
    one storage write, and runs again to the end. A trial enqueued and not yet started
    (a stop before the write that starts it) used to be skipped by the count of trials
    asked: the next number's parameters went to it, or its empty parameters reached the
    evaluator (a KeyError); the random-moment test above met both once in a few runs."""
    import optuna
    from optuna.storages import RDBStorage

    study = sf.from_dict(dict(STUDY, trials=15))
    owner = optuna.Study if method == "enqueue_trial" else RDBStorage

    def trials(folder: Path) -> list[tuple[int, str, str, tuple[float, ...]]]:
        with opt.quiet_optuna():
            got = opt.open_study(study, folder).get_trials()
        return [(t.number, t.state.name, json.dumps(t.params, sort_keys=True),
                 tuple(t.values or ())) for t in got]  # fmt: skip

    opt.run_study(study, tmp_path / "whole", Analytic())
    real, calls = getattr(owner, method), [0]

    def dies(*a: object, **kw: object) -> object:
        calls[0] += 1
        if calls[0] == k:
            raise _Died
        return real(*a, **kw)

    with monkeypatch.context() as m:
        m.setattr(owner, method, dies)
        with pytest.raises(_Died):
            opt.run_study(study, tmp_path / "broken", Analytic())
    opt.run_study(study, tmp_path / "broken", Analytic())
    assert trials(tmp_path / "broken") == trials(tmp_path / "whole")
