"""Inputs that gave a traceback instead of one line: a kind that is a list or a table,
deeply nested TOML and JSON, a dict where a configuration belongs, exit records without
a column the scores need, bad worker counts; and numpy scalars, which are accepted
where their Python values are."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import continuum
import sandbox
from sandbox.errors import ConfigError, ResultsError

SMALL = {"feed": {"batches": 2}, "score": {"frames": 4, "box_m": 0.005},
         "chutes": [{"kind": "straight", "width_m": 0.05, "length_m": 0.3}]}  # fmt: skip


@pytest.mark.parametrize("kind", [["straight"], {"a": 1}])
def test_a_chute_kind_that_is_a_list_or_a_table(kind: object) -> None:
    with pytest.raises(ConfigError, match=r"chutes\[0\]\.kind = .* is not allowed: one of"):
        sandbox.configure(chutes=[{"kind": kind}])


@pytest.mark.parametrize("where", ["diagram", "boundary"])
def test_a_continuum_kind_that_is_a_list(where: str) -> None:
    case = {"name": "x", "nu": 0.01, "diagram": {"kind": "gamma"},
            "grid": {"x_left": 0.0, "x_right": 1.0, "cells": 50}, "scheme": {},
            "initial": {"kind": "step", "left": "0.2+", "right": "0.5+", "x0": 0.5},
            "boundary": {"left": {"kind": "wall"}, "right": {"kind": "wall"}},
            "output": {"times": [0.0, 0.1]}}  # fmt: skip
    if where == "diagram":
        case["diagram"] = {"kind": ["thesis"]}
    else:
        case["boundary"] = {"left": {"kind": ["wall"]}, "right": {"kind": "wall"}}
    with pytest.raises(ValueError, match="kind = .* is not allowed"):
        continuum.run_case(case)


def test_deeply_nested_toml_is_one_line(tmp_path: Path) -> None:
    path = tmp_path / "deep.toml"
    path.write_text("a = " + "[" * 5000 + "]" * 5000 + "\n")
    with pytest.raises(ConfigError, match="nested too deeply"):
        sandbox.load(path)


def test_a_deeply_nested_manifest_is_one_line(tmp_path: Path) -> None:
    run = sandbox.simulate(sandbox.configure(SMALL)).save(tmp_path / "run")
    (run / "manifest.json").write_text('{"x": ' + "[" * 100_000 + "]" * 100_000 + "}")
    with pytest.raises(ResultsError, match="is not valid JSON"):
        sandbox.load_result(run)


def test_a_manifest_that_is_not_utf8_names_the_file_and_the_cause(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from sandbox.app.cli import main

    run = sandbox.simulate(sandbox.configure(SMALL)).save(tmp_path / "run")
    secret = b'{"status": "complete", "token": "s3cr\xff\xfet"}'
    (run / "manifest.json").write_bytes(secret)
    for read in (sandbox.load_result,):
        with pytest.raises(ResultsError) as info:
            read(run)
        message = str(info.value)
        assert str(run / "manifest.json") in message and "is not UTF-8 text" in message
        assert "s3cr" not in message and "\n" not in message
    for command in ("score", "report", "compare"):
        assert main([command, str(run)]) == 2
        err = capsys.readouterr().err
        assert "manifest.json is not UTF-8 text" in err and "s3cr" not in err, err


def test_simulate_of_a_dict_names_what_it_needs() -> None:
    with pytest.raises(ConfigError, match="config = a dict is not allowed: an ExperimentConfig"):
        sandbox.simulate({"feed": {"batches": 2}})  # type: ignore[arg-type]


@pytest.mark.parametrize("workers", [0, -1, 1.5, "2", True])
def test_bad_worker_counts_are_refused(workers: object) -> None:
    with pytest.raises(ConfigError, match="workers = .* is not allowed: a whole number >= 1"):
        sandbox.simulate(sandbox.configure(SMALL), workers=workers)  # type: ignore[arg-type]


def test_exit_records_without_a_scored_column() -> None:
    config = sandbox.configure(SMALL)
    ex = sandbox.simulate(config).exits["straight"]
    with pytest.raises(ResultsError, match=r"lack the columns \['vy', 'angle'\]"):
        sandbox.score({k: ex[k] for k in ("t", "x")}, config)


def test_numpy_scalars_are_taken_as_their_values() -> None:
    feed = {"equal_throughput": np.bool_(False), "batches": np.int32(2)}
    a = sandbox.configure(seed=np.int64(3), physics={"incline_deg": np.float32(45.0)}, feed=feed)
    b = sandbox.configure(seed=3, physics={"incline_deg": 45.0},
                          feed={"equal_throughput": False, "batches": 2})  # fmt: skip
    assert sandbox.config.to_toml(a) == sandbox.config.to_toml(b)
    assert sandbox.simulate(sandbox.configure(SMALL), workers=np.int64(1)).chutes == ["straight"]
    assert json.loads(json.dumps(sandbox.config.to_dict(a)))["seed"] == 3


def test_save_refuses_records_a_folder_could_not_hold(tmp_path: Path) -> None:
    result = sandbox.simulate(sandbox.configure(SMALL))
    result.exits["straight"]["vy"][3] = np.nan
    with pytest.raises(ResultsError, match="column 'vy' holds values that are not finite"):
        result.save(tmp_path / "nan")
    assert not (tmp_path / "nan").exists()


def test_save_refuses_records_changed_after_the_run(tmp_path: Path) -> None:
    import dataclasses

    result = sandbox.simulate(sandbox.configure(SMALL))
    cut = dataclasses.replace(result, exits={"straight": result.exits["straight"][:10]})
    with pytest.raises(ResultsError, match="10 exit records, and its summary counts"):
        cut.save(tmp_path / "cut")


def test_a_status_this_toolkit_does_not_write_is_never_echoed(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import json

    from sandbox.app.cli import main
    from sandbox.store.run_folder import folder_status

    run = sandbox.simulate(sandbox.configure(SMALL)).save(tmp_path / "run")
    manifest = json.loads((run / "manifest.json").read_text())
    for status, said in (("token-4f2a", "unknown"), ("interrupted", "interrupted")):
        manifest["status"] = status
        (run / "manifest.json").write_text(json.dumps(manifest))
        assert folder_status(run) == said
        assert main(["report", str(run)]) == 2
        err = capsys.readouterr().err
        assert f"the run is {said}, not complete" in err and "token" not in err, err
