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

use super::simd::dispatch;
use super::vector::{F1, S1, Vf};
#[cfg(target_arch = "x86_64")]
use super::vector::{X4, Y8, Z16};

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
    /// Start each sum from the value already in the output (a sum over earlier taps that
    /// stopped short of the bias, `accumulate` and ReLU) instead of `+0`: the taps of one
    /// output split into consecutive calls give the bits of one call over all of them.
    pub resume: bool,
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

/// Output channels of a block of `NV` vectors whose last vector holds `last` channels when
/// `TAIL` (a masked vector: the remainder of a layer's channels in the same pass), else all
/// `NV * LANES`.
#[inline(always)]
fn block_channels<V: Vf, const NV: usize, const TAIL: bool>(last: usize) -> usize {
    if TAIL { (NV - 1) * V::LANES + last } else { NV * V::LANES }
}

/// Vector `v` of a block's channels (weights, biases or old outputs): the last one of a
/// `TAIL` block is a masked load of `last` channels (the other lanes zero), so nothing past
/// the layer's channels is read.
///
/// # Safety
/// As [`Vf::load`] / [`Vf::load_n`].
#[inline(always)]
unsafe fn channels<V: Vf, const NV: usize, const TAIL: bool>(
    p: *const f32,
    v: usize,
    last: usize,
) -> V {
    // SAFETY: forwarded to the caller's guarantee.
    unsafe { if TAIL && v + 1 == NV { V::load_n(p, last) } else { V::load(p) } }
}

/// `P` output slots × `NV` vectors of output channels starting at `o0`, summed over the taps
/// from `init` ([`start`]) (the last vector holding `last` channels when `TAIL`, see
/// [`block_channels`]).
///
/// # Safety
/// Must run inside code compiled for `V`'s instruction set; `o0 + block_channels <= ldw`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
unsafe fn block<V: Vf, const P: usize, const NV: usize, const CHECKED: bool, const TAIL: bool>(
    taps: &[Tap],
    ldw: usize,
    q0: usize,
    o0: usize,
    last: usize,
    init: [[V; NV]; P],
) -> [[V; NV]; P] {
    // SAFETY: `V` matches the compiled instruction set (caller); reads are bounds-checked
    // below (asserts, or the per-slot test in the checked variant).
    unsafe {
        let mut acc = init;
        let cb = block_channels::<V, NV, TAIL>(last);
        for t in taps {
            assert!(t.cj == 0 || (t.cj - 1) * ldw + o0 + cb <= t.w.len());
            let wp = t.w.as_ptr().add(o0);
            let x0 = (q0 * t.stride) as isize + t.off;
            let step = t.stride * t.cj;
            if CHECKED {
                for (p, accp) in acc.iter_mut().enumerate() {
                    let x = x0 + (p * t.stride) as isize;
                    if x < 0 || x >= t.w_in as isize {
                        continue;
                    }
                    let px = &t.row[x as usize * t.cj..][..t.cj];
                    for (j, &a) in px.iter().enumerate() {
                        let av = V::splat(a);
                        for (v, accv) in accp.iter_mut().enumerate() {
                            let w =
                                channels::<V, NV, TAIL>(wp.add(j * ldw + v * V::LANES), v, last);
                            *accv = V::fma(av, w, *accv);
                        }
                    }
                }
            } else {
                let base = x0 as usize * t.cj;
                assert!(x0 >= 0 && base + (P - 1) * step + t.cj <= t.row.len());
                let rp = t.row.as_ptr().add(base);
                // A compile-time pixel step turns every input address into one base register
                // plus an immediate offset, so the P rows need no extra registers.
                let a = &mut acc;
                match step {
                    1 => inner::<V, P, NV, 1, TAIL>(rp, wp, t.cj, ldw, 1, last, a),
                    8 => inner::<V, P, NV, 8, TAIL>(rp, wp, t.cj, ldw, 8, last, a),
                    16 => inner::<V, P, NV, 16, TAIL>(rp, wp, t.cj, ldw, 16, last, a),
                    32 => inner::<V, P, NV, 32, TAIL>(rp, wp, t.cj, ldw, 32, last, a),
                    64 => inner::<V, P, NV, 64, TAIL>(rp, wp, t.cj, ldw, 64, last, a),
                    128 => inner::<V, P, NV, 128, TAIL>(rp, wp, t.cj, ldw, 128, last, a),
                    256 => inner::<V, P, NV, 256, TAIL>(rp, wp, t.cj, ldw, 256, last, a),
                    _ => inner::<V, P, NV, 0, TAIL>(rp, wp, t.cj, ldw, step, last, a),
                }
            }
        }
        acc
    }
}

/// The unchecked inner loop of [`block`] for one tap: `acc[p] += in[p * step + j] * w[j]`
/// over `j < cj`, with `step = STEP` when `STEP > 0`.
///
/// # Safety
/// As [`block`]; `rp` valid for `(P - 1) * step + cj` floats, `wp` for `(cj - 1) * ldw +`
/// [`block_channels`].
#[inline(always)]
#[allow(clippy::too_many_arguments)]
unsafe fn inner<V: Vf, const P: usize, const NV: usize, const STEP: usize, const TAIL: bool>(
    rp: *const f32,
    wp: *const f32,
    cj: usize,
    ldw: usize,
    step: usize,
    last: usize,
    acc: &mut [[V; NV]; P],
) {
    let step = if STEP > 0 { STEP } else { step };
    // SAFETY: forwarded to the caller's guarantee.
    unsafe {
        for j in 0..cj {
            let mut wv = [V::zero(); NV];
            for (v, w) in wv.iter_mut().enumerate() {
                *w = channels::<V, NV, TAIL>(wp.add(j * ldw + v * V::LANES), v, last);
            }
            for (p, accp) in acc.iter_mut().enumerate() {
                let av = V::splat(*rp.add(p * step + j));
                for (accv, &w) in accp.iter_mut().zip(&wv) {
                    *accv = V::fma(av, w, *accv);
                }
            }
        }
    }
}

/// Floats a staged block may copy per tap (`P * cj`): 16 KiB of stack.
const STAGE: usize = 4096;

/// [`block`] for slots whose input may lie outside a tap's row: each tap's `P` input pixels
/// are first copied into a contiguous stage, with zeros for pixels outside the row and for
/// slots at or past `nq`, and the unchecked inner loop runs on the stage. The taps and their
/// order are those of the unchecked block, and the accumulators start at `+0` or at a resumed
/// sum that began at `+0` ([`start`]), so they are never `-0`: adding the zero pixels' products
/// (`±0` for finite weights) leaves every sum's bits unchanged, so each slot gets exactly the
/// value the bounds-checked loop gives.
///
/// # Safety
/// As [`block`]; every tap has `P * cj <= STAGE`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
unsafe fn block_staged<V: Vf, const P: usize, const NV: usize, const TAIL: bool>(
    taps: &[Tap],
    ldw: usize,
    q0: usize,
    nq: usize,
    o0: usize,
    last: usize,
    init: [[V; NV]; P],
) -> [[V; NV]; P] {
    let mut stage = [std::mem::MaybeUninit::<f32>::uninit(); STAGE];
    // SAFETY: `V` matches the compiled instruction set (caller); the stage is fully written
    // (P * cj floats) before the inner loop reads it, and the weight bound is asserted.
    unsafe {
        let mut acc = init;
        let cb = block_channels::<V, NV, TAIL>(last);
        for t in taps {
            assert!(P * t.cj <= STAGE);
            assert!(t.cj == 0 || (t.cj - 1) * ldw + o0 + cb <= t.w.len());
            let (st, a) = (&mut stage, &mut acc);
            match t.cj {
                1 => staged_tap::<V, P, NV, 1, TAIL>(t, q0, nq, ldw, o0, last, st, a),
                8 => staged_tap::<V, P, NV, 8, TAIL>(t, q0, nq, ldw, o0, last, st, a),
                16 => staged_tap::<V, P, NV, 16, TAIL>(t, q0, nq, ldw, o0, last, st, a),
                32 => staged_tap::<V, P, NV, 32, TAIL>(t, q0, nq, ldw, o0, last, st, a),
                64 => staged_tap::<V, P, NV, 64, TAIL>(t, q0, nq, ldw, o0, last, st, a),
                128 => staged_tap::<V, P, NV, 128, TAIL>(t, q0, nq, ldw, o0, last, st, a),
                256 => staged_tap::<V, P, NV, 256, TAIL>(t, q0, nq, ldw, o0, last, st, a),
                _ => staged_tap::<V, P, NV, 0, TAIL>(t, q0, nq, ldw, o0, last, st, a),
            }
        }
        acc
    }
}

/// One tap of [`block_staged`]: stages its `P` pixels (`CJ` channels each, or `t.cj` when
/// `CJ == 0`; fixed-size copies inline) and accumulates them.
///
/// # Safety
/// As [`block_staged`], with the asserts it makes.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
unsafe fn staged_tap<V: Vf, const P: usize, const NV: usize, const CJ: usize, const TAIL: bool>(
    t: &Tap,
    q0: usize,
    nq: usize,
    ldw: usize,
    o0: usize,
    last: usize,
    stage: &mut [std::mem::MaybeUninit<f32>; STAGE],
    acc: &mut [[V; NV]; P],
) {
    let cj = if CJ > 0 { CJ } else { t.cj };
    // SAFETY: P * cj <= STAGE (asserted by the caller), so every write is inside the stage,
    // and all P * cj floats are written before `inner` reads them.
    unsafe {
        for p in 0..P {
            let dst = stage.as_mut_ptr().add(p * cj).cast::<f32>();
            let x = ((q0 + p) * t.stride) as isize + t.off;
            if q0 + p < nq && x >= 0 && x < t.w_in as isize {
                let src = &t.row[x as usize * cj..][..cj];
                if CJ > 0 {
                    for (c, &v) in src.iter().enumerate() {
                        *dst.add(c) = v;
                    }
                } else {
                    std::ptr::copy_nonoverlapping(src.as_ptr(), dst, cj);
                }
            } else {
                for c in 0..cj {
                    *dst.add(c) = 0.0;
                }
            }
        }
        let sp = stage.as_ptr().cast::<f32>();
        inner::<V, P, NV, CJ, TAIL>(sp, t.w.as_ptr().add(o0), cj, ldw, cj, last, acc);
    }
}

/// Stores slots `from..to` of a block whose slot 0 is output slot `q0` (of a `TAIL` block's
/// last vector, only its `last` channels: bias, old values and stores are masked).
///
/// # Safety
/// As [`block`].
#[inline(always)]
#[allow(clippy::too_many_arguments)]
unsafe fn store<V: Vf, const P: usize, const NV: usize, const TAIL: bool>(
    acc: &[[V; NV]; P],
    q0: usize,
    from: usize,
    to: usize,
    o0: usize,
    last: usize,
    o: &RowOut,
    out: &mut [f32],
) {
    let cb = block_channels::<V, NV, TAIL>(last);
    assert!(from < to && to <= P);
    let last_px = (q0 + to - 1) * o.ostride + o.ophase;
    assert!(last_px * o.cout + o0 + cb <= out.len());
    if let Some(b) = o.bias {
        assert!(o0 + cb <= b.len());
    }
    // SAFETY: the asserts bound every output and bias index (pixels grow with p).
    unsafe {
        for (p, accp) in acc.iter().enumerate().take(to).skip(from) {
            let dst = out.as_mut_ptr().add(((q0 + p) * o.ostride + o.ophase) * o.cout + o0);
            for (v, &a) in accp.iter().enumerate() {
                let mut x = a;
                if let Some(b) = o.bias {
                    x = V::add(
                        x,
                        channels::<V, NV, TAIL>(b.as_ptr().add(o0 + v * V::LANES), v, last),
                    );
                }
                if o.accumulate {
                    x = V::add(x, channels::<V, NV, TAIL>(dst.add(v * V::LANES), v, last));
                }
                if o.relu {
                    x = V::relu(x);
                }
                if TAIL && v + 1 == NV {
                    x.store_n(dst.add(v * V::LANES), last);
                } else {
                    x.store(dst.add(v * V::LANES));
                }
            }
        }
    }
}

/// The accumulators a block of slots `q0 ..` starts from: `+0`, or with [`RowOut::resume`] the
/// partial sums already in `out` for its first `valid` slots (`+0` for the rest). A partial sum
/// began at `+0`, so it is never `-0` either, which [`block_staged`] relies on.
///
/// # Safety
/// As [`block`].
#[inline(always)]
unsafe fn start<V: Vf, const P: usize, const NV: usize, const TAIL: bool>(
    o: &RowOut,
    out: &[f32],
    q0: usize,
    valid: usize,
    o0: usize,
    last: usize,
) -> [[V; NV]; P] {
    // SAFETY: `V` matches the compiled instruction set (caller); reads bounds-asserted.
    unsafe {
        let mut acc = [[V::zero(); NV]; P];
        if o.resume {
            let cb = block_channels::<V, NV, TAIL>(last);
            for (p, accp) in acc.iter_mut().enumerate().take(valid) {
                let at = ((q0 + p) * o.ostride + o.ophase) * o.cout + o0;
                assert!(at + cb <= out.len());
                let src = out.as_ptr().add(at);
                for (v, a) in accp.iter_mut().enumerate() {
                    *a = channels::<V, NV, TAIL>(src.add(v * V::LANES), v, last);
                }
            }
        }
        acc
    }
}

/// The block of slots `q0 .. q0 + P` (all inside the row): unchecked if every input lies
/// inside the taps' rows, else staged (or bounds-checked where a tap is too wide to stage).
/// A function, not a closure: closures do not inherit the caller's target features.
///
/// # Safety
/// As [`block`].
#[inline(always)]
#[allow(clippy::too_many_arguments)]
unsafe fn full_block<V: Vf, const P: usize, const NV: usize, const TAIL: bool>(
    taps: &[Tap],
    o: &RowOut,
    q0: usize,
    o0: usize,
    last: usize,
    stageable: bool,
    out: &[f32],
) -> [[V; NV]; P] {
    // SAFETY: forwarded to the caller's guarantee; staging only where every tap fits.
    unsafe {
        let init = start::<V, P, NV, TAIL>(o, out, q0, P, o0, last);
        if interior(taps, q0, P) {
            block::<V, P, NV, false, TAIL>(taps, o.cout, q0, o0, last, init)
        } else if stageable {
            block_staged::<V, P, NV, TAIL>(taps, o.cout, q0, o.nq, o0, last, init)
        } else {
            block::<V, P, NV, true, TAIL>(taps, o.cout, q0, o0, last, init)
        }
    }
}

/// Every slot of one output row for channels `o0 .. o0 + NV * LANES`, in blocks of `P` slots.
/// Blocks whose inputs all lie inside the taps' rows run the unchecked loop; border blocks run
/// on a zero-padded stage ([`block_staged`]). A row whose length is not a multiple of `P` ends
/// with a block that overlaps the previous one and stores only its new slots (or, for rows
/// shorter than `P`, one staged block storing the row's slots). Every slot's sum runs over the
/// same taps in the same order whichever block computes it, so the results do not depend on
/// the blocking.
///
/// # Safety
/// Must run inside code compiled for `V`'s instruction set.
#[inline(always)]
unsafe fn row_cb<V: Vf, const P: usize, const NV: usize, const TAIL: bool>(
    taps: &[Tap],
    o: &RowOut,
    o0: usize,
    last: usize,
    out: &mut [f32],
) {
    // SAFETY: forwarded to the caller's guarantee; staging only where every tap fits.
    unsafe {
        let nq = o.nq;
        let stageable = taps.iter().all(|t| P * t.cj <= STAGE);
        let mut q0 = 0;
        while q0 + P <= nq {
            store::<V, P, NV, TAIL>(
                &full_block::<V, P, NV, TAIL>(taps, o, q0, o0, last, stageable, out),
                q0,
                0,
                P,
                o0,
                last,
                o,
                out,
            );
            q0 += P;
        }
        if q0 == nq {
            return;
        }
        if nq >= P {
            let q1 = nq - P;
            store::<V, P, NV, TAIL>(
                &full_block::<V, P, NV, TAIL>(taps, o, q1, o0, last, stageable, out),
                q1,
                q0 - q1,
                P,
                o0,
                last,
                o,
                out,
            );
        } else if stageable {
            let init = start::<V, P, NV, TAIL>(o, out, q0, nq - q0, o0, last);
            let acc = block_staged::<V, P, NV, TAIL>(taps, o.cout, q0, nq, o0, last, init);
            store::<V, P, NV, TAIL>(&acc, q0, 0, nq - q0, o0, last, o, out);
        } else {
            while q0 < nq {
                let init = start::<V, 1, NV, TAIL>(o, out, q0, 1, o0, last);
                let acc = block::<V, 1, NV, true, TAIL>(taps, o.cout, q0, o0, last, init);
                store::<V, 1, NV, TAIL>(&acc, q0, 0, 1, o0, last, o, out);
                q0 += 1;
            }
        }
    }
}

/// The largest supported channel block that fits in `remaining`.
#[inline(always)]
pub(crate) fn channel_block(remaining: usize) -> usize {
    [32, 16, 8, 4, 1].into_iter().find(|&b| b <= remaining).unwrap_or(1)
}

/// The channel block of the AVX-512 kernels: as [`channel_block`], but a remainder that is
/// not 16, 8, 4 or 1 channels runs in one pass whose last vector is masked (33-47 channels as
/// three vectors, 17-31 as two, 2-15 as one). A 40-channel layer is then one pass over its
/// taps instead of a 32-channel pass and an 8-channel one of 16-slot blocks (which, on the
/// short runs of a sparse layer, mostly compute padding slots), and a 2-unit layer one pass
/// instead of two scalar ones.
#[inline(always)]
pub(crate) fn wide_channel_block(remaining: usize) -> usize {
    match remaining {
        33..=47 | 17..=31 | 2..=3 | 5..=7 | 9..=15 => remaining,
        r if r >= 32 => 32,
        r => channel_block(r),
    }
}

/// The channel block of the AVX2 kernels (16 vector registers): as [`channel_block`], but 40
/// channels run in one pass, as five vectors of two slots. The 40-channel patch layers were a
/// 32-channel pass of 3-slot blocks and an 8-channel one of 12-slot blocks, which on the
/// short runs of a sparse layer mostly computed padding slots. (A 24-channel arm, three vectors
/// of four slots, served no layer of the project's nets and was dropped.)
/// (Passes with a masked last vector, as on AVX-512, were tried for the other remainders with
/// AVX's masked loads and stores: the classifier, with its 25-channel layer and 2-unit head,
/// took 1.06-1.52 times as long on a Zen 1, medians of 5 interleaved rounds.)
#[inline(always)]
pub(crate) fn avx2_channel_block(remaining: usize) -> usize {
    match remaining {
        40 => remaining,
        r => channel_block(r),
    }
}

#[inline(always)]
fn conv_row_generic<const FMA: bool, const WIDE: bool>(taps: &[Tap], o: &RowOut, out: &mut [f32]) {
    let mut o0 = 0;
    while o0 < o.cout {
        let r = o.cout - o0;
        let cb = match (FMA, WIDE) {
            (true, true) => wide_channel_block(r),
            (true, false) => avx2_channel_block(r),
            _ => channel_block(r),
        };
        // SAFETY: the dispatcher compiled this instance for AVX-512 (FMA && WIDE), AVX2+FMA
        // (FMA) or the baseline (neither), and only the matching vector types are used.
        unsafe {
            #[cfg(target_arch = "x86_64")]
            match (cb, FMA, WIDE) {
                (32, true, true) => row_cb::<Z16, 6, 2, false>(taps, o, o0, 16, out),
                (33..=47, true, true) => row_cb::<Z16, 6, 3, true>(taps, o, o0, cb - 32, out),
                (17..=31, true, true) => row_cb::<Z16, 6, 2, true>(taps, o, o0, cb - 16, out),
                (16, true, true) => row_cb::<Z16, 12, 1, false>(taps, o, o0, 16, out),
                (8, true, true) => row_cb::<Y8, 16, 1, false>(taps, o, o0, 8, out),
                (4, true, true) => row_cb::<X4, 16, 1, false>(taps, o, o0, 4, out),
                (2..=15, true, true) => row_cb::<Z16, 8, 1, true>(taps, o, o0, cb, out),
                (40, true, false) => row_cb::<Y8, 2, 5, false>(taps, o, o0, 8, out),
                (32, true, false) => row_cb::<Y8, 3, 4, false>(taps, o, o0, 8, out),
                (16, true, false) => row_cb::<Y8, 6, 2, false>(taps, o, o0, 8, out),
                (8, true, false) => row_cb::<Y8, 12, 1, false>(taps, o, o0, 8, out),
                (4, true, false) => row_cb::<X4, 12, 1, false>(taps, o, o0, 4, out),
                (_, true, _) => row_cb::<F1, 8, 1, false>(taps, o, o0, 1, out),
                (32, false, _) => row_cb::<S1, 4, 32, false>(taps, o, o0, 1, out),
                (16, false, _) => row_cb::<S1, 4, 16, false>(taps, o, o0, 1, out),
                (8, false, _) => row_cb::<S1, 4, 8, false>(taps, o, o0, 1, out),
                (4, false, _) => row_cb::<S1, 4, 4, false>(taps, o, o0, 1, out),
                _ => row_cb::<S1, 4, 1, false>(taps, o, o0, 1, out),
            }
            #[cfg(not(target_arch = "x86_64"))]
            match cb {
                32 => row_cb::<S1, 4, 32, false>(taps, o, o0, 1, out),
                16 => row_cb::<S1, 4, 16, false>(taps, o, o0, 1, out),
                8 => row_cb::<S1, 4, 8, false>(taps, o, o0, 1, out),
                4 => row_cb::<S1, 4, 4, false>(taps, o, o0, 1, out),
                _ => row_cb::<S1, 4, 1, false>(taps, o, o0, 1, out),
            }
        }
        o0 += cb;
    }
}

dispatch! {
    /// Computes one output row: for every slot `q` and output channel `o`,
    /// `out[q * ostride + ophase][o] (+)= act(bias[o] + sum_taps sum_j in_t[q * s_t + off_t][j]
    /// * w_t[j][o])`, the sum starting from the output's value with [`RowOut::resume`]. Slots are independent, so any split of rows over threads gives identical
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

impl<'a> WgradRow<'a> {
    /// A row with one input pixel per slot and gradient pixel `q` for slot `q` (every layer
    /// but the strided ones): slot `q` reads input pixel `q + off`.
    pub fn stride_one(
        input: &'a [f32],
        w_in: usize,
        cj: usize,
        off: isize,
        g: &'a [f32],
        cout: usize,
        nq: usize,
    ) -> Self {
        Self { input, w_in, cj, stride: 1, off, g, cout, nq, gstride: 1, gphase: 0 }
    }
}

/// # Safety
/// Must run inside code compiled for `V`'s instruction set.
#[inline(always)]
unsafe fn wgrad_block<V: Vf, const IB: usize, const NV: usize>(
    r: &WgradRow,
    qa: usize,
    qb: usize,
    j0: usize,
    o0: usize,
    dw: &mut [f32],
) {
    let cb = NV * V::LANES;
    assert!((j0 + IB - 1) * r.cout + o0 + cb <= dw.len());
    // SAFETY: indices grow with q; the asserts bound the largest input and gradient index read
    // (slot qb - 1), the smallest input index is non-negative, and `dw` covers the block.
    unsafe {
        let mut acc = [[V::zero(); NV]; IB];
        if qb > qa {
            let last_in = ((qb - 1) * r.stride) as isize + r.off;
            let last_g = (qb - 1) * r.gstride + r.gphase;
            assert!(((qa * r.stride) as isize + r.off) >= 0);
            assert!((last_in as usize) * r.cj + j0 + IB <= r.input.len());
            assert!(last_g * r.cout + o0 + cb <= r.g.len());
            let ip = r.input.as_ptr();
            let gp = r.g.as_ptr();
            for q in qa..qb {
                let xi = ((q * r.stride) as isize + r.off) as usize;
                let g = gp.add((q * r.gstride + r.gphase) * r.cout + o0);
                let mut gv = [V::zero(); NV];
                for (v, x) in gv.iter_mut().enumerate() {
                    *x = V::load(g.add(v * V::LANES));
                }
                let a = ip.add(xi * r.cj + j0);
                for (i, acci) in acc.iter_mut().enumerate() {
                    let av = V::splat(*a.add(i));
                    for (accv, &x) in acci.iter_mut().zip(&gv) {
                        *accv = V::fma(av, x, *accv);
                    }
                }
            }
        }
        for (i, acci) in acc.iter().enumerate() {
            let d = dw.as_mut_ptr().add((j0 + i) * r.cout + o0);
            for (v, &a) in acci.iter().enumerate() {
                V::add(a, V::load(d.add(v * V::LANES))).store(d.add(v * V::LANES));
            }
        }
    }
}

macro_rules! wgrad_ib {
    ($v:ty, $nv:expr, $ib:expr, $r:expr, $qa:expr, $qb:expr, $j0:expr, $o0:expr, $dw:expr) => {
        match $ib {
            8 => wgrad_block::<$v, 8, $nv>($r, $qa, $qb, $j0, $o0, $dw),
            4 => wgrad_block::<$v, 4, $nv>($r, $qa, $qb, $j0, $o0, $dw),
            _ => wgrad_block::<$v, 1, $nv>($r, $qa, $qb, $j0, $o0, $dw),
        }
    };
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
    let (qa, qb) = (qa, qb_in.min(r.nq));
    let mut o0 = 0;
    while o0 < r.cout {
        let cb = [16, 8, 4, 1].into_iter().find(|&b| b <= r.cout - o0).unwrap_or(1);
        let mut j0 = 0;
        while j0 < r.cj {
            let ib = [8, 4, 1].into_iter().find(|&b| b <= r.cj - j0).unwrap_or(1);
            // SAFETY: as in `conv_row_generic`, only vector types of the compiled instruction
            // set are used.
            unsafe {
                #[cfg(target_arch = "x86_64")]
                match (cb, FMA, WIDE) {
                    (16, true, true) => wgrad_ib!(Z16, 1, ib, r, qa, qb, j0, o0, dw),
                    (16, true, false) => wgrad_ib!(Y8, 2, ib, r, qa, qb, j0, o0, dw),
                    (8, true, _) => wgrad_ib!(Y8, 1, ib, r, qa, qb, j0, o0, dw),
                    (4, true, _) => wgrad_ib!(X4, 1, ib, r, qa, qb, j0, o0, dw),
                    (_, true, _) => wgrad_ib!(F1, 1, ib, r, qa, qb, j0, o0, dw),
                    (16, false, _) => wgrad_ib!(S1, 16, ib, r, qa, qb, j0, o0, dw),
                    (8, false, _) => wgrad_ib!(S1, 8, ib, r, qa, qb, j0, o0, dw),
                    (4, false, _) => wgrad_ib!(S1, 4, ib, r, qa, qb, j0, o0, dw),
                    _ => wgrad_ib!(S1, 1, ib, r, qa, qb, j0, o0, dw),
                }
                #[cfg(not(target_arch = "x86_64"))]
                match cb {
                    16 => wgrad_ib!(S1, 16, ib, r, qa, qb, j0, o0, dw),
                    8 => wgrad_ib!(S1, 8, ib, r, qa, qb, j0, o0, dw),
                    4 => wgrad_ib!(S1, 4, ib, r, qa, qb, j0, o0, dw),
                    _ => wgrad_ib!(S1, 1, ib, r, qa, qb, j0, o0, dw),
                }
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::simd::Isa;
    use crate::nn::tests::util::rand_vec;

    /// Slot `q`, channel `o` of [`conv_row`] computed one product at a time, taps and input
    /// channels in order, pixels outside a row skipped (no padding products at all).
    fn naive(taps: &[Tap], o: &RowOut, fused: bool, old: &[f32], q: usize, ch: usize) -> f32 {
        let at = (q * o.ostride + o.ophase) * o.cout + ch;
        let mut acc = if o.resume { old[at] } else { 0.0f32 };
        for t in taps {
            let x = (q * t.stride) as isize + t.off;
            if x < 0 || x >= t.w_in as isize {
                continue;
            }
            for j in 0..t.cj {
                let (a, w) = (t.row[x as usize * t.cj + j], t.w[j * o.cout + ch]);
                acc = if fused { a.mul_add(w, acc) } else { a * w + acc };
            }
        }
        let mut v = acc;
        if let Some(b) = o.bias {
            v += b[ch];
        }
        if o.accumulate {
            v += old[(q * o.ostride + o.ophase) * o.cout + ch];
        }
        if o.relu { v.max(0.0) } else { v }
    }

    /// Every row length (shorter than, equal to and longer than each register block, so full,
    /// overlapping-tail and short staged blocks all run), strides, offsets reaching past both
    /// ends, channel counts (with and without a masked last vector) and output modes: the bits
    /// of the one-product-at-a-time sum, and nothing written past a pixel's channels.
    #[test]
    fn conv_row_blocking_matches_the_naive_sum_bit_for_bit() {
        let mut seed = 0;
        for isa in [Isa::Avx512, Isa::Avx2, Isa::Scalar] {
            let fused = isa.supported() != Isa::Scalar;
            // With AVX-512, 40, 47, 33, 25, 17, 13, 9 and 2 channels (and 50's last 18) run
            // with a masked last vector; with AVX2, 40 as one pass of five vectors (24 as a
            // 16-channel pass and an 8-channel one).
            let shapes = [
                (8, 1),
                (8, 8),
                (16, 8),
                (32, 16),
                (40, 3),
                (1, 8),
                (4, 16),
                (40, 40),
                (47, 5),
                (33, 2),
                (25, 3),
                (17, 4),
                (13, 3),
                (9, 8),
                (2, 8),
                (50, 3),
                (24, 4),
                (20, 3),
                (38, 2),
                (6, 5),
            ];
            for (cout, cj) in shapes {
                for nq in [1, 3, 7, 12, 13, 16, 17, 25, 40] {
                    for (stride, offs) in [(1, [-1isize, 0, 1]), (4, [-1, 2, 4]), (2, [-3, 0, 5])] {
                        seed += 1;
                        let w_in = nq * stride + 1;
                        let rows: Vec<Vec<f32>> =
                            (0..3).map(|i| rand_vec(w_in * cj, seed * 10 + i)).collect();
                        let ws: Vec<Vec<f32>> =
                            (0..3).map(|i| rand_vec(cj * cout, seed * 10 + 5 + i)).collect();
                        let taps: Vec<Tap> = (0..3)
                            .map(|i| Tap {
                                row: &rows[i],
                                w_in,
                                cj,
                                stride,
                                off: offs[i],
                                w: &ws[i],
                            })
                            .collect();
                        let bias = rand_vec(cout, seed * 10 + 9);
                        for (relu, accumulate, resume) in
                            [(true, false, false), (false, true, false), (true, false, true)]
                        {
                            let o = RowOut {
                                cout,
                                nq,
                                ostride: 2,
                                ophase: 1,
                                bias: Some(&bias),
                                relu,
                                accumulate,
                                resume,
                            };
                            let old = rand_vec((2 * nq + 1) * cout, seed);
                            let mut out = old.clone();
                            conv_row(isa, &taps, &o, &mut out);
                            for q in 0..nq {
                                for ch in 0..cout {
                                    let want = naive(&taps, &o, fused, &old, q, ch);
                                    let got = out[(2 * q + 1) * cout + ch];
                                    assert_eq!(
                                        got.to_bits(),
                                        want.to_bits(),
                                        "{isa:?} cout {cout} cj {cj} nq {nq} stride {stride} q {q} o {ch}"
                                    );
                                }
                            }
                            // Pixels between the slots (phase 0) are untouched.
                            for q in 0..=nq {
                                let px = &out[2 * q * cout..][..cout];
                                assert_eq!(px, &old[2 * q * cout..][..cout]);
                            }
                        }
                    }
                }
            }
        }
    }
}
