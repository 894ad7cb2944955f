//! Where an ensemble's training rows come from: a [`Transitions`] set, or the agent's replay
//! buffer read in place (a watched phase trains its models on the buffer it already keeps).

use super::Transitions;
use crate::replay::ReplayBuffer;

/// Rows `(s, a) -> (s' - s, r)`, oldest first, to train on.
pub trait Rows {
    /// Number of rows.
    fn len(&self) -> usize;
    /// Whether there are none.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Writes row `i`'s raw input `(s, a)` into `x` and target `(s' - s, r)` into `y`.
    fn row(&self, i: usize, x: &mut [f32], y: &mut [f32]);
}

impl Rows for Transitions {
    fn len(&self) -> usize {
        Transitions::len(self)
    }

    fn row(&self, i: usize, x: &mut [f32], y: &mut [f32]) {
        let (di, d) = (self.in_dim, self.out_dim);
        x.copy_from_slice(&self.inputs[i * di..(i + 1) * di]);
        y.copy_from_slice(&self.targets[i * d..(i + 1) * d]);
    }
}

/// A range of a replay buffer's transitions in the order they were added.
#[derive(Clone, Copy, Debug)]
pub struct BufferRows<'a> {
    buffer: &'a ReplayBuffer,
    /// Chronological index of the first row.
    first: usize,
    len: usize,
}

impl<'a> BufferRows<'a> {
    /// Every transition in the buffer.
    pub fn all(buffer: &'a ReplayBuffer) -> Self {
        Self { buffer, first: 0, len: buffer.len() }
    }

    /// The `n` most recent transitions (all of them if there are fewer).
    pub fn latest(buffer: &'a ReplayBuffer, n: usize) -> Self {
        let len = n.min(buffer.len());
        Self { buffer, first: buffer.len() - len, len }
    }
}

impl Rows for BufferRows<'_> {
    fn len(&self) -> usize {
        self.len
    }

    fn row(&self, i: usize, x: &mut [f32], y: &mut [f32]) {
        let b = self.buffer;
        let (o, a, n) = (b.obs_dim(), b.act_dim(), b.len());
        // A full ring's oldest transition sits at its write position.
        let oldest = if b.capacity() == Some(n) { b.write_position() } else { 0 };
        let k = (oldest + self.first + i) % n;
        let obs = &b.obs[k * o..(k + 1) * o];
        x[..o].copy_from_slice(obs);
        x[o..].copy_from_slice(&b.action[k * a..(k + 1) * a]);
        for ((y, next), obs) in y.iter_mut().zip(&b.next_obs[k * o..(k + 1) * o]).zip(obs) {
            *y = next - obs;
        }
        y[o] = b.reward[k];
    }
}
