//! SAC (Haarnoja et al. 2018): the shared actor-critic core without the conservative term — the
//! paper's "SAC" column of Table 1 (offline, it diverged there).

use super::actor_critic::{AcSettings, ActorCritic, LrDecay, PolicyAverage, Recycle};
use super::nets::NetConfig;
use crate::device::DeviceChoice;
use anyhow::Result;
use serde::Deserialize;
use std::ops::{Deref, DerefMut};

/// SAC settings; the defaults are COG's CQL run's (Appendix A.3 lists them as "identical to SAC")
/// with the conservative term and the BC warm start off and the entropy term in the backup on.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SacConfig {
    pub net: NetConfig,
    /// 8 (paper §5).
    pub act_dim: i64,
    pub device: DeviceChoice,
    pub seed: u64,
    /// 256 (Appendix A.3).
    pub batch_size: usize,
    /// 0.99 (Appendix A.3).
    pub discount: f64,
    /// 0.005 (Appendix A.3).
    pub tau: f64,
    /// 3e-4 (Appendix A.3).
    pub q_lr: f64,
    /// 1e-4, as the CQL run (original code; the appendix says 3e-5).
    pub policy_lr: f64,
    /// `None` = −|A| (SAC's heuristic, as in the original code).
    pub target_entropy: Option<f64>,
    /// Standard SAC soft backup, r + γ(min Q̄(s′,a′) − α log π(a′|s′)) (rlkit `SACTrainer`).
    pub backup_entropy: bool,
    /// 0: plain SAC has no BC warm start.
    pub bc_warmstart_steps: u64,
    /// `None` (standard SAC); see `CqlConfig::target_bounds`. With the entropy backup the true
    /// soft values can leave the reward-only range, so a clamp there is approximate.
    pub target_bounds: Option<(f64, f64)>,
    /// `None` (standard SAC); see `CqlConfig::policy_lr_decay`.
    pub policy_lr_decay: Option<LrDecay>,
    /// `None` (standard SAC); see `CqlConfig::recycle_dormant`.
    pub recycle_dormant: Option<Recycle>,
    /// `None` (standard SAC); see `CqlConfig::policy_average`.
    pub policy_average: Option<PolicyAverage>,
}

impl Default for SacConfig {
    fn default() -> Self {
        SacConfig {
            net: NetConfig::pixels(),
            act_dim: 8,
            device: DeviceChoice::Cpu,
            seed: 0,
            batch_size: 256,
            discount: 0.99,
            tau: 0.005,
            q_lr: 3e-4,
            policy_lr: 1e-4,
            target_entropy: None,
            backup_entropy: true,
            bc_warmstart_steps: 0,
            target_bounds: None,
            policy_lr_decay: None,
            recycle_dormant: None,
            policy_average: None,
        }
    }
}

impl SacConfig {
    pub fn settings(&self) -> AcSettings {
        AcSettings {
            net: self.net.clone(),
            act_dim: self.act_dim,
            seed: self.seed,
            batch_size: self.batch_size,
            discount: self.discount,
            tau: self.tau,
            q_lr: self.q_lr,
            policy_lr: self.policy_lr,
            target_entropy: self.target_entropy.unwrap_or(-(self.act_dim as f64)),
            cql_alpha: None,
            backup_entropy: self.backup_entropy,
            bc_warmstart_steps: self.bc_warmstart_steps,
            target_bounds: self.target_bounds,
            advantage_bc: None,
            policy_lr_decay: self.policy_lr_decay,
            recycle_dormant: self.recycle_dormant,
            policy_average: self.policy_average,
        }
    }
}

/// The SAC learner (see [`ActorCritic`] for `train_step`, checkpoints, policy files).
pub struct Sac(pub ActorCritic);

impl Sac {
    pub fn new(cfg: &SacConfig) -> Result<Self> {
        Ok(Sac(ActorCritic::new(cfg.settings(), "sac", cfg.device.resolve()?)?))
    }
}

impl Deref for Sac {
    type Target = ActorCritic;
    fn deref(&self) -> &ActorCritic {
        &self.0
    }
}
impl DerefMut for Sac {
    fn deref_mut(&mut self) -> &mut ActorCritic {
        &mut self.0
    }
}
