//! CQL(H) as run for COG (paper §4 Equation 1, Appendix A.3; original `CQLTrainer`): the shared
//! actor-critic core with the conservative term on, no entropy term in the backup, and a BC warm
//! start. The loss itself is written out in [`super::actor_critic`].

use super::actor_critic::{AcSettings, ActorCritic, AdvantageBc, LrDecay, PolicyAverage, Recycle};
use super::nets::NetConfig;
use crate::device::DeviceChoice;
use anyhow::Result;
use serde::Deserialize;
use std::ops::{Deref, DerefMut};

/// CQL settings; every default is the paper's (Appendix A.3) or the original code's.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CqlConfig {
    /// Networks: the image network of Appendix A.2 by default.
    pub net: NetConfig,
    /// Action size: 8 (paper §5: six continuous and two discrete dimensions).
    pub act_dim: i64,
    pub device: DeviceChoice,
    pub seed: u64,
    /// 256 (Appendix A.3).
    pub batch_size: usize,
    /// γ = 0.99 (Appendix A.3).
    pub discount: f64,
    /// Polyak rate 0.005 (Appendix A.3, "target network update rate").
    pub tau: f64,
    /// 3e-4 (Appendix A.3).
    pub q_lr: f64,
    /// 1e-4 as in the original COG code's launch script; the appendix says 3e-5.
    pub policy_lr: f64,
    /// Target entropy; `None` = −|A| = −8 (Appendix A.3 writes −log|A|; the code uses −dim A).
    pub target_entropy: Option<f64>,
    /// CQL α = 1.0, non-Lagrange (Appendix A.3).
    pub cql_alpha: f64,
    /// BC warm start for the first 10K gradient steps (Appendix A.3).
    pub bc_warmstart_steps: u64,
    /// false: CQL(H) has no −α log π term in the backup (Appendix A.3; `deterministic_backup=True`).
    pub backup_entropy: bool,
    /// `None` (the paper). `Some((lo, hi))` clamps the backup's next-state value to the range of
    /// returns the rewards allow, e.g. (0, 1/(1−γ)) for 0/1 rewards — not in the paper or the
    /// original code: added because CQL's Q diverged on the drawer's state data at CPU scale
    /// (results/README.md, attempt "drawer, bounded").
    pub target_bounds: Option<(f64, f64)>,
    /// `None` (the paper). `Some`: advantage-weighted BC in the actor's loss, not in the paper or
    /// the original code (see [`AdvantageBc`]).
    pub advantage_bc: Option<AdvantageBc>,
    /// `None` (the paper: one rate). `Some`: the actor's rate falls linearly, not in the paper or
    /// the original code (see [`LrDecay`]).
    pub policy_lr_decay: Option<LrDecay>,
    /// `None` (the paper). `Some`: the actor's dormant units are recycled (ReDo), not in the
    /// paper or the original code (see [`Recycle`]).
    pub recycle_dormant: Option<Recycle>,
    /// `None` (the paper: the policy is the actor after its last step). `Some`: the policy is a
    /// moving average of the actor's weights, not in the paper or the original code (see
    /// [`PolicyAverage`]).
    pub policy_average: Option<PolicyAverage>,
}

impl Default for CqlConfig {
    fn default() -> Self {
        CqlConfig {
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
            cql_alpha: 1.0,
            bc_warmstart_steps: 10_000,
            backup_entropy: false,
            target_bounds: None,
            advantage_bc: None,
            policy_lr_decay: None,
            recycle_dormant: None,
            policy_average: None,
        }
    }
}

impl CqlConfig {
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
            cql_alpha: Some(self.cql_alpha),
            backup_entropy: self.backup_entropy,
            bc_warmstart_steps: self.bc_warmstart_steps,
            target_bounds: self.target_bounds,
            advantage_bc: self.advantage_bc,
            policy_lr_decay: self.policy_lr_decay,
            recycle_dormant: self.recycle_dormant,
            policy_average: self.policy_average,
        }
    }
}

/// The CQL learner: `Cql::new(&cfg)?`, then `train_step(&mut sampler)` (see [`ActorCritic`]).
pub struct Cql(pub ActorCritic);

impl Cql {
    pub fn new(cfg: &CqlConfig) -> Result<Self> {
        Ok(Cql(ActorCritic::new(cfg.settings(), "cql", cfg.device.resolve()?)?))
    }
}

impl Deref for Cql {
    type Target = ActorCritic;
    fn deref(&self) -> &ActorCritic {
        &self.0
    }
}
impl DerefMut for Cql {
    fn deref_mut(&mut self) -> &mut ActorCritic {
        &mut self.0
    }
}
