"""The compiled sort-and-sweep of the traffic rule finds exactly the plain sweep's pairs."""

import numpy as np
import pytest

from commsim.behaviors.formation.drive import _sweep_pairs, sweep_pairs


@pytest.mark.parametrize("seed", range(30))
def test_compiled_sweep_equals_the_plain_sweep(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(0, 70))
    spread = float(rng.choice([5.0, 30.0, 300.0]))
    xs, ys = rng.uniform(-spread, spread, n), rng.uniform(-spread, spread, n)
    if seed % 3 == 0:  # a line across x (a formation seen by its parent), with ties
        xs = np.round(xs / 20.0) * 20.0
    if seed % 4 == 1:  # coordinates on multiples of the pair distance
        xs, ys = np.round(xs / 5.7) * 5.7, np.round(ys / 5.7) * 5.7
    if seed % 5 == 2:  # signed zeros and exact duplicates
        xs[: n // 2] = -0.0
        ys[: n // 3] = 0.0
    xs, ys = xs.tolist(), ys.tolist()
    assert sweep_pairs(xs, ys, 5.7) == _sweep_pairs(xs, ys, 5.7)


def test_pairs_at_exactly_the_distance_or_at_equal_x_do_not_count():
    assert sweep_pairs([0.0, 5.7, 0.0], [0.0, 0.0, 1.0], 5.7) == []
    assert sweep_pairs([0.0, 1.0], [0.0, 0.0], 5.7) == [(0, 1)]


@pytest.mark.parametrize("seed", range(20))
def test_any_close_pair_is_whether_close_pairs_finds_one(seed):
    from commsim.behaviors.formation.drive import any_close_pair, close_pairs

    rng = np.random.default_rng(seed)
    n = int(rng.integers(0, 600))
    spread = float(rng.choice([20.0, 300.0, 3000.0]))
    xs, ys = rng.uniform(-spread, spread, n), rng.uniform(-spread, spread, n)
    if seed % 3 == 0:  # ranks sharing one x: only pairs at different x count
        xs = np.round(xs / 20.0) * 20.0
    assert any_close_pair(xs, ys, 5.7) == bool(close_pairs(xs.tolist(), ys.tolist(), 5.7))


@pytest.mark.parametrize("seed", range(20))
def test_any_pair_within_is_the_full_distance_matrix_test(seed):
    """The compiled all-pairs test answers as the distance matrix it replaced, ties and
    duplicates included (a pair at exactly the distance does not count)."""
    from commsim.behaviors.formation.drive import any_pair_within

    rng = np.random.default_rng(seed)
    n = int(rng.integers(0, 40))
    pos = rng.uniform(-1.0, 1.0, (n, 2)) * float(rng.choice([0.2, 1.0, 5.0]))
    if seed % 4 == 1:  # on a grid of the pair distance: pairs at exactly it
        pos = np.round(pos / 0.1) * 0.1
    if seed % 5 == 2 and n > 1:  # exact duplicates
        pos[1] = pos[0]
    d2 = 0.1 ** 2
    d = pos[:, None, :] - pos[None, :, :]
    expected = bool(((d * d).sum(axis=2) < d2).sum() > n)
    assert any_pair_within(pos, d2) is expected
