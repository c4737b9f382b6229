//! The learners' data interface: a [`Sampler`] hands out [`Batch`]es of transitions as tensors on
//! the learner's device. Randomness comes from the learner's own RNG (passed in), so a sampler is
//! stateless and a checkpointed learner resumes the same batch sequence.
//!
//! Prior-data rewards are zeroed by the data layer (COG §3: the prior data carries no reward for
//! the new task); the learners use whatever `reward` a batch holds.
//!
//! Mixing prior and task data: the original COG code put both datasets into one replay buffer and
//! sampled uniformly from the union (Equation 1: s, a, s′ ~ D_prior ∪ D_T); [`InMemory::extend`]
//! builds that union. [`Mixture`] instead draws a fixed fraction of every batch from each source.

use anyhow::{bail, Result};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use tch::{Device, Kind, Tensor};

/// A batch of transitions. `obs`/`next_obs`: Float [B, D] (state) or Uint8 [B, 48, 48, 3] (pixels,
/// HWC as stored); `action` [B, A]; `reward`, `done` [B] (done = 1 cuts the bootstrap).
pub struct Batch {
    pub obs: Tensor,
    pub action: Tensor,
    pub reward: Tensor,
    pub next_obs: Tensor,
    pub done: Tensor,
}

impl Batch {
    /// Concatenates batches along the batch dimension.
    pub fn cat(parts: &[Batch]) -> Batch {
        let c = |f: &dyn Fn(&Batch) -> &Tensor| Tensor::cat(&parts.iter().map(f).collect::<Vec<_>>(), 0);
        Batch {
            obs: c(&|b| &b.obs),
            action: c(&|b| &b.action),
            reward: c(&|b| &b.reward),
            next_obs: c(&|b| &b.next_obs),
            done: c(&|b| &b.done),
        }
    }
    pub fn len(&self) -> i64 {
        self.action.size()[0]
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// A source of training batches.
pub trait Sampler {
    /// `batch` transitions drawn with `rng`, as tensors on `device`.
    fn sample(&mut self, batch: usize, rng: &mut ChaCha8Rng, device: Device) -> Result<Batch>;
    /// Number of transitions held.
    fn len(&self) -> usize;
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Observations as stored: f32 vectors or uint8 48×48×3 HWC images, flattened row by row.
#[derive(Clone)]
pub enum ObsStore {
    State { dim: usize, data: Vec<f32> },
    Pixels { data: Vec<u8> },
}

const PIX: usize = 48 * 48 * 3;

impl ObsStore {
    fn width(&self) -> usize {
        match self {
            ObsStore::State { dim, .. } => *dim,
            ObsStore::Pixels { .. } => PIX,
        }
    }
    fn rows(&self) -> usize {
        match self {
            ObsStore::State { dim, data } => data.len() / dim.max(&1),
            ObsStore::Pixels { data } => data.len() / PIX,
        }
    }
    fn gather(&self, idx: &[usize], device: Device) -> Tensor {
        let b = idx.len() as i64;
        match self {
            ObsStore::State { dim, data } => {
                let mut v = Vec::with_capacity(idx.len() * dim);
                for &i in idx {
                    v.extend_from_slice(&data[i * dim..(i + 1) * dim]);
                }
                Tensor::from_slice(&v).view([b, *dim as i64]).to_device(device)
            }
            ObsStore::Pixels { data } => {
                let mut v = Vec::with_capacity(idx.len() * PIX);
                for &i in idx {
                    v.extend_from_slice(&data[i * PIX..(i + 1) * PIX]);
                }
                Tensor::from_slice(&v).view([b, 48, 48, 3]).to_device(device)
            }
        }
    }
}

/// Transitions held in memory; sampled uniformly with replacement.
#[derive(Clone)]
pub struct InMemory {
    pub obs: ObsStore,
    pub next_obs: ObsStore,
    pub action: Vec<f32>,
    pub act_dim: usize,
    pub reward: Vec<f32>,
    pub done: Vec<f32>,
}

impl InMemory {
    pub fn new_state(obs_dim: usize, act_dim: usize) -> Self {
        InMemory {
            obs: ObsStore::State { dim: obs_dim, data: vec![] },
            next_obs: ObsStore::State { dim: obs_dim, data: vec![] },
            action: vec![],
            act_dim,
            reward: vec![],
            done: vec![],
        }
    }
    pub fn new_pixels(act_dim: usize) -> Self {
        InMemory {
            obs: ObsStore::Pixels { data: vec![] },
            next_obs: ObsStore::Pixels { data: vec![] },
            action: vec![],
            act_dim,
            reward: vec![],
            done: vec![],
        }
    }

    /// Appends one state-vector transition.
    pub fn push_state(&mut self, obs: &[f32], action: &[f32], reward: f32, next_obs: &[f32], done: bool) -> Result<()> {
        match (&mut self.obs, &mut self.next_obs) {
            (ObsStore::State { dim, data }, ObsStore::State { data: nd, .. }) if obs.len() == *dim && next_obs.len() == *dim => {
                data.extend_from_slice(obs);
                nd.extend_from_slice(next_obs);
            }
            _ => bail!("push_state: not a state buffer of width {}", self.obs.width()),
        }
        self.push_rest(action, reward, done)
    }

    /// Appends one image transition (48×48×3 HWC uint8 each).
    pub fn push_pixels(&mut self, obs: &[u8], action: &[f32], reward: f32, next_obs: &[u8], done: bool) -> Result<()> {
        match (&mut self.obs, &mut self.next_obs) {
            (ObsStore::Pixels { data }, ObsStore::Pixels { data: nd }) if obs.len() == PIX && next_obs.len() == PIX => {
                data.extend_from_slice(obs);
                nd.extend_from_slice(next_obs);
            }
            _ => bail!("push_pixels: not a pixel buffer, or an image is not 48x48x3"),
        }
        self.push_rest(action, reward, done)
    }

    fn push_rest(&mut self, action: &[f32], reward: f32, done: bool) -> Result<()> {
        if action.len() != self.act_dim {
            bail!("action has {} dims, buffer {}", action.len(), self.act_dim);
        }
        self.action.extend_from_slice(action);
        self.reward.push(reward);
        self.done.push(if done { 1.0 } else { 0.0 });
        Ok(())
    }

    /// Appends all of `other` (the union D_prior ∪ D_T, sampled uniformly, as the original COG).
    pub fn extend(&mut self, other: &InMemory) -> Result<()> {
        match (&mut self.obs, &other.obs, &mut self.next_obs, &other.next_obs) {
            (ObsStore::State { dim: a, data: d }, ObsStore::State { dim: b, data: e }, ObsStore::State { data: nd, .. }, ObsStore::State { data: ne, .. })
                if a == b =>
            {
                d.extend_from_slice(e);
                nd.extend_from_slice(ne);
            }
            (ObsStore::Pixels { data: d }, ObsStore::Pixels { data: e }, ObsStore::Pixels { data: nd }, ObsStore::Pixels { data: ne }) => {
                d.extend_from_slice(e);
                nd.extend_from_slice(ne);
            }
            _ => bail!("extend: observation kinds or widths differ"),
        }
        if self.act_dim != other.act_dim {
            bail!("extend: action dims differ");
        }
        self.action.extend_from_slice(&other.action);
        self.reward.extend_from_slice(&other.reward);
        self.done.extend_from_slice(&other.done);
        Ok(())
    }

    /// A batch of the given rows.
    pub fn gather(&self, idx: &[usize], device: Device) -> Batch {
        let b = idx.len() as i64;
        let a = self.act_dim;
        let mut act = Vec::with_capacity(idx.len() * a);
        for &i in idx {
            act.extend_from_slice(&self.action[i * a..(i + 1) * a]);
        }
        let pick = |v: &[f32]| Tensor::from_slice(&idx.iter().map(|&i| v[i]).collect::<Vec<_>>()).to_device(device);
        Batch {
            obs: self.obs.gather(idx, device),
            action: Tensor::from_slice(&act).view([b, a as i64]).to_device(device),
            reward: pick(&self.reward),
            next_obs: self.next_obs.gather(idx, device),
            done: pick(&self.done),
        }
    }
}

impl Sampler for InMemory {
    fn sample(&mut self, batch: usize, rng: &mut ChaCha8Rng, device: Device) -> Result<Batch> {
        let n = self.len();
        if n == 0 {
            bail!("sampling from an empty dataset");
        }
        debug_assert_eq!(self.obs.rows(), n);
        let idx: Vec<usize> = (0..batch).map(|_| rng.gen_range(0..n)).collect();
        Ok(self.gather(&idx, device))
    }
    fn len(&self) -> usize {
        self.reward.len()
    }
}

/// Draws a fixed share of every batch from each source (shares are rounded; the last source takes
/// the remainder), then concatenates.
pub struct Mixture<'a> {
    pub parts: Vec<(Box<dyn Sampler + 'a>, f64)>,
}

impl Sampler for Mixture<'_> {
    fn sample(&mut self, batch: usize, rng: &mut ChaCha8Rng, device: Device) -> Result<Batch> {
        let total: f64 = self.parts.iter().map(|p| p.1).sum();
        let mut left = batch;
        let mut out = Vec::new();
        let n = self.parts.len();
        for (i, (s, w)) in self.parts.iter_mut().enumerate() {
            let k = if i + 1 == n { left } else { ((batch as f64) * *w / total).round() as usize }.min(left);
            left -= k;
            if k > 0 {
                out.push(s.sample(k, rng, device)?);
            }
        }
        Ok(Batch::cat(&out))
    }
    fn len(&self) -> usize {
        self.parts.iter().map(|p| p.0.len()).sum()
    }
}

/// A float [B] tensor's values.
pub fn to_vec(t: &Tensor) -> Vec<f32> {
    Vec::<f32>::try_from(&t.to_kind(Kind::Float).to_device(Device::Cpu).contiguous().view([-1])).unwrap_or_default()
}
