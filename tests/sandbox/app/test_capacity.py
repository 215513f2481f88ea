"""``chute capacity``: the ladder, the capacity files and the command's refusals.

The scoring layer is replaced by a synthetic feed whose yield loss grows linearly with
the rate, so the capacities and intervals written are checked against closed forms;
one small real ladder runs through the command line."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import pytest
from scipy import stats

from sandbox import config as cfgmod
from sandbox.app import capacity as cap
from sandbox.app.cli import main
from sandbox.app.sweep import Sweep
from sandbox.config import FeedConfig
from tests.helpers import EXAMPLES
from tests.sandbox.helpers import small_config

SLOPES = {"straight": 2.5, "narrow": 5.0}  # yield loss per t/h
OFFSETS = (-1e-3, 0.0, 1e-3)  # replicate r's shift: sd 1e-3, mean 0


def continuous():
    c = small_config()
    return dataclasses.replace(
        c,
        feed=dataclasses.replace(
            FeedConfig(), kind="continuous", rate_t_h=0.002, duration_s=0.2, v_mean_m_s=0.5
        ),
    )


def synthetic(spec: Sweep, out_dir: Path) -> list[dict[str, str]]:
    """Rows as ``table.csv`` has them, with yield loss ``a r + offset_replicate``."""
    rows = []
    for p in spec.points():
        r = p.config.feed.rate_t_h
        for chute, a in SLOPES.items():
            loss = a * r + OFFSETS[p.replicate]
            rows.append(
                {
                    "run": p.key,
                    "point": str(p.index),
                    "replicate": str(p.replicate),
                    "feed.rate_t_h": f"{r:g}",
                    "chute": chute,
                    "status": "complete",
                    "yield_loss": repr(loss),
                    "collateral_index": repr(1 + 10 * loss),
                }
            )
    return rows


def test_capacity_files_match_the_closed_form_of_a_linear_feed(tmp_path):
    rates = [0.001, 0.002, 0.003, 0.004, 0.005, 0.006]
    target = 0.01
    res = cap.run_capacity(continuous(), rates, 3, target, tmp_path / "lad", synthetic)
    h = stats.t.ppf(0.975, 2) * 1e-3 / math.sqrt(3)
    numbers = json.loads((tmp_path / "lad" / "capacity.json").read_text())
    assert numbers["target_loss"] == target and numbers["unit"] == "t/h"
    assert numbers["order"] == ["straight", "narrow"]  # the higher capacity first
    for chute, a in SLOPES.items():
        got = numbers["chutes"][chute]["capacity"]
        assert got["capacity"] == pytest.approx(target / a, rel=1e-9)
        assert got["ci"] == pytest.approx([(target - h) / a, (target + h) / a], rel=1e-9)
        rungs = numbers["chutes"][chute]["rungs"]["yield_loss"]
        assert [r["rate"] for r in rungs] == rates
        assert [r["replicates"] for r in rungs] == [3] * len(rates)
    assert res.incomplete == 0
    assert res.figure is not None and res.figure.stat().st_size > 10_000
    csv_lines = (tmp_path / "lad" / "capacity.csv").read_text().splitlines()
    assert len(csv_lines) == 1 + len(SLOPES) * len(rates)
    assert csv_lines[0].startswith("chute,rate_t_h,rate_grains_s,replicates,yield_loss,")
    table = cap.capacity_table(res)
    assert "capacity at 1% yield loss" in table and "straight      0.004 t/h (95% CI" in table


def test_the_ladder_is_a_sweep_on_the_rate_with_common_seeds():
    spec = cap.ladder(continuous(), [0.001, 0.002], 2)
    assert spec.keys == ("feed.rate_t_h",)
    pts = spec.points()
    assert [p.config.feed.rate_t_h for p in pts] == [0.001, 0.001, 0.002, 0.002]
    assert pts[0].config.seed == pts[2].config.seed != pts[1].config.seed


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--target-loss", "150%"], "--target-loss '150%' is not allowed: a yield loss above 0"),
        (["--target-loss", "lots"], "--target-loss 'lots' is not allowed"),
        (["--rates", "0.01"], "--rates '0.01' is not allowed: 2 to 50 different feed rates"),
        (["--rates", "0.01,-1"], "--rates '0.01,-1' is not allowed"),
        (["--rates", "0.01,0.01"], "is not allowed: 2 to 50 different"),
        (["--replicates", "1"], "--replicates 1 is not allowed: a whole number from 2 to 100"),
        (["--workers", "0"], "--workers = 0 is not allowed"),
    ],
)
def test_bad_options_get_one_line_before_any_work(tmp_path, capsys, args, message):
    out = tmp_path / "lad"
    code = main(["capacity", str(EXAMPLES / "capacity.toml"), "--out", str(out), *args])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and message in err[0], err
    assert not out.exists()


def test_a_batch_feed_is_refused_with_the_field_named(tmp_path, capsys):
    conf = tmp_path / "batches.toml"
    conf.write_text(cfgmod.to_toml(small_config()))
    code = main(["capacity", str(conf), "--out", str(tmp_path / "lad")])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert err.startswith("chute capacity: error: feed.kind = 'batches' is not allowed")
    assert "'continuous'" in err


@pytest.mark.slow  # eight real runs: CI's validation step runs it
def test_a_real_ladder_through_the_command_line(tmp_path, capsys):
    conf = tmp_path / "c.toml"
    c = continuous()
    c = dataclasses.replace(
        c,
        physics=dataclasses.replace(c.physics, t_max_s=0.45),
        score=dataclasses.replace(c.score, t_start_s=0.2, frames=4),
    )
    conf.write_text(cfgmod.to_toml(c))
    out = tmp_path / "lad"
    args = ["capacity", str(conf), "--rates", "0.003,0.006", "--replicates", "2"]
    code = main([*args, "--out", str(out), "--quiet", "--workers", "2"])
    printed = capsys.readouterr().out
    assert code == 0, printed
    numbers = json.loads((out / "capacity.json").read_text())
    assert set(numbers["chutes"]) == {"straight", "narrow"}
    for chute in ("straight", "narrow"):
        rungs = numbers["chutes"][chute]["rungs"]["yield_loss"]
        assert [r["replicates"] for r in rungs] == [2, 2]
        assert all(0 <= v < 1 for r in rungs for v in r["values"])
        # twice the rate on the same chute: more grains per frame, more collateral
        assert rungs[1]["mean"] > rungs[0]["mean"]
    assert (out / "capacity.png").exists() and (out / "report.html").exists()
    assert "Capacity" in (out / "report.html").read_text()
    # the same command again continues the ladder: nothing is run twice
    code = main([*args, "--out", str(out), "--quiet"])
    assert code == 0
    assert json.loads((out / "capacity.json").read_text()) == numbers
