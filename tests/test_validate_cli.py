"""``chute validate``: every case beside its expected value, JSON keys as documented."""

from __future__ import annotations

import json

import pytest

from sandbox import validation
from sandbox.cli import main


def test_quick_validation_passes_and_prints_json(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["validate", "--quick", "--json"]) == 0
    cases = json.loads(capsys.readouterr().out)
    assert len(cases) >= 15
    for name, c in cases.items():
        assert set(c) >= {"measured", "expected", "tolerance", "pass"}, name
        assert c["pass"] is True, name
    escapes = next(c for k, c in cases.items() if k.startswith("escapes"))
    assert escapes["measured"] == 0 and escapes["passages"] > 1000


def test_a_failing_case_fails_the_command(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    fake = {"x": {"measured": 1.0, "expected": 0.0, "tolerance": 0.5, "pass": False}}
    monkeypatch.setattr(validation, "run_cases", lambda quick=False, say=None: fake)
    assert main(["validate"]) == 1
    out = capsys.readouterr().out
    assert "FAIL" in out and "0 of 1 cases pass" in out
