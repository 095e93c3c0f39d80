"""The least-cost one-to-one assignment of a cost matrix's rows to its columns.

The shortest augmenting path algorithm (Crouse 2016, after Jonker and Volgenant), the one
``scipy.optimize.linear_sum_assignment`` implements, with its order of operations and its
choice among equal costs, so both give the same pairs. The matrices here are the objects
of two static states (a few tens at most); importing ``scipy.optimize`` for them would cost
a whole run half a second.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt


def linear_sum_assignment(
    cost: npt.ArrayLike,
) -> tuple[npt.NDArray[np.intp], npt.NDArray[np.intp]]:
    """Rows and columns of the least-cost complete assignment (``min(rows, cols)`` pairs),
    the rows ascending, as ``scipy.optimize.linear_sum_assignment(cost)`` gives them.

    Raises:
        ValueError: the matrix is not 2-D, holds NaN or -inf, or has no finite assignment.
    """
    matrix = np.asarray(cost, dtype=np.float64)
    if matrix.ndim != 2:
        raise ValueError(f"cost matrix must be 2-D, not {matrix.ndim}-D")
    if np.isnan(matrix).any() or np.isneginf(matrix).any():
        raise ValueError("cost matrix holds NaN or -inf")
    transposed = matrix.shape[1] < matrix.shape[0]
    if transposed:
        matrix = matrix.T
    n_rows, n_cols = matrix.shape
    if n_rows == 0:
        empty = np.zeros(0, np.intp)
        return empty, empty.copy()
    costs = matrix.tolist()
    col_of_row = _assign(costs, n_rows, n_cols)
    if transposed:
        order = np.argsort(col_of_row)
        return np.asarray(col_of_row, np.intp)[order], order.astype(np.intp)
    return np.arange(n_rows, dtype=np.intp), np.asarray(col_of_row, np.intp)


def _assign(costs: list[list[float]], n_rows: int, n_cols: int) -> list[int]:
    """Each row's column (``n_rows <= n_cols``), one augmenting path per row."""
    u = [0.0] * n_rows
    v = [0.0] * n_cols
    col_of_row = [-1] * n_rows
    row_of_col = [-1] * n_cols
    for start in range(n_rows):
        shortest = [math.inf] * n_cols
        path = [-1] * n_cols
        seen_rows = [False] * n_rows
        seen_cols = [False] * n_cols
        remaining = list(range(n_cols - 1, -1, -1))
        n_remaining = n_cols
        min_value = 0.0
        row = start
        sink = -1
        while sink == -1:
            seen_rows[row] = True
            lowest = math.inf
            index = -1
            row_costs = costs[row]
            for at in range(n_remaining):
                col = remaining[at]
                reduced = min_value + row_costs[col] - u[row] - v[col]
                if reduced < shortest[col]:
                    path[col] = row
                    shortest[col] = reduced
                # among equal costs a free column ends the path sooner
                if shortest[col] < lowest or (shortest[col] == lowest and row_of_col[col] == -1):
                    lowest = shortest[col]
                    index = at
            min_value = lowest
            if min_value == math.inf:
                raise ValueError("cost matrix is infeasible")
            col = remaining[index]
            seen_cols[col] = True
            n_remaining -= 1
            remaining[index] = remaining[n_remaining]
            if row_of_col[col] == -1:
                sink = col
            else:
                row = row_of_col[col]
        u[start] += min_value
        for other in range(n_rows):
            if seen_rows[other] and other != start:
                u[other] += min_value - shortest[col_of_row[other]]
        for col in range(n_cols):
            if seen_cols[col]:
                v[col] -= min_value - shortest[col]
        col = sink
        while True:
            row = path[col]
            row_of_col[col] = row
            col_of_row[row], col = col, col_of_row[row]
            if row == start:
                break
    return col_of_row
