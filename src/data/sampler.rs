//! Training batches straight from dataset files: pixel datasets are far larger than memory (the
//! paper's drawer prior is ~10 GB of images), so each batch reads its images from the file by
//! positioned reads (the page cache keeps what fits); everything else is already in memory.

use super::Dataset;
use crate::learn::{Batch, Sampler};
use anyhow::{bail, Result};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use tch::{Device, Tensor};

const IMG: usize = 48 * 48 * 3;

struct Source<'a> {
    ds: &'a Dataset,
    /// Transition indices of `ds` that this sampler draws from.
    transitions: Vec<u32>,
    zero_rewards: bool,
}

/// Uniform sampling, with replacement, over the union of chosen transitions of several datasets
/// (the original COG sampled D_prior ∪ D_T uniformly).
pub struct DatasetSampler<'a> {
    sources: Vec<Source<'a>>,
    total: usize,
    /// Rewards given to the learner are `scale · r + shift` (see [`Self::map_rewards`]).
    reward_map: (f32, f32),
    obs: Vec<u8>,
    next: Vec<u8>,
}

impl<'a> DatasetSampler<'a> {
    pub fn new() -> Self {
        DatasetSampler { sources: Vec::new(), total: 0, reward_map: (1.0, 0.0), obs: Vec::new(), next: Vec::new() }
    }

    /// Hands the learner `scale · r + shift` instead of `r` (after any zeroing of prior rewards).
    pub fn map_rewards(&mut self, scale: f32, shift: f32) {
        self.reward_map = (scale, shift);
    }

    /// Adds the transitions of `ds` for which `keep(episode)` holds, as much of each episode as
    /// `span` says.
    pub fn add(&mut self, ds: &'a Dataset, zero_rewards: bool, span: crate::data::Span, keep: impl Fn(usize) -> bool) -> Result<usize> {
        if !ds.meta.pixels() {
            bail!("{}: DatasetSampler reads pixel datasets; state datasets train from memory", ds.path().display());
        }
        let transitions: Vec<u32> =
            (0..ds.meta.episodes).filter(|&e| keep(e)).flat_map(|e| ds.episode_span(e, span).map(|i| i as u32)).collect();
        let n = transitions.len();
        self.total += n;
        self.sources.push(Source { ds, transitions, zero_rewards });
        Ok(n)
    }
}

impl Default for DatasetSampler<'_> {
    fn default() -> Self {
        Self::new()
    }
}

impl Sampler for DatasetSampler<'_> {
    fn sample(&mut self, batch: usize, rng: &mut ChaCha8Rng, device: Device) -> Result<Batch> {
        if self.total == 0 {
            bail!("no transitions to sample from");
        }
        self.obs.resize(batch * IMG, 0);
        self.next.resize(batch * IMG, 0);
        let mut act = Vec::with_capacity(batch * 8);
        let mut rew = Vec::with_capacity(batch);
        for b in 0..batch {
            let mut k = rng.gen_range(0..self.total);
            let mut s = 0;
            while k >= self.sources[s].transitions.len() {
                k -= self.sources[s].transitions.len();
                s += 1;
            }
            let src = &self.sources[s];
            let i = src.transitions[k] as usize;
            src.ds.read_image(src.ds.obs_index[i] as usize, &mut self.obs[b * IMG..(b + 1) * IMG])?;
            src.ds.read_image(src.ds.next_obs_index[i] as usize, &mut self.next[b * IMG..(b + 1) * IMG])?;
            act.extend_from_slice(&src.ds.actions[i * 8..(i + 1) * 8]);
            let r = if src.zero_rewards { 0.0 } else { src.ds.rewards[i] };
            rew.push(self.reward_map.0 * r + self.reward_map.1);
        }
        let b = batch as i64;
        Ok(Batch {
            obs: Tensor::from_slice(&self.obs).view([b, 48, 48, 3]).to_device(device),
            next_obs: Tensor::from_slice(&self.next).view([b, 48, 48, 3]).to_device(device),
            action: Tensor::from_slice(&act).view([b, 8]).to_device(device),
            reward: Tensor::from_slice(&rew).to_device(device),
            done: Tensor::zeros([b], (tch::Kind::Float, device)),
        })
    }

    fn len(&self) -> usize {
        self.total
    }
}
