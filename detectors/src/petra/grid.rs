//! A square, single-channel, row-major map: occupancy input, label and probability maps.

use super::error::{PetraError, Result};
use crate::nn::Nhwc;

/// A `size_px × size_px` single-channel map, row-major. In PeTra's geometry a row is a distance
/// ahead of the laser (x) and a column a distance to its side (y); see
/// [`super::OccupancyConfig`].
#[derive(Debug, Clone, PartialEq, Default)]
pub struct GridMap {
    /// Side, pixels.
    pub size_px: usize,
    /// `size_px * size_px` values, element `(row, col)` at `row * size_px + col`.
    pub cells: Vec<f32>,
}

impl GridMap {
    /// An all-zero map.
    pub fn zeros(size_px: usize) -> Self {
        Self { size_px, cells: vec![0.0; size_px * size_px] }
    }

    /// Wraps values; errors when their number is not `size_px²`.
    pub fn from_cells(size_px: usize, cells: Vec<f32>) -> Result<Self> {
        if cells.len() != size_px * size_px {
            return Err(PetraError::MapSize {
                what: "GridMap::from_cells",
                expected: size_px,
                expected_len: size_px * size_px,
                got: cells.len(),
            });
        }
        Ok(Self { size_px, cells })
    }

    /// Value at `(row, col)`; `None` outside the map.
    pub fn get(&self, row: usize, col: usize) -> Option<f32> {
        (row < self.size_px && col < self.size_px).then(|| self.cells[row * self.size_px + col])
    }

    /// Sets `(row, col)`; ignored outside the map.
    pub fn set(&mut self, row: usize, col: usize, value: f32) {
        if row < self.size_px && col < self.size_px {
            self.cells[row * self.size_px + col] = value;
        }
    }

    /// Number of cells that are not zero.
    pub fn count_nonzero(&self) -> usize {
        self.cells.iter().filter(|&&v| v != 0.0).count()
    }

    /// Sets every cell to zero, keeping the allocation.
    pub fn clear(&mut self) {
        self.cells.iter_mut().for_each(|v| *v = 0.0);
    }

    /// The map as a batch of one single-channel NHWC image (Keras' `[1, H, W, 1]`).
    pub fn to_nhwc(&self) -> Nhwc {
        Nhwc::from_vec(1, self.size_px, self.size_px, 1, self.cells.clone())
    }

    /// The first image of a single-channel NHWC batch, checked to be `size_px × size_px`.
    pub fn from_nhwc(t: &Nhwc, size_px: usize) -> Result<Self> {
        let plane = size_px * size_px;
        if t.h != size_px || t.w != size_px || t.c != 1 || t.n == 0 || t.data.len() < plane {
            return Err(PetraError::Model(format!(
                "expected a [n >= 1, {size_px}, {size_px}, 1] output, got [{}, {}, {}, {}]",
                t.n, t.h, t.w, t.c
            )));
        }
        Ok(Self { size_px, cells: t.data[..plane].to_vec() })
    }
}
