//! The U-Net: a fixed graph of fused layers over per-image workspaces.
//!
//! Each image of a batch gets its own reusable [`ImageState`] (activations, gradients,
//! scratch), so a batch runs images in parallel with no allocation after the first step, and a
//! single image runs the rows of each layer in parallel instead. Per-image parameter gradients
//! are summed over the batch in image order, so results do not depend on the thread count.

use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use rayon::prelude::*;

use super::conv::{Conv2dSpec, Geom, Padding, conv_forward_image};
use super::error::{NnError, Result};
use super::param::{Network, Param, Trainable};
use super::pool::{PoolSpec, max_pool_image};
use super::simd::Isa;
use super::sparse::{SparseScratch, sparse_first_layers};
use super::tensor::Nhwc;
use super::unet_config::UNetConfig;
use super::upconv::{UpConvScratch, UpConvSpec, UpConvWeights, upconv_forward_image};

/// In the published PeTra models the upsampled channels come first in each concatenation.
pub(crate) const LOW_FIRST: bool = true;

/// One node of the graph; buffers are numbered in creation order, buffer 0 is the input.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Layer {
    /// Dense convolution `conv` (index into the convolutions) from buffer `input`.
    Conv { conv: usize, spec: Conv2dSpec, input: usize, out: usize },
    /// Max pooling.
    Pool { spec: PoolSpec, input: usize, out: usize },
    /// Fused upsample + concatenate + convolution.
    Up { conv: usize, spec: UpConvSpec, low: usize, skip: usize, out: usize },
}

/// Activations and gradients of one image, reused across steps.
#[derive(Debug, Clone, Default)]
pub(crate) struct ImageState {
    pub acts: Vec<Vec<f32>>,
    pub grads: Vec<Vec<f32>>,
    pub masked: Vec<f32>,
    pub scratch: UpConvScratch,
    pub sparse: SparseScratch,
    /// Parameter gradients of this image, in parameter order.
    pub pgrad: Vec<Vec<f32>>,
}

/// The U-Net, with Keras-named parameters `conv2d_N/kernel` `[kh, kw, in, out]` and
/// `conv2d_N/bias` `[out]` (kernel then bias, in layer order).
#[derive(Debug, Clone)]
pub struct UNet {
    pub(crate) config: UNetConfig,
    pub(crate) params: Vec<Param>,
    pub(crate) layers: Vec<Layer>,
    /// `(h, w, c)` of every buffer.
    pub(crate) dims: Vec<(usize, usize, usize)>,
    pub(crate) states: Vec<ImageState>,
    /// Batch size of the last `forward_train` (0: none pending).
    pub(crate) cached_n: usize,
    pub(crate) logits: Nhwc,
    /// Derived kernel layouts of the `Up` layers, by convolution index.
    pub(crate) up_weights: Vec<UpConvWeights>,
    /// Transposed kernels for the input-gradient pass, by convolution index.
    pub(crate) transposed: Vec<Vec<f32>>,
    pub(crate) isa: Isa,
    /// Use the exact sparse path for the first two layers when the input allows it.
    pub(crate) sparse_input: bool,
}

fn build_graph(c: &UNetConfig) -> (Vec<Layer>, Vec<(usize, usize, usize)>) {
    let mut layers = Vec::new();
    let mut dims = vec![(c.input_size_px, c.input_size_px, c.in_channels)];
    let (mut cur, mut conv) = (0, 0);
    let mut skips = Vec::new();
    let add_conv = |layers: &mut Vec<Layer>,
                    dims: &mut Vec<_>,
                    input: usize,
                    cout: usize,
                    conv: &mut usize| {
        let (h, w, cin) = dims[input];
        let spec = Conv2dSpec::same3x3(cin, cout, true);
        dims.push((h, w, cout));
        layers.push(Layer::Conv { conv: *conv, spec, input, out: dims.len() - 1 });
        *conv += 1;
        dims.len() - 1
    };
    for l in 0..c.depth {
        cur = add_conv(&mut layers, &mut dims, cur, c.channels(l), &mut conv);
        cur = add_conv(&mut layers, &mut dims, cur, c.channels(l), &mut conv);
        if l + 1 < c.depth {
            skips.push(cur);
            let (h, w, ch) = dims[cur];
            let spec = PoolSpec { k: c.pool, stride: c.pool };
            dims.push((h / c.pool, w / c.pool, ch));
            layers.push(Layer::Pool { spec, input: cur, out: dims.len() - 1 });
            cur = dims.len() - 1;
        }
    }
    for l in (0..c.depth - 1).rev() {
        let skip = skips[l];
        let (h, w, c_skip) = dims[skip];
        let spec = UpConvSpec {
            k: c.pool,
            c_low: dims[cur].2,
            c_skip,
            cout: c.channels(l),
            low_first: LOW_FIRST,
            relu: true,
        };
        dims.push((h, w, spec.cout));
        layers.push(Layer::Up { conv, spec, low: cur, skip, out: dims.len() - 1 });
        conv += 1;
        cur = dims.len() - 1;
        cur = add_conv(&mut layers, &mut dims, cur, c.channels(l), &mut conv);
    }
    let (h, w, cin) = dims[cur];
    let spec = Conv2dSpec { kh: 1, kw: 1, cin, cout: 1, padding: Padding::Same, relu: false };
    dims.push((h, w, 1));
    layers.push(Layer::Conv { conv, spec, input: cur, out: dims.len() - 1 });
    (layers, dims)
}

impl UNet {
    /// A network with Keras' default initialisation: Glorot-uniform kernels
    /// (`±sqrt(6 / (fan_in + fan_out))`, fans = `kh kw in` and `kh kw out`) drawn in parameter
    /// order from `StdRng::seed_from_u64(seed)`, zero biases.
    pub fn new(config: UNetConfig, seed: u64) -> Result<Self> {
        config.validate()?;
        let mut rng = StdRng::seed_from_u64(seed);
        let mut params = Vec::new();
        for (i, s) in config.kernel_shapes().into_iter().enumerate() {
            let (rf, n) = (s[0] * s[1], s.iter().product::<usize>());
            let limit = (6.0 / (rf * (s[2] + s[3])) as f64).sqrt() as f32;
            let kernel = (0..n).map(|_| rng.random_range(-limit..limit)).collect();
            params.push(Param::new(format!("conv2d_{}/kernel", i + 1), s.to_vec(), kernel));
            params.push(Param::new(format!("conv2d_{}/bias", i + 1), vec![s[3]], vec![0.0; s[3]]));
        }
        let (layers, dims) = build_graph(&config);
        let nconv = config.num_convs();
        Ok(Self {
            config,
            params,
            layers,
            dims,
            states: Vec::new(),
            cached_n: 0,
            logits: Nhwc::default(),
            up_weights: vec![UpConvWeights::default(); nconv],
            transposed: vec![Vec::new(); nconv],
            isa: Isa::detect(),
            sparse_input: true,
        })
    }

    /// The sizes this network was built with.
    pub fn config(&self) -> &UNetConfig {
        &self.config
    }

    /// Kernel and bias of convolution `conv` (0-based).
    pub(crate) fn conv_params(&self, conv: usize) -> (&[f32], &[f32]) {
        (&self.params[2 * conv].value, &self.params[2 * conv + 1].value)
    }

    fn check_input(&self, input: &Nhwc) -> Result<()> {
        let s = self.config.input_size_px;
        let expected = vec![input.n, s, s, self.config.in_channels];
        let got = vec![input.n, input.h, input.w, input.c];
        if got != expected || input.data.len() != expected.iter().product::<usize>() || input.n == 0
        {
            return Err(NnError::Shape { what: "U-Net input".into(), expected, got });
        }
        Ok(())
    }

    fn ensure_states(&mut self, n: usize) {
        while self.states.len() < n {
            let acts = self.dims.iter().map(|&(h, w, c)| vec![0.0; h * w * c]).collect();
            let grads = self.dims.iter().map(|&(h, w, c)| vec![0.0; h * w * c]).collect();
            let max = self.dims.iter().map(|&(h, w, c)| h * w * c).max().unwrap_or(0);
            let pgrad = self.params.iter().map(|p| vec![0.0; p.len()]).collect();
            self.states.push(ImageState {
                acts,
                grads,
                masked: vec![0.0; max],
                scratch: UpConvScratch::default(),
                sparse: SparseScratch::default(),
                pgrad,
            });
        }
    }

    /// Runs the forward pass of every image into the states and gathers the logits.
    fn run_forward(&mut self, input: &Nhwc) -> Result<()> {
        self.check_input(input)?;
        let n = input.n;
        self.ensure_states(n);
        for layer in &self.layers {
            if let Layer::Up { conv, spec, .. } = *layer {
                let kernel = &self.params[2 * conv].value;
                self.up_weights[conv].prepare(&spec, kernel);
            }
        }
        let per = input.len() / n;
        let mut states = std::mem::take(&mut self.states);
        let net = &*self;
        let run = |(img, st): (&[f32], &mut ImageState), par: bool| {
            st.acts[0].copy_from_slice(img);
            net.forward_image(st, par);
        };
        if n == 1 {
            run((&input.data[..per], &mut states[0]), true);
        } else {
            input.data.par_chunks(per).zip(states[..n].par_iter_mut()).for_each(|x| run(x, false));
        }
        self.states = states;
        let s = self.config.input_size_px;
        self.logits.resize(n, s, s, 1);
        let last = self.dims.len() - 1;
        for (dst, st) in self.logits.data.chunks_mut(s * s).zip(&self.states) {
            dst.copy_from_slice(&st.acts[last]);
        }
        Ok(())
    }

    fn forward_image(&self, st: &mut ImageState, par: bool) {
        let skip = if self.try_sparse(st, par) { 2 } else { 0 };
        for layer in &self.layers[skip..] {
            match *layer {
                Layer::Conv { conv, spec, input, out } => {
                    let (h, w, _) = self.dims[input];
                    let (ho, wo, _) = self.dims[out];
                    let (k, b) = self.conv_params(conv);
                    let (src, dst) = split(&mut st.acts, input, out);
                    conv_forward_image(self.isa, &spec, Geom { h, w, ho, wo }, src, k, b, dst, par);
                }
                Layer::Pool { spec, input, out } => {
                    let (h, w, c) = self.dims[input];
                    let (src, dst) = split(&mut st.acts, input, out);
                    max_pool_image(spec, h, w, c, src, dst);
                }
                Layer::Up { conv, spec, low, skip, out } => {
                    let (hl, wl, _) = self.dims[low];
                    let b = &self.params[2 * conv + 1].value;
                    let (before, after) = st.acts.split_at_mut(out);
                    upconv_forward_image(
                        self.isa,
                        &spec,
                        &self.up_weights[conv],
                        hl,
                        wl,
                        &before[low],
                        &before[skip],
                        b,
                        &mut after[0],
                        par,
                    );
                }
            }
        }
    }

    /// Runs the first two layers with the sparse shortcut if the graph and the input allow it.
    fn try_sparse(&self, st: &mut ImageState, par: bool) -> bool {
        let (
            Some(Layer::Conv { spec: s1, input: 0, out: 1, .. }),
            Some(Layer::Conv { spec: s2, input: 1, out: 2, .. }),
        ) = (self.layers.first(), self.layers.get(1))
        else {
            return false;
        };
        if !self.sparse_input {
            return false;
        }
        let (h, w, _) = self.dims[0];
        let (a, rest) = st.acts.split_at_mut(1);
        let (o1, o2) = rest.split_at_mut(1);
        sparse_first_layers(
            self.isa,
            [s1, s2],
            h,
            w,
            &a[0],
            [self.conv_params(0), self.conv_params(1)],
            [&mut o1[0], &mut o2[0]],
            &mut st.sparse,
            par,
        )
    }

    /// Enables (default) or disables the exact sparse computation of the first two layers
    /// for mostly-constant inputs; the results are bit-identical either way.
    pub fn set_sparse_input(&mut self, enabled: bool) {
        self.sparse_input = enabled;
    }

    /// [`Network::forward_train`] returning an error on a wrongly shaped input.
    pub fn try_forward_train(&mut self, input: &Nhwc) -> Result<&Nhwc> {
        self.cached_n = 0;
        self.run_forward(input)?;
        self.cached_n = input.n;
        Ok(&self.logits)
    }

    /// [`Network::forward`] returning an error on a wrongly shaped input.
    pub fn try_forward(&mut self, input: &Nhwc) -> Result<Nhwc> {
        self.cached_n = 0;
        self.run_forward(input)?;
        Ok(self.logits.clone())
    }
}

/// `(&bufs[input], &mut bufs[out])` for `input < out`.
pub(crate) fn split(bufs: &mut [Vec<f32>], input: usize, out: usize) -> (&[f32], &mut [f32]) {
    let (before, after) = bufs.split_at_mut(out);
    (&before[input], &mut after[0])
}

impl Trainable for UNet {
    fn params(&self) -> &[Param] {
        &self.params
    }
    fn params_mut(&mut self) -> &mut [Param] {
        &mut self.params
    }
}

impl Network for UNet {
    /// # Panics
    /// If `input` is not `[n, size, size, in_channels]` with `n >= 1` (use
    /// [`UNet::try_forward_train`] to get an error instead).
    fn forward_train(&mut self, input: &Nhwc) -> &Nhwc {
        if let Err(e) = self.run_forward(input) {
            panic!("UNet::forward_train: {e}");
        }
        self.cached_n = input.n;
        &self.logits
    }
    /// # Panics
    /// If no `forward_train` preceded it or `grad_logits` has another shape than its logits
    /// (use [`UNet::try_backward`] to get an error instead).
    fn backward(&mut self, grad_logits: &Nhwc) {
        if let Err(e) = self.try_backward(grad_logits) {
            panic!("UNet::backward: {e}");
        }
    }
    /// # Panics
    /// As [`Network::forward_train`] (use [`UNet::try_forward`] to get an error instead).
    fn forward(&mut self, input: &Nhwc) -> Nhwc {
        match self.try_forward(input) {
            Ok(out) => out,
            Err(e) => panic!("UNet::forward: {e}"),
        }
    }
}
