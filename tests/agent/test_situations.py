import numpy as np

from agent_proc.params import AgentParams
from agent_proc.situations import Situations


def _table(**params):
    return Situations(4, AgentParams(**params))


def test_one_hot_states_are_their_own_situations_and_repeat_exactly():
    table = _table()
    eye = np.eye(4)
    assert [table.match(eye[i]) for i in range(4)] == [(i, True) for i in range(4)]
    assert [table.match(eye[i])[0] for i in (2, 0, 3)] == [2, 0, 3]
    assert table.size == 4
    np.testing.assert_array_equal(table.visits[:4], [2, 1, 2, 2])


def test_states_within_the_angle_are_one_situation_and_farther_ones_are_new():
    table = _table(context_match=0.9)  # within 9 degrees
    base = np.array([1.0, 0.0, 0.0, 0.0])
    assert table.match(base) == (0, True)
    close = np.array([1.0, np.tan(np.radians(8.0)), 0.0, 0.0])
    far = np.array([1.0, np.tan(np.radians(10.0)), 0.0, 0.0])
    assert table.match(close) == (0, False)
    assert table.match(far) == (1, True)


def test_a_newer_situation_never_takes_a_state_from_an_older_one():
    table = _table(context_match=0.9)
    first = np.array([1.0, 0.0, 0.0, 0.0])
    state = np.array([1.0, np.tan(np.radians(7.0)), 0.0, 0.0])
    newer = np.array([1.0, np.tan(np.radians(12.0)), 0.0, 0.0])  # 5 degrees from `state`
    table.match(first)
    table.match(newer)
    restored = _table(context_match=0.9)
    restored.load_state(table.state())  # no lookup cache: matched by angle again
    assert table.match(state)[0] == restored.match(state)[0] == 0


def test_nothing_sensed_is_a_situation_of_its_own():
    table = _table()
    zero = np.zeros(4)
    assert table.match(zero) == (0, True)
    assert table.match(np.eye(4)[0]) == (1, True)
    assert table.match(zero) == (0, False)


def test_keep_renumbers_in_order_and_forgets_the_rest():
    table = _table()
    eye = np.eye(4)
    for i in range(4):
        table.match(eye[i])
    table.keep(np.array([1, 3]))
    assert table.size == 2
    assert table.match(eye[1]) == (0, False)
    assert table.match(eye[3]) == (1, False)
    assert table.match(eye[0]) == (2, True)


def test_state_round_trip_is_exact():
    table = _table()
    rng = np.random.default_rng(0)
    for _ in range(50):
        table.match(rng.random(4))
    copy = _table()
    copy.load_state(table.state())
    for _ in range(50):
        x = rng.random(4)
        assert copy.match(x) == table.match(x)
