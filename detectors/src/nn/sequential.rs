//! A plain feed-forward chain of convolutions and max poolings, the shape of the pallet
//! networks (thesis Tables 5.3 and 5.4). A fully connected layer is a `valid` convolution whose
//! kernel covers its whole input (output `1 × 1 × units`), so every layer runs on the same
//! exact kernels as the U-Net.

use rand::{RngExt, SeedableRng, rngs::StdRng};
use serde::{Deserialize, Serialize};

use std::cell::RefCell;

use super::conv::{
    Conv2dGrads, Conv2dSpec, Padding, conv2d_backward_into, conv2d_on_background_into,
};
use super::error::{NnError, Result};
use super::pool::{PoolSpec, max_pool_backward, max_pool_on_background_into};
use super::{Network, Nhwc, Param, Trainable};

thread_local! {
    /// Activation buffers of this thread's finished [`Sequential::try_forward`] calls, reused by
    /// the next: a fresh buffer of megabytes comes as fresh pages, each faulted in on first
    /// write (the patch network's 19 proposals make three 3 MB activations a frame).
    static SCRATCH: RefCell<Vec<Nhwc>> = const { RefCell::new(Vec::new()) };
}

/// One layer of a [`Sequential`] network.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum LayerSpec {
    /// Convolution `k × k`, `units` filters, stride 1, `same` (`pad: true`) or `valid`, ReLU
    /// fused when `relu`.
    Conv {
        /// Kernel size.
        k: usize,
        /// Output channels.
        units: usize,
        /// `same` padding (the thesis' "pad 1" for 3×3).
        pad: bool,
        /// ReLU after the bias.
        relu: bool,
    },
    /// Max pooling `k × k` with stride `stride`.
    MaxPool {
        /// Window.
        k: usize,
        /// Stride.
        stride: usize,
    },
    /// Fully connected over the whole input (a `valid` convolution as large as its input).
    Dense {
        /// Output units.
        units: usize,
        /// ReLU after the bias.
        relu: bool,
    },
}

/// Input shape and layers of a [`Sequential`] network.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SequentialConfig {
    /// `[h, w, c]` of one input image.
    pub input: [usize; 3],
    /// Layers in order.
    pub layers: Vec<LayerSpec>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Op {
    Conv { spec: Conv2dSpec, param: usize },
    Pool(PoolSpec),
}

impl SequentialConfig {
    /// Resolves every layer's shape; an error names the first layer that does not fit.
    fn resolve(&self) -> Result<(Vec<Op>, Vec<[usize; 3]>)> {
        let bad = |i: usize, why: String| NnError::Shape {
            what: format!("sequential layer {i}: {why}"),
            expected: vec![],
            got: vec![],
        };
        let [h0, w0, c0] = self.input;
        if h0 == 0 || w0 == 0 || c0 == 0 {
            return Err(bad(0, format!("empty input shape {:?}", self.input)));
        }
        if self.layers.is_empty() {
            return Err(bad(0, "no layers".into()));
        }
        let (mut ops, mut dims) = (Vec::new(), vec![self.input]);
        let mut params = 0;
        for (i, layer) in self.layers.iter().enumerate() {
            let [h, w, c] = *dims.last().expect("input dims");
            let (op, out) = match *layer {
                LayerSpec::Conv { k, units, pad, relu } => {
                    let padding = if pad { Padding::Same } else { Padding::Valid };
                    let spec = Conv2dSpec { kh: k, kw: k, cin: c, cout: units, padding, relu };
                    let Some((ho, wo)) = spec.out_size(h, w).filter(|_| k > 0 && units > 0) else {
                        return Err(bad(i, format!("conv {k}×{k}×{units} on {h}×{w}×{c}")));
                    };
                    (Op::Conv { spec, param: params }, [ho, wo, units])
                }
                LayerSpec::Dense { units, relu } => {
                    if units == 0 {
                        return Err(bad(i, "dense layer without units".into()));
                    }
                    let spec = Conv2dSpec {
                        kh: h,
                        kw: w,
                        cin: c,
                        cout: units,
                        padding: Padding::Valid,
                        relu,
                    };
                    (Op::Conv { spec, param: params }, [1, 1, units])
                }
                LayerSpec::MaxPool { k, stride } => {
                    let spec = PoolSpec { k, stride };
                    let Some((ho, wo)) = spec.out_size(h, w) else {
                        return Err(bad(i, format!("max-pool {k}/{stride} on {h}×{w}")));
                    };
                    (Op::Pool(spec), [ho, wo, c])
                }
            };
            if matches!(op, Op::Conv { .. }) {
                params += 2;
            }
            ops.push(op);
            dims.push(out);
        }
        Ok((ops, dims))
    }
}

/// A feed-forward network of [`LayerSpec`]s with exact backward passes. Its logits are the
/// last layer's output (`[n, h, w, units]`).
#[derive(Debug, Clone)]
pub struct Sequential {
    config: SequentialConfig,
    ops: Vec<Op>,
    params: Vec<Param>,
    /// Activations of the last `forward_train`: `acts[0]` is the input, `acts[i + 1]` the
    /// output of layer `i`.
    acts: Vec<Nhwc>,
}

impl Sequential {
    /// A network with Glorot-uniform kernels drawn in layer order from `seed`, zero biases.
    pub fn new(config: SequentialConfig, seed: u64) -> Result<Self> {
        let (ops, _) = config.resolve()?;
        let mut rng = StdRng::seed_from_u64(seed);
        let mut params = Vec::new();
        for (i, op) in ops.iter().enumerate() {
            if let Op::Conv { spec, .. } = op {
                let rf = spec.kh * spec.kw;
                let limit = (6.0 / (rf * (spec.cin + spec.cout)) as f64).sqrt() as f32;
                let n = spec.kernel_len();
                let kernel = (0..n).map(|_| rng.random_range(-limit..limit)).collect();
                let shape = vec![spec.kh, spec.kw, spec.cin, spec.cout];
                params.push(Param::new(format!("layer_{i}/kernel"), shape, kernel));
                params.push(Param::new(
                    format!("layer_{i}/bias"),
                    vec![spec.cout],
                    vec![0.0; spec.cout],
                ));
            }
        }
        Ok(Self { config, ops, params, acts: Vec::new() })
    }

    /// The configuration.
    pub fn config(&self) -> &SequentialConfig {
        &self.config
    }

    /// Layer `op` on `x`, whose pixels mostly hold `bg` (one value per channel), into `out`
    /// (its buffer reused); returns the output's background. The background only decides
    /// which pixels a convolution or pooling may skip (see
    /// [`conv2d_on_background`](super::conv2d_on_background)): the bits
    /// do not depend on it. It starts at zero (the scan images are zero but for the returns).
    fn layer_into(&self, op: &Op, x: &Nhwc, bg: &[f32], out: &mut Nhwc) -> Result<Vec<f32>> {
        match *op {
            Op::Conv { spec, param } => {
                let (kernel, bias) = (&self.params[param].value, &self.params[param + 1].value);
                conv2d_on_background_into(x, bg, kernel, bias, &spec, out)
            }
            Op::Pool(spec) => max_pool_on_background_into(x, bg, spec, out),
        }
    }

    fn check_input(&self, input: &Nhwc) -> Result<()> {
        let [h, w, c] = self.config.input;
        if [input.h, input.w, input.c] != [h, w, c] {
            return Err(NnError::Shape {
                what: "sequential input".into(),
                expected: vec![input.n, h, w, c],
                got: vec![input.n, input.h, input.w, input.c],
            });
        }
        Ok(())
    }

    /// Inference, with shape errors reported instead of panicking. The activations live in
    /// buffers kept per thread between calls (`SCRATCH`).
    pub fn try_forward(&self, input: &Nhwc) -> Result<Nhwc> {
        self.check_input(input)?;
        let mut spare = SCRATCH.with(|s| std::mem::take(&mut *s.borrow_mut()));
        let mut bg = vec![0.0; input.c];
        let mut last: Option<Nhwc> = None;
        let mut result = Ok(());
        for (i, op) in self.ops.iter().enumerate() {
            // The output leaves with the caller: a fresh buffer, sized to it.
            let last_layer = i + 1 == self.ops.len();
            let mut out =
                if last_layer { Nhwc::default() } else { spare.pop().unwrap_or_default() };
            match self.layer_into(op, last.as_ref().unwrap_or(input), &bg, &mut out) {
                Ok(next) => bg = next,
                Err(e) => {
                    result = Err(e);
                    spare.push(out);
                    break;
                }
            }
            spare.extend(last.replace(out));
        }
        let output = result.map(|()| last.take().expect("a network has layers"));
        spare.extend(last);
        SCRATCH.with(|s| *s.borrow_mut() = spare);
        output
    }

    /// Forward pass keeping activations for [`Sequential::try_backward`].
    pub fn try_forward_train(&mut self, input: &Nhwc) -> Result<&Nhwc> {
        self.check_input(input)?;
        let mut acts = std::mem::take(&mut self.acts);
        acts.clear();
        acts.push(input.clone());
        let mut bg = vec![0.0; input.c];
        for op in &self.ops {
            let mut next = Nhwc::default();
            bg = self.layer_into(op, acts.last().expect("input"), &bg, &mut next)?;
            acts.push(next);
        }
        self.acts = acts;
        Ok(self.acts.last().expect("output"))
    }

    /// Backward pass from the gradient of the logits of the last forward_train.
    pub fn try_backward(&mut self, grad_logits: &Nhwc) -> Result<()> {
        if self.acts.len() != self.ops.len() + 1 {
            return Err(NnError::Shape {
                what: "sequential backward without a forward_train".into(),
                expected: vec![self.ops.len() + 1],
                got: vec![self.acts.len()],
            });
        }
        let mut grad = grad_logits.clone();
        for (i, op) in self.ops.iter().enumerate().rev() {
            let (x, y) = (&self.acts[i], &self.acts[i + 1]);
            grad = match *op {
                Op::Conv { spec, param } => {
                    let (head, tail) = self.params.split_at_mut(param + 1);
                    let kernel = &mut head[param];
                    let bias = &mut tail[0];
                    // The first layer's input gradient would go nowhere: skipped.
                    let grads = Conv2dGrads {
                        kernel: &mut kernel.grad,
                        bias: &mut bias.grad,
                        input: i > 0,
                    };
                    conv2d_backward_into(x, &kernel.value, &spec, y, &grad, grads)?
                        .unwrap_or_default()
                }
                Op::Pool(spec) => max_pool_backward(x, y, &grad, spec)?,
            };
        }
        Ok(())
    }
}

impl Trainable for Sequential {
    fn params(&self) -> &[Param] {
        &self.params
    }
    fn params_mut(&mut self) -> &mut [Param] {
        &mut self.params
    }
}

impl Network for Sequential {
    fn forward_train(&mut self, input: &Nhwc) -> &Nhwc {
        match self.try_forward_train(input) {
            Ok(_) => self.acts.last().expect("output"),
            Err(e) => panic!("Sequential::forward_train: {e}"),
        }
    }
    fn backward(&mut self, grad_logits: &Nhwc) {
        if let Err(e) = self.try_backward(grad_logits) {
            panic!("Sequential::backward: {e}");
        }
    }
    fn forward(&mut self, input: &Nhwc) -> Nhwc {
        self.try_forward(input).unwrap_or_else(|e| panic!("Sequential::forward: {e}"))
    }
    fn input_shape(&self) -> Option<[usize; 3]> {
        Some(self.config.input)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::Loss;

    fn tiny() -> SequentialConfig {
        SequentialConfig {
            input: [6, 6, 2],
            layers: vec![
                LayerSpec::Conv { k: 3, units: 3, pad: true, relu: true },
                LayerSpec::MaxPool { k: 3, stride: 1 },
                LayerSpec::Dense { units: 4, relu: true },
                LayerSpec::Dense { units: 2, relu: false },
            ],
        }
    }

    fn input(seed: u64) -> Nhwc {
        let mut rng = StdRng::seed_from_u64(seed);
        let data = (0..2 * 6 * 6 * 2).map(|_| rng.random_range(-1.0f32..1.0)).collect();
        Nhwc::from_vec(2, 6, 6, 2, data)
    }

    /// Inference reuses this thread's activation buffers: with the buffers left full of NaN,
    /// passes of different networks and batch sizes in turn (a bigger then a smaller batch)
    /// give the bits of the training forward, which allocates afresh, so every value is
    /// overwritten; an error in between loses nothing. The patch-like input is zero but for a
    /// box, so the background fills are used.
    #[test]
    fn reused_buffers_change_no_bit() {
        let mut a = Sequential::new(tiny(), 1).unwrap();
        let mut b = Sequential::new(patch_like(), 2).unwrap();
        for p in a.params_mut().iter_mut().chain(b.params_mut()) {
            p.value.iter_mut().enumerate().for_each(|(i, v)| *v += 0.01 * (i % 7) as f32 - 0.02);
        }
        let bits = |t: &Nhwc| t.data.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        let big = input(3);
        let small = Nhwc::from_vec(1, 6, 6, 2, input(4).data[..72].to_vec());
        let mut pb = Nhwc::zeros(2, 8, 8, 3);
        for (i, v) in pb.data.iter_mut().enumerate() {
            let (y, x) = ((i / 24) % 8, (i / 3) % 8);
            if (2..5).contains(&y) && (3..6).contains(&x) {
                *v = ((i * 37) % 11) as f32 * 0.1;
            }
        }
        let want = [bits(a.clone().forward_train(&big)), bits(a.clone().forward_train(&small))];
        let want_b = bits(b.clone().forward_train(&pb));
        let garbage = || Nhwc::from_vec(1, 1, 1, 4096, vec![f32::NAN; 4096]);
        SCRATCH.with(|s| *s.borrow_mut() = (0..6).map(|_| garbage()).collect());
        for round in 0..3 {
            assert_eq!(bits(&b.try_forward(&pb).unwrap()), want_b, "round {round}");
            assert_eq!(bits(&a.try_forward(&big).unwrap()), want[0], "round {round}");
            assert!(a.try_forward(&pb).is_err());
            assert_eq!(bits(&a.try_forward(&small).unwrap()), want[1], "round {round}");
        }
    }

    fn patch_like() -> SequentialConfig {
        SequentialConfig {
            input: [8, 8, 3],
            layers: vec![
                LayerSpec::Conv { k: 3, units: 5, pad: true, relu: true },
                LayerSpec::Conv { k: 3, units: 5, pad: true, relu: true },
                LayerSpec::MaxPool { k: 3, stride: 1 },
                LayerSpec::Dense { units: 3, relu: true },
                LayerSpec::Dense { units: 2, relu: false },
            ],
        }
    }

    #[test]
    fn shapes_and_parameter_count() {
        let net = Sequential::new(tiny(), 1).unwrap();
        // conv 3·3·2·3 + 3, dense 4·4·3·4 + 4, dense 1·1·4·2 + 2
        assert_eq!(net.num_params(), 57 + 196 + 10);
        let out = net.try_forward(&input(2)).unwrap();
        assert_eq!([out.n, out.h, out.w, out.c], [2, 1, 1, 2]);
        let bad = Nhwc::zeros(1, 5, 6, 2);
        assert!(net.try_forward(&bad).unwrap_err().to_string().contains("sequential input"));
        let mut too_small = tiny();
        too_small.layers.insert(0, LayerSpec::MaxPool { k: 7, stride: 1 });
        let err = Sequential::new(too_small, 1).unwrap_err().to_string();
        assert!(err.contains("layer 0"), "{err}");
    }

    /// Every parameter gradient (softmax cross-entropy through dense, pool and conv layers)
    /// matches central finite differences.
    #[test]
    fn gradients_match_finite_differences() {
        let mut net = Sequential::new(tiny(), 3).unwrap();
        let x = input(4);
        let target = Nhwc::from_vec(2, 1, 1, 2, vec![1.0, 0.0, 0.0, 1.0]);
        let loss = Loss::SoftmaxCrossEntropy;
        let mut grad = Nhwc::default();
        net.zero_grad();
        let logits = net.try_forward_train(&x).unwrap().clone();
        loss.compute(&logits, &target, &mut grad).unwrap();
        net.try_backward(&grad).unwrap();
        let analytic: Vec<Vec<f32>> = net.params().iter().map(|p| p.grad.clone()).collect();
        let h = 1e-3f32;
        let mut scratch = Nhwc::default();
        for (pi, g) in analytic.iter().enumerate() {
            for (k, &an) in g.iter().enumerate().step_by(3) {
                let orig = net.params()[pi].value[k];
                net.params_mut()[pi].value[k] = orig + h;
                let lp = loss.compute(&net.try_forward(&x).unwrap(), &target, &mut scratch);
                net.params_mut()[pi].value[k] = orig - h;
                let lm = loss.compute(&net.try_forward(&x).unwrap(), &target, &mut scratch);
                net.params_mut()[pi].value[k] = orig;
                let fd = (lp.unwrap() - lm.unwrap()) / (2.0 * f64::from(h));
                let an = f64::from(an);
                assert!(
                    (fd - an).abs() <= 2e-3 * (1.0 + fd.abs().max(an.abs())),
                    "param {} [{k}]: finite difference {fd} vs analytic {an}",
                    net.params()[pi].name
                );
            }
        }
    }
}
