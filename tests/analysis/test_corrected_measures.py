"""Edge-corrected and scale-robust measures, and collateral ejection.

Oracles: Poisson patterns (closed-form expectations), scipy's chi-square,
brute-force Monte Carlo areas, and toy configurations counted by hand.
Tolerances are 3 standard errors of the estimator over the trials run.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from analysis import Window, box_counts, box_sd, signal, tiling_for
from analysis.boxcount import discriminant
from analysis.counts import count_stats
from analysis.ejection import EjectorArray, collateral, dilated_area
from analysis.nearest import donnelly

W = Window(0, 0.3, 0, 0.066)  # one frame of the default line-scan image


def _poisson(rng, n, w=W):
    return np.column_stack([rng.uniform(w.x0, w.x1, n), rng.uniform(w.y0, w.y1, n)])


def test_donnelly_corrected_c_is_unbiased_for_poisson() -> None:
    rng = np.random.default_rng(2024)  # fixed seed; the 3-SE bound holds for any
    cs = np.array([donnelly(_poisson(rng, 120), W).c for _ in range(400)])
    se = cs.std(ddof=1) / math.sqrt(cs.size)
    assert abs(cs.mean()) < 3 * se
    # and its stated standard error matches the spread of r / E[r]
    one = donnelly(_poisson(rng, 120), W)
    assert one.se / one.expected == pytest.approx(cs.std(ddof=1), rel=0.15)


def test_chi_square_identities() -> None:
    rng = np.random.default_rng(5)
    counts = box_counts(_poisson(rng, 300), W, tiling_for(W, 0.01))
    s = count_stats(counts)
    ref = stats.chisquare(counts.ravel())
    assert s.chi2 == pytest.approx((s.boxes - 1) * s.dispersion, rel=1e-12)
    assert s.chi2 == pytest.approx(ref.statistic, rel=1e-12)
    assert s.chi2_p == pytest.approx(ref.pvalue, rel=1e-9)
    x = counts.ravel()
    assert s.morisita == pytest.approx(x.size * np.sum(x * (x - 1)) / (x.sum() * (x.sum() - 1)))


@pytest.mark.parametrize("box", [0.005, 0.01, 0.022])
def test_dispersion_and_morisita_are_one_for_poisson_at_every_box_size(box) -> None:
    rng = np.random.default_rng(11)
    grid = tiling_for(W, box)
    ids, ims = [], []
    for _ in range(300):
        st = count_stats(box_counts(_poisson(rng, 200), W, grid))
        ids.append(st.dispersion)
        ims.append(st.morisita)
    # fixed n over N boxes is multinomial: E[ID] = 1 exactly, E[I_M] = 1 exactly
    for v in (np.array(ids), np.array(ims)):
        assert abs(v.mean() - 1) < 3 * v.std(ddof=1) / math.sqrt(v.size)


def test_id_discriminant_is_robust_to_density_where_s_is_not() -> None:
    rng = np.random.default_rng(8)
    grid = tiling_for(W, 0.01)
    sd = {n: [] for n in (100, 200)}
    disp = {n: [] for n in (100, 200)}
    for n in sd:
        for _ in range(20):
            c = box_counts(_poisson(rng, n), W, grid)
            sd[n].append(box_sd(c))
            disp[n].append(count_stats(c).dispersion)
    d_s = discriminant(signal(sd[100]), signal(sd[200]))
    d_id = discriminant(signal(disp[100]), signal(disp[200]))
    assert d_s < -2  # s says the sparser random feed is "more uniform"
    assert abs(d_id) < 1.5  # ID sees two random feeds


def test_dilated_area_matches_monte_carlo() -> None:
    rng = np.random.default_rng(3)
    w = Window(0, 0.3, 0, 1.0)
    r = 5e-4
    rects = np.array(
        [
            [0.1, 0.105, 0.5, 0.508],  # interior
            [0.0, 0.005, 0.2, 0.208],  # against the left wall
            [0.2995, 0.3, 0.9996, 1.0003],
        ]
    )  # clipped corner
    for rect in rects:
        lo = np.array([rect[0] - r, rect[2] - r])
        hi = np.array([rect[1] + r, rect[3] + r])
        m = 2_000_000
        p = lo + (hi - lo) * rng.uniform(size=(m, 2))
        inside = (p[:, 0] >= 0) & (p[:, 0] <= 0.3) & (p[:, 1] >= 0) & (p[:, 1] <= 1.0)
        dx = np.maximum.reduce([rect[0] - p[:, 0], np.zeros(m), p[:, 0] - rect[1]])
        dy = np.maximum.reduce([rect[2] - p[:, 1], np.zeros(m), p[:, 1] - rect[3]])
        frac = np.mean(inside & (dx * dx + dy * dy <= r * r))
        box = np.prod(hi - lo)
        se = box * math.sqrt(frac * (1 - frac) / m)
        assert abs(dilated_area(rect[None], r, w)[0] - frac * box) < 3 * se


def test_collateral_index_is_one_for_a_random_feed() -> None:
    rng = np.random.default_rng(17)
    w = Window(0, 0.3, 0, 1.3)
    e = EjectorArray()
    idx = np.array(
        [
            collateral(_poisson(rng, 2400, w), w, 5e-4, e, 4.1, rng).ratio_to_random
            for _ in range(40)
        ]
    )
    assert abs(idx.mean() - 1) < 3 * idx.std(ddof=1) / math.sqrt(idx.size)


def test_collateral_counts_outlines_not_centres() -> None:
    # valve 0 covers x in [0, 5 mm]; a neighbour whose centre is 0.3 mm past the
    # valve edge still overlaps the jet with its 0.5 mm radius
    w = Window(0, 0.03, 0, 0.1)
    e = EjectorArray(valve_pitch_m=0.005, open_time_s=1e-3, jitter_s=0.0)
    defect = [0.0025, 0.05]
    overlapping = [0.0053, 0.05]
    beyond = [0.0060, 0.05]  # 1 mm past the edge: clear of the jet
    # As defects: the first fires valve 0 and hits the second by its outline
    # (its centre is outside the jet); the second and third fire valve 1
    # (x in [5, 10] mm) and hit each other. Hits per defect: 1, 1, 1.
    res = collateral([defect, overlapping, beyond], w, 5e-4, e, 4.0)
    assert res.mean_hits == pytest.approx(1.0)
    # counted by centres instead, the first defect's collateral is missed: 0, 1, 1
    by_centre = collateral([defect, overlapping, beyond], w, 0.0, e, 4.0)
    assert by_centre.mean_hits == pytest.approx(2 / 3)


def test_touching_end_to_end_grains_hit_each_other() -> None:
    w = Window(0, 0.01, 0, 0.1)
    # the jet is 4 mm long along the feed (1 ms at 4 m/s): the grain touching
    # the defect end to end is hit, the one 40 mm on is not
    e = EjectorArray(valve_pitch_m=0.01, open_time_s=1e-3, jitter_s=0.0, defect_fraction=0.5)
    res = collateral([[0.005, 0.05], [0.005, 0.051], [0.005, 0.09]], w, 5e-4, e, 4.0)
    assert res.mean_hits == pytest.approx(2 / 3)
    assert res.p_no_collateral == pytest.approx(1 / 3)
    assert res.yield_loss == pytest.approx((0.5 + 0.5 + 0.0) / 3)


def test_bad_ejector_is_refused() -> None:
    with pytest.raises(ValueError, match="ejector.valve_pitch_m"):
        EjectorArray(valve_pitch_m=0.0)
    with pytest.raises(ValueError, match="ejector.defect_fraction"):
        EjectorArray(defect_fraction=1.5)


def test_dispersion_ladder_is_flat_at_one_for_poisson() -> None:
    from analysis.ladder import dispersion_ladder
    from analysis.linescan import frames_from_exits

    rng = np.random.default_rng(21)
    n = 20000
    t = rng.uniform(0.0, 1.0, n)
    x = rng.uniform(0.0, 0.3, n)
    fr = frames_from_exits(x, t, 0.3, 20, scan_speed_m_s=4.0, t0_s=0.0, t1_s=1.0)
    rungs = dispersion_ladder(fr, [0.005, 0.01, 0.05, 0.5])
    assert [r.box_m for r in rungs] == [0.005, 0.01, 0.05]  # 0.5 m exceeds a frame
    for r in rungs:
        assert abs(r.dispersion - 1) < 3 * r.dispersion_se
        assert abs(r.morisita - 1) < 3 * r.morisita_se
        assert abs(r.morisita_std) < 3 * r.morisita_std_se
    # the pooled chi-square p-value is scipy's on the frames' counts laid end to end
    for r in rungs:
        grid = tiling_for(fr.window, r.box_m)
        counts = [box_counts(p, fr.window, grid).ravel() for p in fr.points]
        chi2 = sum(stats.chisquare(c).statistic for c in counts)
        dof = sum(c.size - 1 for c in counts)
        assert r.chi2_p == pytest.approx(stats.chi2.sf(chi2, dof), rel=1e-9)


def test_last_exit_on_the_top_edge_survives_round_off() -> None:
    """20 frames of height h with 20 h < 19 h + h in floating point (found in a sweep of
    the widening chute): the grain on the last frame's top edge must still be scored."""
    from analysis import Window
    from analysis.ejection import EjectorArray
    from analysis.linescan import Frames
    from analysis.scores import score_frames

    h = 0.6485863478293221 / 20
    assert 19 * h + h > 20 * h  # the round-off this guards against
    rng = np.random.default_rng(5)
    pts = [np.column_stack([rng.uniform(0, 0.3, 30), rng.uniform(0, h, 30)]) for _ in range(20)]
    pts[-1][-1] = (0.1165, h)
    fr = Frames(pts, Window(0.0, 0.3, 0.0, h), 4.0, 0.0, 20 * h / 4.0)
    score = score_frames(fr, 0.01, 5e-4, EjectorArray())
    assert score.n == 600
