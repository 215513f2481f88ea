"""``chute validate``: every case beside its expected value, JSON keys as documented."""

from __future__ import annotations

import json

import numpy as np
import pytest

from sandbox.app.cli import main
from sandbox.checks import validation


@pytest.mark.slow  # a long validation run: CI's validation step runs it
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


def test_oblique_impacts_are_exact_with_the_touching_normal() -> None:
    """Chipmunk finds a contact only once the disks overlap, so its normal is off by an
    angle of order v_rel dt / d: doubling the step doubles the worst error (first
    order). Turned to the touching normal, with the contact points on it, the impact is
    the hard-disk law's to round-off at any step and speed."""
    steps = [r * 1e-3 for r in (0.005, 0.01, 0.02)]
    plain = [validation.oblique_error(1.0, dt, touching_normal=False) for dt in steps]
    np.testing.assert_allclose(np.array(plain[1:]) / plain[:-1], 2.0, rtol=0.1)
    assert plain[-1] > 0.005
    for v in (0.17, 1.0, 4.0):
        for dt in steps:
            assert validation.oblique_error(v, dt) < 1e-12


def test_the_touching_normal_keeps_elastic_impacts_elastic() -> None:
    """e = 1 at grazing offsets: the kinetic energy of the pair to round-off, and no spin
    (contact points left off the new normal would put a lever arm under the impulse)."""
    import dataclasses
    import math
    import warnings

    from sandbox.config import GrainConfig, PhysicsConfig
    from sandbox.model import world

    g = GrainConfig()
    d = g.diameter_m
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        ph = dataclasses.replace(PhysicsConfig(), restitution_grain_grain=1.0)
    for frac in (0.3, 0.9, 0.97):
        for k in range(4):
            space = world.make_space(ph, g, 2, gravity=False)
            a, _ = world.add_grain(space, g, 0.0, 0.0, 0.0, 0.0)
            x0 = math.sqrt(1 - frac * frac) * d + 0.5 * d + 2e-5 * k / 4
            b, _ = world.add_grain(space, g, x0, frac * d, -1.0, 0.0)
            for _ in range(200):
                space.step(2e-5)
            assert a.velocity.length_squared + b.velocity.length_squared == pytest.approx(
                1.0, abs=1e-14
            )
            assert abs(a.angular_velocity) < 1e-12 and abs(b.angular_velocity) < 1e-12


def test_approach_quantile_matches_numpy() -> None:
    from sandbox.model.world import Contacts

    rng = np.random.default_rng(0)
    speeds = rng.lognormal(-2.0, 1.0, 5000)
    log = Contacts(0.4)
    for w in speeds:
        log.count_approach(float(w))
    for q in (0.5, 0.9, 0.99):
        # the upper edge of the bin holding the quantile: within one bin (7%) above it
        got, exact = log.approach_quantile(q), float(np.quantile(speeds, q))
        assert exact <= got <= exact * 1.075
