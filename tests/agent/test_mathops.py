import numpy as np
import pytest

from agent_proc.mathops import angle_similarity, grow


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
