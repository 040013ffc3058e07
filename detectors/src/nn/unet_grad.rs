//! The U-Net backward pass: per image in reverse layer order, then a fixed-order batch sum.

use rayon::prelude::*;

use super::conv::{
    Geom, conv_input_grad_image, conv_input_grad_masked, conv_weight_grad_image, relu_mask,
    transpose_kernel,
};
use super::error::{NnError, Result};
use super::pool::max_pool_backward_image;
use super::tensor::Nhwc;
use super::unet::{ImageState, Layer, UNet};
use super::upconv::{upconv_input_grad_image, upconv_weight_grad_image};

impl UNet {
    /// [`crate::nn::Network::backward`] returning an error when no forward pass is pending or
    /// `grad_logits` does not match its logits.
    pub fn try_backward(&mut self, grad_logits: &Nhwc) -> Result<()> {
        let n = self.cached_n;
        let l = &self.logits;
        let expected = vec![l.n, l.h, l.w, l.c];
        let got = vec![grad_logits.n, grad_logits.h, grad_logits.w, grad_logits.c];
        if n == 0 || got != expected || grad_logits.data.len() != l.data.len() {
            return Err(NnError::Shape {
                what: "U-Net grad_logits (after forward_train)".into(),
                expected,
                got,
            });
        }
        for layer in &self.layers {
            if let Layer::Conv { conv, spec, .. } = *layer {
                let kernel = &self.params[2 * conv].value;
                transpose_kernel(
                    spec.kh,
                    spec.kw,
                    spec.cin,
                    spec.cout,
                    kernel,
                    &mut self.transposed[conv],
                );
            }
        }
        let per = grad_logits.len() / n;
        let premasked = self.premasked();
        let mut states = std::mem::take(&mut self.states);
        let net = &*self;
        if n == 1 {
            net.backward_image(&mut states[0], &grad_logits.data, &premasked, true);
        } else {
            grad_logits
                .data
                .par_chunks(per)
                .zip(states[..n].par_iter_mut())
                .for_each(|(g, st)| net.backward_image(st, g, &premasked, false));
        }
        // Sum the per-image gradients in image order, in parallel over parameter chunks.
        const CHUNK: usize = 4096;
        for (pi, p) in self.params.iter_mut().enumerate() {
            p.grad.par_chunks_mut(CHUNK).enumerate().for_each(|(ci, dst)| {
                for st in &states[..n] {
                    let src = &st.pgrad[pi][ci * CHUNK..][..dst.len()];
                    dst.iter_mut().zip(src).for_each(|(d, s)| *d += s);
                }
            });
        }
        self.states = states;
        self.cached_n = 0;
        Ok(())
    }

    /// Which tensors' gradients arrive already passed back through the ReLU that produced
    /// them: those read by one convolution only, which writes their gradient masked
    /// ([`conv_input_grad_masked`]), so their producer skips [`relu_mask`].
    pub(crate) fn premasked(&self) -> Vec<bool> {
        let n = self.dims.len();
        let (mut readers, mut by_conv, mut relu_out) = (vec![0; n], vec![false; n], vec![false; n]);
        for layer in &self.layers {
            match *layer {
                Layer::Conv { spec, input, out, .. } => {
                    readers[input] += 1;
                    by_conv[input] = true;
                    relu_out[out] = spec.relu;
                }
                Layer::Pool { input, .. } => readers[input] += 1,
                Layer::Up { spec, low, skip, out, .. } => {
                    readers[low] += 1;
                    readers[skip] += 1;
                    relu_out[out] = spec.relu;
                }
            }
        }
        (0..n).map(|t| readers[t] == 1 && by_conv[t] && relu_out[t]).collect()
    }

    fn backward_image(
        &self,
        st: &mut ImageState,
        grad_logits: &[f32],
        premasked: &[bool],
        par: bool,
    ) {
        let last = self.dims.len() - 1;
        st.grads[last].copy_from_slice(grad_logits);
        st.pgrad.iter_mut().for_each(|g| g.iter_mut().for_each(|v| *v = 0.0));
        let mut has_grad = vec![false; self.dims.len()];
        has_grad[last] = true;
        for layer in self.layers.iter().rev() {
            match *layer {
                Layer::Conv { conv, spec, input, out } => {
                    let (h, w, _) = self.dims[input];
                    let (ho, wo, _) = self.dims[out];
                    let geom = Geom { h, w, ho, wo };
                    let len = ho * wo * spec.cout;
                    // The output gradient through this layer's ReLU: masked here, or already
                    // by the layer that wrote it. The head has no ReLU.
                    let (below, above) = st.grads.split_at_mut(out);
                    let gout = if spec.relu && !premasked[out] {
                        relu_mask(&st.acts[out], &above[0], &mut st.masked[..len]);
                        &st.masked[..len]
                    } else {
                        &above[0][..len]
                    };
                    let (dk, db) = pair(&mut st.pgrad, 2 * conv);
                    conv_weight_grad_image(self.isa, &spec, geom, &st.acts[input], gout, dk, db);
                    if input != 0 {
                        let (kt, gin) = (&self.transposed[conv], &mut below[input]);
                        if premasked[input] {
                            assert!(!has_grad[input], "a premasked gradient has one writer");
                            let act = &st.acts[input];
                            conv_input_grad_masked(self.isa, &spec, geom, gout, kt, gin, act, par);
                        } else {
                            let acc = has_grad[input];
                            conv_input_grad_image(self.isa, &spec, geom, gout, kt, gin, acc, par);
                        }
                        has_grad[input] = true;
                    }
                }
                Layer::Pool { spec, input, out } => {
                    let (h, w, c) = self.dims[input];
                    if !has_grad[input] {
                        st.grads[input].iter_mut().for_each(|v| *v = 0.0);
                    }
                    let (before, after) = st.grads.split_at_mut(out);
                    let (gin, gout) = (&mut before[input], &after[0]);
                    max_pool_backward_image(
                        spec,
                        h,
                        w,
                        c,
                        &st.acts[input],
                        &st.acts[out],
                        gout,
                        gin,
                    );
                    has_grad[input] = true;
                }
                Layer::Up { conv, spec, low, skip, out } => {
                    let (hl, wl, _) = self.dims[low];
                    let (ho, wo, _) = self.dims[out];
                    let len = ho * wo * spec.cout;
                    // Lent out of `grads` while the input gradients are written (no input
                    // is the output), and put back below.
                    let gbuf = std::mem::take(&mut st.grads[out]);
                    let masked = if premasked[out] {
                        &gbuf[..len]
                    } else {
                        relu_mask(&st.acts[out], &gbuf, &mut st.masked[..len]);
                        &st.masked[..len]
                    };
                    let (dk, db) = pair(&mut st.pgrad, 2 * conv);
                    upconv_weight_grad_image(
                        self.isa,
                        &spec,
                        hl,
                        wl,
                        &st.acts[low],
                        &st.acts[skip],
                        masked,
                        &mut st.scratch,
                        dk,
                        db,
                    );
                    let (gl, gs) = two_mut(&mut st.grads, low, skip);
                    upconv_input_grad_image(
                        self.isa,
                        &spec,
                        &self.up_weights[conv],
                        hl,
                        wl,
                        masked,
                        Some(gl),
                        Some(gs),
                        [has_grad[low], has_grad[skip]],
                        par,
                    );
                    has_grad[low] = true;
                    has_grad[skip] = true;
                    st.grads[out] = gbuf;
                }
            }
        }
    }
}

/// `(&mut v[i], &mut v[i + 1])`.
fn pair(v: &mut [Vec<f32>], i: usize) -> (&mut [f32], &mut [f32]) {
    let (a, b) = v[i..].split_at_mut(1);
    (&mut a[0], &mut b[0])
}

/// Two distinct mutable buffers.
fn two_mut(v: &mut [Vec<f32>], a: usize, b: usize) -> (&mut [f32], &mut [f32]) {
    assert_ne!(a, b);
    if a < b {
        let (x, y) = v.split_at_mut(b);
        (&mut x[a], &mut y[0])
    } else {
        let (x, y) = v.split_at_mut(a);
        (&mut y[0], &mut x[b])
    }
}
