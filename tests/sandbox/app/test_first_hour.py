"""A sorter engineer's first hour, item by item: each test failed before its fix.

Equal throughput per chute or per metre of inlet width; chutes of different inclines in
one run (against the closed form of frictionless sliding); runs compared across
experiments; the messages of an interrupted run and of a width in millimetres; the
terminal's tables with long names; the default run's silence; the extras."""

from __future__ import annotations

import json
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

import sandbox
from sandbox.app.cli import main
from sandbox.app.parser import COMMANDS
from sandbox.app.tables import score_table
from sandbox.errors import ConfigError
from tests.helpers import ROOT

TWO_WIDTHS = [
    {"kind": "straight", "name": "wide", "width_m": 0.3, "length_m": 0.3},
    {"kind": "straight", "name": "narrow", "width_m": 0.04, "length_m": 0.3},
]


def _rates(config: sandbox.ExperimentConfig) -> dict[str, dict[str, float]]:
    from sandbox.app.scoring import throughput

    return {c.name: throughput(config, c.name) for c in config.chutes}


def test_per_width_feeds_equal_grains_per_metre_of_inlet() -> None:
    config = sandbox.configure(feed={"batches": 2, "equal_throughput": "per_width"},
                               chutes=TWO_WIDTHS)  # fmt: skip
    r = _rates(config)
    per_m = [v["feed_rate_grains_s"] / v["inlet_width_m"] for v in r.values()]
    # the narrow line is rounded to whole grains: within one grain of the wide one's density
    assert per_m[1] == pytest.approx(per_m[0], abs=1.0 / 0.04 / config.feed.delay_s)
    assert r["wide"]["feed_rate_grains_s"] / r["narrow"]["feed_rate_grains_s"] == pytest.approx(
        0.3 / 0.04, rel=0.05
    )


def test_per_chute_and_true_feed_equal_grains_per_second() -> None:
    for rule in (True, "per_chute"):
        config = sandbox.configure(feed={"batches": 2, "equal_throughput": rule},
                                   chutes=TWO_WIDTHS)  # fmt: skip
        assert len({v["feed_rate_grains_s"] for v in _rates(config).values()}) == 1
        assert config.feed.throughput_rule == "per_chute"


def test_per_width_scales_a_continuous_feed_by_the_inlet_width() -> None:
    feed = {"kind": "continuous", "rate_t_h": 0.01, "duration_s": 0.1,
            "equal_throughput": "per_width"}  # fmt: skip
    r = _rates(sandbox.configure(feed=feed, chutes=TWO_WIDTHS))
    assert r["narrow"]["feed_rate_t_h"] == pytest.approx(0.01 * 0.04 / 0.3, rel=1e-12)
    assert r["narrow"]["feed_rate_t_h_per_m"] == pytest.approx(r["wide"]["feed_rate_t_h_per_m"])


@pytest.mark.parametrize("bad", ["per_metre", 1, "true", ["per_chute"]])
def test_an_unknown_rule_is_one_line(bad: object) -> None:
    with pytest.raises(ConfigError, match="feed.equal_throughput = .* is not allowed: one of"):
        sandbox.configure(feed={"equal_throughput": bad})


def test_the_rule_used_is_said_by_the_summary_and_the_run(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    path = tmp_path / "w.toml"
    path.write_text(
        '[feed]\nbatches = 3\nequal_throughput = "per_width"\n[score]\nframes = 4\n'
        "box_m = 0.005\n"
        + "".join(
            f"[[chutes]]\nkind = 'straight'\nname = '{c['name']}'\nwidth_m = {c['width_m']}\n"
            f"length_m = {c['length_m']}\n"
            for c in TWO_WIDTHS
        )
    )
    assert main(["run", str(path), "--out", str(tmp_path / "r"), "--quiet"]) == 0
    out = capsys.readouterr()
    summary = json.loads((tmp_path / "r" / "summary.json").read_text())
    assert summary["equal_throughput"] == "per_width"
    assert "per metre of inlet width" in summary["equal_throughput_means"]
    assert "equal throughput: equal grains per second per metre of inlet width" in out.out
    assert "throughput_warning" not in summary  # equal per metre, as asked


def _exit_speeds(incline: float, result: sandbox.RunResult, name: str) -> tuple[float, float]:
    """The chute's mean exit speed down the chute and frictionless sliding's closed form
    for its feed: v = sqrt(v0^2 + 2 g sin(incline) h), h from the feed line to the exit,
    v0 uniform on [0, 0.1] m/s."""
    g = 9.81 * math.sin(math.radians(incline))
    v0 = np.linspace(0.0, 0.1, 10_001)
    drop = 0.3 - 0.002  # from the feed line (feed.spawn_y_m) to the exit
    expected = float(np.mean(np.sqrt(v0**2 + 2 * g * drop)))
    return float(np.mean(result.exits[name]["vy"])), expected


def test_two_chutes_of_different_inclines_in_one_run() -> None:
    chutes = [
        {"kind": "straight", "name": "steep", "width_m": 0.1, "length_m": 0.3},
        {"kind": "straight", "name": "flat", "width_m": 0.1, "length_m": 0.3,
         "incline_deg": 45.0},
    ]  # fmt: skip
    config = sandbox.configure(feed={"batches": 3, "delay_s": 0.05}, chutes=chutes,
                               score={"frames": 4, "box_m": 0.005})  # fmt: skip
    assert config.physics.incline_deg == 60.0  # the physics section's value: the default
    result = sandbox.simulate(config)
    for name, incline in (("steep", 60.0), ("flat", 45.0)):
        got, want = _exit_speeds(incline, result, name)
        # grains collide, but a collision keeps the mean of the down-chute speed up to the
        # curvature of sqrt across the inlet speeds (under 0.1%)
        assert got == pytest.approx(want, rel=2e-3), name
        assert result.summary["chutes"][name]["incline_deg"] == incline
    # equal throughput keeps its meaning: both fed the same grains per second
    rates = {c["feed_rate_grains_s"] for c in result.summary["chutes"].values()}
    assert len(rates) == 1


@pytest.mark.parametrize("bad", [0.0, 91.0, math.inf, "steep", True])
def test_a_bad_chute_incline_is_one_line(bad: object) -> None:
    chute = {"kind": "straight", "width_m": 0.1, "incline_deg": bad}
    with pytest.raises(ConfigError, match=r"chutes\.straight\.incline_deg = .* is not allowed"):
        sandbox.configure(chutes=[chute])


def test_a_chute_without_an_incline_writes_the_config_it_always_did() -> None:
    text = sandbox.config.to_toml(sandbox.configure())
    assert "incline_deg" not in text.split("[[chutes]]", 1)[1] and "large" not in text


def _run(tmp_path: Path, name: str, chutes: list[dict[str, object]], batches: int = 3) -> Path:
    config = sandbox.configure(name=name, feed={"batches": batches}, chutes=chutes,
                               score={"frames": 4, "box_m": 0.005})  # fmt: skip
    return sandbox.simulate(config).save(tmp_path / name)


def test_score_pairs_chutes_of_two_runs_by_name(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    a = _run(tmp_path, "a", [{"kind": "straight", "name": "mine", "width_m": 0.05,
                              "length_m": 0.3}])  # fmt: skip
    b = _run(tmp_path, "b", [{"kind": "straight", "name": "theirs", "width_m": 0.05,
                              "length_m": 0.3}], batches=4)  # fmt: skip
    assert main(["score", str(a), str(b)]) == 2
    assert "--chutes NAME_A:NAME_B" in capsys.readouterr().err
    assert main(["score", str(a), str(b), "--chutes", "mine:theirs", "--json"]) == 0
    got = json.loads(capsys.readouterr().out)
    assert list(got) == ["mine:theirs"] and math.isfinite(got["mine:theirs"]["d"])
    assert "their [feed] differ" in got["mine:theirs"]["not_like_for_like"]
    assert main(["score", str(a), str(b), "--chutes", "mine:theirs"]) == 0
    assert "not like for like: their [feed] differ" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("pairs", "words"),
    [("mine", "NAME_A:NAME_B pairs"), ("mine:nope", "has no scored chute 'nope'"),
     ("a:b:c", "NAME_A:NAME_B pairs")],
)  # fmt: skip
def test_bad_chute_pairs_are_one_line(tmp_path: Path, capsys, pairs: str, words: str) -> None:  # type: ignore[no-untyped-def]
    a = _run(tmp_path, "a", [{"kind": "straight", "name": "mine", "width_m": 0.05,
                              "length_m": 0.3}])  # fmt: skip
    assert main(["score", str(a), str(a), "--chutes", pairs]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and words in err[0]


def test_rerunning_an_interrupted_runs_command_names_resume(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "r"
    out.mkdir()
    (out / "manifest.json").write_text(json.dumps({"format_version": 1, "status": "interrupted"}))
    assert main(["run", "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert f"chute run --resume {out}" in err and "interrupted" in err


def test_a_width_in_millimetres_is_refused_unless_asked_for() -> None:
    with pytest.raises(ConfigError, match=r"width_m = 40.0 is not allowed: at most 5 metres"):
        sandbox.configure(chutes=[{"kind": "straight", "width_m": 40}])
    chute = sandbox.configure(chutes=[{"kind": "straight", "width_m": 40, "large": True,
                                       "length_m": 10}]).chutes[0]  # fmt: skip
    assert chute.width_m == 40 and chute.large


def test_long_chute_names_keep_the_tables_columns() -> None:
    score = {"yield_loss": 0.01, "n": 5, "feed_rate_grains_s": 100.0, "collateral_hits": 0.1,
             "p_no_collateral": 0.9, "collateral_index": 1.0, "c": 0.0, "c_donnelly": 0.0,
             "c_donnelly_se": 0.01, "dispersion": 1.0, "m": 1.0, "noise": 0.1}  # fmt: skip
    long = "a-very-long-chute-name-of-thirty"
    lines = score_table({long: score, "short": score}).splitlines()
    assert len(lines[0]) == len(lines[2]) == len(lines[3])  # header and rows line up


def test_the_default_configuration_asks_for_no_snapshot_it_cannot_take() -> None:
    config = sandbox.ExperimentConfig()
    # every grain of the default run has left by 0.9 s (the bent chute's last at 0.897 s)
    assert max(config.snapshot_times_s) <= 0.6


def test_compare_help_names_the_particle_model_the_default() -> None:
    text = COMMANDS["compare"].description
    assert "the particle model (the default model" in text
    assert "chutes of constant width" not in text


def test_the_notebook_extra_installs_what_the_notebook_needs() -> None:
    extras = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    names = {d.split(">")[0].split("=")[0] for d in extras["optional-dependencies"]["notebook"]}
    assert {"jupyterlab", "nbconvert", "ipykernel"} <= names


def test_sweeps_are_not_committed() -> None:
    assert "sweeps/" in (ROOT / ".gitignore").read_text().splitlines()


def test_the_report_says_which_equal_throughput_rule_was_used(tmp_path: Path) -> None:
    run = _run(tmp_path, "r", [{"kind": "straight", "name": "mine", "width_m": 0.05,
                                "length_m": 0.3}])  # fmt: skip
    assert main(["report", str(run)]) == 0
    page = (run / "report.html").read_text()
    assert "Equal throughput: equal grains per second on every chute." in page
    numbers = json.loads((run / "report.json").read_text())
    assert numbers["folder"]["equal_throughput"] == ["equal grains per second on every chute"]
    assert numbers["headline"].startswith("Least yield loss: mine")
