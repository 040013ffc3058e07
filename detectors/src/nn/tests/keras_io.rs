//! Keras-named safetensors: round trip, and clear errors for bad files.

use crate::nn::{Nhwc, NnError, Trainable, UNet, UNetConfig, params_to_bytes};

fn tmp_dir(tag: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("scanbench_nn_{tag}_{}", std::process::id()));
    std::fs::create_dir_all(&d).expect("tmp dir");
    d
}

#[test]
fn save_then_load_round_trips_bit_exactly_and_atomically() {
    let dir = tmp_dir("roundtrip");
    let path = dir.join("tiny.safetensors");
    let net = UNet::new(UNetConfig::tiny(), 3).expect("net");
    net.save_keras(&path).expect("save");
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .expect("dir")
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains(".tmp"))
        .collect();
    assert!(leftovers.is_empty(), "temporary file left behind");
    let mut other = UNet::new(UNetConfig::tiny(), 4).expect("net");
    assert_ne!(other.params()[0].value, net.params()[0].value);
    other.load_keras_weights(&path).expect("load");
    for (a, b) in net.params().iter().zip(other.params()) {
        assert_eq!(a.name, b.name);
        assert!(a.value.iter().zip(&b.value).all(|(x, y)| x.to_bits() == y.to_bits()));
    }
    let x = Nhwc::zeros(1, 64, 64, 1);
    assert_eq!(
        UNet::clone(&net).try_forward(&x).expect("fwd"),
        other.try_forward(&x).expect("fwd")
    );
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn bad_weight_files_give_clear_errors_and_change_nothing() {
    let dir = tmp_dir("bad");
    let net = UNet::new(UNetConfig::tiny(), 5).expect("net");
    let good = params_to_bytes(net.params(), None).expect("bytes");
    let mut target = UNet::new(UNetConfig::tiny(), 6).expect("net");
    let before = target.params().to_vec();

    let missing = dir.join("missing.safetensors");
    std::fs::write(&missing, params_to_bytes(&net.params()[..10], None).expect("bytes"))
        .expect("write");
    let e = target.load_keras_weights(&missing).expect_err("missing tensor");
    assert!(matches!(&e, NnError::MissingTensor { name, .. } if name == "conv2d_6/kernel"), "{e}");

    let small = UNet::new(UNetConfig { base_channels: 2, ..UNetConfig::tiny() }, 1).expect("net");
    let wrong = dir.join("wrong.safetensors");
    small.save_keras(&wrong).expect("save");
    let e = target.load_keras_weights(&wrong).expect_err("wrong shape");
    assert!(matches!(&e, NnError::BadTensor { name, .. } if name == "conv2d_1/kernel"), "{e}");
    assert!(e.to_string().contains("[3, 3, 1, 4]"), "{e}");

    let truncated = dir.join("truncated.safetensors");
    std::fs::write(&truncated, &good[..good.len() - 100]).expect("write");
    assert!(matches!(target.load_keras_weights(&truncated), Err(NnError::Corrupt { .. })));
    let garbage = dir.join("garbage.safetensors");
    std::fs::write(&garbage, b"\xff\xff\xff\xff\xff\xff\xff\x7fnot a header").expect("write");
    assert!(matches!(target.load_keras_weights(&garbage), Err(NnError::Corrupt { .. })));
    let absent = dir.join("absent.safetensors");
    assert!(matches!(target.load_keras_weights(&absent), Err(NnError::Io { .. })));

    let mut nan_net = net.clone();
    nan_net.params_mut()[4].value[0] = f32::NAN;
    let nan = dir.join("nan.safetensors");
    nan_net.save_keras(&nan).expect("save");
    assert!(matches!(target.load_keras_weights(&nan), Err(NnError::NonFinite { .. })));

    assert_eq!(target.params(), &before[..], "a failed load changed the weights");
    std::fs::remove_dir_all(dir).ok();
}
