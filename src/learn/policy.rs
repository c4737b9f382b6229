//! A policy file that loads on its own for evaluation: the policy network's weights plus its
//! [`NetConfig`] and action size as JSON metadata, in one libtorch tensor file.

use super::nets::{NetConfig, PolicyNet};
use super::params::{randn, save_named, string_tensor, TensorFile};
use anyhow::{bail, Result};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::path::Path;
use tch::{Device, Kind, Tensor};

/// Metadata stored beside the weights.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PolicyMeta {
    pub net: NetConfig,
    pub act_dim: i64,
}

/// Writes `net` as a stand-alone policy file.
pub fn save_policy(net: &PolicyNet, cfg: &NetConfig, path: &Path) -> Result<()> {
    let mut named = net.named("policy");
    let meta = PolicyMeta { net: cfg.clone(), act_dim: net.act_dim };
    named.push(("meta".into(), string_tensor(&serde_json::to_string(&meta)?)));
    save_named(&named, path)
}

/// Reads a policy file's metadata and weights into a freshly built network.
pub fn load_policy_net(path: &Path, device: Device) -> Result<(PolicyNet, PolicyMeta)> {
    let file = TensorFile::load(path, device)?;
    let meta: PolicyMeta = serde_json::from_str(&file.string("meta")?)?;
    // The weights are overwritten, so the init seed is immaterial.
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let net = PolicyNet::new(&meta.net, meta.act_dim, &mut rng, device);
    file.load_into(&net.named("policy"))?;
    Ok((net, meta))
}

/// One observation for [`Policy::act`].
pub enum Obs<'a> {
    /// A state vector.
    State(&'a [f32]),
    /// A 48×48×3 HWC uint8 image.
    Pixels(&'a [u8]),
}

/// An evaluation policy: `Policy::load(path)?.act(obs, deterministic)`.
pub struct Policy {
    pub net: PolicyNet,
    pub meta: PolicyMeta,
    pub device: Device,
    rng: ChaCha8Rng,
}

impl Policy {
    /// Loads on the CPU; stochastic actions draw from a ChaCha8 stream seeded 0 (see [`Policy::reseed`]).
    pub fn load(path: &Path) -> Result<Self> {
        Self::load_on(path, Device::Cpu)
    }
    pub fn load_on(path: &Path, device: Device) -> Result<Self> {
        let (net, meta) = load_policy_net(path, device)?;
        Ok(Policy { net, meta, device, rng: ChaCha8Rng::seed_from_u64(0) })
    }
    pub fn reseed(&mut self, seed: u64) {
        self.rng = ChaCha8Rng::seed_from_u64(seed);
    }

    /// Actions for a batch of observations (Float [B, D] or Uint8 [B, 48, 48, 3]) → [B, A]:
    /// tanh(mean) when `deterministic`, else a sample of the tanh-Gaussian.
    pub fn act_batch(&mut self, obs: &Tensor, deterministic: bool) -> Tensor {
        tch::no_grad(|| {
            let d = self.net.dist(&obs.to_device(self.device));
            if deterministic {
                d.mode()
            } else {
                let eps = randn(&mut self.rng, &d.mean.size(), self.device);
                d.sample(&eps).0
            }
        })
    }

    /// The action for one observation, any action size.
    pub fn act_vec(&mut self, obs: Obs<'_>, deterministic: bool) -> Result<Vec<f32>> {
        let t = match (obs, &self.meta.net) {
            (Obs::State(v), NetConfig::State { obs_dim, .. }) if v.len() as i64 == *obs_dim => Tensor::from_slice(v).view([1, *obs_dim]),
            (Obs::Pixels(p), NetConfig::Pixels { .. }) if p.len() == 48 * 48 * 3 => Tensor::from_slice(p).view([1, 48, 48, 3]),
            _ => bail!("observation does not match the policy's input ({:?})", self.meta.net),
        };
        let a = self.act_batch(&t, deterministic).to_kind(Kind::Float).to_device(Device::Cpu).view([-1]);
        Ok(Vec::<f32>::try_from(&a)?)
    }

    /// The 8-dimensional WidowX action for one observation.
    pub fn act(&mut self, obs: Obs<'_>, deterministic: bool) -> Result<[f32; 8]> {
        let v = self.act_vec(obs, deterministic)?;
        match <[f32; 8]>::try_from(v.as_slice()) {
            Ok(a) => Ok(a),
            Err(_) => bail!("policy has {} action dims, not 8 (use act_vec)", v.len()),
        }
    }
}
