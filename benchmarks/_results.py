"""Results as data: what a benchmark or study measured, written to
``docs/results/<name>.json`` with where it came from (date, cores, commit, command), for
the documentation's Results pages to render (``docs/_ext/chute_docs.py``)."""

from __future__ import annotations

import datetime as _dt
import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "docs" / "results"


def meta(command: str) -> dict[str, Any]:
    """Where a result came from: the date (UTC), the machine's cores, the commit."""
    try:
        commit = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True,
            text=True, check=True,
        ).stdout.strip()  # fmt: skip
    except (OSError, subprocess.CalledProcessError):
        commit = "unknown"
    return {
        "date": _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d"),
        "cores": os.cpu_count(),
        "commit": commit,
        "command": command,
        "python": sys.version.split()[0],
    }


def write(
    name: str, title: str, about: str, command: str, *, tables: list[dict[str, Any]] | None = None,
    values: dict[str, Any] | None = None,
) -> Path:  # fmt: skip
    """``docs/results/<name>.json``: a title, a sentence on what was measured, its
    tables (``{"title", "columns", "rows", "note"}``) and named figures."""
    RESULTS.mkdir(parents=True, exist_ok=True)
    data = {"title": title, "about": about, "meta": meta(command),
            "tables": tables or [], "values": values or {}}  # fmt: skip
    path = RESULTS / f"{name}.json"
    path.write_text(json.dumps(data, indent=2) + "\n")
    return path
