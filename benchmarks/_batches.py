"""What the batch studies (``self_forecast.py``, ``half_batches.py``, ``depth_blind.py``)
share: the run folder they read, every batch ``chute compare`` takes put through one
function in a process pool, and how a mean over batches is printed."""

from __future__ import annotations

import math
import tempfile
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

from sandbox import config as cfgmod
from sandbox.compare.batches import compared_batches
from sandbox.compare.settings import CompareSettings
from sandbox.store.folder import read_trajectories


def run_folder(argv: list[str], prefix: str, config_text: str | None = None) -> Path:
    """``argv[1]`` if given; else the default experiment run into a temporary folder, with
    ``config_text`` as its configuration file if given."""
    if len(argv) > 1:
        return Path(argv[1])
    from sandbox.app.cli import main as chute_command

    folder = Path(tempfile.mkdtemp(prefix=prefix))
    args = ["run", "--out", str(folder / "run"), "--quiet"]
    if config_text is not None:
        (folder / "experiment.toml").write_text(config_text)
        args.insert(1, str(folder / "experiment.toml"))
    assert chute_command(args) == 0
    return folder / "run"


def per_batch(
    run: Path, work: Callable[[tuple[Any, ...]], Any], *extra: Any
) -> tuple[Any, dict[str, Any], dict[str, list[Any]]]:
    """The run's configuration and trajectories, and per chute ``work((bg, k0, n_t, chute,
    config, *extra))`` of each batch the comparison takes (``bg`` its grains from frame
    ``k0``, ``n_t`` the frames all share), in the batches' order."""
    config = cfgmod.load(run / "config.toml")
    traj = read_trajectories(run / "trajectories.npz")
    tau0 = CompareSettings().tau0_s
    tasks, names = [], []
    for chute in config.chutes:
        usable, n_t = compared_batches(traj[chute.name], config, tau0)
        tasks += [(bg, k0, n_t, chute, config, *extra) for bg, k0 in usable]
        names += [chute.name] * len(usable)
    with ProcessPoolExecutor() as pool:
        results = list(pool.map(work, tasks))
    out: dict[str, list[Any]] = {c.name: [] for c in config.chutes}
    for name, r in zip(names, results, strict=True):
        out[name].append(r)
    return config, traj, out


def mean_se(a: Any) -> str:
    """The mean over batches of ``a`` (a 1-D array) and its standard error."""
    return f"{a.mean():.3f} +- {a.std(ddof=1) / math.sqrt(a.size):.3f}"
