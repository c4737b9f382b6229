//! Experiment configs: one TOML file says what to collect, which methods to train with which
//! seeds, how to evaluate, and where the output goes. Every key is checked: an unknown key, an
//! unknown method or condition or a wrong type is one line naming the file, the key and what is
//! accepted.

use crate::data::DataKind;
use crate::device::DeviceChoice;
use crate::env::{ObsMode, TaskKind};
use anyhow::{anyhow, bail, Result};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The methods of the paper's Table 1.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// CQL on the prior data (rewards set to 0) and the task data: the paper's method.
    Cog,
    /// CQL on the task data alone.
    NoPrior,
    /// Behaviour cloning on the prior data, then CQL on the task data from that policy.
    BcInit,
    /// Behaviour cloning on all the data.
    BcAll,
    /// Behaviour cloning on the successful trajectories only (task: rewarded; prior: the
    /// scripted skill reached its goal), chosen from the recorded events.
    BcOracle,
    /// SAC on the prior (rewards 0) and task data: COG without the conservative term.
    Sac,
}

pub const ALL_METHODS: [Method; 6] = [Method::NoPrior, Method::BcInit, Method::BcAll, Method::BcOracle, Method::Sac, Method::Cog];

impl Method {
    pub fn name(self) -> &'static str {
        match self {
            Method::Cog => "cog",
            Method::NoPrior => "no_prior",
            Method::BcInit => "bc_init",
            Method::BcAll => "bc_all",
            Method::BcOracle => "bc_oracle",
            Method::Sac => "sac",
        }
    }
    /// Whether the method trains with CQL or SAC (else behaviour cloning only).
    pub fn is_rl(self) -> bool {
        matches!(self, Method::Cog | Method::NoPrior | Method::BcInit | Method::Sac)
    }
    /// Whether the method trains with CQL (COG, no prior data, BC-init's second phase).
    pub fn is_cql(self) -> bool {
        matches!(self, Method::Cog | Method::NoPrior | Method::BcInit)
    }
    /// Whether the method trains on prior and task data together (COG, SAC, BC all, BC oracle):
    /// the methods that `training.task_share` applies to.
    pub fn trains_on_union(self) -> bool {
        matches!(self, Method::Cog | Method::Sac | Method::BcAll | Method::BcOracle)
    }
    /// Whether the method behaviour-clones (BC all, BC oracle, BC-init's first phase).
    pub fn clones(self) -> bool {
        matches!(self, Method::BcAll | Method::BcOracle | Method::BcInit)
    }
}

/// One dataset: reuse a file, or collect it (once, shared by every cell) if it is missing.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct DatasetConfig {
    /// A dataset to use as it is (it must match the task and observation mode).
    pub path: Option<PathBuf>,
    /// Transitions to collect (rounded up to whole episodes).
    #[serde(default)]
    pub transitions: usize,
    #[serde(default)]
    pub seed: u64,
    /// Policy mixture, name -> weight (default: the paper's composition for the task).
    pub policies: Option<BTreeMap<String, f64>>,
    /// Where the episodes start: "own" (each policy from the conditions it is for, the paper's
    /// data) or "any" (every prior policy from any of the task's conditions; prior data only).
    #[serde(default)]
    pub starts: crate::data::Starts,
    /// Train on each episode only up to where its script ended (the paper's scripted
    /// trajectories end with the return to neutral, Appendix A.1 Algorithm 3), or on the whole
    /// fixed-length episode, idle hold included. Default: true for the prior data (its idle hold
    /// at neutral is where the task data starts, and there it outnumbers the task's actions),
    /// false for the task data (its hold is the rewarded goal). Why: results/README.md.
    pub end_with_script: Option<bool>,
    /// The chance that a step of a suboptimal opening's dithered pull is a push (default 0.5,
    /// as roboverse's `DrawerOpenTransferSuboptimal`); only for mixtures with
    /// `drawer_open_suboptimal` or `close_top_open_bottom_suboptimal`. Left out of the settings
    /// and the dataset key when unset, so configs without it keep theirs.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reversal: Option<f64>,
    /// Half-widths (m, x and y) of the uniform random placement of the target in the bottom
    /// drawer for this dataset's episodes (default [0.01, 0.006], `env::drawer::TARGET_JITTER`);
    /// drawer only. Evaluation always uses the default. Left out of the settings and the
    /// dataset key when unset.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target_jitter: Option<[f64; 2]>,
    /// What each script does once done, for the rest of the episode: "still" (hold the arm
    /// where it is, the default) or "neutral" (press the neutral action every step, as the
    /// original roboverse scripts did). Only seen in training with `end_with_script = false`.
    /// Left out of the settings and the dataset key when unset.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hold: Option<crate::scripted::Hold>,
    /// How far below the `top_drawer_push` site (m, 0 to 0.03) the top drawer's closes push
    /// (`scripted::Options::push_drop`; default 0); only for drawer mixtures with
    /// `top_drawer_close` or the close-then-open skills. Not in the paper. Left out of the
    /// settings and the dataset key when unset.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub push_drop: Option<f64>,
    /// The standard deviation of the scripts' gripper-command noise where it fills the
    /// gripper's three bands (closes and opens ±0.7 plus the noise, "keep" 0 plus the noise,
    /// each kept 0.01 clear of the ±0.5 thresholds; `scripted::motion::noisy_spread_gripper`),
    /// in (0, 0.5]. Not in the paper; unset: N(0, 0.1) kept 0.1 clear of the thresholds, with
    /// every close at about −0.9. Left out of the settings and the dataset key when unset.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gripper_noise: Option<f64>,
    /// The standard deviation (m, per axis, 0 to 0.006) of a grasp's descent aim, drawn apart
    /// from its approach's N(0, 6 mm) (`scripted::Options::descent_aim`; 0: the descent aims at
    /// the object's centre); only for mixtures with a policy that reads it (`take_target`, the
    /// drawer's task data; pick-place's `grasp`, `grasp_hold`, `pick_place`). Not in the paper.
    /// Left out of the settings and the dataset key when unset: the descent aims where the
    /// approach did.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub descent_aim: Option<f64>,
    /// The standard deviation of the scripts' noise on the six motion dims (translation and
    /// rotation) before the ±0.9 clip, in (0, 0.5] (`scripted::Options::motion_noise`). Unset:
    /// 0.1, the original code's; the paper's Algorithms 1–3 write N(0, 0.2). Left out of the
    /// settings and the dataset key when unset.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub motion_noise: Option<f64>,
    /// With `end_with_script = false`: train on each episode only up to this many steps past
    /// where its script ended, the hold an episode of a fixed length just longer than the skill
    /// records (roboverse's collection runs each skill for a fixed `-t`, e.g. 30 steps for an
    /// opening); unset: to the end of our fixed-length episode. Left out of the settings when
    /// unset.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hold_steps: Option<usize>,
}

impl DatasetConfig {
    /// Whether a policy of this dataset's mixture (its `policies`, or the task's default
    /// mixture for `kind`) is one that `reads` says reads an option.
    fn mixture_reads(&self, task: TaskKind, kind: DataKind, reads: fn(&str) -> bool) -> bool {
        match &self.policies {
            Some(p) => p.keys().any(|name| reads(name)),
            None => crate::data::collect::mixture_reads(&crate::data::collect::default_policies(task, kind), reads),
        }
    }

    /// Whether training stops where each script ended (`end_with_script`): by default for the
    /// prior data, not for the task data, whose hold is the rewarded goal.
    pub fn ends_with_script(&self, kind: DataKind) -> bool {
        self.end_with_script.unwrap_or(kind == DataKind::Prior)
    }

    /// How much of each episode training reads: `end_with_script` and `hold_steps`.
    pub fn span(&self, kind: DataKind) -> crate::data::Span {
        use crate::data::Span;
        match (self.ends_with_script(kind), self.hold_steps) {
            (true, _) => Span::Script,
            (false, Some(k)) => Span::ScriptAnd(k),
            (false, None) => Span::Whole,
        }
    }
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct DataConfig {
    pub prior: DatasetConfig,
    pub task: DatasetConfig,
    /// Collection worker threads (default: `workers` of the experiment).
    pub workers: Option<usize>,
}

impl DataConfig {
    /// The settings of the `kind` dataset.
    pub fn of(&self, kind: DataKind) -> &DatasetConfig {
        if kind == DataKind::Prior { &self.prior } else { &self.task }
    }
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct TrainingConfig {
    /// Gradient steps per cell (for bc_init: of the CQL phase).
    pub gradient_steps: u64,
    /// Behaviour-cloning pre-training steps of bc_init (default: gradient_steps / 2).
    pub bc_init_steps: Option<u64>,
    /// Write a checkpoint every this many steps (default: eval.every).
    pub checkpoint_every: Option<u64>,
    /// Not in the paper: the share of every batch drawn from the task data, the rest from the
    /// prior data, for the methods that train on both (cog, sac, bc_all, bc_oracle). Default: the
    /// union sampled uniformly, as the original COG code did (Equation 1: D_prior ∪ D_T; on the
    /// drawer config its 40K task transitions beside the ~74K of the prior trained on, ~0.35).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub task_share: Option<f64>,
    /// Also keep every checkpoint, and one of the final learner, as
    /// `cells/CELL/checkpoints/phaseP-stepN.ckpt` beside its policy `policy-stepN.pt`, for
    /// `cog q-profile --step N` and `cog rollout --policy` along training (default false: only
    /// the last periodic checkpoint, which a resume needs, is kept). Not a setting of the
    /// training: it is left out of the settings hash.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub keep_checkpoints: bool,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct EvalConfig {
    /// Evaluate every this many gradient steps.
    pub every: u64,
    /// Episodes per initial condition at each of those evaluations.
    #[serde(default = "default_eval_episodes")]
    pub episodes: usize,
    /// Trials per initial condition in the final evaluation (250 in the paper).
    #[serde(default = "default_final_trials")]
    pub final_trials: usize,
    /// Initial conditions to evaluate (default: all of the task's).
    pub conditions: Option<Vec<String>>,
    /// Recorded rollouts of each final policy per initial condition (first seed).
    #[serde(default = "one")]
    pub rollouts: usize,
    /// Size of the large rollout view.
    #[serde(default = "default_view")]
    pub rollout_size: usize,
}

fn default_eval_episodes() -> usize {
    10
}
fn default_final_trials() -> usize {
    250
}
fn one() -> usize {
    1
}
fn default_view() -> usize {
    256
}

/// Learner hyperparameters; every key is optional and defaults to the learner's own default
/// (the paper's, see `src/learn/cql.rs`, `sac.rs`, `bc.rs`).
#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct LearnerConfig {
    pub batch_size: Option<usize>,
    pub discount: Option<f64>,
    pub tau: Option<f64>,
    pub q_lr: Option<f64>,
    pub policy_lr: Option<f64>,
    pub cql_alpha: Option<f64>,
    pub bc_warmstart_steps: Option<u64>,
    pub target_entropy: Option<f64>,
    /// Entropy weight of behaviour cloning.
    pub bc_entropy_weight: Option<f64>,
    /// Standardise state observations by the training data's mean and std (default true; see
    /// `ObsNorm` in `src/learn/nets.rs`). Ignored for pixels (images are scaled to [0, 1]).
    pub normalize_obs: Option<bool>,
    /// Rewards the RL learners see: `reward_scale · r + reward_shift`, after prior rewards are
    /// zeroed (defaults 1 and 0). The original code's `--use-positive-rew` is scale 6, shift 4
    /// ("Translate 0/1 rewards to +4/+10 rewards", avisingh599/cog `examples/cog.py`). Reported
    /// success is always the environment's own.
    pub reward_scale: Option<f32>,
    pub reward_shift: Option<f32>,
    /// Clamp the Q-learners' backup values to the range of discounted returns the (mapped) 0/1
    /// rewards allow, [min r, max r]/(1 − γ) (default false, as the paper; see `CqlConfig`).
    pub bound_targets: Option<bool>,
    /// Hidden widths of the state MLPs.
    pub hidden: Option<Vec<i64>>,
    /// Random-crop augmentation of the image network.
    pub augment: Option<bool>,
    /// `"affine"` or `"plain"`: layer-normalise the policy's hidden layers (state MLPs; every
    /// method's policy). Absent: the paper's network. Not in the paper: see `LayerNormKind` in
    /// `src/learn/nets.rs`. Left out of the settings hash when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub actor_layer_norm: Option<crate::learn::nets::LayerNormKind>,
    /// `true`: leaky ReLU (slope 0.01) in the policy's hidden layers (state MLPs; every method's
    /// policy). Absent or `false`: the paper's ReLU. Not in the paper: see
    /// `NetConfig::State::actor_leaky_relu` in `src/learn/nets.rs`. Left out of the settings
    /// hash when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub actor_leaky_relu: Option<bool>,
    /// `true`: every network's input gets the end-effector's position minus each object's
    /// after the observation (state observations; every method), standardised with it. Absent
    /// or `false`: the observation alone, as the paper's networks read their image. Not in the
    /// paper: see `NetConfig::State::relative` in `src/learn/nets.rs`. Left out of the settings
    /// hash when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub relative_inputs: Option<bool>,
    /// `[learner.advantage_bc]`: add advantage-weighted behaviour cloning to the CQL learners'
    /// actor loss (COG, no prior data, BC-init; not SAC). Not in the paper: see `AdvantageBc` in
    /// `src/learn/actor_critic.rs`. Absent: the paper's actor loss. Left out of the settings hash
    /// when absent, so configs without it keep their hashes.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub advantage_bc: Option<crate::learn::actor_critic::AdvantageBc>,
    /// `[learner.policy_lr_decay]` (`from`, `to`, `final_lr`): the RL learners' actor learning
    /// rate falls linearly from `policy_lr` at step `from` to `final_lr` at step `to` (COG, no
    /// prior data, BC-init's second phase, SAC; not BC). Not in the paper: see `LrDecay` in
    /// `src/learn/actor_critic.rs`. Left out of the settings hash when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub policy_lr_decay: Option<crate::learn::actor_critic::LrDecay>,
    /// `[learner.recycle_dormant]` (`every`, `threshold`): ReDo on the RL learners' actor (COG,
    /// no prior data, BC-init's second phase, SAC; not BC). Not in the paper: see `Recycle` in
    /// `src/learn/actor_critic.rs`. Left out of the settings hash when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub recycle_dormant: Option<crate::learn::actor_critic::Recycle>,
    /// `[learner.policy_average]` (`decay`, `from`): the RL learners act with a moving average
    /// of their actor's weights (COG, no prior data, BC-init's second phase, SAC; not BC): the
    /// evaluations, the policy file. Not in the paper: see `PolicyAverage` in
    /// `src/learn/actor_critic.rs`. Left out of the settings hash when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub policy_average: Option<crate::learn::actor_critic::PolicyAverage>,
}

impl LearnerConfig {
    /// The keys `method`'s learners read, the others unset. A cell's learners are built from
    /// this and its settings hash covers only this (`Loaded::for_method`), so a change to a key
    /// the method does not read (CQL's α for BC all, the actor's decay for BC oracle) keeps its
    /// cells. Written out field by field so that a new key must be placed here to compile.
    pub fn read_by(&self, method: Method) -> LearnerConfig {
        let LearnerConfig {
            batch_size,
            discount,
            tau,
            q_lr,
            policy_lr,
            cql_alpha,
            bc_warmstart_steps,
            target_entropy,
            bc_entropy_weight,
            normalize_obs,
            reward_scale,
            reward_shift,
            bound_targets,
            hidden,
            augment,
            actor_layer_norm,
            actor_leaky_relu,
            relative_inputs,
            advantage_bc,
            policy_lr_decay,
            recycle_dormant,
            policy_average,
        } = self.clone();
        let rl = method.is_rl();
        let cql = method.is_cql();
        LearnerConfig {
            // Every learner: the batch, the actor's rate (BC's only rate) and the network.
            batch_size,
            policy_lr,
            normalize_obs,
            hidden,
            augment,
            actor_layer_norm,
            actor_leaky_relu,
            relative_inputs,
            // CQL and SAC; BC ignores rewards.
            discount: discount.filter(|_| rl),
            tau: tau.filter(|_| rl),
            q_lr: q_lr.filter(|_| rl),
            target_entropy: target_entropy.filter(|_| rl),
            reward_scale: reward_scale.filter(|_| rl),
            reward_shift: reward_shift.filter(|_| rl),
            bound_targets: bound_targets.filter(|_| rl),
            policy_lr_decay: policy_lr_decay.filter(|_| rl),
            recycle_dormant: recycle_dormant.filter(|_| rl),
            policy_average: policy_average.filter(|_| rl),
            // CQL only; BC-init's CQL starts from its cloned policy, without a warm start.
            cql_alpha: cql_alpha.filter(|_| cql),
            advantage_bc: advantage_bc.filter(|_| cql),
            bc_warmstart_steps: bc_warmstart_steps.filter(|_| matches!(method, Method::Cog | Method::NoPrior)),
            bc_entropy_weight: bc_entropy_weight.filter(|_| method.clones()),
        }
    }
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ExperimentConfig {
    pub name: String,
    pub task: TaskKind,
    pub obs: ObsMode,
    /// Episode length for collection and evaluation (default: the task's).
    pub episode_len: Option<usize>,
    pub methods: Vec<Method>,
    pub seeds: Vec<u64>,
    #[serde(default)]
    pub device: DeviceChoice,
    /// Cells trained at once (default: the number of cores).
    pub workers: Option<usize>,
    /// Torch threads per cell (default 1; `workers × threads` should not exceed the cores). More
    /// than one pays for one cell alone on a machine, such as a pixel run. libtorch does not
    /// promise the same CPU numbers at another thread count (a short state COG cell came out
    /// byte-identical at 1 and 2; the image network was not compared), so above 1 it is part of
    /// the settings hash.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub threads: Option<usize>,
    /// Output folder (default: runs/NAME, relative to the working directory).
    pub output: Option<PathBuf>,
    pub data: DataConfig,
    pub training: TrainingConfig,
    pub eval: EvalConfig,
    #[serde(default)]
    pub learner: LearnerConfig,
}

/// A parsed and checked config, with where it came from.
#[derive(Debug, Clone)]
pub struct Loaded {
    pub config: ExperimentConfig,
    pub path: PathBuf,
    pub text: String,
    /// FNV-1a 64 of the file's bytes, hex.
    pub hash: String,
    /// FNV-1a 64 of the settings that decide what a cell computes, hex: the parsed config without
    /// `name`, `output`, `methods`, `seeds`, the worker counts and the rollout recording (each
    /// cell trains and evaluates alone, seeded by its own seed), plus the scripts' and the dataset
    /// format's versions (what the same config collects). A finished cell is reused by any config
    /// with these settings, so adding a seed or a method trains only the new cells, and a cell
    /// folder copied from another run with the same settings is taken as it is; a cell trained on
    /// data an older build collected is refused. A cell's own hash covers only what its method
    /// reads (`Loaded::cell_hash`).
    pub settings_hash: String,
}

pub fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

/// See `Loaded::settings_hash`.
fn settings_hash(config: &ExperimentConfig) -> Result<String> {
    settings_hash_at(config, crate::scripted::scripts_version(config.task), crate::data::FORMAT_VERSION)
}

/// The settings hash with the data's versions given. Until scripts version 12 the versions were
/// not part of it, and a config re-run in its output folder after the scripts had changed took
/// the cells trained on the old data as finished.
fn settings_hash_at(config: &ExperimentConfig, scripts_version: u32, format_version: u32) -> Result<String> {
    let mut c = config.clone();
    c.name = String::new();
    c.output = None;
    c.methods.clear();
    c.seeds.clear();
    c.workers = None;
    c.data.workers = None;
    if c.threads == Some(1) {
        c.threads = None;
    }
    c.eval.rollouts = 0;
    c.eval.rollout_size = 0;
    c.training.keep_checkpoints = false;
    let canonical = serde_json::to_string(&c).map_err(|e| anyhow!("cannot serialise the settings: {e}"))?;
    let canonical = format!("{canonical}|scripts v{scripts_version}|format v{format_version}");
    Ok(format!("{:016x}", fnv1a64(canonical.as_bytes())))
}

impl Loaded {
    /// The settings hash this config would have with `training.gradient_steps = steps`: a cell
    /// record carrying it was trained for `steps` with otherwise these settings (`--extend`).
    pub fn settings_hash_with_steps(&self, steps: u64) -> Result<String> {
        let mut c = self.config.clone();
        c.training.gradient_steps = steps;
        settings_hash(&c)
    }

    /// What `method`'s cells read of this config: the learner keys of `LearnerConfig::read_by`,
    /// and `training.bc_init_steps` only for BC-init; everything else as it is.
    pub fn cell_config(&self, method: Method) -> ExperimentConfig {
        let mut c = self.config.clone();
        c.learner = c.learner.read_by(method);
        if method != Method::BcInit {
            c.training.bc_init_steps = None;
        }
        if !method.trains_on_union() {
            c.training.task_share = None;
        }
        c
    }

    /// The settings hash of `method`'s cells (with `training.gradient_steps = steps` where
    /// given): that of `cell_config`, what their records carry since session 34. It equals
    /// `settings_hash` where the config sets no key the method ignores; records written before
    /// carry `settings_hash`, which is accepted as well.
    pub fn cell_hash(&self, method: Method, steps: Option<u64>) -> Result<String> {
        settings_hash(&self.cell_config_with_steps(method, steps.unwrap_or(self.config.training.gradient_steps)))
    }

    /// The config as a cell of `method` trains from it: `cell_config`, whose `settings_hash` is
    /// the cell's (`cell_hash`).
    pub fn for_method(&self, method: Method) -> Result<Loaded> {
        Ok(Loaded { config: self.cell_config(method), settings_hash: self.cell_hash(method, None)?, ..self.clone() })
    }

    /// Whether a cell record of `method` carrying `hash` was computed with these settings: the
    /// cell's hash, the whole config's (records before session 34), or the hash of this config
    /// file's text (records before the settings hash).
    pub fn admits(&self, method: Method, hash: &str) -> bool {
        hash == self.hash || self.admits_with_steps(method, hash, self.config.training.gradient_steps)
    }

    /// Whether a record of `method` carrying `hash` was computed with these settings but
    /// `training.gradient_steps = steps` (see `admits`). Of the whole config's hashes, records
    /// before session 34 also carry those of configs without the tables the method does not
    /// read, `[learner.policy_lr_decay]`, `[learner.advantage_bc]` and `[learner.recycle_dormant]`
    /// (absent tables are left out of the hash): BC all's cells of a grid stay its cells when the
    /// grid adds the decay.
    pub fn admits_with_steps(&self, method: Method, hash: &str, steps: u64) -> bool {
        let mut whole = self.config.clone();
        whole.training.gradient_steps = steps;
        let mut without = whole.clone();
        let read = without.learner.read_by(method);
        (without.learner.policy_lr_decay, without.learner.advantage_bc, without.learner.recycle_dormant) = (read.policy_lr_decay, read.advantage_bc, read.recycle_dormant);
        [whole, without, self.cell_config_with_steps(method, steps)].iter().any(|c| settings_hash(c).is_ok_and(|h| h == hash))
    }

    fn cell_config_with_steps(&self, method: Method, steps: u64) -> ExperimentConfig {
        let mut c = self.cell_config(method);
        c.training.gradient_steps = steps;
        c
    }
}

/// The built-in quickstart config, run by `run-experiment` without an argument.
pub const QUICKSTART: &str = include_str!("../../configs/quickstart.toml");

impl Loaded {
    pub fn from_file(path: &Path) -> Result<Loaded> {
        let text = std::fs::read_to_string(path).map_err(|e| anyhow!("{}: cannot read the config: {e}", path.display()))?;
        Self::from_text(&text, path)
    }

    pub fn from_text(text: &str, path: &Path) -> Result<Loaded> {
        let shown = path.display();
        let de = toml::Deserializer::new(text);
        let config: ExperimentConfig = serde_path_to_error::deserialize(de).map_err(|e| {
            let key = e.path().to_string();
            let inner = e.into_inner();
            let msg = inner.message().replace('\n', " ");
            let line = inner.span().map(|s| text[..s.start.min(text.len())].lines().count().max(1));
            let at = line.map(|l| format!(" (line {l})")).unwrap_or_default();
            if key == "." || key.is_empty() {
                anyhow!("{shown}: {msg}{at}")
            } else {
                anyhow!("{shown}: {key}: {msg}{at}")
            }
        })?;
        let settings_hash = settings_hash(&config).map_err(|e| anyhow!("{shown}: {e}"))?;
        let loaded = Loaded { config, path: path.to_path_buf(), text: text.to_string(), hash: format!("{:016x}", fnv1a64(text.as_bytes())), settings_hash };
        loaded.check().map_err(|e| anyhow!("{shown}: {e}"))?;
        Ok(loaded)
    }

    /// Checks what the types cannot: names of conditions and policies, counts and sizes.
    fn check(&self) -> Result<()> {
        let c = &self.config;
        if c.name.trim().is_empty() || c.name.contains('/') {
            bail!("name: must be a non-empty name without '/'");
        }
        if c.methods.is_empty() {
            bail!("methods: at least one of cog, no_prior, bc_init, bc_all, bc_oracle, sac");
        }
        for (i, m) in c.methods.iter().enumerate() {
            if c.methods[..i].contains(m) {
                bail!("methods: '{}' is listed twice", m.name());
            }
        }
        if c.seeds.is_empty() {
            bail!("seeds: at least one seed");
        }
        for (i, s) in c.seeds.iter().enumerate() {
            if c.seeds[..i].contains(s) {
                bail!("seeds: {s} is listed twice");
            }
        }
        if c.episode_len == Some(0) {
            bail!("episode_len: must be at least 1");
        }
        if c.threads == Some(0) {
            bail!("threads: must be at least 1 (torch threads per cell)");
        }
        if c.workers == Some(0) || c.data.workers == Some(0) {
            bail!("workers: must be at least 1");
        }
        if c.training.gradient_steps == 0 {
            bail!("training.gradient_steps: must be at least 1");
        }
        if c.training.checkpoint_every == Some(0) {
            bail!("training.checkpoint_every: must be at least 1");
        }
        if let Some(share) = c.training.task_share {
            if !(share > 0.0 && share < 1.0) {
                bail!("training.task_share: {share} is not a share of a batch; give a number between 0 and 1 (exclusive), or remove it for the union sampled uniformly");
            }
            if !c.methods.iter().any(|m| m.trains_on_union()) {
                bail!("training.task_share: only the methods that train on prior and task data together (cog, sac, bc_all, bc_oracle) read it, and methods has none of them");
            }
        }
        if c.eval.every == 0 {
            bail!("eval.every: must be at least 1");
        }
        if c.eval.episodes == 0 || c.eval.final_trials == 0 {
            bail!("eval.episodes and eval.final_trials: must be at least 1");
        }
        if let Some(conds) = &c.eval.conditions {
            if conds.is_empty() {
                bail!("eval.conditions: at least one condition (or leave it out for all)");
            }
            for name in conds {
                c.task.condition_index(name).map_err(|e| anyhow!("eval.conditions: {e}"))?;
            }
        }
        for (key, d, kind) in [("data.prior", &c.data.prior, DataKind::Prior), ("data.task", &c.data.task, DataKind::Task)] {
            if d.path.is_none() && d.transitions == 0 {
                bail!("{key}: give a path to a dataset, or transitions to collect");
            }
            if kind == DataKind::Task && d.starts == crate::data::Starts::Any {
                bail!("{key}.starts: the task data start from the task's own condition; \"any\" is for data.prior");
            }
            if let Some(p) = &d.policies {
                if p.is_empty() {
                    bail!("{key}.policies: at least one policy (or leave it out for the paper's mixture)");
                }
                for (name, &w) in p {
                    if !(w > 0.0 && w.is_finite()) {
                        bail!("{key}.policies.{name}: weight must be a positive number");
                    }
                    if name != "random" {
                        let spec = crate::scripted::spec(name).map_err(|e| anyhow!("{key}.policies: {e}"))?;
                        if spec.task != c.task {
                            bail!("{key}.policies.{name}: a {} policy, but task is {}", spec.task.name(), c.task.name());
                        }
                        if kind == DataKind::Prior && spec.task_data {
                            bail!("{key}.policies.{name}: a task-data policy in the prior data");
                        }
                    }
                }
            }
            if let Some(r) = d.reversal {
                crate::scripted::Options { reversal: r, ..Default::default() }.validate(&format!("{key}.reversal"))?;
                if !d.mixture_reads(c.task, kind, crate::scripted::reads_reversal) {
                    bail!("{key}.reversal: only the suboptimal openings read it, and this mixture has none (add drawer_open_suboptimal or close_top_open_bottom_suboptimal to {key}.policies, or remove reversal)");
                }
            }
            if let Some(drop) = d.push_drop {
                crate::scripted::Options { push_drop: drop, ..Default::default() }.validate_push_drop(&format!("{key}.push_drop"))?;
                if !d.mixture_reads(c.task, kind, crate::scripted::reads_push_drop) {
                    let closes: Vec<&str> = crate::scripted::NAMES.iter().copied().filter(|n| crate::scripted::reads_push_drop(n)).collect();
                    bail!("{key}.push_drop: only the drawer's top-drawer closes read it ({}), and this mixture has none", closes.join(", "));
                }
            }
            crate::scripted::Options { gripper_noise: d.gripper_noise, ..Default::default() }.validate_gripper_noise(&format!("{key}.gripper_noise"))?;
            crate::scripted::Options { motion_noise: d.motion_noise, ..Default::default() }.validate_motion_noise(&format!("{key}.motion_noise"))?;
            if d.descent_aim.is_some() {
                crate::scripted::Options { descent_aim: d.descent_aim, ..Default::default() }.validate_descent_aim(&format!("{key}.descent_aim"))?;
                if !d.mixture_reads(c.task, kind, crate::scripted::reads_descent_aim) {
                    bail!("{key}.descent_aim: only {} read it, and this mixture has none", crate::scripted::DESCENT_AIM_READERS);
                }
            }
            if let Some(j) = d.target_jitter {
                crate::env::drawer::check_target_jitter(c.task, j, &format!("{key}.target_jitter"))?;
            }
            if d.hold_steps.is_some() && d.ends_with_script(kind) {
                bail!("{key}.hold_steps: training stops where each script ended unless {key}.end_with_script = false; set it, or remove hold_steps");
            }
        }
        if let Some(abc) = &c.learner.advantage_bc {
            abc.validate("learner.advantage_bc")?;
            if !c.methods.iter().any(|m| matches!(m, Method::Cog | Method::NoPrior | Method::BcInit)) {
                bail!("learner.advantage_bc: only the CQL methods (cog, no_prior, bc_init) read it, and methods has none of them");
            }
        }
        if let Some(d) = &c.learner.policy_lr_decay {
            d.validate("learner.policy_lr_decay")?;
            if !c.methods.iter().any(|m| m.is_rl()) {
                bail!("learner.policy_lr_decay: only the RL methods (cog, no_prior, bc_init, sac) read it, and methods has none of them");
            }
        }
        if let Some(r) = &c.learner.recycle_dormant {
            r.validate("learner.recycle_dormant")?;
            if !c.methods.iter().any(|m| m.is_rl()) {
                bail!("learner.recycle_dormant: only the RL methods (cog, no_prior, bc_init, sac) read it, and methods has none of them");
            }
        }
        if let Some(a) = &c.learner.policy_average {
            a.validate("learner.policy_average")?;
            if !c.methods.iter().any(|m| m.is_rl()) {
                bail!("learner.policy_average: only the RL methods (cog, no_prior, bc_init, sac) read it, and methods has none of them");
            }
        }
        if c.learner.actor_layer_norm.is_some() {
            if matches!(c.obs, ObsMode::Pixels) {
                bail!("learner.actor_layer_norm: only the state MLPs have it; remove it for obs = \"pixels\"");
            }
            if c.learner.recycle_dormant.is_some() {
                bail!("learner.actor_layer_norm: recycling dormant units keeps the outputs only without layer norm; remove one of actor_layer_norm and [learner.recycle_dormant]");
            }
        }
        if c.learner.relative_inputs == Some(true) && matches!(c.obs, ObsMode::Pixels) {
            bail!("learner.relative_inputs: only state observations have positions to subtract; remove it for obs = \"pixels\"");
        }
        if c.learner.actor_leaky_relu == Some(true) && matches!(c.obs, ObsMode::Pixels) {
            bail!("learner.actor_leaky_relu: only the state MLPs have it; remove it for obs = \"pixels\"");
        }
        if let Some(h) = &c.learner.hidden {
            if h.is_empty() || h.iter().any(|&w| w <= 0) {
                bail!("learner.hidden: positive layer widths, e.g. [256, 256, 256]");
            }
        }
        Ok(())
    }

    pub fn output_dir(&self) -> PathBuf {
        self.config.output.clone().unwrap_or_else(|| PathBuf::from("runs").join(&self.config.name))
    }

    pub fn episode_len(&self) -> usize {
        self.config.episode_len.unwrap_or(self.config.task.episode_len())
    }

    pub fn conditions(&self) -> Vec<String> {
        match &self.config.eval.conditions {
            Some(c) => c.clone(),
            None => self.config.task.conditions().iter().map(|s| s.to_string()).collect(),
        }
    }

    pub fn workers(&self) -> usize {
        self.config.workers.unwrap_or_else(|| std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1))
    }

    /// Torch threads per cell.
    pub fn threads(&self) -> usize {
        self.config.threads.unwrap_or(1)
    }

    pub fn checkpoint_every(&self) -> u64 {
        self.config.training.checkpoint_every.unwrap_or(self.config.eval.every)
    }

    /// (scale, shift) of the rewards the learners see.
    pub fn reward_map(&self) -> (f32, f32) {
        let l = &self.config.learner;
        (l.reward_scale.unwrap_or(1.0), l.reward_shift.unwrap_or(0.0))
    }

    /// The discounted returns the learners' rewards allow: every reward is `shift` or
    /// `scale + shift`, so the sum over an episode of any length lies in [min, max]/(1 − γ)
    /// (or in [min, max] itself when that is wider, for a one-step episode).
    pub fn return_range(&self, discount: f64) -> (f64, f64) {
        let (scale, shift) = self.reward_map();
        let (a, b) = (shift as f64, (scale + shift) as f64);
        let (lo, hi) = (a.min(b), a.max(b));
        let h = 1.0 / (1.0 - discount);
        ((lo * h).min(lo), (hi * h).max(hi))
    }

    /// How much of each (prior, task) episode training reads.
    pub fn spans(&self) -> (crate::data::Span, crate::data::Span) {
        let d = &self.config.data;
        (d.prior.span(DataKind::Prior), d.task.span(DataKind::Task))
    }

    /// The share of each batch drawn from the task data, where `method` reads one
    /// (`training.task_share`); `None`: the union sampled uniformly.
    pub fn task_share(&self, method: Method) -> Option<f64> {
        self.config.training.task_share.filter(|_| method.trains_on_union())
    }

    pub fn bc_init_steps(&self) -> u64 {
        self.config.training.bc_init_steps.unwrap_or(self.config.training.gradient_steps / 2)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// What a cell computes depends on the data the build collects: another scripts version or
    /// dataset format is another settings hash (so `run-experiment` refuses the old cells), the
    /// cell-independent fields are not.
    #[test]
    fn settings_hash_covers_the_data_versions() {
        let a = Loaded::from_text(QUICKSTART, Path::new("quickstart.toml")).unwrap();
        let h = |v: u32, f: u32| settings_hash_at(&a.config, v, f).unwrap();
        assert_eq!(a.settings_hash, h(crate::scripted::scripts_version(a.config.task), crate::data::FORMAT_VERSION));
        assert_ne!(h(11, 2), h(12, 2));
        assert_ne!(h(12, 2), h(12, 3));
        let mut other = a.config.clone();
        other.name = "renamed".into();
        other.seeds.push(99);
        assert_eq!(settings_hash_at(&other, 12, 2).unwrap(), h(12, 2));
        other.data.prior.seed += 1;
        assert_ne!(settings_hash_at(&other, 12, 2).unwrap(), h(12, 2));
    }

    /// `threads`: 1 is the default (the same cells), more is other settings (CPU numbers may
    /// depend on it), 0 is refused with the key named.
    #[test]
    fn threads_per_cell() {
        let with = |line: &str| Loaded::from_text(&QUICKSTART.replacen("device = ", &format!("{line}\ndevice = "), 1), Path::new("q.toml"));
        let base = Loaded::from_text(QUICKSTART, Path::new("q.toml")).unwrap();
        assert_eq!(base.threads(), 1);
        let one = with("threads = 1").unwrap();
        assert_eq!((one.threads(), &one.settings_hash), (1, &base.settings_hash));
        let two = with("threads = 2").unwrap();
        assert_eq!(two.threads(), 2);
        assert_ne!(two.settings_hash, base.settings_hash);
        let err = with("threads = 0").unwrap_err().to_string();
        assert!(err.starts_with("q.toml: threads: must be at least 1"), "{err}");
    }

    /// A cell's hash covers what its method reads: a key it ignores leaves it, a key it reads
    /// moves it, and a config setting no key a method ignores gives that method the whole
    /// config's hash (the records written before cells had their own hashes).
    #[test]
    fn cell_hashes_cover_what_each_method_reads() {
        use Method::*;
        let load = |learner: &str, training: &str| {
            let text = QUICKSTART.replace("[training]\n", &format!("[training]\n{training}\n"));
            // A table goes at the end, a key at the top of [learner].
            let text = if learner.starts_with('[') {
                format!("{text}\n{learner}\n")
            } else {
                // In place of the quickstart's own line for that key, if it has one.
                let key = format!("{} =", learner.split(" =").next().unwrap());
                let kept: Vec<&str> = text.lines().filter(|l| learner.is_empty() || !l.starts_with(&key)).collect();
                kept.join("\n").replace("[learner]\n", &format!("[learner]\n{learner}\n"))
            };
            Loaded::from_text(&text, Path::new("q.toml")).unwrap()
        };
        let base = load("", "");
        let hashes = |l: &Loaded| ALL_METHODS.map(|m| (m, l.cell_hash(m, None).unwrap()));
        // (method, same hash as base?) for a change of one setting.
        let same = |l: &Loaded| hashes(l).iter().zip(hashes(&base)).filter(|(a, b)| a.1 == b.1).map(|(a, _)| a.0).collect::<Vec<_>>();
        let methods = |v: Vec<Method>| {
            let mut v = v;
            v.sort();
            v
        };
        assert_eq!(methods(same(&load("cql_alpha = 5.0", ""))), methods(vec![BcAll, BcOracle, Sac]));
        assert_eq!(methods(same(&load("[learner.policy_lr_decay]\nfrom = 500\nto = 1000\nfinal_lr = 1e-5", ""))), methods(vec![BcAll, BcOracle]));
        assert_eq!(methods(same(&load("[learner.recycle_dormant]\nevery = 100\nthreshold = 0.1", ""))), methods(vec![BcAll, BcOracle]));
        assert_eq!(methods(same(&load("[learner.policy_average]\ndecay = 0.999\nfrom = 500", ""))), methods(vec![BcAll, BcOracle]));
        assert_eq!(methods(same(&load("[learner.advantage_bc]\nweight = 1.0\ntemperature = 1.0", ""))), methods(vec![BcAll, BcOracle, Sac]));
        assert_eq!(methods(same(&load("reward_scale = 6.0", ""))), methods(vec![BcAll, BcOracle]));
        assert_eq!(methods(same(&load("bc_entropy_weight = 0.1", ""))), methods(vec![Cog, NoPrior, Sac]));
        assert_eq!(methods(same(&load("bc_warmstart_steps = 100", ""))), methods(vec![BcInit, BcAll, BcOracle, Sac]));
        assert_eq!(same(&load("policy_lr = 3e-4", "")), vec![]);
        assert_eq!(same(&load("hidden = [64, 64]", "")), vec![]);
        assert_eq!(same(&load("actor_layer_norm = \"plain\"", "")), vec![]);
        assert_eq!(same(&load("actor_leaky_relu = true", "")), vec![]);
        assert_eq!(same(&load("relative_inputs = true", "")), vec![]);
        assert_eq!(methods(same(&load("", "bc_init_steps = 700"))), methods(vec![Cog, NoPrior, BcAll, BcOracle, Sac]));
        assert_eq!(methods(same(&load("", "task_share = 0.5"))), methods(vec![NoPrior, BcInit]));
        // The quickstart sets CQL's keys and the warm start, so only the CQL methods but
        // BC-init read all of it; a config with no learner keys gives every method its hash.
        let plain = Loaded::from_text(&QUICKSTART[..QUICKSTART.find("\n[learner]\n").unwrap()], Path::new("p.toml")).unwrap();
        for (m, h) in hashes(&plain) {
            assert_eq!(h, plain.settings_hash, "{m:?}");
            assert!(plain.admits(m, &h));
        }
        assert_eq!(base.cell_hash(Cog, None).unwrap(), base.settings_hash);
        assert_ne!(base.cell_hash(BcAll, None).unwrap(), base.settings_hash);
        // Records with the whole config's hash or the cell's are admitted; another cell's not.
        let bc = base.cell_hash(BcAll, None).unwrap();
        assert!(base.admits(BcAll, &base.settings_hash) && base.admits(BcAll, &bc) && base.admits(BcOracle, &base.cell_hash(BcOracle, None).unwrap()));
        assert!(!base.admits(Cog, &bc));
        // `--extend`: the hash with other gradient steps, for either kind of record.
        let short = load("", "").cell_hash(BcAll, Some(700)).unwrap();
        assert!(base.admits_with_steps(BcAll, &short, 700) && !base.admits_with_steps(BcAll, &short, 800));
        assert!(base.admits_with_steps(BcAll, &base.settings_hash_with_steps(700).unwrap(), 700));
        // A record of the whole config without the decay, from before cells had their own
        // hashes, is BC all's and BC oracle's with it too, not the RL methods'.
        let decayed = load("[learner.policy_lr_decay]\nfrom = 500\nto = 1000\nfinal_lr = 1e-5", "");
        let kept: Vec<Method> = ALL_METHODS.into_iter().filter(|&m| decayed.admits(m, &base.settings_hash)).collect();
        assert_eq!(methods(kept), methods(vec![BcAll, BcOracle]));
        let alpha = load("cql_alpha = 5.0", "");
        assert!(!alpha.admits(BcAll, &base.settings_hash), "only the absent tables: this record's α was another");
        // The view a cell trains from reads the same.
        let view = base.for_method(BcAll).unwrap();
        assert_eq!((view.config.learner.cql_alpha, view.config.learner.hidden.clone(), &view.settings_hash), (None, Some(vec![256, 256]), &bc));
    }
}
