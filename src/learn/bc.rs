//! Behaviour cloning: maximum likelihood of dataset actions under the tanh-Gaussian policy, with an
//! optional entropy regulariser — the "BC all" and "BC oracle" columns of Table 1 (the data layer
//! filters the data for "oracle"), and the pre-training of "BC-init" (save the policy with
//! [`Bc::save_policy`], then [`super::actor_critic::ActorCritic::init_policy_from`] on a CQL learner).
//!
//! Loss (original `BCTrainer`, avisingh599/cog `rlkit/torch/sac/bc.py`):
//!   L(φ) = E_{s,a~D}[ w·log π_φ(ã|s) − log π_φ(a|s) ],  ã ~ π_φ(·|s) reparameterised,
//! where w·E[log π(ã|s)] = −w·H(π(·|s)) is the entropy regulariser.

use super::data::{Batch, Sampler};
use super::nets::{random_crop, NetConfig, PolicyNet};
use super::params::{grads, randn, save_named, string_tensor, Adam, Named, RngState, TensorFile};
use super::policy::save_policy;
use crate::device::DeviceChoice;
use anyhow::{bail, Result};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::path::Path;
use tch::{Device, Kind, Tensor};

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct BcConfig {
    pub net: NetConfig,
    /// 8 (paper §5).
    pub act_dim: i64,
    pub device: DeviceChoice,
    pub seed: u64,
    /// 256 (Appendix A.3, shared by all learners).
    pub batch_size: usize,
    /// 1e-4, the policy learning rate of the original launch script.
    pub policy_lr: f64,
    /// Entropy weight w. 0.0 as the original `BCTrainer` (`alpha = 0.0`: pure maximum likelihood);
    /// a positive value keeps the policy's σ from collapsing on small data.
    pub entropy_weight: f64,
}

impl Default for BcConfig {
    fn default() -> Self {
        BcConfig {
            net: NetConfig::pixels(),
            act_dim: 8,
            device: DeviceChoice::Cpu,
            seed: 0,
            batch_size: 256,
            policy_lr: 1e-4,
            entropy_weight: 0.0,
        }
    }
}

/// Scalars of one BC step.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct BcStats {
    pub step: u64,
    pub loss: f64,
    /// Mean log π(a|s) of the dataset actions.
    pub log_likelihood: f64,
    /// Mean number of active units of the policy's last hidden layer per state of the batch.
    pub actor_units: f64,
}

pub struct Bc {
    pub cfg: BcConfig,
    pub device: Device,
    pub policy: PolicyNet,
    params: Named,
    opt: Adam,
    pub step: u64,
    pub rng: ChaCha8Rng,
}

#[derive(Serialize, Deserialize)]
struct BcMeta {
    algo: String,
    step: u64,
    rng: RngState,
    cfg: BcConfig,
}

impl Bc {
    pub fn new(cfg: &BcConfig) -> Result<Self> {
        let device = cfg.device.resolve()?;
        let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
        let policy = PolicyNet::new(&cfg.net, cfg.act_dim, &mut rng, device);
        let params = policy.named("policy");
        Ok(Bc { opt: Adam::new(&params, cfg.policy_lr), cfg: cfg.clone(), device, policy, params, step: 0, rng })
    }

    pub fn train_step(&mut self, data: &mut dyn Sampler) -> Result<BcStats> {
        let batch = data.sample(self.cfg.batch_size, &mut self.rng, self.device)?;
        self.update(&batch)
    }

    pub fn update(&mut self, batch: &Batch) -> Result<BcStats> {
        let (b, a) = (batch.len(), self.cfg.act_dim);
        if batch.action.size() != [b, a] {
            bail!("batch actions have shape {:?}, expected [{b}, {a}]", batch.action.size());
        }
        let obs = match &self.cfg.net {
            NetConfig::Pixels { augment: true, crop_pad } => random_crop(&batch.obs, *crop_pad, &mut self.rng),
            _ => batch.obs.shallow_clone(),
        };
        let eps = randn(&mut self.rng, &[b, a], self.device);
        let (d, actor_units) = self.policy.dist_and_units(&obs);
        let ll = d.log_prob(&batch.action).mean(Kind::Float);
        let loss = if self.cfg.entropy_weight != 0.0 {
            let (_, logp) = d.sample(&eps);
            logp.mean(Kind::Float) * self.cfg.entropy_weight - &ll
        } else {
            -&ll
        };
        let g = grads(&loss, &self.params, false);
        self.opt.apply(&g);
        self.step += 1;
        Ok(BcStats { step: self.step, loss: loss.double_value(&[]), log_likelihood: ll.double_value(&[]), actor_units })
    }

    pub fn act_deterministic(&self, obs: &Tensor) -> Tensor {
        tch::no_grad(|| self.policy.dist(obs).mode())
    }

    pub fn save_policy(&self, path: &Path) -> Result<()> {
        save_policy(&self.policy, &self.cfg.net, path)
    }

    pub fn save_checkpoint(&self, path: &Path) -> Result<()> {
        let mut named: Named = self.params.iter().map(|(n, t)| (n.clone(), t.shallow_clone())).collect();
        named.extend(self.opt.state("adam_policy"));
        let meta = BcMeta { algo: "bc".into(), step: self.step, rng: RngState::of(&self.rng), cfg: self.cfg.clone() };
        named.push(("meta".into(), string_tensor(&serde_json::to_string(&meta)?)));
        save_named(&named, path)
    }

    pub fn load_checkpoint(&mut self, path: &Path) -> Result<()> {
        let file = TensorFile::load(path, self.device)?;
        let meta: BcMeta = serde_json::from_str(&file.string("meta")?)?;
        if meta.algo != "bc" || meta.cfg.net != self.cfg.net || meta.cfg.act_dim != self.cfg.act_dim {
            bail!("{}: not a BC checkpoint for these networks", path.display());
        }
        file.load_into(&self.params)?;
        self.opt.load_state("adam_policy", &file)?;
        self.step = meta.step;
        self.rng = meta.rng.restore()?;
        Ok(())
    }
}
