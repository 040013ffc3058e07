//! Training checkpoints: one safetensors file with the parameters, the optimiser state and a
//! JSON metadata entry, written atomically.
//!
//! Layout:
//! - each parameter under its own name (`conv2d_1/kernel`, ...), f32, its shape — so a
//!   checkpoint is also a Keras-named weights file;
//! - optimiser slots as `optimizer/<slot>/<parameter name>` (`m`, `v` for Adam, `velocity` for
//!   SGD with momentum);
//! - metadata key [`METADATA_KEY`]: [`CheckpointMeta`] as JSON (epoch, step, seed, configs,
//!   history, early-stopping state).
//!
//! Writing goes to a temporary file in the same folder, synced, then renamed over the target,
//! so a crash or full disk never leaves a half-written checkpoint under the real name. Reading
//! validates everything before anything is applied.

use std::collections::HashMap;
use std::io::Write;
use std::path::{Path, PathBuf};

use safetensors::{Dtype, SafeTensors, tensor::TensorView};
use serde::{Deserialize, Serialize};

use super::Param;
use super::optim::Optimizer;
use super::train_config::{EarlyStopState, EpochMetrics, TrainConfig};
use super::train_error::{Result, TrainError};

/// The safetensors metadata key holding [`CheckpointMeta`] as JSON.
pub const METADATA_KEY: &str = "scanbench_checkpoint";

/// Version of the checkpoint layout written by this code.
pub const CHECKPOINT_FORMAT: u32 = 1;

/// The run state a checkpoint carries beside the tensors.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CheckpointMeta {
    /// Layout version ([`CHECKPOINT_FORMAT`]).
    pub format: u32,
    /// Epochs completed.
    pub epoch: usize,
    /// Optimiser steps taken.
    pub step: u64,
    /// The run's master seed (also in `train_config`).
    pub seed: u64,
    /// Number of samples in the dataset the run trains on (the split depends on it).
    pub dataset_len: Option<usize>,
    /// The training configuration.
    pub train_config: TrainConfig,
    /// The network's configuration, as its owner serialised it (e.g. a `UNetConfig`).
    pub model_config: Option<serde_json::Value>,
    /// Metrics of every completed epoch.
    pub history: Vec<EpochMetrics>,
    /// Early-stopping bookkeeping.
    pub early_stop: EarlyStopState,
}

/// A checkpoint read and validated: the metadata, parameter values and optimiser slots, in the
/// order of the parameters it was checked against.
#[derive(Debug, Clone, PartialEq)]
pub struct LoadedCheckpoint {
    /// The run state.
    pub meta: CheckpointMeta,
    /// One value vector per parameter.
    pub values: Vec<Vec<f32>>,
    /// `slots[s][p]`: optimiser slot `s` of parameter `p`.
    pub slots: Vec<Vec<Vec<f32>>>,
}

fn slot_tensor_name(slot: &str, param: &str) -> String {
    format!("optimizer/{slot}/{param}")
}

fn to_le_bytes(values: &[f32]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

/// Writes a checkpoint of `params` and `optimizer` with `meta` to `path`, atomically.
pub fn save_checkpoint(
    path: &Path,
    params: &[Param],
    optimizer: &Optimizer,
    meta: &CheckpointMeta,
) -> Result<()> {
    let corrupt = |reason: String| TrainError::CorruptCheckpoint { path: path.into(), reason };
    let mut owned: Vec<(String, Vec<usize>, Vec<u8>)> = Vec::new();
    for p in params {
        owned.push((p.name.clone(), p.shape.clone(), to_le_bytes(&p.value)));
    }
    let names = optimizer.config().slot_names();
    for (slot_name, slot) in names.iter().zip(&optimizer.slots) {
        for (p, state) in params.iter().zip(slot) {
            owned.push((slot_tensor_name(slot_name, &p.name), p.shape.clone(), to_le_bytes(state)));
        }
    }
    let mut views = Vec::with_capacity(owned.len());
    for (name, shape, bytes) in &owned {
        let view = TensorView::new(Dtype::F32, shape.clone(), bytes)
            .map_err(|e| corrupt(format!("tensor {name}: {e}")))?;
        views.push((name.as_str(), view));
    }
    let json = serde_json::to_string(meta).map_err(|e| corrupt(format!("metadata: {e}")))?;
    let info = HashMap::from([(METADATA_KEY.to_string(), json)]);
    let bytes = safetensors::serialize(views, Some(info)).map_err(|e| corrupt(e.to_string()))?;
    write_atomic(path, &bytes)
}

fn io<'a>(op: &'static str, path: &'a Path) -> impl FnOnce(std::io::Error) -> TrainError + 'a {
    move |source| TrainError::Io { op, path: path.into(), source }
}

/// Writes `bytes` to `path` through a synced temporary file in the same folder and a rename.
pub(crate) fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let file_name = path.file_name().ok_or_else(|| TrainError::Io {
        op: "writing checkpoint",
        path: path.into(),
        source: std::io::Error::new(std::io::ErrorKind::InvalidInput, "no file name"),
    })?;
    let mut tmp_name = std::ffi::OsString::from(".");
    tmp_name.push(file_name);
    tmp_name.push(format!(".{}.tmp", std::process::id()));
    let tmp: PathBuf = path.with_file_name(tmp_name);
    let written = (|| {
        let mut file = std::fs::File::create(&tmp).map_err(io("creating", &tmp))?;
        file.write_all(bytes).map_err(io("writing", &tmp))?;
        file.sync_all().map_err(io("syncing", &tmp))?;
        std::fs::rename(&tmp, path).map_err(io("renaming into place", path))
    })();
    if written.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    written
}

/// Reads the metadata of a checkpoint without checking its tensors against a network.
pub fn read_checkpoint_meta(path: &Path) -> Result<CheckpointMeta> {
    let bytes = read(path)?;
    let (_, meta) = parse(path, &bytes)?;
    Ok(meta)
}

/// Reads a checkpoint and checks it against `params` (names, shapes) and the optimiser slots
/// `slot_names`. Nothing is applied: the caller installs the result.
pub fn load_checkpoint(
    path: &Path,
    params: &[Param],
    slot_names: &[&str],
) -> Result<LoadedCheckpoint> {
    let bytes = read(path)?;
    let (tensors, meta) = parse(path, &bytes)?;
    let values = params
        .iter()
        .map(|p| tensor_values(path, &tensors, &p.name, &p.shape))
        .collect::<Result<Vec<_>>>()?;
    let slots = slot_names
        .iter()
        .map(|slot| {
            params
                .iter()
                .map(|p| tensor_values(path, &tensors, &slot_tensor_name(slot, &p.name), &p.shape))
                .collect::<Result<Vec<_>>>()
        })
        .collect::<Result<Vec<_>>>()?;
    let expected = params.len() * (1 + slot_names.len());
    if tensors.len() != expected {
        let reason = format!(
            "holds {} tensors, the network and optimiser have {expected} (parameters {:?}...)",
            tensors.len(),
            params.iter().take(3).map(|p| p.name.as_str()).collect::<Vec<_>>()
        );
        return Err(TrainError::CheckpointMismatch { path: path.into(), reason });
    }
    Ok(LoadedCheckpoint { meta, values, slots })
}

fn read(path: &Path) -> Result<Vec<u8>> {
    std::fs::read(path).map_err(io("reading checkpoint", path))
}

fn parse<'a>(path: &Path, bytes: &'a [u8]) -> Result<(SafeTensors<'a>, CheckpointMeta)> {
    let corrupt = |reason: String| TrainError::CorruptCheckpoint { path: path.into(), reason };
    let (_, header) = SafeTensors::read_metadata(bytes).map_err(|e| corrupt(e.to_string()))?;
    let tensors = SafeTensors::deserialize(bytes).map_err(|e| corrupt(e.to_string()))?;
    let json = header.metadata().as_ref().and_then(|m| m.get(METADATA_KEY)).ok_or_else(|| {
        corrupt(format!("no `{METADATA_KEY}` metadata: not a training checkpoint"))
    })?;
    let meta: CheckpointMeta =
        serde_json::from_str(json).map_err(|e| corrupt(format!("metadata JSON: {e}")))?;
    if meta.format != CHECKPOINT_FORMAT {
        let reason = format!("format {} (this code reads {CHECKPOINT_FORMAT})", meta.format);
        return Err(corrupt(reason));
    }
    Ok((tensors, meta))
}

fn tensor_values(
    path: &Path,
    tensors: &SafeTensors<'_>,
    name: &str,
    shape: &[usize],
) -> Result<Vec<f32>> {
    let mismatch = |reason: String| TrainError::CheckpointMismatch { path: path.into(), reason };
    let view = tensors.tensor(name).map_err(|_| mismatch(format!("no tensor `{name}`")))?;
    if view.dtype() != Dtype::F32 || view.shape() != shape {
        let reason = format!(
            "tensor `{name}` is {:?} {:?}, expected F32 {shape:?}",
            view.dtype(),
            view.shape()
        );
        return Err(mismatch(reason));
    }
    let data = view.data().chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]));
    Ok(data.collect())
}
