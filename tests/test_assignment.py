"""The assignment solver gives scipy's pairs: random, tied, rectangular and forbidden costs."""

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment as scipy_assignment

from kitchenact_cli.state.assignment import linear_sum_assignment


def _matrices():
    rng = np.random.default_rng(5)
    for _ in range(300):
        rows, cols = rng.integers(1, 9, size=2)
        kind = rng.integers(4)
        if kind == 0:
            yield rng.random((rows, cols)) * 500.0
        elif kind == 1:  # small integers: many equal costs
            yield rng.integers(0, 3, size=(rows, cols)).astype(float)
        elif kind == 2:  # forbidden pairs, as the tracker writes them
            cost = rng.random((rows, cols)) * 80.0 + rng.choice([0.0, 60.0], (rows, cols))
            yield np.where(rng.random((rows, cols)) < 0.4, 1e9, cost)
        else:
            yield np.full((rows, cols), 7.0)


@pytest.mark.parametrize("index,cost", list(enumerate(_matrices())))
def test_the_same_pairs_as_scipy(index, cost):
    rows, cols = linear_sum_assignment(cost)
    expected_rows, expected_cols = scipy_assignment(cost)
    assert rows.tolist() == expected_rows.tolist()
    assert cols.tolist() == expected_cols.tolist()


def test_empty_and_bad_matrices():
    rows, cols = linear_sum_assignment(np.zeros((0, 3)))
    assert rows.size == 0 and cols.size == 0
    with pytest.raises(ValueError, match="NaN"):
        linear_sum_assignment([[0.0, np.nan]])
    with pytest.raises(ValueError, match="infeasible"):
        linear_sum_assignment([[np.inf, np.inf], [0.0, 1.0]])
    with pytest.raises(ValueError, match="2-D"):
        linear_sum_assignment([1.0, 2.0])
