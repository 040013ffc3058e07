//! A tiny hand-written [`Network`] for tests: a per-pixel 1×1 linear map (logistic regression
//! per pixel when trained with a sigmoid loss), with an exact backward pass.

use rand::{RngExt, SeedableRng, rngs::StdRng};

use super::{Network, Nhwc, Param, Trainable};

/// `logits[n, y, x, o] = Σ_c input[n, y, x, c] · kernel[c, o] + bias[o]`.
#[derive(Debug, Clone, PartialEq)]
pub struct PixelLinear {
    params: Vec<Param>,
    cin: usize,
    cout: usize,
    input: Nhwc,
    logits: Nhwc,
    /// What [`Network::input_shape`] reports.
    pub declared_input: Option<[usize; 3]>,
}

impl PixelLinear {
    /// Weights uniform in ±0.5 from `seed`, zero bias.
    pub fn new(cin: usize, cout: usize, seed: u64) -> Self {
        let mut rng = StdRng::seed_from_u64(seed);
        let kernel = (0..cin * cout).map(|_| rng.random_range(-0.5f32..0.5)).collect();
        let params = vec![
            Param::new("pixel/kernel", vec![cin, cout], kernel),
            Param::new("pixel/bias", vec![cout], vec![0.0; cout]),
        ];
        let (input, logits) = (Nhwc::default(), Nhwc::default());
        Self { params, cin, cout, input, logits, declared_input: None }
    }

    fn run(&self, input: &Nhwc, out: &mut Nhwc) {
        assert_eq!(input.c, self.cin, "PixelLinear: input channels");
        out.resize(input.n, input.h, input.w, self.cout);
        let (kernel, bias) = (&self.params[0].value, &self.params[1].value);
        let pixels = input.data.chunks_exact(self.cin).zip(out.data.chunks_exact_mut(self.cout));
        for (x, y) in pixels {
            for (o, yo) in y.iter_mut().enumerate() {
                *yo = bias[o]
                    + x.iter()
                        .enumerate()
                        .map(|(c, xc)| xc * kernel[c * self.cout + o])
                        .sum::<f32>();
            }
        }
    }
}

impl Trainable for PixelLinear {
    fn params(&self) -> &[Param] {
        &self.params
    }
    fn params_mut(&mut self) -> &mut [Param] {
        &mut self.params
    }
}

impl Network for PixelLinear {
    fn forward_train(&mut self, input: &Nhwc) -> &Nhwc {
        self.input.clone_from(input);
        let mut logits = std::mem::take(&mut self.logits);
        self.run(input, &mut logits);
        self.logits = logits;
        &self.logits
    }

    fn backward(&mut self, grad_logits: &Nhwc) {
        let (cin, cout) = (self.cin, self.cout);
        let (kernel, bias) = self.params.split_at_mut(1);
        let pixels = self.input.data.chunks_exact(cin).zip(grad_logits.data.chunks_exact(cout));
        for (x, g) in pixels {
            for (o, &go) in g.iter().enumerate() {
                bias[0].grad[o] += go;
                for (c, &xc) in x.iter().enumerate() {
                    kernel[0].grad[c * cout + o] += xc * go;
                }
            }
        }
    }

    fn forward(&mut self, input: &Nhwc) -> Nhwc {
        let mut out = Nhwc::default();
        self.run(input, &mut out);
        out
    }

    fn input_shape(&self) -> Option<[usize; 3]> {
        self.declared_input
    }
}
