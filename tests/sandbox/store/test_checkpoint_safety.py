"""Resuming a run folder from someone else never runs code from it: checkpoints are
data, read with ``allow_pickle=False`` and checked, and the space is rebuilt from them."""

from __future__ import annotations

import dataclasses
import io
import pickle
from pathlib import Path

import numpy as np
import pytest

from sandbox.app.cli import main
from sandbox.app.experiment import run_experiment
from sandbox.config import ExperimentConfig, FeedConfig, ScoreConfig
from sandbox.errors import ResultsError
from sandbox.geometry import StraightChute
from sandbox.model.state import dump_state, load_state
from sandbox.store.checkpoints import Checkpoints, result_from_bytes, result_to_bytes
from sandbox.store.folder import read_json, write_json

CONFIG = dataclasses.replace(
    ExperimentConfig(),
    name="safe",
    snapshot_times_s=(0.1,),
    feed=dataclasses.replace(FeedConfig(), batches=4),
    score=ScoreConfig(frames=4, box_m=0.005),
    chutes=(StraightChute(name="s", width_m=0.05, length_m=0.3),),
)


class _Payload:
    """Unpickling this would create the marker file."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self) -> tuple[object, tuple[str]]:
        return (Path.touch, (str(self.marker),))  # type: ignore[return-value]


def _interrupted_folder(tmp_path: Path) -> Path:
    """A complete run turned back into one that did not finish."""
    out = tmp_path / "run"
    run_experiment(CONFIG, out, workers=1, show_progress=False)
    manifest = read_json(out / "manifest.json")
    manifest["status"] = "interrupted"
    write_json(out / "manifest.json", manifest)
    (out / "checkpoints").mkdir()
    return out


def test_a_pickled_payload_in_the_checkpoints_never_runs(tmp_path: Path) -> None:
    out = _interrupted_folder(tmp_path)
    marker = tmp_path / "PWNED"
    for name in ("s.state.pkl", "s.result.pkl"):
        (out / "checkpoints" / name).write_bytes(pickle.dumps(_Payload(marker)))
    assert main(["run", "--resume", str(out), "--quiet"]) == 0
    assert not marker.exists()
    assert read_json(out / "manifest.json")["status"] == "complete"


@pytest.mark.parametrize("name", ["s.state.npz", "s.result.npz"])
def test_an_object_array_in_a_checkpoint_is_refused_unrun(
    tmp_path: Path, name: str, capsys: pytest.CaptureFixture[str]
) -> None:
    out = _interrupted_folder(tmp_path)
    marker = tmp_path / "PWNED"
    buf = io.BytesIO()
    np.savez(buf, meta=np.array([_Payload(marker)], dtype=object))  # a pickle inside the npz
    (out / "checkpoints" / name).write_bytes(buf.getvalue())
    assert main(["run", "--resume", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("chute run: error:") and "chute" in err[-1]
    assert not marker.exists()


def test_a_checkpoint_round_trips_and_damage_is_named() -> None:
    from sandbox.model import world
    from sandbox.model.state import LoopState

    space = world.make_space(CONFIG.physics, CONFIG.mixture, 10)
    world.add_walls(space, CONFIG.chutes[0], CONFIG.mixture)
    st = LoopState(space=space, rng=np.random.default_rng(5), step=7, entered=1)
    body, shape = world.add_grain(space, CONFIG.grains, 0.01, 0.02, 0.3, 0.4, 1.0, 0.0, 0)
    body.angular_velocity = 2.5
    st.on_chute[body.id] = (0, 0, body, shape, 1.0)
    st.rows.append(np.arange(10, dtype=float))
    back = load_state(dump_state(st), CONFIG, CONFIG.chutes[0])
    (gid, batch, b2, _, scale) = next(iter(back.on_chute.values()))
    assert (gid, batch, scale, back.step, back.entered, back.resumed) == (0, 0, 1.0, 7, 1, 1)
    assert (tuple(b2.position), tuple(b2.velocity), b2.angular_velocity) == (
        (0.01, 0.02),
        (0.3, 0.4),
        2.5,
    )
    assert back.rng.bit_generator.state == st.rng.bit_generator.state
    np.testing.assert_array_equal(back.rows[0], st.rows[0])
    with pytest.raises(ResultsError, match="not a chute checkpoint"):
        load_state(b"not an npz", CONFIG, CONFIG.chutes[0])
    # a checkpoint of another configuration (a second grain type) is refused
    from sandbox.config import GrainConfig

    mixed = dataclasses.replace(
        CONFIG, grain_types=(GrainConfig(name="stone", fraction=0.1, diameter_m=1e-3),)
    )
    with pytest.raises(ResultsError, match="not this configuration's pairs"):
        load_state(dump_state(st), mixed, CONFIG.chutes[0])


def test_a_result_round_trips(tmp_path: Path) -> None:
    from sandbox.model.pool import simulate_all

    r = simulate_all(CONFIG, workers=1)[0]
    back = result_from_bytes(result_to_bytes(r))
    assert back.chute == r.chute and back.invariants == r.invariants
    for k in r.exits:
        np.testing.assert_array_equal(back.exits[k], r.exits[k])
    ck = Checkpoints(tmp_path / "ck")
    ck.save_result(r)
    (tmp_path / "link.result.npz").symlink_to(ck.result_path("s"))
    link = Checkpoints(tmp_path)
    with pytest.raises(ResultsError, match="not a regular file"):
        link.result("link")


def _npy() -> bytes:
    buf = io.BytesIO()
    np.save(buf, np.arange(5.0))
    return buf.getvalue()


@pytest.mark.parametrize(
    "blob",
    [b"PK\x03\x04 torn zip", b"\x00" * 64, _npy(), b""],
    ids=["torn zip", "garbage", "a .npy", "empty"],
)
def test_a_torn_or_foreign_checkpoint_is_one_clear_error(blob: bytes) -> None:
    """Truncated or garbage ``.state.npz`` and ``.result.npz``, and a ``.npy`` given as
    one: a ResultsError naming what is wrong, never ``BadZipFile`` or ``AttributeError``."""
    with pytest.raises(ResultsError, match="not a chute checkpoint"):
        load_state(blob, CONFIG, CONFIG.chutes[0])
    with pytest.raises(ResultsError, match="does not hold a chute result"):
        result_from_bytes(blob, "x.result.npz")


def test_a_result_cut_short_is_one_clear_error() -> None:
    from sandbox.model.pool import simulate_all

    blob = result_to_bytes(simulate_all(CONFIG, workers=1)[0])
    with pytest.raises(ResultsError, match="does not hold a chute result"):
        result_from_bytes(blob[: len(blob) // 2], "x.result.npz")
