//! Experience replay: f32 storage of `(obs, action, reward, next_obs, not_done)` with seeded
//! uniform sampling with replacement, as sfujim's `np.random.randint(0, size, batch_size)`.

use crate::error::{AgentError, Result};
use crate::io::{read_safetensors, write_safetensors};
use crate::rng::below;
use rand_core::RngCore;
use std::collections::BTreeMap;
use std::path::Path;

/// A replay buffer, unbounded (the TD3 paper) or a ring of fixed capacity (sfujim's HEAD, 1e6).
#[derive(Clone, Debug, PartialEq)]
pub struct ReplayBuffer {
    obs_dim: usize,
    act_dim: usize,
    capacity: Option<usize>,
    ptr: usize,
    pub(crate) obs: Vec<f32>,
    pub(crate) action: Vec<f32>,
    pub(crate) reward: Vec<f32>,
    pub(crate) next_obs: Vec<f32>,
    pub(crate) not_done: Vec<f32>,
}

/// One sampled mini-batch, row-major, in buffers allocated once by [`Batch::new`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Batch {
    /// Rows in the batch.
    pub size: usize,
    /// `[size x obs_dim]`.
    pub obs: Vec<f32>,
    /// `[size x act_dim]`.
    pub action: Vec<f32>,
    /// `[size]`.
    pub reward: Vec<f32>,
    /// `[size x obs_dim]`.
    pub next_obs: Vec<f32>,
    /// `[size]`, 0 where the transition ended the episode by termination, else 1.
    pub not_done: Vec<f32>,
}

impl Batch {
    /// Buffers for `size` rows.
    pub fn new(size: usize, obs_dim: usize, act_dim: usize) -> Self {
        Batch {
            size,
            obs: vec![0.0; size * obs_dim],
            action: vec![0.0; size * act_dim],
            reward: vec![0.0; size],
            next_obs: vec![0.0; size * obs_dim],
            not_done: vec![0.0; size],
        }
    }
}

impl ReplayBuffer {
    /// An empty buffer; `capacity: None` never forgets.
    pub fn new(obs_dim: usize, act_dim: usize, capacity: Option<usize>) -> Self {
        assert!(capacity != Some(0), "replay capacity must be positive");
        ReplayBuffer {
            obs_dim,
            act_dim,
            capacity,
            ptr: 0,
            obs: Vec::new(),
            action: Vec::new(),
            reward: Vec::new(),
            next_obs: Vec::new(),
            not_done: Vec::new(),
        }
    }

    /// Observation width.
    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }

    /// Action width.
    pub fn act_dim(&self) -> usize {
        self.act_dim
    }

    /// Maximum number of transitions kept (`None`: unbounded).
    pub fn capacity(&self) -> Option<usize> {
        self.capacity
    }

    /// Number of stored transitions.
    pub fn len(&self) -> usize {
        self.reward.len()
    }

    /// Whether nothing is stored.
    pub fn is_empty(&self) -> bool {
        self.reward.is_empty()
    }

    /// Where the next transition goes once the ring is full.
    pub fn write_position(&self) -> usize {
        self.ptr
    }

    /// Forget everything (keeps the allocation).
    pub fn clear(&mut self) {
        self.ptr = 0;
        for v in [
            &mut self.obs,
            &mut self.action,
            &mut self.reward,
            &mut self.next_obs,
            &mut self.not_done,
        ] {
            v.clear();
        }
    }

    /// Store a transition. `terminated` is the true end of the episode (not a time-limit
    /// truncation, which should be stored as `false`, as sfujim's `done_bool`).
    pub fn add(
        &mut self,
        obs: &[f64],
        action: &[f64],
        reward: f64,
        next_obs: &[f64],
        terminated: bool,
    ) {
        assert_eq!(obs.len(), self.obs_dim, "replay add: obs length");
        assert_eq!(action.len(), self.act_dim, "replay add: action length");
        assert_eq!(next_obs.len(), self.obs_dim, "replay add: next_obs length");
        let nd = if terminated { 0.0 } else { 1.0 };
        let full = self.capacity.is_some_and(|c| self.len() == c);
        if !full {
            self.obs.extend(obs.iter().map(|&x| x as f32));
            self.action.extend(action.iter().map(|&x| x as f32));
            self.reward.push(reward as f32);
            self.next_obs.extend(next_obs.iter().map(|&x| x as f32));
            self.not_done.push(nd);
            if let Some(c) = self.capacity {
                self.ptr = self.len() % c;
            }
            return;
        }
        let (i, o, a) = (self.ptr, self.obs_dim, self.act_dim);
        put(&mut self.obs[i * o..(i + 1) * o], obs);
        put(&mut self.action[i * a..(i + 1) * a], action);
        self.reward[i] = reward as f32;
        put(&mut self.next_obs[i * o..(i + 1) * o], next_obs);
        self.not_done[i] = nd;
        self.ptr = (i + 1) % self.capacity.unwrap();
    }

    /// Fill `batch` with `batch.size` transitions drawn uniformly with replacement.
    pub fn sample(&self, rng: &mut dyn RngCore, batch: &mut Batch) -> Result<()> {
        if self.is_empty() {
            return Err(AgentError::Dimension("cannot sample from an empty replay buffer".into()));
        }
        if batch.obs.len() != batch.size * self.obs_dim
            || batch.action.len() != batch.size * self.act_dim
        {
            return Err(AgentError::Dimension(format!(
                "batch buffers sized for other dimensions than the replay buffer (obs {}, act {})",
                self.obs_dim, self.act_dim
            )));
        }
        let (o, a, n) = (self.obs_dim, self.act_dim, self.len());
        for r in 0..batch.size {
            let i = below(rng, n);
            batch.obs[r * o..(r + 1) * o].copy_from_slice(&self.obs[i * o..(i + 1) * o]);
            batch.action[r * a..(r + 1) * a].copy_from_slice(&self.action[i * a..(i + 1) * a]);
            batch.reward[r] = self.reward[i];
            batch.next_obs[r * o..(r + 1) * o].copy_from_slice(&self.next_obs[i * o..(i + 1) * o]);
            batch.not_done[r] = self.not_done[i];
        }
        Ok(())
    }

    /// Save the buffer's full state to a safetensors file (atomically): the columns `obs`,
    /// `action`, `reward`, `next_obs`, `not_done`, and the sizes and write position as metadata.
    pub fn save(&self, path: &Path) -> Result<()> {
        let (n, o, a) = (self.len(), self.obs_dim, self.act_dim);
        let t: Vec<(String, Vec<usize>, &[f32])> = vec![
            ("obs".into(), vec![n, o], &self.obs),
            ("action".into(), vec![n, a], &self.action),
            ("reward".into(), vec![n], &self.reward),
            ("next_obs".into(), vec![n, o], &self.next_obs),
            ("not_done".into(), vec![n], &self.not_done),
        ];
        let cap = self.capacity().map_or("none".to_string(), |c| c.to_string());
        let meta = BTreeMap::from([
            ("obs_dim".to_string(), o.to_string()),
            ("act_dim".to_string(), a.to_string()),
            ("capacity".to_string(), cap),
            ("write_position".to_string(), self.write_position().to_string()),
        ]);
        write_safetensors(path, &t, meta)
    }

    /// Load a buffer written by [`ReplayBuffer::save`].
    pub fn load(path: &Path) -> Result<Self> {
        let bad = |msg: String| AgentError::Checkpoint { path: path.into(), msg };
        let (mut t, meta) = read_safetensors(path)?;
        let num = |k: &str| -> Result<usize> {
            meta.get(k)
                .and_then(|v| v.parse().ok())
                .ok_or_else(|| bad(format!("metadata `{k}` missing or not a number")))
        };
        let (o, a, ptr) = (num("obs_dim")?, num("act_dim")?, num("write_position")?);
        let capacity = match meta.get("capacity").map(String::as_str) {
            Some("none") => None,
            _ => Some(num("capacity")?),
        };
        let mut col = |k: &str| {
            t.remove(k).map(|t| t.data).ok_or_else(|| bad(format!("tensor `{k}` missing")))
        };
        let (obs, action, reward, next_obs, not_done) =
            (col("obs")?, col("action")?, col("reward")?, col("next_obs")?, col("not_done")?);
        Self::from_parts(o, a, capacity, ptr, obs, action, reward, next_obs, not_done).map_err(bad)
    }

    /// Rebuild from stored columns; checks every length.
    #[allow(clippy::too_many_arguments)]
    fn from_parts(
        obs_dim: usize,
        act_dim: usize,
        capacity: Option<usize>,
        ptr: usize,
        obs: Vec<f32>,
        action: Vec<f32>,
        reward: Vec<f32>,
        next_obs: Vec<f32>,
        not_done: Vec<f32>,
    ) -> std::result::Result<Self, String> {
        let n = reward.len();
        if obs.len() != n * obs_dim
            || next_obs.len() != n * obs_dim
            || action.len() != n * act_dim
            || not_done.len() != n
        {
            return Err("replay columns have inconsistent lengths".into());
        }
        if capacity.is_some_and(|c| n > c || ptr >= c) || (capacity.is_none() && ptr != 0) {
            return Err("replay write position or size exceeds the capacity".into());
        }
        Ok(ReplayBuffer {
            obs_dim,
            act_dim,
            capacity,
            ptr,
            obs,
            action,
            reward,
            next_obs,
            not_done,
        })
    }
}

fn put(dst: &mut [f32], src: &[f64]) {
    dst.iter_mut().zip(src).for_each(|(d, &s)| *d = s as f32);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::seeded;

    fn push(buf: &mut ReplayBuffer, k: f64) {
        buf.add(&[k, -k], &[k / 10.0], k, &[k + 1.0, -k - 1.0], k as i64 % 3 == 0);
    }

    #[test]
    fn ring_overwrites_oldest() {
        let mut buf = ReplayBuffer::new(2, 1, Some(3));
        for k in 0..5 {
            push(&mut buf, k as f64);
        }
        assert_eq!(buf.len(), 3);
        assert_eq!(buf.reward, vec![3.0, 4.0, 2.0]);
        assert_eq!(buf.write_position(), 2);
        assert_eq!(buf.not_done, vec![0.0, 1.0, 1.0]);
        buf.clear();
        assert!(buf.is_empty());
    }

    #[test]
    fn sampling_is_seeded_and_rows_consistent() {
        let mut buf = ReplayBuffer::new(2, 1, None);
        for k in 0..50 {
            push(&mut buf, k as f64);
        }
        let mut b1 = Batch::new(8, 2, 1);
        let mut b2 = Batch::new(8, 2, 1);
        buf.sample(&mut seeded(4), &mut b1).unwrap();
        buf.sample(&mut seeded(4), &mut b2).unwrap();
        assert_eq!(b1.reward, b2.reward);
        for r in 0..8 {
            let k = b1.reward[r];
            assert_eq!(b1.obs[2 * r], k);
            assert_eq!(b1.next_obs[2 * r + 1], -k - 1.0);
            assert_eq!(b1.action[r], (k as f64 / 10.0) as f32);
        }
        assert!(ReplayBuffer::new(2, 1, None).sample(&mut seeded(0), &mut b1).is_err());
    }
}
