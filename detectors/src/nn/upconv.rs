//! The U-Net decoder convolution with the upsampling fused in: a 3×3 `same` convolution (bias,
//! optional ReLU) over the channel concatenation of `upsample_nearest(low, k)` and `skip`,
//! computed without ever forming the upsampled map.
//!
//! The upsampled map is constant on `k × k` blocks, so for an output pixel the 3 kernel rows
//! fall on at most two low-resolution cell rows (likewise columns). Summing the kernel taps that
//! fall on the same cell gives, for each of the 6 contiguous tap ranges `{0}, {1}, {2}, {0,1},
//! {1,2}, {0,1,2}` per axis, a pre-summed kernel; the upsampled channels then cost about
//! `(1.5 / 3)² = 1/4` of the dense MACs for `k = 4`. The input gradient of `low` is the
//! adjoint gather over the same pre-summed kernels; the kernel gradient of the upsampled part
//! is `low^T · S` where `S` holds `k × k` box sums of the output gradient. All exact up to
//! floating-point summation order.

use super::conv::{
    Conv2dSpec, Geom, bias_grad_row, for_bands, for_rows, relu_mask, transpose_kernel,
};
use super::error::{NnError, Result};
use super::microkernel::{RowOut, Tap, WgradRow, conv_row, wgrad_row};
use super::planar;
use super::simd::Isa;
use super::tensor::Nhwc;

/// Tap ranges `lo..hi` of one kernel axis, indexed as in the pre-summed kernels.
const RANGES: [(usize, usize); 6] = [(0, 1), (1, 2), (2, 3), (0, 2), (1, 3), (0, 3)];

fn range_index(lo: usize, hi: usize) -> usize {
    RANGES.iter().position(|&r| r == (lo, hi)).expect("contiguous sub-range of 0..3")
}

/// Taps `dy` in 0..3 with `k * cell <= pos + dy - 1 <= k * cell + k - 1`, as a range index, or
/// `None` if no tap of output position `pos` falls on `cell`.
fn cell_range(pos: isize, cell: isize, k: isize) -> Option<usize> {
    let lo = (k * cell - pos + 1).max(0);
    let hi = (k * cell + k - pos + 1).min(3);
    (lo < hi).then(|| range_index(lo as usize, hi as usize))
}

/// Shape of a fused decoder convolution.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct UpConvSpec {
    /// Upsampling factor.
    pub k: usize,
    /// Channels of the low-resolution input (upsampled).
    pub c_low: usize,
    /// Channels of the full-resolution skip input.
    pub c_skip: usize,
    /// Output channels.
    pub cout: usize,
    /// The upsampled channels come first in the concatenation (else the skip channels do).
    pub low_first: bool,
    /// ReLU after the bias.
    pub relu: bool,
}

impl UpConvSpec {
    /// Input channels of the equivalent dense convolution.
    pub fn cin(&self) -> usize {
        self.c_low + self.c_skip
    }
    /// Number of kernel values, `3 * 3 * (c_low + c_skip) * cout`.
    pub fn kernel_len(&self) -> usize {
        9 * self.cin() * self.cout
    }
    fn low_start(&self) -> usize {
        if self.low_first { 0 } else { self.c_skip }
    }
    fn skip_start(&self) -> usize {
        if self.low_first { self.c_low } else { 0 }
    }
}

/// Kernel layouts derived from the `[3, 3, cin, cout]` kernel once per batch.
#[derive(Debug, Clone, Default)]
pub(crate) struct UpConvWeights {
    /// Pre-summed low kernels `[6][6][c_low][cout]`.
    ks: Vec<f32>,
    /// Their transposes `[6][6][cout][c_low]`.
    kst: Vec<f32>,
    /// Skip part of the kernel `[3][3][c_skip][cout]`.
    kskip: Vec<f32>,
    /// Its transpose `[3][3][cout][c_skip]`.
    kskip_t: Vec<f32>,
    /// Per-lane weights of the planar kernel, when the shape is the one it handles.
    lanes: planar::UpLaneWeights,
    /// The kernel (bits) and shape the layouts were last built from.
    source: Vec<f32>,
    spec: Option<UpConvSpec>,
}

impl UpConvWeights {
    /// Rebuilds every layout from `kernel`, unless they were built from the same spec and
    /// kernel bits (inference reuses them; comparing costs one pass over the kernel).
    pub(crate) fn prepare(&mut self, s: &UpConvSpec, kernel: &[f32]) {
        let same_bits = self.source.len() == kernel.len()
            && kernel
                .iter()
                .zip(&self.source)
                .fold(0u32, |d, (a, b)| d | (a.to_bits() ^ b.to_bits()))
                == 0;
        if self.spec == Some(*s) && same_bits {
            return;
        }
        self.spec = Some(*s);
        self.source.clear();
        self.source.extend_from_slice(kernel);
        let (cl, cs, co, ct) = (s.c_low, s.c_skip, s.cout, s.cin());
        self.kskip.resize(9 * cs * co, 0.0);
        for t in 0..9 {
            let src = &kernel[(t * ct + s.skip_start()) * co..][..cs * co];
            self.kskip[t * cs * co..][..cs * co].copy_from_slice(src);
        }
        let kskip = std::mem::take(&mut self.kskip);
        transpose_kernel(3, 3, cs, co, &kskip, &mut self.kskip_t);
        self.kskip = kskip;
        let m = cl * co;
        self.ks.clear();
        self.ks.resize(36 * m, 0.0);
        for (ri, &(ylo, yhi)) in RANGES.iter().enumerate() {
            for (ci, &(xlo, xhi)) in RANGES.iter().enumerate() {
                let dst = &mut self.ks[(ri * 6 + ci) * m..][..m];
                for dy in ylo..yhi {
                    for dx in xlo..xhi {
                        let src = &kernel[((dy * 3 + dx) * ct + s.low_start()) * co..][..m];
                        dst.iter_mut().zip(src).for_each(|(d, v)| *d += v);
                    }
                }
            }
        }
        let ks = std::mem::take(&mut self.ks);
        transpose_kernel(6, 6, cl, co, &ks, &mut self.kst);
        self.ks = ks;
        if s.k == planar::UP_K && cl == planar::UP_CL && cs == 8 && co == 8 {
            self.build_lanes(m);
        }
    }

    /// The lane weights of [`planar::upconv_c8_row`] from the pre-summed kernels.
    fn build_lanes(&mut self, m: usize) {
        let (k, cl, co) = (planar::UP_K as isize, planar::UP_CL, 8);
        let len = 6 * cl * co * 16;
        self.lanes.first.resize(len, 0.0);
        self.lanes.second.resize(len, 0.0);
        for rr in 0..6 {
            for l in 0..16 {
                let rx = (l % 4) as isize;
                let first = cell_range(rx, if rx == 0 { -1 } else { 0 }, k).expect("first cell");
                let second = match rx {
                    0 => cell_range(0, 0, k),
                    3 => cell_range(3, 1, k),
                    _ => None,
                };
                for j in 0..cl {
                    for o in 0..co {
                        let at = ((rr * cl + j) * co + o) * 16 + l;
                        let at_ks = |cr: usize| (rr * 6 + cr) * m + j * co + o;
                        self.lanes.first[at] = self.ks[at_ks(first)];
                        self.lanes.second[at] = second.map_or(0.0, |cr| self.ks[at_ks(cr)]);
                    }
                }
            }
        }
    }
}

/// Reusable buffers of the kernel-gradient pass.
#[derive(Debug, Clone, Default)]
pub(crate) struct UpConvScratch {
    colsum: Vec<f32>,
    boxsum: Vec<f32>,
}

/// Forward pass of one image. `low` is `hl × wl × c_low`, `skip` and `out` are
/// `(k hl) × (k wl)` with `c_skip` and `cout` channels.
#[allow(clippy::too_many_arguments)]
pub(crate) fn upconv_forward_image(
    isa: Isa,
    s: &UpConvSpec,
    wts: &UpConvWeights,
    hl: usize,
    wl: usize,
    low: &[f32],
    skip: &[f32],
    bias: &[f32],
    out: &mut [f32],
    par: bool,
) {
    let (k, h, w) = (s.k, s.k * hl, s.k * wl);
    let (lrow, srow, m) = (wl * s.c_low, w * s.c_skip, s.c_low * s.cout);
    let ms = s.c_skip * s.cout;
    if planar::up_applies(isa, k, s.c_low, s.c_skip, s.cout) && !wts.lanes.first.is_empty() {
        for_rows(out, w * s.cout, par, |y, orow, _| {
            let (yi, ki) = (y as isize, k as isize);
            let mut low_rows = [(0, 0); 2];
            let mut nl = 0;
            for yc in (yi - 1).div_euclid(ki)..=(yi + 1).div_euclid(ki) {
                if yc < 0 || yc >= hl as isize {
                    continue;
                }
                if let Some(rr) = cell_range(yi, yc, ki) {
                    low_rows[nl] = (yc as usize, rr);
                    nl += 1;
                }
            }
            planar::upconv_c8_row(
                &wts.lanes,
                &wts.kskip,
                hl,
                wl,
                low,
                skip,
                bias,
                s.relu,
                y,
                &low_rows[..nl],
                orow,
            );
        });
        return;
    }
    for_rows(out, w * s.cout, par, |y, orow, taps| {
        for rx in 0..k {
            taps.clear();
            for dy in 0..3 {
                let Some(ys) = (y + dy).checked_sub(1).filter(|&v| v < h) else { continue };
                for dx in 0..3 {
                    taps.push(Tap {
                        row: &skip[ys * srow..][..srow],
                        w_in: w,
                        cj: s.c_skip,
                        stride: k,
                        off: rx as isize + dx as isize - 1,
                        w: &wts.kskip[(dy * 3 + dx) * ms..][..ms],
                    });
                }
            }
            let (yi, ki, rxi) = (y as isize, k as isize, rx as isize);
            for yc in (yi - 1).div_euclid(ki)..=(yi + 1).div_euclid(ki) {
                if yc < 0 || yc >= hl as isize {
                    continue;
                }
                let Some(rr) = cell_range(yi, yc, ki) else { continue };
                for c in (rxi - 1).div_euclid(ki)..=(rxi + 1).div_euclid(ki) {
                    let Some(cr) = cell_range(rxi, c, ki) else { continue };
                    taps.push(Tap {
                        row: &low[yc as usize * lrow..][..lrow],
                        w_in: wl,
                        cj: s.c_low,
                        stride: 1,
                        off: c,
                        w: &wts.ks[(rr * 6 + cr) * m..][..m],
                    });
                }
            }
            let o = RowOut {
                cout: s.cout,
                nq: wl,
                ostride: k,
                ophase: rx,
                bias: Some(bias),
                relu: s.relu,
                accumulate: false,
                resume: false,
            };
            conv_row(isa, taps, &o, orow);
        }
    });
}

/// Input gradients of one image from the ReLU-masked output gradient `g`: writes (or, where
/// `accumulate[0]` / `accumulate[1]`, adds into) `grad_low` and `grad_skip`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn upconv_input_grad_image(
    isa: Isa,
    s: &UpConvSpec,
    wts: &UpConvWeights,
    hl: usize,
    wl: usize,
    g: &[f32],
    grad_low: Option<&mut [f32]>,
    grad_skip: Option<&mut [f32]>,
    accumulate: [bool; 2],
    par: bool,
) {
    let (k, h, w) = (s.k, s.k * hl, s.k * wl);
    let grow = w * s.cout;
    if let Some(grad_skip) = grad_skip {
        let ms = s.c_skip * s.cout;
        let o = RowOut {
            cout: s.c_skip,
            nq: w,
            ostride: 1,
            ophase: 0,
            bias: None,
            relu: false,
            accumulate: accumulate[1],
            resume: false,
        };
        let dense = Conv2dSpec::same3x3(s.c_skip, s.cout, false);
        let geom = Geom { h, w, ho: h, wo: w };
        if planar::grad_applies(isa, &dense, geom) {
            for_bands(grad_skip, w * s.c_skip, par, |y0, band| {
                let (kt, acc) = (&wts.kskip_t, accumulate[1]);
                planar::conv3x3_c8_rows(&dense, geom, g, kt, None, true, acc, y0, band);
            });
        } else {
            for_rows(grad_skip, w * s.c_skip, par, |ys, irow, taps| {
                taps.clear();
                for dy in 0..3 {
                    let Some(y) = (ys + 1).checked_sub(dy).filter(|&v| v < h) else { continue };
                    for dx in 0..3 {
                        taps.push(Tap {
                            row: &g[y * grow..][..grow],
                            w_in: w,
                            cj: s.cout,
                            stride: 1,
                            off: 1 - dx as isize,
                            w: &wts.kskip_t[(dy * 3 + dx) * ms..][..ms],
                        });
                    }
                }
                conv_row(isa, taps, &o, irow);
            });
        }
    }
    if let Some(grad_low) = grad_low {
        let m = s.c_low * s.cout;
        let o = RowOut {
            cout: s.c_low,
            nq: wl,
            ostride: 1,
            ophase: 0,
            bias: None,
            relu: false,
            accumulate: accumulate[0],
            resume: false,
        };
        let ki = k as isize;
        for_rows(grad_low, wl * s.c_low, par, |yc, lrow, taps| {
            taps.clear();
            let yc = yc as isize;
            for y in (ki * yc - 1).max(0)..=(ki * yc + ki).min(h as isize - 1) {
                let Some(rr) = cell_range(y, yc, ki) else { continue };
                for sx in -1..=ki {
                    let Some(cr) = cell_range(sx, 0, ki) else { continue };
                    taps.push(Tap {
                        row: &g[y as usize * grow..][..grow],
                        w_in: w,
                        cj: s.cout,
                        stride: k,
                        off: sx,
                        w: &wts.kst[(rr * 6 + cr) * m..][..m],
                    });
                }
            }
            conv_row(isa, taps, &o, lrow);
        });
    }
}

/// Adds one image's kernel and bias gradients from the ReLU-masked output gradient `g`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn upconv_weight_grad_image(
    isa: Isa,
    s: &UpConvSpec,
    hl: usize,
    wl: usize,
    low: &[f32],
    skip: &[f32],
    g: &[f32],
    scratch: &mut UpConvScratch,
    dk: &mut [f32],
    db: &mut [f32],
) {
    let (k, h, w, co) = (s.k, s.k * hl, s.k * wl, s.cout);
    let (ct, grow) = (s.cin(), w * co);
    // Skip part: a dense 3x3 weight gradient into the skip rows of each tap.
    if s.c_skip == 8 && co == 8 && planar::wgrad_cpu(isa) {
        let geom = Geom { h, w, ho: h, wo: w };
        planar::conv3x3_c8_wgrad_strided(geom, skip, g, &mut dk[s.skip_start() * co..], ct * co);
        for gr in g.chunks_exact(grow).take(h) {
            bias_grad_row(gr, co, db);
        }
    } else {
        upconv_skip_wgrad_general(isa, s, hl, wl, skip, g, dk, db);
    }
    // Upsampled part, one low-resolution row `yc` at a time (so no image-sized sum is ever
    // stored): column box sums C[dx][y] of the k + 2 gradient rows its taps reach, the row box
    // sums S[dy][dx] over them, then the nine taps' kernel-gradient rows. Each sum is added
    // in pixel order from `+0`, and each tap's rows in `yc` order, as one image-wide pass
    // would.
    let (plane, nrows) = (wl * co, k + 2);
    scratch.colsum.resize(3 * nrows * plane, 0.0);
    scratch.boxsum.resize(9 * plane, 0.0);
    let lrow = wl * s.c_low;
    for yc in 0..hl {
        let (y0, y1) = ((k * yc + 1).saturating_sub(2), (k * yc + k + 1).min(h));
        for (r, grad_row) in g[y0 * grow..y1 * grow].chunks_exact(grow).enumerate() {
            for dx in 0..3 {
                let dst = &mut scratch.colsum[(dx * nrows + r) * plane..][..plane];
                column_box_sums(co, k, dx, grad_row, dst);
            }
        }
        for (t, dst) in scratch.boxsum.chunks_exact_mut(plane).enumerate() {
            let (dy, dx) = (t / 3, t % 3);
            let lo = (k * yc + 1).saturating_sub(dy) - y0;
            let hi = (k * yc + k + 1 - dy).min(h) - y0;
            let base = dx * nrows * plane;
            row_box_sums(&scratch.colsum[base + lo * plane..base + hi * plane], dst);
        }
        for t in 0..9 {
            let r = WgradRow::stride_one(
                &low[yc * lrow..][..lrow],
                wl,
                s.c_low,
                0,
                &scratch.boxsum[t * plane..][..plane],
                co,
                wl,
            );
            wgrad_row(isa, &r, &mut dk[(t * ct + s.low_start()) * co..][..s.c_low * co]);
        }
    }
}

/// The skip channels' part of [`upconv_weight_grad_image`] (kernel and bias) by the general
/// kernel-gradient rows: a dense 3×3 weight gradient into the skip rows of each tap.
#[allow(clippy::too_many_arguments)]
pub(crate) fn upconv_skip_wgrad_general(
    isa: Isa,
    s: &UpConvSpec,
    hl: usize,
    wl: usize,
    skip: &[f32],
    g: &[f32],
    dk: &mut [f32],
    db: &mut [f32],
) {
    let (h, w, co) = (s.k * hl, s.k * wl, s.cout);
    let (ct, grow, srow) = (s.cin(), w * co, w * s.c_skip);
    for y in 0..h {
        let gr = &g[y * grow..][..grow];
        for dy in 0..3 {
            let Some(ys) = (y + dy).checked_sub(1).filter(|&v| v < h) else { continue };
            for dx in 0..3 {
                let r = WgradRow::stride_one(
                    &skip[ys * srow..][..srow],
                    w,
                    s.c_skip,
                    dx as isize - 1,
                    gr,
                    co,
                    w,
                );
                let t = dy * 3 + dx;
                wgrad_row(isa, &r, &mut dk[(t * ct + s.skip_start()) * co..][..s.c_skip * co]);
            }
        }
        bias_grad_row(gr, co, db);
    }
}

/// One row of column box sums: `dst[xc] = g[lo] + … + g[hi - 1]` over the pixels
/// `lo = max(k xc + 1 - dx, 0)`, `hi = min(k xc + k + 1 - dx, w)` of the gradient row `g`
/// (`co` channels each), added in pixel order from `+0`. Fixed channel counts vectorise.
fn column_box_sums(co: usize, k: usize, dx: usize, g: &[f32], dst: &mut [f32]) {
    match co {
        8 => column_box_sums_c::<8>(co, k, dx, g, dst),
        16 => column_box_sums_c::<16>(co, k, dx, g, dst),
        _ => column_box_sums_c::<0>(co, k, dx, g, dst),
    }
}

#[inline(always)]
fn column_box_sums_c<const C: usize>(co: usize, k: usize, dx: usize, g: &[f32], dst: &mut [f32]) {
    let c = if C > 0 { C } else { co };
    let w = g.len() / c;
    for (xc, d) in dst.chunks_exact_mut(c).enumerate() {
        let lo = (k * xc + 1).saturating_sub(dx);
        let hi = (k * xc + k + 1 - dx).min(w);
        let run = &g[lo * c..hi * c];
        if C > 0 {
            // In registers: a sum kept in `d` would wait on its own store for every pixel.
            let mut acc = [0.0f32; C];
            for px in run.chunks_exact(C) {
                acc.iter_mut().zip(px).for_each(|(s, v)| *s += v);
            }
            d.copy_from_slice(&acc);
        } else {
            d.fill(0.0);
            for px in run.chunks_exact(c) {
                d.iter_mut().zip(px).for_each(|(s, v)| *s += v);
            }
        }
    }
}

/// `dst[i] = rows[0][i] + rows[1][i] + …`, added in row order from `+0`, where `rows` holds
/// whole rows of `dst.len()` floats; 8 floats at a time, in registers.
fn row_box_sums(rows: &[f32], dst: &mut [f32]) {
    const L: usize = 8;
    let n = dst.len();
    let count = rows.len() / n.max(1);
    let whole = n - n % L;
    for i in (0..whole).step_by(L) {
        let mut acc = [0.0f32; L];
        for r in 0..count {
            let src = &rows[r * n + i..][..L];
            acc.iter_mut().zip(src).for_each(|(s, v)| *s += v);
        }
        dst[i..i + L].copy_from_slice(&acc);
    }
    for (i, d) in dst.iter_mut().enumerate().skip(whole) {
        *d = (0..count).fold(0.0, |s, r| s + rows[r * n + i]);
    }
}

fn check_up(
    s: &UpConvSpec,
    low: &Nhwc,
    skip: &Nhwc,
    kernel: &[f32],
    bias_len: usize,
) -> Result<()> {
    let shape = |t: &Nhwc| vec![t.n, t.h, t.w, t.c];
    if s.k == 0 || low.c != s.c_low || low.data.len() != low.n * low.h * low.w * low.c {
        return Err(NnError::Shape {
            what: "upconv low input".into(),
            expected: vec![low.n, low.h, low.w, s.c_low],
            got: shape(low),
        });
    }
    let expected = vec![low.n, low.h * s.k, low.w * s.k, s.c_skip];
    if shape(skip) != expected || skip.data.len() != expected.iter().product::<usize>() {
        return Err(NnError::Shape {
            what: "upconv skip input".into(),
            expected,
            got: shape(skip),
        });
    }
    if kernel.len() != s.kernel_len() || bias_len != s.cout {
        return Err(NnError::Shape {
            what: "upconv kernel/bias".into(),
            expected: vec![3, 3, s.cin(), s.cout],
            got: vec![kernel.len(), bias_len],
        });
    }
    Ok(())
}

/// Forward pass over a batch: `act(bias + concat(upsample_nearest(low, k), skip) ⋆ kernel)`
/// (or `concat(skip, upsampled)` when `!low_first`), without forming the upsampled map.
pub fn upconv2d(
    low: &Nhwc,
    skip: &Nhwc,
    kernel: &[f32],
    bias: &[f32],
    s: &UpConvSpec,
) -> Result<Nhwc> {
    check_up(s, low, skip, kernel, bias.len())?;
    let mut wts = UpConvWeights::default();
    wts.prepare(s, kernel);
    let mut out = Nhwc::zeros(low.n, skip.h, skip.w, s.cout);
    let (ll, sl, ol) =
        (low.h * low.w * s.c_low, skip.h * skip.w * s.c_skip, skip.h * skip.w * s.cout);
    for n in 0..low.n {
        upconv_forward_image(
            Isa::detect(),
            s,
            &wts,
            low.h,
            low.w,
            &low.data[n * ll..][..ll],
            &skip.data[n * sl..][..sl],
            bias,
            &mut out.data[n * ol..][..ol],
            true,
        );
    }
    Ok(out)
}

/// Backward pass of [`upconv2d`] over a batch: adds the kernel and bias gradients and returns
/// the gradients of `low` and `skip`. `output` is the forward result (ReLU mask).
#[allow(clippy::too_many_arguments)]
pub fn upconv2d_backward(
    low: &Nhwc,
    skip: &Nhwc,
    kernel: &[f32],
    s: &UpConvSpec,
    output: &Nhwc,
    grad_out: &Nhwc,
    grad_kernel: &mut [f32],
    grad_bias: &mut [f32],
) -> Result<(Nhwc, Nhwc)> {
    check_up(s, low, skip, kernel, grad_bias.len())?;
    check_up(s, low, skip, grad_kernel, grad_bias.len())?;
    let expected = vec![skip.n, skip.h, skip.w, s.cout];
    for (what, t) in [("upconv output", output), ("upconv grad_out", grad_out)] {
        if vec![t.n, t.h, t.w, t.c] != expected
            || t.data.len() != expected.iter().product::<usize>()
        {
            return Err(NnError::Shape {
                what: what.into(),
                expected: expected.clone(),
                got: vec![t.n, t.h, t.w, t.c],
            });
        }
    }
    let isa = Isa::detect();
    let mut wts = UpConvWeights::default();
    wts.prepare(s, kernel);
    let mut masked = grad_out.data.clone();
    if s.relu {
        relu_mask(&output.data, &grad_out.data, &mut masked);
    }
    let mut gl = Nhwc::zeros(low.n, low.h, low.w, s.c_low);
    let mut gs = Nhwc::zeros(skip.n, skip.h, skip.w, s.c_skip);
    let mut scratch = UpConvScratch::default();
    let (ll, sl, ol) =
        (low.h * low.w * s.c_low, skip.h * skip.w * s.c_skip, skip.h * skip.w * s.cout);
    for n in 0..low.n {
        let g = &masked[n * ol..][..ol];
        let (lo, sk) = (&low.data[n * ll..][..ll], &skip.data[n * sl..][..sl]);
        upconv_weight_grad_image(
            isa,
            s,
            low.h,
            low.w,
            lo,
            sk,
            g,
            &mut scratch,
            grad_kernel,
            grad_bias,
        );
        upconv_input_grad_image(
            isa,
            s,
            &wts,
            low.h,
            low.w,
            g,
            Some(&mut gl.data[n * ll..][..ll]),
            Some(&mut gs.data[n * sl..][..sl]),
            [false, false],
            true,
        );
    }
    Ok((gl, gs))
}
