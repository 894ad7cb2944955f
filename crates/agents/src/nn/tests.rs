//! Gradient checks against central finite differences of an f64 reference forward pass.

use super::*;
use crate::rng::{seeded, uniform};

/// Naive f64 forward of the same network, returning the MSE loss against `target`.
fn loss_f64(
    mlp: &Mlp,
    params: &[f64],
    acts: &[Activation],
    x: &[f64],
    batch: usize,
    target: &[f64],
) -> f64 {
    let mut h: Vec<f64> = x.to_vec();
    for (l, (_, shape, range)) in mlp.tensors().chunks(2).map(|c| c[0].clone()).enumerate() {
        let (out, inp) = (shape[0], shape[1]);
        let w = &params[range.clone()];
        let b = &params[range.end..range.end + out];
        let mut y = vec![0.0; batch * out];
        for r in 0..batch {
            for j in 0..out {
                let mut z = b[j];
                for k in 0..inp {
                    z += h[r * inp + k] * w[j * inp + k];
                }
                y[r * out + j] = match acts[l] {
                    Activation::Identity => z,
                    Activation::Relu => z.max(0.0),
                    Activation::Tanh => z.tanh(),
                };
            }
        }
        h = y;
    }
    h.iter().zip(target).map(|(p, t)| (p - t) * (p - t)).sum::<f64>() / h.len() as f64
}

fn check(sizes: &[usize], hidden: Activation, output: Activation, batch: usize) {
    let mut rng = seeded(7);
    let mut mlp = Mlp::new(sizes, hidden, output, batch, &mut rng);
    let (din, dout) = (sizes[0], *sizes.last().unwrap());
    let x: Vec<f32> = (0..batch * din).map(|_| uniform(&mut rng, -1.0, 1.0) as f32).collect();
    let t: Vec<f32> = (0..batch * dout).map(|_| uniform(&mut rng, -1.0, 1.0) as f32).collect();
    let y = mlp.forward(&x, batch).to_vec();
    let mut g = vec![0.0; y.len()];
    mse_loss(&y, &t, &mut g);
    mlp.output_grad_mut().copy_from_slice(&g);
    mlp.backward(true, Some(0..din));

    let acts: Vec<Activation> =
        (0..sizes.len() - 1).map(|l| if l + 2 == sizes.len() { output } else { hidden }).collect();
    let p64: Vec<f64> = mlp.params().iter().map(|&p| p as f64).collect();
    let x64: Vec<f64> = x.iter().map(|&v| v as f64).collect();
    let t64: Vec<f64> = t.iter().map(|&v| v as f64).collect();
    let h = 1e-6;
    let close = |a: f64, b: f64, what: &str| {
        assert!((a - b).abs() <= 1e-4 + 1e-3 * b.abs(), "{what}: analytic {a} vs numeric {b}");
    };
    for i in 0..p64.len() {
        let (mut pp, mut pm) = (p64.clone(), p64.clone());
        pp[i] += h;
        pm[i] -= h;
        let num = (loss_f64(&mlp, &pp, &acts, &x64, batch, &t64)
            - loss_f64(&mlp, &pm, &acts, &x64, batch, &t64))
            / (2.0 * h);
        close(mlp.grads()[i] as f64, num, &format!("param {i}"));
    }
    let dx = mlp.input_grad(din).to_vec();
    for i in 0..x64.len() {
        let (mut xp, mut xm) = (x64.clone(), x64.clone());
        xp[i] += h;
        xm[i] -= h;
        let num = (loss_f64(&mlp, &p64, &acts, &xp, batch, &t64)
            - loss_f64(&mlp, &p64, &acts, &xm, batch, &t64))
            / (2.0 * h);
        close(dx[i] as f64, num, &format!("input {i}"));
    }
}

#[test]
fn gradients_match_finite_differences_tanh() {
    check(&[3, 5, 4, 2], Activation::Tanh, Activation::Tanh, 4);
}

#[test]
fn gradients_match_finite_differences_relu() {
    check(&[5, 7, 6, 1], Activation::Relu, Activation::Identity, 4);
}

#[test]
fn gradients_match_finite_differences_larger_batch() {
    check(&[4, 9, 3], Activation::Relu, Activation::Tanh, 20);
}

#[test]
fn batched_forward_matches_row_by_row_after_other_batches() {
    let mut rng = seeded(5);
    let mut mlp = Mlp::new(&[3, 17, 2], Activation::Relu, Activation::Identity, 40, &mut rng);
    // Fill the buffers with huge values first.
    mlp.forward(&vec![1e30; 40 * 3], 40);
    let x: Vec<f32> = (0..37 * 3).map(|_| uniform(&mut rng, -1.0, 1.0) as f32).collect();
    let y = mlp.forward(&x, 37).to_vec();
    assert!(y.iter().all(|v| v.is_finite()));
    mlp.output_grad_mut().fill(1.0);
    mlp.backward(true, None);
    assert!(mlp.grads().iter().all(|g| g.is_finite()));
    for r in 0..37 {
        let one = mlp.forward(&x[r * 3..r * 3 + 3], 1).to_vec();
        for c in 0..2 {
            assert!((one[c] - y[r * 2 + c]).abs() < 1e-5, "row {r}");
        }
    }
}

#[test]
fn input_grad_column_range() {
    let mut rng = seeded(3);
    let mut mlp = Mlp::new(&[5, 6, 1], Activation::Relu, Activation::Identity, 2, &mut rng);
    let x: Vec<f32> = (0..10).map(|i| i as f32 * 0.1 - 0.4).collect();
    mlp.forward(&x, 2);
    mlp.output_grad_mut().fill(1.0);
    mlp.backward(false, Some(0..5));
    let full = mlp.input_grad(5).to_vec();
    mlp.backward(false, Some(3..5));
    let part = mlp.input_grad(2).to_vec();
    for r in 0..2 {
        assert_eq!(&full[r * 5 + 3..r * 5 + 5], &part[r * 2..r * 2 + 2]);
    }
}

#[test]
fn soft_update_formula() {
    let mut rng = seeded(1);
    let src = Mlp::new(&[2, 3, 1], Activation::Relu, Activation::Identity, 1, &mut rng);
    let mut dst = Mlp::new(&[2, 3, 1], Activation::Relu, Activation::Identity, 1, &mut rng);
    let before = dst.params().to_vec();
    dst.soft_update_from(&src, 0.005);
    for ((t, p), b) in dst.params().iter().zip(src.params()).zip(before) {
        assert_eq!(*t, 0.005f32 * p + 0.995f32 * b);
    }
}

#[test]
fn torch_default_init_bounds() {
    let mut rng = seeded(2);
    let mlp = Mlp::new(&[16, 400, 1], Activation::Relu, Activation::Identity, 1, &mut rng);
    let t = mlp.tensors();
    let w1 = &mlp.params()[t[0].2.clone()];
    assert!(w1.iter().all(|w| w.abs() <= 0.25));
    assert!(w1.iter().any(|w| w.abs() > 0.24));
    let w2 = &mlp.params()[t[2].2.clone()];
    assert!(w2.iter().all(|w| w.abs() <= 0.05) && w2.iter().any(|w| w.abs() > 0.049));
}
