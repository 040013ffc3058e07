//! The per-configuration beam cache: f32 directions in chunks, f64 directions, and the map from
//! sensor-frame angles to beam indices used by the interval hints.

use super::CHUNK;
use super::atan::HINT_PAD_RAD;
use crate::cast::BeamTable;
use std::f32::consts::TAU;

/// How beam indices follow from angles.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Layout {
    /// `angle_i = angle_min + i·increment` (to 1e-9 rad), spanning less than a full turn.
    Uniform { angle_min_rad: f32, increment_rad: f32 },
    /// Anything else: every primitive is tested against every chunk (slower, still exact).
    Irregular,
}

/// The directions of one chunk of beams.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct ChunkDirs {
    pub cos: [f32; CHUNK],
    pub sin: [f32; CHUNK],
}

/// Directions of one [`BeamTable`], prepared for the chunked kernels.
#[derive(Debug, Clone, Default)]
pub(super) struct BeamCache {
    /// [`BeamTable::id`] of the table described.
    table_id: Option<u64>,
    /// Unit directions, f64, one per beam.
    pub cos64: Vec<f64>,
    pub sin64: Vec<f64>,
    /// Unit directions, f32, in chunks padded with zero directions.
    pub dirs: Vec<ChunkDirs>,
    layout: Option<Layout>,
}

impl BeamCache {
    /// Number of beams.
    pub fn len(&self) -> usize {
        self.cos64.len()
    }

    /// Number of chunks.
    pub fn chunks(&self) -> usize {
        self.dirs.len()
    }

    /// Makes the cache describe `beams` (free when it already does: the tables' ids match).
    #[inline(always)]
    pub fn prepare(&mut self, beams: &BeamTable) {
        if self.table_id == Some(beams.id()) {
            return;
        }
        self.table_id = Some(beams.id());
        let (cos, sin) = (beams.cos(), beams.sin());
        let n = cos.len();
        self.cos64.clear();
        self.sin64.clear();
        for (&c, &s) in cos.iter().zip(sin) {
            let norm = c.hypot(s);
            let (c, s) = if norm > 0.0 { (c / norm, s / norm) } else { (f64::NAN, f64::NAN) };
            self.cos64.push(c);
            self.sin64.push(s);
        }
        let chunks = n.div_ceil(CHUNK);
        self.dirs.clear();
        self.dirs.resize(chunks, ChunkDirs { cos: [0.0; CHUNK], sin: [0.0; CHUNK] });
        for i in 0..n {
            self.dirs[i / CHUNK].cos[i % CHUNK] = self.cos64[i] as f32;
            self.dirs[i / CHUNK].sin[i % CHUNK] = self.sin64[i] as f32;
        }
        self.layout = Some(self.find_layout());
    }

    fn find_layout(&self) -> Layout {
        let n = self.len();
        if n == 0 {
            return Layout::Irregular;
        }
        let mut unwrapped = Vec::with_capacity(n);
        let mut prev = f64::NAN;
        for (&c, &s) in self.cos64.iter().zip(&self.sin64) {
            let mut a = s.atan2(c);
            if prev.is_finite() {
                a += ((prev - a) / std::f64::consts::TAU).round() * std::f64::consts::TAU;
            }
            unwrapped.push(a);
            prev = a;
        }
        let first = unwrapped[0];
        let inc = if n > 1 { (unwrapped[n - 1] - first) / (n - 1) as f64 } else { 1.0 };
        let fov = inc * (n - 1) as f64;
        let regular = unwrapped
            .iter()
            .enumerate()
            .all(|(i, &a)| (a - (first + inc * i as f64)).abs() <= 1e-9);
        if regular && inc > 0.0 && fov + 4.0 * f64::from(HINT_PAD_RAD) < std::f64::consts::TAU {
            Layout::Uniform { angle_min_rad: first as f32, increment_rad: inc as f32 }
        } else {
            Layout::Irregular
        }
    }

    /// For each primitive `k`, the counter-clockwise interval `[lo_rad[k], lo_rad[k] +
    /// span_rad[k]]` (sensor frame), padded by the hint tolerance, in beam-index units from the
    /// first beam: `[x0, x1]` with `0 <= x0 < turn` ([`BeamSpans::turn`]), so the beams it
    /// holds are those with index in `[x0, x1]` or `[x0 - turn, x1 - turn]`. `[-inf, +inf]`
    /// (every beam) for an irregular table or an interval that is not finite. Branch-free.
    /// Written to the first `n` entries of `out` (scratch, see [`super::scratch`]), `n` the
    /// shorter input's length.
    #[inline(always)]
    pub fn beam_spans(
        &self,
        lo_rad: &[f32],
        span_rad: &[f32],
        out: &mut Vec<[f32; 2]>,
    ) -> BeamSpans {
        let all = [f32::NEG_INFINITY, f32::INFINITY];
        let last = self.len() as i32 - 1;
        let n = lo_rad.len().min(span_rad.len());
        let out = super::scratch(out, n, all);
        let Some(Layout::Uniform { angle_min_rad, increment_rad, .. }) = self.layout else {
            out.fill(all);
            return BeamSpans { last, turn: f32::INFINITY };
        };
        let inv_inc = 1.0 / increment_rad;
        // A plain loop over scratch, not `Vec::extend`, whose `fold` LLVM did not inline into
        // the caster's AVX2 build.
        for ((o, &lo), &span) in out.iter_mut().zip(&lo_rad[..n]).zip(&span_rad[..n]) {
            let start = wrap_turn(lo - angle_min_rad - HINT_PAD_RAD);
            let width = span + 2.0 * HINT_PAD_RAD;
            // NaN fails every comparison: a non-finite interval covers everything.
            let bounded = (0.0..TAU).contains(&start) & (width < TAU);
            *o = if bounded { [start * inv_inc, (start + width) * inv_inc] } else { all };
        }
        BeamSpans { last, turn: TAU * inv_inc }
    }
}

/// How to read [`BeamCache::beam_spans`].
#[derive(Debug, Clone, Copy)]
pub(super) struct BeamSpans {
    /// Index of the last beam.
    pub last: i32,
    /// A full turn in beam-index units.
    pub turn: f32,
}

impl BeamSpans {
    /// The inclusive beam-index ranges of one interval (at most two; empty ones dropped).
    #[inline(always)]
    pub fn ranges(&self, [x0, x1]: [f32; 2], mut emit: impl FnMut(i32, i32)) {
        if x0 == f32::NEG_INFINITY {
            if self.last >= 0 {
                emit(0, self.last);
            }
            return;
        }
        for offset in [0.0, self.turn] {
            let (y0, y1) = (x0 - offset, x1 - offset);
            // Tested before the conversions: the second range (a wrap past a full turn) is
            // nearly always empty, and this skips it for the price of one predictable branch.
            if y1 >= 0.0 {
                let first = ceil_nonneg(y0);
                // `y1` is not NaN here, so this is `min(trunc(y1), last)`.
                let last = trunc_clamped(y1, self.last as f32);
                if first <= last {
                    emit(first, last);
                }
            }
        }
    }
}

/// `x` wrapped into `[0, 2π)` when it lies in `[-4π, 4π)` (selects only); anything else stays
/// outside and is caught by the caller.
#[inline(always)]
fn wrap_turn(x: f32) -> f32 {
    let x = if x < 0.0 { x + TAU } else { x };
    let x = if x < 0.0 { x + TAU } else { x };
    let x = if x >= TAU { x - TAU } else { x };
    if x >= TAU { x - TAU } else { x }
}

/// `ceil(max(x, 0))`, NaN to 0 (no library call: SSE4.1's `roundss` is not in the default
/// target), saturated at 2³⁰ (far past any beam index, so the ranges come out the same).
/// [`trunc_clamped`] does the clamp at 0, and a negative or NaN `x` fails `t < x`.
#[inline(always)]
fn ceil_nonneg(x: f32) -> i32 {
    let t = trunc_clamped(x, f32::INFINITY);
    t + i32::from((t as f32) < x)
}

/// `trunc(x)` clamped to `[0, hi]`, NaN to 0, for `hi` a whole number in `[0, 2³⁰]`: what
/// `(x as i32).clamp(0, hi as i32)` gives (and -1 for `hi = -1`, an empty beam table). Rust's
/// `as` saturates and maps NaN to 0 with two compares and conditional moves after the
/// conversion, and `f32::max`/`min` keep IEEE NaN semantics with a blend each; here each clamp
/// is a select that compiles to one `maxss`/`minss` (a NaN fails `x > 0` and becomes 0), and
/// the conversion is one `cvttss2si`. `hi` itself is first clamped to `[-1, 2³⁰]` (NaN to -1),
/// so the function is sound whatever it is given; with a constant or loop-invariant `hi` that
/// costs nothing per call.
#[inline(always)]
pub(super) fn trunc_clamped(x: f32, hi: f32) -> i32 {
    const TOP: f32 = (1u32 << 30) as f32;
    let hi = if hi > -1.0 { hi } else { -1.0 };
    let hi = if hi < TOP { hi } else { TOP };
    let x = if x > 0.0 { x } else { 0.0 };
    let x = if x < hi { x } else { hi };
    // SAFETY: `hi` is in `[-1, 2^30]`, so `x` is now finite and in `[-1, 2^30]`, where it
    // truncates to a value `i32` holds, which is all `to_int_unchecked` asks.
    unsafe { x.to_int_unchecked::<i32>() }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clamped_truncation_is_the_saturating_cast_clamped() {
        let specials = [f32::NAN, -f32::NAN, f32::INFINITY, f32::NEG_INFINITY, -0.0, 0.0];
        let mut xs: Vec<f32> = specials.to_vec();
        for k in -40..=40 {
            let x = 1.7f32.powi(k);
            xs.extend([x, -x, x.floor(), x.floor() + 0.5, x.next_up(), x.next_down()]);
        }
        xs.extend([2f32.powi(30), 2f32.powi(31), 2f32.powi(32), 63.0, 63.999_99, 64.0]);
        for hi in [0, 1, 63, 681, 1080, 1 << 30] {
            for &x in &xs {
                let expected = (x as i32).clamp(0, hi);
                assert_eq!(trunc_clamped(x, hi as f32), expected, "x = {x}, hi = {hi}");
            }
        }
        assert!(xs.iter().all(|&x| trunc_clamped(x, -1.0) == -1));
        // Any `hi` is clamped to [-1, 2^30] first, so nothing leaves i32's range.
        assert_eq!(trunc_clamped(3e9, 1e12), 1 << 30);
        assert_eq!(trunc_clamped(5.5, f32::NAN), -1);
        assert_eq!(trunc_clamped(3.0, -5.0), -1);
        // Beam ranges: the ceiling, saturated far past any beam index.
        let cases = [(0.0, 0), (0.25, 1), (3.0, 3), (3.5, 4), (1e12, (1 << 30) + 1), (-2.5, 0)];
        for (x, c) in cases.into_iter().chain([(f32::NAN, 0), (-0.0, 0)]) {
            assert_eq!(ceil_nonneg(x), c, "ceil({x})");
        }
    }
}
