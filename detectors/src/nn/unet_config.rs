//! Sizes of the U-Net family: the PeTra network and smaller presets share one code path.

use serde::{Deserialize, Serialize};

use super::error::{NnError, Result};

/// Shape of a U-Net: `depth` resolution levels, two 3×3 `same` ReLU convolutions per level with
/// `base_channels · 2^level` channels, max pooling by `pool` between encoder levels, nearest
/// upsampling by `pool` + concatenation with the skip + two convolutions per decoder level, and a
/// 1×1 convolution to one logit per pixel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UNetConfig {
    /// Input height and width in pixels (square).
    pub input_size_px: usize,
    /// Input channels (1 for an occupancy map).
    pub in_channels: usize,
    /// Channels of the top level; level `l` has `base_channels << l`.
    pub base_channels: usize,
    /// Resolution levels including the bottleneck (PeTra: 5).
    pub depth: usize,
    /// Pooling window, stride and upsampling factor (PeTra: 4).
    pub pool: usize,
}

impl UNetConfig {
    /// The PeTra U-Net: 256² input, channels 8-16-32-64-128, pool 4 down to a 1×1 bottleneck,
    /// 490,993 parameters, layers `conv2d_1` … `conv2d_19`.
    pub fn petra() -> Self {
        Self { input_size_px: 256, in_channels: 1, base_channels: 8, depth: 5, pool: 4 }
    }
    /// A 128² U-Net with PeTra's channels and four levels (128-32-8-2), for quicker experiments.
    pub fn small() -> Self {
        Self { input_size_px: 128, in_channels: 1, base_channels: 8, depth: 4, pool: 4 }
    }
    /// A 64² U-Net with channels 4-8-16 and three levels (64-16-4), for tests and CI.
    pub fn tiny() -> Self {
        Self { input_size_px: 64, in_channels: 1, base_channels: 4, depth: 3, pool: 4 }
    }

    /// Checks that the sizes describe a network: positive sizes, and an input divisible by
    /// `pool^(depth - 1)` so every level has a whole number of pixels.
    pub fn validate(&self) -> Result<()> {
        let bad = |m: String| Err(NnError::InvalidConfig(m));
        if self.input_size_px == 0 || self.in_channels == 0 || self.base_channels == 0 {
            return bad(format!("zero size in {self:?}"));
        }
        if self.depth == 0 || self.depth > 8 {
            return bad(format!("depth {} outside 1..=8", self.depth));
        }
        if self.pool < 2 {
            return bad(format!("pool factor {} below 2", self.pool));
        }
        let Some(div) = (self.pool as u64).checked_pow(self.depth as u32 - 1) else {
            return bad(format!("pool^(depth-1) overflows in {self:?}"));
        };
        if !(self.input_size_px as u64).is_multiple_of(div) {
            return bad(format!(
                "input {} px not divisible by pool^(depth-1) = {div}",
                self.input_size_px
            ));
        }
        if self.base_channels.checked_shl(self.depth as u32 - 1).is_none_or(|c| c > 1 << 16) {
            return bad(format!("too many channels in {self:?}"));
        }
        Ok(())
    }

    /// Channels of level `l`.
    pub fn channels(&self, level: usize) -> usize {
        self.base_channels << level
    }

    /// Number of convolution layers, `4 depth - 1` (19 for PeTra).
    pub fn num_convs(&self) -> usize {
        4 * self.depth - 1
    }

    /// Kernel shapes `[kh, kw, in, out]` of `conv2d_1` … in Keras order.
    pub fn kernel_shapes(&self) -> Vec<[usize; 4]> {
        let mut shapes = Vec::with_capacity(self.num_convs());
        let mut cin = self.in_channels;
        for l in 0..self.depth {
            let c = self.channels(l);
            shapes.push([3, 3, cin, c]);
            shapes.push([3, 3, c, c]);
            cin = c;
        }
        for l in (0..self.depth - 1).rev() {
            let c = self.channels(l);
            shapes.push([3, 3, cin + c, c]);
            shapes.push([3, 3, c, c]);
            cin = c;
        }
        shapes.push([1, 1, cin, 1]);
        shapes
    }

    /// Total number of scalar parameters (kernels and biases).
    pub fn num_params(&self) -> usize {
        self.kernel_shapes().iter().map(|s| s.iter().product::<usize>() + s[3]).sum()
    }
}

impl Default for UNetConfig {
    fn default() -> Self {
        Self::petra()
    }
}
