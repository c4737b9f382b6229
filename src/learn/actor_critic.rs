//! The actor-critic core shared by [`super::cql::Cql`] and [`super::sac::Sac`]: twin Q-functions
//! with twin Polyak targets, a tanh-Gaussian policy, automatic entropy tuning, and — for CQL — the
//! conservative term of Equation 1. SAC is this with the conservative term switched off.
//!
//! One gradient step follows the original `CQLTrainer.train_from_torch` (avisingh599/cog,
//! `rlkit/torch/sac/cql.py`): α update, policy loss against the *current* (pre-update) Q, Q loss,
//! then the policy and Q steps, then the soft target update. Gradients are taken per parameter
//! set (`run_backward` onto the Q parameters, then onto the policy parameters), so the policy loss
//! never leaks into the Q step, and no parameter changes while a graph that uses it is alive (the
//! in-place-operation error known from the public code's issue threads cannot arise).

use super::data::{Batch, Sampler};
use super::nets::{prepare_obs, random_crop, NetConfig, PolicyNet, QNet, VNet};
use super::params::{grads, polyak, randn, save_named, string_tensor, uniform, Adam, Named, Packed, RngState, TensorFile};
use super::policy::{load_policy_net, save_policy};
use anyhow::{bail, Result};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::path::Path;
use tch::{Device, Kind, Tensor};

/// Settings of the shared core (filled from a [`super::cql::CqlConfig`] or [`super::sac::SacConfig`]).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct AcSettings {
    pub net: NetConfig,
    pub act_dim: i64,
    pub seed: u64,
    pub batch_size: usize,
    pub discount: f64,
    pub tau: f64,
    pub q_lr: f64,
    pub policy_lr: f64,
    pub target_entropy: f64,
    /// Weight of the CQL term; `None` = SAC.
    pub cql_alpha: Option<f64>,
    /// Subtract α·log π(a′|s′) in the backup (SAC); CQL(H) as run for COG does not (Appendix A.3).
    pub backup_entropy: bool,
    pub bc_warmstart_steps: u64,
    /// Clamp the backup's next-state value min_j Q̄_j(s′, a′) to `[lo, hi]` (the return range the
    /// rewards allow); `None`: unclamped, as the paper. Not in the paper: see `CqlConfig`.
    #[serde(default)]
    pub target_bounds: Option<(f64, f64)>,
    /// An advantage-weighted behaviour-cloning term in the policy loss; `None` (the paper). Not in
    /// the paper: see [`AdvantageBc`].
    #[serde(default)]
    pub advantage_bc: Option<AdvantageBc>,
    /// Lower the actor's learning rate linearly over a span of steps; `None`: constant, as the
    /// paper. Not in the paper: see [`LrDecay`].
    #[serde(default)]
    pub policy_lr_decay: Option<LrDecay>,
    /// Recycle the actor's dormant units every so many steps; `None`: never, as the paper. Not
    /// in the paper: see [`Recycle`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub recycle_dormant: Option<Recycle>,
    /// Return a moving average of the actor's weights as the learner's policy; `None`: the
    /// actor itself, as the paper. Not in the paper: see [`PolicyAverage`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub policy_average: Option<PolicyAverage>,
}

impl AcSettings {
    /// The actor's learning rate for the gradient step after `step` steps.
    pub fn policy_lr_at(&self, step: u64) -> f64 {
        self.policy_lr_decay.map_or(self.policy_lr, |d| d.lr(self.policy_lr, step))
    }
}

/// A linear decay of the actor's learning rate — not part of COG, whose actor learns at one rate
/// (1e-4 in the original code) for ~1M steps: from `policy_lr` at step `from` to `final_lr` at
/// step `to`, constant before and after. The steps are absolute, not fractions of the run, so a
/// cell trained on with `run-experiment --extend` follows the same schedule as one trained at once.
/// Only the actor's optimiser follows it: log α, which the original optimises at the policy's rate, keeps `policy_lr`.
///
/// Why it is here: at the CPU scale's 80K steps the drawer's actor stitches at 1e-3 but its
/// evaluations from blocked 2 swing between 0 and 0.9 within 10K steps, and at 3e-4 it stays
/// steady without stitching (results/README.md, session 32); a rate that starts fast and ends
/// slow is the usual way to take a settled final policy from a fast learner.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct LrDecay {
    /// The step the decay starts at (the rate is `policy_lr` up to it).
    pub from: u64,
    /// The step it ends at (the rate is `final_lr` from it on).
    pub to: u64,
    pub final_lr: f64,
}

impl LrDecay {
    /// The rate after `step` steps, for a base rate `base`.
    pub fn lr(&self, base: f64, step: u64) -> f64 {
        if step <= self.from {
            base
        } else if step >= self.to {
            self.final_lr
        } else {
            let f = (step - self.from) as f64 / (self.to - self.from) as f64;
            base + f * (self.final_lr - base)
        }
    }

    /// Checks the values (`field` names them in the message).
    pub fn validate(&self, field: &str) -> Result<()> {
        if self.to <= self.from {
            bail!("{field}.to: {} must be above {field}.from ({}), the step the decay starts at", self.to, self.from);
        }
        if !(self.final_lr.is_finite() && self.final_lr > 0.0) {
            bail!("{field}.final_lr: {} must be a positive learning rate", self.final_lr);
        }
        Ok(())
    }
}

/// An exponential moving average of the actor's weights, returned as the learner's policy — not
/// part of COG, whose policy is the actor after its last step: up to step `from` the average is
/// the actor; after each later step θ̂ ← decay·θ̂ + (1 − decay)·θ. The actor trains as before (its
/// losses, the backups and the CQL term use it, never the average); what the learner acts with
/// — evaluations during training, the final policy file, `q-profile` — is the average. The
/// average of weights, not of actions: one network, as fast to evaluate as the actor.
///
/// Why it is here: the drawer's COG evaluations swing between all and nothing even late in
/// training at the decayed rate (results/README.md, sessions 32–36), so the final 250 trials
/// sample wherever the last step left the actor. Averaging the iterates is the usual way to take
/// a settled point from a noisy optimiser (Polyak & Juditsky 1992; stochastic weight averaging,
/// Izmailov et al. 2018), and what SAC already does for its target critics.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PolicyAverage {
    /// The weight the average keeps per gradient step, in [0, 1): 1/(1 − decay) steps is the
    /// span it averages over (0.9998: ~5,000).
    pub decay: f64,
    /// The step averaging starts at (the average is the actor up to it; 0: from the start).
    #[serde(default)]
    pub from: u64,
}

impl PolicyAverage {
    /// Checks the values (`field` names them in the message).
    pub fn validate(&self, field: &str) -> Result<()> {
        if !(self.decay.is_finite() && (0.0..1.0).contains(&self.decay)) {
            bail!("{field}.decay: {} must be in [0, 1) (the weight the average keeps per step; 0.999 averages ~1,000 steps)", self.decay);
        }
        Ok(())
    }
}

/// ReDo, "recycling dormant neurons" (Sokar, Agarwal, Castro, Evci, *The Dormant Neuron
/// Phenomenon in Deep Reinforcement Learning*, ICML 2023), applied to the actor — not part of
/// COG: every `every` gradient steps, at the step's batch of states, each hidden unit of the
/// policy whose mean |activation| over the batch, divided by the mean over its layer, is at
/// most `threshold` gets fresh incoming weights (drawn as at initialisation, from the learner's
/// RNG) and zero outgoing weights, and its Adam moments are zeroed. The outputs are unchanged
/// by the pass; the units can learn again.
///
/// Why it is here: the drawer's trained actors keep 1–5 of their last layer's 256 units active
/// per state (a 12K-step probe at the CPU scale's rate 1e-3: 154 per state after 1K steps, 18
/// after 5K, 7 after 12K; at 1e-4 the fall starts later, 208 at 7K, 106 at 12K), and where none
/// or one is active the action is nearly the output biases whatever the state — the hold still
/// at the closed drawer's start of some seeds (results/README.md, session 35).
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Recycle {
    /// Gradient steps between passes.
    pub every: u64,
    /// τ: units scoring at most this are recycled (0: only the units that no state of the batch
    /// activates).
    pub threshold: f64,
}

impl Recycle {
    /// Checks the values (`field` names them in the message).
    pub fn validate(&self, field: &str) -> Result<()> {
        if self.every == 0 {
            bail!("{field}.every: must be at least 1 gradient step");
        }
        if !(self.threshold.is_finite() && (0.0..1.0).contains(&self.threshold)) {
            bail!("{field}.threshold: {} must be in [0, 1) (a unit's mean activity relative to its layer's)", self.threshold);
        }
        Ok(())
    }
}

/// Advantage-weighted behaviour cloning added to the actor's loss after the BC warm start — not
/// part of COG: the policy extraction of AWR (Peng et al. 2019) and IQL (Kostrikov et al. 2021)
/// on top of CQL's critic:
///
///   L_π += −λ · E_{(s,a)~D}[ min(exp(A(s,a)/β), w_max) · log π(a|s) ],
///   A(s,a) = min_j Q_j(s,a) − V(s),
///   L_V = E_{(s,a)~D}[ |τ − 1(u < 0)| · u² ],  u = min_j Q_j(s,a) − V(s)   (no gradient into Q),
///
/// so V(s) is the τ-expectile of the critic's values of the data's actions at s (τ 0.5: their mean).
/// The baseline is the data's value, not the policy's own Q(s, ã): where the actor stands in a
/// valley of Q between two of the data's modes, Q(s, ã) is below both, every data action then
/// has a large advantage, the clip makes their weights equal, and the weighted term averages the
/// modes (a draft of `advantage_weighted_actor_takes_the_mode_its_critic_ranks_first` in
/// tests/learn_cql_bandit.rs, with Q(s, ã) as the baseline, left the actor between the modes).
///
/// Why it is here: where the data leave one state in several directions (the drawer's all-skills
/// prior at the closed drawer), the SAC-style loss α·log π − Q(s,ã) moves a unimodal actor along
/// Q's local gradient only, and an actor that settled on one skill's first move stays there
/// across a valley of Q from a better one its own critic ranks first (results/README.md, sessions
/// 14 and 21). The weighted term pulls the actor towards the data's actions by how much the
/// critic prefers them to the data's average there, wherever they lie.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct AdvantageBc {
    /// β, in units of Q: 1.0, AWR's temperature (Peng et al. 2019, appendix hyperparameters).
    pub temperature: f64,
    /// w_max, the clip on exp(A/β): 20, AWR's weight clip (ibid.; CRR, Wang et al. 2020, clips at 20 too).
    pub max_weight: f64,
    /// λ, the term's weight beside the SAC-style loss: 1.0.
    pub weight: f64,
    /// τ of V's expectile loss: 0.5, the mean (AWR's V is the data's value, fit by regression).
    pub expectile: f64,
}

impl Default for AdvantageBc {
    fn default() -> Self {
        AdvantageBc { temperature: 1.0, max_weight: 20.0, weight: 1.0, expectile: 0.5 }
    }
}

impl AdvantageBc {
    /// min(exp(A/β), w_max), element-wise, without gradient.
    pub fn weights(&self, advantage: &Tensor) -> Tensor {
        tch::no_grad(|| (advantage / self.temperature).clamp_max(self.max_weight.ln()).exp())
    }

    /// Checks the values (`field` names them in the message).
    pub fn validate(&self, field: &str) -> Result<()> {
        let ok = |v: f64| v.is_finite() && v > 0.0;
        if !ok(self.temperature) {
            bail!("{field}.temperature: {} must be a positive number (β, in units of Q)", self.temperature);
        }
        if !(self.max_weight.is_finite() && self.max_weight >= 1.0) {
            bail!("{field}.max_weight: {} must be at least 1 (the clip on exp(A/β))", self.max_weight);
        }
        if !ok(self.weight) {
            bail!("{field}.weight: {} must be a positive number (leave [{field}] out for the paper's actor loss)", self.weight);
        }
        if !(self.expectile > 0.0 && self.expectile < 1.0) {
            bail!("{field}.expectile: {} must lie strictly between 0 and 1 (0.5: V is the mean)", self.expectile);
        }
        Ok(())
    }

    /// The expectile loss E[|τ − 1(u < 0)|·u²] of u = target − V.
    pub fn value_loss(&self, u: &Tensor) -> Tensor {
        let below = tch::no_grad(|| u.lt(0.0).to_kind(Kind::Float));
        let w = (below * (1.0 - 2.0 * self.expectile)) + self.expectile; // τ above, 1 − τ below
        (w * u.square()).mean(Kind::Float)
    }
}

/// Scalars logged per gradient step.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct TrainStats {
    pub step: u64,
    /// Bellman error ½·(MSE₁ + MSE₂).
    pub bellman: f64,
    /// The CQL term ½·(term₁ + term₂) (0 for SAC).
    pub cql: f64,
    pub policy_loss: f64,
    pub alpha: f64,
    pub alpha_loss: f64,
    /// Mean Q₁(s, a) on the batch's dataset actions.
    pub q_data: f64,
    /// Mean log π(ã|s) of the policy's reparameterised samples.
    pub log_pi: f64,
    /// Mean min_j Q_j(s, ã) at the policy's samples (`None` during the BC warm start); with
    /// `q_data` it shows how much lower the learned Q rates the policy's actions than the data's.
    pub q_policy: Option<f64>,
    /// Mean weight min(exp(A/β), w_max) of the advantage-weighted BC term (`None` without it or
    /// during the BC warm start).
    pub adv_weight: Option<f64>,
    /// Mean number of active units of the actor's last hidden layer per state of the batch.
    pub actor_units: f64,
    /// Actor units recycled at this step (`None` at steps without a recycling pass).
    pub recycled: Option<f64>,
}

pub struct ActorCritic {
    pub settings: AcSettings,
    /// "cql" or "sac", recorded in checkpoints.
    pub algo: &'static str,
    pub device: Device,
    pub policy: PolicyNet,
    pub q1: QNet,
    pub q2: QNet,
    pub q1_target: QNet,
    pub q2_target: QNet,
    pub log_alpha: Tensor,
    policy_params: Named,
    q_params: Named,
    target_params: Named,
    /// The target networks' parameters, packed like `opt_q`'s (for the Polyak update).
    target_packed: Packed,
    opt_policy: Adam,
    opt_q: Adam,
    opt_alpha: Adam,
    /// V(s) with its parameters and optimiser, only with [`AdvantageBc`].
    value: Option<(VNet, Named, Adam)>,
    /// The actor's moving average and its parameters, packed like `opt_policy`'s, only with
    /// [`PolicyAverage`].
    policy_avg: Option<(PolicyNet, Packed)>,
    pub step: u64,
    pub rng: ChaCha8Rng,
}

impl ActorCritic {
    pub fn new(settings: AcSettings, algo: &'static str, device: Device) -> Result<Self> {
        if settings.recycle_dormant.is_some() && settings.net.actor_layer_norm().is_some() {
            bail!("recycle_dormant keeps the policy's outputs only without a layer norm; use one of recycle_dormant and actor_layer_norm");
        }
        if let Some(avg) = &settings.policy_average {
            avg.validate("policy_average")?;
        }
        let mut rng = ChaCha8Rng::seed_from_u64(settings.seed);
        let a = settings.act_dim;
        let policy = PolicyNet::new(&settings.net, a, &mut rng, device);
        let q1 = QNet::new(&settings.net, a, &mut rng, device);
        let q2 = QNet::new(&settings.net, a, &mut rng, device);
        let (q1_target, q2_target) = (q1.target_copy(), q2.target_copy());
        let log_alpha = Tensor::zeros([1], (Kind::Float, device)).set_requires_grad(true);
        let policy_params = policy.named("policy");
        let mut q_params = q1.named("q1");
        q_params.extend(q2.named("q2"));
        let mut target_params = q1_target.named("q1_target");
        target_params.extend(q2_target.named("q2_target"));
        let alpha_named = vec![("log_alpha".to_string(), log_alpha.shallow_clone())];
        let target_packed = Packed::new(&target_params);
        // Drawn after the other networks, so that runs without it keep their initialisation.
        let value = settings.advantage_bc.map(|_| {
            let v = VNet::new(&settings.net, &mut rng, device);
            let params = v.named("value");
            let opt = Adam::new(&params, settings.q_lr);
            (v, params, opt)
        });
        let opt_policy = Adam::new(&policy_params, settings.policy_lr);
        let policy_avg = settings.policy_average.map(|_| {
            let avg = policy.detached_copy();
            let packed = Packed::new(&avg.named("policy")); // the actor's layout, for `polyak`
            (avg, packed)
        });
        Ok(ActorCritic {
            opt_policy,
            opt_q: Adam::new(&q_params, settings.q_lr),
            // The original optimises log α with the policy's learning rate.
            opt_alpha: Adam::new(&alpha_named, settings.policy_lr),
            settings,
            algo,
            device,
            policy,
            q1,
            q2,
            q1_target,
            q2_target,
            log_alpha,
            policy_params,
            q_params,
            target_params,
            target_packed,
            value,
            policy_avg,
            step: 0,
            rng,
        })
    }

    /// Samples a batch from `data` with the learner's RNG and takes one gradient step.
    pub fn train_step(&mut self, data: &mut dyn Sampler) -> Result<TrainStats> {
        let batch = data.sample(self.settings.batch_size, &mut self.rng, self.device)?;
        self.update(&batch)
    }

    /// One gradient step on a given batch.
    pub fn update(&mut self, batch: &Batch) -> Result<TrainStats> {
        let s = &self.settings;
        let dev = self.device;
        let b = batch.len();
        let a = s.act_dim;
        if batch.action.size() != [b, a] {
            bail!("batch actions have shape {:?}, expected [{b}, {a}]", batch.action.size());
        }
        // Randomness, in a fixed order, from the learner's RNG: crops, then the four policy noise
        // draws, then the uniform actions.
        let (obs, next_obs) = match &s.net {
            NetConfig::Pixels { augment: true, crop_pad } => {
                // One crop per image per step, shared by all networks that read it (the original
                // re-crops inside every network call; sharing is what lets each encoder run once).
                (random_crop(&batch.obs, *crop_pad, &mut self.rng), random_crop(&batch.next_obs, *crop_pad, &mut self.rng))
            }
            _ => (batch.obs.shallow_clone(), batch.next_obs.shallow_clone()),
        };
        // uint8 → float once per state set, shared by the policy and both Q (or target) networks.
        let (obs, next_obs) = (prepare_obs(&obs), prepare_obs(&next_obs));
        let eps_new = randn(&mut self.rng, &[b, a], dev);
        let eps_curr = randn(&mut self.rng, &[b, a], dev);
        let eps_next_backup = randn(&mut self.rng, &[b, a], dev);
        let eps_next_cql = randn(&mut self.rng, &[b, a], dev);
        let random_actions = uniform(&mut self.rng, &[b, a], 1.0, dev);

        // ---- policy sample ã ~ π(·|s) (reparameterised) and the α update ----
        let (pi_s, actor_units) = self.policy.dist_and_units(&obs);
        let (a_new, logp_new) = pi_s.sample(&eps_new);
        // J(α) = −E[log α · (log π(ã|s) + H̄)], H̄ = target entropy (SAC, Haarnoja et al. 2018b).
        let alpha_loss = -(&self.log_alpha * (logp_new.detach() + s.target_entropy)).mean(Kind::Float);
        let g = grads(&alpha_loss, &[("log_alpha".into(), self.log_alpha.shallow_clone())], false);
        self.opt_alpha.apply(&g);
        let alpha = self.log_alpha.exp().detach();

        // ---- actions that carry no gradient: a_curr ~ π(·|s), a′ ~ π(·|s′) (twice) ----
        let (a_curr, logp_curr, a_next_backup, logp_next_backup, a_next_cql, logp_next_cql) = tch::no_grad(|| {
            let (ac, lc) = pi_s.sample(&eps_curr);
            let pi_n = self.policy.dist(&next_obs);
            let (ab, lb) = pi_n.sample(&eps_next_backup);
            let (an, ln) = pi_n.sample(&eps_next_cql);
            (ac, lc, ab, lb, an, ln)
        });

        // ---- Bellman target y = r + γ(1 − d)·[min_j Q̄_j(s′, a′) (− α log π(a′|s′) for SAC)] ----
        let y = tch::no_grad(|| {
            let q1n = self.q1_target.q(&next_obs, &a_next_backup);
            let q2n = self.q2_target.q(&next_obs, &a_next_backup);
            let mut v = q1n.minimum(&q2n);
            if s.backup_entropy {
                v -= &alpha * &logp_next_backup;
            }
            if let Some((lo, hi)) = s.target_bounds {
                v = v.clamp(lo, hi);
            }
            &batch.reward + (1.0 - &batch.done) * s.discount * v
        });

        // ---- Q at s: each encoder and W_o·h(s) + b once, then the Q-loss action sets in one
        // batched call — 0 dataset a, 1 uniform, 2 a_curr ~ π(·|s), 3 a′ ~ π(·|s′) — and ã (the
        // policy loss's action) in a second call, so the Q backward does no work for ã's rows and
        // the policy backward only propagates to ã (no Q weight gradients).
        let bc_phase = self.step < s.bc_warmstart_steps;
        let actions = if s.cql_alpha.is_some() {
            Tensor::stack(&[batch.action.shallow_clone(), random_actions, a_curr, a_next_cql], 0)
        } else {
            batch.action.unsqueeze(0) // SAC needs only the dataset actions
        };
        let op1 = self.q1.obs_part(&self.q1.features(&obs));
        let op2 = self.q2.obs_part(&self.q2.features(&obs));
        let q1_all = self.q1.heads(&op1, &actions);
        let q2_all = self.q2.heads(&op2, &actions);

        // Bellman error, rlkit's MSE (Equation 1 writes ½·E[(Q − BQ̄)²]; the code uses MSELoss).
        let bell1 = (q1_all.get(0) - &y).square().mean(Kind::Float);
        let bell2 = (q2_all.get(0) - &y).square().mean(Kind::Float);
        let mut q_loss = &bell1 + &bell2;
        let mut cql_value = 0.0;
        if let Some(w) = s.cql_alpha {
            let c1 = cql_term(&q1_all, &logp_curr, &logp_next_cql, a);
            let c2 = cql_term(&q2_all, &logp_curr, &logp_next_cql, a);
            cql_value = 0.5 * (c1.double_value(&[]) + c2.double_value(&[])) * w;
            q_loss += (c1 + c2) * w;
        }

        // ---- V(s), the data's value for the advantage-weighted actor term (AdvantageBc only) ----
        let q_data_min = tch::no_grad(|| q1_all.get(0).minimum(&q2_all.get(0)));
        let v_s = self.value.as_ref().map(|(v, _, _)| v.v(&obs));

        // ---- policy loss (against the pre-update Q, as the original) ----
        let mut q_policy = None;
        let mut adv_weight = None;
        let policy_loss = if bc_phase {
            // BC warm start (Appendix A.3, first 10K steps): α·log π(ã|s) − log π(a_data|s).
            (&alpha * &logp_new - pi_s.log_prob(&batch.action)).mean(Kind::Float)
        } else {
            // SAC policy improvement: α·log π(ã|s) − min_j Q_j(s, ã).
            let a_new = a_new.unsqueeze(0);
            let q_new = self.q1.heads(&op1, &a_new).minimum(&self.q2.heads(&op2, &a_new)).squeeze_dim(0);
            q_policy = Some(q_new.mean(Kind::Float).double_value(&[]));
            let mut loss = (&alpha * &logp_new - &q_new).mean(Kind::Float);
            if let (Some(abc), Some(v_s)) = (&s.advantage_bc, &v_s) {
                // −λ·E[min(exp(A/β), w_max)·log π(a|s)], A = min_j Q_j(s, a) − V(s).
                let advantage = tch::no_grad(|| &q_data_min - v_s.detach());
                let w = abc.weights(&advantage);
                adv_weight = Some(w.mean(Kind::Float).double_value(&[]));
                loss = loss - abc.weight * (w * pi_s.log_prob(&batch.action)).mean(Kind::Float);
            }
            loss
        };

        let g_q = grads(&q_loss, &self.q_params, true);
        let g_pi = grads(&policy_loss, &self.policy_params, false);
        self.opt_q.apply(&g_q);
        self.opt_policy.lr = s.policy_lr_at(self.step);
        self.opt_policy.apply(&g_pi);
        if let (Some(abc), Some(v_s), Some((_, params, opt))) = (&s.advantage_bc, &v_s, self.value.as_mut()) {
            let v_loss = abc.value_loss(&(&q_data_min - v_s));
            let g_v = grads(&v_loss, params, false);
            opt.apply(&g_v);
        }
        // Soft target update θ̄ ← (1 − τ)θ̄ + τθ, every step.
        polyak(&self.target_packed, &self.opt_q.packed, s.tau);
        self.step += 1;
        if let (Some(avg), Some((_, packed))) = (s.policy_average, &self.policy_avg) {
            if self.step <= avg.from {
                self.reset_average();
            } else {
                polyak(packed, &self.opt_policy.packed, 1.0 - avg.decay);
            }
        }
        let recycle = s.recycle_dormant;
        let recycled = match recycle {
            Some(r) if self.step % r.every == 0 => Some(self.recycle_actor(&obs, r.threshold)?),
            _ => None,
        };

        Ok(TrainStats {
            step: self.step,
            bellman: 0.5 * (bell1.double_value(&[]) + bell2.double_value(&[])),
            cql: cql_value,
            policy_loss: policy_loss.double_value(&[]),
            alpha: alpha.double_value(&[0]),
            alpha_loss: alpha_loss.double_value(&[]),
            q_data: q1_all.get(0).mean(Kind::Float).double_value(&[]),
            log_pi: logp_new.mean(Kind::Float).double_value(&[]),
            q_policy,
            adv_weight,
            actor_units,
            recycled,
        })
    }

    /// One [`Recycle`] pass over the actor at the states `obs`; returns the number of units recycled.
    fn recycle_actor(&mut self, obs: &Tensor, threshold: f64) -> Result<f64> {
        let recycled = self.policy.recycle_dormant(&self.settings.net, obs, threshold, &mut self.rng);
        let layers = recycled.len();
        let mut total = 0;
        for (k, units) in recycled.iter().enumerate() {
            if units.size()[0] == 0 {
                continue;
            }
            total += units.size()[0];
            // Incoming weights (rows) and biases of layer k; outgoing weights (columns) of the next.
            let mut reset = vec![(format!("policy/fc{k}/w"), 0), (format!("policy/fc{k}/b"), 0)];
            if k + 1 < layers {
                reset.push((format!("policy/fc{}/w", k + 1), 1));
            } else {
                reset.extend([("policy/mean/w".to_string(), 1), ("policy/log_std/w".to_string(), 1)]);
            }
            for (name, dim) in reset {
                let Some(i) = self.policy_params.iter().position(|(n, _)| *n == name) else {
                    bail!("recycling: the policy has no parameter `{name}`");
                };
                self.opt_policy.reset_moments(i, dim, units);
            }
        }
        Ok(total as f64)
    }

    /// min(Q₁, Q₂)(s, a) without gradients ([B]).
    pub fn q_min(&self, obs: &Tensor, action: &Tensor) -> Tensor {
        tch::no_grad(|| self.q1.q(obs, action).minimum(&self.q2.q(obs, action)))
    }

    /// ∂ min(Q1, Q2)(s, a) / ∂a at the given actions ([B, A]): the direction the actor's
    /// reparameterised gradient pushes each action (before the entropy term and the tanh).
    pub fn q_min_action_grad(&self, obs: &Tensor, action: &Tensor) -> Tensor {
        let a = action.detach().set_requires_grad(true);
        let q = self.q1.q(obs, &a).minimum(&self.q2.q(obs, &a)).sum(tch::Kind::Float);
        let g = Tensor::run_backward(&[q], &[&a], false, false);
        g[0].detach()
    }

    /// V(s) of the advantage-weighted actor term without gradients ([B]); `None` without it.
    pub fn value(&self, obs: &Tensor) -> Option<Tensor> {
        self.value.as_ref().map(|(v, _, _)| tch::no_grad(|| v.v(obs)))
    }

    /// The policy the learner acts with: the actor's moving average with [`PolicyAverage`], the
    /// actor otherwise.
    pub fn acting_policy(&self) -> &PolicyNet {
        self.policy_avg.as_ref().map_or(&self.policy, |(net, _)| net)
    }

    /// The deterministic action tanh(mean) of [`Self::acting_policy`] ([B, A]).
    pub fn act_deterministic(&self, obs: &Tensor) -> Tensor {
        tch::no_grad(|| self.acting_policy().dist(obs).mode())
    }

    /// Writes [`Self::acting_policy`] alone (loadable by [`super::policy::Policy::load`]).
    pub fn save_policy(&self, path: &Path) -> Result<()> {
        save_policy(self.acting_policy(), &self.settings.net, path)
    }

    /// Initialises the policy from a policy file (BC-init: a BC-trained policy, then CQL).
    /// Only the weights are taken; the policy optimiser starts fresh.
    pub fn init_policy_from(&mut self, path: &Path) -> Result<()> {
        let (net, meta) = load_policy_net(path, self.device)?;
        if meta.net != self.settings.net || meta.act_dim != self.settings.act_dim {
            bail!("{}: policy file is for {:?} with {} actions, learner is {:?}", path.display(), meta.net, meta.act_dim, self.settings.net);
        }
        let src = TensorFile { map: net.named("policy").into_iter().collect() };
        src.load_into(&self.policy_params)?;
        self.reset_average();
        Ok(())
    }

    /// Sets the moving average (if any) to the actor.
    fn reset_average(&self) {
        if let Some((_, packed)) = &self.policy_avg {
            tch::no_grad(|| packed.flat.shallow_clone().copy_(&self.opt_policy.packed.flat));
        }
    }

    /// Everything needed to resume: networks, targets, log α, Adam moments, step, RNG state.
    pub fn save_checkpoint(&self, path: &Path) -> Result<()> {
        let mut named: Named = Vec::new();
        named.extend(self.policy_params.iter().map(|(n, t)| (n.clone(), t.shallow_clone())));
        named.extend(self.q_params.iter().map(|(n, t)| (n.clone(), t.shallow_clone())));
        named.extend(self.target_params.iter().map(|(n, t)| (n.clone(), t.shallow_clone())));
        named.push(("log_alpha".into(), self.log_alpha.shallow_clone()));
        named.extend(self.opt_policy.state("adam_policy"));
        named.extend(self.opt_q.state("adam_q"));
        named.extend(self.opt_alpha.state("adam_alpha"));
        if let Some((_, params, opt)) = &self.value {
            named.extend(params.iter().map(|(n, t)| (n.clone(), t.shallow_clone())));
            named.extend(opt.state("adam_value"));
        }
        if let Some((net, _)) = &self.policy_avg {
            named.extend(net.named("policy_avg"));
        }
        let meta = CheckpointMeta { algo: self.algo.into(), step: self.step, rng: RngState::of(&self.rng), settings: self.settings.clone() };
        named.push(("meta".into(), string_tensor(&serde_json::to_string(&meta)?)));
        save_named(&named, path)
    }

    /// Restores a checkpoint into a learner built with the same settings.
    pub fn load_checkpoint(&mut self, path: &Path) -> Result<()> {
        let file = TensorFile::load(path, self.device)?;
        let meta: CheckpointMeta = serde_json::from_str(&file.string("meta")?)?;
        if meta.algo != self.algo {
            bail!("{}: a {} checkpoint, not {}", path.display(), meta.algo, self.algo);
        }
        if meta.settings.net != self.settings.net || meta.settings.act_dim != self.settings.act_dim {
            let same_layers = meta.settings.net.without_obs_norm() == self.settings.net.without_obs_norm();
            if same_layers && meta.settings.act_dim == self.settings.act_dim {
                bail!(
                    "{}: the checkpoint's observation statistics differ from those of the datasets it is loaded with (were they collected again, e.g. by a build with another scripts version?): use the datasets and build the run used",
                    path.display()
                );
            }
            bail!("{}: checkpoint networks differ from this learner's", path.display());
        }
        file.load_into(&self.policy_params)?;
        file.load_into(&self.q_params)?;
        file.load_into(&self.target_params)?;
        file.load_into(&[("log_alpha".into(), self.log_alpha.shallow_clone())])?;
        self.opt_policy.load_state("adam_policy", &file)?;
        self.opt_q.load_state("adam_q", &file)?;
        self.opt_alpha.load_state("adam_alpha", &file)?;
        if let Some((_, params, opt)) = self.value.as_mut() {
            file.load_into(params)?;
            opt.load_state("adam_value", &file)?;
        }
        if let Some((net, _)) = &self.policy_avg {
            file.load_into(&net.named("policy_avg"))?;
        }
        self.step = meta.step;
        self.rng = meta.rng.restore()?;
        Ok(())
    }
}

/// Metadata of a learner checkpoint.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct CheckpointMeta {
    pub algo: String,
    pub step: u64,
    pub rng: RngState,
    pub settings: AcSettings,
}

/// The CQL(H) term of Equation 1 for one Q network, with the log-sum-exp over actions estimated
/// by importance sampling from one action of each of three proposals (original `min_q_version=3`,
/// `num_random=1` per Appendix A.3):
///
///   log Σ_a exp Q(s,a) ≈ logsumexp[ Q(s,a_unif) − log 0.5^|A|,
///                                   Q(s,a′) − log π(a′|s′),   a′ ~ π(·|s′),
///                                   Q(s,a_c) − log π(a_c|s),  a_c ~ π(·|s) ]
///   term = E_s[log Σ_a exp Q(s,a)] − E_{s,a~D}[Q(s,a)].
///
/// The a′ drawn at the *next* state are evaluated at the *current* state s, with the density
/// π(a′|s′) of the distribution they were drawn from: any proposal with known density is a valid
/// importance-sampling proposal for log Σ_a exp Q(s,a), so Q(s, a′)/π(a′|s′) is correct — it is not
/// Q(s′, a′). This is what the reference code does, a known point of confusion in its issue threads.
/// (Up to a constant shift of log 3 for the average over three proposals, which has no gradient.)
fn cql_term(q_all: &Tensor, logp_curr: &Tensor, logp_next: &Tensor, act_dim: i64) -> Tensor {
    let random_density = (act_dim as f64) * 0.5f64.ln(); // log 0.5^|A|: U[-1,1]^|A| has density 0.5^|A|
    let cat = Tensor::stack(&[q_all.get(1) - random_density, q_all.get(3) - logp_next, q_all.get(2) - logp_curr], 0);
    cat.logsumexp([0], false).mean(Kind::Float) - q_all.get(0).mean(Kind::Float)
}
