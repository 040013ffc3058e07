//! Dense 2-D convolution (Keras cross-correlation, kernels `[kh, kw, in, out]`, stride 1,
//! `same` or `valid` padding) with bias and optional ReLU fused, and its backward pass.
//!
//! The per-image functions (`*_image`) work on raw channels-last slices and never allocate;
//! [`conv2d`] and [`conv2d_backward`] are batch conveniences over [`Nhwc`].

use rayon::prelude::*;

use super::error::{NnError, Result};
use super::microkernel::{RowOut, Tap, WgradRow, conv_row, wgrad_row};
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
    for_rows(out, g.wo * s.cout, par, |yo, orow, taps| {
        conv_forward_span(isa, s, g, input, kernel, bias, yo, 0, orow, taps);
    });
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
    let (pt, pl) = s.pads();
    let o = RowOut {
        cout: s.cout,
        nq: out.len() / s.cout,
        ostride: 1,
        ophase: 0,
        bias: Some(bias),
        relu: s.relu,
        accumulate: false,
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
    let (pt, pl) = s.pads();
    let o =
        RowOut { cout: s.cin, nq: g.w, ostride: 1, ophase: 0, bias: None, relu: false, accumulate };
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
    let (pt, pl) = s.pads();
    let row_len_in = g.w * s.cin;
    let row_len_g = g.wo * s.cout;
    let kmat = s.cin * s.cout;
    for yo in 0..g.ho {
        let grow = &grad_out[yo * row_len_g..][..row_len_g];
        for dy in 0..s.kh {
            let Some(yi) = (yo + dy).checked_sub(pt).filter(|&y| y < g.h) else { continue };
            let irow = &input[yi * row_len_in..][..row_len_in];
            for dx in 0..s.kw {
                let t = dy * s.kw + dx;
                let r = WgradRow {
                    input: irow,
                    w_in: g.w,
                    cj: s.cin,
                    stride: 1,
                    off: dx as isize - pl as isize,
                    g: grow,
                    cout: s.cout,
                    nq: g.wo,
                    gstride: 1,
                    gphase: 0,
                };
                wgrad_row(isa, &r, &mut dk[t * kmat..][..kmat]);
            }
        }
        bias_grad_row(grow, s.cout, db);
    }
}

/// `db[o] += sum over the pixels of `row` of `row[px][o]`, in pixel order.
pub(crate) fn bias_grad_row(row: &[f32], c: usize, db: &mut [f32]) {
    for px in row.chunks_exact(c) {
        for (d, v) in db.iter_mut().zip(px) {
            *d += v;
        }
    }
}

/// `dst = g ⊙ [out > 0]` (the ReLU backward, from the post-activation output).
pub(crate) fn relu_mask(out: &[f32], g: &[f32], dst: &mut [f32]) {
    for ((d, &gv), &ov) in dst.iter_mut().zip(g).zip(out) {
        *d = if ov > 0.0 { gv } else { 0.0 };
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

/// Forward pass over a batch: `act(bias + input ⋆ kernel)`, rows in parallel.
pub fn conv2d(input: &Nhwc, kernel: &[f32], bias: &[f32], s: &Conv2dSpec) -> Result<Nhwc> {
    check_params(s, kernel, bias)?;
    let g = geom(s, input)?;
    let mut out = Nhwc::zeros(input.n, g.ho, g.wo, s.cout);
    let (ilen, olen) = (g.h * g.w * s.cin, g.ho * g.wo * s.cout);
    for n in 0..input.n {
        let (src, dst) = (&input.data[n * ilen..][..ilen], &mut out.data[n * olen..][..olen]);
        conv_forward_image(Isa::detect(), s, g, src, kernel, bias, dst, true);
    }
    Ok(out)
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
    check_params(s, kernel, grad_bias)?;
    check_params(s, grad_kernel, grad_bias)?;
    let g = geom(s, input)?;
    check_shape("conv2d grad_out", grad_out, [input.n, g.ho, g.wo, s.cout])?;
    if s.relu {
        check_shape("conv2d output", output, [input.n, g.ho, g.wo, s.cout])?;
    }
    let isa = Isa::detect();
    let mut kt = Vec::new();
    transpose_kernel(s.kh, s.kw, s.cin, s.cout, kernel, &mut kt);
    let mut masked = grad_out.data.clone();
    if s.relu {
        relu_mask(&output.data, &grad_out.data, &mut masked);
    }
    let mut grad_in = Nhwc::zeros(input.n, g.h, g.w, s.cin);
    let (ilen, olen) = (g.h * g.w * s.cin, g.ho * g.wo * s.cout);
    for n in 0..input.n {
        let gi = &masked[n * olen..][..olen];
        let src = &input.data[n * ilen..][..ilen];
        conv_input_grad_image(
            isa,
            s,
            g,
            gi,
            &kt,
            &mut grad_in.data[n * ilen..][..ilen],
            false,
            true,
        );
        conv_weight_grad_image(isa, s, g, src, gi, grad_kernel, grad_bias);
    }
    Ok(grad_in)
}
