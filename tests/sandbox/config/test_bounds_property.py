"""Every bound a configuration check states, tried at its ends and beyond them: each
configuration so made is refused up front (one ``ConfigError``) or runs a short
simulation to its scores, never a traceback, and never an abort of the process. The
bounds are read from the checks themselves (as the configuration reference page reads
them), so a new key's bounds are tried without a new test."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import textwrap

from tests.helpers import ROOT

sys.path.insert(0, str(ROOT / "docs" / "_ext"))
import chute_docs  # noqa: E402

from sandbox.config import sections  # noqa: E402

SECTIONS = {"[physics]": "physics", "[grains] and each [[grain_types]]": "grains",
            "[feed]": "feed", "[score]": "score", "[ejector]": "ejector"}  # fmt: skip


def _number(text: str) -> float | None:
    """A bound's value: a number, or a constant of the sections' module; None for a
    bound that names another key."""
    text = text.strip()
    try:
        return float(eval(text, {"__builtins__": {}}, vars(sections)))  # noqa: S307
    except Exception:  # noqa: BLE001  # another key's value: not tried here
        return None


def _values(bounds: str) -> list[float]:
    """The ends of a bound and a step beyond each."""
    out = []
    for part in bounds.split(" and "):
        op, _, rest = part.partition(" ")
        v = _number(rest)
        if v is None or not math.isfinite(v):
            continue
        step = max(abs(v) * 1e-6, 1e-12)
        out += [v, v - step if op.startswith(">") else v + step]
    return out


def cases() -> list[tuple[str, str, float]]:
    found = []
    for title, cls, _ in chute_docs.config_sections():
        section = SECTIONS.get(title)
        if section is None:
            continue
        for key, bounds in chute_docs.field_bounds(cls).items():
            if bounds.startswith("one of"):
                continue
            found += [(section, key, v) for v in _values(bounds)]
    return found


RUNNER = textwrap.dedent(
    """
    import json, sys, warnings
    warnings.simplefilter("ignore")
    import sandbox
    from sandbox.errors import ConfigError
    base = {"feed": {"batches": 2}, "physics": {"t_max_s": 0.05},
            "score": {"frames": 2, "box_m": 0.005},
            "chutes": [{"kind": "straight", "width_m": 0.05, "length_m": 0.1}]}
    for section, key, value in json.loads(sys.stdin.read()):
        settings = {k: dict(v) for k, v in base.items() if k != "chutes"}
        settings.setdefault(section, {})[key] = value
        try:
            config = sandbox.configure(settings, chutes=base["chutes"])
        except ConfigError:
            print("refused", flush=True)
            continue
        try:
            sandbox.simulate(config)
            print("ran", flush=True)
        except BaseException as exc:
            print(f"error {section}.{key}={value!r}: {type(exc).__name__}: {exc}", flush=True)
    """
)


def test_every_stated_bound_is_refused_or_runs() -> None:
    todo = cases()
    assert len(todo) > 40  # the checks' bounds were found
    done = subprocess.run(
        [sys.executable, "-c", RUNNER], input=json.dumps(todo), capture_output=True, text=True,
        timeout=900, cwd=ROOT,
    )  # fmt: skip
    assert done.returncode == 0, f"the process ended with {done.returncode}: {done.stderr[-2000:]}"
    lines = done.stdout.splitlines()
    assert len(lines) == len(todo), done.stderr[-2000:]
    errors = [line for line in lines if line.startswith("error")]
    assert errors == []
    assert {"refused", "ran"} <= set(lines)  # both ends of the property were met
