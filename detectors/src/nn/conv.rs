//! Dense 2-D convolution (Keras cross-correlation, kernels `[kh, kw, in, out]`, stride 1,
//! `same` or `valid` padding) with bias and optional ReLU fused, and its backward pass.
//!
//! The per-image functions (`*_image`) work on raw channels-last slices and never allocate;
//! [`conv2d`] and [`conv2d_backward`] are batch conveniences over [`Nhwc`].

use rayon::prelude::*;

use super::error::{NnError, Result};
use super::microkernel::{RowOut, Tap, WgradRow, conv_row, wgrad_row};
use super::planar;
use super::simd::dispatch;

/// Whether `s` on `g` is a fully connected layer: one output pixel whose window is the whole
/// input.
fn is_dense(s: &Conv2dSpec, g: Geom) -> bool {
    g.ho == 1 && g.wo == 1 && s.kh == g.h && s.kw == g.w
}

/// Images per parallel chunk of a batched dense layer.
fn dense_chunk(n: usize) -> usize {
    n.div_ceil(rayon::current_num_threads().max(1)).max(1)
}

/// Weight bytes of one pass of a batched dense layer over its taps: a quarter of a core's L2
/// cache (1 MiB on the Zen 5 here), so every block of images finds the pass's weights there
/// instead of streaming them from L3 or memory again. The Table 5.3 head's 9 MB of weights
/// then take 36 passes; interleaved in one process, 56 images took 2.7-3.0 ms instead of
/// 3.4-4.2 ms (medians of 6 rounds; bits identical, asserted), and pass sizes from 32 KiB to
/// 512 KiB were within noise of each other.
const DENSE_PASS_BYTES: usize = 256 * 1024;

/// A fully connected layer over a batch as one output row whose slots are the images: each
/// weight block is then loaded once per register block of images instead of once per image
/// (the Table 5.3 head streams 9 MB of weights an image). Slot `q` of tap `t` reads pixel `t` of
/// image `q`, taps in the per-image order, so every output has the bits of
/// [`conv_forward_image`]'s. The taps run in passes of [`DENSE_PASS_BYTES`] of weights, each
/// resuming the sums of the one before ([`RowOut::resume`]), which leaves the bits unchanged.
#[allow(clippy::too_many_arguments)]
fn dense_forward_batch(
    isa: Isa,
    s: &Conv2dSpec,
    g: Geom,
    input: &[f32],
    kernel: &[f32],
    bias: &[f32],
    out: &mut [f32],
    n: usize,
) {
    let px = g.h * g.w;
    let (ilen, kmat) = (px * s.cin, s.cin * s.cout);
    let chunk = dense_chunk(n);
    input.par_chunks(chunk * ilen).zip(out.par_chunks_mut(chunk * s.cout)).for_each(|(x, y)| {
        let m = y.len() / s.cout;
        let taps: Vec<Tap> = (0..px)
            .map(|t| Tap {
                row: x,
                w_in: m * px,
                cj: s.cin,
                stride: px,
                off: t as isize,
                w: &kernel[t * kmat..][..kmat],
            })
            .collect();
        // Passes over consecutive taps, each resuming the sums of the one before; the bias and
        // ReLU come with the last.
        let per_pass = (DENSE_PASS_BYTES / (kmat * size_of::<f32>())).max(1);
        let passes = taps.len().div_ceil(per_pass);
        for (k, pass) in taps.chunks(per_pass).enumerate() {
            let last = k + 1 == passes;
            let o = RowOut {
                cout: s.cout,
                nq: m,
                ostride: 1,
                ophase: 0,
                bias: last.then_some(bias),
                relu: s.relu && last,
                accumulate: false,
                resume: k > 0,
            };
            conv_row(isa, pass, &o, y);
        }
    });
}

/// The input gradient of a fully connected layer over a batch, images as slots (see
/// [`dense_forward_batch`]): pixel `t` of every image from the one tap that reaches it, as in
/// [`conv_input_grad_image`].
fn dense_input_grad_batch(
    isa: Isa,
    s: &Conv2dSpec,
    g: Geom,
    grad_out: &[f32],
    kt: &[f32],
    grad_in: &mut [f32],
    n: usize,
) {
    let px = g.h * g.w;
    let (ilen, kmat) = (px * s.cin, s.cin * s.cout);
    let chunk = dense_chunk(n);
    grad_out.par_chunks(chunk * s.cout).zip(grad_in.par_chunks_mut(chunk * ilen)).for_each(
        |(gr, gi)| {
            let m = gr.len() / s.cout;
            for t in 0..px {
                let tap = Tap {
                    row: gr,
                    w_in: m,
                    cj: s.cout,
                    stride: 1,
                    off: 0,
                    w: &kt[t * kmat..][..kmat],
                };
                let o = RowOut {
                    cout: s.cin,
                    nq: m,
                    ostride: px,
                    ophase: t,
                    bias: None,
                    relu: false,
                    accumulate: false,
                    resume: false,
                };
                conv_row(isa, &[tap], &o, gi);
            }
        },
    );
}

use super::simd::Isa;
use super::tensor::Nhwc;

/// Zero padding of a convolution.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Padding {
    /// Output as large as the input; Keras/TensorFlow `same` (for even kernels the extra row
    /// and column of padding go at the bottom and right).
    Same,
    /// No padding: output `h - kh + 1` by `w - kw + 1`.
    Valid,
}

/// Shape and activation of a dense convolution.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Conv2dSpec {
    /// Kernel rows.
    pub kh: usize,
    /// Kernel columns.
    pub kw: usize,
    /// Input channels.
    pub cin: usize,
    /// Output channels.
    pub cout: usize,
    /// Padding.
    pub padding: Padding,
    /// ReLU fused after the bias.
    pub relu: bool,
}

impl Conv2dSpec {
    /// A 3×3 `same` convolution, as every U-Net layer but the head.
    pub fn same3x3(cin: usize, cout: usize, relu: bool) -> Self {
        Self { kh: 3, kw: 3, cin, cout, padding: Padding::Same, relu }
    }
    /// Number of kernel values, `kh * kw * cin * cout`.
    pub fn kernel_len(&self) -> usize {
        self.kh * self.kw * self.cin * self.cout
    }
    /// Output size for an `h × w` input, or `None` if the kernel does not fit (`valid`).
    pub fn out_size(&self, h: usize, w: usize) -> Option<(usize, usize)> {
        match self.padding {
            Padding::Same => Some((h, w)),
            Padding::Valid if h >= self.kh && w >= self.kw => {
                Some((h - self.kh + 1, w - self.kw + 1))
            }
            Padding::Valid => None,
        }
    }
    /// Top and left padding.
    pub(crate) fn pads(&self) -> (usize, usize) {
        match self.padding {
            Padding::Same => ((self.kh - 1) / 2, (self.kw - 1) / 2),
            Padding::Valid => (0, 0),
        }
    }
}

/// Geometry of one image for the per-image kernels.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Geom {
    pub h: usize,
    pub w: usize,
    pub ho: usize,
    pub wo: usize,
}

/// Runs `f(row_index, row)` over the rows of `out` (each `row_len` long), in parallel when
/// `par`, with a reusable tap list per worker.
pub(crate) fn for_rows<'a, F>(out: &mut [f32], row_len: usize, par: bool, f: F)
where
    F: Fn(usize, &mut [f32], &mut Vec<Tap<'a>>) + Sync + Send,
{
    if row_len == 0 {
        return;
    }
    if par {
        out.par_chunks_mut(row_len)
            .enumerate()
            .for_each_init(|| Vec::with_capacity(32), |taps, (y, row)| f(y, row, taps));
    } else {
        let mut taps = Vec::with_capacity(32);
        for (y, row) in out.chunks_mut(row_len).enumerate() {
            f(y, row, &mut taps);
        }
    }
}

/// Forward pass of one image: `out = act(bias + input ⋆ kernel)`, `out` is `ho * wo * cout`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn conv_forward_image(
    isa: Isa,
    s: &Conv2dSpec,
    g: Geom,
    input: &[f32],
    kernel: &[f32],
    bias: &[f32],
    out: &mut [f32],
    par: bool,
) {
    if s.kh == 1 && s.kw == 1 && s.cout == 1 && s.cin > 0 && g.ho == g.h && g.wo == g.w {
        let row_in = g.w * s.cin;
        for_rows(out, g.wo, par, |yo, orow, _| {
            let x = &input[yo * row_in..][..row_in];
            pointwise_to_one(isa, s.cin, x, kernel, bias[0], s.relu, orow);
        });
        return;
    }
    if planar::applies(isa, s, g) {
        for_bands(out, g.wo * s.cout, par, |y0, band| {
            planar::conv3x3_c8_rows(s, g, input, kernel, Some(bias), false, false, y0, band);
        });
        return;
    }
    for_rows(out, g.wo * s.cout, par, |yo, orow, taps| {
        conv_forward_span(isa, s, g, input, kernel, bias, yo, 0, orow, taps);
    });
}

/// Runs `f(first row, rows)` over bands of [`planar::ROWS_PER_BAND`] rows (in parallel when
/// `par`, else one band of every row in order).
pub(crate) fn for_bands<F>(out: &mut [f32], row_len: usize, par: bool, f: F)
where
    F: Fn(usize, &mut [f32]) + Sync + Send,
{
    if row_len == 0 {
        return;
    }
    if par {
        let band = planar::ROWS_PER_BAND;
        out.par_chunks_mut(band * row_len).enumerate().for_each(|(b, rows)| f(b * band, rows));
    } else {
        f(0, out);
    }
}

dispatch! {
    /// A 1×1 convolution to one output channel over a run of pixels: `out[p] = act(b + sum_j
    /// x[p][j] w[j])`. The sum runs over `j` in order from `+0`, fused as [`conv_row`]'s
    /// one-channel block is, so the bits are those of the general path; written per pixel so
    /// the compiler vectorises across pixels (the general path's one-lane block cannot).
    fn pointwise_to_one(
        cin: usize,
        input: &[f32],
        w: &[f32],
        b: f32,
        relu: bool,
        out: &mut [f32],
    ) => pointwise_to_one_generic
}

#[inline(always)]
fn pointwise_to_one_generic<const FMA: bool, const WIDE: bool>(
    cin: usize,
    input: &[f32],
    w: &[f32],
    b: f32,
    relu: bool,
    out: &mut [f32],
) {
    match cin {
        8 => pointwise_c::<FMA, 8>(cin, input, w, b, relu, out),
        16 => pointwise_c::<FMA, 16>(cin, input, w, b, relu, out),
        _ => pointwise_c::<FMA, 0>(cin, input, w, b, relu, out),
    }
}

#[inline(always)]
fn pointwise_c<const FMA: bool, const C: usize>(
    cin: usize,
    input: &[f32],
    w: &[f32],
    b: f32,
    relu: bool,
    out: &mut [f32],
) {
    let c = if C > 0 { C } else { cin };
    let w = &w[..c];
    for (px, o) in input.chunks_exact(c).zip(out.iter_mut()) {
        let mut acc = 0.0f32;
        for (&x, &wj) in px.iter().zip(w) {
            acc = if FMA { x.mul_add(wj, acc) } else { x * wj + acc };
        }
        let v = acc + b;
        *o = if relu { v.max(0.0) } else { v };
    }
}

/// Output pixels `xa .. xa + out.len() / cout` of output row `yo` of one image.
#[allow(clippy::too_many_arguments)]
pub(crate) fn conv_forward_span<'a>(
    isa: Isa,
    s: &Conv2dSpec,
    g: Geom,
    input: &'a [f32],
    kernel: &'a [f32],
    bias: &[f32],
    yo: usize,
    xa: usize,
    out: &mut [f32],
    taps: &mut Vec<Tap<'a>>,
) {
    if planar::applies(isa, s, g) {
        planar::conv3x3_c8_span(s, g, input, kernel, bias, yo, xa, out);
        return;
    }
    let (pt, pl) = s.pads();
    let o = RowOut {
        cout: s.cout,
        nq: out.len() / s.cout,
        ostride: 1,
        ophase: 0,
        bias: Some(bias),
        relu: s.relu,
        accumulate: false,
        resume: false,
    };
    let row_len_in = g.w * s.cin;
    let kmat = s.cin * s.cout;
    taps.clear();
    for dy in 0..s.kh {
        let Some(yi) = (yo + dy).checked_sub(pt).filter(|&y| y < g.h) else { continue };
        let row = &input[yi * row_len_in..][..row_len_in];
        for dx in 0..s.kw {
            let t = dy * s.kw + dx;
            taps.push(Tap {
                row,
                w_in: g.w,
                cj: s.cin,
                stride: 1,
                off: (xa + dx) as isize - pl as isize,
                w: &kernel[t * kmat..][..kmat],
            });
        }
    }
    conv_row(isa, taps, &o, out);
}

/// `kt[tap][o][i] = k[tap][i][o]`: the kernel laid out for the input-gradient pass.
pub(crate) fn transpose_kernel(
    kh: usize,
    kw: usize,
    cin: usize,
    cout: usize,
    k: &[f32],
    kt: &mut Vec<f32>,
) {
    kt.resize(k.len(), 0.0);
    for t in 0..kh * kw {
        for i in 0..cin {
            for o in 0..cout {
                kt[(t * cout + o) * cin + i] = k[(t * cin + i) * cout + o];
            }
        }
    }
}

/// Input gradient of one image from the (already ReLU-masked) output gradient `g` and the
/// transposed kernel `kt`; writes (or adds into) `grad_in`, `h * w * cin`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn conv_input_grad_image(
    isa: Isa,
    s: &Conv2dSpec,
    g: Geom,
    grad_out: &[f32],
    kt: &[f32],
    grad_in: &mut [f32],
    accumulate: bool,
    par: bool,
) {
    if planar::grad_applies(isa, s, g) {
        for_bands(grad_in, g.w * s.cin, par, |y0, band| {
            planar::conv3x3_c8_rows(s, g, grad_out, kt, None, true, accumulate, y0, band);
        });
        return;
    }
    if pointwise_one_applies(s, g) {
        for_rows(grad_in, g.w * s.cin, par, |y, row, _| {
            let gr = &grad_out[y * g.w..][..g.w];
            pointwise_from_one(isa, s.cin, gr, &kt[..s.cin], accumulate, row);
        });
        return;
    }
    conv_input_grad_general(isa, s, g, grad_out, kt, grad_in, accumulate, par);
}

/// [`conv_input_grad_image`] written (not accumulated) and passed back through the ReLU that
/// produced the layer's input: `grad_in = (input gradient) ⊙ [act > 0]`, the bits
/// [`relu_mask`] would give, masked band by band while the rows are in cache (the separate
/// masking pass would read both tensors again).
#[allow(clippy::too_many_arguments)]
pub(crate) fn conv_input_grad_masked(
    isa: Isa,
    s: &Conv2dSpec,
    g: Geom,
    grad_out: &[f32],
    kt: &[f32],
    grad_in: &mut [f32],
    act: &[f32],
    par: bool,
) {
    let row = g.w * s.cin;
    assert!(act.len() >= g.h * row && grad_in.len() >= g.h * row);
    let mask_rows = |y0: usize, rows: &mut [f32]| relu_mask_in_place(&act[y0 * row..], rows);
    if planar::grad_applies(isa, s, g) {
        for_bands(grad_in, row, par, |y0, band| {
            planar::conv3x3_c8_rows(s, g, grad_out, kt, None, true, false, y0, band);
            mask_rows(y0, band);
        });
        return;
    }
    if pointwise_one_applies(s, g) {
        for_rows(grad_in, row, par, |y, r, _| {
            pointwise_from_one(isa, s.cin, &grad_out[y * g.w..][..g.w], &kt[..s.cin], false, r);
            mask_rows(y, r);
        });
        return;
    }
    conv_input_grad_general(isa, s, g, grad_out, kt, grad_in, false, par);
    mask_rows(0, grad_in);
}

/// [`conv_input_grad_image`] by the general row kernel, for any layer.
#[allow(clippy::too_many_arguments)]
pub(crate) fn conv_input_grad_general(
    isa: Isa,
    s: &Conv2dSpec,
    g: Geom,
    grad_out: &[f32],
    kt: &[f32],
    grad_in: &mut [f32],
    accumulate: bool,
    par: bool,
) {
    let (pt, pl) = s.pads();
    let o = RowOut {
        cout: s.cin,
        nq: g.w,
        ostride: 1,
        ophase: 0,
        bias: None,
        relu: false,
        accumulate,
        resume: false,
    };
    let row_len_g = g.wo * s.cout;
    let kmat = s.cin * s.cout;
    for_rows(grad_in, g.w * s.cin, par, |yi, irow, taps| {
        taps.clear();
        for dy in 0..s.kh {
            let Some(yo) = (yi + pt).checked_sub(dy).filter(|&y| y < g.ho) else { continue };
            let row = &grad_out[yo * row_len_g..][..row_len_g];
            for dx in 0..s.kw {
                let t = dy * s.kw + dx;
                taps.push(Tap {
                    row,
                    w_in: g.wo,
                    cj: s.cout,
                    stride: 1,
                    off: pl as isize - dx as isize,
                    w: &kt[t * kmat..][..kmat],
                });
            }
        }
        if taps.is_empty() && !accumulate {
            irow.iter_mut().for_each(|v| *v = 0.0);
        } else {
            conv_row(isa, taps, &o, irow);
        }
    });
}

/// Adds one image's kernel and bias gradients from the ReLU-masked output gradient `g`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn conv_weight_grad_image(
    isa: Isa,
    s: &Conv2dSpec,
    g: Geom,
    input: &[f32],
    grad_out: &[f32],
    dk: &mut [f32],
    db: &mut [f32],
) {
    let row_len_g = g.wo * s.cout;
    for grow in grad_out.chunks_exact(row_len_g).take(g.ho) {
        bias_grad_row(grow, s.cout, db);
    }
    if planar::wgrad_applies(isa, s, g) {
        planar::conv3x3_c8_wgrad(s, g, input, grad_out, dk);
    } else if pointwise_one_applies(s, g) {
        for (x, gr) in input.chunks_exact(g.w * s.cin).zip(grad_out.chunks_exact(g.w)) {
            pointwise_wgrad_to_one(isa, s.cin, x, gr, &mut dk[..s.cin]);
        }
    } else {
        // A zero input times an infinite or NaN gradient is NaN, not 0, so zero inputs may
        // be skipped only when every gradient is finite. An infinite or NaN gradient would
        // have made its channel's bias gradient (a sum over every pixel) infinite or NaN, so
        // finite bias gradients prove it (and merely overflowing ones keep the dense path).
        let finite = db.iter().all(|v| v.is_finite());
        conv_weight_grad_general(isa, s, g, input, grad_out, dk, finite);
    }
}

/// Whether a layer is a 1×1 convolution to one channel (the U-Net head), whose forward and
/// backward run the per-pixel kernels below.
fn pointwise_one_applies(s: &Conv2dSpec, g: Geom) -> bool {
    s.kh == 1 && s.kw == 1 && s.cout == 1 && s.cin > 0 && g.ho == g.h && g.wo == g.w
}

/// Output channels of [`SPARSE_CO`]-channel sparse kernel-gradient rows.
const SPARSE_CO: usize = 8;

/// The kernel gradient (not the bias's) by the general row kernel. With `sparse`, which the
/// caller may pass only when every value of `grad_out` is finite, layers with one input
/// channel and [`SPARSE_CO`] output channels skip the input's zero pixels in rows where that
/// pays (see [`sparse_wgrad_row`]); the bits are the same either way.
pub(crate) fn conv_weight_grad_general(
    isa: Isa,
    s: &Conv2dSpec,
    g: Geom,
    input: &[f32],
    grad_out: &[f32],
    dk: &mut [f32],
    sparse: bool,
) {
    let (pt, pl) = s.pads();
    let row_len_in = g.w * s.cin;
    let row_len_g = g.wo * s.cout;
    let kmat = s.cin * s.cout;
    let sparse = sparse && s.cin == 1 && s.cout == SPARSE_CO;
    // Non-zero pixels of every input row (row `y`: `nz[starts[y]..starts[y + 1]]`).
    let (mut nz, mut starts) = (Vec::new(), vec![0]);
    if sparse {
        for row in input.chunks_exact(row_len_in).take(g.h) {
            nz.extend((0..row.len()).filter(|&x| row[x] != 0.0).map(|x| x as u32));
            starts.push(nz.len());
        }
    }
    for yo in 0..g.ho {
        let grow = &grad_out[yo * row_len_g..][..row_len_g];
        for dy in 0..s.kh {
            let Some(yi) = (yo + dy).checked_sub(pt).filter(|&y| y < g.h) else { continue };
            let irow = &input[yi * row_len_in..][..row_len_in];
            let row_nz = if sparse { &nz[starts[yi]..starts[yi + 1]] } else { &[] };
            if sparse && row_nz.len() * 4 <= irow.len() {
                let dkr = &mut dk[dy * s.kw * kmat..][..s.kw * kmat];
                sparse_wgrad_row(isa, s.kw, pl, g.wo, irow, row_nz, grow, dkr);
                continue;
            }
            for dx in 0..s.kw {
                let t = dy * s.kw + dx;
                let r = WgradRow::stride_one(
                    irow,
                    g.w,
                    s.cin,
                    dx as isize - pl as isize,
                    grow,
                    s.cout,
                    g.wo,
                );
                wgrad_row(isa, &r, &mut dk[t * kmat..][..kmat]);
            }
        }
    }
}

dispatch! {
    /// One input row's contribution to the kernel rows `dk[dx][o]` (`kw × 8`) of a layer with
    /// one input channel, visiting only the row's non-zero pixels `nz` (in order). The general
    /// kernel sums `x[q + dx - pl] g[q][o]` over every slot `q` in order from `+0`, fused where
    /// the ISA is; a zero input adds `±0` to a sum that is never `-0` (so nothing, for finite
    /// gradients), so skipping it keeps every bit.
    #[allow(clippy::too_many_arguments)]
    fn sparse_wgrad_row(
        kw: usize,
        pl: usize,
        wo: usize,
        irow: &[f32],
        nz: &[u32],
        grow: &[f32],
        dk: &mut [f32],
    ) => sparse_wgrad_row_generic
}

#[inline(always)]
fn sparse_wgrad_row_generic<const FMA: bool, const WIDE: bool>(
    kw: usize,
    pl: usize,
    wo: usize,
    irow: &[f32],
    nz: &[u32],
    grow: &[f32],
    dk: &mut [f32],
) {
    const C: usize = SPARSE_CO;
    for (dx, d) in dk.chunks_exact_mut(C).take(kw).enumerate() {
        let mut acc = [0.0f32; C];
        for &xi in nz {
            let Some(q) = (xi as usize + pl).checked_sub(dx).filter(|&q| q < wo) else {
                continue;
            };
            let a = irow[xi as usize];
            let gq: &[f32; C] = grow[q * C..][..C].try_into().expect("8 channels");
            for (s, &gv) in acc.iter_mut().zip(gq) {
                *s = if FMA { a.mul_add(gv, *s) } else { a * gv + *s };
            }
        }
        d.iter_mut().zip(&acc).for_each(|(d, &a)| *d += a);
    }
}

dispatch! {
    /// The input gradient of a 1×1 convolution from one output channel over a run of pixels:
    /// `gin[p][j] = g[p] w[j]`, plus the old value when accumulating. The product is added to
    /// `+0` (fused where the ISA is) as the general row kernel does, so the bits are the same;
    /// written per pixel so it vectorises across the channels.
    fn pointwise_from_one(
        cin: usize,
        g: &[f32],
        w: &[f32],
        accumulate: bool,
        out: &mut [f32],
    ) => pointwise_from_one_generic
}

#[inline(always)]
fn pointwise_from_one_generic<const FMA: bool, const WIDE: bool>(
    cin: usize,
    g: &[f32],
    w: &[f32],
    accumulate: bool,
    out: &mut [f32],
) {
    match (cin, accumulate) {
        (8, false) => from_one_c::<FMA, 8, false>(cin, g, w, out),
        (8, true) => from_one_c::<FMA, 8, true>(cin, g, w, out),
        (16, false) => from_one_c::<FMA, 16, false>(cin, g, w, out),
        (16, true) => from_one_c::<FMA, 16, true>(cin, g, w, out),
        (_, false) => from_one_c::<FMA, 0, false>(cin, g, w, out),
        (_, true) => from_one_c::<FMA, 0, true>(cin, g, w, out),
    }
}

#[inline(always)]
fn from_one_c<const FMA: bool, const C: usize, const ACC: bool>(
    cin: usize,
    g: &[f32],
    w: &[f32],
    out: &mut [f32],
) {
    let c = if C > 0 { C } else { cin };
    let w = &w[..c];
    for (&gv, px) in g.iter().zip(out.chunks_exact_mut(c)) {
        for (o, &wj) in px.iter_mut().zip(w) {
            let p = if FMA { gv.mul_add(wj, 0.0) } else { gv * wj + 0.0 };
            *o = if ACC { p + *o } else { p };
        }
    }
}

dispatch! {
    /// One row's kernel gradient of a 1×1 convolution to one output channel: `dk[j] +=
    /// sum_p x[p][j] g[p]`, each sum over the pixels in order from `+0` (fused where the ISA
    /// is), as the general kernel-gradient row computes it; vectorised across the channels.
    fn pointwise_wgrad_to_one(cin: usize, x: &[f32], g: &[f32], dk: &mut [f32])
        => pointwise_wgrad_to_one_generic
}

#[inline(always)]
fn pointwise_wgrad_to_one_generic<const FMA: bool, const WIDE: bool>(
    cin: usize,
    x: &[f32],
    g: &[f32],
    dk: &mut [f32],
) {
    match cin {
        8 => wgrad_to_one_c::<FMA, 8>(cin, x, g, dk),
        16 => wgrad_to_one_c::<FMA, 16>(cin, x, g, dk),
        _ => wgrad_to_one_c::<FMA, 0>(cin, x, g, dk),
    }
}

#[inline(always)]
fn wgrad_to_one_c<const FMA: bool, const C: usize>(
    cin: usize,
    x: &[f32],
    g: &[f32],
    dk: &mut [f32],
) {
    if C > 0 {
        let mut acc = [0.0f32; C];
        for (px, &gv) in x.chunks_exact(C).zip(g) {
            for (s, &a) in acc.iter_mut().zip(px) {
                *s = if FMA { a.mul_add(gv, *s) } else { a * gv + *s };
            }
        }
        dk.iter_mut().zip(&acc).for_each(|(d, &a)| *d += a);
    } else {
        for (j, d) in dk.iter_mut().enumerate().take(cin) {
            let mut s = 0.0f32;
            for (px, &gv) in x.chunks_exact(cin).zip(g) {
                s = if FMA { px[j].mul_add(gv, s) } else { px[j] * gv + s };
            }
            *d += s;
        }
    }
}

/// `db[o] += sum over the pixels of `row` of `row[px][o]`, in pixel order.
pub(crate) fn bias_grad_row(row: &[f32], c: usize, db: &mut [f32]) {
    match c {
        8 => bias_grad_row_c::<8>(row, db),
        16 => bias_grad_row_c::<16>(row, db),
        _ => {
            for px in row.chunks_exact(c) {
                for (d, v) in db.iter_mut().zip(px) {
                    *d += v;
                }
            }
        }
    }
}

/// [`bias_grad_row`] for `C` channels, the sums in registers (kept in `db`, each pixel's
/// add would wait on the previous one's store).
fn bias_grad_row_c<const C: usize>(row: &[f32], db: &mut [f32]) {
    let db: &mut [f32; C] = (&mut db[..C]).try_into().expect("C channels");
    let mut acc = *db;
    for px in row.chunks_exact(C) {
        acc.iter_mut().zip(px).for_each(|(d, v)| *d += v);
    }
    *db = acc;
}

/// `dst = g ⊙ [out > 0]` (the ReLU backward, from the post-activation output).
pub(crate) fn relu_mask(out: &[f32], g: &[f32], dst: &mut [f32]) {
    for ((d, &gv), &ov) in dst.iter_mut().zip(g).zip(out) {
        *d = if ov > 0.0 { gv } else { 0.0 };
    }
}

/// [`relu_mask`] in place: `g = g ⊙ [out > 0]` over `g`'s length.
pub(crate) fn relu_mask_in_place(out: &[f32], g: &mut [f32]) {
    for (gv, &ov) in g.iter_mut().zip(out) {
        *gv = if ov > 0.0 { *gv } else { 0.0 };
    }
}

fn check_shape(what: &str, t: &Nhwc, expected: [usize; 4]) -> Result<()> {
    let got = [t.n, t.h, t.w, t.c];
    if got != expected || t.data.len() != expected.iter().product::<usize>() {
        return Err(NnError::Shape {
            what: what.into(),
            expected: expected.into(),
            got: got.into(),
        });
    }
    Ok(())
}

fn check_params(s: &Conv2dSpec, kernel: &[f32], bias: &[f32]) -> Result<()> {
    if kernel.len() != s.kernel_len() {
        return Err(NnError::Shape {
            what: "conv2d kernel".into(),
            expected: vec![s.kh, s.kw, s.cin, s.cout],
            got: vec![kernel.len()],
        });
    }
    if bias.len() != s.cout {
        return Err(NnError::Shape {
            what: "conv2d bias".into(),
            expected: vec![s.cout],
            got: vec![bias.len()],
        });
    }
    Ok(())
}

fn geom(s: &Conv2dSpec, input: &Nhwc) -> Result<Geom> {
    let (ho, wo) = s.out_size(input.h, input.w).ok_or_else(|| {
        NnError::InvalidConfig(format!(
            "{}x{} kernel larger than {}x{} input",
            s.kh, s.kw, input.h, input.w
        ))
    })?;
    check_shape("conv2d input", input, [input.n, input.h, input.w, s.cin])?;
    Ok(Geom { h: input.h, w: input.w, ho, wo })
}

/// Bounding span `xa..xb` of each output row's pixels whose receptive field holds a non-zero
/// input value. Outside it the input window is all zeros, so the dense kernels compute there
/// exactly the response to an all-zero input (the accumulators stay `+0`, and a zero product
/// adds nothing, whatever the order): skipping those pixels changes no bit. This is what makes
/// the pallet classifier cheap, whose canvas is zero outside one detected box.
pub(crate) fn output_spans(
    s: &Conv2dSpec,
    g: Geom,
    input: &[f32],
    spans: &mut Vec<(usize, usize)>,
) {
    let (pt, pl) = s.pads();
    let row_len = g.w * s.cin;
    spans.clear();
    if row_len == 0 {
        spans.resize(g.ho, (0, 0));
        return;
    }
    // Bounding span of the non-zero pixels of each input row (`-0.0` counts as zero).
    let rows: Vec<Option<(usize, usize)>> = input
        .chunks_exact(row_len)
        .map(|row| {
            let nz = |px: &[f32]| px.iter().any(|&v| v != 0.0);
            let first = row.chunks_exact(s.cin).position(nz)?;
            let last = row.chunks_exact(s.cin).rposition(nz)?;
            Some((first, last))
        })
        .collect();
    for yo in 0..g.ho {
        let (mut lo, mut hi) = (isize::MAX, isize::MIN);
        for dy in 0..s.kh {
            let Some(yi) = (yo + dy).checked_sub(pt).filter(|&y| y < g.h) else { continue };
            if let Some((first, last)) = rows[yi] {
                // Output q reads input q + dx - pl for dx in 0..kw.
                lo = lo.min(first as isize + pl as isize - (s.kw as isize - 1));
                hi = hi.max(last as isize + pl as isize + 1);
            }
        }
        let xa = lo.clamp(0, g.wo as isize) as usize;
        let xb = hi.clamp(0, g.wo as isize) as usize;
        spans.push(if xa < xb { (xa, xb) } else { (0, 0) });
    }
}

/// What the kernel computes at the output pixels whose window holds only the background `bg`
/// (one value per input channel), by where the window meets the zero padding: the kernel's own
/// output on a `kh × kw` image of `bg` (on one `kh × kw` window for a `valid` convolution), so
/// bit-identical to what it computes there in any image. Each of its rows is spread to a
/// template output row: pixel `q` of an output row takes the column of the small output that
/// meets the padding as `q` does.
#[derive(Debug)]
struct Fill {
    /// `rows × wo × cout`: template output row `r`.
    rows: Vec<f32>,
    /// Template rows: `kh` for a `same` convolution, else 1.
    n_rows: usize,
    /// The response to a window of background away from the padding.
    interior: Vec<f32>,
}

impl Fill {
    /// `None` when the image is smaller than the kernel (a window may then meet the padding on
    /// both sides) and `bg` is not zero: every pixel is then computed.
    fn new(
        isa: Isa,
        s: &Conv2dSpec,
        g: Geom,
        kernel: &[f32],
        bias: &[f32],
        bg: &[f32],
    ) -> Option<Self> {
        let c = s.cout;
        let zero_bg = bg.iter().all(|&b| b == 0.0);
        let same = s.padding == Padding::Same && (g.h >= s.kh && g.w >= s.kw);
        if s.padding == Padding::Same && !same && !zero_bg {
            return None;
        }
        // With a zero background the padding is background too, and every window the same.
        let (mh, mw) = if same && !zero_bg { (s.kh, s.kw) } else { (1, 1) };
        let small = Geom { h: s.kh, w: s.kw, ho: mh, wo: mw };
        let patch: Vec<f32> = bg.iter().copied().cycle().take(s.kh * s.kw * s.cin).collect();
        let mut m = vec![0.0f32; mh * mw * c];
        let spec = if mh > 1 { *s } else { Conv2dSpec { padding: Padding::Valid, ..*s } };
        conv_forward_image(isa, &spec, small, &patch, kernel, bias, &mut m, false);
        let (pt, pl) = if mh > 1 { s.pads() } else { (0, 0) };
        let col = |q: usize| {
            if mw == 1 || q < pl {
                q.min(mw - 1)
            } else if q + (mw - pl) > g.wo {
                mw - (g.wo - q)
            } else {
                pl
            }
        };
        let mut rows = Vec::with_capacity(mh * g.wo * c);
        for r in 0..mh {
            for q in 0..g.wo {
                rows.extend_from_slice(&m[(r * mw + col(q)) * c..][..c]);
            }
        }
        let interior = m[(pt * mw + pl) * c..][..c].to_vec();
        Some(Self { rows, n_rows: mh, interior })
    }

    /// The template of output row `yo` of `ho`.
    fn row(&self, yo: usize, ho: usize, pt: usize, row_len: usize) -> &[f32] {
        let r = if self.n_rows == 1 || yo < pt {
            yo.min(self.n_rows - 1)
        } else if yo + (self.n_rows - pt) > ho {
            self.n_rows - (ho - yo)
        } else {
            pt
        };
        &self.rows[r * row_len..][..row_len]
    }
}

/// Gaps of at most this many background pixels between two runs are computed rather than
/// filled: a run costs a few taps to set up and its blocks are narrower.
const RUN_GAP: usize = 2;

/// Each output row's runs of pixels the kernel must compute, and the scratch to find them.
#[derive(Debug, Default)]
pub(crate) struct Runs {
    /// Runs `xa..xb` of every row in order; row `yo`'s are `runs[starts[yo]..starts[yo + 1]]`.
    runs: Vec<(usize, usize)>,
    starts: Vec<usize>,
    /// Whether each input pixel differs from the background.
    differs: Vec<bool>,
    /// Per input column: how many columns before it differ in a row of the current window.
    column: Vec<u32>,
}

impl Runs {
    /// The runs of output row `yo`.
    fn row(&self, yo: usize) -> &[(usize, usize)] {
        &self.runs[self.starts[yo]..self.starts[yo + 1]]
    }

    /// Finds the output pixels of one image whose window holds an input pixel that differs
    /// from the background `bg`. Elsewhere the window is `bg` in every tap inside the image,
    /// so the kernel computes there exactly the [`Fill`] for where it meets the padding:
    /// skipping those pixels changes no bit. A pixel differs when any channel's bits differ
    /// from `bg`'s, except that with an all-zero `bg` every zero (`-0.0` too) is background: a
    /// zero product then adds nothing to an accumulator that starts at `+0`, whatever the
    /// order.
    pub(crate) fn find(&mut self, s: &Conv2dSpec, g: Geom, input: &[f32], bg: &[f32]) {
        let (pt, pl) = s.pads();
        self.runs.clear();
        self.starts.clear();
        let zero_bg = bg.iter().all(|&b| b == 0.0);
        if s.cin == 0 || g.w == 0 {
            for _ in 0..g.ho {
                self.starts.push(self.runs.len());
                if g.wo > 0 {
                    self.runs.push((0, g.wo));
                }
            }
            self.starts.push(self.runs.len());
            return;
        }
        self.differs.clear();
        // Folds, not `any`: background pixels are read whole anyway, and a fold vectorises.
        self.differs.extend(input.chunks_exact(s.cin).map(|px| {
            if zero_bg {
                px.iter().fold(false, |d, &v| d | (v != 0.0))
            } else {
                px.iter().zip(bg).fold(false, |d, (v, b)| d | (v.to_bits() != b.to_bits()))
            }
        }));
        let row_differs: Vec<bool> =
            self.differs.chunks_exact(g.w).map(|r| r.iter().any(|&d| d)).collect();
        for yo in 0..g.ho {
            self.starts.push(self.runs.len());
            // Prefix counts of the columns where a row of the window differs.
            self.column.clear();
            self.column.resize(g.w + 1, 0);
            let mut rows = 0;
            for dy in 0..s.kh {
                let Some(yi) = (yo + dy).checked_sub(pt).filter(|&y| y < g.h) else { continue };
                if row_differs[yi] {
                    rows += 1;
                    let d = &self.differs[yi * g.w..][..g.w];
                    for (c, &v) in self.column[1..].iter_mut().zip(d) {
                        *c |= u32::from(v);
                    }
                }
            }
            if rows == 0 {
                continue;
            }
            for x in 1..=g.w {
                self.column[x] += self.column[x - 1];
            }
            // Output q reads input columns q - pl ..= q + kw - 1 - pl.
            let column = &self.column;
            let hit = |q: usize| {
                let lo = (q as isize - pl as isize).max(0) as usize;
                let hi = (q + s.kw).saturating_sub(pl).min(g.w);
                lo < hi && column[hi] > column[lo]
            };
            let first = self.runs.len();
            let mut q = 0;
            while q < g.wo {
                if !hit(q) {
                    q += 1;
                    continue;
                }
                let xa = q;
                while q < g.wo && hit(q) {
                    q += 1;
                }
                match self.runs[first..].last_mut() {
                    Some(last) if xa - last.1 <= RUN_GAP => last.1 = q,
                    _ => self.runs.push((xa, q)),
                }
            }
        }
        self.starts.push(self.runs.len());
    }
}

/// [`conv_forward_image`] computing only each row's [`Runs`] and taking the rest from the
/// [`Fill`]: the same bits, at the cost of the runs only.
#[allow(clippy::too_many_arguments)]
fn conv_forward_image_runs(
    isa: Isa,
    s: &Conv2dSpec,
    g: Geom,
    input: &[f32],
    kernel: &[f32],
    bias: &[f32],
    runs: &Runs,
    fill: &Fill,
    out: &mut [f32],
    par: bool,
) {
    let (c, row_len) = (s.cout, g.wo * s.cout);
    let pt = s.pads().0;
    for_rows(out, row_len, par, |yo, orow, taps| {
        let template = fill.row(yo, g.ho, pt, row_len);
        let mut x = 0;
        for &(xa, xb) in runs.row(yo) {
            orow[x * c..xa * c].copy_from_slice(&template[x * c..xa * c]);
            let span = &mut orow[xa * c..xb * c];
            conv_forward_span(isa, s, g, input, kernel, bias, yo, xa, span, taps);
            x = xb;
        }
        orow[x * c..].copy_from_slice(&template[x * c..]);
    });
}

/// Output rows below which images, not rows, run in parallel (a dense layer has one row).
const MIN_ROWS_PARALLEL: usize = 8;

/// Whether a batch layer runs its images in parallel (each image's rows on one thread) rather
/// than each image's rows in parallel, one image after the other: for images of few rows, and
/// for batches of at least two images a thread, where one parallel region a layer replaces one
/// an image (a 32² patch layer lasts a few µs, about what waking a worker costs). Both give
/// the same bits: rows are computed independently.
fn images_in_parallel(n: usize, rows: usize) -> bool {
    rows < MIN_ROWS_PARALLEL || n >= 2 * rayon::current_num_threads()
}

/// Forward pass over a batch: `act(bias + input ⋆ kernel)`, each image's rows in parallel, or
/// the images in parallel (`images_in_parallel`: outputs of few rows, or batches of at least
/// two images a thread). Only the pixels whose input window holds a non-zero value are
/// computed (`Runs`); the result is bit-identical to the dense kernel's over the whole image.
pub fn conv2d(input: &Nhwc, kernel: &[f32], bias: &[f32], s: &Conv2dSpec) -> Result<Nhwc> {
    conv2d_on_background(input, &vec![0.0; s.cin], kernel, bias, s).map(|(y, _)| y)
}

/// [`conv2d`] told the input's likely background: one value per input channel that most
/// pixels hold (a network's input is mostly zero; after a convolution and ReLU, its response
/// to the background). Only the output pixels whose window holds another value are computed,
/// the others get the kernel's own response to the background (`Runs::find`), so the bits
/// are the dense kernel's whatever `background` is: it only decides what is skipped. Returns
/// the output and its background, the hint for the next layer. A non-zero background is not
/// used where the AVX-512 8-channel kernel (`planar`) runs, whose order of sums differs from
/// the one that computes the background response.
pub fn conv2d_on_background(
    input: &Nhwc,
    background: &[f32],
    kernel: &[f32],
    bias: &[f32],
    s: &Conv2dSpec,
) -> Result<(Nhwc, Vec<f32>)> {
    let mut out = Nhwc::default();
    let bg = conv2d_on_background_into(input, background, kernel, bias, s, &mut out)?;
    Ok((out, bg))
}

/// [`conv2d_on_background`] into `out`, whose buffer is reused (every value is overwritten).
pub(crate) fn conv2d_on_background_into(
    input: &Nhwc,
    background: &[f32],
    kernel: &[f32],
    bias: &[f32],
    s: &Conv2dSpec,
    out: &mut Nhwc,
) -> Result<Vec<f32>> {
    check_params(s, kernel, bias)?;
    if background.len() != s.cin {
        return Err(NnError::Shape {
            what: "conv2d background".into(),
            expected: vec![s.cin],
            got: vec![background.len()],
        });
    }
    let g = geom(s, input)?;
    let isa = Isa::detect();
    out.reshape_for_overwrite(input.n, g.ho, g.wo, s.cout);
    let (ilen, olen) = (g.h * g.w * s.cin, g.ho * g.wo * s.cout);
    if ilen == 0 || olen == 0 {
        out.data.fill(0.0);
        return Ok(vec![0.0; s.cout]);
    }
    if is_dense(s, g) {
        dense_forward_batch(isa, s, g, &input.data, kernel, bias, &mut out.data, input.n);
        return Ok(vec![0.0; s.cout]);
    }
    let zero_bg = background.iter().all(|&b| b == 0.0);
    let fill = Fill::new(isa, s, g, kernel, bias, background)
        .filter(|_| zero_bg || !planar::applies(isa, s, g));
    // Without a fill (a non-zero background the kernel cannot reproduce), every pixel.
    let one = |src: &[f32], dst: &mut [f32], runs: &mut Runs, par: bool| match &fill {
        Some(fill) => {
            runs.find(s, g, src, background);
            conv_forward_image_runs(isa, s, g, src, kernel, bias, runs, fill, dst, par);
        }
        None => conv_forward_image(isa, s, g, src, kernel, bias, dst, par),
    };
    if !images_in_parallel(input.n, g.ho) {
        let mut runs = Runs::default();
        for (src, dst) in input.data.chunks_exact(ilen).zip(out.data.chunks_exact_mut(olen)) {
            one(src, dst, &mut runs, true);
        }
    } else {
        input
            .data
            .par_chunks_exact(ilen)
            .zip(out.data.par_chunks_exact_mut(olen))
            .for_each_init(Runs::default, |runs, (src, dst)| one(src, dst, runs, false));
    }
    Ok(fill.map_or_else(|| vec![0.0; s.cout], |f| f.interior))
}

/// Adds a batch's kernel gradient (taps in parallel: each tap owns its `cin × cout` block and
/// sums images and rows in order, so the bits match [`conv_weight_grad_image`] image by image)
/// and bias gradient, over each row's [`output_spans`] only: outside them the input window is
/// zero and every product vanishes.
#[allow(clippy::too_many_arguments)]
fn conv_weight_grad_batch(
    isa: Isa,
    s: &Conv2dSpec,
    g: Geom,
    input: &[f32],
    grad_out: &[f32],
    spans: &[(usize, usize)],
    dk: &mut [f32],
    db: &mut [f32],
) {
    let (pt, pl) = s.pads();
    let (ilen, olen) = (g.h * g.w * s.cin, g.ho * g.wo * s.cout);
    let (row_len_in, row_len_g) = (g.w * s.cin, g.wo * s.cout);
    let kmat = s.cin * s.cout;
    if ilen == 0 || olen == 0 || kmat == 0 {
        return;
    }
    dk.par_chunks_mut(kmat).enumerate().for_each(|(t, dkt)| {
        let (dy, dx) = (t / s.kw, t % s.kw);
        let images = input.chunks_exact(ilen).zip(grad_out.chunks_exact(olen));
        for ((x, gr), sp) in images.zip(spans.chunks_exact(g.ho)) {
            for (yo, &(xa, xb)) in sp.iter().enumerate() {
                let Some(yi) = (yo + dy).checked_sub(pt).filter(|&y| y < g.h) else { continue };
                if xa >= xb {
                    continue;
                }
                let r = WgradRow::stride_one(
                    &x[yi * row_len_in..][..row_len_in],
                    g.w,
                    s.cin,
                    (xa + dx) as isize - pl as isize,
                    &gr[yo * row_len_g + xa * s.cout..][..(xb - xa) * s.cout],
                    s.cout,
                    xb - xa,
                );
                wgrad_row(isa, &r, dkt);
            }
        }
    });
    for row in grad_out.chunks_exact(row_len_g) {
        bias_grad_row(row, s.cout, db);
    }
}

/// Backward pass over a batch. `output` is the forward result (its sign masks the ReLU; unused
/// without ReLU). Adds the kernel and bias gradients into `grad_kernel` and `grad_bias` and
/// returns the input gradient.
pub fn conv2d_backward(
    input: &Nhwc,
    kernel: &[f32],
    s: &Conv2dSpec,
    output: &Nhwc,
    grad_out: &Nhwc,
    grad_kernel: &mut [f32],
    grad_bias: &mut [f32],
) -> Result<Nhwc> {
    let grads = Conv2dGrads { kernel: grad_kernel, bias: grad_bias, input: true };
    conv2d_backward_into(input, kernel, s, output, grad_out, grads)
        .map(|g| g.expect("input gradient requested"))
}

/// Where [`conv2d_backward_into`] adds the parameter gradients, and whether it computes the
/// input gradient (a network's first layer has no use for it).
#[derive(Debug)]
pub struct Conv2dGrads<'a> {
    /// Kernel gradient, added into.
    pub kernel: &'a mut [f32],
    /// Bias gradient, added into.
    pub bias: &'a mut [f32],
    /// Compute and return the input gradient.
    pub input: bool,
}

/// [`conv2d_backward`] with the input gradient optional (`None` when not asked for).
pub fn conv2d_backward_into(
    input: &Nhwc,
    kernel: &[f32],
    s: &Conv2dSpec,
    output: &Nhwc,
    grad_out: &Nhwc,
    grads: Conv2dGrads<'_>,
) -> Result<Option<Nhwc>> {
    let Conv2dGrads { kernel: grad_kernel, bias: grad_bias, input: want_input } = grads;
    check_params(s, kernel, grad_bias)?;
    check_params(s, grad_kernel, grad_bias)?;
    let g = geom(s, input)?;
    check_shape("conv2d grad_out", grad_out, [input.n, g.ho, g.wo, s.cout])?;
    if s.relu {
        check_shape("conv2d output", output, [input.n, g.ho, g.wo, s.cout])?;
    }
    let isa = Isa::detect();
    let mut masked = grad_out.data.clone();
    if s.relu {
        relu_mask(&output.data, &grad_out.data, &mut masked);
    }
    let (ilen, olen) = (g.h * g.w * s.cin, g.ho * g.wo * s.cout);
    let mut spans = Vec::with_capacity(input.n * g.ho);
    let mut one = Vec::new();
    for src in input.data.chunks_exact(ilen.max(1)).take(input.n) {
        output_spans(s, g, src, &mut one);
        spans.extend_from_slice(&one);
    }
    conv_weight_grad_batch(isa, s, g, &input.data, &masked, &spans, grad_kernel, grad_bias);
    if !want_input {
        return Ok(None);
    }
    let mut kt = Vec::new();
    transpose_kernel(s.kh, s.kw, s.cin, s.cout, kernel, &mut kt);
    let mut grad_in = Nhwc::zeros(input.n, g.h, g.w, s.cin);
    if ilen == 0 || olen == 0 {
        return Ok(Some(grad_in));
    }
    if is_dense(s, g) {
        dense_input_grad_batch(isa, s, g, &masked, &kt, &mut grad_in.data, input.n);
        return Ok(Some(grad_in));
    }
    let per_image = |gi: &[f32], dst: &mut [f32], par: bool| {
        conv_input_grad_image(isa, s, g, gi, &kt, dst, false, par);
    };
    let pairs = masked.chunks_exact(olen).zip(grad_in.data.chunks_exact_mut(ilen));
    if !images_in_parallel(input.n, g.h) {
        pairs.for_each(|(gi, dst)| per_image(gi, dst, true));
    } else {
        masked
            .par_chunks_exact(olen)
            .zip(grad_in.data.par_chunks_exact_mut(ilen))
            .for_each(|(gi, dst)| per_image(gi, dst, false));
    }
    Ok(Some(grad_in))
}

#[cfg(test)]
mod span_tests {
    //! The span-restricted forward and weight gradient against the dense kernels, bit for bit,
    //! on canvases that are zero outside one box (the pallet classifier's input) and on dense,
    //! all-zero and edge-touching inputs.
    use super::*;
    use rand::{RngExt, SeedableRng, rngs::StdRng};

    /// `n` images `h × w × c`, random values inside the box `y0..y1, x0..x1`, zeros elsewhere
    /// (with a few isolated zeros inside, as in a scan image).
    fn boxed(n: usize, h: usize, w: usize, c: usize, bx: [usize; 4], seed: u64) -> Nhwc {
        let mut rng = StdRng::seed_from_u64(seed);
        let [y0, y1, x0, x1] = bx;
        let mut t = Nhwc::zeros(n, h, w, c);
        for (i, v) in t.data.iter_mut().enumerate() {
            let (y, x) = ((i / c / w) % h, (i / c) % w);
            if (y0..y1).contains(&y) && (x0..x1).contains(&x) && rng.random_range(0.0..1.0) < 0.7 {
                *v = rng.random_range(-1.0f32..1.0);
            }
        }
        t
    }

    fn rand_vec(n: usize, seed: u64) -> Vec<f32> {
        let mut rng = StdRng::seed_from_u64(seed);
        (0..n).map(|_| rng.random_range(-0.5f32..0.5)).collect()
    }

    /// A batch of patches runs images in parallel ([`images_in_parallel`]); one image alone
    /// runs its rows in parallel. Forward outputs and input gradients have the same bits either
    /// way, on 1 and on 2 threads (the pallet patch net's layers, a 3-channel and a planar one).
    #[test]
    fn images_or_rows_in_parallel_give_the_same_bits() {
        for (cin, cout) in [(3, 40), (40, 40), (8, 8)] {
            let s = Conv2dSpec { kh: 3, kw: 3, cin, cout, padding: Padding::Same, relu: true };
            let n = 9;
            let x = boxed(n, 32, 32, cin, [2, 30, 0, 32], 5 + cin as u64);
            let k = rand_vec(9 * cin * cout, 6);
            let b = rand_vec(cout, 7);
            let run = || {
                let y = conv2d(&x, &k, &b, &s).unwrap();
                let g = Nhwc::from_vec(n, 32, 32, cout, rand_vec(y.len(), 8));
                let (mut dk, mut db) = (vec![0.0; k.len()], vec![0.0; cout]);
                let gi = conv2d_backward(&x, &k, &s, &y, &g, &mut dk, &mut db).unwrap();
                let mut alone = (Vec::new(), Vec::new());
                let per = 32 * 32;
                for i in 0..n {
                    let xi = Nhwc::from_vec(
                        1,
                        32,
                        32,
                        cin,
                        x.data[i * per * cin..][..per * cin].to_vec(),
                    );
                    let yi = conv2d(&xi, &k, &b, &s).unwrap();
                    let gg = Nhwc::from_vec(
                        1,
                        32,
                        32,
                        cout,
                        g.data[i * per * cout..][..per * cout].to_vec(),
                    );
                    let (mut dk1, mut db1) = (vec![0.0; k.len()], vec![0.0; cout]);
                    let gi1 = conv2d_backward(&xi, &k, &s, &yi, &gg, &mut dk1, &mut db1).unwrap();
                    alone.0.extend(yi.data);
                    alone.1.extend(gi1.data);
                }
                assert_eq!(bits(&y.data), bits(&alone.0), "{cin}->{cout}: forward");
                assert_eq!(bits(&gi.data), bits(&alone.1), "{cin}->{cout}: input gradient");
                (bits(&y.data), bits(&gi.data))
            };
            let pool = |t| rayon::ThreadPoolBuilder::new().num_threads(t).build().unwrap();
            assert_eq!(pool(1).install(run), pool(2).install(run), "{cin}->{cout}: threads");
        }
    }

    fn bits(v: &[f32]) -> Vec<u32> {
        v.iter().map(|x| x.to_bits()).collect()
    }

    #[test]
    fn spans_change_no_bit_of_forward_or_weight_gradient() {
        let isa = Isa::detect();
        let cases = [
            // (k, cin, cout, padding, h, w, box [y0, y1, x0, x1])
            (10, 3, 25, Padding::Valid, 40, 37, [12, 20, 9, 17]),
            (5, 3, 8, Padding::Valid, 24, 24, [0, 3, 20, 24]),
            (3, 3, 40, Padding::Same, 32, 32, [5, 9, 0, 32]),
            (4, 2, 3, Padding::Same, 17, 19, [16, 17, 18, 19]),
            (3, 2, 5, Padding::Same, 12, 12, [0, 12, 0, 12]),
            (3, 2, 5, Padding::Same, 12, 12, [0, 0, 0, 0]),
            (1, 4, 6, Padding::Same, 9, 11, [2, 7, 3, 5]),
        ];
        for (ci, &(k, cin, cout, padding, h, w, bx)) in cases.iter().enumerate() {
            let s = Conv2dSpec { kh: k, kw: k, cin, cout, padding, relu: ci % 2 == 0 };
            let seed = 100 * ci as u64;
            let x = boxed(3, h, w, cin, bx, seed);
            let kernel = rand_vec(s.kernel_len(), seed + 1);
            let bias = rand_vec(cout, seed + 2);
            let (ho, wo) = s.out_size(h, w).unwrap();
            let g = Geom { h, w, ho, wo };
            let (ilen, olen) = (h * w * cin, ho * wo * cout);

            let fast = conv2d(&x, &kernel, &bias, &s).unwrap();
            let mut dense = vec![0.0f32; 3 * olen];
            for (src, dst) in x.data.chunks_exact(ilen).zip(dense.chunks_exact_mut(olen)) {
                conv_forward_image(isa, &s, g, src, &kernel, &bias, dst, false);
            }
            assert_eq!(bits(&fast.data), bits(&dense), "forward, case {ci}");

            let gout = Nhwc::from_vec(3, ho, wo, cout, rand_vec(3 * olen, seed + 3));
            let (mut dk, mut db) = (vec![0.0f32; kernel.len()], vec![0.0f32; cout]);
            let grads = Conv2dGrads { kernel: &mut dk, bias: &mut db, input: false };
            let none = conv2d_backward_into(&x, &kernel, &s, &fast, &gout, grads).unwrap();
            assert!(none.is_none());
            let (mut dk_ref, mut db_ref) = (vec![0.0f32; kernel.len()], vec![0.0f32; cout]);
            let mut masked = gout.data.clone();
            if s.relu {
                relu_mask(&fast.data, &gout.data, &mut masked);
            }
            for (src, gi) in x.data.chunks_exact(ilen).zip(masked.chunks_exact(olen)) {
                conv_weight_grad_image(isa, &s, g, src, gi, &mut dk_ref, &mut db_ref);
            }
            assert_eq!(bits(&dk), bits(&dk_ref), "kernel gradient, case {ci}");
            assert_eq!(bits(&db), bits(&db_ref), "bias gradient, case {ci}");
        }
    }

    /// A non-zero background skips exactly: images holding a background vector (with a `+0`,
    /// a `-0` and negative channels) but for boxes of other values, some at the borders, give
    /// the dense kernel's bits, on 1 and 2 threads, borders taken from the [`Fill`] included;
    /// so does an image of background alone, whose interior is the returned background. Cases: the pallet patch net's 3→40 and
    /// 40→40 layers, the classifier's valid 10×10, a 5×5 same, the planar 8→8 (where the
    /// background is not used) and a 1×1 → 1.
    #[test]
    fn a_background_changes_no_bit_of_the_forward() {
        let isa = Isa::detect();
        let cases = [
            // (k, cin, cout, padding, h, w, boxes [y0, y1, x0, x1])
            (3, 3, 40, Padding::Same, 32, 32, vec![[5, 9, 0, 32], [20, 32, 30, 32]]),
            (3, 40, 40, Padding::Same, 32, 32, vec![[0, 2, 3, 9], [14, 15, 14, 15]]),
            (10, 3, 25, Padding::Valid, 40, 37, vec![[12, 20, 9, 17], [0, 1, 36, 37]]),
            (5, 6, 7, Padding::Same, 17, 19, vec![[8, 9, 0, 1], [16, 17, 10, 12]]),
            (3, 8, 8, Padding::Same, 20, 40, vec![[3, 6, 10, 14]]),
            (1, 4, 1, Padding::Same, 9, 11, vec![[2, 7, 3, 5]]),
            (3, 40, 40, Padding::Same, 32, 32, vec![]),
        ];
        for (ci, (k, cin, cout, padding, h, w, boxes)) in cases.into_iter().enumerate() {
            let s = Conv2dSpec { kh: k, kw: k, cin, cout, padding, relu: ci % 2 == 0 };
            let seed = 300 + 10 * ci as u64;
            let mut bg = rand_vec(cin, seed);
            bg[0] = 0.0;
            if cin > 2 {
                bg[1] = -0.0;
            }
            let n = 4;
            let mut x = Nhwc::zeros(n, h, w, cin);
            for px in x.data.chunks_exact_mut(cin) {
                px.copy_from_slice(&bg);
            }
            for (i, bx) in boxes.iter().enumerate() {
                let other = boxed(n, h, w, cin, *bx, seed + 1 + i as u64);
                for ((v, &o), j) in x.data.iter_mut().zip(&other.data).zip(0..) {
                    let (y, xx) = ((j / cin / w) % h, (j / cin) % w);
                    if (bx[0]..bx[1]).contains(&y) && (bx[2]..bx[3]).contains(&xx) {
                        *v = o;
                    }
                }
            }
            let kernel = rand_vec(s.kernel_len(), seed + 5);
            let bias = rand_vec(cout, seed + 6);
            let (ho, wo) = s.out_size(h, w).unwrap();
            let g = Geom { h, w, ho, wo };
            let (ilen, olen) = (h * w * cin, ho * wo * cout);
            let mut dense = vec![0.0f32; n * olen];
            for (src, dst) in x.data.chunks_exact(ilen).zip(dense.chunks_exact_mut(olen)) {
                conv_forward_image(isa, &s, g, src, &kernel, &bias, dst, false);
            }
            let run = || conv2d_on_background(&x, &bg, &kernel, &bias, &s).unwrap();
            let pool = |t| rayon::ThreadPoolBuilder::new().num_threads(t).build().unwrap();
            let (one, two) = (pool(1).install(run), pool(2).install(run));
            assert_eq!(bits(&one.0.data), bits(&dense), "case {ci}: 1 thread");
            assert_eq!(bits(&two.0.data), bits(&dense), "case {ci}: 2 threads");
            assert_eq!(bits(&one.1), bits(&two.1), "case {ci}: background");
            if boxes.is_empty() {
                let (pt, pl) = s.pads();
                let centre = &dense[((ho / 2) * wo + wo / 2) * cout..][..cout];
                assert!(ho > 2 * pt && wo > 2 * pl);
                assert_eq!(bits(centre), bits(&one.1), "case {ci}: the background response");
            }
        }
        let s = Conv2dSpec { kh: 3, kw: 3, cin: 2, cout: 2, padding: Padding::Same, relu: false };
        let x = Nhwc::zeros(1, 4, 4, 2);
        let e = conv2d_on_background(&x, &[0.0; 3], &[0.0; 36], &[0.0; 2], &s).unwrap_err();
        assert!(e.to_string().contains("background"), "{e}");
    }

    /// Runs cover the output pixels whose window holds a pixel that differs from the
    /// background, and merge across gaps of at most [`RUN_GAP`].
    #[test]
    fn runs_cover_what_differs() {
        let s = Conv2dSpec { kh: 3, kw: 3, cin: 1, cout: 1, padding: Padding::Same, relu: false };
        let g = Geom { h: 5, w: 12, ho: 5, wo: 12 };
        let mut x = vec![0.5f32; 60];
        x[2 * 12 + 6] = 1.0;
        x[2 * 12 + 10] = 1.0;
        x[3 * 12 + 2] = 1.0;
        x[3 * 12 + 9] = 1.0;
        let none: &[(usize, usize)] = &[];
        let mut r = Runs::default();
        r.find(&s, g, &x, &[0.5]);
        assert_eq!(r.row(0), none);
        assert_eq!(r.row(1), &[(5, 12)], "5..8 and 9..12 merged across one pixel");
        assert_eq!(r.row(4), &[(1, 4), (8, 11)], "a gap of four pixels kept");
        assert_eq!(r.row(2), &[(1, 12)]);
        let zeros: Vec<f32> = x.iter().map(|&v| if v == 0.5 { -0.0 } else { v }).collect();
        r.find(&s, g, &zeros, &[0.0]);
        assert_eq!(r.row(1), &[(5, 12)], "-0 is background when the background is zero");
        r.find(&s, g, &zeros, &[0.5]);
        assert_eq!(r.row(0), &[(0, 12)]);
    }

    /// The first layer's sparse kernel gradient (one input channel, 8 outputs) and the head's
    /// 1×1 → 1 kernels against the general row kernels, bit for bit, on every ISA: sparse and
    /// dense inputs with `-0` and negative values, gradients with infinities and NaNs in some
    /// rows, input gradients written and accumulated.
    #[test]
    fn sparse_and_pointwise_backward_kernels_keep_the_general_bits() {
        let (h, w) = (13, 37);
        for isa in [Isa::Avx512, Isa::Avx2, Isa::Scalar] {
            for (ci, density) in [0.02f32, 0.2, 0.9].into_iter().enumerate() {
                let seed = 900 + 10 * ci as u64;
                let mut rng = StdRng::seed_from_u64(seed);
                let x: Vec<f32> = (0..h * w)
                    .map(|i| match rng.random_range(0.0f32..1.0) {
                        r if r < density / 2.0 => 1.0,
                        r if r < density => rng.random_range(-2.0f32..2.0),
                        _ if i % 7 == 0 => -0.0,
                        _ => 0.0,
                    })
                    .collect();
                let s = Conv2dSpec::same3x3(1, 8, true);
                let g = Geom { h, w, ho: h, wo: w };
                let mut gout = rand_vec(h * w * 8, seed + 1);
                if ci == 1 {
                    gout[3 * w * 8 + 5] = f32::INFINITY;
                    gout[7 * w * 8 + 2] = f32::NAN;
                }
                let (mut dk, mut db) = (rand_vec(72, seed + 2), vec![0.0f32; 8]);
                let mut dk_ref = dk.clone();
                conv_weight_grad_image(isa, &s, g, &x, &gout, &mut dk, &mut db);
                conv_weight_grad_general(isa, &s, g, &x, &gout, &mut dk_ref, false);
                assert_eq!(bits(&dk), bits(&dk_ref), "sparse kernel gradient, {isa:?} case {ci}");

                for cin in [8, 16, 5] {
                    let s = Conv2dSpec {
                        kh: 1,
                        kw: 1,
                        cin,
                        cout: 1,
                        padding: Padding::Same,
                        relu: false,
                    };
                    let xin = rand_vec(h * w * cin, seed + 3);
                    let gh = rand_vec(h * w, seed + 4);
                    let (mut dk, mut db) = (rand_vec(cin, seed + 5), vec![0.0f32; 1]);
                    let mut dk_ref = dk.clone();
                    conv_weight_grad_image(isa, &s, g, &xin, &gh, &mut dk, &mut db);
                    conv_weight_grad_general(isa, &s, g, &xin, &gh, &mut dk_ref, false);
                    assert_eq!(bits(&dk), bits(&dk_ref), "1x1 kernel gradient, {isa:?} cin {cin}");
                    let kt = rand_vec(cin, seed + 6);
                    for accumulate in [false, true] {
                        let mut gin = rand_vec(h * w * cin, seed + 7);
                        let mut gin_ref = gin.clone();
                        conv_input_grad_image(isa, &s, g, &gh, &kt, &mut gin, accumulate, true);
                        conv_input_grad_general(
                            isa,
                            &s,
                            g,
                            &gh,
                            &kt,
                            &mut gin_ref,
                            accumulate,
                            false,
                        );
                        assert_eq!(
                            bits(&gin),
                            bits(&gin_ref),
                            "1x1 input gradient, {isa:?} cin {cin}"
                        );
                    }
                }
            }
        }
    }

    /// The input gradient written through the input's ReLU in one pass has the bits of the
    /// input gradient followed by [`relu_mask`], on the planar, pointwise and general paths.
    #[test]
    fn masked_input_gradient_matches_gradient_then_mask() {
        let (h, w) = (19, 37);
        let g = Geom { h, w, ho: h, wo: w };
        let cases = [Conv2dSpec::same3x3(8, 8, true), Conv2dSpec::same3x3(4, 6, true), {
            Conv2dSpec { kh: 1, kw: 1, cin: 8, cout: 1, padding: Padding::Same, relu: false }
        }];
        for (ci, s) in cases.iter().enumerate() {
            let seed = 1300 + 10 * ci as u64;
            let gout = rand_vec(h * w * s.cout, seed);
            let kernel = rand_vec(s.kernel_len(), seed + 1);
            let act: Vec<f32> = rand_vec(h * w * s.cin, seed + 2);
            let mut kt = Vec::new();
            transpose_kernel(s.kh, s.kw, s.cin, s.cout, &kernel, &mut kt);
            for par in [false, true] {
                let mut plain = vec![f32::NAN; h * w * s.cin];
                conv_input_grad_image(Isa::detect(), s, g, &gout, &kt, &mut plain, false, par);
                let mut want = vec![f32::NAN; plain.len()];
                relu_mask(&act, &plain, &mut want);
                let mut got = vec![f32::NAN; plain.len()];
                conv_input_grad_masked(Isa::detect(), s, g, &gout, &kt, &mut got, &act, par);
                assert_eq!(bits(&got), bits(&want), "case {ci}, par {par}");
                assert!(got.iter().zip(&act).any(|(&v, &a)| a <= 0.0 && v == 0.0));
            }
        }
    }

    #[test]
    fn spans_bound_the_non_zero_receptive_fields() {
        let s = Conv2dSpec { kh: 3, kw: 3, cin: 1, cout: 1, padding: Padding::Same, relu: false };
        let mut x = vec![0.0f32; 6 * 8];
        x[2 * 8 + 4] = 1.0; // row 2, column 4
        let mut spans = Vec::new();
        output_spans(&s, Geom { h: 6, w: 8, ho: 6, wo: 8 }, &x, &mut spans);
        assert_eq!(spans, vec![(0, 0), (3, 6), (3, 6), (3, 6), (0, 0), (0, 0)]);
    }
    /// A fully connected layer run with the images as one row's slots: forward and input
    /// gradient bit-identical to the per-image kernels. The last two cases have more weights
    /// than one pass takes ([`DENSE_PASS_BYTES`]: 4 and 3 passes, the last one short).
    #[test]
    fn batched_dense_layers_match_per_image_bits() {
        let isa = Isa::detect();
        for (ci, &(n, h, w, cin, cout, relu)) in [
            (13, 5, 4, 6, 17, true),
            (1, 3, 3, 2, 2, false),
            (30, 1, 1, 40, 64, true),
            (7, 12, 12, 40, 40, true),
            (5, 16, 9, 30, 33, false),
        ]
        .iter()
        .enumerate()
        {
            let weight_bytes = h * w * cin * cout * size_of::<f32>();
            assert_eq!(weight_bytes > DENSE_PASS_BYTES, ci >= 3, "case {ci}");
            let s = Conv2dSpec { kh: h, kw: w, cin, cout, padding: Padding::Valid, relu };
            let seed = 500 + 10 * ci as u64;
            let x = Nhwc::from_vec(n, h, w, cin, rand_vec(n * h * w * cin, seed));
            let kernel = rand_vec(s.kernel_len(), seed + 1);
            let bias = rand_vec(cout, seed + 2);
            let g = Geom { h, w, ho: 1, wo: 1 };
            let fast = conv2d(&x, &kernel, &bias, &s).unwrap();
            let mut per = vec![0.0f32; n * cout];
            let ilen = h * w * cin;
            for (src, dst) in x.data.chunks_exact(ilen).zip(per.chunks_exact_mut(cout)) {
                conv_forward_image(isa, &s, g, src, &kernel, &bias, dst, false);
            }
            assert_eq!(bits(&fast.data), bits(&per), "forward, case {ci}");

            let gout = Nhwc::from_vec(n, 1, 1, cout, rand_vec(n * cout, seed + 3));
            let (mut dk, mut db) = (vec![0.0f32; kernel.len()], vec![0.0f32; cout]);
            let grads = Conv2dGrads { kernel: &mut dk, bias: &mut db, input: true };
            let gin = conv2d_backward_into(&x, &kernel, &s, &fast, &gout, grads).unwrap().unwrap();
            let mut masked = gout.data.clone();
            if relu {
                relu_mask(&fast.data, &gout.data, &mut masked);
            }
            let mut kt = Vec::new();
            transpose_kernel(h, w, cin, cout, &kernel, &mut kt);
            let mut gin_ref = vec![0.0f32; n * ilen];
            for (gi, dst) in masked.chunks_exact(cout).zip(gin_ref.chunks_exact_mut(ilen)) {
                conv_input_grad_image(isa, &s, g, gi, &kt, dst, false, false);
            }
            assert_eq!(bits(&gin.data), bits(&gin_ref), "input gradient, case {ci}");
        }
    }
}
