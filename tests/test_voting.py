"""Tele-Actor analytics (camplan.frames.voting) against the definitions of seed 000 ch. 5–6."""

from __future__ import annotations

import numpy as np
import pytest

from camplan.frames import voting

EXTENT = (0.0, 0.0, 320.0, 240.0)


def test_voter_interest_is_a_truncated_density_centred_on_the_votel():
    cells = (120, 160)
    f = voting.voter_interest([80.0, 60.0], EXTENT, sigma=12.0, cells=cells)
    cell_area = (320 / 160) * (240 / 120)
    assert f.sum() * cell_area == pytest.approx(1.0)
    row, col = np.unravel_index(np.argmax(f), f.shape)
    assert (col + 0.5) * 2 == pytest.approx(80.0, abs=2)
    assert (row + 0.5) * 2 == pytest.approx(60.0, abs=2)
    # truncation: a votel at the corner keeps all its mass inside the image
    g = voting.voter_interest([0.0, 0.0], EXTENT, sigma=12.0, cells=cells)
    assert g.sum() * cell_area == pytest.approx(1.0)
    assert g.max() > 3 * f.max()


def test_ensemble_is_the_mean_of_voter_interests():
    votels = np.array([[50.0, 50.0], [60.0, 55.0], [250.0, 200.0]])
    cells = (48, 64)
    mean = np.mean([voting.voter_interest(v, EXTENT, 15.0, cells) for v in votels], axis=0)
    np.testing.assert_allclose(voting.ensemble_interest(votels, EXTENT, 15.0, cells), mean)
    assert voting.ensemble_interest(np.zeros((0, 2)), EXTENT, 15.0, cells).sum() == 0


def test_cut_height_leaves_the_fraction_r_of_the_volume_above():
    rng = np.random.default_rng(0)
    density = voting.ensemble_interest(rng.uniform(0, 240, (40, 2)), EXTENT, 10.0, (60, 80))
    for r in (0.05, 0.1, 0.5):
        z = voting.cut_height(density, r)
        assert np.maximum(density - z, 0).sum() / density.sum() == pytest.approx(r, rel=1e-6)


def test_connected_components_match_a_flood_fill():
    rng = np.random.default_rng(3)
    for _ in range(5):
        mask = rng.random((30, 41)) < 0.55
        labels = voting.consensus_regions(mask)
        assert np.array_equal(labels > 0, mask)
        # reference: breadth-first flood fill, numbering components in row-major order
        ref = np.zeros(mask.shape, dtype=int)
        count = 0
        for start in zip(*np.nonzero(mask), strict=True):
            if ref[start]:
                continue
            count += 1
            stack = [start]
            ref[start] = count
            while stack:
                r, c = stack.pop()
                for rr, cc in ((r + 1, c), (r - 1, c), (r, c + 1), (r, c - 1)):
                    if 0 <= rr < 30 and 0 <= cc < 41 and mask[rr, cc] and not ref[rr, cc]:
                        ref[rr, cc] = count
                        stack.append((rr, cc))
        assert np.array_equal(labels, ref)


def test_a_snake_shaped_region_is_one_component():
    mask = np.zeros((9, 9), dtype=bool)
    mask[0, :] = mask[2, :] = mask[4, :] = mask[6, :] = mask[8, :] = True
    mask[1, 8] = mask[3, 0] = mask[5, 8] = mask[7, 0] = True
    assert voting.consensus_regions(mask).max() == 1


def test_three_clusters_give_three_regions_and_the_biggest_is_the_ensemble_region():
    rng = np.random.default_rng(1)
    centres = np.array([[60.0, 60.0], [160.0, 180.0], [270.0, 70.0]])
    sizes = [8, 5, 14]
    votels = np.vstack([c + rng.normal(0, 4, (k, 2)) for c, k in zip(centres, sizes,
                                                                     strict=True)])
    result = voting.consensus(votels, EXTENT, sigma=10.0, r=0.5, cells=(120, 160))
    assert len(result.counts) == 3
    assert sorted(result.counts.tolist()) == sorted(sizes)
    ens = result.ensemble
    assert result.counts[ens] == 14
    assert result.in_ensemble.sum() == 14
    assert np.all(result.in_ensemble[13:])  # the 14 votels of the third cluster
    image_area = 320 * 240
    np.testing.assert_allclose(result.ratios,
                               result.counts / 27 * image_area / result.areas)


def test_density_ratio_reproduces_table_5_1():
    # 000 Table 5.1: intervals of width 42, 51, 52 px on a 320 px wide image, 8, 5, 14 votes
    ratios, overall = voting.density_ratios([8, 5, 14], [42, 51, 52], 27, 320)
    np.testing.assert_allclose(ratios, [2.26, 1.16, 3.19], atol=0.01)
    assert overall == pytest.approx(2.21, abs=0.01)


def test_no_votels_means_no_region():
    result = voting.consensus(np.zeros((0, 2)), EXTENT)
    assert result.ensemble == -1 and len(result.counts) == 0 and result.collaboration == 0


def test_leadership_terms_reward_early_agreement_with_the_majority():
    # voter 0 settles in C* at t=2, voter 1 at t=8, voter 2 was in C* and left, voter 3
    # entered, left and came back at t=6
    voter = np.array([0, 1, 1, 2, 2, 3, 3, 3])
    times = np.array([2.0, 1.0, 8.0, 1.0, 5.0, 1.0, 3.0, 6.0])
    inside = np.array([True, False, True, True, False, True, False, True])
    ids, terms = voting.leadership_terms(voter, times, inside, duration=10.0)
    assert ids.tolist() == [0, 1, 2, 3]
    np.testing.assert_allclose(terms, [0.8, 0.2, 0.0, 0.4])
    # order of the input does not matter
    perm = np.random.default_rng(0).permutation(len(voter))
    ids2, terms2 = voting.leadership_terms(voter[perm], times[perm], inside[perm], 10.0)
    assert ids2.tolist() == ids.tolist()
    np.testing.assert_allclose(terms2, terms)


def test_leadership_low_pass_filter():
    score = np.zeros(2)
    for _ in range(3):
        score = voting.leadership_update(score, np.array([1.0, 0.0]), alpha=0.1)
    np.testing.assert_allclose(score, [1 - 0.9 ** 3, 0.0])


def test_bad_input_is_refused():
    with pytest.raises(ValueError, match="votels"):
        voting.consensus([[np.nan, 1.0]], EXTENT)
    with pytest.raises(ValueError, match="sigma"):
        voting.ensemble_interest([[1.0, 1.0]], EXTENT, sigma=0)
    with pytest.raises(ValueError, match="extent"):
        voting.ensemble_interest([[1.0, 1.0]], (0, 0, 0, 1))
