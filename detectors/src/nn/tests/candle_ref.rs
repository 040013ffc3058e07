//! Forward passes against candle 0.11's CPU ops (NCHW), to 1e-5.

use candle_core::{Device, Tensor};

use super::util::*;
use crate::nn::{
    Conv2dSpec, Padding, PoolSpec, concat_channels, conv2d, max_pool, relu, sigmoid,
    upsample_nearest,
};

fn candle_conv(x: &crate::nn::Nhwc, k: &[f32], b: &[f32], s: &Conv2dSpec) -> crate::nn::Nhwc {
    let pad = match s.padding {
        Padding::Same => (s.kh - 1) / 2,
        Padding::Valid => 0,
    };
    let kt = kernel_to_candle(k, s.kh, s.kw, s.cin, s.cout);
    let bt = Tensor::from_vec(b.to_vec(), (1, s.cout, 1, 1), &Device::Cpu).expect("bias");
    let mut y =
        to_candle(x).conv2d(&kt, pad, 1, 1, 1).and_then(|y| y.broadcast_add(&bt)).expect("conv");
    if s.relu {
        y = y.relu().expect("relu");
    }
    from_candle(&y)
}

#[test]
fn conv2d_matches_candle_for_odd_kernels_and_channel_counts() {
    let cases = [
        (3, 3, 1, 8, Padding::Same, true, 17, 19),
        (3, 3, 8, 8, Padding::Same, true, 20, 37),
        (3, 3, 5, 24, Padding::Same, false, 9, 13),
        (3, 3, 24, 16, Padding::Same, true, 6, 7),
        (3, 3, 32, 48, Padding::Same, true, 5, 5),
        (1, 1, 8, 1, Padding::Same, false, 7, 33),
        (1, 1, 3, 12, Padding::Same, true, 4, 5),
        (5, 5, 3, 7, Padding::Same, false, 9, 11),
        (5, 5, 2, 4, Padding::Valid, true, 9, 12),
        (3, 3, 4, 33, Padding::Valid, false, 6, 8),
    ];
    for (i, &(kh, kw, cin, cout, padding, relu, h, w)) in cases.iter().enumerate() {
        let s = Conv2dSpec { kh, kw, cin, cout, padding, relu };
        let x = rand_nhwc(2, h, w, cin, 10 + i as u64);
        let k = rand_vec(s.kernel_len(), 100 + i as u64);
        let b = rand_vec(cout, 200 + i as u64);
        let ours = conv2d(&x, &k, &b, &s).expect("conv2d");
        let theirs = candle_conv(&x, &k, &b, &s);
        assert_eq!(
            (ours.n, ours.h, ours.w, ours.c),
            (theirs.n, theirs.h, theirs.w, theirs.c),
            "case {i}"
        );
        assert_close(&format!("conv case {i}"), &ours.data, &theirs.data, 1e-5);
    }
}

#[test]
fn max_pool_matches_candle_for_stride_k_and_stride_1() {
    let x = rand_nhwc(2, 16, 12, 5, 1);
    for (k, stride) in [(4, 4), (2, 2), (3, 1), (2, 1)] {
        let ours = max_pool(&x, PoolSpec { k, stride }).expect("pool");
        let theirs =
            from_candle(&to_candle(&x).max_pool2d_with_stride(k, stride).expect("candle pool"));
        assert_eq!((ours.h, ours.w), (theirs.h, theirs.w));
        assert_eq!(max_abs_diff(&ours.data, &theirs.data), 0.0, "pool {k}/{stride}");
    }
}

#[test]
fn upsample_concat_relu_sigmoid_match_candle() {
    let x = rand_nhwc(2, 3, 5, 4, 2);
    let up = upsample_nearest(&x, 4).expect("up");
    let theirs = from_candle(&to_candle(&x).upsample_nearest2d(12, 20).expect("candle up"));
    assert_eq!(max_abs_diff(&up.data, &theirs.data), 0.0);

    let a = rand_nhwc(2, 4, 3, 3, 3);
    let b = rand_nhwc(2, 4, 3, 5, 4);
    let cat = concat_channels(&a, &b).expect("cat");
    let theirs = from_candle(&Tensor::cat(&[to_candle(&a), to_candle(&b)], 1).expect("candle cat"));
    assert_eq!(max_abs_diff(&cat.data, &theirs.data), 0.0);

    let r = relu(&x);
    assert_eq!(max_abs_diff(&r.data, &from_candle(&to_candle(&x).relu().expect("relu")).data), 0.0);
    let big = crate::nn::Nhwc::from_vec(1, 1, 2, 3, vec![-20.0, -3.0, -0.5, 0.0, 4.0, 30.0]);
    for t in [&x, &big] {
        let s = sigmoid(t);
        let theirs = from_candle(&candle_nn::ops::sigmoid(&to_candle(t)).expect("sigmoid"));
        assert_close("sigmoid", &s.data, &theirs.data, 1e-6);
    }
}
