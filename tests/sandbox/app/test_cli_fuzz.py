"""The whole command line under generated input (hypothesis, bounded in examples and
time): generated configurations for ``chute run``, damaged run folders for ``score``,
``render``, ``report``, ``compare`` and ``export``. The only outcomes allowed are exit
status 0, or 2 with one error line on stderr and no traceback."""

from __future__ import annotations

import json
import shutil
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import sandbox
from sandbox.app.cli import main

BASE = {
    "snapshot_times_s": [0.05],
    "trajectory_interval_s": 0.02,
    "physics": {"t_max_s": 0.4},
    "feed": {"batches": 3},
    "score": {"frames": 4, "box_m": 0.005},
    "chutes": [{"kind": "straight", "name": "s", "width_m": 0.04, "length_m": 0.2}],
}

values = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-(10**12), max_value=10**12),
    st.booleans(),
    st.text(max_size=6),
    st.just([]),
)
keys = st.sampled_from(
    [
        ("physics", "dt_s"), ("physics", "t_max_s"), ("physics", "incline_deg"),
        ("feed", "batches"), ("feed", "spacing_m"), ("feed", "delay_s"), ("feed", "kind"),
        ("feed", "rate_grains_s"), ("score", "frames"), ("score", "box_m"),
        ("score", "scan_speed_m_s"), ("ejector", "jitter_s"), ("grains", "diameter_m"),
        ("grains", "shape"), (None, "name"), (None, "seed"), (None, "trajectory_interval_s"),
    ]
)  # fmt: skip


def _outcome(code: int, err: str) -> None:
    assert "Traceback" not in err, err
    if code != 0:
        assert code == 2, (code, err)
        errors = [line for line in err.splitlines() if ": error: " in line]
        assert len(errors) == 1 and err.strip().splitlines()[-1] == errors[0], err


@settings(max_examples=25, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture])  # fmt: skip
@given(edits=st.lists(st.tuples(keys, values), min_size=1, max_size=3))
def test_chute_run_on_generated_configs(edits, capsys) -> None:  # type: ignore[no-untyped-def]
    data = json.loads(json.dumps(BASE))
    for (section, key), value in edits:
        if isinstance(value, float) and value != value:  # NaN: TOML writes it as nan
            value = float("nan")
        (data.setdefault(section, {}) if section else data)[key] = value
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "c.toml"
        try:
            import tomli_w

            path.write_text(tomli_w.dumps(data))
        except (TypeError, ValueError):
            return  # not expressible in TOML
        code = main(["run", str(path), "--out", str(Path(tmp) / "run"), "--quiet"])
        _outcome(code, capsys.readouterr().err)


@pytest.fixture(scope="module")
def small_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    run = tmp_path_factory.mktemp("fuzz") / "run"
    return sandbox.simulate(sandbox.configure(BASE)).save(run, images=True)


FILES = ["manifest.json", "config.toml", "exits.csv", "summary.json", "snapshots.npz",
         "trajectories.npz", "linescan_s.png"]  # fmt: skip
damage = st.sampled_from(["delete", "empty", "truncate", "garbage", "json-list", "link"])
commands = st.sampled_from(["score", "render", "report", "compare", "export"])


@settings(max_examples=40, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture])  # fmt: skip
@given(name=st.sampled_from(FILES), how=damage, command=commands, cut=st.floats(0.0, 1.0))
def test_commands_on_damaged_folders(small_run, capsys, name, how, command, cut) -> None:  # type: ignore[no-untyped-def]
    with tempfile.TemporaryDirectory() as tmp:
        run = Path(tmp) / "run"
        shutil.copytree(small_run, run, symlinks=True)
        path = run / name
        data = path.read_bytes()
        if how == "delete":
            path.unlink()
        elif how == "empty":
            path.write_bytes(b"")
        elif how == "truncate":
            path.write_bytes(data[: int(cut * len(data))])
        elif how == "garbage":
            path.write_bytes(bytes(range(256)) * 4)
        elif how == "json-list":
            path.write_text("[1, 2]")
        else:
            target = Path(tmp) / "elsewhere"
            target.write_bytes(data)
            path.unlink()
            path.symlink_to(target)
        args = {"export": ["export", str(run), "--vtk"]}.get(command, [command, str(run)])
        code = main(args)
        _outcome(code, capsys.readouterr().err)
