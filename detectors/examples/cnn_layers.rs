//! Temporary per-layer timing (cnn engineer), removed before hand-off.
use scanbench_detectors::nn::*;
use std::time::Instant;
fn t<F: FnMut()>(name: &str, flop: f64, mut f: F) {
    for _ in 0..3 {
        f();
    }
    let n = 30;
    let s = Instant::now();
    for _ in 0..n {
        f();
    }
    let dt = s.elapsed().as_secs_f64() / n as f64;
    println!("{name:40} {:8.3} ms {:7.1} GFLOP/s", dt * 1e3, flop / dt / 1e9);
}
fn main() {
    let r =
        |n: usize| (0..n).map(|i| ((i * 7919 % 1000) as f32) / 1000.0 - 0.5).collect::<Vec<f32>>();
    for &(h, ci, co) in &[
        (256usize, 8usize, 8usize),
        (64, 16, 16),
        (64, 8, 16),
        (16, 32, 32),
        (4, 64, 64),
        (4, 64, 128),
    ] {
        let s = Conv2dSpec::same3x3(ci, co, true);
        let x = Nhwc::from_vec(1, h, h, ci, r(h * h * ci));
        let k = r(s.kernel_len());
        let b = r(co);
        t(&format!("conv {ci}->{co} @{h}"), (h * h * ci * co * 18) as f64, || {
            std::hint::black_box(conv2d(&x, &k, &b, &s).unwrap());
        });
        let y = conv2d(&x, &k, &b, &s).unwrap();
        let (mut gk, mut gb) = (vec![0.0; k.len()], vec![0.0; co]);
        t(&format!("conv bwd {ci}->{co} @{h}"), (h * h * ci * co * 36) as f64, || {
            std::hint::black_box(conv2d_backward(&x, &k, &s, &y, &y, &mut gk, &mut gb).unwrap());
        });
    }
    for &(hl, cl, cs, co) in
        &[(64usize, 16usize, 8usize, 8usize), (16, 32, 16, 16), (4, 64, 32, 32)]
    {
        let s = UpConvSpec { k: 4, c_low: cl, c_skip: cs, cout: co, low_first: true, relu: true };
        let low = Nhwc::from_vec(1, hl, hl, cl, r(hl * hl * cl));
        let skip = Nhwc::from_vec(1, hl * 4, hl * 4, cs, r(hl * hl * 16 * cs));
        let k = r(s.kernel_len());
        let b = r(co);
        let h = hl * 4;
        t(&format!("upconv {cl}+{cs}->{co} @{h}"), (h * h * (cl + cs) * co * 18) as f64, || {
            std::hint::black_box(upconv2d(&low, &skip, &k, &b, &s).unwrap());
        });
        let y = upconv2d(&low, &skip, &k, &b, &s).unwrap();
        let (mut gk, mut gb) = (vec![0.0; k.len()], vec![0.0; co]);
        t(
            &format!("upconv bwd {cl}+{cs}->{co} @{h}"),
            (h * h * (cl + cs) * co * 36) as f64,
            || {
                std::hint::black_box(
                    upconv2d_backward(&low, &skip, &k, &s, &y, &y, &mut gk, &mut gb).unwrap(),
                );
            },
        );
    }
}
