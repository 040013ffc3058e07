//! Fast, exact CPU neural-network layers with hand-written forward and backward passes.

mod checkpoint;
mod conv;
mod dataset;
mod elementwise;
mod error;
mod keras;
mod loss;
mod metrics;
mod microkernel;
mod optim;
mod param;
mod planar;
mod pool;
mod sequential;
pub(crate) mod simd;
mod sparse;
mod tensor;
#[cfg(test)]
mod testnet;
#[cfg(test)]
mod tests;
mod train_config;
mod train_error;
mod trainer;
mod unet;
mod unet_config;
mod unet_grad;
#[cfg(test)]
mod unet_train_tests;
mod upconv;
mod vector;

pub use checkpoint::{
    CHECKPOINT_FORMAT, CheckpointMeta, LoadedCheckpoint, METADATA_KEY, load_checkpoint,
    read_checkpoint_meta, save_checkpoint,
};
pub use conv::{
    Conv2dGrads, Conv2dSpec, Padding, conv2d, conv2d_backward, conv2d_backward_into,
    conv2d_on_background,
};
pub use dataset::{
    Dataset, InMemoryDataset, SampleShape, derive_seed, epoch_order, gather_batch, split_indices,
};
pub use elementwise::{
    concat_channels, concat_channels_backward, relu, relu_backward, sigmoid, sigmoid_backward,
    sigmoid_scalar, upsample_nearest, upsample_nearest_backward,
};
pub use error::NnError;
pub use keras::{load_params, params_to_bytes, save_params, write_atomic};
pub use loss::{DiceReduction, Loss, bce_with_logits, dice_loss, softmax_cross_entropy};
pub use metrics::PixelCounts;
pub use optim::{KERAS_EPSILON, Optimizer, OptimizerConfig};
pub use param::{Network, Param, Trainable};
pub use pool::{PoolSpec, max_pool, max_pool_backward, max_pool_on_background};
pub use sequential::{LayerSpec, Sequential, SequentialConfig};
pub use tensor::Nhwc;
pub use train_config::{EarlyStop, EarlyStopState, EpochMetrics, TrainConfig};
pub use train_error::TrainError;
pub use trainer::{Evaluation, Trainer};
pub use unet::UNet;
pub use unet_config::UNetConfig;
pub use upconv::{UpConvSpec, upconv2d, upconv2d_backward};
