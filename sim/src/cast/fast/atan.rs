//! A branch-free polynomial `atan2` for the beam-interval hints.
//!
//! Octant reduction to `atan(a)`, `a ∈ [0, 1]`, then an odd degree-11 polynomial fitted
//! (Lawson-weighted least squares on Chebyshev nodes) to a maximum error of 1.7e-6 rad; in f32
//! the total error stays below 2e-6 rad, against a beam step of 4e-3 rad or more. The hints are
//! padded by [`HINT_PAD_RAD`], so they never exclude a beam the exact sign test would hit.
//! Written with selects only, so loops over arrays of vertices vectorise.

use std::f32::consts::{FRAC_PI_2, PI};

/// Padding added on both sides of every angular interval, radians (50× the atan error).
pub(super) const HINT_PAD_RAD: f32 = 1e-4;

const C: [f32; 6] =
    [0.999_977_2, -0.332_622_85, 0.193_540_43, -0.116_426_51, 0.052_647_31, -0.011_719_102];

/// `atan2(y, x)` in (-π, π], within 2e-6 rad; 0 for the origin, NaN for NaN input.
#[inline(always)]
pub(super) fn atan2(y: f32, x: f32) -> f32 {
    let ax = x.abs();
    let ay = y.abs();
    let hi = if ax > ay { ax } else { ay };
    let lo = if ax > ay { ay } else { ax };
    let a = lo / if hi == 0.0 { 1.0 } else { hi }; // NaN inputs propagate
    let s = a * a;
    let p = C[0] + s * (C[1] + s * (C[2] + s * (C[3] + s * (C[4] + s * C[5]))));
    let r = a * p;
    let r = if ay > ax { FRAC_PI_2 - r } else { r };
    let r = if x < 0.0 { PI - r } else { r };
    if y < 0.0 { -r } else { r }
}

/// `atan2` over whole arrays (`out[i] = atan2(y[i], x[i])`), written to vectorise.
///
/// A plain loop over scratch, not `Vec::extend`: LLVM did not inline `extend`'s
/// `extend_trusted`, so the loop ran outside the caller's AVX2 build, four lanes wide. Returns
/// the `n` results; `out` keeps its longest length (see [`super::scratch`]).
#[inline(always)]
pub(super) fn atan2_all<'a>(y: &[f32], x: &[f32], out: &'a mut Vec<f32>) -> &'a [f32] {
    let n = y.len().min(x.len());
    let out = super::scratch(out, n, 0.0);
    for ((o, &y), &x) in out.iter_mut().zip(&y[..n]).zip(&x[..n]) {
        *o = atan2(y, x);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_std_atan2_everywhere() {
        let mut worst = 0.0f64;
        for i in 0..20_000 {
            let t = i as f64 / 20_000.0 * std::f64::consts::TAU;
            for radius in [1e-3, 0.7, 3.0, 40.0] {
                let (y, x) = ((t.sin() * radius) as f32, (t.cos() * radius) as f32);
                let exact = (y as f64).atan2(x as f64);
                worst = worst.max((atan2(y, x) as f64 - exact).abs());
            }
        }
        assert!(worst < 2e-6, "worst error {worst}");
        assert!(worst * 50.0 < HINT_PAD_RAD as f64);
    }

    #[test]
    fn axes_and_degenerate_inputs() {
        assert_eq!(atan2(0.0, 0.0), 0.0);
        assert!((atan2(1.0, 0.0) - FRAC_PI_2).abs() < 2e-6);
        assert!((atan2(0.0, -1.0) - PI).abs() < 2e-6);
        assert!((atan2(-1.0, 0.0) + FRAC_PI_2).abs() < 2e-6);
        assert!(atan2(f32::NAN, 1.0).is_nan());
        assert!(atan2(1.0, f32::NAN).is_nan());
        assert!((atan2(f32::INFINITY, 1.0) - FRAC_PI_2).abs() < 2e-6);
    }
}
