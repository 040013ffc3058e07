//! Optimal linear assignment (Hungarian algorithm, shortest augmenting paths with potentials,
//! the Jonker-Volgenant / Kuhn-Munkres family) for a rectangular `f64` cost matrix.
//!
//! Used by the scorer (matching detections to ground truth, CLEAR MOT, IDF1, HOTA) and by the
//! trackers. Semantics:
//!
//! - A pair is *allowed* when its cost is finite and `cost <= max_cost` (the gate). `NaN`, `±inf`
//!   and costs above the gate are forbidden: such pairs are never matched. `max_cost =
//!   f64::INFINITY` disables the gate.
//! - [`MatchPolicy::MaxCardinality`] (the default, as in CLEAR MOT / py-motmetrics): the
//!   assignment has the largest possible number of allowed pairs, and among those the smallest
//!   total cost. With no gate this is `scipy.optimize.linear_sum_assignment` on a rectangular
//!   matrix: `min(rows, cols)` pairs of least total cost.
//! - [`MatchPolicy::MinTotalCost`]: minimises `sum(cost - max_cost)` over the chosen pairs, i.e.
//!   a pair is only worth taking when it beats leaving both sides unmatched at `max_cost / 2`
//!   each (MATLAB's `assignDetectionsToTracks` with `costOfNonAssignment = max_cost / 2`). It
//!   can match fewer pairs than the maximum.
//! - Determinism: the result depends only on the matrix values. Ties between equally good
//!   assignments are broken by the algorithm's fixed scan order (rows in index order, columns in
//!   index order, the first minimum wins), never by hashing, threads or time.
//! - Cost: `O(n² m)` for `n = min(rows, cols)`, `m = max(rows, cols)`.
//!
//! ```
//! use scanbench_types::assign::{CostMatrix, assign};
//! // Two tracks, three detections; the pair (1, 0) is gated out (cost 9 > 5).
//! let costs = CostMatrix::new(2, 3, vec![1.0, 2.0, 4.0, 9.0, 1.0, 3.0]).unwrap();
//! let a = assign(&costs, 5.0).unwrap();
//! assert_eq!(a.pairs(), &[(0, 0), (1, 1)]);
//! assert_eq!(a.total_cost(), 2.0);
//! assert_eq!(a.col_of(1), Some(1));
//! assert_eq!(a.row_of(2), None);
//! ```

use std::fmt;

/// What can be wrong with an assignment problem.
#[derive(Debug, Clone, PartialEq)]
pub enum AssignError {
    /// `rows * cols` does not match the number of values given.
    Shape {
        /// Rows requested.
        rows: usize,
        /// Columns requested.
        cols: usize,
        /// Values supplied.
        len: usize,
    },
    /// The gate is `NaN`.
    NanGate,
}

impl fmt::Display for AssignError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            AssignError::Shape { rows, cols, len } => {
                write!(f, "cost matrix {rows}x{cols} needs {} values, got {len}", rows * cols)
            }
            AssignError::NanGate => write!(f, "assignment gate (max_cost) is NaN"),
        }
    }
}

impl std::error::Error for AssignError {}

/// A dense, row-major `rows × cols` cost matrix.
#[derive(Debug, Clone, PartialEq)]
pub struct CostMatrix {
    rows: usize,
    cols: usize,
    data: Vec<f64>,
}

impl CostMatrix {
    /// A matrix from row-major values; errors when `data.len() != rows * cols`.
    pub fn new(rows: usize, cols: usize, data: Vec<f64>) -> Result<Self, AssignError> {
        if rows.checked_mul(cols) != Some(data.len()) {
            return Err(AssignError::Shape { rows, cols, len: data.len() });
        }
        Ok(Self { rows, cols, data })
    }
    /// A matrix whose entry `(r, c)` is `cost(r, c)`.
    pub fn from_fn(rows: usize, cols: usize, mut cost: impl FnMut(usize, usize) -> f64) -> Self {
        let mut data = Vec::with_capacity(rows * cols);
        for r in 0..rows {
            for c in 0..cols {
                data.push(cost(r, c));
            }
        }
        Self { rows, cols, data }
    }
    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.rows
    }
    /// Number of columns.
    pub fn cols(&self) -> usize {
        self.cols
    }
    /// Entry `(r, c)`; panics when out of range, like slice indexing.
    pub fn get(&self, r: usize, c: usize) -> f64 {
        assert!(r < self.rows && c < self.cols, "cost index ({r}, {c}) out of range");
        self.data[r * self.cols + c]
    }
    /// The row-major values.
    pub fn as_slice(&self) -> &[f64] {
        &self.data
    }
}

/// How to trade the number of pairs against their cost (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum MatchPolicy {
    /// As many allowed pairs as possible, then the least total cost.
    #[default]
    MaxCardinality,
    /// The least `sum(cost - max_cost)`: unmatched sides cost `max_cost / 2` each.
    MinTotalCost,
}

/// The result: matched `(row, col)` pairs sorted by row, plus lookups both ways.
#[derive(Debug, Clone, PartialEq)]
pub struct Assignment {
    pairs: Vec<(usize, usize)>,
    row_to_col: Vec<Option<usize>>,
    col_to_row: Vec<Option<usize>>,
    total_cost: f64,
}

impl Assignment {
    /// Matched `(row, col)` pairs, sorted by row.
    pub fn pairs(&self) -> &[(usize, usize)] {
        &self.pairs
    }
    /// Number of matched pairs.
    pub fn len(&self) -> usize {
        self.pairs.len()
    }
    /// No pair matched.
    pub fn is_empty(&self) -> bool {
        self.pairs.is_empty()
    }
    /// The column matched to `row`, if any (`None` also for an out-of-range row).
    pub fn col_of(&self, row: usize) -> Option<usize> {
        self.row_to_col.get(row).copied().flatten()
    }
    /// The row matched to `col`, if any (`None` also for an out-of-range column).
    pub fn row_of(&self, col: usize) -> Option<usize> {
        self.col_to_row.get(col).copied().flatten()
    }
    /// Sum of the original costs of the matched pairs (0 when none), summed in row order.
    pub fn total_cost(&self) -> f64 {
        self.total_cost
    }
}

/// Optimal assignment with [`MatchPolicy::MaxCardinality`]: pairs with `cost > max_cost` (or a
/// non-finite cost) are never matched. Errors only when `max_cost` is `NaN`.
pub fn assign(costs: &CostMatrix, max_cost: f64) -> Result<Assignment, AssignError> {
    assign_with(costs, max_cost, MatchPolicy::MaxCardinality)
}

/// Optimal assignment under the given policy (see the module docs).
pub fn assign_with(
    costs: &CostMatrix,
    max_cost: f64,
    policy: MatchPolicy,
) -> Result<Assignment, AssignError> {
    if max_cost.is_nan() {
        return Err(AssignError::NanGate);
    }
    let allowed = |c: f64| c.is_finite() && c <= max_cost;
    // An infinite non-assignment cost makes every allowed pair worth taking: same as MaxCardinality.
    let policy = if max_cost.is_infinite() { MatchPolicy::MaxCardinality } else { policy };

    // Work on an n × m matrix with n <= m, transposing when there are more rows than columns.
    let transpose = costs.rows > costs.cols;
    let (n, m) = if transpose { (costs.cols, costs.rows) } else { (costs.rows, costs.cols) };
    let at = |i: usize, j: usize| if transpose { costs.get(j, i) } else { costs.get(i, j) };

    let transposed: Vec<f64> = (0..n * m).map(|k| at(k / m, k % m)).collect();
    let allowed_max_abs =
        transposed.iter().filter(|&&c| allowed(c)).fold(0.0_f64, |acc, c| acc.max(c.abs()));
    let work: Vec<f64> = match policy {
        MatchPolicy::MaxCardinality => {
            // Scale by a power of two (exact) into [-2, 2], shift by 1; a forbidden cell costs
            // more than any n allowed cells together, so cardinality is maximised first.
            let scale = pow2_at_least(allowed_max_abs);
            let big = 4.0 * n as f64 + 1.0;
            transposed.iter().map(|&c| if allowed(c) { c / scale + 1.0 } else { big }).collect()
        }
        MatchPolicy::MinTotalCost => {
            // Allowed cells cost (c - gate) <= 0, forbidden ones 0 (= leaving both unmatched).
            let scale = pow2_at_least(allowed_max_abs.max(max_cost.abs()));
            let gate = max_cost / scale;
            transposed.iter().map(|&c| if allowed(c) { c / scale - gate } else { 0.0 }).collect()
        }
    };

    let row_match = hungarian(n, m, &work);
    let mut row_to_col = vec![None; costs.rows];
    let mut col_to_row = vec![None; costs.cols];
    for (i, j) in row_match.into_iter().enumerate() {
        let Some(j) = j else { continue };
        let (r, c) = if transpose { (j, i) } else { (i, j) };
        if allowed(costs.get(r, c)) {
            row_to_col[r] = Some(c);
            col_to_row[c] = Some(r);
        }
    }
    let pairs: Vec<(usize, usize)> =
        row_to_col.iter().enumerate().filter_map(|(r, c)| c.map(|c| (r, c))).collect();
    let total_cost = pairs.iter().map(|&(r, c)| costs.get(r, c)).sum();
    Ok(Assignment { pairs, row_to_col, col_to_row, total_cost })
}

/// The smallest power of two `>= x` (1 for `x <= 1`), capped at 2^1023 so that `x / s < 2` for
/// every finite `x`; dividing by a power of two is exact.
fn pow2_at_least(x: f64) -> f64 {
    const MAX_POW2: f64 = f64::from_bits(0x7FE0_0000_0000_0000); // 2^1023
    let mut s = 1.0_f64;
    while s < x && s < MAX_POW2 {
        s *= 2.0;
    }
    s
}

/// Minimum-cost assignment of every row of a finite `n × m` matrix (`n <= m`) to a distinct
/// column: shortest augmenting paths with row/column potentials, one row at a time.
/// Returns the column of each row (always `Some` for finite costs).
fn hungarian(n: usize, m: usize, a: &[f64]) -> Vec<Option<usize>> {
    debug_assert!(n <= m && a.len() == n * m);
    // 1-based internally; index 0 is the virtual start column / unmatched marker.
    let mut u = vec![0.0_f64; n + 1];
    let mut v = vec![0.0_f64; m + 1];
    let mut p = vec![0_usize; m + 1]; // p[j] = row matched to column j (0 = none)
    let mut way = vec![0_usize; m + 1];
    let mut minv = vec![f64::INFINITY; m + 1];
    let mut used = vec![false; m + 1];
    'rows: for i in 1..=n {
        p[0] = i;
        let mut j0 = 0;
        minv.fill(f64::INFINITY);
        used.fill(false);
        loop {
            used[j0] = true;
            let i0 = p[j0];
            let mut delta = f64::INFINITY;
            let mut j1 = 0;
            for j in 1..=m {
                if used[j] {
                    continue;
                }
                let cur = a[(i0 - 1) * m + (j - 1)] - u[i0] - v[j];
                if cur < minv[j] {
                    minv[j] = cur;
                    way[j] = j0;
                }
                if minv[j] < delta {
                    delta = minv[j];
                    j1 = j;
                }
            }
            if j1 == 0 {
                // Unreachable for finite costs with n <= m; leave the row unmatched rather than
                // corrupt the matching.
                continue 'rows;
            }
            for j in 0..=m {
                if used[j] {
                    u[p[j]] += delta;
                    v[j] -= delta;
                } else {
                    minv[j] -= delta;
                }
            }
            j0 = j1;
            if p[j0] == 0 {
                break;
            }
        }
        // Augment along the alternating path back to the virtual column.
        while j0 != 0 {
            let j1 = way[j0];
            p[j0] = p[j1];
            j0 = j1;
        }
    }
    let mut col_of_row = vec![None; n];
    for j in 1..=m {
        if p[j] != 0 {
            col_of_row[p[j] - 1] = Some(j - 1);
        }
    }
    col_of_row
}

#[cfg(test)]
#[path = "assign_tests.rs"]
mod tests;
