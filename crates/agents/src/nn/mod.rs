//! A small f32 MLP engine: dense layers, ReLU/tanh, MSE, Adam (torch semantics), soft updates.

mod adam;
mod gemm;
mod kernels;
mod mlp;
pub mod simd;

pub use adam::{Adam, BETAS, EPS};
#[doc(hidden)]
pub use gemm::in_gemm;
pub use gemm::{record as record_gemm, replay_seconds as gemm_replay_seconds, GemmCall};
pub use kernels::Activation;
pub use mlp::Mlp;

/// `F.mse_loss(pred, target)` (mean); writes dLoss/dPred into `grad` and returns the loss (f64 sum).
pub fn mse_loss(pred: &[f32], target: &[f32], grad: &mut [f32]) -> f64 {
    assert!(pred.len() == target.len() && pred.len() == grad.len());
    let n = pred.len() as f32;
    let scale = 2.0 / n;
    let mut sum = 0.0f64;
    for ((g, &p), &t) in grad.iter_mut().zip(pred).zip(target) {
        let d = p - t;
        sum += (d * d) as f64;
        *g = scale * d;
    }
    sum / pred.len() as f64
}

#[cfg(test)]
mod tests;
