//! Weights as safetensors in the Keras naming (`conv2d_N/kernel` `[kh, kw, in, out]`,
//! `conv2d_N/bias` `[out]`, float32): the published PeTra models load unchanged.
//!
//! ```no_run
//! use scanbench_detectors::nn::{UNet, UNetConfig};
//! let net = UNet::load_keras("petra_bootstrapping.safetensors", UNetConfig::petra())?;
//! net.save_keras("copy.safetensors")?;
//! # Ok::<(), scanbench_detectors::nn::NnError>(())
//! ```

use std::collections::HashMap;
use std::io::Write;
use std::path::{Path, PathBuf};

use safetensors::tensor::TensorView;
use safetensors::{Dtype, SafeTensors};

use super::error::{NnError, Result};
use super::param::{Param, Trainable};
use super::unet::UNet;
use super::unet_config::UNetConfig;

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> NnError + '_ {
    move |source| NnError::Io { path: path.to_path_buf(), source }
}

/// Reads every parameter's values from a safetensors file, by name; the file may hold more
/// tensors (they are ignored). Nothing is changed unless every tensor is present, float32, of
/// the right shape and finite.
pub fn load_params(params: &mut [Param], path: impl AsRef<Path>) -> Result<()> {
    let path = path.as_ref();
    let bytes = std::fs::read(path).map_err(io_err(path))?;
    let values = read_params(params, &bytes, path)?;
    for (p, v) in params.iter_mut().zip(values) {
        p.value = v;
    }
    Ok(())
}

fn read_params(params: &[Param], bytes: &[u8], path: &Path) -> Result<Vec<Vec<f32>>> {
    let st = SafeTensors::deserialize(bytes)
        .map_err(|e| NnError::Corrupt { path: path.to_path_buf(), reason: e.to_string() })?;
    let mut out = Vec::with_capacity(params.len());
    for p in params {
        let view = st.tensor(&p.name).map_err(|_| NnError::MissingTensor {
            path: path.to_path_buf(),
            name: p.name.clone(),
        })?;
        if view.dtype() != Dtype::F32 || view.shape() != p.shape.as_slice() {
            return Err(NnError::BadTensor {
                path: path.to_path_buf(),
                name: p.name.clone(),
                expected: format!("F32 {:?}", p.shape),
                got: format!("{:?} {:?}", view.dtype(), view.shape()),
            });
        }
        let v: Vec<f32> = view
            .data()
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect();
        if v.iter().any(|x| !x.is_finite()) {
            return Err(NnError::NonFinite { path: path.to_path_buf(), name: p.name.clone() });
        }
        out.push(v);
    }
    Ok(out)
}

/// Serialises the parameters (and optional string metadata) to safetensors bytes.
pub fn params_to_bytes(
    params: &[Param],
    metadata: Option<HashMap<String, String>>,
) -> Result<Vec<u8>> {
    let raw: Vec<Vec<u8>> =
        params.iter().map(|p| p.value.iter().flat_map(|v| v.to_le_bytes()).collect()).collect();
    let mut views = Vec::with_capacity(params.len());
    for (p, r) in params.iter().zip(&raw) {
        let v = TensorView::new(Dtype::F32, p.shape.clone(), r).map_err(|e| NnError::Corrupt {
            path: PathBuf::from(&p.name),
            reason: e.to_string(),
        })?;
        views.push((p.name.clone(), v));
    }
    safetensors::serialize(views, metadata)
        .map_err(|e| NnError::Corrupt { path: PathBuf::from("<memory>"), reason: e.to_string() })
}

/// Writes `bytes` to `path` atomically: a temporary file in the same folder, flushed and
/// synced, then renamed over `path` (a crash leaves the old file or the new one, never half).
pub fn write_atomic(path: impl AsRef<Path>, bytes: &[u8]) -> Result<()> {
    let path = path.as_ref();
    let name = path.file_name().ok_or_else(|| NnError::Io {
        path: path.to_path_buf(),
        source: std::io::Error::new(std::io::ErrorKind::InvalidInput, "no file name"),
    })?;
    let mut tmp_name = std::ffi::OsString::from(".");
    tmp_name.push(name);
    tmp_name.push(format!(".tmp{}", std::process::id()));
    let tmp = path.with_file_name(tmp_name);
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if let Err(source) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(NnError::Io { path: path.to_path_buf(), source });
    }
    Ok(())
}

/// Saves the parameters as safetensors (atomically).
pub fn save_params(
    params: &[Param],
    path: impl AsRef<Path>,
    metadata: Option<HashMap<String, String>>,
) -> Result<()> {
    write_atomic(path, &params_to_bytes(params, metadata)?)
}

impl UNet {
    /// Builds a network of `config` and loads its weights from a Keras-named safetensors file
    /// (e.g. the published PeTra models with [`UNetConfig::petra`]).
    pub fn load_keras(path: impl AsRef<Path>, config: UNetConfig) -> Result<Self> {
        let mut net = UNet::new(config, 0)?;
        load_params(net.params_mut(), path)?;
        Ok(net)
    }

    /// Replaces the weights with those of a Keras-named safetensors file.
    pub fn load_keras_weights(&mut self, path: impl AsRef<Path>) -> Result<()> {
        load_params(self.params_mut(), path)
    }

    /// Saves the weights in the Keras naming, atomically, with the config as JSON metadata
    /// under `unet_config`.
    pub fn save_keras(&self, path: impl AsRef<Path>) -> Result<()> {
        let mut meta = HashMap::new();
        let c = self.config();
        let cfg = format!(
            "{{\"input_size_px\":{},\"in_channels\":{},\"base_channels\":{},\"depth\":{},\"pool\":{}}}",
            c.input_size_px, c.in_channels, c.base_channels, c.depth, c.pool
        );
        meta.insert("unet_config".to_string(), cfg);
        meta.insert(
            "layout".to_string(),
            "keras conv2d kernel [kh,kw,in,out], bias [out]".to_string(),
        );
        save_params(self.params(), path, Some(meta))
    }
}
