use super::*;
use proptest::prelude::*;

const F: f64 = f64::NAN; // a forbidden cell

fn m(rows: usize, cols: usize, v: &[f64]) -> CostMatrix {
    CostMatrix::new(rows, cols, v.to_vec()).unwrap()
}

#[test]
fn square_known_optimum() {
    // Optimum 1 + 2 + 2 = 5 (every other permutation costs more).
    let a =
        assign(&m(3, 3, &[4.0, 1.0, 3.0, 2.0, 0.0, 5.0, 3.0, 2.0, 2.0]), f64::INFINITY).unwrap();
    assert_eq!(a.pairs(), &[(0, 1), (1, 0), (2, 2)]);
    assert_eq!(a.total_cost(), 5.0);
}

#[test]
fn rectangular_both_ways() {
    // 2 x 3: row 0 -> col 2 (1), row 1 -> col 0 (2); total 3.
    let wide = m(2, 3, &[5.0, 4.0, 1.0, 2.0, 8.0, 1.5]);
    let a = assign(&wide, f64::INFINITY).unwrap();
    assert_eq!(a.pairs(), &[(0, 2), (1, 0)]);
    assert_eq!(a.total_cost(), 3.0);
    // The transpose gives the transposed answer.
    let tall = CostMatrix::from_fn(3, 2, |r, c| wide.get(c, r));
    let b = assign(&tall, f64::INFINITY).unwrap();
    assert_eq!(b.pairs(), &[(0, 1), (2, 0)]);
    assert_eq!(b.total_cost(), 3.0);
    assert_eq!(b.row_of(0), Some(2));
    assert_eq!(b.col_of(1), None);
}

#[test]
fn gate_forbids_and_cardinality_comes_first() {
    // One column, two rows: the cheaper row wins even though row 0 comes first.
    let a = assign(&m(2, 1, &[5.0, 1.0]), 10.0).unwrap();
    assert_eq!(a.pairs(), &[(1, 0)]);
    // (0,0) alone costs 1, but two pairs (0,1) + (1,0) = 4 are preferred.
    let b = assign(&m(2, 2, &[1.0, 2.0, 2.0, 100.0]), 10.0).unwrap();
    assert_eq!(b.pairs(), &[(0, 1), (1, 0)]);
    assert_eq!(b.total_cost(), 4.0);
    // A cost exactly at the gate is allowed, just above it is not.
    assert_eq!(assign(&m(1, 1, &[10.0]), 10.0).unwrap().len(), 1);
    assert!(assign(&m(1, 1, &[10.000001]), 10.0).unwrap().is_empty());
}

#[test]
fn min_total_cost_may_match_fewer() {
    // (0,0): 1 - 10 = -9 beats (0,1) + (1,0): (9 - 10) * 2 = -2.
    let c = m(2, 2, &[1.0, 9.0, 9.0, F]);
    let a = assign_with(&c, 10.0, MatchPolicy::MinTotalCost).unwrap();
    assert_eq!(a.pairs(), &[(0, 0)]);
    let b = assign_with(&c, 10.0, MatchPolicy::MaxCardinality).unwrap();
    assert_eq!(b.pairs(), &[(0, 1), (1, 0)]);
    assert_eq!(b.total_cost(), 18.0);
}

#[test]
fn non_finite_cells_are_forbidden_and_nan_gate_is_an_error() {
    let c = m(2, 2, &[F, f64::INFINITY, f64::NEG_INFINITY, 3.0]);
    let a = assign(&c, f64::INFINITY).unwrap();
    assert_eq!(a.pairs(), &[(1, 1)]);
    assert!(assign(&m(2, 3, &[F; 6]), 1.0).unwrap().is_empty());
    assert_eq!(assign(&c, f64::NAN), Err(AssignError::NanGate));
}

#[test]
fn empty_and_malformed_shapes() {
    for (r, c) in [(0, 0), (0, 3), (3, 0)] {
        let a = assign(&CostMatrix::from_fn(r, c, |_, _| 1.0), 1.0).unwrap();
        assert!(a.is_empty());
        assert_eq!(a.total_cost(), 0.0);
    }
    assert_eq!(
        CostMatrix::new(2, 2, vec![1.0; 3]),
        Err(AssignError::Shape { rows: 2, cols: 2, len: 3 })
    );
}

#[test]
fn extreme_magnitudes_do_not_overflow() {
    let c = m(2, 2, &[f64::MAX, -f64::MAX, -f64::MAX, f64::MAX]);
    let a = assign(&c, f64::INFINITY).unwrap();
    assert_eq!(a.pairs(), &[(0, 1), (1, 0)]);
    let b = assign_with(&m(1, 2, &[1e300, -1e300]), 1e300, MatchPolicy::MinTotalCost).unwrap();
    assert_eq!(b.pairs(), &[(0, 1)]);
}

#[test]
fn ties_are_deterministic_and_complete() {
    let c = CostMatrix::from_fn(4, 5, |_, _| 1.0);
    let a = assign(&c, f64::INFINITY).unwrap();
    assert_eq!(a, assign(&c, f64::INFINITY).unwrap());
    assert_eq!(a.len(), 4);
    assert_eq!(a.total_cost(), 4.0);
}

/// Every partial matching of allowed pairs as `(#pairs, total cost)`, by exhaustive search.
fn all_matchings(c: &CostMatrix, gate: f64) -> Vec<(usize, f64)> {
    fn rec(
        c: &CostMatrix,
        gate: f64,
        row: usize,
        used: &mut [bool],
        acc: (usize, f64),
        out: &mut Vec<(usize, f64)>,
    ) {
        if row == c.rows() {
            out.push(acc);
            return;
        }
        rec(c, gate, row + 1, used, acc, out);
        for col in 0..c.cols() {
            let v = c.get(row, col);
            if !used[col] && v.is_finite() && v <= gate {
                used[col] = true;
                rec(c, gate, row + 1, used, (acc.0 + 1, acc.1 + v), out);
                used[col] = false;
            }
        }
    }
    let mut out = Vec::new();
    rec(c, gate, 0, &mut vec![false; c.cols()], (0, 0.0), &mut out);
    out
}

/// The optimum by brute force: lexicographically (max #pairs, min cost), or min `sum(cost - gate)`.
fn brute_force(c: &CostMatrix, gate: f64, policy: MatchPolicy) -> (usize, f64) {
    let all = all_matchings(c, gate);
    match policy {
        MatchPolicy::MaxCardinality => {
            let k = all.iter().map(|m| m.0).max().unwrap_or(0);
            let s = all.iter().filter(|m| m.0 == k).map(|m| m.1).fold(f64::INFINITY, f64::min);
            (k, s)
        }
        MatchPolicy::MinTotalCost => all
            .into_iter()
            .min_by(|a, b| (a.1 - a.0 as f64 * gate).total_cmp(&(b.1 - b.0 as f64 * gate)))
            .unwrap_or((0, 0.0)),
    }
}

fn cell() -> impl Strategy<Value = f64> {
    prop_oneof![
        6 => (0u8..6).prop_map(f64::from),      // small integers: many ties
        6 => -5.0f64..5.0,
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
    ]
}

proptest! {
    #[test]
    fn matches_brute_force(
        (rows, cols, data) in (0usize..=5, 0usize..=5)
            .prop_flat_map(|(r, c)| (Just(r), Just(c), prop::collection::vec(cell(), r * c))),
        gate in prop_oneof![Just(f64::INFINITY), -2.0f64..6.0],
        min_total in any::<bool>(),
    ) {
        let c = CostMatrix::new(rows, cols, data).unwrap();
        let policy = if min_total { MatchPolicy::MinTotalCost } else { MatchPolicy::MaxCardinality };
        let a = assign_with(&c, gate, policy).unwrap();
        // A valid matching of allowed pairs, with consistent lookups.
        let mut seen = vec![false; cols];
        for &(r, col) in a.pairs() {
            let v = c.get(r, col);
            prop_assert!(v.is_finite() && v <= gate);
            prop_assert!(!seen[col]);
            seen[col] = true;
            prop_assert_eq!(a.col_of(r), Some(col));
            prop_assert_eq!(a.row_of(col), Some(r));
        }
        // With no gate, leaving a pair unmatched costs infinitely much: MaxCardinality.
        let effective = if gate.is_infinite() { MatchPolicy::MaxCardinality } else { policy };
        let (best_k, best_sum) = brute_force(&c, gate, effective);
        match effective {
            MatchPolicy::MaxCardinality => {
                prop_assert_eq!(a.len(), best_k);
                prop_assert!((a.total_cost() - best_sum).abs() < 1e-9);
            }
            MatchPolicy::MinTotalCost => {
                let ours = a.total_cost() - a.len() as f64 * gate;
                let theirs = best_sum - best_k as f64 * gate;
                prop_assert!((ours - theirs).abs() < 1e-9, "{ours} vs {theirs}");
            }
        }
    }
}
