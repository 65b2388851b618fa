"""The numba kernels every search shares: random numbers, coverage counts, ΔW of a move, and
carrying a move out on a `camplan.solvers._coverage.State`.

Notation as in `camplan.solvers._coverage`: counts c (M,) = A b, a sample covered when
c_j ≥ threshold = k − COVERAGE_TOLERANCE, r (M,) the value of a covered sample, W = Σ r_j x_j.
Kernels take the model's arrays as named tuples (`_coverage.Sparse`, `_coverage.PackingArrays`,
`_coverage.ScoringArrays`, `_coverage.StateArrays`); compiled with ``cache=True`` on first use.

Random numbers come from splitmix64 on a one-element uint64 state array, so a seed fixes
every run regardless of other numba code.
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["addition_delta", "apply_column", "apply_column_from", "apply_move", "column_counts",
           "covered_value", "jit", "jit_inline", "move_delta", "new_rng", "removal_delta_from",
           "score"]

jit = numba.njit(cache=True, nogil=True)
jit_inline = numba.njit(cache=True, nogil=True, inline="always")

# ---------------------------------------------------------------------------- random numbers


@jit_inline
def _next_u64(rng):
    rng[0] += np.uint64(0x9E3779B97F4A7C15)
    z = rng[0]
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return z ^ (z >> np.uint64(31))


@jit_inline
def _uniform(rng):
    """Uniform float in [0, 1)."""
    return np.float64(_next_u64(rng) >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@jit_inline
def _below(rng, n):
    """Uniform integer in [0, n), n ≥ 1."""
    value = np.int64(_uniform(rng) * n)
    return value if value < n else n - 1


def new_rng(seed: int, stream: int = 0) -> np.ndarray:
    """A kernel random state (uint64 (1,)) from a seed and a stream number."""
    words = np.random.SeedSequence([int(seed), int(stream)]).generate_state(2, np.uint64)
    return np.array([words[0] ^ (words[1] << np.uint64(1))], dtype=np.uint64)



# ---------------------------------------------------------------------------- counts


@jit
def column_counts(col_ptr, col_rows, col_vals, chosen, n_targets):
    """(M,) coverage counts Σ_{i ∈ chosen} a_ji of the candidate indices ``chosen``."""
    counts = np.zeros(n_targets)
    for c in chosen:
        for p in range(col_ptr[c], col_ptr[c + 1]):
            counts[col_rows[p]] += col_vals[p]
    return counts


@jit
def covered_value(counts, row_value, threshold):
    """W = Σ_j r_j [c_j ≥ threshold]."""
    total = 0.0
    for j in range(counts.size):
        if counts[j] >= threshold:
            total += row_value[j]
    return total


@jit_inline
def apply_column(column, sign, counts, row_value, threshold, col_ptr, col_rows, col_vals):
    """Add (sign +1) or remove (−1) one camera's column from ``counts``; returns ΔW."""
    return apply_column_from(0.0, column, sign, counts, row_value, threshold, col_ptr,
                             col_rows, col_vals)


@jit_inline
def apply_column_from(delta, column, sign, counts, row_value, threshold, col_ptr, col_rows,
                      col_vals):
    """`apply_column` returning ``delta`` + ΔW, summed in row order: a column split over
    blocks (`camplan.solvers._gains.StreamedColumns`) sums to the same float as in memory."""
    for p in range(col_ptr[column], col_ptr[column + 1]):
        j = col_rows[p]
        before = counts[j]
        after = before + sign * col_vals[p]
        counts[j] = after
        # Branch-free: crossings are frequent and unpredictable for small k.
        delta += row_value[j] * (np.float64(after >= threshold) - np.float64(before >= threshold))
    return delta


@jit_inline
def removal_delta_from(delta, column, counts, row_value, threshold, col_ptr, col_rows,
                       col_vals):
    """``delta`` + ΔW of removing ``column`` (counts untouched), summed in row order, so a
    column split over blocks sums to the same float as in memory (greedy's MIN prune;
    `move_delta` of a removal alone)."""
    for p in range(col_ptr[column], col_ptr[column + 1]):
        j = col_rows[p]
        after = counts[j] - col_vals[p]
        was = counts[j] >= threshold
        now = after >= threshold
        if was != now:
            delta += row_value[j] if now else -row_value[j]
    return delta


@jit_inline
def move_delta(out, into, counts, row_value, threshold, col_ptr, col_rows, col_vals):
    """ΔW of removing candidate ``out`` and adding ``into`` (either −1 for none).

    A merge walk of the two sorted columns: O(nnz(out) + nnz(into)), counts untouched; a
    removal alone is `removal_delta_from`.
    """
    if into < 0:
        return removal_delta_from(0.0, out, counts, row_value, threshold, col_ptr, col_rows,
                                  col_vals) if out >= 0 else 0.0
    p = col_ptr[out] if out >= 0 else 0
    p_end = col_ptr[out + 1] if out >= 0 else 0
    q = col_ptr[into] if into >= 0 else 0
    q_end = col_ptr[into + 1] if into >= 0 else 0
    delta = 0.0
    while p < p_end or q < q_end:
        if q >= q_end or (p < p_end and col_rows[p] < col_rows[q]):
            j = col_rows[p]
            after = counts[j] - col_vals[p]
            p += 1
        elif p >= p_end or col_rows[q] < col_rows[p]:
            j = col_rows[q]
            after = counts[j] + col_vals[q]
            q += 1
        else:
            j = col_rows[p]
            after = counts[j] - col_vals[p] + col_vals[q]
            p += 1
            q += 1
        was = counts[j] >= threshold
        now = after >= threshold
        if was != now:
            delta += row_value[j] if now else -row_value[j]
    return delta


@jit_inline
def addition_delta(column, counts, row_value, threshold, col_ptr, col_rows, col_vals):
    """ΔW of adding ``column`` to ``counts`` (read only): one straight, branch-free pass
    over its non-zeros."""
    delta = 0.0
    for p in range(col_ptr[column], col_ptr[column + 1]):
        j = col_rows[p]
        count = counts[j]
        delta += row_value[j] * (np.float64(count + col_vals[p] >= threshold)
                                 - np.float64(count >= threshold))
    return delta



# ---------------------------------------------------------------------------- moves


@jit_inline
def score(covered, term_sum, scoring):
    reward, shortfall_weight, requirement = (scoring.reward, scoring.shortfall_weight,
                                             scoring.requirement)
    value = reward * covered - term_sum
    if shortfall_weight > 0.0 and covered < requirement:
        value -= shortfall_weight * (requirement - covered)
    return value


@jit
def apply_move(out, into, state, gains, columns, rows, packing, scoring, threshold):
    """Carry out the move (remove ``out``, add ``into``; −1 = none) on the state; with a
    non-empty ``gains`` (N,) the exact gains are kept up to date too (swap heuristic)."""
    chosen, slots, slot_of, counts, occupancy, sizes, sums = state
    col_ptr, col_rows, col_vals = columns
    member_ptr, member_groups, costs = packing.member_ptr, packing.member_groups, packing.costs
    row_value, camera_term = scoring.row_value, scoring.camera_term
    track = gains.size > 0
    if out >= 0:
        if track:
            sums[0] += apply_column_with_gains(out, -1.0, counts, gains, row_value, threshold,
                                               columns, rows)
        else:
            sums[0] += apply_column(out, -1.0, counts, row_value, threshold, col_ptr,
                                    col_rows, col_vals)
        sums[1] -= costs[out]
        sums[2] -= camera_term[out]
        for p in range(member_ptr[out], member_ptr[out + 1]):
            occupancy[member_groups[p]] -= 1
        position = slot_of[out]
        last = slots[sizes[0] - 1]
        slots[position] = last
        slot_of[last] = position
        slot_of[out] = -1
        sizes[0] -= 1
        sizes[1] -= 1
        chosen[out] = False
    if into >= 0:
        if track:
            sums[0] += apply_column_with_gains(into, 1.0, counts, gains, row_value, threshold,
                                               columns, rows)
        else:
            sums[0] += apply_column(into, 1.0, counts, row_value, threshold, col_ptr,
                                    col_rows, col_vals)
        sums[1] += costs[into]
        sums[2] += camera_term[into]
        for p in range(member_ptr[into], member_ptr[into + 1]):
            occupancy[member_groups[p]] += 1
        slots[sizes[0]] = into
        slot_of[into] = sizes[0]
        sizes[0] += 1
        sizes[1] += 1
        chosen[into] = True



@jit
def apply_column_with_gains(column, sign, counts, gains, row_value, threshold, columns, rows):
    """`apply_column` that also keeps the exact gains of every candidate up to date: only the
    candidates seeing a changed sample are touched (O(nnz(column) × row nnz)); returns ΔW."""
    col_ptr, col_rows, col_vals = columns
    row_ptr, row_cols, row_vals = rows
    delta = 0.0
    for p in range(col_ptr[column], col_ptr[column + 1]):
        j = col_rows[p]
        before = counts[j]
        after = before + sign * col_vals[p]
        was = before >= threshold
        now = after >= threshold
        if was != now:
            delta += row_value[j] if now else -row_value[j]
        value = row_value[j]
        if value != 0.0:
            for q in range(row_ptr[j], row_ptr[j + 1]):
                a = row_vals[q]
                old_gain = (1.0 if before + a >= threshold else 0.0) - (1.0 if was else 0.0)
                new_gain = (1.0 if after + a >= threshold else 0.0) - (1.0 if now else 0.0)
                if old_gain != new_gain:
                    gains[row_cols[q]] += value * (new_gain - old_gain)
        counts[j] = after
    return delta


