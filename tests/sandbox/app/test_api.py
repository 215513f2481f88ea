"""The Python API: the command line's results from a function call, in scripts without
a main guard, saved and loaded back, and documented names that match ``__all__``."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import continuum
import sandbox
from sandbox.app.cli import main
from sandbox.config import to_toml
from sandbox.errors import ConfigError
from sandbox.store.folder import read_exits, read_json
from tests.helpers import ROOT

SMALL = {
    "feed": {"batches": 4},
    "score": {"frames": 4, "box_m": 0.005},
    "chutes": [
        {"kind": "straight", "width_m": 0.05, "length_m": 0.3},
        {"kind": "tapered", "width_m": 0.05, "outlet_width_m": 0.03, "length_m": 0.3,
         "taper_start_m": 0.1, "taper_end_m": 0.2},
    ],
}  # fmt: skip


@pytest.fixture(scope="module")
def small() -> sandbox.RunResult:
    return sandbox.simulate(sandbox.configure(SMALL))


def test_the_api_gives_the_command_lines_records_bit_for_bit(
    small: sandbox.RunResult, tmp_path: Path
) -> None:
    path = tmp_path / "small.toml"
    path.write_text(to_toml(small.config))
    assert main(["run", str(path), "--out", str(tmp_path / "cli"), "--quiet"]) == 0
    cli = read_exits(tmp_path / "cli" / "exits.csv")
    assert set(cli) == set(small.exits) == {"straight", "tapered"}
    for name, api in small.exits.items():
        assert api.dtype["grain_id"] == np.int64 and api.dtype["batch"] == np.int64
        for col in api.dtype.names:
            a, b = api[col], cli[name][col]
            if a.dtype.kind == "f":  # the same bits, not merely close
                assert np.array_equal(a.view(np.uint64), b.astype(np.float64).view(np.uint64))
            else:
                assert np.array_equal(a, b), col
    summary = read_json(tmp_path / "cli" / "summary.json")
    for name in small.chutes:
        assert summary["chutes"][name]["scores"] == small.scores[name]


def test_a_script_without_a_main_guard_runs_silently(tmp_path: Path) -> None:
    script = tmp_path / "plain.py"
    script.write_text(
        "import sandbox\n"
        f"config = sandbox.configure({SMALL!r})\n"
        "result = sandbox.simulate(config)\n"
        "assert result.exits['straight'].size > 0\n"
    )
    done = subprocess.run(
        [sys.executable, str(script)], cwd=tmp_path, capture_output=True, text=True, timeout=300,
        env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"},
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert done.stdout == "" and done.stderr == ""  # no printing unless asked
    assert [p.name for p in tmp_path.iterdir()] == ["plain.py"]  # and no files


def test_save_and_load_give_back_the_result(small: sandbox.RunResult, tmp_path: Path) -> None:
    folder = small.save(tmp_path / "run")
    assert not list(folder.glob("*.png"))  # images only when asked
    back = sandbox.load_result(folder)
    assert back.config == small.config and back.chutes == small.chutes
    for name in small.chutes:
        np.testing.assert_array_equal(back.exits[name], small.exits[name])
        assert back.scores[name] == small.scores[name]
        t_api, t_back = small.trajectories[name], back.trajectories[name]
        np.testing.assert_array_equal(t_back["grain_id"], t_api["grain_id"])
        np.testing.assert_array_equal(t_back["x"], t_api["x"].astype(np.float32))  # as stored
    # the command line reads a saved result as one of its own run folders
    assert main(["score", str(folder), "--json"]) == 0
    with_images = small.save(tmp_path / "drawn", images=True)
    assert (with_images / "linescan_straight.png").is_file()
    with pytest.raises(sandbox.ResultsError, match="not empty"):
        small.save(folder)


def test_configure_checks_as_a_toml_file_does(tmp_path: Path) -> None:
    path = tmp_path / "bad.toml"
    path.write_text("[feed]\nbatches = 0\n")
    with pytest.raises(ConfigError) as from_file:
        sandbox.load(path)
    with pytest.raises(ConfigError) as from_python:
        sandbox.configure(feed={"batches": 0})
    assert str(from_python.value) == str(from_file.value)
    with pytest.raises(ConfigError, match=r"^feed\.colour is not a known key"):
        sandbox.configure(feed={"colour": "red"})
    # keywords merge into a dict's sections; objects stand for their tables
    cfg = sandbox.configure({"feed": {"batches": 2}}, feed={"delay_s": 0.03})
    assert (cfg.feed.batches, cfg.feed.delay_s) == (2, 0.03)
    chute = sandbox.TaperedChute(name="t", width_m=0.25)
    assert sandbox.configure(chutes=[chute]).chutes == (chute,)


def test_scores_from_records_and_their_errors(small: sandbox.RunResult) -> None:
    s = sandbox.score(small.exits["tapered"], small.config, chute="tapered")
    run_scores = dict(small.scores["tapered"])
    assert run_scores.pop("feed_rate_grains_s") == 1250.0  # 25 grains a batch, 0.02 s apart
    for key in ("feed_rate_t_h", "feed_rate_t_h_per_m", "inlet_width_m", "incline_deg"):
        run_scores.pop(key)  # the feed's, which the score of records alone does not know
    assert s.as_dict() == run_scores
    with pytest.raises(ConfigError, match="chute = None is not allowed: the configuration has 2"):
        sandbox.score(small.exits["tapered"], small.config)
    with pytest.raises(sandbox.ResultsError, match=r"chutes \['nope'\] are not in"):
        sandbox.score(small.exits["tapered"], small.config, chute="nope")


def test_to_pandas_keeps_the_whole_numbers(small: sandbox.RunResult) -> None:
    pd = pytest.importorskip("pandas")
    df = small.to_pandas()
    assert len(df) == sum(a.size for a in small.exits.values())
    assert df["grain_id"].dtype == np.int64 and set(df["chute"]) == set(small.chutes)
    assert isinstance(small.to_pandas("trajectories"), pd.DataFrame)


def test_every_drawing_goes_onto_the_axes_given(small: sandbox.RunResult) -> None:
    from matplotlib.figure import Figure

    axes = Figure().subplots(1, 4)
    assert sandbox.draw_linescan(small, "tapered", ax=axes[0]) is axes[0]
    assert sandbox.draw_snapshot(small, "tapered", ax=axes[1]) is axes[1]
    assert sandbox.draw_scores(small, "collateral_index", ax=axes[2]) is axes[2]
    assert sandbox.draw_dispersion(small, "morisita", ax=axes[3]) is axes[3]
    assert all(len(ax.get_children()) > 10 for ax in axes)  # something was drawn on each
    with pytest.raises(ValueError, match="statistic = 'nope' is not allowed"):
        sandbox.draw_dispersion(small, "nope", ax=axes[3])


def test_the_api_reference_lists_exactly_the_public_names() -> None:
    """The documentation's API page documents every public name of ``sandbox`` and
    ``continuum`` (``__version__`` aside), and no other of theirs."""
    text = (ROOT / "docs" / "reference" / "api.md").read_text()
    documented = set(re.findall(r"^\.\. auto\w+:: (?:sandbox|continuum)\.(\w+)$", text, re.M))
    public = (set(sandbox.__all__) | set(continuum.__all__)) - {"__version__"}
    assert documented == public


def test_every_public_function_has_an_example() -> None:
    """Each public function and class of the API carries a doctest (run by the suite)."""
    import inspect

    import sandbox.app.api as api

    names = [getattr(sandbox, n) for n in sandbox.__all__ if n != "__version__"]
    names += [getattr(continuum, n) for n in continuum.__all__]
    names += [api.RunResult.save, api.RunResult.to_pandas]
    lacking = [
        getattr(f, "__qualname__", str(f))
        for f in names
        if inspect.isfunction(f) and ">>>" not in (f.__doc__ or "")
    ]
    assert lacking == []
