//! Element-wise passes of the MLP: fused bias + activation, activation gradient with the bias
//! gradient, Polyak averaging, and the narrow transposes at the network's edges.

use super::simd::multiversion;
use serde::{Deserialize, Serialize};

/// Element-wise activation applied after a layer's affine map.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Activation {
    /// `y = z`.
    Identity,
    /// `y = max(z, 0)` (NaN stays NaN, as `torch.relu`).
    Relu,
    /// `y = tanh(z)`.
    Tanh,
}

/// `dst[c * ld + r] = src[r * cols + c]` for `rows x cols` row-major `src`.
pub(crate) fn transpose_into(src: &[f32], rows: usize, cols: usize, dst: &mut [f32], ld: usize) {
    // Column by column: the stores run along `dst` and the strided loads stay in the small
    // source. Row by row, the stores `ld` floats apart alias the loads 4 KiB apart when `ld`
    // is 256 (batch 256), and every load waits (the SAC 256-256/b256 step spent a quarter of
    // its time here).
    let src = &src[..rows * cols];
    for (c, col) in dst.chunks_mut(ld).take(cols).enumerate() {
        for (r, d) in col[..rows].iter_mut().enumerate() {
            *d = src[r * cols + c];
        }
    }
}

/// `dst[r * cols + c] = src[c * ld + r]`: back to row-major `rows x cols`.
pub(crate) fn transpose_from(src: &[f32], ld: usize, cols: usize, dst: &mut [f32], rows: usize) {
    for (r, row) in dst.chunks_exact_mut(cols).take(rows).enumerate() {
        for (c, v) in row.iter_mut().enumerate() {
            *v = src[c * ld + r];
        }
    }
}

multiversion! {
    /// `y = act(y + b)` over one feature row.
    pub(crate) fn bias_act(y: &mut [f32], b: f32, act: Activation) {
        match act {
            Activation::Identity => y.iter_mut().for_each(|v| *v += b),
            // `z < 0 ? 0 : z` keeps NaN (f32::max would turn NaN into 0).
            Activation::Relu => y.iter_mut().for_each(|v| {
                let z = *v + b;
                *v = if z < 0.0 { 0.0 } else { z };
            }),
            Activation::Tanh => y.iter_mut().for_each(|v| *v = (*v + b).tanh()),
        }
    }
}

/// `d *= act'(y)` over one feature row; returns the row's sum (the bias gradient).
pub(crate) fn act_grad(d: &mut [f32], y: &[f32], act: Activation) -> f32 {
    match act {
        Activation::Identity => {}
        Activation::Relu => relu_grad(d, y),
        Activation::Tanh => d.iter_mut().zip(y).for_each(|(d, &y)| *d *= 1.0 - y * y),
    }
    sum(d)
}

/// Sum in 16 interleaved partial sums (vectorisable, and the same order on every CPU).
fn sum(d: &[f32]) -> f32 {
    let mut acc = [0.0f32; 16];
    let chunks = d.chunks_exact(16);
    let rest: f32 = chunks.remainder().iter().sum();
    for c in chunks {
        acc.iter_mut().zip(c).for_each(|(a, v)| *a += v);
    }
    acc.iter().sum::<f32>() + rest
}

multiversion! {
    fn relu_grad(d: &mut [f32], y: &[f32]) {
        d.iter_mut().zip(y).for_each(|(d, &y)| *d = if y > 0.0 { *d } else { 0.0 });
    }
}

multiversion! {
    /// `t = a * p + b * t`, element-wise.
    pub(crate) fn polyak(t: &mut [f32], p: &[f32], a: f32, b: f32) {
        t.iter_mut().zip(p).for_each(|(t, p)| *t = a * p + b * *t);
    }
}
