//! Backward passes against central finite differences (f64 accumulation), and the fused
//! upsample+convolution against the plain upsample → concatenate → convolve composition.
#![allow(clippy::needless_range_loop, clippy::type_complexity)]

use super::util::*;
use crate::nn::{
    Conv2dSpec, Nhwc, Padding, PoolSpec, UpConvSpec, concat_channels, concat_channels_backward,
    conv2d, conv2d_backward, max_pool, max_pool_backward, sigmoid, sigmoid_backward, upconv2d,
    upconv2d_backward, upsample_nearest, upsample_nearest_backward,
};

fn relu_pattern(t: &Nhwc) -> Vec<u32> {
    t.data.iter().map(|&v| u32::from(v > 0.0)).collect()
}

#[test]
fn conv2d_backward_matches_finite_differences() {
    let cases = [
        (3, 3, 2, 8, Padding::Same, true),
        (3, 3, 8, 5, Padding::Same, false),
        (1, 1, 4, 1, Padding::Same, false),
        (5, 5, 2, 3, Padding::Valid, true),
        (4, 4, 3, 2, Padding::Same, false),
    ];
    for (ci, &(kh, kw, cin, cout, padding, relu)) in cases.iter().enumerate() {
        let s = Conv2dSpec { kh, kw, cin, cout, padding, relu };
        let seed = 1000 * ci as u64;
        let mut x = rand_nhwc(2, 6, 7, cin, seed);
        let mut k = rand_vec(s.kernel_len(), seed + 1);
        let mut b = rand_vec(cout, seed + 2);
        let out = conv2d(&x, &k, &b, &s).expect("forward");
        let r = rand_vec(out.len(), seed + 3);
        let gout = Nhwc::from_vec(out.n, out.h, out.w, out.c, r.clone());
        let (mut gk, mut gb) = (vec![0.0; k.len()], vec![0.0; cout]);
        let gx = conv2d_backward(&x, &k, &s, &out, &gout, &mut gk, &mut gb).expect("backward");
        let eval = |x: &Nhwc, k: &[f32], b: &[f32]| {
            let o = conv2d(x, k, b, &s).expect("forward");
            (project(&o.data, &r), relu_pattern(&o))
        };
        let (atol, rtol) = (2e-3, 2e-3);
        let mut checked = 0;
        for i in probe_indices(x.len(), 40) {
            let (kk, bb, proto) = (k.clone(), b.clone(), x.clone());
            let (fd, ok) = central_diff(&mut x.data, i, 1e-2, |d| {
                eval(&Nhwc { data: d.to_vec(), ..proto.clone() }, &kk, &bb)
            });
            if ok {
                assert_grad(&format!("case {ci} input"), i, fd, gx.data[i], atol, rtol);
                checked += 1;
            }
        }
        for i in probe_indices(k.len(), 40) {
            let bb = b.clone();
            let (fd, ok) = central_diff(&mut k, i, 1e-2, |kd| eval(&x, kd, &bb));
            if ok {
                assert_grad(&format!("case {ci} kernel"), i, fd, gk[i], atol, rtol);
                checked += 1;
            }
        }
        for i in 0..cout {
            let kk = k.clone();
            let (fd, ok) = central_diff(&mut b, i, 1e-2, |bd| eval(&x, &kk, bd));
            if ok {
                assert_grad(&format!("case {ci} bias"), i, fd, gb[i], atol, rtol);
                checked += 1;
            }
        }
        assert!(checked > 40, "case {ci}: only {checked} probes away from ReLU kinks");
    }
}

/// Index of the first maximum of every window, the piecewise-linearity signature of a pool.
fn argmaxes(x: &Nhwc, s: PoolSpec) -> Vec<u32> {
    let (ho, wo) = s.out_size(x.h, x.w).expect("fits");
    let mut out = Vec::new();
    for n in 0..x.n {
        for yo in 0..ho {
            for xo in 0..wo {
                for c in 0..x.c {
                    let mut best = (f32::NEG_INFINITY, 0);
                    for dy in 0..s.k {
                        for dx in 0..s.k {
                            let v = x.data[x.idx(n, yo * s.stride + dy, xo * s.stride + dx, c)];
                            if v > best.0 {
                                best = (v, (dy * s.k + dx) as u32);
                            }
                        }
                    }
                    out.push(best.1);
                }
            }
        }
    }
    out
}

#[test]
fn max_pool_backward_matches_finite_differences_and_is_not_scaled() {
    for s in
        [PoolSpec { k: 4, stride: 4 }, PoolSpec { k: 3, stride: 1 }, PoolSpec { k: 2, stride: 2 }]
    {
        let mut x = rand_nhwc(2, 8, 8, 3, 7);
        let out = max_pool(&x, s).expect("pool");
        let r = rand_vec(out.len(), 8);
        let gout = Nhwc { data: r.clone(), ..out.clone() };
        let gx = max_pool_backward(&x, &out, &gout, s).expect("backward");
        for i in probe_indices(x.len(), 60) {
            let proto = x.clone();
            let (fd, ok) = central_diff(&mut x.data, i, 1e-3, |d| {
                let xx = Nhwc { data: d.to_vec(), ..proto.clone() };
                (project(&max_pool(&xx, s).expect("pool").data, &r), argmaxes(&xx, s))
            });
            if ok {
                assert_grad("max pool input", i, fd, gx.data[i], 1e-3, 1e-3);
            }
        }
        // With a unit output gradient each window hands exactly 1 (not 1/k²) to one input.
        let ones = Nhwc { data: vec![1.0; out.len()], ..out.clone() };
        let g1 = max_pool_backward(&x, &out, &ones, s).expect("backward");
        let total: f32 = g1.data.iter().sum();
        assert_eq!(total, out.len() as f32);
        if s.k == s.stride {
            assert!(g1.data.iter().all(|&v| v == 0.0 || v == 1.0));
        }
    }
}

#[test]
fn upsample_concat_sigmoid_backward_match_finite_differences() {
    let mut x = rand_nhwc(1, 3, 2, 2, 11);
    let r = rand_vec(x.len() * 16, 12);
    let up = upsample_nearest(&x, 4).expect("up");
    let gx = upsample_nearest_backward(&Nhwc { data: r.clone(), ..up }, 4).expect("up grad");
    for i in 0..x.len() {
        let proto = x.clone();
        let (fd, _) = central_diff(&mut x.data, i, 1e-2, |d| {
            (
                project(
                    &upsample_nearest(&Nhwc { data: d.to_vec(), ..proto.clone() }, 4)
                        .expect("up")
                        .data,
                    &r,
                ),
                vec![],
            )
        });
        assert_grad("upsample", i, fd, gx.data[i], 1e-4, 1e-4);
    }

    let a = rand_nhwc(1, 2, 3, 2, 13);
    let b = rand_nhwc(1, 2, 3, 3, 14);
    let cat = concat_channels(&a, &b).expect("cat");
    let r = rand_vec(cat.len(), 15);
    let (ga, gb) = concat_channels_backward(&Nhwc { data: r.clone(), ..cat }, 2).expect("split");
    for px in 0..6 {
        assert_eq!(&ga.data[px * 2..px * 2 + 2], &r[px * 5..px * 5 + 2]);
        assert_eq!(&gb.data[px * 3..px * 3 + 3], &r[px * 5 + 2..px * 5 + 5]);
    }

    let mut z = rand_nhwc(1, 2, 2, 3, 16);
    z.data.iter_mut().for_each(|v| *v *= 6.0);
    let s = sigmoid(&z);
    let r = rand_vec(z.len(), 17);
    let gz = sigmoid_backward(&s, &Nhwc { data: r.clone(), ..s.clone() });
    for i in 0..z.len() {
        let proto = z.clone();
        let (fd, _) = central_diff(&mut z.data, i, 1e-3, |d| {
            (project(&sigmoid(&Nhwc { data: d.to_vec(), ..proto.clone() }).data, &r), vec![])
        });
        assert_grad("sigmoid", i, fd, gz.data[i], 1e-3, 1e-3);
    }
}

/// The plain composition `conv(concat(upsample(low), skip))` and its backward.
fn composed(
    low: &Nhwc,
    skip: &Nhwc,
    k: &[f32],
    b: &[f32],
    s: &UpConvSpec,
    gout: Option<&Nhwc>,
) -> (Nhwc, Option<(Nhwc, Nhwc, Vec<f32>, Vec<f32>)>) {
    let up = upsample_nearest(low, s.k).expect("up");
    let cat = if s.low_first { concat_channels(&up, skip) } else { concat_channels(skip, &up) }
        .expect("cat");
    let cs = Conv2dSpec::same3x3(s.cin(), s.cout, s.relu);
    let out = conv2d(&cat, k, b, &cs).expect("conv");
    let grads = gout.map(|g| {
        let (mut gk, mut gb) = (vec![0.0; k.len()], vec![0.0; s.cout]);
        let gcat = conv2d_backward(&cat, k, &cs, &out, g, &mut gk, &mut gb).expect("conv grad");
        let first = if s.low_first { s.c_low } else { s.c_skip };
        let (g1, g2) = concat_channels_backward(&gcat, first).expect("split");
        let (gup, gskip) = if s.low_first { (g1, g2) } else { (g2, g1) };
        (upsample_nearest_backward(&gup, s.k).expect("up grad"), gskip, gk, gb)
    });
    (out, grads)
}

#[test]
fn fused_upconv_equals_upsample_concat_conv_forward_and_backward() {
    let cases = [
        (4, 16, 8, 8, true, 4, 5),
        (4, 3, 2, 5, false, 2, 3),
        (2, 8, 4, 1, true, 3, 4),
        (4, 128, 64, 64, true, 1, 1),
    ];
    for (ci, &(k, c_low, c_skip, cout, low_first, hl, wl)) in cases.iter().enumerate() {
        let s = UpConvSpec { k, c_low, c_skip, cout, low_first, relu: ci != 2 };
        let seed = 50 * ci as u64;
        let low = rand_nhwc(2, hl, wl, c_low, seed);
        let skip = rand_nhwc(2, hl * k, wl * k, c_skip, seed + 1);
        let kern = rand_vec(s.kernel_len(), seed + 2);
        let b = rand_vec(cout, seed + 3);
        let fused = upconv2d(&low, &skip, &kern, &b, &s).expect("fused");
        let gout = Nhwc { data: rand_vec(fused.len(), seed + 4), ..fused.clone() };
        let (plain, grads) = composed(&low, &skip, &kern, &b, &s, Some(&gout));
        // Pre-summing the kernels changes the summation order: agreement to rounding.
        assert_close(&format!("case {ci} forward"), &fused.data, &plain.data, 5e-5);
        let (gl, gs, gk, gb) = grads.expect("grads");
        let (mut fk, mut fb) = (vec![0.0; kern.len()], vec![0.0; cout]);
        let (fl, fs) = upconv2d_backward(&low, &skip, &kern, &s, &fused, &gout, &mut fk, &mut fb)
            .expect("fused grad");
        assert_close(&format!("case {ci} grad low"), &fl.data, &gl.data, 1e-4);
        assert_close(&format!("case {ci} grad skip"), &fs.data, &gs.data, 1e-4);
        assert_close(&format!("case {ci} grad kernel"), &fk, &gk, 1e-4);
        assert_close(&format!("case {ci} grad bias"), &fb, &gb, 1e-4);
    }
}
