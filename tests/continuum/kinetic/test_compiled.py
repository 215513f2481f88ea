"""The compiled loops of the class model (``continuum.kinetic.compiled``) against the numpy
path: the same arithmetic in the same order, so the same numbers bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from continuum.errors import ContinuumError
from continuum.kinetic import KineticModel, VelocityClasses
from continuum.kinetic import compiled as kinetic_jit
from continuum.kinetic.frame import FrameKinetic, run_staged

pytest.importorskip("numba")

FRAMES = {
    "fixed": lambda t: (0.0, 0.1, 0.0, 0.0),
    "closing": lambda t: (0.01 * t, 0.1 - 0.05 * t, 0.3, -0.5),  # both walls push in
    "opening": lambda t: (-0.2 * t, 0.1 + t, -0.7, 1.2),  # both walls move away
    "sideways": lambda t: (0.4 * t, 0.08, 0.4, 0.0),  # one pushes, one withdraws
}


def both_paths(monkeypatch: pytest.MonkeyPatch, fn):  # type: ignore[no-untyped-def]
    """``fn()`` on the numpy path, then on the compiled one."""
    monkeypatch.setenv("CHUTE_NO_JIT", "1")
    assert not kinetic_jit.enabled()
    slow = fn()
    monkeypatch.setenv("CHUTE_NO_JIT", "0")
    assert kinetic_jit.enabled()
    return slow, fn()


def sparse_state(rng: np.random.Generator, shape: tuple[int, int]) -> np.ndarray:
    """Random densities with a third of the entries empty and flat runs (minmod's zero
    slopes), as a batch's classes are."""
    r = rng.uniform(0.0, 2.0, shape) * (rng.uniform(size=shape) > 0.3)
    r[shape[0] // 3 : shape[0] // 2] = 0.7
    return r


@pytest.mark.parametrize("frame", sorted(FRAMES))
@pytest.mark.parametrize("e_w", [0.0, 0.55, 1.0])
@pytest.mark.parametrize("cells,classes", [(300, 32), (7, 3), (40, 2)])
def test_a_heun_step_is_the_numpy_step_bit_for_bit(monkeypatch, frame, e_w, cells, classes):
    rng = np.random.default_rng(cells + classes)
    model = FrameKinetic(0.1, cells, VelocityClasses.spanning(classes, 0.9), 0.8, e_w,
                         frame=FRAMES[frame])  # fmt: skip
    r = sparse_state(rng, (cells, classes))
    for t, dt in ((0.0, 1e-4), (0.05, 3e-4)):
        slow, fast = both_paths(monkeypatch, lambda: model.transport_at(r, t, dt))  # noqa: B023
        assert slow.shape == fast.shape == r.shape
        np.testing.assert_array_equal(fast, slow)
        assert not np.array_equal(slow, r)  # the step moved something


def test_a_wall_outrunning_every_class_is_refused_on_both_paths(monkeypatch) -> None:
    model = FrameKinetic(0.1, 20, VelocityClasses.spanning(8, 0.5), 0.8, 0.9,
                         frame=lambda t: (0.0, 0.1, 0.6, 0.0))  # fmt: skip
    r = np.ones((20, 8))
    for flag in ("1", "0"):
        monkeypatch.setenv("CHUTE_NO_JIT", flag)
        with pytest.raises(ContinuumError, match="v_wall"):
            model.transport_at(r, 0.0, 1e-4)


@pytest.mark.parametrize("e", [0.0, 0.5, 0.9, 1.0])
@pytest.mark.parametrize("cells,classes", [(300, 32), (5, 4), (17, 33)])
def test_the_collision_rate_is_the_numpy_rate_bit_for_bit(monkeypatch, e, cells, classes):
    rng = np.random.default_rng(int(10 * e) + classes)
    model = KineticModel(0.1, cells, VelocityClasses.spanning(classes, 0.7), e, 0.9)
    f = sparse_state(rng, (cells, classes))
    slow, fast = both_paths(monkeypatch, lambda: model.collision_rate(f))
    np.testing.assert_array_equal(fast, slow)
    if e == 1.0:  # elastic rods exchange their speeds: the term vanishes
        assert np.abs(slow).max() == 0.0
    else:
        assert np.abs(slow).max() > 0
        np.testing.assert_allclose(slow.sum(axis=1), 0.0, atol=1e-12 * np.abs(slow).max())


def test_a_whole_staged_march_is_the_same_on_both_paths(monkeypatch) -> None:
    """A batch-like packet between walls that close in, colliding, over two stages of
    classes: the march the comparison runs, equal bit for bit."""
    cells = 120
    xi = (np.arange(cells) + 0.5) / cells
    frame = FRAMES["closing"]

    def march() -> dict[float, np.ndarray]:
        def stage(start: float, classes: int, reach: float, p: float) -> tuple[float, FrameKinetic]:
            grid = VelocityClasses.spanning(classes, reach)
            return start, FrameKinetic(0.1, cells, grid, 0.7, 0.8, frame=frame, p_of_t=lambda t: p)

        stages = [stage(0.0, 16, 0.6, 0.3), stage(0.04, 24, 1.2, 0.2)]
        u = stages[0][1].classes.u
        f0 = np.exp(-((xi[:, None] - 0.4) ** 2) / 0.01 - (u[None, :] / 0.3) ** 2) * 50.0
        return run_staged(stages, f0, [0.02, 0.06, 0.08], 0.0)

    slow, fast = both_paths(monkeypatch, march)
    assert sorted(slow) == sorted(fast) == [0.02, 0.06, 0.08]
    for t in slow:
        np.testing.assert_array_equal(fast[t], slow[t])
    assert slow[0.08].sum() == pytest.approx(slow[0.02].sum(), rel=1e-12)  # grains kept


def test_with_nowhere_to_cache_the_loops_still_compile(monkeypatch) -> None:
    """numba refuses ``cache=True`` when it finds no writable folder (a read-only
    install and home): the loops are then compiled uncached, not an import error."""
    import importlib

    from numba.core import caching

    # numba's own list of the places it may cache in, emptied: as root no folder can be
    # made unwritable, so this is the one way to take them all away
    monkeypatch.setattr(caching.CacheImpl, "_locator_classes", [])
    fresh = importlib.reload(kinetic_jit)
    try:
        assert not fresh.cached_on_disk()
        model = KineticModel(0.1, 6, VelocityClasses.spanning(4, 0.5), 0.5, 0.9)
        f = sparse_state(np.random.default_rng(1), (6, 4))
        out = fresh.collision_rate(f, model.table.j, model.table.k, model.table.g, model.gain)
        monkeypatch.setenv("CHUTE_NO_JIT", "1")
        np.testing.assert_array_equal(out, model.collision_rate(f))
    finally:
        monkeypatch.undo()
        importlib.reload(kinetic_jit)


def test_a_damaged_numba_cache_falls_back_to_the_same_numbers(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """numba's cache files damaged on disk (a full disk, a killed write): the class model
    warns once and runs on numpy, giving the same numbers, instead of an
    ``UnpicklingError`` traceback."""
    import os
    import subprocess
    import sys

    script = (
        "import numpy as np\n"
        "from continuum.kinetic import KineticModel, VelocityClasses\n"
        "m = KineticModel(0.1, 20, VelocityClasses.spanning(8, 0.5), 0.5, 0.9)\n"
        "f = np.random.default_rng(1).random((20, 8))\n"
        "print(repr(float(m.collision_rate(f).sum())))\n"
    )
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    env.pop("CHUTE_NO_JIT", None)

    def run() -> subprocess.CompletedProcess[str]:
        return subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                              env=env, timeout=300)  # fmt: skip

    first = run()
    assert first.returncode == 0, first.stderr
    damaged = [p for p in (tmp_path / "cache").rglob("*") if p.suffix in (".nbi", ".nbc")]
    assert damaged, "numba wrote no cache to damage"
    for p in damaged:
        p.write_bytes(b"garbage")
    second = run()
    assert second.returncode == 0, second.stderr
    assert second.stdout == first.stdout  # the numpy path's numbers: the same, bit for bit
    assert second.stderr.count("numba's cache of the class model's loops is damaged") == 1
