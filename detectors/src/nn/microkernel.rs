//! The two register-blocked inner loops every convolution here is built from.
//!
//! * [`conv_row`]: one output row of "sum over taps of input pixels times weight matrices",
//!   vectorised over output channels, `P` output pixels × `CB` channels held in registers.
//!   Dense convolutions, their input gradients, the fused upsample+convolution and its input
//!   gradient differ only in the taps they pass.
//! * [`wgrad_row`]: one row's contribution to a weight gradient, `IB` input channels × `CB`
//!   output channels held in registers, reducing over the pixels of the row in order.
//!
//! Both are generic over `FMA` (fused multiply-add) and `WIDE` (32 vector registers) and are
//! instantiated per instruction set by [`crate::nn::simd::dispatch`].

use super::simd::{dispatch, madd};

/// One input source of an output row. Output slot `q` reads input pixel `q * stride + off` of
/// `row` (`w_in` pixels of `cj` channels each, channels-last) and multiplies its channel
/// vector by the `cj × ldw` row-major matrix `w` (row `j` = input channel, column = output
/// channel). Pixels outside `0..w_in` are zero padding.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Tap<'a> {
    /// The input row, `w_in * cj` values.
    pub row: &'a [f32],
    /// Pixels in the input row.
    pub w_in: usize,
    /// Channels per input pixel.
    pub cj: usize,
    /// Input pixels advanced per output slot.
    pub stride: usize,
    /// Input pixel of slot 0.
    pub off: isize,
    /// Weight matrix, at least `cj * ldw` values.
    pub w: &'a [f32],
}

/// Where and how [`conv_row`] writes its results.
#[derive(Debug, Clone, Copy)]
pub(crate) struct RowOut<'a> {
    /// Output channels (= the weight matrices' leading dimension `ldw`).
    pub cout: usize,
    /// Output slots in the row.
    pub nq: usize,
    /// Output pixel of slot `q` is `q * ostride + ophase`.
    pub ostride: usize,
    /// See `ostride`.
    pub ophase: usize,
    /// Added first, per output channel.
    pub bias: Option<&'a [f32]>,
    /// Apply ReLU to the result.
    pub relu: bool,
    /// Add to the values already in the output instead of overwriting them.
    pub accumulate: bool,
}

/// Whether every slot of `q0..q0 + p` reads inside every tap's row.
#[inline(always)]
fn interior(taps: &[Tap], q0: usize, p: usize) -> bool {
    taps.iter().all(|t| {
        let first = (q0 * t.stride) as isize + t.off;
        let last = first + ((p - 1) * t.stride) as isize;
        first >= 0 && last < t.w_in as isize
    })
}

#[inline(always)]
fn block<const P: usize, const CB: usize, const FMA: bool, const CHECKED: bool>(
    taps: &[Tap],
    ldw: usize,
    q0: usize,
    o0: usize,
) -> [[f32; CB]; P] {
    let mut acc = [[0.0f32; CB]; P];
    for t in taps {
        debug_assert!(t.w.len() >= (t.cj - 1) * ldw + o0 + CB);
        let x0 = (q0 * t.stride) as isize + t.off;
        if CHECKED {
            for (p, accp) in acc.iter_mut().enumerate() {
                let x = x0 + (p * t.stride) as isize;
                if x < 0 || x >= t.w_in as isize {
                    continue;
                }
                let px = &t.row[x as usize * t.cj..][..t.cj];
                for (j, &a) in px.iter().enumerate() {
                    let wr = &t.w[j * ldw + o0..][..CB];
                    for c in 0..CB {
                        accp[c] = madd::<FMA>(a, wr[c], accp[c]);
                    }
                }
            }
        } else {
            let step = t.stride * t.cj;
            let base = x0 as usize * t.cj;
            assert!(base + (P - 1) * step + t.cj <= t.row.len());
            assert!(t.cj == 0 || (t.cj - 1) * ldw + o0 + CB <= t.w.len());
            // SAFETY: the asserts above bound every read: input index
            // `base + p * step + j < base + (P - 1) * step + cj <= row.len()` and weight index
            // `j * ldw + o0 + c < (cj - 1) * ldw + o0 + CB <= w.len()`.
            unsafe {
                let rp = t.row.as_ptr().add(base);
                let wp = t.w.as_ptr().add(o0);
                for j in 0..t.cj {
                    let wv: [f32; CB] = std::ptr::read_unaligned(wp.add(j * ldw).cast());
                    for (p, accp) in acc.iter_mut().enumerate() {
                        let a = *rp.add(p * step + j);
                        for c in 0..CB {
                            accp[c] = madd::<FMA>(a, wv[c], accp[c]);
                        }
                    }
                }
            }
        }
    }
    acc
}

#[inline(always)]
fn store<const P: usize, const CB: usize>(
    acc: &[[f32; CB]],
    q0: usize,
    o0: usize,
    o: &RowOut,
    out: &mut [f32],
) {
    for (p, accp) in acc.iter().enumerate().take(P) {
        let px = (q0 + p) * o.ostride + o.ophase;
        let dst = &mut out[px * o.cout + o0..][..CB];
        for c in 0..CB {
            let mut v = accp[c];
            if let Some(b) = o.bias {
                v += b[o0 + c];
            }
            if o.accumulate {
                v += dst[c];
            }
            dst[c] = if o.relu { v.max(0.0) } else { v };
        }
    }
}

#[inline(always)]
fn row_cb<const P: usize, const CB: usize, const FMA: bool>(
    taps: &[Tap],
    o: &RowOut,
    o0: usize,
    out: &mut [f32],
) {
    let mut q0 = 0;
    while q0 + P <= o.nq {
        let acc = if interior(taps, q0, P) {
            block::<P, CB, FMA, false>(taps, o.cout, q0, o0)
        } else {
            block::<P, CB, FMA, true>(taps, o.cout, q0, o0)
        };
        store::<P, CB>(&acc, q0, o0, o, out);
        q0 += P;
    }
    while q0 < o.nq {
        let acc = block::<1, CB, FMA, true>(taps, o.cout, q0, o0);
        store::<1, CB>(&acc, q0, o0, o, out);
        q0 += 1;
    }
}

/// The largest supported channel block that fits in `remaining`.
#[inline(always)]
pub(crate) fn channel_block(remaining: usize) -> usize {
    [32, 16, 8, 4, 1].into_iter().find(|&b| b <= remaining).unwrap_or(1)
}

#[inline(always)]
fn conv_row_generic<const FMA: bool, const WIDE: bool>(taps: &[Tap], o: &RowOut, out: &mut [f32]) {
    let mut o0 = 0;
    while o0 < o.cout {
        let cb = channel_block(o.cout - o0);
        match (cb, WIDE) {
            (32, true) => row_cb::<6, 32, FMA>(taps, o, o0, out),
            (16, true) => row_cb::<12, 16, FMA>(taps, o, o0, out),
            (8, true) => row_cb::<16, 8, FMA>(taps, o, o0, out),
            (4, true) => row_cb::<16, 4, FMA>(taps, o, o0, out),
            (32, false) => row_cb::<3, 32, FMA>(taps, o, o0, out),
            (16, false) => row_cb::<6, 16, FMA>(taps, o, o0, out),
            (8, false) => row_cb::<12, 8, FMA>(taps, o, o0, out),
            (4, false) => row_cb::<12, 4, FMA>(taps, o, o0, out),
            _ => row_cb::<8, 1, FMA>(taps, o, o0, out),
        }
        o0 += cb;
    }
}

dispatch! {
    /// Computes one output row: for every slot `q` and output channel `o`,
    /// `out[q * ostride + ophase][o] (+)= act(bias[o] + sum_taps sum_j in_t[q * s_t + off_t][j]
    /// * w_t[j][o])`. Slots are independent, so any split of rows over threads gives identical
    /// results.
    pub(crate) fn conv_row(taps: &[Tap], o: &RowOut, out: &mut [f32]) => conv_row_generic
}

/// One input/gradient row pair for [`wgrad_row`]: `dw[j][o] += sum_q in[q * stride + off][j]
/// * g[q * gstride + gphase][o]` over the slots `q` in `0..nq` whose input pixel exists.
#[derive(Debug, Clone, Copy)]
pub(crate) struct WgradRow<'a> {
    /// Input row, `w_in * cj` values.
    pub input: &'a [f32],
    /// Pixels in the input row.
    pub w_in: usize,
    /// Input channels.
    pub cj: usize,
    /// Input pixels per slot.
    pub stride: usize,
    /// Input pixel of slot 0.
    pub off: isize,
    /// Gradient row, channels-last with `cout` channels.
    pub g: &'a [f32],
    /// Output channels.
    pub cout: usize,
    /// Slots.
    pub nq: usize,
    /// Gradient pixel of slot `q` is `q * gstride + gphase`.
    pub gstride: usize,
    /// See `gstride`.
    pub gphase: usize,
}

#[inline(always)]
fn wgrad_block<const IB: usize, const CB: usize, const FMA: bool>(
    r: &WgradRow,
    qa: usize,
    qb: usize,
    j0: usize,
    o0: usize,
    dw: &mut [f32],
) {
    let mut acc = [[0.0f32; CB]; IB];
    if qb > qa {
        let last_in = ((qb - 1) * r.stride) as isize + r.off;
        let last_g = (qb - 1) * r.gstride + r.gphase;
        assert!(((qa * r.stride) as isize + r.off) >= 0);
        assert!((last_in as usize) * r.cj + j0 + IB <= r.input.len());
        assert!(last_g * r.cout + o0 + CB <= r.g.len());
        // SAFETY: indices grow with q; the asserts bound the largest input and gradient
        // index read (slot qb - 1) and the smallest input index is non-negative.
        unsafe {
            let ip = r.input.as_ptr();
            let gp = r.g.as_ptr();
            for q in qa..qb {
                let xi = ((q * r.stride) as isize + r.off) as usize;
                let gv: [f32; CB] = std::ptr::read_unaligned(
                    gp.add((q * r.gstride + r.gphase) * r.cout + o0).cast(),
                );
                let a = ip.add(xi * r.cj + j0);
                for (i, acci) in acc.iter_mut().enumerate() {
                    let ai = *a.add(i);
                    for c in 0..CB {
                        acci[c] = madd::<FMA>(ai, gv[c], acci[c]);
                    }
                }
            }
        }
    }
    for (i, acci) in acc.iter().enumerate() {
        let d = &mut dw[(j0 + i) * r.cout + o0..][..CB];
        for c in 0..CB {
            d[c] += acci[c];
        }
    }
}

#[inline(always)]
fn wgrad_row_generic<const FMA: bool, const WIDE: bool>(r: &WgradRow, dw: &mut [f32]) {
    // Slots whose input pixel q * stride + off lies in 0..w_in.
    let s = r.stride as isize;
    let qa = if r.off >= 0 { 0 } else { ((-r.off + s - 1) / s) as usize };
    let qb_in = if (r.w_in as isize) <= r.off {
        0
    } else {
        ((r.w_in as isize - r.off + s - 1) / s) as usize
    };
    let qb = qb_in.min(r.nq);
    let mut o0 = 0;
    while o0 < r.cout {
        let cb = [16, 8, 4, 1].into_iter().find(|&b| b <= r.cout - o0).unwrap_or(1);
        let mut j0 = 0;
        while j0 < r.cj {
            let ib = [8, 4, 1].into_iter().find(|&b| b <= r.cj - j0).unwrap_or(1);
            match (ib, cb) {
                (8, 16) => wgrad_block::<8, 16, FMA>(r, qa, qb, j0, o0, dw),
                (8, 8) => wgrad_block::<8, 8, FMA>(r, qa, qb, j0, o0, dw),
                (8, 4) => wgrad_block::<8, 4, FMA>(r, qa, qb, j0, o0, dw),
                (8, _) => wgrad_block::<8, 1, FMA>(r, qa, qb, j0, o0, dw),
                (4, 16) => wgrad_block::<4, 16, FMA>(r, qa, qb, j0, o0, dw),
                (4, 8) => wgrad_block::<4, 8, FMA>(r, qa, qb, j0, o0, dw),
                (4, 4) => wgrad_block::<4, 4, FMA>(r, qa, qb, j0, o0, dw),
                (4, _) => wgrad_block::<4, 1, FMA>(r, qa, qb, j0, o0, dw),
                (_, 16) => wgrad_block::<1, 16, FMA>(r, qa, qb, j0, o0, dw),
                (_, 8) => wgrad_block::<1, 8, FMA>(r, qa, qb, j0, o0, dw),
                (_, 4) => wgrad_block::<1, 4, FMA>(r, qa, qb, j0, o0, dw),
                _ => wgrad_block::<1, 1, FMA>(r, qa, qb, j0, o0, dw),
            }
            j0 += ib;
        }
        o0 += cb;
    }
}

dispatch! {
    /// Adds one row's contribution to a weight gradient `dw` (`cj × cout`, row-major), summing
    /// over slots in increasing order (deterministic).
    pub(crate) fn wgrad_row(r: &WgradRow, dw: &mut [f32]) => wgrad_row_generic
}
