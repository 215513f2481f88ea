"""What the sandbox's tests share: small configurations that run in seconds."""

from __future__ import annotations

import dataclasses

from sandbox.config import ExperimentConfig, FeedConfig
from sandbox.geometry import StraightChute


def small_config(**feed: object) -> ExperimentConfig:
    """Two short chutes and a few batches: seconds, not minutes."""
    base = ExperimentConfig()
    return dataclasses.replace(
        base,
        name="small",
        snapshot_times_s=(0.2,),
        feed=dataclasses.replace(FeedConfig(), batches=2, **feed),  # type: ignore[arg-type]
        chutes=(
            StraightChute(name="straight", width_m=0.1, length_m=0.3),
            StraightChute(name="narrow", width_m=0.05, length_m=0.3),
        ),
    )


def rerecord(run_dir: object) -> None:
    """Record a run folder's files in its manifest again, as they now are: a folder
    damaged and then made consistent (by hand, or by someone else), so that the
    readers' own checks speak, not the records'."""
    import json
    from pathlib import Path

    from sandbox.store.folder import file_records

    d = Path(str(run_dir))
    manifest = json.loads((d / "manifest.json").read_text())
    manifest["files"] = file_records(d)
    (d / "manifest.json").write_text(json.dumps(manifest))
