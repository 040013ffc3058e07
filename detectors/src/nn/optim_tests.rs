use super::*;
use rand::{RngExt, SeedableRng, rngs::StdRng};

/// `f(w) = a/2 (w - c)²` for one scalar: sets the gradient `a (w - c)`.
fn quadratic_grad(params: &mut [Param], a: f32, c: f32) {
    params[0].grad[0] = a * (params[0].value[0] - c);
}

fn scalar(w: f32) -> Vec<Param> {
    vec![Param::new("w", vec![1], vec![w])]
}

fn close(got: f32, want: f64) {
    assert!((f64::from(got) - want).abs() <= 1e-6 * (1.0 + want.abs()), "{got} vs {want}");
}

#[test]
fn adam_two_steps_match_hand_computation() {
    // f = 3/2 (w - 1)², w0 = 3: g1 = 6.
    let (lr, b1, b2, eps) = (0.1f64, 0.9f64, 0.999f64, 1e-7f64);
    let mut params = scalar(3.0);
    let mut opt = Optimizer::new(OptimizerConfig::adam(lr), &params).unwrap();
    quadratic_grad(&mut params, 3.0, 1.0);
    opt.step(&mut params).unwrap();
    let (m1, v1) = ((1.0 - b1) * 6.0, (1.0 - b2) * 36.0);
    let w1 = 3.0 - lr * (1.0 - b2).sqrt() / (1.0 - b1) * m1 / (v1.sqrt() + eps);
    close(params[0].value[0], w1);
    // Step 2 with g2 = 3 (w1 - 1).
    quadratic_grad(&mut params, 3.0, 1.0);
    opt.step(&mut params).unwrap();
    let g2 = 3.0 * (w1 - 1.0);
    let (m2, v2) = (b1 * m1 + (1.0 - b1) * g2, b2 * v1 + (1.0 - b2) * g2 * g2);
    let alpha2 = lr * (1.0 - b2 * b2).sqrt() / (1.0 - b1 * b1);
    close(params[0].value[0], w1 - alpha2 * m2 / (v2.sqrt() + eps));
    assert_eq!(opt.iterations(), 2);
}

#[test]
fn adamw_decays_before_the_adam_step() {
    let mut params = scalar(3.0);
    let config = OptimizerConfig::AdamW {
        learning_rate: 0.1,
        beta_1: 0.9,
        beta_2: 0.999,
        epsilon: 1e-7,
        weight_decay: 0.5,
    };
    let mut opt = Optimizer::new(config, &params).unwrap();
    quadratic_grad(&mut params, 3.0, 1.0);
    opt.step(&mut params).unwrap();
    // 3 - 3 * 0.5 * 0.1 = 2.85, then the Adam step of size ~lr * sign(g).
    let adam = 0.1 * 0.001f64.sqrt() * 6.0 / (0.001f64.sqrt() * 6.0 + 1e-7);
    close(params[0].value[0], 2.85 - adam);
}

#[test]
fn sgd_momentum_and_nesterov_match_hand_computation() {
    // f = 1/2 w², w0 = 1, lr 1/2, μ 1/2.
    for nesterov in [false, true] {
        let mut params = scalar(1.0);
        let mut opt = Optimizer::new(OptimizerConfig::sgd(0.5, 0.5, nesterov), &params).unwrap();
        quadratic_grad(&mut params, 1.0, 0.0);
        opt.step(&mut params).unwrap();
        // v1 = -1/2; plain: w1 = 1/2; Nesterov: w1 = 1 - 1/4 - 1/2 = 1/4.
        let w1 = if nesterov { 1.0 / 4.0 } else { 1.0 / 2.0 };
        close(params[0].value[0], w1);
        quadratic_grad(&mut params, 1.0, 0.0);
        opt.step(&mut params).unwrap();
        // v2 = -1/4 - w1/2; plain: w2 = w1 + v2; Nesterov: w2 = w1 + v2/2 - w1/2.
        let v2 = -1.0 / 4.0 - w1 / 2.0;
        let w2 = if nesterov { w1 + v2 / 2.0 - w1 / 2.0 } else { w1 + v2 };
        close(params[0].value[0], w2);
    }
}

/// `min |A x - b|² / (2 rows)` over a 4-vector split into two parameters (2 + 2 values).
fn least_squares(config: OptimizerConfig, steps: usize) -> Vec<f32> {
    let mut rng = StdRng::seed_from_u64(7);
    let rows = 24;
    let a: Vec<[f32; 4]> =
        (0..rows).map(|_| std::array::from_fn(|_| rng.random_range(-1.0f32..1.0))).collect();
    let truth = [0.5f32, -1.0, 2.0, 0.25];
    let b: Vec<f32> = a.iter().map(|r| r.iter().zip(&truth).map(|(x, y)| x * y).sum()).collect();
    let mut params = vec![
        Param::new("x/head", vec![2], vec![0.0; 2]),
        Param::new("x/tail", vec![2], vec![0.0; 2]),
    ];
    let mut opt = Optimizer::new(config, &params).unwrap();
    for _ in 0..steps {
        let x = [params[0].value[0], params[0].value[1], params[1].value[0], params[1].value[1]];
        let mut grad = [0.0f32; 4];
        for (r, &bi) in a.iter().zip(&b) {
            let residual: f32 = r.iter().zip(&x).map(|(p, q)| p * q).sum::<f32>() - bi;
            grad.iter_mut().zip(r).for_each(|(g, &ri)| *g += residual * ri / rows as f32);
        }
        params[0].grad.copy_from_slice(&grad[..2]);
        params[1].grad.copy_from_slice(&grad[2..]);
        opt.step(&mut params).unwrap();
    }
    let x = [params[0].value[0], params[0].value[1], params[1].value[0], params[1].value[1]];
    x.iter().zip(&truth).map(|(x, t)| (x - t).abs()).collect()
}

#[test]
fn optimisers_converge_on_least_squares() {
    for (config, steps) in [
        (OptimizerConfig::adam(0.02), 3000),
        (OptimizerConfig::sgd(0.5, 0.0, false), 3000),
        (OptimizerConfig::sgd(0.2, 0.9, false), 1500),
        (OptimizerConfig::sgd(0.2, 0.9, true), 1500),
    ] {
        let errors = least_squares(config, steps);
        assert!(errors.iter().all(|e| *e < 1e-3), "{config:?}: errors {errors:?}");
    }
    // Weight decay pulls AdamW's solution towards zero, a little.
    let errors = least_squares(OptimizerConfig::adamw(0.02), 3000);
    assert!(errors.iter().all(|e| *e < 0.05), "adamw: errors {errors:?}");
}

#[test]
fn non_finite_gradient_changes_nothing() {
    let mut params =
        vec![Param::new("a", vec![2], vec![1.0, 2.0]), Param::new("b", vec![1], vec![3.0])];
    let mut opt = Optimizer::new(OptimizerConfig::adam(0.1), &params).unwrap();
    params[0].grad = vec![1.0, 1.0];
    params[1].grad = vec![f32::NAN];
    let before = (params.iter().map(|p| p.value.clone()).collect::<Vec<_>>(), opt.clone());
    let err = opt.step(&mut params).unwrap_err();
    assert!(matches!(&err, TrainError::NonFinite { what } if what.contains('b')), "{err}");
    assert_eq!((params.iter().map(|p| p.value.clone()).collect(), opt), before);
}

#[test]
fn mismatched_parameters_and_bad_configs_are_errors() {
    let params = scalar(1.0);
    let mut opt = Optimizer::new(OptimizerConfig::adam(0.1), &params).unwrap();
    let mut other = vec![Param::new("w", vec![2], vec![0.0; 2])];
    assert!(matches!(opt.step(&mut other), Err(TrainError::ShapeMismatch { .. })));
    for config in [
        OptimizerConfig::adam(f64::NAN),
        OptimizerConfig::adam(-1.0),
        OptimizerConfig::sgd(0.1, 1.0, false),
        OptimizerConfig::Adam { learning_rate: 0.1, beta_1: 1.0, beta_2: 0.9, epsilon: 1e-7 },
    ] {
        assert!(matches!(Optimizer::new(config, &params), Err(TrainError::InvalidConfig { .. })));
    }
    assert!(opt.set_learning_rate(f64::INFINITY).is_err());
    opt.set_learning_rate(0.01).unwrap();
    assert_eq!(opt.config().learning_rate(), 0.01);
}
