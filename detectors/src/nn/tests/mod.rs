//! Tests of the nn layers: forward against candle, backward against central finite
//! differences, the fused/sparse shortcuts against the plain compositions, the published PeTra
//! models against their golden vectors, weight files, and thread-count determinism.

mod candle_ref;
mod fd;
mod golden;
mod keras_io;
mod unet_tests;
pub(super) mod util;
