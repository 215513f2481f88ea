"""Run folders and names from someone else: a link in a folder is never followed, and
a name never becomes a path outside the output folder."""

from __future__ import annotations

import base64
from pathlib import Path

import pytest

import sandbox
from sandbox.app.cli import main
from tests.helpers import EXAMPLES
from tests.sandbox.helpers import rerecord

SMALL = {
    "feed": {"batches": 4},
    "score": {"frames": 4, "box_m": 0.005},
    "chutes": [{"kind": "straight", "name": "s", "width_m": 0.05, "length_m": 0.3}],
}


def test_a_linked_image_is_not_embedded_in_the_report(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    run = sandbox.simulate(sandbox.configure(SMALL)).save(tmp_path / "run", images=True)
    secret = tmp_path / "secret.txt"
    secret.write_text("the neighbour's private key")
    (run / "linescan_s.png").unlink()
    (run / "linescan_s.png").symlink_to(secret)
    assert main(["report", str(run)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "symbolic link" in err[0]
    leaked = base64.b64encode(secret.read_bytes()).decode()
    page = run / "report.html"
    assert not page.exists() or leaked not in page.read_text()


def test_a_linked_summary_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    run = sandbox.simulate(sandbox.configure(SMALL)).save(tmp_path / "run")
    target = tmp_path / "elsewhere.json"
    (run / "summary.json").rename(target)
    (run / "summary.json").symlink_to(target)
    assert main(["report", str(run)]) == 2
    assert "symbolic link" in capsys.readouterr().err


@pytest.mark.parametrize("name", ["../../x", "/tmp/x", "a/b", ".hidden", "x" * 65, ""])
def test_a_run_name_is_one_safe_path_component(
    name: str, tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    cases = {
        "run": (f"name = {name!r}\n", ["run"]),
        "continuum": (
            (EXAMPLES / "continuum_shock.toml")
            .read_text()
            .replace('name = "translating-shock"', f"name = {name!r}"),
            ["continuum"],
        ),
        "sweep": (f'name = {name!r}\n[axes]\n"seed" = [1, 2]\n', ["sweep"]),
    }
    for what, (text, command) in cases.items():
        path = tmp_path / f"{what}.toml"
        path.write_text(text)
        assert main([*command, str(path), "--quiet"]) == 2, what
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "name = " in err[0] and "one path component" in err[0], err
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "continuum.toml",
        "run.toml",
        "sweep.toml",
    ]
    assert not (tmp_path.parent / "x").exists()


def test_chute_names_are_bounded() -> None:
    with pytest.raises(sandbox.ConfigError, match="at most 64 characters"):
        sandbox.StraightChute(name="c" * 250)


def test_a_summary_naming_a_chute_the_config_lacks(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import json

    run = sandbox.simulate(sandbox.configure(SMALL)).save(tmp_path / "run")
    summary = json.loads((run / "summary.json").read_text())
    summary["chutes"]["ghost"] = summary["chutes"]["s"]
    (run / "summary.json").write_text(json.dumps(summary))
    rerecord(run)  # a forged folder, consistent with its records
    assert main(["report", str(run)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "names chutes ['ghost']" in err[0]


SWEEP = """name = "t"
replicates = 1
[base]
feed.batches = 2
score.frames = 4
score.box_m = 0.005
[[base.chutes]]
kind = "straight"
width_m = 0.05
length_m = 0.3
[axes]
physics.restitution_grain_grain = [0.3, 0.5]
"""


@pytest.fixture(scope="module")
def small_sweep(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    root = tmp_path_factory.mktemp("sweep")
    (root / "sw.toml").write_text(SWEEP)
    assert main(["sweep", str(root / "sw.toml"), "--out", str(root / "sw"), "--quiet",
                 "--workers", "1"]) == 0  # fmt: skip
    return root / "sw.toml", root / "sw"


@pytest.mark.parametrize("linked", ["sweep.toml", "runs", "a run folder"])
def test_a_sweep_folder_links_nowhere(
    linked: str, small_sweep: tuple[Path, Path], tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:  # fmt: skip
    import shutil

    spec, made = small_sweep
    sw = tmp_path / "sw"
    shutil.copytree(made, sw)
    secret = tmp_path / "secret"
    if linked == "sweep.toml":
        secret.write_text('api_token = "s3cret-value"\n')
        (sw / "sweep.toml").unlink()
        (sw / "sweep.toml").symlink_to(secret)
    else:
        inside = sw / "runs" if linked == "runs" else next((sw / "runs").iterdir())
        shutil.move(inside, secret)
        inside.symlink_to(secret)
    before = {p: p.read_bytes() for p in secret.rglob("*") if p.is_file()} if secret.is_dir() \
        else {secret: secret.read_bytes()}  # fmt: skip
    for argv in (["report", str(sw)], ["sweep", str(spec), "--out", str(sw), "--quiet"]):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert "is a symbolic link" in err and "api_token" not in err and "s3cret" not in err, err
    after = {p: p.read_bytes() for p in secret.rglob("*") if p.is_file()} if secret.is_dir() \
        else {secret: secret.read_bytes()}  # fmt: skip
    assert after == before and not (sw / "report.html").exists()
