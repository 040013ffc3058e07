//! 3×3 `same` convolutions to 8 output channels, vectorised over x instead of over channels.
//!
//! The U-Net's full-resolution layers (256² with 8 channels) are the bulk of its arithmetic.
//! Channels-last with 8 channels fills only a 256-bit register per pixel, and every
//! multiply-add then needs its own broadcast load: on this CPU that pattern peaks near 40
//! GFLOP/s a core. Here the three source rows of an output row are first copied channel by
//! channel ("planar", zero-padded by one pixel on each side), so one 512-bit register holds 16
//! consecutive pixels of one channel and one broadcast weight feeds 3 such registers: about
//! 100 GFLOP/s a core in isolation. The output is written back channels-last, so nothing
//! outside this file sees the layout.
//!
//! Three users: the dense convolutions (`conv2d_1`, `conv2d_2`, `conv2d_18` and their sparse
//! spans), their input gradients (a convolution of the output gradient with the transposed,
//! flipped kernel), and the fused decoder convolution `conv2d_17` ([`upconv_c8_row`]), whose
//! upsampled channels use per-lane weights for the four phases of a ×4 cell.
//!
//! Every output value is the same sequence of fused multiply-adds as in
//! [`crate::nn::microkernel`]'s channels-last block, in the same order (kernel rows, kernel
//! columns, input channels), starting from `+0`; zero padding adds `±0` products, which leave
//! a sum that is never `-0` unchanged. The bias add, accumulation and ReLU are the same
//! operations in the same order. So the results are bit-identical to the general path's
//! (checked against it by the tests below, and by the golden digests).

use std::cell::RefCell;

use super::conv::{Conv2dSpec, Geom, Padding};
use super::simd::Isa;

/// Pixels per vector.
const L: usize = 16;
/// Output channels.
const CO: usize = 8;

thread_local! {
    /// Planar copies of the three input rows of the current output row.
    static ROWS: RefCell<Vec<f32>> = const { RefCell::new(Vec::new()) };
}

/// Whether [`conv3x3_c8_span`] computes `s` with `isa`: a 3×3 `same` convolution to 8
/// channels from 1, 8 or 16, on a CPU with AVX-512, over rows wide enough to fill vectors.
pub(crate) fn applies(isa: Isa, s: &Conv2dSpec, g: Geom) -> bool {
    isa.supported() == Isa::Avx512
        && s.kh == 3
        && s.kw == 3
        && s.padding == Padding::Same
        && s.cout == CO
        && matches!(s.cin, 1 | 8 | 16)
        && g.w >= L
        && g.ho == g.h
        && g.wo == g.w
}

/// Whether [`conv3x3_c8_grad_span`] computes the input gradient of `s` with `isa`: `s` is a
/// 3×3 `same` convolution from 8 channels to 1, 8 or 16, on a CPU with AVX-512.
pub(crate) fn grad_applies(isa: Isa, s: &Conv2dSpec, g: Geom) -> bool {
    let t = Conv2dSpec { cin: s.cout, cout: s.cin, ..*s };
    applies(isa, &t, g)
}

/// One planar 3×3 convolution row: `kernel` holds 9 matrices `[cin][8]`; tap `t = 3 dy + dx`
/// reads source row `yo + dy - 1` and column `x + dx - 1`, or, `flipped`, row `yo + 1 - dy`
/// and column `x + 1 - dx` (the input gradient of a convolution, with its transposed
/// kernel). Taps run in `t` order, as in the channels-last path.
struct PlanarConv<'a> {
    cin: usize,
    kernel: &'a [f32],
    flipped: bool,
    bias: Option<&'a [f32]>,
    relu: bool,
    accumulate: bool,
}

/// Output pixels `xa .. xa + out.len() / 8` of output row `yo`, channels-last into `out`,
/// bias and ReLU as `s` says. Only call where [`applies`] holds.
#[allow(clippy::too_many_arguments)]
pub(crate) fn conv3x3_c8_span(
    s: &Conv2dSpec,
    g: Geom,
    input: &[f32],
    kernel: &[f32],
    bias: &[f32],
    yo: usize,
    xa: usize,
    out: &mut [f32],
) {
    assert!(applies(Isa::detect(), s, g), "planar kernel called for an unsupported layer");
    let c = PlanarConv {
        cin: s.cin,
        kernel,
        flipped: false,
        bias: Some(bias),
        relu: s.relu,
        accumulate: false,
    };
    run(&c, g, input, yo, xa, out);
}

/// Output rows per band of [`conv3x3_c8_rows`]: each band copies its `ROWS_PER_BAND + 2`
/// source rows once (a single-row call copies 3 per output row).
pub(crate) const ROWS_PER_BAND: usize = 8;

/// Whole output rows `y0 ..` (as many as `out` holds, channels-last) of the convolution `s`
/// (`grad`: of its input gradient, from the ReLU-masked output gradient and the transposed
/// kernel `[3][3][cout][cin]`, written or added per `accumulate`), keeping the three source rows of the current output row as a
/// ring of planes. Only call where [`applies`] (or, `grad`, [`grad_applies`]) holds.
#[allow(clippy::too_many_arguments)]
pub(crate) fn conv3x3_c8_rows(
    s: &Conv2dSpec,
    g: Geom,
    input: &[f32],
    kernel: &[f32],
    bias: Option<&[f32]>,
    grad: bool,
    accumulate: bool,
    y0: usize,
    out: &mut [f32],
) {
    let ok = if grad { grad_applies(Isa::detect(), s, g) } else { applies(Isa::detect(), s, g) };
    assert!(ok, "planar kernel called for an unsupported layer");
    let c = PlanarConv {
        cin: if grad { s.cout } else { s.cin },
        kernel,
        flipped: grad,
        bias: if grad { None } else { bias },
        relu: !grad && s.relu,
        accumulate,
    };
    assert!(out.len().is_multiple_of(g.w * CO) && y0 + out.len() / (g.w * CO) <= g.h);
    assert!(c.kernel.len() >= 9 * c.cin * CO && c.bias.is_none_or(|b| b.len() >= CO));
    assert!(input.len() >= g.h * g.w * c.cin);
    ROWS.with_borrow_mut(|rows| {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: checked above that the CPU has AVX-512 (and FMA).
        unsafe {
            match c.cin {
                1 => band_avx512::<1>(&c, g, input, y0, out, rows),
                8 => band_avx512::<8>(&c, g, input, y0, out, rows),
                _ => band_avx512::<16>(&c, g, input, y0, out, rows),
            }
        }
    });
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512vl,avx2,fma")]
fn band_avx512<const CIN: usize>(
    c: &PlanarConv,
    g: Geom,
    input: &[f32],
    y0: usize,
    out: &mut [f32],
    rows: &mut Vec<f32>,
) {
    let n = g.w;
    let nv = n.div_ceil(L);
    let pw = nv * L + 2;
    let plane = CIN * pw;
    if rows.len() < 3 * plane {
        rows.resize(3 * plane, 0.0);
    }
    // slot[r]: the plane holding source row yo - 1 + r of the current output row yo.
    let (mut slot, mut valid) = ([0usize, 1, 2], [false; 3]);
    for (k, orow) in out.chunks_exact_mut(n * CO).enumerate() {
        let yo = y0 + k;
        if k == 0 {
            for r in 0..3 {
                let dst = &mut rows[r * plane..][..plane];
                valid[r] = fill_plane::<CIN>(g, input, (yo + r).checked_sub(1), 0, pw, dst);
            }
        } else {
            slot = [slot[1], slot[2], slot[0]];
            let dst = &mut rows[slot[2] * plane..][..plane];
            valid = [valid[1], valid[2], fill_plane::<CIN>(g, input, Some(yo + 1), 0, pw, dst)];
        }
        let (taps, nt) = taps_of::<CIN>(&valid, &slot, plane, c.flipped);
        // SAFETY: compiled for AVX-512; the planes are whole rows of `pw` floats.
        unsafe { planes_to_row::<CIN>(c, rows, pw, &taps[..nt], n, orow) };
    }
}

/// One output row of `n` pixels from the planes in `rows` (`pw` floats a plane row) over
/// `taps`: groups of up to 3 vectors of pixels, then bias, ReLU and the channels-last store.
///
/// # Safety
/// AVX-512 code; every tap's planes are readable for `nv * L` floats from its offset (as
/// [`group`] needs), and the kernel and bias of `c` are as long as [`run`] asserts.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn planes_to_row<const CIN: usize>(
    c: &PlanarConv,
    rows: &[f32],
    pw: usize,
    taps: &[(usize, usize)],
    n: usize,
    out: &mut [f32],
) {
    let nv = n.div_ceil(L);
    // SAFETY: forwarded to the caller's guarantee.
    unsafe {
        let rp = rows.as_ptr();
        let kp = c.kernel.as_ptr();
        let mut stage = [0.0f32; 3 * L * CO];
        let mut v0 = 0;
        while v0 < nv {
            let nb = (nv - v0).min(3);
            let base = rp.add(v0 * L);
            let acc = match nb {
                3 => group::<CIN, 3>(base, kp, pw, taps),
                2 => group::<CIN, 2>(base, kp, pw, taps),
                _ => group::<CIN, 1>(base, kp, pw, taps),
            };
            finish(&acc, nb, v0, n, c.bias, c.relu, c.accumulate, &mut stage, out);
            v0 += nb;
        }
    }
}

fn run(c: &PlanarConv, g: Geom, input: &[f32], yo: usize, xa: usize, out: &mut [f32]) {
    let n = out.len() / CO;
    assert!(xa + n <= g.w && out.len() == n * CO);
    assert!(c.kernel.len() >= 9 * c.cin * CO && c.bias.is_none_or(|b| b.len() >= CO));
    assert!(input.len() >= g.h * g.w * c.cin);
    if n == 0 {
        return;
    }
    ROWS.with_borrow_mut(|rows| {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: the callers checked that the CPU has AVX-512 (and FMA).
        unsafe {
            match c.cin {
                1 => avx512::<1>(c, g, input, yo, xa, out, rows),
                8 => avx512::<8>(c, g, input, yo, xa, out, rows),
                _ => avx512::<16>(c, g, input, yo, xa, out, rows),
            }
        }
    });
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512vl,avx2,fma")]
fn avx512<const CIN: usize>(
    c: &PlanarConv,
    g: Geom,
    input: &[f32],
    yo: usize,
    xa: usize,
    out: &mut [f32],
    rows: &mut Vec<f32>,
) {
    let n = out.len() / CO;
    let nv = n.div_ceil(L);
    // Planar row: pixel i holds input column xa + i - 1; width nv * L + 2 covers every read.
    let pw = nv * L + 2;
    let plane = CIN * pw;
    if rows.len() < 3 * plane {
        rows.resize(3 * plane, 0.0);
    }
    let valid = fill_planes::<CIN>(g, input, yo, xa, pw, &mut rows[..3 * plane]);
    let (taps, nt) = taps_of::<CIN>(&valid, &[0, 1, 2], plane, c.flipped);
    let taps = &taps[..nt];
    // SAFETY: this function is compiled for AVX-512; every load reads planar pixels
    // x0 + off .. x0 + off + L with x0 + L <= nv * L and off <= 2, inside `pw`; kernel and bias
    // reads are inside the lengths asserted by `run`.
    unsafe { planes_to_row::<CIN>(c, rows, pw, taps, n, out) };
}

/// Planar taps in kernel order, `(plane offset + column offset, weight offset)`: tap
/// `3 dy + dx` reads source row `dy` of the three (`2 - dy` when `flipped`), held in plane
/// `slot[row]`, at column offset `dx` (`2 - dx`). Taps on missing rows are left out.
fn taps_of<const CIN: usize>(
    valid: &[bool; 3],
    slot: &[usize; 3],
    plane: usize,
    flipped: bool,
) -> ([(usize, usize); 9], usize) {
    let mut taps = [(0usize, 0usize); 9];
    let mut nt = 0;
    for dy in 0..3 {
        let p = if flipped { 2 - dy } else { dy };
        if !valid[p] {
            continue;
        }
        for dx in 0..3 {
            let off = if flipped { 2 - dx } else { dx };
            taps[nt] = (slot[p] * plane + off, (dy * 3 + dx) * CIN * CO);
            nt += 1;
        }
    }
    (taps, nt)
}

/// Copies input rows `yo - 1 ..= yo + 1` (those that exist; the returned flags say which) into
/// `rows` channel by channel: plane `dy`, channel `j`, planar pixel `i` holds input column
/// `xa + i - 1`, zero outside the image.
#[inline(always)]
fn fill_planes<const CIN: usize>(
    g: Geom,
    input: &[f32],
    yo: usize,
    xa: usize,
    pw: usize,
    rows: &mut [f32],
) -> [bool; 3] {
    let plane = CIN * pw;
    let mut valid = [false; 3];
    for (dy, ok) in valid.iter_mut().enumerate() {
        let dst = &mut rows[dy * plane..][..plane];
        *ok = fill_plane::<CIN>(g, input, (yo + dy).checked_sub(1), xa, pw, dst);
    }
    valid
}

/// Copies input row `y` into one plane (see [`fill_planes`]); `false` (copying nothing) if
/// the row does not exist.
#[inline(always)]
fn fill_plane<const CIN: usize>(
    g: Geom,
    input: &[f32],
    y: Option<usize>,
    xa: usize,
    pw: usize,
    dst: &mut [f32],
) -> bool {
    let Some(yi) = y.filter(|&y| y < g.h) else { return false };
    let src = &input[yi * g.w * CIN..][..g.w * CIN];
    let (c0, c1) = (xa.saturating_sub(1), (xa + pw - 1).min(g.w));
    let (i0, i1) = (c0 + 1 - xa, c1 + 1 - xa);
    for j in 0..CIN {
        let plane_j = &mut dst[j * pw..][..pw];
        plane_j[..i0].fill(0.0);
        plane_j[i1..].fill(0.0);
    }
    if CIN == 1 {
        dst[i0..i1].copy_from_slice(&src[c0..c1]);
    } else {
        for (k, px) in src[c0 * CIN..c1 * CIN].chunks_exact(CIN).enumerate() {
            for (j, &v) in px.iter().enumerate() {
                dst[j * pw + i0 + k] = v;
            }
        }
    }
    true
}

/// Adds the bias, applies ReLU and writes (or, `accumulate`, adds to what `out` holds, before
/// the ReLU, as the channels-last store does) vectors `v0 .. v0 + nb` of pixels (those below
/// `n`) channels-last into `out`.
///
/// # Safety
/// AVX-512 code; `bias` holds 8 values.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
#[allow(clippy::too_many_arguments)]
unsafe fn finish(
    acc: &[[super::vector::Z16; 3]; CO],
    nb: usize,
    v0: usize,
    n: usize,
    bias: Option<&[f32]>,
    relu: bool,
    accumulate: bool,
    stage: &mut [f32; 3 * L * CO],
    out: &mut [f32],
) {
    use super::vector::{Vf, Z16};
    // SAFETY: forwarded to the caller's guarantee; stage writes stay inside its 3 L 8 floats.
    unsafe {
        for (o, acco) in acc.iter().enumerate() {
            for (v, &a) in acco.iter().enumerate().take(nb) {
                let mut x = a;
                if let Some(b) = bias {
                    x = Z16::add(x, Z16::splat(*b.get_unchecked(o)));
                }
                if relu && !accumulate {
                    x = Z16::relu(x);
                }
                x.store(stage.as_mut_ptr().add((o * 3 + v) * L));
            }
        }
    }
    let px0 = v0 * L;
    let m = (n - px0).min(nb * L);
    let dst = &mut out[px0 * CO..(px0 + m) * CO];
    if accumulate {
        // `max(x, 0)` as the vector ReLU computes it (a NaN or a zero gives +0).
        let act = |x: f32| if relu { if x > 0.0 { x } else { 0.0 } } else { x };
        for (p, d) in dst.chunks_exact_mut(CO).enumerate() {
            for (o, dv) in d.iter_mut().enumerate() {
                *dv = act(stage[o * 3 * L + p] + *dv);
            }
        }
    } else if m == 3 * L {
        // A whole group: a fixed-size 8-way interleave, which vectorises.
        let dst: &mut [f32; 3 * L * CO] = dst.try_into().expect("group");
        for p in 0..3 * L {
            for o in 0..CO {
                dst[p * CO + o] = stage[o * 3 * L + p];
            }
        }
    } else {
        for (p, d) in dst.chunks_exact_mut(CO).enumerate() {
            for (o, dv) in d.iter_mut().enumerate() {
                *dv = stage[o * 3 * L + p];
            }
        }
    }
}

/// The sums of one group of `NB` vectors of output pixels (the first at planar pixel 0 of
/// `rows`) for the 8 channels, over `taps` (`(plane offset + column offset, weight offset)`)
/// in order and the input channels. Vectors past `NB` stay zero.
///
/// # Safety
/// AVX-512 code; each tap's `CIN` planar rows of `pw` floats are readable for `NB * L` floats
/// from its offset, and `k` holds the tap's `[CIN][8]` matrix at its weight offset.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn group<const CIN: usize, const NB: usize>(
    rows: *const f32,
    k: *const f32,
    pw: usize,
    taps: &[(usize, usize)],
) -> [[super::vector::Z16; 3]; CO] {
    use super::vector::{Vf, Z16};
    // SAFETY: forwarded to the caller's guarantee.
    unsafe {
        let mut acc = [[Z16::zero(); 3]; CO];
        for &(at, wt) in taps {
            for j in 0..CIN {
                accumulate::<NB>(&mut acc, rows.add(at + j * pw), k.add(wt + j * CO));
            }
        }
        acc
    }
}

/// `acc[o][b] += x[b] * w[o]` for `NB` vectors of pixels and the 8 channels.
///
/// # Safety
/// AVX-512 code; `x` valid for `NB * L` floats, `w` for 8.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn accumulate<const NB: usize>(
    acc: &mut [[super::vector::Z16; 3]; CO],
    x: *const f32,
    w: *const f32,
) {
    use super::vector::{Vf, Z16};
    // SAFETY: forwarded to the caller's guarantee.
    unsafe {
        let mut xv = [Z16::zero(); NB];
        for (b, v) in xv.iter_mut().enumerate() {
            *v = Z16::load(x.add(b * L));
        }
        for (o, acco) in acc.iter_mut().enumerate() {
            let wv = Z16::splat(*w.add(o));
            for (b, &v) in xv.iter().enumerate() {
                acco[b] = Z16::fma(v, wv, acco[b]);
            }
        }
    }
}

/// Whether [`conv3x3_c8_wgrad`] computes the kernel gradient of `s`: a 3×3 `same`
/// convolution from 8 to 8 channels, on a CPU with AVX-512 (with DQ).
pub(crate) fn wgrad_applies(isa: Isa, s: &Conv2dSpec, g: Geom) -> bool {
    wgrad_cpu(isa)
        && s.kh == 3
        && s.kw == 3
        && s.padding == Padding::Same
        && s.cin == CO
        && s.cout == CO
        && g.ho == g.h
        && g.wo == g.w
}

/// Whether `isa` on this CPU runs the planar kernel gradients (AVX-512 with DQ).
pub(crate) fn wgrad_cpu(isa: Isa) -> bool {
    #[cfg(target_arch = "x86_64")]
    let dq = is_x86_feature_detected!("avx512dq");
    #[cfg(not(target_arch = "x86_64"))]
    let dq = false;
    dq && isa.supported() == Isa::Avx512
}

/// Adds one image's kernel gradient of `s` (not the bias's) into `dk` (`[3][3][8][8]`), from
/// its input and the ReLU-masked output gradient, as the channels-last path does: for each
/// output row in order and each kernel tap, the row's products summed over its pixels in
/// order from `+0`, then added to `dk`. The three taps of a kernel row run together, sharing
/// each input pixel: a 512-bit register holds two input channels × the 8 output channels, the
/// input pixel's channels spread by one permutation and the gradient pixel's 8 channels
/// broadcast twice. Pixels outside the row are zero, adding `±0` to sums that are never `-0`;
/// so the bits are the channels-last path's. Only call where [`wgrad_applies`] holds.
pub(crate) fn conv3x3_c8_wgrad(
    s: &Conv2dSpec,
    g: Geom,
    input: &[f32],
    grad_out: &[f32],
    dk: &mut [f32],
) {
    assert!(wgrad_applies(Isa::detect(), s, g), "planar weight gradient for an unsupported layer");
    conv3x3_c8_wgrad_strided(g, input, grad_out, dk, CO * CO);
}

/// [`conv3x3_c8_wgrad`] into taps `tap_stride` floats apart (tap `t`'s `8 × 8` block at
/// `dk[t * tap_stride..]`): the skip channels' part of a decoder convolution's kernel. Only
/// call where [`wgrad_cpu`] holds.
pub(crate) fn conv3x3_c8_wgrad_strided(
    g: Geom,
    input: &[f32],
    grad_out: &[f32],
    dk: &mut [f32],
    tap_stride: usize,
) {
    assert!(wgrad_cpu(Isa::detect()), "planar weight gradient on a CPU without AVX-512 DQ");
    assert!(g.ho == g.h && g.wo == g.w, "planar weight gradient of a `same` layer");
    assert!(input.len() >= g.h * g.w * CO && grad_out.len() >= g.h * g.w * CO);
    assert!(tap_stride >= CO * CO && dk.len() >= 8 * tap_stride + CO * CO);
    #[cfg(target_arch = "x86_64")]
    // SAFETY: `wgrad_cpu` checked AVX-512 F, VL and DQ (and FMA).
    unsafe {
        wgrad_avx512(g, input, grad_out, dk, tap_stride)
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512vl,avx512dq,avx2,fma")]
fn wgrad_avx512(g: Geom, input: &[f32], grad: &[f32], dk: &mut [f32], tap_stride: usize) {
    use std::arch::x86_64::*;
    let w = g.w;
    // Input pixel x at slot x + 1; slots 0 and w + 1 (and 16 floats of slack for the
    // 16-float loads the permutations read) stay zero.
    let mut padded = vec![0.0f32; (w + 2) * CO + 16];
    // SAFETY: compiled for AVX-512 F/VL/DQ. Loads: padded slots q .. q + 2 (16 floats from
    // slot q + 2 <= w + 1, inside the slack), gradient pixel q < w (8 floats), kernel tap
    // blocks of 64 floats inside `dk` (asserted by the caller).
    unsafe {
        // Lanes 0-7: input channel 2k, lanes 8-15: channel 2k + 1.
        let mut lanes = [0i32; 64];
        for (i, v) in lanes.iter_mut().enumerate() {
            *v = (2 * (i / 16) + (i % 16) / 8) as i32;
        }
        let at = [0, 1, 2, 3].map(|k| lanes[16 * k..].as_ptr().cast::<__m512i>());
        let idx = [
            _mm512_loadu_si512(at[0]),
            _mm512_loadu_si512(at[1]),
            _mm512_loadu_si512(at[2]),
            _mm512_loadu_si512(at[3]),
        ];
        let pp = padded.as_mut_ptr();
        for yo in 0..g.h {
            let gp = grad.as_ptr().add(yo * w * CO);
            for dy in 0..3 {
                let Some(yi) = (yo + dy).checked_sub(1).filter(|&y| y < g.h) else { continue };
                std::ptr::copy_nonoverlapping(input.as_ptr().add(yi * w * CO), pp.add(CO), w * CO);
                let mut acc = [[_mm512_setzero_ps(); 4]; 3];
                let mut a0 = spread(&idx, pp);
                let mut a1 = spread(&idx, pp.add(CO));
                for q in 0..w {
                    let a2 = spread(&idx, pp.add((q + 2) * CO));
                    let b = _mm512_broadcast_f32x8(_mm256_loadu_ps(gp.add(q * CO)));
                    for k in 0..4 {
                        acc[0][k] = _mm512_fmadd_ps(a0[k], b, acc[0][k]);
                        acc[1][k] = _mm512_fmadd_ps(a1[k], b, acc[1][k]);
                        acc[2][k] = _mm512_fmadd_ps(a2[k], b, acc[2][k]);
                    }
                    a0 = a1;
                    a1 = a2;
                }
                for (dx, accd) in acc.iter().enumerate() {
                    let d = dk.as_mut_ptr().add((dy * 3 + dx) * tap_stride);
                    for (k, &a) in accd.iter().enumerate() {
                        let dp = d.add(16 * k);
                        _mm512_storeu_ps(dp, _mm512_add_ps(a, _mm512_loadu_ps(dp)));
                    }
                }
            }
        }
    }
}

/// The 8 channels of the input pixel at `p`, spread as [`wgrad_avx512`]'s four registers
/// want them (two channels each, each repeated over the 8 output-channel lanes).
///
/// # Safety
/// AVX-512 code; `p` valid for 16 floats.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn spread(
    idx: &[std::arch::x86_64::__m512i; 4],
    p: *const f32,
) -> [std::arch::x86_64::__m512; 4] {
    use std::arch::x86_64::*;
    // SAFETY: forwarded to the caller's guarantee.
    unsafe {
        let x = _mm512_loadu_ps(p);
        [
            _mm512_permutexvar_ps(idx[0], x),
            _mm512_permutexvar_ps(idx[1], x),
            _mm512_permutexvar_ps(idx[2], x),
            _mm512_permutexvar_ps(idx[3], x),
        ]
    }
}

/// Whether [`upconv_c8_row`] computes a fused decoder convolution: ×4 upsampling of 16
/// channels, 8 skip channels, 8 output channels, on a CPU with AVX-512.
pub(crate) fn up_applies(isa: Isa, k: usize, c_low: usize, c_skip: usize, cout: usize) -> bool {
    isa.supported() == Isa::Avx512 && k == UP_K && c_low == UP_CL && c_skip == 8 && cout == CO
}

/// Upsampling factor of [`upconv_c8_row`].
pub(crate) const UP_K: usize = 4;
/// Low-resolution channels of [`upconv_c8_row`].
pub(crate) const UP_CL: usize = 16;

/// Per-lane weights of the upsampled part, `[6][UP_CL][8][16]` for each of the two cells an
/// output pixel's kernel columns can fall on. In a vector of 16 output pixels, lane `l` has
/// phase `rx = l % 4` inside its low-resolution cell `q`: its columns fall on cells `q - 1` and
/// `q` (phase 0), `q` only (phases 1 and 2) or `q` and `q + 1` (phase 3); `first[rr]` holds the
/// pre-summed kernel of the first of those cells and `second[rr]` of the second (zero where
/// there is none), for kernel-row range `rr`.
#[derive(Debug, Clone, Default)]
pub(crate) struct UpLaneWeights {
    pub first: Vec<f32>,
    pub second: Vec<f32>,
}

/// Output row `y` (`4 wl` pixels, channels-last, bias and ReLU as `relu` says) of the fused
/// decoder convolution: the dense 3×3 convolution of the 8-channel `skip` (kernel `kskip`,
/// `[3][3][8][8]`) followed, in the same sum, by the upsampled 16-channel `low` rows `low_rows`
/// (`(cell row, kernel-row range)` in order) with the lane weights. Per output value the
/// products are those of the channels-last path in its order (skip taps, then per low row the
/// first and the second cell, input channels innermost), and a lane with no second cell adds
/// `0 · 0`; so the bits are the channels-last path's. Only call where [`up_applies`] holds.
#[allow(clippy::too_many_arguments)]
pub(crate) fn upconv_c8_row(
    lanes: &UpLaneWeights,
    kskip: &[f32],
    hl: usize,
    wl: usize,
    low: &[f32],
    skip: &[f32],
    bias: &[f32],
    relu: bool,
    y: usize,
    low_rows: &[(usize, usize)],
    out: &mut [f32],
) {
    assert!(up_applies(Isa::detect(), UP_K, UP_CL, 8, CO), "planar upconv on an unsupported CPU");
    let (h, w) = (UP_K * hl, UP_K * wl);
    assert!(out.len() == w * CO && skip.len() >= h * w * 8 && low.len() >= hl * wl * UP_CL);
    assert!(kskip.len() >= 9 * 8 * CO && bias.len() >= CO && low_rows.len() <= 2);
    assert!(lanes.first.len() >= 6 * UP_CL * CO * L && lanes.second.len() == lanes.first.len());
    assert!(low_rows.iter().all(|&(yc, rr)| yc < hl && rr < 6));
    ROWS.with_borrow_mut(|rows| {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `up_applies` checked that the CPU has AVX-512 (and FMA).
        unsafe {
            up_avx512(lanes, kskip, hl, wl, low, skip, bias, relu, y, low_rows, out, rows)
        }
    });
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512vl,avx2,fma")]
#[allow(clippy::too_many_arguments)]
fn up_avx512(
    lanes: &UpLaneWeights,
    kskip: &[f32],
    hl: usize,
    wl: usize,
    low: &[f32],
    skip: &[f32],
    bias: &[f32],
    relu: bool,
    y: usize,
    low_rows: &[(usize, usize)],
    out: &mut [f32],
    rows: &mut Vec<f32>,
) {
    use std::arch::x86_64::*;
    let (h, w) = (UP_K * hl, UP_K * wl);
    let n = w;
    let nv = n.div_ceil(L);
    let pw = nv * L + 2;
    let plane = 8 * pw;
    // Low planes: cell i + 1 at planar index i + 1 (index 0 and those past wl are zero), read
    // 16 at a time from index q0 = 4 v.
    let lpw = wl + 18;
    let lplane = UP_CL * lpw;
    if rows.len() < 3 * plane + 2 * lplane {
        rows.resize(3 * plane + 2 * lplane, 0.0);
    }
    let g = Geom { h, w, ho: h, wo: w };
    let valid = fill_planes::<8>(g, skip, y, 0, pw, &mut rows[..3 * plane]);
    let skip_taps = taps_of::<8>(&valid, &[0, 1, 2], plane, false);
    let skip_taps = &skip_taps.0[..skip_taps.1];
    for (r, &(yc, _)) in low_rows.iter().enumerate() {
        let dst = &mut rows[3 * plane + r * lplane..][..lplane];
        let src = &low[yc * wl * UP_CL..][..wl * UP_CL];
        for j in 0..UP_CL {
            let p = &mut dst[j * lpw..][..lpw];
            p[0] = 0.0;
            p[wl + 1..].fill(0.0);
        }
        for (c, px) in src.chunks_exact(UP_CL).enumerate() {
            for (j, &v) in px.iter().enumerate() {
                dst[j * lpw + c + 1] = v;
            }
        }
    }
    // SAFETY: compiled for AVX-512. Skip reads as in `avx512`; low reads 16 floats from index
    // q0 = 4 v <= wl - 1 + ... < lpw - 16 of a plane; lane-weight reads inside the asserted
    // table length.
    unsafe {
        // Lane l of a vector of 16 output pixels: cell l / 4, phase l % 4; the first cell is
        // the pixel's own cell (planar index +1) except at phase 0 (its left neighbour, +0);
        // the second is +1 at phase 0, +2 at phase 3, and none at phases 1 and 2.
        let mut ia = [0i32; 16];
        let mut ib = [0i32; 16];
        let mut mb = 0u16;
        for l in 0..16 {
            let (c, rx) = ((l / 4) as i32, l % 4);
            ia[l] = c + i32::from(rx != 0);
            ib[l] = c + if rx == 0 { 1 } else { 2 };
            if rx == 0 || rx == 3 {
                mb |= 1 << l;
            }
        }
        let ia = _mm512_loadu_si512(ia.as_ptr().cast());
        let ib = _mm512_loadu_si512(ib.as_ptr().cast());
        let rp = rows.as_ptr();
        let lp = rp.add(3 * plane);
        let kp = kskip.as_ptr();
        let mut stage = [0.0f32; 3 * L * CO];
        let mut v0 = 0;
        while v0 < nv {
            let nb = (nv - v0).min(3);
            let base = rp.add(v0 * L);
            let low0 = lp.add(v0 * L / UP_K);
            let acc = match nb {
                3 => up_group::<3>(
                    base, kp, pw, skip_taps, low0, lplane, lpw, low_rows, lanes, ia, ib, mb,
                ),
                2 => up_group::<2>(
                    base, kp, pw, skip_taps, low0, lplane, lpw, low_rows, lanes, ia, ib, mb,
                ),
                _ => up_group::<1>(
                    base, kp, pw, skip_taps, low0, lplane, lpw, low_rows, lanes, ia, ib, mb,
                ),
            };
            finish(&acc, nb, v0, n, Some(bias), relu, false, &mut stage, out);
            v0 += nb;
        }
    }
}

/// The skip part ([`group`]) and then the upsampled part of one group of `NB` vectors.
///
/// # Safety
/// AVX-512 code; as [`group`] for the skip planes; `low` points at the group's first low
/// cell index in plane 0 of row 0, with `NB * 4 + 16` readable floats per low plane.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
#[allow(clippy::too_many_arguments)]
unsafe fn up_group<const NB: usize>(
    skip: *const f32,
    kskip: *const f32,
    pw: usize,
    skip_taps: &[(usize, usize)],
    low: *const f32,
    lplane: usize,
    lpw: usize,
    low_rows: &[(usize, usize)],
    lanes: &UpLaneWeights,
    ia: std::arch::x86_64::__m512i,
    ib: std::arch::x86_64::__m512i,
    mb: u16,
) -> [[super::vector::Z16; 3]; CO] {
    use std::arch::x86_64::*;

    use super::vector::{Vf, Z16};
    // SAFETY: forwarded to the caller's guarantee.
    unsafe {
        let mut acc = group::<8, NB>(skip, kskip, pw, skip_taps);
        for (r, &(_, rr)) in low_rows.iter().enumerate() {
            for (second, table) in [(false, &lanes.first), (true, &lanes.second)] {
                for j in 0..UP_CL {
                    let src = low.add(r * lplane + j * lpw);
                    let mut xv = [Z16::zero(); NB];
                    for (b, v) in xv.iter_mut().enumerate() {
                        let win = _mm512_loadu_ps(src.add(b * L / UP_K));
                        let x = if second {
                            _mm512_maskz_permutexvar_ps(mb, ib, win)
                        } else {
                            _mm512_permutexvar_ps(ia, win)
                        };
                        *v = Z16::from_raw(x);
                    }
                    let wrow = table.as_ptr().add((rr * UP_CL + j) * CO * L);
                    for (o, acco) in acc.iter_mut().enumerate() {
                        let wv = Z16::load(wrow.add(o * L));
                        for (b, &v) in xv.iter().enumerate() {
                            acco[b] = Z16::fma(v, wv, acco[b]);
                        }
                    }
                }
            }
        }
        acc
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::conv::{
        conv_forward_image, conv_forward_span, conv_input_grad_image, conv_weight_grad_image,
    };
    use crate::nn::tests::util::{rand_vec, same_bits};
    use crate::nn::upconv::{
        UpConvScratch, UpConvSpec, UpConvWeights, upconv_forward_image, upconv_input_grad_image,
        upconv_weight_grad_image,
    };

    /// Whether this CPU runs the planar kernels; says so on stderr when it does not (the
    /// comparisons below then return early and test nothing).
    fn has_avx512() -> bool {
        let yes = Isa::detect() == Isa::Avx512;
        if !yes {
            eprintln!("skipped: this CPU has no AVX-512, so the planar kernels never run");
        }
        yes
    }

    /// Random values with about a third zeros (as after a ReLU).
    fn relu_like(len: usize, seed: u64) -> Vec<f32> {
        rand_vec(len, seed).into_iter().map(|v| v.max(-0.3) + 0.3).collect()
    }

    /// The planar kernel (AVX-512) and the channels-last kernel (AVX2; both fused) give the
    /// same bits, over whole rows and over spans that start and end anywhere.
    #[test]
    fn dense_planar_has_the_channels_last_bits() {
        if !has_avx512() {
            return;
        }
        let mut seed = 100;
        for cin in [1, 8, 16] {
            for (h, w) in [(5, 16), (4, 37), (3, 256)] {
                seed += 1;
                let s = Conv2dSpec::same3x3(cin, CO, seed % 2 == 0);
                let g = Geom { h, w, ho: h, wo: w };
                let x = relu_like(h * w * cin, seed);
                let (k, b) = (rand_vec(9 * cin * CO, seed + 1), rand_vec(CO, seed + 2));
                for (xa, xb) in [(0, w), (0, 1), (w - 1, w), (1, w / 2 + 3), (w / 3, w - 2)] {
                    for yo in 0..h {
                        let mut got = vec![f32::NAN; (xb - xa) * CO];
                        let mut want = got.clone();
                        let mut taps = Vec::new();
                        assert!(applies(Isa::Avx512, &s, g));
                        conv_forward_span(
                            Isa::Avx512,
                            &s,
                            g,
                            &x,
                            &k,
                            &b,
                            yo,
                            xa,
                            &mut got,
                            &mut taps,
                        );
                        conv_forward_span(
                            Isa::Avx2,
                            &s,
                            g,
                            &x,
                            &k,
                            &b,
                            yo,
                            xa,
                            &mut want,
                            &mut taps,
                        );
                        let same = same_bits(&got, &want);
                        assert!(same, "cin {cin} {h}x{w} row {yo} span {xa}..{xb}");
                    }
                }
            }
        }
    }

    /// Whole images in bands of rows (one band, and several in parallel): the bits of the
    /// channels-last path.
    #[test]
    fn banded_images_have_the_channels_last_bits() {
        if !has_avx512() {
            return;
        }
        for (cin, h, w, seed) in [(1, 19, 20, 401), (8, 25, 33, 402), (16, 9, 16, 403)] {
            let s = Conv2dSpec::same3x3(cin, CO, true);
            let g = Geom { h, w, ho: h, wo: w };
            let x = relu_like(h * w * cin, seed);
            let (k, b) = (rand_vec(9 * cin * CO, seed + 1), rand_vec(CO, seed + 2));
            let mut want = vec![0.0; h * w * CO];
            conv_forward_image(Isa::Avx2, &s, g, &x, &k, &b, &mut want, false);
            for par in [false, true] {
                let mut got = vec![f32::NAN; h * w * CO];
                conv_forward_image(Isa::Avx512, &s, g, &x, &k, &b, &mut got, par);
                let same = same_bits(&got, &want);
                assert!(same, "cin {cin} {h}x{w} par {par}");
            }
        }
    }

    /// The planar input gradient and the channels-last one give the same bits, written and
    /// accumulated.
    #[test]
    fn input_gradient_planar_has_the_channels_last_bits() {
        if !has_avx512() {
            return;
        }
        let mut seed = 300;
        for cout in [1, 8, 16] {
            for (h, w) in [(5, 16), (4, 37), (2, 64), (19, 20)] {
                seed += 1;
                let s = Conv2dSpec::same3x3(CO, cout, true);
                let g = Geom { h, w, ho: h, wo: w };
                let grad = relu_like(h * w * cout, seed);
                let kt = rand_vec(9 * cout * CO, seed + 1);
                assert!(grad_applies(Isa::Avx512, &s, g));
                for accumulate in [false, true] {
                    let mut got = rand_vec(h * w * CO, seed + 2);
                    let mut want = got.clone();
                    conv_input_grad_image(
                        Isa::Avx512,
                        &s,
                        g,
                        &grad,
                        &kt,
                        &mut got,
                        accumulate,
                        true,
                    );
                    conv_input_grad_image(
                        Isa::Avx2,
                        &s,
                        g,
                        &grad,
                        &kt,
                        &mut want,
                        accumulate,
                        false,
                    );
                    let same = same_bits(&got, &want);
                    assert!(same, "cout {cout} {h}x{w} accumulate {accumulate}");
                }
            }
        }
    }

    /// The planar kernel gradient and the channels-last one give the same bits, added into
    /// gradients that already hold values.
    #[test]
    fn weight_gradient_planar_has_the_channels_last_bits() {
        if !wgrad_applies(
            Isa::Avx512,
            &Conv2dSpec::same3x3(8, 8, true),
            Geom { h: 3, w: 3, ho: 3, wo: 3 },
        ) {
            eprintln!(
                "skipped: this CPU has no AVX-512 DQ, so the planar weight gradient never runs"
            );
            return;
        }
        for (h, w, seed) in [(5, 16, 501), (4, 37, 502), (1, 1, 503), (9, 64, 504)] {
            let s = Conv2dSpec::same3x3(CO, CO, true);
            let g = Geom { h, w, ho: h, wo: w };
            let x = relu_like(h * w * CO, seed);
            let grad = rand_vec(h * w * CO, seed + 1);
            let (mut dk1, mut db1) = (rand_vec(9 * 64, seed + 2), rand_vec(CO, seed + 3));
            let (mut dk2, mut db2) = (dk1.clone(), db1.clone());
            conv_weight_grad_image(Isa::Avx512, &s, g, &x, &grad, &mut dk1, &mut db1);
            conv_weight_grad_image(Isa::Avx2, &s, g, &x, &grad, &mut dk2, &mut db2);
            assert!(same_bits(&dk1, &dk2) && same_bits(&db1, &db2), "{h}x{w}");
        }
    }

    /// The planar decoder kernel and the channels-last one give the same bits.
    #[test]
    fn upconv_planar_has_the_channels_last_bits() {
        if !has_avx512() {
            return;
        }
        let s = UpConvSpec { k: 4, c_low: 16, c_skip: 8, cout: 8, low_first: true, relu: true };
        for (hl, wl, seed) in [(4, 4, 1), (3, 9, 2), (2, 16, 3), (1, 1, 4)] {
            let (h, w) = (4 * hl, 4 * wl);
            let low = relu_like(hl * wl * 16, seed);
            let skip = relu_like(h * w * 8, seed + 10);
            let kernel = rand_vec(s.kernel_len(), seed + 20);
            let bias = rand_vec(8, seed + 30);
            let mut wts = UpConvWeights::default();
            wts.prepare(&s, &kernel);
            let mut got = vec![f32::NAN; h * w * 8];
            let mut want = got.clone();
            for par in [false, true] {
                upconv_forward_image(
                    Isa::Avx512,
                    &s,
                    &wts,
                    hl,
                    wl,
                    &low,
                    &skip,
                    &bias,
                    &mut got,
                    par,
                );
                upconv_forward_image(
                    Isa::Avx2,
                    &s,
                    &wts,
                    hl,
                    wl,
                    &low,
                    &skip,
                    &bias,
                    &mut want,
                    par,
                );
                let same = same_bits(&got, &want);
                assert!(same, "{hl}x{wl} par {par}");
            }
            // The skip channels' input gradient.
            let g = relu_like(h * w * 8, seed + 40);
            let mut a = rand_vec(h * w * 8, seed + 50);
            let mut b = a.clone();
            for (isa, gs) in [(Isa::Avx512, &mut a), (Isa::Avx2, &mut b)] {
                upconv_input_grad_image(
                    isa,
                    &s,
                    &wts,
                    hl,
                    wl,
                    &g,
                    None,
                    Some(gs),
                    [false, true],
                    true,
                );
            }
            assert!(same_bits(&a, &b), "{hl}x{wl} grad");
            // The kernel and bias gradients (the skip part planar where the CPU has AVX-512
            // DQ), added into gradients that already hold values, skip channels last or first.
            for low_first in [true, false] {
                let s = UpConvSpec { low_first, ..s };
                let (mut dk1, mut db1) = (rand_vec(s.kernel_len(), seed + 60), rand_vec(8, 7));
                let (mut dk2, mut db2) = (dk1.clone(), db1.clone());
                let mut scratch = UpConvScratch::default();
                let (low, skip) = (&low, &skip);
                let (d1, d2) = ((&mut dk1, &mut db1), (&mut dk2, &mut db2));
                for (isa, (dk, db)) in [(Isa::Avx512, d1), (Isa::Avx2, d2)] {
                    upconv_weight_grad_image(isa, &s, hl, wl, low, skip, &g, &mut scratch, dk, db);
                }
                let same = same_bits(&dk1, &dk2) && same_bits(&db1, &db2);
                assert!(same, "{hl}x{wl} kernel gradient, low first {low_first}");
            }
        }
    }
}
