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

/// Reusable masks (one bit per pixel, rows padded to whole 64-bit words) and rows of the
/// sparse path.
#[derive(Debug, Clone, Default)]
pub(crate) struct SparseScratch {
    dirty1: Vec<u64>,
    dirty2: Vec<u64>,
    hits: Vec<u64>,
    tmp: Vec<u64>,
    patch: Vec<f32>,
    const1: Vec<f32>,
    const2: Vec<f32>,
}

/// Fraction of non-background pixels above which the dense path is used instead.
const MAX_OCCUPANCY: f64 = 0.1;

/// Clean gaps shorter than this between two dirty runs of a row are computed with them (one
/// span instead of two): every pixel computed explicitly has the dense path's bits anyway, and
/// short spans waste most of a register block.
const MERGE_GAP: usize = 8;

/// Side of the all-background patch the constant rows are read from: its middle row has, at
/// both ends, the values of pixels next to the left and right borders (one or two columns in)
/// and, in the middle, the interior value, none of them touched by the top or bottom border.
const PATCH: usize = 7;

/// The first two layers' outputs on an all-`v0` `PATCH × PATCH` image, computed by the dense
/// kernels themselves (so with their bits): row `PATCH / 2` of each, `PATCH * cout` values.
#[allow(clippy::too_many_arguments)]
fn patch_rows(
    isa: Isa,
    [s1, s2]: [&Conv2dSpec; 2],
    v0: f32,
    [(k1, b1), (k2, b2)]: [(&[f32], &[f32]); 2],
    sc: &mut SparseScratch,
) -> (Vec<f32>, Vec<f32>) {
    let g = Geom { h: PATCH, w: PATCH, ho: PATCH, wo: PATCH };
    sc.patch.clear();
    sc.patch.resize(PATCH * PATCH, v0);
    let mut l1 = vec![0.0; PATCH * PATCH * s1.cout];
    let mut l2 = vec![0.0; PATCH * PATCH * s2.cout];
    conv_forward_image(isa, s1, g, &sc.patch, k1, b1, &mut l1, false);
    conv_forward_image(isa, s2, g, &l1, k2, b2, &mut l2, false);
    let mid = |v: &[f32], c: usize| v[PATCH / 2 * PATCH * c..][..PATCH * c].to_vec();
    (mid(&l1, s1.cout), mid(&l2, s2.cout))
}

/// A constant row of `w` pixels: the interior value of `patch` (a middle patch row), and, when
/// `edges` > 0, its first and last `edges` pixels at the row's ends.
fn constant_row(patch: &[f32], c: usize, w: usize, edges: usize, row: &mut Vec<f32>) {
    let interior = &patch[PATCH / 2 * c..][..c];
    row.clear();
    for x in 0..w {
        let p = if x < edges {
            x
        } else if x + edges >= w {
            PATCH - (w - x)
        } else {
            PATCH / 2
        };
        row.extend_from_slice(if p == PATCH / 2 { interior } else { &patch[p * c..][..c] });
    }
}

/// 64-bit words per mask row of `w` pixels.
fn words(w: usize) -> usize {
    w.div_ceil(64)
}

/// The bits of the last word of a row that are pixels.
fn last_word_mask(w: usize) -> u64 {
    match w % 64 {
        0 => !0,
        r => (1u64 << r) - 1,
    }
}

/// `dst[p]` = some pixel within Chebyshev distance 1 of `p` is set in `src`, or `p` is in the
/// first or last row, or (`ring_cols`) the first or last column (a separable 3×3 dilation of
/// bit rows: words shifted with their neighbours' carry bits, then rows or-ed).
fn dilate_with_border(
    src: &[u64],
    h: usize,
    w: usize,
    ring_cols: bool,
    tmp: &mut Vec<u64>,
    dst: &mut Vec<u64>,
) {
    let n = words(w);
    let last = last_word_mask(w);
    tmp.clear();
    tmp.resize(h * n, 0);
    for (s, d) in src.chunks_exact(n).zip(tmp.chunks_exact_mut(n)) {
        for i in 0..n {
            let left = if i > 0 { s[i - 1] >> 63 } else { 0 };
            let right = if i + 1 < n { s[i + 1] << 63 } else { 0 };
            d[i] = s[i] | (s[i] << 1) | left | (s[i] >> 1) | right;
        }
        if ring_cols {
            d[0] |= 1;
            d[(w - 1) / 64] |= 1 << ((w - 1) % 64);
        }
        d[n - 1] &= last;
    }
    dst.clear();
    dst.resize(h * n, 0);
    for y in 0..h {
        let row = &mut dst[y * n..][..n];
        if y == 0 || y + 1 == h {
            row.fill(!0);
            row[n - 1] &= last;
        } else {
            for (i, d) in row.iter_mut().enumerate() {
                *d = tmp[(y - 1) * n + i] | tmp[y * n + i] | tmp[(y + 1) * n + i];
            }
        }
    }
}

/// The first pixel at or after `from` whose bit is `want`, or `w`.
fn next_bit(mask: &[u64], from: usize, w: usize, want: bool) -> usize {
    let mut i = from / 64;
    if from >= w {
        return w;
    }
    let flip = if want { 0 } else { !0 };
    let mut word = (mask[i] ^ flip) & (!0u64 << (from % 64));
    loop {
        if word != 0 {
            return (i * 64 + word.trailing_zeros() as usize).min(w);
        }
        i += 1;
        if i == mask.len() {
            return w;
        }
        word = mask[i] ^ flip;
    }
}

/// Calls `f(xa, xb)` for the runs of set bits of one mask row, in order, runs separated by
/// fewer than [`MERGE_GAP`] clear pixels merged.
fn dirty_runs(mask: &[u64], w: usize, mut f: impl FnMut(usize, usize)) {
    let mut x = next_bit(mask, 0, w, true);
    while x < w {
        let mut end = next_bit(mask, x, w, false);
        loop {
            let next = next_bit(mask, end, w, true);
            if next < w && next - end < MERGE_GAP {
                end = next_bit(mask, next, w, false);
            } else {
                break;
            }
        }
        f(x, end);
        x = next_bit(mask, end, w, true);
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
    if !v0.is_finite() {
        return false;
    }
    let n = words(w);
    let mut hits = std::mem::take(&mut sc.hits);
    hits.clear();
    hits.resize(h * n, 0);
    let mut count = 0usize;
    for (row, bits) in input.chunks_exact(w).zip(hits.chunks_exact_mut(n)) {
        for (i, chunk) in row.chunks(64).enumerate() {
            let word =
                chunk.iter().enumerate().fold(0u64, |m, (b, &v)| m | (u64::from(v != v0) << b));
            bits[i] = word;
            count += word.count_ones() as usize;
        }
    }
    if count as f64 > MAX_OCCUPANCY * input.len() as f64 {
        sc.hits = hits;
        return false;
    }
    let ((k1, b1), (k2, b2)) = (params[0], params[1]);
    let (p1, p2) = patch_rows(isa, specs, v0, params, sc);
    // Pixels next to the left and right borders (and not near a hit or the top or bottom) are
    // one constant per column too, read from the patch; on images too small for that, the
    // border columns are computed.
    let edge_constants = h >= PATCH && w >= PATCH;
    let mut dirty1 = std::mem::take(&mut sc.dirty1);
    let mut dirty2 = std::mem::take(&mut sc.dirty2);
    let mut tmp = std::mem::take(&mut sc.tmp);
    dilate_with_border(&hits, h, w, !edge_constants, &mut tmp, &mut dirty1);
    dilate_with_border(&dirty1, h, w, !edge_constants, &mut tmp, &mut dirty2);
    sc.hits = hits;
    sc.tmp = tmp;
    let mut const1 = std::mem::take(&mut sc.const1);
    let mut const2 = std::mem::take(&mut sc.const2);
    let edges = |n: usize| if edge_constants { n } else { 0 };
    constant_row(&p1, s1.cout, w, edges(1), &mut const1);
    constant_row(&p2, s2.cout, w, edges(2), &mut const2);
    let g = Geom { h, w, ho: h, wo: w };
    let [out1, out2] = outs;
    let layer = |s: &Conv2dSpec,
                 src: &[f32],
                 k: &[f32],
                 b: &[f32],
                 crow: &[f32],
                 dirty: &[u64],
                 out: &mut [f32]| {
        let c = s.cout;
        for_rows(out, w * c, par, |y, orow, taps| {
            let mut x = 0;
            dirty_runs(&dirty[y * n..][..n], w, |xa, xb| {
                orow[x * c..xa * c].copy_from_slice(&crow[x * c..xa * c]);
                conv_forward_span(isa, s, g, src, k, b, y, xa, &mut orow[xa * c..xb * c], taps);
                x = xb;
            });
            orow[x * c..].copy_from_slice(&crow[x * c..]);
        });
    };
    layer(s1, input, k1, b1, &const1, &dirty1, out1);
    layer(s2, out1, k2, b2, &const2, &dirty2, out2);
    sc.dirty1 = dirty1;
    sc.dirty2 = dirty2;
    sc.const1 = const1;
    sc.const2 = const2;
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::tests::util::{rand_vec, same_bits};

    /// Widths that are not whole mask words, hits on word boundaries, borders and corners, and
    /// clusters closer than the merge gap: the sparse layers have the dense layers' bits.
    #[test]
    fn sparse_layers_match_dense_on_odd_widths() {
        let isa = Isa::detect();
        let (s1, s2) = (Conv2dSpec::same3x3(1, 8, true), Conv2dSpec::same3x3(8, 8, true));
        let (k1, b1) = (rand_vec(9 * 8, 1), rand_vec(8, 2));
        let (k2, b2) = (rand_vec(9 * 64, 3), rand_vec(8, 4));
        for (h, w) in [(37, 100), (5, 130), (64, 64), (4, 40), (20, 65)] {
            let mut x = vec![0.0f32; h * w];
            for (y, c) in [
                (0, 0),
                (h / 2, 63),
                (h / 2, 64),
                (1, w - 1),
                (h - 1, w / 2),
                (h / 3, 5),
                (h / 2 + 2, 1),
                (h / 3, w - 2),
            ] {
                if y < h && c < w {
                    x[y * w + c] = 255.0;
                }
            }
            x[(h / 2) * w + w.min(12) - 1] = 1.0;
            let g = Geom { h, w, ho: h, wo: w };
            let (mut d1, mut d2) = (vec![0.0; h * w * 8], vec![0.0; h * w * 8]);
            conv_forward_image(isa, &s1, g, &x, &k1, &b1, &mut d1, false);
            conv_forward_image(isa, &s2, g, &d1, &k2, &b2, &mut d2, false);
            let (mut o1, mut o2) = (vec![f32::NAN; h * w * 8], vec![f32::NAN; h * w * 8]);
            let mut sc = SparseScratch::default();
            for par in [false, true] {
                let ran = sparse_first_layers(
                    isa,
                    [&s1, &s2],
                    h,
                    w,
                    &x,
                    [(&k1, &b1), (&k2, &b2)],
                    [&mut o1, &mut o2],
                    &mut sc,
                    par,
                );
                assert!(ran, "{h}x{w}");
                assert!(same_bits(&o1, &d1) && same_bits(&o2, &d2), "{h}x{w} par {par}");
            }
        }
    }

    #[test]
    fn dilation_sets_neighbours_and_the_border_ring() {
        let (h, w) = (6, 70);
        let mut src = vec![0u64; h * words(w)];
        // Pixel (2, 63): its neighbours straddle the word boundary.
        src[2 * 2] |= 1 << 63;
        for ring_cols in [true, false] {
            let (mut tmp, mut dst) = (Vec::new(), Vec::new());
            dilate_with_border(&src, h, w, ring_cols, &mut tmp, &mut dst);
            let bit = |y: usize, x: usize| dst[y * 2 + x / 64] >> (x % 64) & 1 == 1;
            for y in 0..h {
                for x in 0..w {
                    let near = y.abs_diff(2) <= 1 && x.abs_diff(63) <= 1;
                    let ring = y == 0 || y == h - 1 || (ring_cols && (x == 0 || x == w - 1));
                    assert_eq!(bit(y, x), near || ring, "({y}, {x}) ring_cols {ring_cols}");
                }
            }
            // No bits beyond the row's width.
            assert!(dst.chunks(2).all(|r| r[1] >> (w - 64) == 0));
        }
    }
}
