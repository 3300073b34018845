import numpy as np
import pytest

from agent_proc.mathops import angle_similarity, bounded_sum, grow


def test_bounded_sum_of_two_values_in_unit_interval_stays_below_one_and_exceeds_both():
    rng = np.random.default_rng(0)
    a, b = rng.random(1000) * 0.999, rng.random(1000) * 0.999
    out = bounded_sum(a, b)
    assert (out < 1.0).all()
    assert (out >= np.maximum(a, b) - 1e-12).all()


def test_bounded_sum_keeps_actions_at_most_one():
    out = bounded_sum(np.array([1.0, 0.9, 0.0, 0.5]), np.array([0.7, 0.9, 0.0, 1.0]))
    assert out.max() <= 1.0
    np.testing.assert_allclose(out[[0, 3]], 1.0)
    assert out[2] == 0.0
    assert 0.9 < out[1] < 1.0


def test_bounded_sum_of_opposites_cancels():
    np.testing.assert_allclose(bounded_sum(0.5, -0.5), 0.0, atol=1e-12)
    np.testing.assert_allclose(bounded_sum(1.0, -1.0), 0.0)


def test_angle_similarity_endpoints():
    sims = angle_similarity(np.array([1.0, 0.0, np.sqrt(0.5), 0.0]), np.array([1.0, 1.0, 1.0, 0.0]))
    np.testing.assert_allclose(sims, [1.0, 0.0, 0.5, 0.0], atol=1e-7)


def test_grow_doubles_and_keeps_content():
    a = np.arange(8.0)
    b = grow(a, 9)
    assert b.shape == (16,)
    np.testing.assert_array_equal(b[:8], a)
    assert grow(b, 10) is b
    c = grow(np.ones((2, 8)), 9, axis=1, limit=12)
    assert c.shape == (2, 12)


@pytest.mark.parametrize("needed", [1, 5])
def test_grow_returns_same_array_when_large_enough(needed):
    a = np.zeros(5)
    assert grow(a, needed) is a
