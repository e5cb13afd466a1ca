"""The native kernels' and the C master's noise, drawn in C (nonholo_ctrl.native.noise), against numpy's
nonholo_ctrl.loop.measurement_noise: bit for bit, for run entropies of one to five words, large sample indices and
the batch layout the kernels use."""

import numpy as np
import pytest

from nonholo_ctrl.loop import measurement_noise, noise_entropy
from nonholo_ctrl.native import noise

ENTROPIES = [0, 1, 2**32 - 1, 2**32, noise_entropy(7), noise_entropy(2**40), 2**128 - 1, 3**90]


@pytest.mark.parametrize("entropy", ENTROPIES)
def test_draws_are_numpys_bit_for_bit(entropy):
    rng = np.random.default_rng(entropy % 2**64)
    for i0 in (0, int(rng.integers(1, 2**31)), 2**40 + 3):
        got = noise.draws(entropy, i0, i0 + 25, (40, 3))
        want = np.stack([measurement_noise(entropy, i, (40, 3)) for i in range(i0, i0 + 25)])
        assert got.shape == want.shape == (25, 40, 3)
        assert np.array_equal(got.view(np.uint64), want.view(np.uint64))


def test_a_million_draws_and_their_tails():
    entropy = noise_entropy(11)
    got = noise.draws(entropy, 0, 100, (10_000,))
    want = np.stack([measurement_noise(entropy, i, (10_000,)) for i in range(100)])
    assert np.array_equal(got.view(np.uint64), want.view(np.uint64))
    assert np.sum(np.abs(want) > 3.6541528853610088) > 100  # tail draws (beyond the base strip's r) were compared


def test_entropy_words_and_refusals():
    assert noise.entropy_words(0).tolist() == [0]
    assert noise.entropy_words(2**32 + 5).tolist() == [5, 1]
    assert noise.entropy_words(2**64).tolist() == [0, 0, 1]
    with pytest.raises(ValueError, match="entropy"):
        noise.entropy_words(-1)
    with pytest.raises(ValueError, match="cannot be drawn"):
        noise.draws(1, 5, 4, (3,))
    assert noise.draws(1, 4, 4, (3,)).shape == (0, 3)
