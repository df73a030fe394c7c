"""The surface columns of the 2D kernel: sorted storage, insertion,
removal and the bisection that starts a search inside a column."""
import numpy as np
from hypothesis import given, settings, strategies as st

from btr.backend.spatial2d import column_insert, column_remove, last_at_or_below

CAPACITY = 64


def _columns():
    return np.zeros((1, CAPACITY, 3)), np.full((1, CAPACITY), -1, dtype=np.int64), \
        np.zeros(1, dtype=np.int32)


def _top_down(col_data, col_ids, col_count):
    """The column as the searches meet it: from the top down."""
    k = int(col_count[0])
    return [(float(col_data[0, s, 1]), int(col_ids[0, s])) for s in range(k - 1, -1, -1)]


# heights from a small set, so that equal heights (ties) are frequent
heights = st.sampled_from([0.0, 0.5, 1.0, 1.0, 2.5, 3.0, -1.0])
operations = st.lists(st.tuples(st.booleans(), heights), min_size=1, max_size=60)


@settings(max_examples=200, deadline=None)
@given(operations)
def test_columns_keep_decreasing_height_older_first(ops):
    """After any sequence of insertions and removals, a search from the top
    meets the particles by decreasing height and, among equal heights, in
    the order they were inserted (the order the kernel's tie-breaking has
    always seen)."""
    col_data, col_ids, col_count = _columns()
    model = []  # (height, particle, insertion number)
    for number, (remove, y) in enumerate(ops):
        if remove and model:
            victim = model[number % len(model)][1]
            assert column_remove(col_data, col_ids, col_count, 0, victim)
            model = [entry for entry in model if entry[1] != victim]
        elif len(model) < CAPACITY:
            assert column_insert(col_data, col_ids, col_count, 0, 0.0, y, 1.0, number)
            model.append((y, number, number))
        expected = [(h, p) for h, p, _ in sorted(model, key=lambda e: (-e[0], e[2]))]
        assert _top_down(col_data, col_ids, col_count) == expected


def test_columns_refuse_a_full_column_and_an_absent_particle():
    col_data, col_ids, col_count = _columns()
    for k in range(CAPACITY):
        assert column_insert(col_data, col_ids, col_count, 0, 0.0, float(k % 5), 1.0, k)
    assert not column_insert(col_data, col_ids, col_count, 0, 0.0, 9.0, 1.0, 999)
    assert not column_remove(col_data, col_ids, col_count, 0, 999)
    assert col_count[0] == CAPACITY


@settings(max_examples=200, deadline=None)
@given(st.lists(heights, max_size=40), st.sampled_from([-2.0, -1.0, 0.0, 0.7, 1.0, 3.0, 4.0,
                                                        np.inf]))
def test_last_at_or_below_is_the_highest_slot_not_above(ys, bound):
    col_data, col_ids, col_count = _columns()
    for k, y in enumerate(ys):
        column_insert(col_data, col_ids, col_count, 0, 0.0, y, 1.0, k)
    count = int(col_count[0])
    below = [s for s in range(count) if col_data[0, s, 1] <= bound]
    assert last_at_or_below(col_data, 0, count, bound) == (max(below) if below else -1)
