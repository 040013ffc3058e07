//! Temporary timing harness (cnn engineer), removed before hand-off.
use scanbench_detectors::nn::*;
use std::time::Instant;
fn main() {
    let mut net = UNet::new(UNetConfig::petra(), 1).unwrap();
    let mut x = Nhwc::zeros(1, 256, 256, 1);
    for i in 0..600 {
        let p = (i * 7919) % 65536;
        x.data[p] = 1.0;
    }
    let args: Vec<String> = std::env::args().collect();
    if args.len() > 1 && args[1] == "dense" {
        net.set_sparse_input(false);
    }
    for _ in 0..3 {
        net.forward(&x);
    }
    let t = Instant::now();
    let n = 20;
    for _ in 0..n {
        std::hint::black_box(net.forward(&x));
    }
    println!("forward b1: {:.3} ms", t.elapsed().as_secs_f64() * 1e3 / n as f64);
    let mut xb = Nhwc::zeros(16, 256, 256, 1);
    for i in 0..16 * 600 {
        let p = (i * 7919) % (16 * 65536);
        xb.data[p] = 1.0;
    }
    let g = Nhwc { data: vec![1e-4; 16 * 65536], ..Nhwc::zeros(16, 256, 256, 1) };
    net.forward_train(&xb);
    net.backward(&g);
    let t = Instant::now();
    let n = 3;
    for _ in 0..n {
        net.forward_train(&xb);
    }
    let tf = t.elapsed().as_secs_f64() / n as f64;
    let t = Instant::now();
    for _ in 0..n {
        net.forward_train(&xb);
        net.backward(&g);
    }
    let tt = t.elapsed().as_secs_f64() / n as f64;
    println!(
        "train b16: fwd {:.1} ms, fwd+bwd {:.1} ms => {:.1} img/s",
        tf * 1e3,
        tt * 1e3,
        16.0 / tt
    );
}
