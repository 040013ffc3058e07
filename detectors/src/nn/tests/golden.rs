//! The published PeTra models (`/work/shared/petra_models`, skipped with a message when
//! absent) against their golden vectors.

use std::path::{Path, PathBuf};

use safetensors::SafeTensors;

use crate::nn::{Nhwc, UNet, UNetConfig, sigmoid_scalar};

/// The shared model folder, `../shared/petra_models` relative to the workspace root.
pub fn models_dir() -> Option<PathBuf> {
    let dir = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../shared/petra_models"));
    if dir.join("petra_bootstrapping.safetensors").is_file() {
        Some(dir.to_path_buf())
    } else {
        eprintln!("SKIP: {} not found; the PeTra model tests need /work/shared", dir.display());
        None
    }
}

/// Reads a float32 tensor from a safetensors file.
pub fn read_f32(path: &Path, name: &str) -> Vec<f32> {
    let bytes = std::fs::read(path).expect("read golden");
    let st = SafeTensors::deserialize(&bytes).expect("golden safetensors");
    let t = st.tensor(name).expect("golden tensor");
    t.data().chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect()
}

fn check_golden(net: &mut UNet, file: &Path, prefix: &str) {
    let input = read_f32(file, &format!("{prefix}input_image"));
    let logits = read_f32(file, &format!("{prefix}logits"));
    let sig = read_f32(file, &format!("{prefix}sigmoid_output"));
    let out = net.try_forward(&Nhwc::from_vec(1, 256, 256, 1, input)).expect("forward");
    let mut worst = 0.0f32;
    for (i, (&ours, &want)) in out.data.iter().zip(&logits).enumerate() {
        let rel = (ours - want).abs() / want.abs().max(1.0);
        worst = worst.max(rel);
        assert!(rel <= 1e-4, "{prefix}logits[{i}] = {ours}, golden {want}");
        let s = sigmoid_scalar(ours);
        assert!((s - sig[i]).abs() <= 1e-4, "{prefix}sigmoid[{i}] = {s}, golden {}", sig[i]);
    }
    eprintln!("golden {prefix}: worst relative logit error {worst:e}");
}

#[test]
fn bootstrapping_model_reproduces_the_golden_vectors() {
    let Some(dir) = models_dir() else { return };
    let mut net =
        UNet::load_keras(dir.join("petra_bootstrapping.safetensors"), UNetConfig::petra())
            .expect("load");
    check_golden(&mut net, &dir.join("golden_one_person.safetensors"), "");
    check_golden(&mut net, &dir.join("golden_unsaturated.safetensors"), "unit_");
    check_golden(&mut net, &dir.join("golden_unsaturated.safetensors"), "randn_");
}

#[test]
fn other_published_models_load_and_run() {
    let Some(dir) = models_dir() else { return };
    let input = read_f32(&dir.join("golden_unsaturated.safetensors"), "unit_input_image");
    let x = Nhwc::from_vec(1, 256, 256, 1, input);
    for name in ["petra_kio", "petra_2020"] {
        let mut net =
            UNet::load_keras(dir.join(format!("{name}.safetensors")), UNetConfig::petra())
                .expect("load");
        assert_eq!(crate::nn::Trainable::num_params(&net), 490_993);
        let out = net.try_forward(&x).expect("forward");
        assert!(out.data.iter().all(|v| v.is_finite()), "{name}: non-finite logits");
        let lit = out.data.iter().filter(|&&v| v > 0.0).count();
        assert!(lit > 0 && lit < out.len() / 10, "{name}: {lit} pixels above 0.5");
    }
}
