"""The continuum commands: ``chute riemann`` and ``chute continuum``."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from sandbox.app.cli import main
from tests.helpers import EXAMPLES


def test_riemann_json_lists_the_waves(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    png = tmp_path / "clash.png"
    code = main(["riemann", "--left", "5+", "--right", "4-", "--json", "--plot", str(png)])
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    assert [w["kind"] for w in out["waves"]] == ["shock", "fan", "shock"]
    assert out["waves"][0]["left"] == {"rho": 5.0, "branch": "+"}
    lo, hi = out["waves"][1]["speeds"]
    assert lo < 0 < hi and out["waves"][1]["through"] == "rho_max"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_riemann_table_and_circle(capsys: pytest.CaptureFixture[str]) -> None:
    code = main(
        ["riemann", "--diagram", "circle", "--rho-max", "2", "--left", "1.5+", "--right", "0.5-"]
    )
    assert code == 0
    text = capsys.readouterr().out
    assert text.count("shock") == 2 and "circle" in text


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (["--left", "five", "--right", "4-"], "state = 'five'"),
        (["--left", "16+", "--right", "4-"], "left density = 16.0"),
        (["--diagram", "parabola", "--left", "1", "--right", "2"], "diagram = 'parabola'"),
        (["--diagram", "gamma", "--left", "1+", "--right", "2-"], "closed diagram"),
    ],
)
def test_riemann_bad_input(args: list[str], match: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["riemann", *args]) == 2
    assert match in capsys.readouterr().err


def test_continuum_run_writes_profiles_summary_and_plot(tmp_path: Path) -> None:
    out = tmp_path / "shock"
    assert (
        main(["continuum", str(EXAMPLES / "continuum_shock.toml"), "--out", str(out), "--quiet"])
        == 0
    )
    names = {p.name for p in out.iterdir()}
    assert names == {"config.toml", "profiles.npz", "summary.json", "profiles.png"}
    summary = json.loads((out / "summary.json").read_text())
    assert max(abs(e) for e in summary["mass_error"]) < 1e-12
    with np.load(out / "profiles.npz") as z:
        assert z["rho"].shape == (len(summary["times"]), summary["cells"])
        # the jump moves left at the Rankine-Hugoniot speed -(Q(3) - Q(2)) = -21.59
        x, rho = z["x"], z["rho"]
        k = int(np.flatnonzero(rho[2] > 2.5)[0])
        assert x[k] == pytest.approx(4.5 - 21.59 * 0.1, abs=0.05)
    # a second run into the same folder is refused: nothing is overwritten
    before = (out / "summary.json").read_bytes()
    assert (
        main(["continuum", str(EXAMPLES / "continuum_shock.toml"), "--out", str(out), "--quiet"])
        == 2
    )
    assert (out / "summary.json").read_bytes() == before


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (lambda s: s.replace("cells = 1500", "cells = 0"), "grid.cells"),
        (lambda s: s.replace("order = 2", "order = 2\nflux = 'roe'"), "scheme.flux"),
        (lambda s: s.replace('left = "2-"', 'left = "20-"'), "initial rho"),
        (lambda s: s.replace('kind = "thesis"', 'kind = "square"'), "diagram.kind"),
        (lambda s: s.replace("nu = 1e-4", "nu = -1.0"), "nu"),
        (lambda s: s + "\n[extra]\nx = 1\n", "extra"),
        (lambda s: s.replace("times = [", "times = [-1.0, "), "times"),
    ],
)
def test_continuum_bad_case_files(edit, match: str, tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    path = tmp_path / "case.toml"
    path.write_text(edit((EXAMPLES / "continuum_shock.toml").read_text()))
    assert main(["continuum", str(path), "--out", str(tmp_path / "out"), "--quiet"]) == 2
    assert match in capsys.readouterr().err
    assert not (tmp_path / "out").exists()  # refused before anything is written


def test_a_failing_march_leaves_a_folder_marked_failed(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    # the thesis scheme cannot take a flux boundary: the error comes from the march
    text = (
        (EXAMPLES / "continuum_shock.toml")
        .read_text()
        .replace('name = "godunov"\norder = 2', 'name = "thesis"')
    )
    text = text.replace(
        '[boundary.right]\nkind = "dirichlet"\nrho = 3.0\nbranch = "-"',
        '[boundary.right]\nkind = "flux"\nq = 0.0',
    )
    path = tmp_path / "case.toml"
    path.write_text(text)
    out = tmp_path / "out"
    assert main(["continuum", str(path), "--out", str(out), "--quiet"]) == 2
    assert "flux" in capsys.readouterr().err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "failed" and "thesis scheme" in summary["error"]
