//! A minimal channels-last (NHWC) f32 activation buffer.

/// A batch of feature maps, channels-last: element `(n, y, x, c)` is at
/// `((n * h + y) * w + x) * c + c`. This is Keras' layout, so Keras kernels load unchanged.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Nhwc {
    /// Batch size.
    pub n: usize,
    /// Height (rows).
    pub h: usize,
    /// Width (columns).
    pub w: usize,
    /// Channels.
    pub c: usize,
    /// `n * h * w * c` values.
    pub data: Vec<f32>,
}

impl Nhwc {
    /// A zero-filled buffer.
    pub fn zeros(n: usize, h: usize, w: usize, c: usize) -> Self {
        Self { n, h, w, c, data: vec![0.0; n * h * w * c] }
    }
    /// Gives `self` the shape `[n, h, w, c]`, keeping its buffer: values already there stay
    /// (new ones are zero), for a caller that overwrites every element.
    pub(crate) fn reshape_for_overwrite(&mut self, n: usize, h: usize, w: usize, c: usize) {
        (self.n, self.h, self.w, self.c) = (n, h, w, c);
        self.data.resize(n * h * w * c, 0.0);
    }
    /// Wraps existing data; panics if the length disagrees with the shape.
    pub fn from_vec(n: usize, h: usize, w: usize, c: usize, data: Vec<f32>) -> Self {
        assert_eq!(data.len(), n * h * w * c, "Nhwc::from_vec: length does not match shape");
        Self { n, h, w, c, data }
    }
    /// Number of values.
    pub fn len(&self) -> usize {
        self.data.len()
    }
    /// Holds no values.
    pub fn is_empty(&self) -> bool {
        self.data.is_empty()
    }
    /// Index of `(n, y, x, ch)`.
    #[inline]
    pub fn idx(&self, n: usize, y: usize, x: usize, ch: usize) -> usize {
        ((n * self.h + y) * self.w + x) * self.c + ch
    }
    /// Reshapes in place to a new shape with the same number of values, reusing the allocation
    /// when it can grow into it (no per-step allocation churn).
    pub fn resize(&mut self, n: usize, h: usize, w: usize, c: usize) {
        self.n = n;
        self.h = h;
        self.w = w;
        self.c = c;
        self.data.resize(n * h * w * c, 0.0);
    }
}
