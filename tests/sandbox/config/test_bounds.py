"""Absurd values are refused up front, in one line naming the key the user wrote, with
the bound and why: never a traceback, an allocation of gigabytes or a failure after
the whole simulation."""

from __future__ import annotations

from pathlib import Path

import pytest

from sandbox.app.cli import main

CASES = [
    ("[score]\nscan_speed_m_s = 1e300\n", "score.scan_speed_m_s = 1e+300"),
    ("[ejector]\njitter_s = 1e300\n", "ejector.jitter_s = 1e+300"),
    ("[score]\nbox_m = 1e-9\n", "score.box_m = 1e-09"),
    ("[score]\nframes = 10000\n", "score.frames = 10000"),
    ("[feed]\ndelay_s = 1e300\n", "feed.delay_s = 1e+300"),
    ("[physics]\nt_max_s = 1e9\n", "physics.t_max_s = 1000000000.0"),
    ("[[chutes]]\nkind = 'straight'\nwidth_m = 1e300\n", "chutes.straight.width_m = 1e+300"),
    ("[[chutes]]\nkind = 'straight'\nwidth_m = 1e6\n", "chutes.straight.width_m = 1000000.0"),
    ("[[chutes]]\nkind = 'straight'\nwidth_m = 1e4\n", "chutes.straight.width_m = 10000.0"),
    ("[[chutes]]\nkind = 'straight'\nwidth_m = 10\n", "chutes.straight.width_m = 10.0"),
    ("[[chutes]]\nkind = 'channelled'\nchannels = 10000000\n", "chutes.channelled.channels"),
    ("[[chutes]]\nkind = 'straight'\nwidth_m = 0.0005\n", "chutes.straight.width_m = 0.0005"),
    ("[[chutes]]\nkind = 'straight'\nlength_m = true\n", "chutes.straight.length_m = True"),
    ("[physics]\nincline_deg = 1.047\n", "physics.incline_deg = 1.047"),
    ("[ejector]\nvalve_pitch_m = true\n", "ejector.valve_pitch_m = True"),
    ("[grains]\ndiameter_m = 1e-9\n", "grains.diameter_m = 1e-09"),
    (
        "[physics]\nt_max_s = 3600\n[feed]\nkind = 'continuous'\nrate_grains_s = 5000\n"
        "v_mean_m_s = 2.0\n",
        "feed.rate_grains_s = 5000.0",
    ),
    (
        "[[chutes]]\nkind = 'polyline'\nlength_m = 1.0\nleft = [[0.0, 0.0], [0.0, 1.0]]\n"
        f"right = [{', '.join(f'[0.3, {k / 10**6}]' for k in range(10**6))}, [0.3, 1.0]]\n",
        "chutes.polyline.right = '1000001 points'",
    ),
]


@pytest.mark.parametrize(("text", "named"), CASES, ids=[c[1][:40] for c in CASES])
def test_an_absurd_value_is_one_line_naming_its_key(
    text: str, named: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "c.toml"
    path.write_text(text)
    assert main(["run", str(path), "--out", str(tmp_path / "out"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert err[0].startswith(f"chute run: error: {named}"), err[0]
    assert " is not allowed: " in err[0]
    assert not (tmp_path / "out").exists()  # refused before any work


def test_a_binary_config_file_is_named(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "c.toml"
    path.write_bytes(bytes(range(256)))
    assert main(["run", str(path), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(path) in err[0], err


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("[grains]\ndiameter_m = 0.05\n", "grains.diameter_m = 0.05 is 50 mm"),
    ],
)
def test_a_likely_unit_mistake_is_warned_in_one_line(
    text: str, words: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "c.toml"
    path.write_text(text + "[physics]\nt_max_s = 0.01\n")  # refused after the warning
    with pytest.warns(UserWarning, match=words):
        assert main(["run", str(path), "--out", str(tmp_path / "out"), "--quiet"]) == 2
