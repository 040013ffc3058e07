//! The exact sparse shortcut for the first two 3×3 convolutions on a mostly-constant
//! single-channel input (an occupancy map: ~1 % hits on a constant background).
//!
//! Where a pixel's 3×3 neighbourhood is all background `v0` and inside the image, the first
//! layer's output is one constant vector `c1`; where its neighbourhood in the first layer's
//! output is all `c1` and inside the image, the second layer's output is one constant `c2`.
//! Both constants are computed by the same kernel on a constant 3×3 patch, so they are
//! bit-identical to what the dense path computes; only pixels within one (first layer) or two
//! (second layer) pixels of a hit or of the border are computed explicitly.

use super::conv::{Conv2dSpec, Geom, conv_forward_image, conv_forward_span, for_rows};
use super::simd::Isa;

/// Reusable masks of the sparse path.
#[derive(Debug, Clone, Default)]
pub(crate) struct SparseScratch {
    dirty1: Vec<bool>,
    dirty2: Vec<bool>,
    hits: Vec<bool>,
    tmp: Vec<bool>,
    patch: Vec<f32>,
    centre: Vec<f32>,
}

/// Fraction of non-background pixels above which the dense path is used instead.
const MAX_OCCUPANCY: f64 = 0.1;

/// The output of a `same` 3×3 convolution at an interior pixel whose neighbourhood holds `v`
/// in every pixel, computed by the dense kernel itself (bit-identical to it).
fn constant_response(
    isa: Isa,
    s: &Conv2dSpec,
    v: &[f32],
    k: &[f32],
    b: &[f32],
    sc: &mut SparseScratch,
) -> Vec<f32> {
    sc.patch.clear();
    for _ in 0..9 {
        sc.patch.extend_from_slice(v);
    }
    sc.centre.resize(9 * s.cout, 0.0);
    let g = Geom { h: 3, w: 3, ho: 3, wo: 3 };
    conv_forward_image(isa, s, g, &sc.patch, k, b, &mut sc.centre, false);
    sc.centre[4 * s.cout..5 * s.cout].to_vec()
}

/// `dst[p]` = some pixel within Chebyshev distance 1 of `p` is set in `src`, or `p` is on the
/// border ring (a separable 3×3 dilation: rows, then columns).
fn dilate_with_border(src: &[bool], h: usize, w: usize, tmp: &mut Vec<bool>, dst: &mut Vec<bool>) {
    tmp.clear();
    tmp.resize(h * w, false);
    for (s, d) in src.chunks_exact(w).zip(tmp.chunks_exact_mut(w)) {
        for x in 0..w {
            d[x] = s[x] || (x > 0 && s[x - 1]) || (x + 1 < w && s[x + 1]);
        }
        d[0] = true;
        d[w - 1] = true;
    }
    dst.clear();
    dst.resize(h * w, true);
    for y in 1..h - 1 {
        for x in 0..w {
            dst[y * w + x] = tmp[(y - 1) * w + x] || tmp[y * w + x] || tmp[(y + 1) * w + x];
        }
    }
}

/// Computes the first two layers (both `same` 3×3 from a 1-channel `h × w` input) sparsely
/// when the input is mostly one value; returns `false` (computing nothing) when it is not.
#[allow(clippy::too_many_arguments)]
pub(crate) fn sparse_first_layers(
    isa: Isa,
    specs: [&Conv2dSpec; 2],
    h: usize,
    w: usize,
    input: &[f32],
    params: [(&[f32], &[f32]); 2],
    outs: [&mut [f32]; 2],
    sc: &mut SparseScratch,
    par: bool,
) -> bool {
    let [s1, s2] = specs;
    if s1.cin != 1 || s1.kh != 3 || s1.kw != 3 || s2.kh != 3 || s2.kw != 3 || h < 3 || w < 3 {
        return false;
    }
    let v0 = input.iter().copied().fold(f32::INFINITY, f32::min);
    let mut hits = std::mem::take(&mut sc.hits);
    hits.clear();
    hits.extend(input.iter().map(|&v| v != v0));
    let count = hits.iter().filter(|&&b| b).count();
    if count as f64 > MAX_OCCUPANCY * input.len() as f64 || !v0.is_finite() {
        sc.hits = hits;
        return false;
    }
    let ((k1, b1), (k2, b2)) = (params[0], params[1]);
    let c1 = constant_response(isa, s1, &[v0], k1, b1, sc);
    let c2 = constant_response(isa, s2, &c1, k2, b2, sc);
    let mut dirty1 = std::mem::take(&mut sc.dirty1);
    let mut dirty2 = std::mem::take(&mut sc.dirty2);
    let mut tmp = std::mem::take(&mut sc.tmp);
    dilate_with_border(&hits, h, w, &mut tmp, &mut dirty1);
    dilate_with_border(&dirty1, h, w, &mut tmp, &mut dirty2);
    sc.hits = hits;
    sc.tmp = tmp;
    let g = Geom { h, w, ho: h, wo: w };
    let [out1, out2] = outs;
    let layer = |s: &Conv2dSpec,
                 src: &[f32],
                 k: &[f32],
                 b: &[f32],
                 c: &[f32],
                 dirty: &[bool],
                 out: &mut [f32]| {
        for_rows(out, w * s.cout, par, |y, orow, taps| {
            let mask = &dirty[y * w..][..w];
            let mut x = 0;
            while x < w {
                let run = mask[x..].iter().take_while(|&&d| d == mask[x]).count();
                let span = &mut orow[x * s.cout..(x + run) * s.cout];
                if mask[x] {
                    conv_forward_span(isa, s, g, src, k, b, y, x, span, taps);
                } else {
                    span.chunks_exact_mut(s.cout).for_each(|px| px.copy_from_slice(c));
                }
                x += run;
            }
        });
    };
    layer(s1, input, k1, b1, &c1, &dirty1, out1);
    layer(s2, out1, k2, b2, &c2, &dirty2, out2);
    sc.dirty1 = dirty1;
    sc.dirty2 = dirty2;
    true
}
