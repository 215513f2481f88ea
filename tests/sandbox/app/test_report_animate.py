"""``chute report`` (numbers equal ``chute score``'s, CIs by an independent path) and
``chute render --animate``."""

from __future__ import annotations

import base64
import io
import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from scipy import stats

from sandbox.app import report, report_data
from sandbox.app import sweep as sw
from sandbox.app.cli import main
from sandbox.app.scoring import score_run
from sandbox.errors import ConfigError, ResultsError
from sandbox.store.folder import read_trajectories
from tests.sandbox.app.test_sweep import TINY
from tests.sandbox.helpers import rerecord


@pytest.fixture(scope="module")
def replicated(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Two settings x two replicates of the two-chute tiny experiment."""
    out = tmp_path_factory.mktemp("report") / "sweep"
    spec = sw.from_dict(
        {"name": "rep", "base": TINY, "replicates": 2, "axes": {"feed.batches": [4, 8]}}
    )
    assert sw.run_sweep(spec, out, workers=2, progress=False).complete == 4
    return out


def test_report_numbers_are_chute_score_numbers(replicated: Path) -> None:
    page = main(["report", str(replicated)])
    assert page == 0
    numbers = json.loads((replicated / "report.json").read_text())
    assert len(numbers["groups"]) == 4  # 2 settings x 2 chutes
    for g in numbers["groups"]:
        assert g["replicates"] == 2
        rescored = [score_run(replicated / "runs" / run)[g["chute"]] for run in g["runs"]]
        for key, *_ in report_data.METRICS:
            assert g["metrics"][key]["values"] == [s[key] for s in rescored]
            assert g["metrics"][key]["mean"] == pytest.approx(np.mean([s[key] for s in rescored]))


def test_confidence_intervals_match_scipy() -> None:
    rng = np.random.default_rng(3)
    v = rng.normal(2.0, 0.5, 5)
    m, lo, hi = report_data.mean_ci(v)
    ref = stats.t.interval(0.95, len(v) - 1, loc=np.mean(v), scale=stats.sem(v))
    assert (lo, hi) == pytest.approx(ref, rel=1e-12)
    assert m == pytest.approx(np.mean(v))
    one = report_data.mean_ci(np.array([1.0]))
    assert one[0] == 1.0 and np.isnan(one[1]) and np.isnan(one[2])


def test_paired_comparison_is_the_t_interval_of_the_differences(replicated: Path) -> None:
    records, _ = report_data.collect(replicated)
    groups = report_data.group(records)
    a, b = groups[0], groups[1]  # the two chutes at the first setting
    assert a.setting == b.setting and a.chute != b.chute
    c = report_data.compare(a, b)
    da, db = a.by_replicate("yield_loss"), b.by_replicate("yield_loss")
    diff = np.array([da[r] - db[r] for r in sorted(da)])
    ref = stats.t.interval(0.95, len(diff) - 1, loc=diff.mean(), scale=stats.sem(diff))
    assert c["difference"] == pytest.approx(diff.mean())
    assert c["difference_ci"] == pytest.approx(list(ref))
    assert c["relative"] == pytest.approx(diff.mean() / np.mean(list(db.values())))
    text = report_data.sentence(c, "x = 1")
    assert text.startswith(f"At x = 1, the {a.chute} chute gave")
    assert "paired over 2 replicates" in text


def test_report_page_is_self_contained_with_every_section(replicated: Path) -> None:
    path = report.write_report(replicated)
    page = path.read_text()
    for heading in (
        "Ranking",
        "Scores",
        "Collateral ejection",
        "Discriminant between chutes",
        "Scores against the swept parameters",
        "Box counts against box size",
        "Line-scan images",
    ):
        assert f"<h2>{heading}</h2>" in page
    assert not re.search(r"(src|href)=\"(http|file|/)", page)  # nothing outside the page
    images = re.findall(r"data:image/png;base64,([A-Za-z0-9+/=]+)", page)
    # yield figure, one parameter plot, a box-size plot per setting, 2 x 2 line scans
    assert len(images) == 1 + 1 + 2 + 4
    for b64 in images:
        Image.open(io.BytesIO(base64.b64decode(b64))).verify()
    numbers = json.loads(path.with_suffix(".json").read_text())
    for block in numbers["ranking"]:
        for c in block["comparisons"]:
            assert c["text"].replace("&", "&amp;") in page.replace("&#x27;", "'")


def test_box_size_ladder_is_the_replicates_t_interval(replicated: Path) -> None:
    """The report's dispersion and Morisita at each box size: the Student-t interval of
    the replicate runs' own ladders (each recomputed here from its exits and scores)."""
    from sandbox.app.scoring import run_ladders
    from sandbox.store.folder import load_run, read_exits

    numbers = json.loads(report.write_report(replicated).with_suffix(".json").read_text())
    for g in numbers["groups"]:
        per_run = []
        for run in g["runs"]:
            folder = replicated / "runs" / run
            config, _ = load_run(folder)
            scores = json.loads((folder / "summary.json").read_text())["chutes"]
            exits = read_exits(folder / "exits.csv")
            per_run.append(
                run_ladders(config, exits, {g["chute"]: scores[g["chute"]]["scores"]})[g["chute"]]
            )
        assert [r["box_m"] for r in g["ladder"]] == [r.box_m for r in per_run[0]]
        for k, rung in enumerate(g["ladder"]):
            for key in ("dispersion", "morisita"):
                v = np.array([getattr(ladder[k], key) for ladder in per_run])
                half = stats.t.ppf(0.975, len(v) - 1) * stats.sem(v)
                assert rung[key]["mean"] == pytest.approx(v.mean(), rel=1e-12)
                assert rung[key]["lo"] == pytest.approx(v.mean() - half, rel=1e-9)
                assert rung[key]["hi"] == pytest.approx(v.mean() + half, rel=1e-9)
            assert rung["replicates"] == 2


def test_report_of_one_run_folder(replicated: Path, tmp_path: Path) -> None:
    run = next((replicated / "runs").iterdir())
    out = report.write_report(run, tmp_path / "one.html")
    numbers = json.loads(out.with_suffix(".json").read_text())
    assert numbers["folder"]["kind"] == "run"
    scores = score_run(run)
    assert {g["chute"] for g in numbers["groups"]} == set(scores)
    for g in numbers["groups"]:
        assert g["metrics"]["yield_loss"]["values"] == [scores[g["chute"]]["yield_loss"]]
        assert np.isnan(g["metrics"]["yield_loss"]["ci"][0])


def test_report_bad_input(tmp_path: Path, replicated: Path) -> None:
    with pytest.raises(ResultsError, match="neither a sweep folder"):
        report.write_report(tmp_path)
    with pytest.raises(ResultsError, match="not a folder"):
        report.write_report(tmp_path / "nope")
    with pytest.raises(ResultsError, match="ending in .html"):
        report.write_report(replicated, tmp_path / "r.txt")


def test_animation_gif_has_one_frame_per_stored_time(replicated: Path, tmp_path: Path) -> None:
    from sandbox.draw.animation import frame_times

    run = next((replicated / "runs").iterdir())
    times = frame_times(read_trajectories(run / "trajectories.npz"))
    assert main(["render", str(run), "--animate", str(tmp_path / "a.gif"), "--every", "2"]) == 0
    with Image.open(tmp_path / "a.gif") as im:
        n_frames, size = im.n_frames, im.size
    assert n_frames == len(times[::2])
    assert size == (int(round((2.2 * 2 + 0.6) * 100)), int(round(5.6 * 100)))  # readable


def test_animation_flags_are_named_on_the_command_line(
    replicated: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    run = next((replicated / "runs").iterdir())
    for flag in ("--fps", "--every"):
        assert main(["render", str(run), "--animate", str(tmp_path / "a.gif"), flag, "0"]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1
        assert err[0].startswith(f"chute render: error: {flag} = 0 is not allowed")
    assert not (tmp_path / "a.gif").exists()


def test_animation_errors(replicated: Path, tmp_path: Path) -> None:
    from sandbox.app.experiment import animate_run

    run = next((replicated / "runs").iterdir())
    with pytest.raises(ConfigError, match="must end in one of"):
        animate_run(run, tmp_path / "a.avi")
    # the library names its parameters; the command line names its flags
    with pytest.raises(ConfigError, match=r"^fps = 0 is not allowed"):
        animate_run(run, tmp_path / "a.gif", fps=0)
    with pytest.raises(ConfigError, match=r"^every = 0 is not allowed"):
        animate_run(run, tmp_path / "a.gif", every=0)
    assert not list(tmp_path.glob(".a.*"))  # no temporary file left behind


def test_animation_mp4_through_the_shipped_ffmpeg(
    replicated: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import imageio_ffmpeg

    from sandbox.draw.animation import frame_times

    monkeypatch.setenv("PATH", str(tmp_path / "empty"))  # no ffmpeg on the PATH
    run = next((replicated / "runs").iterdir())
    times = frame_times(read_trajectories(run / "trajectories.npz"))
    out = tmp_path / "a.mp4"
    assert main(["render", str(run), "--animate", str(out), "--every", "2"]) == 0
    frames = imageio_ffmpeg.read_frames(str(out))
    meta = next(frames)
    frames.close()  # ends the reading ffmpeg and its pipes
    assert meta["codec"].startswith("h264") and meta["size"] == (500, 560)
    n_frames, _ = imageio_ffmpeg.count_frames_and_secs(str(out))
    assert n_frames == len(times[::2])
    assert not list(tmp_path.glob(".a.*"))


def _summary(run: Path, entry: dict[str, object]) -> None:
    """A summary.json whose first chute (one of the configuration's) has ``entry``."""
    from sandbox import load

    name = load(run / "config.toml").chutes[0].name
    (run / "summary.json").write_text(json.dumps({"chutes": {name: entry}}))


@pytest.mark.parametrize(
    ("damage", "words"),
    [
        (lambda d: (d / "summary.json").unlink(), "summary.json"),
        (lambda d: (d / "summary.json").write_text("{}"), "no table of chutes"),
        (lambda d: _summary(d, {}), "has no scores"),
        (lambda d: _summary(d, {"scores": {"m": 1}}), "lacks the scores"),
        (
            lambda d: (d / "manifest.json").write_text(
                (d / "manifest.json")
                .read_text()
                .replace('"format_version": 1', '"format_version": 99')
            ),
            "format_version is not one this version reads",
        ),
    ],
)
def test_report_of_damaged_run_folders(replicated: Path, tmp_path: Path, damage, words) -> None:
    import shutil

    run = tmp_path / "run"
    shutil.copytree(next((replicated / "runs").iterdir()), run)
    # damaged and recorded again (a forged folder): the summary's own checks speak (with
    # the first records, the changed summary is refused as changed)
    damage(run)
    if (run / "manifest.json").read_text().count('"format_version": 1'):
        rerecord(run)
    with pytest.raises(ResultsError, match=words):
        report.write_report(run)
    assert main(["report", str(run)]) == 2  # a clear error on the command line, no traceback


def test_pair_words_follow_d_id_where_d_disagrees() -> None:
    """Straight against bent on the default run read d = +0.12 ("B more uniform" by d)
    and d_id = -0.76: the words must follow d_id, the density-robust measure."""
    numbers = {
        "pairs": [
            {"setting": {}, "a": "straight", "b": "bent", "d": (0.12, math.nan, math.nan),
             "d_id": (-0.76, math.nan, math.nan), "noise": 0.4, "replicates": 1},
        ]
    }  # fmt: skip
    page = report.pairs_html(numbers)
    row = page.split("<tr>")[-1]
    assert "A more uniform (within the noise)" in row and "B more uniform" not in row
    assert row.index("-0.76") < row.index("A more uniform") < row.index("0.12")
