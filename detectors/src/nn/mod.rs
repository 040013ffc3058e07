//! Fast, exact CPU neural-network layers with hand-written forward and backward passes.

mod param;
mod tensor;

pub use param::{Network, Param, Trainable};
pub use tensor::Nhwc;
