//! Max pooling (any window `k × k`, any stride, no padding) and its exact gradient.
//!
//! The gradient of each window goes, whole, to its first maximum in row-major window order
//! (TensorFlow's choice for ties); it is never scaled by `1/k²` (candle 0.11's max-pool
//! backward is). Overlapping windows (stride < k, e.g. 3×3 stride 1) add their gradients.

use rayon::prelude::*;

use super::error::{NnError, Result};
use super::simd::{Isa, dispatch};
use super::tensor::Nhwc;

/// Window and stride of a max pooling.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PoolSpec {
    /// Window size (square).
    pub k: usize,
    /// Stride (the U-Net's `k`, the pallet net's 1).
    pub stride: usize,
}

impl PoolSpec {
    /// Output size for an `h × w` input, or `None` if the window does not fit or is empty.
    pub fn out_size(&self, h: usize, w: usize) -> Option<(usize, usize)> {
        if self.k == 0 || self.stride == 0 || h < self.k || w < self.k {
            return None;
        }
        Some(((h - self.k) / self.stride + 1, (w - self.k) / self.stride + 1))
    }
}

/// One image: `out[y][x][c] = max over the window of input`. `out` is `ho * wo * c`.
pub(crate) fn max_pool_image(
    s: PoolSpec,
    h: usize,
    w: usize,
    c: usize,
    input: &[f32],
    out: &mut [f32],
) {
    let Some((ho, wo)) = s.out_size(h, w) else { return };
    debug_assert_eq!(out.len(), ho * wo * c);
    pool_image(Isa::detect(), s, w, c, ho, wo, input, out);
}

dispatch! {
    /// [`max_pool_image`] compiled for the CPU's vector instructions.
    #[allow(clippy::too_many_arguments)]
    fn pool_image(
        s: PoolSpec,
        w: usize,
        c: usize,
        ho: usize,
        wo: usize,
        input: &[f32],
        out: &mut [f32],
    ) => pool_image_generic
}

#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn pool_image_generic<const FMA: bool, const WIDE: bool>(
    s: PoolSpec,
    w: usize,
    c: usize,
    ho: usize,
    wo: usize,
    input: &[f32],
    out: &mut [f32],
) {
    match c {
        8 => pool_c::<8>(s, w, c, ho, wo, input, out),
        16 => pool_c::<16>(s, w, c, ho, wo, input, out),
        32 => pool_c::<32>(s, w, c, ho, wo, input, out),
        64 => pool_c::<64>(s, w, c, ho, wo, input, out),
        _ => pool_c::<0>(s, w, c, ho, wo, input, out),
    }
}

/// The pooling loop for `C` channels (`c` when `C == 0`, e.g. the pallet nets' 40 and 25):
/// blocks of 16, then 8, then single channels, each block's running maxima kept in registers
/// over the window. The maximum is a select, `if v > m { v } else { m }` (a NaN input never
/// replaces the running maximum, and of equal values the first is kept), taken in row-major
/// window order for every channel.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn pool_c<const C: usize>(
    s: PoolSpec,
    w: usize,
    c: usize,
    ho: usize,
    wo: usize,
    input: &[f32],
    out: &mut [f32],
) {
    let c = if C > 0 { C } else { c };
    for yo in 0..ho {
        for xo in 0..wo {
            let dst = &mut out[(yo * wo + xo) * c..][..c];
            let origin = (yo * s.stride * w + xo * s.stride) * c;
            let mut c0 = 0;
            while c0 + 16 <= c {
                window_max::<16>(s, w, c, &input[origin + c0..], &mut dst[c0..c0 + 16]);
                c0 += 16;
            }
            if c0 + 8 <= c {
                window_max::<8>(s, w, c, &input[origin + c0..], &mut dst[c0..c0 + 8]);
                c0 += 8;
            }
            while c0 < c {
                window_max::<1>(s, w, c, &input[origin + c0..], &mut dst[c0..c0 + 1]);
                c0 += 1;
            }
        }
    }
}

/// Maxima of `L` channels over one window whose top-left pixel's first channel is `src[0]`.
#[inline(always)]
fn window_max<const L: usize>(s: PoolSpec, w: usize, c: usize, src: &[f32], dst: &mut [f32]) {
    let mut acc = [f32::NEG_INFINITY; L];
    for dy in 0..s.k {
        for dx in 0..s.k {
            let v: &[f32; L] = src[(dy * w + dx) * c..][..L].try_into().expect("L lanes");
            for (a, &v) in acc.iter_mut().zip(v) {
                *a = if v > *a { v } else { *a };
            }
        }
    }
    dst.copy_from_slice(&acc);
}

/// One image: adds each window's output gradient to the first input equal to its maximum.
/// `grad_in` must be zeroed (or hold gradients to add to).
#[allow(clippy::too_many_arguments)]
pub(crate) fn max_pool_backward_image(
    s: PoolSpec,
    h: usize,
    w: usize,
    c: usize,
    input: &[f32],
    out: &[f32],
    grad_out: &[f32],
    grad_in: &mut [f32],
) {
    let Some((ho, wo)) = s.out_size(h, w) else { return };
    for yo in 0..ho {
        for xo in 0..wo {
            let base = (yo * wo + xo) * c;
            for ch in 0..c {
                let m = out[base + ch];
                'win: for dy in 0..s.k {
                    let y = yo * s.stride + dy;
                    for dx in 0..s.k {
                        let i = (y * w + xo * s.stride + dx) * c + ch;
                        if input[i] == m {
                            grad_in[i] += grad_out[base + ch];
                            break 'win;
                        }
                    }
                }
            }
        }
    }
}

fn out_dims(s: PoolSpec, t: &Nhwc) -> Result<(usize, usize)> {
    s.out_size(t.h, t.w).ok_or_else(|| {
        NnError::InvalidConfig(format!(
            "max pool {}x{}/{} does not fit a {}x{} input",
            s.k, s.k, s.stride, t.h, t.w
        ))
    })
}

/// Max pooling over a batch.
pub fn max_pool(input: &Nhwc, s: PoolSpec) -> Result<Nhwc> {
    let (ho, wo) = out_dims(s, input)?;
    let mut out = Nhwc::zeros(input.n, ho, wo, input.c);
    let (il, ol) = (input.h * input.w * input.c, ho * wo * input.c);
    if il == 0 || ol == 0 {
        return Ok(out);
    }
    // Images in parallel: each is computed alone, so the bits do not depend on the threads.
    input.data.par_chunks_exact(il).zip(out.data.par_chunks_exact_mut(ol)).for_each(|(x, y)| {
        max_pool_image(s, input.h, input.w, input.c, x, y);
    });
    Ok(out)
}

/// [`max_pool`] told the input's likely background, one value per channel (see
/// [`crate::nn::conv2d_on_background`]): a window whose pixels all have the background's bits
/// gets what the select loop makes of it, the background itself (of equal values it keeps the
/// first), or `-inf` for a NaN channel (a NaN never replaces the initial `-inf`); only the
/// other windows are pooled. Bit-identical to [`max_pool`] whatever `background` is. Returns
/// the output and its background.
pub fn max_pool_on_background(
    input: &Nhwc,
    background: &[f32],
    s: PoolSpec,
) -> Result<(Nhwc, Vec<f32>)> {
    let mut out = Nhwc::default();
    let bg = max_pool_on_background_into(input, background, s, &mut out)?;
    Ok((out, bg))
}

/// [`max_pool_on_background`] into `out`, whose buffer is reused (every value is overwritten).
pub(crate) fn max_pool_on_background_into(
    input: &Nhwc,
    background: &[f32],
    s: PoolSpec,
    out: &mut Nhwc,
) -> Result<Vec<f32>> {
    if background.len() != input.c {
        return Err(NnError::Shape {
            what: "max pool background".into(),
            expected: vec![input.c],
            got: vec![background.len()],
        });
    }
    let (ho, wo) = out_dims(s, input)?;
    out.reshape_for_overwrite(input.n, ho, wo, input.c);
    let (h, w, c) = (input.h, input.w, input.c);
    let (il, ol) = (h * w * c, ho * wo * c);
    let fill: Vec<f32> =
        background.iter().map(|&v| if v.is_nan() { f32::NEG_INFINITY } else { v }).collect();
    if il == 0 || ol == 0 {
        out.data.fill(0.0);
        return Ok(fill);
    }
    let isa = Isa::detect();
    let bg_bits: Vec<u32> = background.iter().map(|v| v.to_bits()).collect();
    input.data.par_chunks_exact(il).zip(out.data.par_chunks_exact_mut(ol)).for_each_init(
        Vec::new,
        |sum: &mut Vec<u32>, (x, y)| {
            // Integral image of the pixels that differ from the background.
            sum.clear();
            sum.resize((h + 1) * (w + 1), 0);
            for (r, row) in x.chunks_exact(w * c).enumerate() {
                let mut run = 0;
                for (col, px) in row.chunks_exact(c).enumerate() {
                    let d =
                        px.iter().zip(&bg_bits).fold(false, |d, (v, &b)| d | (v.to_bits() != b));
                    run += u32::from(d);
                    sum[(r + 1) * (w + 1) + col + 1] = sum[r * (w + 1) + col + 1] + run;
                }
            }
            let differs = |yo: usize, xo: usize| {
                let (y0, x0) = (yo * s.stride, xo * s.stride);
                let (y1, x1) = (y0 + s.k, x0 + s.k);
                let at = |y: usize, x: usize| sum[y * (w + 1) + x];
                at(y1, x1) + at(y0, x0) > at(y0, x1) + at(y1, x0)
            };
            for (yo, orow) in y.chunks_exact_mut(wo * c).enumerate() {
                let mut xo = 0;
                while xo < wo {
                    if !differs(yo, xo) {
                        orow[xo * c..][..c].copy_from_slice(&fill);
                        xo += 1;
                        continue;
                    }
                    let xa = xo;
                    while xo < wo && differs(yo, xo) {
                        xo += 1;
                    }
                    let from = (yo * s.stride * w + xa * s.stride) * c;
                    let dst = &mut orow[xa * c..xo * c];
                    pool_image(isa, s, w, c, 1, xo - xa, &x[from..], dst);
                }
            }
        },
    );
    Ok(fill)
}

/// Gradient of [`max_pool`] with respect to its input.
pub fn max_pool_backward(
    input: &Nhwc,
    output: &Nhwc,
    grad_out: &Nhwc,
    s: PoolSpec,
) -> Result<Nhwc> {
    let (ho, wo) = out_dims(s, input)?;
    let expected = vec![input.n, ho, wo, input.c];
    for (what, t) in [("max pool output", output), ("max pool grad_out", grad_out)] {
        let got = vec![t.n, t.h, t.w, t.c];
        if got != expected {
            return Err(NnError::Shape { what: what.into(), expected: expected.clone(), got });
        }
    }
    let mut grad_in = Nhwc::zeros(input.n, input.h, input.w, input.c);
    let (il, ol) = (input.h * input.w * input.c, ho * wo * input.c);
    if il == 0 || ol == 0 {
        return Ok(grad_in);
    }
    let outs = output.data.par_chunks_exact(ol).zip(grad_out.data.par_chunks_exact(ol));
    input.data.par_chunks_exact(il).zip(outs).zip(grad_in.data.par_chunks_exact_mut(il)).for_each(
        |((x, (y, g)), gi)| max_pool_backward_image(s, input.h, input.w, input.c, x, y, g, gi),
    );
    Ok(grad_in)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The select loop with the maxima kept in `out`, one window pixel at a time (the pooling
    /// loop before the register blocks).
    fn pixel_loop(s: PoolSpec, h: usize, w: usize, c: usize, input: &[f32]) -> Vec<f32> {
        let (ho, wo) = s.out_size(h, w).expect("fits");
        let mut out = vec![f32::NEG_INFINITY; ho * wo * c];
        for yo in 0..ho {
            for xo in 0..wo {
                for dy in 0..s.k {
                    for dx in 0..s.k {
                        let (y, x) = (yo * s.stride + dy, xo * s.stride + dx);
                        for ch in 0..c {
                            let v = input[(y * w + x) * c + ch];
                            let d = &mut out[(yo * wo + xo) * c + ch];
                            *d = if v > *d { v } else { *d };
                        }
                    }
                }
            }
        }
        out
    }

    /// Pooling told a background gives [`max_pool`]'s bits: images of a background (with NaN,
    /// `-0`, `+0`, infinite and repeated channels) but for boxes of other values (specials
    /// among them), at the borders too, for the pallet nets' 3/1 and 5/2 and the U-Net's 2/2,
    /// on 1 and 2 threads; a NaN background channel pools to `-inf`.
    #[test]
    fn a_background_changes_no_bit_of_the_pooling() {
        let specials = [f32::NAN, -0.0, 0.0, f32::INFINITY, f32::NEG_INFINITY, 2.5];
        for (k, stride, c, h, w) in [(3, 1, 40, 30, 30), (5, 2, 25, 27, 31), (2, 2, 8, 16, 18)] {
            let s = PoolSpec { k, stride };
            let bg: Vec<f32> = (0..c)
                .map(|i| match i % 7 {
                    0 => f32::NAN,
                    1 => -0.0,
                    2 => 0.0,
                    3 => f32::NEG_INFINITY,
                    4 => 1.25,
                    _ => i as f32 * -0.5,
                })
                .collect();
            let n = 3;
            let mut x = Nhwc::zeros(n, h, w, c);
            for px in x.data.chunks_exact_mut(c) {
                px.copy_from_slice(&bg);
            }
            let boxes = [[0, 2, 0, 3], [h / 2, h / 2 + 1, w / 2, w / 2 + 4], [h - 1, h, w - 2, w]];
            for (i, v) in x.data.iter_mut().enumerate() {
                let (img, y, xx) = (i / (h * w * c), (i / (w * c)) % h, (i / c) % w);
                let inside = boxes
                    .iter()
                    .skip(img % 2)
                    .any(|b| (b[0]..b[1]).contains(&y) && (b[2]..b[3]).contains(&xx));
                if inside {
                    let r = (i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 40;
                    *v = if r.is_multiple_of(3) {
                        specials[(r / 3) as usize % 6]
                    } else {
                        r as f32 * 1e-6
                    };
                }
            }
            let dense = max_pool(&x, s).unwrap();
            let run = || max_pool_on_background(&x, &bg, s).unwrap();
            let pool = |t| rayon::ThreadPoolBuilder::new().num_threads(t).build().unwrap();
            let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            for t in [1, 2] {
                let (y, fill) = pool(t).install(run);
                assert_eq!(
                    bits(&y.data),
                    bits(&dense.data),
                    "{k}/{stride}, {c} channels, {t} threads"
                );
                for (f, b) in fill.iter().zip(&bg) {
                    let want = if b.is_nan() { f32::NEG_INFINITY } else { *b };
                    assert_eq!(f.to_bits(), want.to_bits());
                }
            }
        }
        let x = Nhwc::zeros(1, 4, 4, 2);
        assert!(max_pool_on_background(&x, &[0.0], PoolSpec { k: 2, stride: 2 }).is_err());
    }

    #[test]
    fn blocked_pooling_keeps_the_bits_of_the_pixel_loop() {
        // Channel counts that take the 16-, 8- and 1-lane blocks (the pallet nets' 40 and 25,
        // and the U-Net's 8 to 64, compiled for their constant count),
        // with NaNs, ±0 ties, infinities and repeated values among negative inputs, so that
        // the specials are often a window's maximum.
        let specials = [f32::NAN, -0.0, 0.0, f32::INFINITY, f32::NEG_INFINITY, 1.5, 1.5];
        for c in [1, 5, 8, 16, 17, 25, 32, 40, 64] {
            let (h, w) = (13, 11);
            let input: Vec<f32> = (0..h * w * c)
                .map(|i| {
                    let r = (i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 40;
                    if r.is_multiple_of(3) {
                        specials[(r / 3) as usize % specials.len()]
                    } else {
                        -(r as f32)
                    }
                })
                .collect();
            for s in [PoolSpec { k: 3, stride: 1 }, PoolSpec { k: 5, stride: 2 }] {
                let (ho, wo) = s.out_size(h, w).unwrap();
                let mut out = vec![0.0; ho * wo * c];
                max_pool_image(s, h, w, c, &input, &mut out);
                let want = pixel_loop(s, h, w, c, &input);
                let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&out), bits(&want), "c {c}, pool {}/{}", s.k, s.stride);
            }
        }
    }
}
