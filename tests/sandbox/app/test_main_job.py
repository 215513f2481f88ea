"""The README's main job end to end: ``chute run``, ``score``, ``render``."""

from __future__ import annotations

import csv
import json
import struct
import zlib

import pytest

from sandbox import config as cfgmod
from sandbox.app.cli import main
from sandbox.store.folder import EXITS_HEADER


def _png_size(path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    w, h = struct.unpack(">II", data[16:24])
    # the image data decompresses: the file is whole
    idat = b""
    pos = 8
    while pos < len(data):
        n = struct.unpack(">I", data[pos : pos + 4])[0]
        kind = data[pos + 4 : pos + 8]
        if kind == b"IDAT":
            idat += data[pos + 8 : pos + 8 + n]
        pos += 12 + n
    assert len(zlib.decompress(idat)) > 0
    return w, h


def test_counts_are_conserved_and_nothing_escapes(default_run) -> None:
    summary = json.loads((default_run / "summary.json").read_text())
    assert list(summary["chutes"]) == ["straight", "widening", "tapered", "bent"]
    assert sorted(summary["ranking"]) == sorted(summary["chutes"])
    for name, c in summary["chutes"].items():
        assert c["entered"] == c["exited"] + c["remaining"], name
        assert c["escaped"] == 0, name
        assert c["entered"] > 0
    # thesis Fig. 3.15: only half as many grains fit into the widening chute's line, and at
    # equal throughput every chute is fed that many
    assert {c["entered"] for c in summary["chutes"].values()} == {16 * 75}


def test_run_folder_layout(default_run) -> None:
    manifest = json.loads((default_run / "manifest.json").read_text())
    assert manifest["status"] == "complete"
    assert manifest["seed"] == 1
    assert manifest["wall_s"] > 0 and manifest["start"] and manifest["end"]
    assert {"python", "pymunk", "numpy", "scipy", "matplotlib"} <= set(manifest["versions"])
    assert cfgmod.load(default_run / "config.toml") == cfgmod.ExperimentConfig()
    with (default_run / "exits.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert tuple(rows[0]) == EXITS_HEADER
    summary = json.loads((default_run / "summary.json").read_text())
    assert len(rows) == sum(c["exited"] for c in summary["chutes"].values())
    straight = [r for r in rows if r["chute"] == "straight"]
    assert all(0 < float(r["x"]) < 0.3 for r in straight)
    assert all(float(r["y"]) == 1.0 for r in straight)
    pngs = ["snapshot.png", "scores.png", "dispersion.png"]
    for name in [*pngs, *(f"linescan_{c}.png" for c in summary["chutes"])]:
        w, h = _png_size(default_run / name)
        assert w >= 600 and h >= 400, name
    assert not list(default_run.glob(".*.tmp"))  # no leftovers of atomic writes


def test_score_json_matches_summary(default_run, capsys) -> None:
    assert main(["score", str(default_run), "--json"]) == 0
    scores = json.loads(capsys.readouterr().out)
    summary = json.loads((default_run / "summary.json").read_text())
    for name, sc in scores.items():
        assert {
            "n",
            "c",
            "m",
            "noise",
            "c_donnelly",
            "dispersion",
            "collateral_hits",
            "p_no_collateral",
            "yield_loss",
            "collateral_index",
        } <= set(sc)
        assert sc == summary["chutes"][name]["scores"]
        assert sc["n"] == summary["chutes"][name]["exited"]


def test_score_against_itself_gives_d_zero(default_run, capsys) -> None:
    assert main(["score", str(default_run), str(default_run), "--json"]) == 0
    scores = json.loads(capsys.readouterr().out)
    assert all(sc["d"] == 0.0 and sc["d_id"] == 0.0 for sc in scores.values())
    assert main(["score", str(default_run), str(default_run)]) == 0
    assert "A = first run" in capsys.readouterr().out


def test_render_redraws_without_simulating(default_run, tmp_path, capsys) -> None:
    before = (default_run / "exits.csv").read_bytes()
    (default_run / "scores.png").unlink()
    assert main(["render", str(default_run), "--dpi", "60"]) == 0
    assert (default_run / "scores.png").is_file()
    assert (default_run / "exits.csv").read_bytes() == before


def test_output_folder_is_never_overwritten(default_run, capsys) -> None:
    before = (default_run / "summary.json").read_bytes()
    assert main(["run", "--out", str(default_run), "--quiet"]) == 2
    assert "not empty" in capsys.readouterr().err
    assert (default_run / "summary.json").read_bytes() == before


@pytest.mark.parametrize("sub", [[], ["run"], ["score"], ["render"]])
def test_help_explains_options(sub, capsys) -> None:
    with pytest.raises(SystemExit) as ex:
        main([*sub, "--help"])
    assert ex.value.code == 0
    out = capsys.readouterr().out
    assert "usage: chute" in out
    if sub == ["run"]:
        assert "--seed" in out and "--out" in out and "metres" in out


def test_bad_config_is_a_clear_error(tmp_path, capsys) -> None:
    p = tmp_path / "bad.toml"
    p.write_text("[physics]\nrestitution_grain_grain = 2.0\n")
    assert main(["run", str(p), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "physics.restitution_grain_grain = 2.0" in err and "<= 1" in err
    assert not (tmp_path / "o").exists()


def test_score_reports_malformed_results(tmp_path, capsys) -> None:
    assert main(["score", str(tmp_path)]) == 2
    assert "manifest.json does not exist" in capsys.readouterr().err


def test_the_default_run_compares_its_chutes_at_equal_throughput(default_run) -> None:  # type: ignore[no-untyped-def]
    summary = json.loads((default_run / "summary.json").read_text())
    chutes = summary["chutes"]
    rates = {c["feed_rate_grains_s"] for c in chutes.values()}
    assert len(rates) == 1 and len({c["entered"] for c in chutes.values()}) == 1
    assert {c["scores"]["feed_rate_grains_s"] for c in chutes.values()} == rates
    assert all(c["scores"]["n"] == c["exited"] for c in chutes.values())  # grains scored
    assert "throughput_warning" not in summary


def test_unequal_feed_rates_are_flagged(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    path = tmp_path / "unequal.toml"
    path.write_text(
        "[feed]\nbatches = 6\nequal_throughput = false\n"
        "[[chutes]]\nkind = 'straight'\n[[chutes]]\nkind = 'widening'\n"
    )
    assert main(["run", str(path), "--out", str(tmp_path / "run"), "--quiet"]) == 0
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert "fed at different rates" in summary["throughput_warning"]
    assert "widening 3750 grains/s" in summary["throughput_warning"]
    assert "chute run: warning: the chutes are fed at different rates" in capsys.readouterr().err
    from sandbox.app import report

    _, numbers = report.build(tmp_path / "run")
    block = numbers["ranking"][0]
    assert block["throughput_differs"] is True
    assert all(c["text"].startswith("Fed at different rates") for c in block["comparisons"])


def test_the_geometry_sweep_compares_its_chutes_at_equal_throughput() -> None:
    from sandbox.app import sweep as sw
    from sandbox.config.feedline import feed_rate_grains_s
    from tests.helpers import EXAMPLES

    spec = sw.load(EXAMPLES / "sweep_geometry.toml")
    rates = {
        feed_rate_grains_s(p.config.feed, p.config.mixture, c, p.config.line_count)
        for p in spec.points()
        for c in p.config.chutes
    }
    assert rates == {75 / 0.02}
