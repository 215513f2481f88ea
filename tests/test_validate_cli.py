"""``chute validate``: every case beside its expected value, JSON keys as documented."""

from __future__ import annotations

import json

import numpy as np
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


def test_oblique_error_is_first_order_in_v_dt_over_d() -> None:
    """The solver finds a contact only once the disks overlap, so its normal is off by an
    angle of order v_rel dt / d: doubling the step doubles the worst error."""
    errors = [validation.oblique_error(1.0, r * 1e-3) for r in (0.005, 0.01, 0.02)]
    ratios = np.array(errors[1:]) / np.array(errors[:-1])
    np.testing.assert_allclose(ratios, 2.0, rtol=0.1)
    # at a straight chute's 99th-percentile approach speed (0.17 m/s) and the default step
    assert validation.oblique_error(0.17, 2e-5) < 0.01


def test_approach_quantile_matches_numpy() -> None:
    from sandbox.world import Contacts

    rng = np.random.default_rng(0)
    speeds = rng.lognormal(-2.0, 1.0, 5000)
    log = Contacts(0.4)
    for w in speeds:
        log.count_approach(float(w))
    for q in (0.5, 0.9, 0.99):
        # the upper edge of the bin holding the quantile: within one bin (7%) above it
        got, exact = log.approach_quantile(q), float(np.quantile(speeds, q))
        assert exact <= got <= exact * 1.075
