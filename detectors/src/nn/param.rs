//! Trainable parameters: a value buffer and its gradient, named as Keras names them.

/// One named parameter tensor (row-major `shape`) with its gradient buffer of the same size.
#[derive(Debug, Clone, PartialEq)]
pub struct Param {
    /// Keras-style name, e.g. `conv2d_1/kernel`.
    pub name: String,
    /// Shape, e.g. `[3, 3, in, out]` for a convolution kernel.
    pub shape: Vec<usize>,
    /// Values.
    pub value: Vec<f32>,
    /// Gradient of the loss with respect to `value`, accumulated by `backward`.
    pub grad: Vec<f32>,
}

impl Param {
    /// A parameter with the given values and a zero gradient.
    pub fn new(name: impl Into<String>, shape: Vec<usize>, value: Vec<f32>) -> Self {
        assert_eq!(shape.iter().product::<usize>(), value.len(), "shape and values disagree");
        let grad = vec![0.0; value.len()];
        Self { name: name.into(), shape, value, grad }
    }
    /// Number of scalars.
    pub fn len(&self) -> usize {
        self.value.len()
    }
    /// Holds no scalars.
    pub fn is_empty(&self) -> bool {
        self.value.is_empty()
    }
    /// Sets the gradient to zero.
    pub fn zero_grad(&mut self) {
        self.grad.iter_mut().for_each(|g| *g = 0.0);
    }
}

/// A model whose parameters an optimiser can update. Parameters come in a fixed order (the
/// order of the names), so optimiser state and reductions are deterministic.
pub trait Trainable {
    /// The parameters, in a fixed order.
    fn params(&self) -> &[Param];
    /// The parameters, mutably, in the same order.
    fn params_mut(&mut self) -> &mut [Param];
    /// Total number of scalars.
    fn num_params(&self) -> usize {
        self.params().iter().map(Param::len).sum()
    }
    /// Zeroes every gradient.
    fn zero_grad(&mut self) {
        self.params_mut().iter_mut().for_each(Param::zero_grad);
    }
}

/// A network the trainer can fit: a forward pass that keeps what the backward pass
/// needs, and a backward pass that accumulates parameter gradients.
pub trait Network: Trainable {
    /// Forward pass on a batch (NHWC), returning the pre-activation outputs (logits), NHWC.
    /// Caches the activations the next [`Network::backward`] needs.
    fn forward_train(&mut self, input: &crate::nn::Nhwc) -> &crate::nn::Nhwc;
    /// Backward pass from the gradient of the loss with respect to the logits of the last
    /// [`Network::forward_train`]; adds into each parameter's `grad`.
    fn backward(&mut self, grad_logits: &crate::nn::Nhwc);
    /// Inference-only forward pass (no cache kept for backward).
    fn forward(&mut self, input: &crate::nn::Nhwc) -> crate::nn::Nhwc;
    /// The `[h, w, c]` of one input image this network accepts, when it accepts only one
    /// shape; the trainer checks datasets against it before training (default: unknown).
    fn input_shape(&self) -> Option<[usize; 3]> {
        None
    }
}
