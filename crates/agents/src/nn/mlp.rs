//! A multi-layer perceptron with forward and backward passes into buffers allocated up front.
//!
//! At the API, activations are row-major `batch x features`; layer `l` has weight `[out, in]`
//! (PyTorch's `nn.Linear` layout) and bias `[out]`, all in one flat `params` vector in the order
//! `l1.weight, l1.bias, l2.weight, ...`, so that Adam, soft updates and copies are single loops.
//!
//! Inside, activations and their gradients are kept feature-major (`features x batch`): then
//! the left operand of the forward and input-gradient GEMMs is contiguous along the batch and
//! the `gemm` crate does not gather it (its packing fell from 17% to 5% of a TD3 step). Inputs
//! and outputs, narrow, are transposed at the network's edges.

use super::adam::Adam;
use super::gemm::{matmul, View};
use super::kernels::{act_grad, bias_act, polyak, transpose_from, transpose_into, Activation};
use crate::rng::{uniform, Rng};
use std::ops::Range;

#[derive(Clone, Debug)]
struct Layer {
    inp: usize,
    out: usize,
    w: usize, // offset of the weight in `params`
    b: usize, // offset of the bias
    act: Activation,
}

/// A dense network `sizes[0] -> sizes[1] -> ... -> sizes[n]`.
#[derive(Clone, Debug)]
pub struct Mlp {
    layers: Vec<Layer>,
    params: Vec<f32>,
    grads: Vec<f32>,
    cap: usize,            // batch capacity of the buffers
    batch: usize,          // rows of the last forward
    input: Vec<f32>,       // input of the last forward, [in x cap]
    outs: Vec<Vec<f32>>,   // post-activation output of each layer, [out x cap]
    deltas: Vec<Vec<f32>>, // dLoss/d(output) of each layer, [out x cap]
    dinput: Vec<f32>,      // dLoss/d(input columns), [in x cap]
    out_rows: Vec<f32>,    // output, batch-major [batch x out]
    dout_rows: Vec<f32>,   // dLoss/d(output), batch-major
    din_rows: Vec<f32>,    // dLoss/d(input columns), batch-major
}

impl Mlp {
    /// A network with every parameter zero; `hidden` activation on all layers but the last,
    /// `output` on the last. Buffers are sized for batches up to `batch_capacity`.
    pub fn zeros(
        sizes: &[usize],
        hidden: Activation,
        output: Activation,
        batch_capacity: usize,
    ) -> Self {
        assert!(
            sizes.len() >= 2 && !sizes.contains(&0),
            "an MLP needs positive input and output sizes"
        );
        let mut layers = Vec::new();
        let mut off = 0;
        for l in 0..sizes.len() - 1 {
            let (inp, out) = (sizes[l], sizes[l + 1]);
            let act = if l + 2 == sizes.len() { output } else { hidden };
            layers.push(Layer { inp, out, w: off, b: off + inp * out, act });
            off += inp * out + out;
        }
        let mut mlp = Mlp {
            layers,
            params: vec![0.0; off],
            grads: vec![0.0; off],
            cap: 0,
            batch: 0,
            input: Vec::new(),
            outs: Vec::new(),
            deltas: Vec::new(),
            dinput: Vec::new(),
            out_rows: Vec::new(),
            dout_rows: Vec::new(),
            din_rows: Vec::new(),
        };
        mlp.reserve_batch(batch_capacity.max(1));
        mlp
    }

    /// PyTorch's default `nn.Linear` initialisation: weights and biases U(-1/sqrt(fan_in), 1/sqrt(fan_in)).
    pub fn new(
        sizes: &[usize],
        hidden: Activation,
        output: Activation,
        batch_capacity: usize,
        rng: &mut Rng,
    ) -> Self {
        let mut mlp = Self::zeros(sizes, hidden, output, batch_capacity);
        for l in 0..mlp.layers.len() {
            let Layer { inp, out, w, .. } = mlp.layers[l];
            let bound = 1.0 / (inp as f64).sqrt();
            for p in &mut mlp.params[w..w + inp * out + out] {
                *p = uniform(rng, -bound, bound) as f32;
            }
        }
        mlp
    }

    /// Grow the buffers to hold batches of `batch` rows (allocates only when growing).
    pub fn reserve_batch(&mut self, batch: usize) {
        let cap = batch;
        if cap <= self.cap {
            return;
        }
        let (inp, out) = (self.input_dim(), self.output_dim());
        self.cap = cap;
        self.input = vec![0.0; inp * cap];
        self.outs = self.layers.iter().map(|l| vec![0.0; l.out * cap]).collect();
        self.deltas = self.layers.iter().map(|l| vec![0.0; l.out * cap]).collect();
        self.dinput = vec![0.0; inp * cap];
        self.out_rows = vec![0.0; out * cap];
        self.dout_rows = vec![0.0; out * cap];
        self.din_rows = vec![0.0; inp * cap];
    }

    /// Input width.
    pub fn input_dim(&self) -> usize {
        self.layers[0].inp
    }

    /// Output width.
    pub fn output_dim(&self) -> usize {
        self.layers.last().unwrap().out
    }

    /// Number of dense layers.
    pub fn num_layers(&self) -> usize {
        self.layers.len()
    }

    /// Forward pass of `batch` rows of `x` (`[batch x input_dim]`); returns `[batch x output_dim]`.
    pub fn forward(&mut self, x: &[f32], batch: usize) -> &[f32] {
        self.forward_concat(&[x], batch)
    }

    /// Forward pass on the column-wise concatenation of `parts` (each `[batch x width_i]`, the
    /// widths adding up to `input_dim`), as `torch.cat(parts, 1)`.
    pub fn forward_concat(&mut self, parts: &[&[f32]], batch: usize) -> &[f32] {
        self.reserve_batch(batch);
        let (rows, inp, cap) = (batch, self.input_dim(), self.cap);
        let mut col = 0;
        for part in parts {
            assert!(batch > 0 && part.len() % batch == 0, "forward: input length");
            let w = part.len() / batch;
            assert!(col + w <= inp, "forward: inputs wider than the first layer");
            transpose_into(part, batch, w, &mut self.input[col * rows..], rows);
            col += w;
        }
        assert_eq!(col, inp, "forward: inputs narrower than the first layer");
        debug_assert!(rows <= cap);
        self.batch = batch;
        self.run_layers();
        let (last, out) = (self.layers.len() - 1, self.output_dim());
        transpose_from(&self.outs[last], rows, out, &mut self.out_rows[..batch * out], batch);
        &self.out_rows[..batch * out]
    }

    /// Forward pass of `batch` rows given feature by feature (`x_cols[k * batch + b]`, as
    /// [`Mlp::output_cols`] of another net gives them); returns `[batch x output_dim]`. Saves
    /// the two transposes between a trunk and its heads.
    pub fn forward_from_cols(&mut self, x_cols: &[f32], batch: usize) -> &[f32] {
        self.reserve_batch(batch);
        let inp = self.input_dim();
        assert_eq!(x_cols.len(), inp * batch, "forward: input length");
        self.input[..inp * batch].copy_from_slice(x_cols);
        self.batch = batch;
        self.run_layers();
        let (last, out) = (self.layers.len() - 1, self.output_dim());
        transpose_from(&self.outs[last], batch, out, &mut self.out_rows[..batch * out], batch);
        &self.out_rows[..batch * out]
    }

    /// Forward pass of `batch` rows of `x` (`[batch x input_dim]`) leaving the output feature
    /// by feature in [`Mlp::output_cols`] (no row-major copy).
    pub fn forward_to_cols(&mut self, x: &[f32], batch: usize) -> &[f32] {
        self.reserve_batch(batch);
        let inp = self.input_dim();
        assert!(batch > 0 && x.len() == inp * batch, "forward: input length");
        transpose_into(x, batch, inp, &mut self.input[..inp * batch], batch);
        self.batch = batch;
        self.run_layers();
        self.output_cols()
    }

    /// The last forward pass's output feature by feature (`[output_dim x batch]`).
    pub fn output_cols(&self) -> &[f32] {
        let last = self.layers.len() - 1;
        &self.outs[last][..self.output_dim() * self.batch]
    }

    /// The layers on `self.input` (feature by feature, `self.batch` rows).
    fn run_layers(&mut self) {
        let rows = self.batch;
        for l in 0..self.layers.len() {
            let Layer { inp, out, w, b, act } = self.layers[l];
            let (below, here) = self.outs.split_at_mut(l);
            let x = if l == 0 { &self.input[..inp * rows] } else { &below[l - 1][..inp * rows] };
            let y = &mut here[0][..out * rows];
            // y[b, j] = sum_k x[b, k] W[j, k], stored y[j * rows + b]; then y = act(y + bias), one pass.
            let weight = &self.params[w..w + inp * out];
            matmul(
                rows,
                out,
                inp,
                y,
                (1, rows),
                View { data: x, rs: 1, cs: rows },
                View::t(weight, inp),
            );
            let bias = &self.params[b..b + out];
            for (row, &bj) in y.chunks_exact_mut(rows).zip(bias) {
                bias_act(row, bj, act);
            }
        }
    }

    /// Output of the last forward pass, `[batch x output_dim]`.
    pub fn output(&self) -> &[f32] {
        &self.out_rows[..self.batch * self.output_dim()]
    }

    /// Where the caller writes dLoss/dOutput (`[batch x output_dim]`) before [`Mlp::backward`].
    pub fn output_grad_mut(&mut self) -> &mut [f32] {
        let n = self.batch * self.output_dim();
        &mut self.dout_rows[..n]
    }

    /// Let `f(output, grad)` write dLoss/dOutput of the last forward into `grad`; returns `f`'s value.
    pub fn with_output_grad<R>(&mut self, f: impl FnOnce(&[f32], &mut [f32]) -> R) -> R {
        let n = self.batch * self.output_dim();
        f(&self.out_rows[..n], &mut self.dout_rows[..n])
    }

    /// Backward pass for the last forward pass, from the gradient in [`Mlp::output_grad_mut`].
    /// With `param_grads`, parameter gradients are overwritten (not accumulated); with
    /// `input_cols`, the gradient w.r.t. those input columns goes to [`Mlp::input_grad`].
    pub fn backward(&mut self, param_grads: bool, input_cols: Option<Range<usize>>) {
        self.load_output_grad();
        self.backward_impl(param_grads, None, input_cols, true);
    }

    /// Backward pass computing parameter gradients, with `adam` stepping each layer as soon as
    /// its gradient and its use in the pass are done (same numbers as a step after the pass,
    /// while the layer is still in cache).
    pub fn backward_step(&mut self, adam: &mut Adam) {
        let (last, nout, rows) = (self.layers.len() - 1, self.output_dim(), self.batch);
        let top = &mut self.deltas[last][..nout * rows];
        transpose_into(&self.dout_rows[..rows * nout], rows, nout, top, rows);
        self.backward_impl(true, Some(adam), None, true);
    }

    /// Where the caller writes dLoss/dOutput feature by feature (`[output_dim x batch]`) before
    /// [`Mlp::backward_step_from_cols`].
    pub fn output_grad_cols_mut(&mut self) -> &mut [f32] {
        let (last, nout, rows) = (self.layers.len() - 1, self.output_dim(), self.batch);
        &mut self.deltas[last][..nout * rows]
    }

    /// [`Mlp::backward_step`] from the gradient in [`Mlp::output_grad_cols_mut`].
    pub fn backward_step_from_cols(&mut self, adam: &mut Adam) {
        self.backward_impl(true, Some(adam), None, true);
    }

    /// [`Mlp::backward`] from the gradient in [`Mlp::output_grad_cols_mut`].
    pub fn backward_from_cols(&mut self, param_grads: bool) {
        self.backward_impl(param_grads, None, None, true);
    }

    /// [`Mlp::backward`] leaving the input gradient feature by feature in
    /// [`Mlp::input_grad_cols`] (no row-major copy).
    pub fn backward_to_cols(&mut self, param_grads: bool, input_cols: Range<usize>) {
        self.load_output_grad();
        self.backward_impl(param_grads, None, Some(input_cols), false);
    }

    /// The input gradient of the last [`Mlp::backward_to_cols`], `[cols x batch]`.
    pub fn input_grad_cols(&self, cols: usize) -> &[f32] {
        &self.dinput[..cols * self.batch]
    }

    /// Moves dLoss/dOutput from [`Mlp::output_grad_mut`] into the top layer's deltas.
    fn load_output_grad(&mut self) {
        let (last, nout, rows) = (self.layers.len() - 1, self.output_dim(), self.batch);
        let top = &mut self.deltas[last][..nout * rows];
        transpose_into(&self.dout_rows[..rows * nout], rows, nout, top, rows);
    }

    /// Back through the layers from the top layer's deltas; the input gradient (of
    /// `input_cols`) goes to `dinput`, and to `din_rows` too when `input_rows`.
    fn backward_impl(
        &mut self,
        param_grads: bool,
        mut adam: Option<&mut Adam>,
        input_cols: Option<Range<usize>>,
        input_rows: bool,
    ) {
        let (batch, rows) = (self.batch, self.batch); // `rows`: the leading dimension inside
        for l in (0..self.layers.len()).rev() {
            let Layer { inp, out, w, b, act } = self.layers[l];
            // dZ = dY * act'(y), and db = sums of dZ over the batch, in one pass.
            let y = &self.outs[l][..out * rows];
            let (dbelow, dhere) = self.deltas.split_at_mut(l);
            let dz = &mut dhere[0][..out * rows];
            let (gw, gb) = self.grads[w..b + out].split_at_mut(inp * out);
            for ((drow, yrow), g) in
                dz.chunks_exact_mut(rows).zip(y.chunks_exact(rows)).zip(gb.iter_mut())
            {
                let s = act_grad(drow, yrow, act);
                if param_grads {
                    *g = s;
                }
            }
            let x =
                if l == 0 { &self.input[..inp * rows] } else { &self.outs[l - 1][..inp * rows] };
            if param_grads {
                // dW[j, k] = sum_b dZ[b, j] x[b, k], computed as dW^T (column-major output).
                matmul(
                    inp,
                    out,
                    rows,
                    gw,
                    (1, inp),
                    View { data: x, rs: rows, cs: 1 },
                    View { data: dz, rs: 1, cs: rows },
                );
            }
            let weight = &self.params[w..w + inp * out];
            if l > 0 {
                // dX[b, k] = sum_j dZ[b, j] W[j, k], stored dX[k * rows + b].
                let dx = &mut dbelow[l - 1][..inp * rows];
                matmul(
                    rows,
                    inp,
                    out,
                    dx,
                    (1, rows),
                    View { data: dz, rs: 1, cs: rows },
                    View::rows(weight, inp),
                );
            } else if let Some(cols) = input_cols.clone() {
                let n = cols.len();
                let wcols = View { data: &weight[cols.start..], rs: inp, cs: 1 };
                matmul(
                    rows,
                    n,
                    out,
                    &mut self.dinput[..n * rows],
                    (1, rows),
                    View { data: dz, rs: 1, cs: rows },
                    wcols,
                );
                if input_rows {
                    transpose_from(&self.dinput, rows, n, &mut self.din_rows[..batch * n], batch);
                }
            }
            if let Some(adam) = adam.as_deref_mut() {
                adam.step_tensor(2 * l, &mut self.params, &self.grads);
                adam.step_tensor(2 * l + 1, &mut self.params, &self.grads);
            }
        }
    }

    /// Gradient w.r.t. the input columns asked for in the last backward, `[batch x cols]`.
    pub fn input_grad(&self, cols: usize) -> &[f32] {
        &self.din_rows[..self.batch * cols]
    }

    /// All parameters, flat.
    pub fn params(&self) -> &[f32] {
        &self.params
    }

    /// All parameters, flat and mutable.
    pub fn params_mut(&mut self) -> &mut [f32] {
        &mut self.params
    }

    /// Parameters and gradients together (for an optimizer step).
    pub fn params_and_grads(&mut self) -> (&mut [f32], &[f32]) {
        (&mut self.params, &self.grads)
    }

    /// Gradients of the last backward pass, flat.
    pub fn grads(&self) -> &[f32] {
        &self.grads
    }

    /// Squared L2 norm of the gradients of the last backward pass (for diagnostics), summed in
    /// 8 f64 lanes so that it vectorises and does not overflow where f32 squares would.
    pub fn grad_sq_norm(&self) -> f64 {
        let mut acc = [0.0f64; 8];
        let chunks = self.grads.chunks_exact(8);
        let rest: f64 = chunks.remainder().iter().map(|&g| (g as f64) * (g as f64)).sum();
        for c in chunks {
            for (a, &g) in acc.iter_mut().zip(c) {
                *a += (g as f64) * (g as f64);
            }
        }
        acc.iter().sum::<f64>() + rest
    }

    /// Tensors as (name, shape, flat range): `l1.weight` `[out, in]`, `l1.bias` `[out]`, ...
    pub fn tensors(&self) -> Vec<(String, Vec<usize>, Range<usize>)> {
        let mut v = Vec::with_capacity(2 * self.layers.len());
        for (i, l) in self.layers.iter().enumerate() {
            v.push((format!("l{}.weight", i + 1), vec![l.out, l.inp], l.w..l.b));
            v.push((format!("l{}.bias", i + 1), vec![l.out], l.b..l.b + l.out));
        }
        v
    }

    /// Flat ranges of the tensors, in [`Mlp::tensors`] order.
    pub fn tensor_ranges(&self) -> Vec<Range<usize>> {
        self.tensors().into_iter().map(|t| t.2).collect()
    }

    /// Polyak update `self = tau * src + (1 - tau) * self` (sfujim's soft target update).
    pub fn soft_update_from(&mut self, src: &Mlp, tau: f64) {
        assert_eq!(self.params.len(), src.params.len());
        polyak(&mut self.params, &src.params, tau as f32, (1.0 - tau) as f32);
    }

    /// Copy all parameters from a network of the same shape.
    pub fn copy_from(&mut self, src: &Mlp) {
        self.params.copy_from_slice(&src.params);
    }

    /// First non-finite parameter, as (tensor name, value).
    pub fn first_non_finite(&self) -> Option<(String, f32)> {
        let i = self.params.iter().position(|p| !p.is_finite())?;
        let (name, _, _) = self.tensors().into_iter().find(|t| t.2.contains(&i))?;
        Some((name, self.params[i]))
    }
}
