//! The experiment runner: datasets collected once and shared, the (method, seed) grid trained in
//! parallel cells (one torch thread each) with periodic evaluation and checkpoints, a final
//! evaluation from every initial condition, rollouts of the final policies, and the report.
//!
//! Re-running the same command resumes: finished cells are skipped, unfinished ones continue
//! from their last checkpoint. Every results file is written under a temporary name and renamed.

use super::buffers;
use super::config::{Loaded, Method};
use super::report::{write_report, ReportExtras};
use super::results::{CellResult, DiagPoint, EvalPoint, FinalEval, Results};
use crate::data::collect::{collect, default_policies, episode_seed, CollectSpec};
use crate::data::{DataKind, Dataset, PolicyShare, Span};
use crate::env::{Action, Environment, ObsMode, Observation};
use crate::learn::actor_critic::ActorCritic;
use crate::learn::{Bc, BcConfig, Cql, CqlConfig, NetConfig, Sac, SacConfig, Sampler};
use crate::learn::nets::ObsNorm;
use crate::rollout::{copy_atomic, write_atomic, Actor, RolloutOptions};
use anyhow::{anyhow, bail, Context, Result};
use indicatif::{MultiProgress, ProgressBar, ProgressStyle};
use rand_chacha::ChaCha8Rng;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc::{self, RecvTimeoutError};
use std::sync::Mutex;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};
use tch::{Device, Tensor};

pub struct RunOptions {
    /// Remove everything in the output folder but its datasets first (datasets are named by
    /// what determines their contents and are deterministic: collecting again gives the same
    /// bytes).
    pub fresh: bool,
    /// Continue cells trained for fewer `training.gradient_steps` with otherwise these settings
    /// from their last checkpoint, instead of refusing them. The learners do not see the step
    /// count, so on CPU this gives what training the longer config from scratch gives.
    pub extend: bool,
    pub progress: bool,
    /// Runs whose finished cells and datasets this run takes instead of computing them again
    /// (`reuse`): the first folder holding a cell wins.
    pub reuse: Vec<PathBuf>,
    /// The command line, for summary.md.
    pub command_line: String,
}

/// Where a dataset lives: the configured path, or a name in the output folder derived from
/// everything that determines its contents.
fn dataset_path(loaded: &Loaded, kind: DataKind, out: &Path) -> PathBuf {
    let c = &loaded.config;
    let d = c.data.of(kind);
    if let Some(p) = &d.path {
        return p.clone();
    }
    let mut key = format!(
        "{:?}|{:?}|{:?}|{}|{}|{:?}|{:?}|{}|v{}|s{}",
        c.task,
        c.obs,
        kind,
        d.transitions,
        d.seed,
        d.policies,
        d.starts,
        loaded.episode_len(),
        crate::data::FORMAT_VERSION,
        crate::scripted::scripts_version(c.task)
    );
    if let Some(r) = d.reversal {
        key.push_str(&format!("|reversal {r}"));
    }
    if let Some(p) = d.push_drop {
        key.push_str(&format!("|push_drop {p}"));
    }
    if let Some(sd) = d.gripper_noise {
        key.push_str(&format!("|gripper_noise {sd}"));
    }
    if let Some(sd) = d.descent_aim {
        key.push_str(&format!("|descent_aim {sd}"));
    }
    if let Some(sd) = d.motion_noise {
        key.push_str(&format!("|motion_noise {sd}"));
    }
    if let Some(j) = d.target_jitter {
        key.push_str(&format!("|target_jitter {j:?}"));
    }
    // "still" is what datasets without the key hold: the same bytes, so the same file.
    if let Some(h) = d.hold.filter(|&h| h != crate::scripted::Hold::Still) {
        key.push_str(&format!("|hold {}", h.name()));
    }
    let tag = if kind == DataKind::Prior { "prior" } else { "task" };
    out.join("data").join(format!("{tag}-{:012x}.npz", super::config::fnv1a64(key.as_bytes()) & 0xffff_ffff_ffff))
}

/// Opens the dataset, collecting it first if it does not exist yet.
fn ensure_dataset(loaded: &Loaded, kind: DataKind, out: &Path, progress: bool) -> Result<Dataset> {
    let c = &loaded.config;
    let d = c.data.of(kind);
    let path = dataset_path(loaded, kind, out);
    if d.path.is_none() && !path.exists() {
        let policies = match &d.policies {
            Some(p) => p.iter().map(|(name, &weight)| PolicyShare { name: name.clone(), weight }).collect(),
            None => default_policies(c.task, kind),
        };
        let spec = CollectSpec {
            task: c.task,
            kind,
            obs: c.obs,
            transitions: d.transitions,
            seed: d.seed,
            policies,
            starts: d.starts,
            episode_len: loaded.episode_len(),
            workers: c.data.workers.unwrap_or_else(|| loaded.workers()),
            options: crate::scripted::Options { reversal: d.reversal.unwrap_or(crate::scripted::REVERSAL), hold: d.hold.unwrap_or_default(), push_drop: d.push_drop.unwrap_or(0.0), gripper_noise: d.gripper_noise, descent_aim: d.descent_aim, motion_noise: d.motion_noise },
            target_jitter: d.target_jitter,
        };
        let r = collect(&spec, &path, progress)?;
        eprintln!(
            "collected {}: {} episodes, {} transitions in {:.0} s ({:.0} transitions/s)",
            r.path.display(),
            r.episodes,
            r.transitions,
            r.seconds,
            r.transitions_per_second()
        );
    }
    let ds = Dataset::open(&path)?;
    let key = if kind == DataKind::Prior { "data.prior" } else { "data.task" };
    if ds.meta.task != c.task.name() || ds.meta.obs_mode != c.obs.name() {
        bail!("{}: {key}: a {} {} dataset, the experiment is {} {}", path.display(), ds.meta.task, ds.meta.obs_mode, c.task.name(), c.obs.name());
    }
    if ds.meta.episode_len != loaded.episode_len() {
        bail!("{}: {key}: episodes of {} steps, the experiment uses {}", path.display(), ds.meta.episode_len, loaded.episode_len());
    }
    Ok(ds)
}

/// A learner of any kind, as the runner drives it.
enum Learner {
    Ac(ActorCritic),
    Bc(Bc),
}

impl Learner {
    fn step(&mut self, buf: &mut dyn Sampler) -> Result<Vec<(&'static str, f64)>> {
        Ok(match self {
            Learner::Ac(l) => {
                let s = l.train_step(buf)?;
                let mut v = vec![("q_data", s.q_data), ("bellman", s.bellman), ("policy_loss", s.policy_loss), ("alpha", s.alpha), ("log_pi", s.log_pi), ("actor_units", s.actor_units)];
                if let Some(q) = s.q_policy {
                    v.push(("q_policy", q));
                }
                if let Some(w) = s.adv_weight {
                    v.push(("adv_weight", w));
                }
                if let Some(n) = s.recycled {
                    v.push(("actor_recycled", n));
                }
                if l.settings.cql_alpha.is_some() {
                    v.push(("cql_term", s.cql));
                }
                v
            }
            Learner::Bc(l) => {
                let s = l.train_step(buf)?;
                vec![("bc_loss", s.loss), ("log_likelihood", s.log_likelihood), ("actor_units", s.actor_units)]
            }
        })
    }
    fn act(&self, obs: &Tensor) -> Tensor {
        match self {
            Learner::Ac(l) => l.act_deterministic(obs),
            Learner::Bc(l) => l.act_deterministic(obs),
        }
    }
    fn steps(&self) -> u64 {
        match self {
            Learner::Ac(l) => l.step,
            Learner::Bc(l) => l.step,
        }
    }
    fn save_checkpoint(&self, p: &Path) -> Result<()> {
        match self {
            Learner::Ac(l) => l.save_checkpoint(p),
            Learner::Bc(l) => l.save_checkpoint(p),
        }
    }
    fn load_checkpoint(&mut self, p: &Path) -> Result<()> {
        match self {
            Learner::Ac(l) => l.load_checkpoint(p),
            Learner::Bc(l) => l.load_checkpoint(p),
        }
    }
    fn save_policy(&self, p: &Path) -> Result<()> {
        match self {
            Learner::Ac(l) => l.save_policy(p),
            Learner::Bc(l) => l.save_policy(p),
        }
    }
}

/// What a method's state networks read besides the observation: its standardisation's
/// statistics (over the observation and the differences after it) and the differences.
struct StateInputs {
    stats: Option<ObsNorm>,
    relative: Vec<[usize; 2]>,
}

/// With `[learner] relative_inputs`, the end-effector's position minus each object's, one pair of
/// observation dimensions per coordinate: every `P_x`, `P_y`, `P_z` of the layout but `ee_…`.
fn relative_pairs(loaded: &Loaded, layout: &[String]) -> Vec<[usize; 2]> {
    if loaded.config.learner.relative_inputs != Some(true) {
        return Vec::new();
    }
    let at = |n: &str| layout.iter().position(|l| l == n);
    let mut pairs = Vec::new();
    for name in layout {
        let Some(p) = name.strip_suffix("_x").filter(|&p| p != "ee") else { continue };
        if let (Some(ox), Some(oy), Some(oz), Some(ex), Some(ey), Some(ez)) =
            (at(name), at(&format!("{p}_y")), at(&format!("{p}_z")), at("ee_x"), at("ee_y"), at("ee_z"))
        {
            pairs.extend([[ex, ox], [ey, oy], [ez, oz]]);
        }
    }
    pairs
}

fn net_config(loaded: &Loaded, obs_dim: usize, inputs: &StateInputs) -> NetConfig {
    let l = &loaded.config.learner;
    match loaded.config.obs {
        ObsMode::Pixels => NetConfig::Pixels { augment: l.augment.unwrap_or(true), crop_pad: 4 },
        ObsMode::State => NetConfig::State {
            obs_dim: obs_dim as i64,
            hidden: l.hidden.clone().unwrap_or_else(crate::learn::nets::mlp_default),
            norm: if l.normalize_obs.unwrap_or(true) { inputs.stats.clone() } else { None },
            actor_layer_norm: l.actor_layer_norm,
            actor_leaky_relu: l.actor_leaky_relu.unwrap_or(false),
            relative: inputs.relative.clone(),
        },
    }
}

/// Observation statistics of every state observation in the datasets a method trains on (the
/// task data alone for "no prior data"), the same for all its phases (BC-init hands its policy on).
fn obs_stats(loaded: &Loaded, method: Method, prior: &Dataset, task: &Dataset) -> StateInputs {
    if task.meta.pixels() {
        return StateInputs { stats: None, relative: Vec::new() };
    }
    let relative = relative_pairs(loaded, &task.meta.observation_layout);
    let d = task.meta.state_dim();
    let sets: Vec<&Dataset> = if method == Method::NoPrior { vec![task] } else { vec![prior, task] };
    let stats = ObsNorm::from_rows_with(d, &relative, sets.into_iter().flat_map(|ds| ds.states.chunks_exact(d)));
    StateInputs { stats: Some(stats), relative }
}

/// Builds the learner of one phase of a method.
fn make_learner(loaded: &Loaded, method: Method, phase: usize, seed: u64, obs_dim: usize, stats: &StateInputs) -> Result<Learner> {
    let l = &loaded.config.learner;
    let net = net_config(loaded, obs_dim, stats);
    let device = loaded.config.device;
    let bc = |seed: u64| -> Result<Learner> {
        let mut c = BcConfig { net: net.clone(), device, seed, ..BcConfig::default() };
        if let Some(v) = l.batch_size {
            c.batch_size = v;
        }
        if let Some(v) = l.policy_lr {
            c.policy_lr = v;
        }
        if let Some(v) = l.bc_entropy_weight {
            c.entropy_weight = v;
        }
        Ok(Learner::Bc(Bc::new(&c)?))
    };
    macro_rules! ac_overrides {
        ($c:expr) => {{
            if let Some(v) = l.batch_size {
                $c.batch_size = v;
            }
            if let Some(v) = l.discount {
                $c.discount = v;
            }
            if let Some(v) = l.tau {
                $c.tau = v;
            }
            if let Some(v) = l.q_lr {
                $c.q_lr = v;
            }
            if let Some(v) = l.policy_lr {
                $c.policy_lr = v;
            }
            if l.target_entropy.is_some() {
                $c.target_entropy = l.target_entropy;
            }
            if l.bound_targets == Some(true) {
                $c.target_bounds = Some(loaded.return_range($c.discount));
            }
            $c.policy_lr_decay = l.policy_lr_decay;
            $c.recycle_dormant = l.recycle_dormant;
            $c.policy_average = l.policy_average;
        }};
    }
    match (method, phase) {
        (Method::BcAll | Method::BcOracle, _) | (Method::BcInit, 0) => bc(seed),
        (Method::Sac, _) => {
            let mut c = SacConfig { net, device, seed, ..SacConfig::default() };
            ac_overrides!(c);
            Ok(Learner::Ac(Sac::new(&c)?.0))
        }
        (Method::Cog | Method::NoPrior | Method::BcInit, _) => {
            let mut c = CqlConfig { net, device, seed, ..CqlConfig::default() };
            ac_overrides!(c);
            if let Some(v) = l.cql_alpha {
                c.cql_alpha = v;
            }
            if let Some(v) = l.bc_warmstart_steps {
                c.bc_warmstart_steps = v;
            }
            c.advantage_bc = l.advantage_bc;
            if method == Method::BcInit {
                // The policy is already behaviour-cloned on the prior data.
                c.bc_warmstart_steps = 0;
            }
            Ok(Learner::Ac(Cql::new(&c)?.0))
        }
    }
}

fn obs_tensor(obs: &Observation, device: Device) -> Tensor {
    if obs.image.is_empty() {
        Tensor::from_slice(&obs.state).view([1, obs.state.len() as i64]).to_device(device)
    } else {
        Tensor::from_slice(&obs.image).view([1, 48, 48, 3]).to_device(device)
    }
}

fn tensor_action(t: &Tensor) -> Result<Action> {
    let v = Vec::<f32>::try_from(&t.to_device(Device::Cpu).to_kind(tch::Kind::Float).view([-1]))?;
    <[f32; 8]>::try_from(v.as_slice()).map_err(|_| anyhow!("the policy gave {} action dimensions, not 8", v.len()))
}

/// The seed [`evaluate`] gets for a cell's final evaluation from its `ci`-th initial condition
/// (also where `q-profile --rollouts` starts its episodes, so that they are that evaluation's first).
fn final_eval_seed(cell_seed: u64, ci: usize) -> u64 {
    episode_seed(1_000_003 + cell_seed, ci as u64)
}

/// Runs `episodes` episodes from `condition` and counts those solved at their last step.
pub fn evaluate(env: &mut Environment, act: &mut dyn FnMut(&Observation) -> Result<Action>, condition: &str, episodes: usize, seed: u64) -> Result<usize> {
    let mut successes = 0;
    for k in 0..episodes {
        let mut obs = env.reset(condition, episode_seed(seed, k as u64))?;
        let mut last = false;
        for _ in 0..env.episode_len() {
            let a = act(&obs)?;
            let s = env.step(&a)?;
            last = s.success;
            obs = s.observation;
        }
        successes += last as usize;
    }
    Ok(successes)
}

/// A saved policy (`policy.pt`) as a rollout actor and evaluation policy: its mode, tanh(mean),
/// when `deterministic` (the runner's evaluation, as the original's `MakeDeterministic`), else a
/// sample of its tanh-Gaussian from the policy's seeded stream ([`crate::learn::Policy::reseed`]).
pub struct LearnedActor {
    pub policy: crate::learn::Policy,
    pub deterministic: bool,
}

impl LearnedActor {
    pub fn deterministic(policy: crate::learn::Policy) -> Self {
        LearnedActor { policy, deterministic: true }
    }
}

impl Actor for LearnedActor {
    fn reset(&mut self, _: &Environment, _: &mut ChaCha8Rng) -> Result<()> {
        Ok(())
    }
    fn act(&mut self, _: &Environment, obs: &Observation, _: &mut ChaCha8Rng) -> Result<Action> {
        act_policy(&mut self.policy, obs, self.deterministic)
    }
}

/// A loaded policy's action: tanh of the mean when `deterministic`, else a sample.
pub fn act_policy(p: &mut crate::learn::Policy, obs: &Observation, deterministic: bool) -> Result<Action> {
    if obs.image.is_empty() {
        p.act(crate::learn::Obs::State(&obs.state), deterministic)
    } else {
        p.act(crate::learn::Obs::Pixels(&obs.image), deterministic)
    }
}

/// What a cell's folder holds between runs.
#[derive(serde::Serialize, serde::Deserialize)]
struct Progress {
    /// `Loaded::cell_hash` of the config that computed it (records before session 34: its
    /// `Loaded::settings_hash`; older still: `Loaded::hash`).
    config_hash: String,
    /// 0, or 1 for the CQL phase of bc_init.
    phase: usize,
    /// Learner step of the checkpoint this progress belongs to.
    checkpoint_step: u64,
    /// `training.gradient_steps` of the run that wrote it (absent in records before session 32).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    gradient_steps: Option<u64>,
    result: CellResult,
}

impl Progress {
    /// The record at `path`, or None where there is none; an unreadable one is an error naming it.
    fn read(path: &Path) -> Result<Option<Progress>> {
        if !path.exists() {
            return Ok(None);
        }
        let pr = serde_json::from_slice(&std::fs::read(path)?).with_context(|| format!("{}: unreadable", path.display()))?;
        Ok(Some(pr))
    }
}

struct Cell {
    method: Method,
    seed: u64,
    dir: PathBuf,
}

impl Cell {
    /// Cell `method`, `seed` of the run writing to `out`: its folder is `out/cells/<name>`.
    fn new(out: &Path, method: Method, seed: u64) -> Cell {
        Cell { method, seed, dir: out.join("cells").join(format!("{}-s{seed}", method.name())) }
    }
    fn name(&self) -> String {
        format!("{}-s{}", self.method.name(), self.seed)
    }
    fn result_path(&self) -> PathBuf {
        self.dir.join("result.json")
    }
    /// The finished result, or None where the cell has still to train: no record, or, with
    /// `extend`, a record of a shorter run (see `shorter_run`).
    fn finished(&self, loaded: &Loaded, extend: bool) -> Result<Option<CellResult>> {
        let p = self.result_path();
        let Some(mut pr) = Progress::read(&p)? else {
            return Ok(None);
        };
        if self.admit(loaded, &pr, &p, extend)?.is_some() {
            return Ok(None);
        }
        let own = loaded.cell_hash(self.method, None)?;
        if pr.config_hash != own {
            // Written before records carried the cell's hash: stamp it, so that the cell can
            // be reused by other configs whose settings this method reads the same.
            pr.config_hash = own;
            write_atomic(&p, &serde_json::to_vec_pretty(&pr)?)?;
        }
        Ok(Some(pr.result))
    }

    /// Whether the record `pr` read from `path` may be used: `Ok(None)` where it was written with
    /// these settings, `Ok(Some(n))` where, with `extend`, it is a run of `n` steps to continue
    /// (see `shorter_run`); otherwise the refusal, naming `path`.
    fn admit(&self, loaded: &Loaded, pr: &Progress, path: &Path, extend: bool) -> Result<Option<u64>> {
        match self.shorter_run(loaded, pr) {
            Some(n) if extend => Ok(Some(n)),
            Some(n) => bail!(
                "{}: trained for {n} gradient steps with otherwise these settings (this config: {}); run with --extend to continue it from its last checkpoint, with --fresh to start over, or change `output`",
                path.display(),
                loaded.config.training.gradient_steps
            ),
            None => check_settings(loaded, self.method, pr, path, OWN_CELL_ADVICE).map(|()| None),
        }
    }

    /// `Some(n)` where `pr` was written by a run of this cell with these settings but
    /// `training.gradient_steps = n`, fewer than this config's: what `--extend` continues. The
    /// step count comes from the record, or for records older than that field from the finished
    /// record it belongs to. BC-init's first phase must not move with it, so it extends only
    /// where `training.bc_init_steps` is set.
    fn shorter_run(&self, loaded: &Loaded, pr: &Progress) -> Option<u64> {
        let t = &loaded.config.training;
        if loaded.admits(self.method, &pr.config_hash) {
            return None;
        }
        let first_phase = if self.method == Method::BcInit { t.bc_init_steps? } else { 0 };
        let from_finished = |r: &Progress| (!r.result.final_eval.is_empty()).then(|| r.result.steps.checked_sub(first_phase)).flatten();
        let n = pr.gradient_steps.or_else(|| from_finished(pr)).or_else(|| {
            let r: Progress = serde_json::from_slice(&std::fs::read(self.result_path()).ok()?).ok()?;
            (r.config_hash == pr.config_hash).then(|| r.gradient_steps.or_else(|| from_finished(&r))).flatten()
        })?;
        (n < t.gradient_steps && loaded.admits_with_steps(self.method, &pr.config_hash, n)).then_some(n)
    }
}

/// What a run would do with each cell of `loaded`'s output folder, reading and writing nothing
/// else: one line per cell (`cog-s0: finished`, `sac-s1: resumes from step 35000`,
/// `no_prior-s2: new`, ...), or the refusal the run would stop with. For `run-experiment --check`.
pub fn plan(loaded: &Loaded, extend: bool, from: &[PathBuf]) -> Result<Vec<String>> {
    let out = loaded.output_dir();
    let cfg = &loaded.config;
    let mut lines = Vec::new();
    let reused: BTreeMap<String, PathBuf> = reuse_plan(loaded, from)?.into_iter().map(|(cell, src)| (cell.name(), src)).collect();
    for &m in &cfg.methods {
        for &seed in &cfg.seeds {
            let cell = Cell::new(&out, m, seed);
            let (result, progress) = (cell.result_path(), cell.dir.join("progress.json"));
            let what = if let Some(src) = reused.get(&cell.name()) {
                format!("finished in {}; reused", src.display())
            } else if let Some(pr) = Progress::read(&result)? {
                match cell.admit(loaded, &pr, &result, extend)? {
                    None => "finished".to_string(),
                    Some(n) => format!("trained for {n} steps; extends to {} from its last checkpoint", cfg.training.gradient_steps),
                }
            } else if let Some(pr) = Progress::read(&progress)? {
                let from = pr.result.steps;
                match cell.admit(loaded, &pr, &progress, extend)? {
                    None => format!("resumes from step {from}"),
                    Some(n) => format!("a run of {n} steps; extends from step {from}"),
                }
            } else {
                "new".to_string()
            };
            lines.push(format!("{}: {what}", cell.name()));
        }
    }
    Ok(lines)
}

/// What to do about a refused record of the output folder's own cells.
const OWN_CELL_ADVICE: &str = "a config may add or drop methods and seeds, not change what a cell computes; run with --fresh or change `output`";

/// Refuses a cell record computed with other settings (see `Loaded::admits`), saying `advice`.
fn check_settings(loaded: &Loaded, method: Method, pr: &Progress, path: &Path, advice: &str) -> Result<()> {
    if loaded.admits(method, &pr.config_hash) {
        return Ok(());
    }
    bail!(
        "{}: trained with other settings or by a build with other scripts (hash {}, this config's {}): {advice}",
        path.display(),
        pr.config_hash,
        loaded.cell_hash(method, None)?
    )
}

/// The cells of `loaded`'s output folder to take from the finished cells of the run folders
/// `from`, each with the folder of the cell it is taken from (the first holding it wins). Cells
/// the output folder holds, finished or under way, are not taken. A finished cell computed with
/// other settings is refused, naming its file: reusing a run is asking for its settings to be
/// these, as a config may add or drop methods and seeds but not change what a cell computes.
fn reuse_plan(loaded: &Loaded, from: &[PathBuf]) -> Result<Vec<(Cell, PathBuf)>> {
    for dir in from {
        if !dir.join("cells").is_dir() {
            bail!("{}: not a run folder (no cells/ in it); give run-experiment's output folder of the run to reuse", dir.display());
        }
    }
    let out = loaded.output_dir();
    let cfg = &loaded.config;
    let mut plan = Vec::new();
    for &m in &cfg.methods {
        for &seed in &cfg.seeds {
            let cell = Cell::new(&out, m, seed);
            if cell.result_path().exists() || cell.dir.join("progress.json").exists() {
                continue;
            }
            for dir in from {
                let theirs = Cell::new(dir, m, seed);
                let path = theirs.result_path();
                if let Some(pr) = Progress::read(&path)? {
                    let advice = format!("--reuse takes only the cells this config would compute; leave {} out", dir.display());
                    check_settings(loaded, m, &pr, &path, &advice)?;
                    if !theirs.dir.join("policy.pt").exists() {
                        bail!("{}: the cell's record has no policy.pt beside it; it cannot be reused", path.display());
                    }
                    plan.push((cell, theirs.dir));
                    break;
                }
            }
        }
    }
    Ok(plan)
}

/// Takes into the output folder what `reuse_plan` found: each cell's `policy.pt`, then its
/// `result.json` (the record that makes it finished, so an interrupted copy leaves a cell that
/// is simply new), each written under a temporary name and renamed; and each dataset the run
/// would collect that one of the folders holds under the same name (the name is derived from
/// everything that determines its contents). Returns one line per thing taken.
fn reuse(loaded: &Loaded, from: &[PathBuf]) -> Result<Vec<String>> {
    let mut lines = Vec::new();
    for (cell, src) in reuse_plan(loaded, from)? {
        std::fs::create_dir_all(&cell.dir).with_context(|| format!("{}: cannot create", cell.dir.display()))?;
        for file in ["policy.pt", "result.json"] {
            copy_atomic(&src.join(file), &cell.dir.join(file))?;
        }
        lines.push(format!("{}: reused from {}", cell.name(), src.display()));
    }
    let out = loaded.output_dir();
    for kind in [DataKind::Prior, DataKind::Task] {
        let d = loaded.config.data.of(kind);
        let path = dataset_path(loaded, kind, &out);
        if d.path.is_some() || path.exists() {
            continue;
        }
        let Some(name) = path.file_name() else { continue };
        if let Some(src) = from.iter().map(|dir| dir.join("data").join(name)).find(|p| p.exists()) {
            std::fs::create_dir_all(path.parent().unwrap_or(&out))?;
            copy_atomic(&src, &path)?;
            lines.push(format!("{}: reused from {}", path.display(), src.display()));
        }
    }
    Ok(lines)
}

/// Kill switch for the resume test: exit abruptly after this many checkpoints in this process.
fn kill_after() -> Option<usize> {
    std::env::var("COG_TEST_KILL_AFTER_CHECKPOINTS").ok().and_then(|v| v.parse().ok())
}
static CHECKPOINTS: AtomicUsize = AtomicUsize::new(0);

struct Shared<'a> {
    loaded: &'a Loaded,
    prior: &'a Dataset,
    task: &'a Dataset,
    conditions: Vec<String>,
    bars: &'a MultiProgress,
    show: bool,
    extend: bool,
}

fn run_cell(sh: &Shared, cell: &Cell) -> Result<CellResult> {
    // The cell trains from what its method reads of the config, and its records carry that
    // view's hash (`Loaded::for_method`); records are admitted by the whole config.
    let view = sh.loaded.for_method(cell.method)?;
    let loaded = &view;
    let cfg = &loaded.config;
    std::fs::create_dir_all(&cell.dir)?;
    let progress_path = cell.dir.join("progress.json");
    let obs_dim = sh.task.meta.state_dim();
    let stats = obs_stats(loaded, cell.method, sh.prior, sh.task);
    let (mut buf_a, mut buf_b) = buffers::for_method(cell.method, sh.prior, sh.task, loaded.spans(), loaded.reward_map(), loaded.task_share(cell.method))?;
    let phases: Vec<u64> = if cell.method == Method::BcInit {
        vec![loaded.bc_init_steps(), cfg.training.gradient_steps]
    } else {
        vec![cfg.training.gradient_steps]
    };
    let total: u64 = phases.iter().sum();
    let mut result = CellResult {
        method: cell.method.name().into(),
        seed: cell.seed,
        steps: 0,
        wall_seconds: 0.0,
        curve: vec![],
        diagnostics: vec![],
        final_eval: BTreeMap::new(),
    };
    let mut phase = 0usize;
    let mut learner = make_learner(loaded, cell.method, 0, cell.seed, obs_dim, &stats)?;
    // Resume from the last checkpoint, if its progress record agrees with it.
    if let Some(pr) = Progress::read(&progress_path)? {
        let shorter = cell.admit(sh.loaded, &pr, &progress_path, sh.extend)?;
        let ck = cell.dir.join(format!("phase{}.ckpt", pr.phase));
        learner = make_learner(loaded, cell.method, pr.phase, cell.seed, obs_dim, &stats)?;
        if ck.exists() && learner.load_checkpoint(&ck).is_ok() && learner.steps() == pr.checkpoint_step {
            phase = pr.phase;
            result = pr.result;
            match shorter {
                Some(n) => say(sh.bars, sh.show, &format!("{}: extending its run of {n} steps from its checkpoint at step {}", cell.name(), result.steps)),
                None => say(sh.bars, sh.show, &format!("{}: resuming from its checkpoint at step {}", cell.name(), result.steps)),
            }
        } else {
            say(sh.bars, sh.show, &format!("{}: checkpoint and progress disagree; starting the cell again", cell.name()));
            phase = 0;
            learner = make_learner(loaded, cell.method, 0, cell.seed, obs_dim, &stats)?;
        }
    }
    let bar = if sh.show { sh.bars.add(ProgressBar::new(total)) } else { ProgressBar::hidden() };
    bar.set_style(ProgressStyle::with_template("  {prefix:<14} [{bar:24}] {pos:>7}/{len} {per_sec:>10} eta {eta:<5} {msg}").unwrap().progress_chars("=> "));
    bar.set_prefix(cell.name());
    bar.set_position(result.steps);
    let mut env = Environment::new(cfg.task, cfg.obs)?;
    env.set_episode_len(loaded.episode_len());
    let device = cfg.device.resolve()?;
    let mut started = Instant::now();
    let mut last_eval = (result.steps, Instant::now());
    let ck_every = loaded.checkpoint_every();
    let mut sums: BTreeMap<&'static str, (f64, u64)> = BTreeMap::new();
    while phase < phases.len() {
        let buf: &mut dyn Sampler = if phase == 0 { buf_a.as_mut() } else { buf_b.as_mut().unwrap().as_mut() };
        while learner.steps() < phases[phase] {
            for (k, v) in learner.step(buf)? {
                let e = sums.entry(k).or_insert((0.0, 0));
                e.0 += v;
                e.1 += 1;
            }
            result.steps += 1;
            bar.inc(1);
            let s = result.steps;
            if s % cfg.eval.every == 0 || s == total {
                let values = std::mem::take(&mut sums).into_iter().map(|(k, (a, n))| (k.to_string(), a / n.max(1) as f64)).collect();
                result.diagnostics.push(DiagPoint { step: s, values });
                let mut success = BTreeMap::new();
                for (ci, c) in sh.conditions.iter().enumerate() {
                    let mut act = |o: &Observation| tensor_action(&learner.act(&obs_tensor(o, device)));
                    let seed = episode_seed(cell.seed ^ 0x5eed_0000, s * 16 + ci as u64);
                    let k = evaluate(&mut env, &mut act, c, cfg.eval.episodes, seed)?;
                    success.insert(c.clone(), k as f64 / cfg.eval.episodes as f64);
                }
                let msg: Vec<String> = success.iter().map(|(c, r)| format!("{}={r:.2}", short(c))).collect();
                bar.set_message(msg.join(" "));
                if !sh.show {
                    // No terminal (a log file, nohup): one line per evaluation instead of the bar.
                    let d = &result.diagnostics[result.diagnostics.len() - 1].values;
                    let q: Vec<String> = ["q_data", "q_policy", "bellman"].iter().filter_map(|k| d.get(*k).map(|v| format!("{k} {v:.1}"))).collect();
                    let rate = (s - last_eval.0) as f64 / last_eval.1.elapsed().as_secs_f64().max(1e-9);
                    last_eval = (s, Instant::now());
                    say(sh.bars, false, &format!("{} step {s}/{total} ({rate:.1} steps/s since the last): {} | {}", cell.name(), msg.join(" "), q.join(", ")));
                }
                result.curve.push(EvalPoint { step: s, success, episodes: cfg.eval.episodes });
            }
            if s % ck_every == 0 && s < total {
                result.wall_seconds += started.elapsed().as_secs_f64();
                started = Instant::now();
                learner.save_checkpoint(&cell.dir.join(format!("phase{phase}.ckpt")))?;
                if cfg.training.keep_checkpoints {
                    keep_checkpoint(&learner, &cell.dir, phase, s)?;
                }
                let pr = Progress { config_hash: loaded.settings_hash.clone(), phase, checkpoint_step: learner.steps(), gradient_steps: Some(cfg.training.gradient_steps), result: result.clone() };
                write_atomic(&progress_path, &serde_json::to_vec(&pr)?)?;
                let n = CHECKPOINTS.fetch_add(1, Ordering::SeqCst) + 1;
                if kill_after().is_some_and(|k| n >= k) {
                    eprintln!("COG_TEST_KILL_AFTER_CHECKPOINTS: exiting after {n} checkpoints");
                    std::process::exit(137);
                }
            }
        }
        if phase + 1 < phases.len() {
            // bc_init: the behaviour-cloned policy becomes the CQL learner's initial policy.
            let bc_policy = cell.dir.join("bc_policy.pt");
            learner.save_policy(&bc_policy)?;
            let mut next = make_learner(loaded, cell.method, phase + 1, cell.seed, obs_dim, &stats)?;
            if let Learner::Ac(l) = &mut next {
                l.init_policy_from(&bc_policy)?;
            }
            learner = next;
        }
        phase += 1;
    }
    bar.set_message("final evaluation");
    if cfg.training.keep_checkpoints {
        keep_checkpoint(&learner, &cell.dir, phases.len() - 1, result.steps)?;
    }
    let policy_path = cell.dir.join("policy.pt");
    learner.save_policy(&policy_path)?;
    for (ci, c) in sh.conditions.iter().enumerate() {
        let mut act = |o: &Observation| tensor_action(&learner.act(&obs_tensor(o, device)));
        let seed = final_eval_seed(cell.seed, ci);
        let k = evaluate(&mut env, &mut act, c, cfg.eval.final_trials, seed)?;
        result.final_eval.insert(c.clone(), FinalEval { trials: cfg.eval.final_trials, successes: k });
    }
    result.wall_seconds += started.elapsed().as_secs_f64();
    let pr = Progress { config_hash: loaded.settings_hash.clone(), phase, checkpoint_step: learner.steps(), gradient_steps: Some(cfg.training.gradient_steps), result: result.clone() };
    write_atomic(&cell.result_path(), &serde_json::to_vec_pretty(&pr)?)?;
    let fin: Vec<String> = result.final_eval.iter().map(|(c, f)| format!("{}={:.2}", short(c), f.rate())).collect();
    bar.finish_with_message(format!("done: {}", fin.join(" ")));
    Ok(result)
}

/// Where `training.keep_checkpoints` keeps a cell's learner of phase `phase` after `step` steps
/// (counted over all phases, as the curves count them).
pub fn kept_checkpoint_path(cell_dir: &Path, phase: usize, step: u64) -> PathBuf {
    kept_dir(cell_dir).join(format!("phase{phase}-step{step:06}.ckpt"))
}

/// The folder of a cell's kept checkpoints and policies.
fn kept_dir(cell_dir: &Path) -> PathBuf {
    cell_dir.join("checkpoints")
}

/// The steps of phase `phase`'s kept checkpoints in a cell folder, for an error message.
fn kept_steps(cell_dir: &Path, phase: usize) -> String {
    let prefix = format!("phase{phase}-step");
    let mut steps: Vec<u64> = std::fs::read_dir(kept_dir(cell_dir))
        .into_iter()
        .flatten()
        .flatten()
        .filter_map(|e| e.file_name().to_str()?.strip_prefix(&prefix)?.strip_suffix(".ckpt")?.parse().ok())
        .collect();
    steps.sort_unstable();
    if steps.is_empty() {
        return "none".into();
    }
    steps.iter().map(|n| n.to_string()).collect::<Vec<_>>().join(", ")
}

/// `training.keep_checkpoints`: the learner's checkpoint and its policy alone under
/// `cells/CELL/checkpoints/` (each written under a temporary name and renamed).
fn keep_checkpoint(learner: &Learner, cell_dir: &Path, phase: usize, step: u64) -> Result<()> {
    let dir = kept_dir(cell_dir);
    std::fs::create_dir_all(&dir).with_context(|| format!("{}: cannot create", dir.display()))?;
    learner.save_checkpoint(&kept_checkpoint_path(cell_dir, phase, step))?;
    learner.save_policy(&dir.join(format!("policy-step{step:06}.pt")))
}

/// A line for the user: above the progress bars when they are drawn, else on stderr.
fn say(bars: &MultiProgress, shown: bool, msg: &str) {
    if shown {
        let _ = bars.println(msg);
    } else {
        eprintln!("{msg}");
    }
}

fn short(c: &str) -> String {
    c.split('_').map(|w| &w[..w.len().min(4)]).collect::<Vec<_>>().join("_")
}

/// The package version and the commit this binary was built from (see `build.rs`).
fn code_version() -> String {
    match env!("COG_BUILD_COMMIT") {
        "" => format!("cog {}", env!("CARGO_PKG_VERSION")),
        c => format!("cog {} ({c})", env!("CARGO_PKG_VERSION")),
    }
}

/// The wall time of an experiment over every run that made it: the seconds `wall_seconds.txt`
/// holds from earlier runs plus this run's, rewritten every `period` while the run goes (and when
/// it ends, or returns an error), so that a run stopped midway keeps all but the last period.
struct WallClock {
    file: PathBuf,
    earlier: f64,
    start: Instant,
    stop_signal: Option<mpsc::Sender<()>>,
    ticker: Option<JoinHandle<()>>,
}

impl WallClock {
    fn start(file: PathBuf, period: Duration) -> WallClock {
        let earlier = std::fs::read_to_string(&file).ok().and_then(|t| t.trim().parse().ok()).unwrap_or(0.0);
        let start = Instant::now();
        let (stop, stopped) = mpsc::channel::<()>();
        let f = file.clone();
        let ticker = std::thread::spawn(move || {
            while let Err(RecvTimeoutError::Timeout) = stopped.recv_timeout(period) {
                let _ = write_wall(&f, earlier + start.elapsed().as_secs_f64());
            }
        });
        WallClock { file, earlier, start, stop_signal: Some(stop), ticker: Some(ticker) }
    }

    /// Stops the ticker and writes the total; returns it in seconds.
    fn finish(mut self) -> Result<f64> {
        self.stop()
    }

    fn stop(&mut self) -> Result<f64> {
        self.stop_signal.take();
        if let Some(t) = self.ticker.take() {
            let _ = t.join();
        }
        let total = self.earlier + self.start.elapsed().as_secs_f64();
        write_wall(&self.file, total)?;
        Ok(total)
    }
}

impl Drop for WallClock {
    fn drop(&mut self) {
        // Not yet stopped by `finish`: the run is returning an error.
        if self.ticker.is_some() {
            let _ = self.stop();
        }
    }
}

fn write_wall(file: &Path, seconds: f64) -> Result<()> {
    write_atomic(file, format!("{seconds:.1}\n").as_bytes())
}

/// Runs (or resumes) an experiment; returns the output folder.
pub fn run(loaded: &Loaded, opts: &RunOptions) -> Result<PathBuf> {
    let cfg = &loaded.config;
    let out = loaded.output_dir();
    if opts.fresh && out.is_dir() {
        for entry in std::fs::read_dir(&out)? {
            let p = entry?.path();
            if p.file_name().is_some_and(|n| n == "data") {
                continue;
            }
            let r = if p.is_dir() { std::fs::remove_dir_all(&p) } else { std::fs::remove_file(&p) };
            r.with_context(|| format!("{}: cannot remove", p.display()))?;
        }
    }
    std::fs::create_dir_all(&out).with_context(|| format!("{}: cannot create the output folder", out.display()))?;
    for line in reuse(loaded, &opts.reuse)? {
        eprintln!("{line}");
    }
    let cells: Vec<Cell> = cfg
        .methods
        .iter()
        .flat_map(|&m| cfg.seeds.iter().map(move |&s| (m, s)))
        .map(|(method, seed)| Cell::new(&out, method, seed))
        .collect();
    // Before the run writes its config or any data: a cell computed with other settings stops it
    // here (older records of these settings are only stamped, see `Cell::finished`).
    let mut done: BTreeMap<String, CellResult> = BTreeMap::new();
    let mut todo = Vec::new();
    for c in &cells {
        match c.finished(loaded, opts.extend)? {
            Some(r) => {
                done.insert(c.name(), r);
            }
            None => todo.push(c),
        }
    }
    write_atomic(&out.join("config.toml"), loaded.text.as_bytes())?;
    let wall = WallClock::start(out.join("wall_seconds.txt"), Duration::from_secs(30));
    crate::device::set_torch_threads(loaded.threads());
    let prior = ensure_dataset(loaded, DataKind::Prior, &out, opts.progress)?;
    let task = ensure_dataset(loaded, DataKind::Task, &out, opts.progress)?;
    let conditions = loaded.conditions();
    let bars = MultiProgress::new();
    if !opts.progress {
        bars.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    let overall = bars.add(ProgressBar::new(cells.len() as u64));
    overall.set_style(ProgressStyle::with_template("{prefix} [{bar:24}] {pos}/{len} cells  elapsed {elapsed}  eta {eta}").unwrap().progress_chars("=> "));
    overall.set_prefix(format!("{} ({} {}, {} workers)", cfg.name, cfg.task.name(), cfg.obs.name(), loaded.workers()));
    overall.inc(done.len() as u64);
    if !done.is_empty() {
        say(&bars, opts.progress, &format!("{} of {} cells already finished; skipping them", done.len(), cells.len()));
    }
    let mut methods: Vec<Method> = todo.iter().map(|c| c.method).collect();
    methods.dedup();
    for m in methods {
        say(&bars, opts.progress, &buffers::makeup(m, &prior, &task, loaded.spans(), loaded.task_share(m)));
    }
    let sh = Shared { loaded, prior: &prior, task: &task, conditions: conditions.clone(), bars: &bars, show: opts.progress, extend: opts.extend };
    let next = AtomicUsize::new(0);
    let finished = Mutex::new(Vec::new());
    let failure: Mutex<Option<anyhow::Error>> = Mutex::new(None);
    std::thread::scope(|s| {
        for _ in 0..loaded.workers().min(todo.len().max(1)) {
            s.spawn(|| {
                crate::learn::flush_denormals();
                // In each worker as well: OpenMP's thread count is a per-thread setting.
                crate::device::set_torch_threads(loaded.threads());
                loop {
                    if failure.lock().unwrap().is_some() {
                        break;
                    }
                    let i = next.fetch_add(1, Ordering::SeqCst);
                    let Some(cell) = todo.get(i) else { break };
                    match run_cell(&sh, cell) {
                        Ok(r) => {
                            finished.lock().unwrap().push((cell.name(), r));
                            overall.inc(1);
                        }
                        Err(e) => {
                            *failure.lock().unwrap() = Some(e.context(format!("cell {}", cell.name())));
                            break;
                        }
                    }
                }
            });
        }
    });
    if let Some(e) = failure.into_inner().unwrap() {
        return Err(e);
    }
    done.extend(finished.into_inner().unwrap());
    overall.finish();
    // Rollouts of each method's final policy (first seed), from every condition. `policy.txt`
    // names the cell that recorded them and its steps: a run of other seeds in this folder
    // leaves its own, and an extended cell's are of its shorter run's policy.
    let mut rollouts = Vec::new();
    if cfg.eval.rollouts > 0 {
        let mut env = Environment::new(cfg.task, cfg.obs)?;
        env.set_episode_len(loaded.episode_len());
        for &m in &cfg.methods {
            let first = Cell::new(&out, m, cfg.seeds[0]);
            let steps = done.get(&first.name()).map_or(0, |r| r.steps);
            let (cell, policy) = (format!("{} after {steps} steps", first.name()), first.dir.join("policy.pt"));
            for c in &conditions {
                let dir = out.join("rollouts").join(m.name()).join(c);
                let stamp = dir.join("policy.txt");
                let recorded = dir.join("episodes.csv").exists() && std::fs::read_to_string(&stamp).is_ok_and(|s| s.trim() == cell);
                if !recorded {
                    if dir.exists() {
                        std::fs::remove_dir_all(&dir).with_context(|| format!("{}: cannot replace", dir.display()))?;
                    }
                    let mut actor = LearnedActor::deterministic(crate::learn::Policy::load(&policy)?);
                    let o = RolloutOptions { condition: c.clone(), episodes: cfg.eval.rollouts, seed: 77, view_size: cfg.eval.rollout_size, frames: true };
                    crate::rollout::record(&mut env, &mut actor, &o, &dir)?;
                    write_atomic(&stamp, format!("{cell}\n").as_bytes())?;
                }
                rollouts.push((m.name().to_string(), c.clone(), PathBuf::from("rollouts").join(m.name()).join(c).join("episode_000/contact_sheet.png")));
            }
        }
    }
    let total_wall = wall.finish()?;
    let results = Results {
        name: cfg.name.clone(),
        task: cfg.task.name().into(),
        obs: cfg.obs.name().into(),
        methods: cfg.methods.iter().map(|m| m.name().to_string()).collect(),
        seeds: cfg.seeds.clone(),
        conditions,
        config_hash: loaded.hash.clone(),
        code_version: code_version(),
        machine: crate::bench::machine_description(),
        wall_seconds: total_wall,
        cells: cells.iter().filter_map(|c| done.get(&c.name()).cloned()).collect(),
    };
    let extras = ReportExtras {
        config_path: loaded.path.clone(),
        config_text: loaded.text.clone(),
        command_line: opts.command_line.clone(),
        rollouts,
    };
    write_report(&results, &out, &extras)?;
    Ok(out)
}

/// The learned Q-function of a run's RL cell along its datasets' episodes, for diagnosis (does
/// value reach the prior data's states?). Returns lines of text: for the prior and the task data,
/// split by whether the episode's script reached its goal, the mean min_j Q_j(s_t, a_t) of the
/// dataset actions at each step t of the scripts, and the mean of min_j Q_j(s_t, π(s_t)).
/// `rollouts` > 0 adds that many episodes of the checkpoint's own policy from each initial
/// condition, with Q along them ([`own_rollouts`]).
/// `step` reads the checkpoint `training.keep_checkpoints` kept after that many steps instead
/// of the cell's last periodic one.
pub fn q_profile(loaded: &Loaded, method: Method, seed: u64, skill: Option<&str>, rollouts: usize, step: Option<u64>) -> Result<String> {
    use std::fmt::Write;
    if !method.is_rl() {
        bail!("{}: not an RL method (no Q-function); choose cog, no_prior, bc_init or sac", method.name());
    }
    if loaded.config.obs != ObsMode::State {
        bail!("{}: q-profile reads state runs only (obs = \"state\")", loaded.path.display());
    }
    let out = loaded.output_dir();
    let cell = Cell::new(&out, method, seed);
    // BC-init's Q-function is its second phase's.
    let phase = if method == Method::BcInit { 1 } else { 0 };
    let ck = match step {
        None => cell.dir.join(format!("phase{phase}.ckpt")),
        Some(n) => kept_checkpoint_path(&cell.dir, phase, n),
    };
    // Before the datasets: a missing cell must not start a collection.
    if !ck.exists() {
        if step.is_some() {
            bail!("{}: no such kept checkpoint (kept: {}); `[training] keep_checkpoints = true` keeps them", ck.display(), kept_steps(&cell.dir, phase));
        }
        bail!("{}: no checkpoint (run the experiment first)", ck.display());
    }
    let (prior, task) = (ensure_dataset(loaded, DataKind::Prior, &out, false)?, ensure_dataset(loaded, DataKind::Task, &out, false)?);
    let skill_index = match skill {
        Some(name) => match prior.meta.policies.iter().position(|p| p.name == name) {
            Some(i) => Some(i),
            None => bail!(
                "--skill {name}: not a policy of the prior data (its policies: {})",
                prior.meta.policies.iter().map(|p| p.name.as_str()).collect::<Vec<_>>().join(", ")
            ),
        },
        None => None,
    };
    let view = loaded.for_method(method)?;
    let stats = obs_stats(&view, method, &prior, &task);
    let Learner::Ac(mut l) = make_learner(&view, method, phase, seed, task.meta.state_dim(), &stats)? else {
        bail!("{}: phase {phase} is not an RL phase", cell.name());
    };
    l.load_checkpoint(&ck)?;
    let mut s = String::new();
    writeln!(s, "{} at step {} ({}): mean over episodes of min Q(s_t, a_t) [data action] / min Q(s_t, pi(s_t)) [policy]", cell.name(), l.step, ck.display())?;
    writeln!(s, "{}", alive_units(&l, &[&prior, &task]))?;
    for (name, ds) in [("prior", &prior), ("task", &task)] {
        for ok in [true, false] {
            let eps: Vec<usize> = (0..ds.meta.episodes).filter(|&e| (ds.episode_success[e] != 0) == ok).collect();
            if eps.is_empty() {
                continue;
            }
            let t_max = eps.iter().map(|&e| ds.episode_span(e, Span::Script).len()).max().unwrap_or(0);
            let mut line = format!("{name} data, {} episodes whose script {}:", eps.len(), if ok { "succeeded" } else { "failed" });
            for t in (0..t_max).step_by(2) {
                let rows: Vec<usize> = eps.iter().map(|&e| ds.episode_span(e, Span::Script)).filter(|r| t < r.len()).map(|r| r.start + t).collect();
                let (o, a) = transitions(ds, &rows, l.device);
                let q_data = l.q_min(&o, &a).mean(tch::Kind::Float).double_value(&[]);
                let q_pi = l.q_min(&o, &l.act_deterministic(&o)).mean(tch::Kind::Float).double_value(&[]);
                let _ = write!(line, " t{t} {q_data:.1}/{q_pi:.1}");
            }
            writeln!(s, "{line}")?;
        }
    }
    // Per prior skill and initial condition: where the stitched chain has to go through.
    s.push_str(&skill_profile(&l, &prior)?);
    if let Some(p) = skill_index {
        s.push_str(&skill_steps(&l, &prior, p)?);
    }
    // Where stitching must pass: the task's first state, which the prior's skills end in.
    let starts: Vec<usize> = (0..task.meta.episodes).map(|e| task.episode_span(e, Span::Script).start).collect();
    let (o, a) = transitions(&task, &starts, l.device);
    let pi = l.act_deterministic(&o);
    writeln!(s, "task data's first states: mean data action {}, mean policy action {}", mean_action(&a)?, mean_action(&pi)?)?;
    // The drawer's prior never grasps the target: its grasps are in the task data.
    for (name, ds) in [("prior", &prior), ("task", &task)] {
        if let Some(section) = grasp_decisions(&l, ds, name)? {
            s.push_str(&section);
        }
    }
    if rollouts > 0 {
        s.push_str(&own_rollouts(&l, loaded, seed, rollouts)?);
    }
    Ok(s)
}

/// Episodes of the checkpoint's own deterministic policy (its mode, as the runner evaluates),
/// `n` from each initial condition, started as the cell's final evaluation starts its first `n`
/// trials: per episode, whether it ended solved, the first step at which each task event is
/// above 0.5, and min_j Q_j(s_t, π(s_t)) every second step. The policy and the critic come from
/// the same checkpoint, so this is the value the actor climbs along the states it reaches itself
/// (the data profiles above cover the states the scripts reached).
fn own_rollouts(l: &crate::learn::actor_critic::ActorCritic, loaded: &Loaded, seed: u64, n: usize) -> Result<String> {
    use std::fmt::Write;
    let mut env = Environment::new(loaded.config.task, loaded.config.obs)?;
    env.set_episode_len(loaded.episode_len());
    let names = env.event_names();
    let mut s = String::new();
    writeln!(s, "the checkpoint's own policy (its mode), {n} episodes per initial condition, started as the final evaluation's first trials: outcome, first step of each event, min Q(s_t, pi(s_t)) at t")?;
    for (ci, condition) in loaded.conditions().iter().enumerate() {
        let start_seed = final_eval_seed(seed, ci);
        for k in 0..n {
            let mut obs = env.reset(condition, episode_seed(start_seed, k as u64))?;
            let mut first: Vec<Option<usize>> = vec![None; names.len()];
            let mut qs = Vec::with_capacity(env.episode_len());
            let mut solved = false;
            for t in 0..env.episode_len() {
                let o = obs_tensor(&obs, l.device);
                let a = l.act_deterministic(&o);
                qs.push(l.q_min(&o, &a).double_value(&[0]));
                let step = env.step(&tensor_action(&a)?)?;
                for (f, v) in first.iter_mut().zip(&step.events) {
                    if f.is_none() && *v > 0.5 {
                        *f = Some(t);
                    }
                }
                solved = step.success;
                obs = step.observation;
            }
            let events: Vec<String> = names.iter().zip(&first).filter_map(|(name, f)| f.map(|t| format!("{name} from t{t}"))).collect();
            let events = if events.is_empty() { "no event".to_string() } else { events.join(", ") };
            let _ = write!(s, "{condition} episode {k} ({}; {events}):", if solved { "solved" } else { "not solved" });
            for (t, q) in qs.iter().enumerate().step_by(2) {
                let _ = write!(s, " t{t} {q:.1}");
            }
            s.push('\n');
        }
    }
    Ok(s)
}

/// The prior's successful episodes per skill and initial condition: mean min Q of the data's and
/// the policy's action at five points of each episode (its first step, a quarter, half and three
/// quarters of the way, its last step), and at the first and the last state the mean length of the
/// translation command (dims 0–2), the data's and the policy's (a policy that does not move at a
/// novel condition's start cannot begin the skill that starts there), with the policy's mean
/// standard deviation there (of the Gaussian before the tanh) and min Q at five points of the
/// segment from the policy's action to the data's (at the last state: does the actor take the
/// step into the next skill's start, or does value stop there?).
fn skill_profile(l: &crate::learn::actor_critic::ActorCritic, ds: &Dataset) -> Result<String> {
    use std::fmt::Write;
    let mut s = String::new();
    writeln!(s, "prior data's successful episodes by skill and initial condition: min Q data/policy at steps 0, L/4, L/2, 3L/4, L-1 (L: the script's length); at the first and the last step, in brackets: |translation| of the action, data/policy, the policy's std there, Q along the segment from the policy's action to the data's, and the mean actions")?;
    let translation = |a: &Tensor| a.narrow(1, 0, 3).square().sum_dim_intlist(1, false, tch::Kind::Float).sqrt().mean(tch::Kind::Float).double_value(&[]);
    for (p, share) in ds.meta.policies.iter().enumerate() {
        for (c, condition) in ds.meta.conditions.iter().enumerate() {
            let eps: Vec<usize> = (0..ds.meta.episodes)
                .filter(|&e| ds.episode_policy[e] as usize == p && ds.episode_condition[e] as usize == c && ds.episode_success[e] != 0)
                .filter(|&e| !ds.episode_span(e, Span::Script).is_empty())
                .collect();
            if eps.is_empty() {
                continue;
            }
            let mean_len = eps.iter().map(|&e| ds.episode_span(e, Span::Script).len()).sum::<usize>() as f64 / eps.len() as f64;
            let _ = write!(s, "{} from {condition} ({} episodes, L {mean_len:.0}):", share.name, eps.len());
            for (k, frac) in [0.0, 0.25, 0.5, 0.75, 1.0].into_iter().enumerate() {
                let rows: Vec<usize> = eps
                    .iter()
                    .map(|&e| {
                        let r = ds.episode_span(e, Span::Script);
                        r.start + ((frac * (r.len() - 1) as f64).round() as usize)
                    })
                    .collect();
                let (o, a) = transitions(ds, &rows, l.device);
                let dist = tch::no_grad(|| l.acting_policy().dist(&o));
                let pi = dist.mode(); // = l.act_deterministic(&o), with `dist` kept for its std
                let q_mean = |act: &Tensor| l.q_min(&o, act).mean(tch::Kind::Float).double_value(&[]);
                let (qd, qp) = (q_mean(&a), q_mean(&pi));
                let _ = write!(s, " {qd:.1}/{qp:.1}");
                // At the first step (can the skill begin?) and the last (does the actor take the
                // step that leaves the skill for the next one?).
                if k == 0 || k == 4 {
                    let std = dist.log_std.exp().mean(tch::Kind::Float).double_value(&[]);
                    // Q on the segment from the policy's action (qp) to the data's (qd): a dip
                    // between them is a valley the actor's gradient cannot cross.
                    let inner: Vec<String> = [0.25, 0.5, 0.75].iter().map(|&w| format!("{:.1}", q_mean(&(&pi * (1.0 - w) + &a * w)))).collect();
                    let _ = write!(s, " [|move| {:.2}/{:.2}, policy std {std:.2}, Q from policy to data action {qp:.1} {} {qd:.1}; mean action data {} / policy {}", translation(&a), translation(&pi), inner.join(" "), mean_action(&a)?, mean_action(&pi)?);
                    if k == 0 {
                        let _ = write!(s, "; {}", actor_internals(l, &o, &a, &pi));
                    }
                    s.push(']');
                }
            }
            s.push('\n');
        }
    }
    Ok(s)
}

/// Per hidden layer of the actor and of Q₁ (at the data's actions), how many units are active
/// (output > 0; with `actor_leaky_relu`, pre-activation > 0) at one state at least of the
/// datasets — with a plain ReLU a unit active nowhere gets no gradient and is lost for good; a
/// leaky one still passes 1 % of it — and how many are active per state on average.
fn alive_units(l: &crate::learn::actor_critic::ActorCritic, sets: &[&Dataset]) -> String {
    // Per network: per layer (units active somewhere, sum over rows of active units).
    let mut acc: [Vec<(Tensor, f64)>; 2] = [Vec::new(), Vec::new()];
    let mut rows = 0usize;
    for ds in sets {
        let n = ds.actions.len() / crate::env::ACTION_DIM;
        rows += n;
        for start in (0..n).step_by(16384) {
            let idx: Vec<usize> = (start..(start + 16384).min(n)).collect();
            let (o, a) = transitions(ds, &idx, l.device);
            let nets = tch::no_grad(|| [l.acting_policy().trunk.activations(&o), l.q1.activations(&o, &a)]);
            for (net, hs) in acc.iter_mut().zip(nets) {
                for (k, h) in hs.iter().enumerate() {
                    let on = h.gt(0.0);
                    let (any, count) = (on.any_dim(0, false), on.sum(tch::Kind::Float).double_value(&[]));
                    match net.get_mut(k) {
                        Some((alive, total)) => {
                            *alive = alive.logical_or(&any);
                            *total += count;
                        }
                        None => net.push((any, count)),
                    }
                }
            }
        }
    }
    let show = |net: &[(Tensor, f64)]| {
        let v: Vec<String> = net.iter().map(|(a, total)| format!("{}/{} ({:.1} per state)", a.to_kind(tch::Kind::Int64).sum(tch::Kind::Int64).int64_value(&[]), a.size()[0], total / rows.max(1) as f64)).collect();
        v.join(", ")
    };
    format!("hidden units active at one state at least of the data's {rows}, per layer: actor {}; Q1 at the data's actions {}", show(&acc[0]), show(&acc[1]))
}

/// Why an actor may not move where its critic says it should: at states `o` with data actions `a`
/// and policy actions `pi`, the mean number of each hidden layer's units that are active (ReLU
/// output > 0) and the share of states where no unit of the last is (there the mean action is
/// the output layer's bias alone, whatever the state), then the gradient of min Q with respect
/// to the action at `pi`: its mean length and its mean cosine with `a − pi` (positive: the
/// critic's gradient points the actor towards the data's action).
fn actor_internals(l: &crate::learn::actor_critic::ActorCritic, o: &Tensor, a: &Tensor, pi: &Tensor) -> String {
    let hs = tch::no_grad(|| l.acting_policy().trunk.activations(o));
    let active: Vec<String> = hs
        .iter()
        .map(|h| format!("{:.1}/{}", h.gt(0.0).to_kind(tch::Kind::Float).sum_dim_intlist(1, false, tch::Kind::Float).mean(tch::Kind::Float).double_value(&[]), h.size()[1]))
        .collect();
    let none_active = hs.last().map_or(0.0, |h| h.gt(0.0).any_dim(1, false).logical_not().to_kind(tch::Kind::Float).mean(tch::Kind::Float).double_value(&[]));
    let g = l.q_min_action_grad(o, pi);
    let d = a - pi;
    let norm = |t: &Tensor| t.square().sum_dim_intlist(1, false, tch::Kind::Float).sqrt();
    let cos = ((&g * &d).sum_dim_intlist(1, false, tch::Kind::Float) / (norm(&g) * norm(&d)).clamp_min(1e-12)).mean(tch::Kind::Float).double_value(&[]);
    format!("actor's active units per layer {} (states with none in the last: {:.0} %), |dQ/da| at the policy's action {:.2}, its cosine with data - policy {cos:+.2}", active.join(" "), 100.0 * none_active, norm(&g).mean(tch::Kind::Float).double_value(&[]))
}

/// One prior policy's successful episodes step by step, counted back from each episode's script
/// end (k = 0: its last step): mean min Q of the data's and the policy's action, the mean
/// distance between the two actions, and the data's mean gripper and "neutral" commands.
fn skill_steps(l: &crate::learn::actor_critic::ActorCritic, ds: &Dataset, policy: usize) -> Result<String> {
    use crate::env::{GRIPPER_ACTION, NEUTRAL_ACTION};
    use std::fmt::Write;
    let eps: Vec<usize> = (0..ds.meta.episodes)
        .filter(|&e| ds.episode_policy[e] as usize == policy && ds.episode_success[e] != 0 && !ds.episode_span(e, Span::Script).is_empty())
        .collect();
    let mut s = String::new();
    writeln!(s, "{}'s {} successful episodes, step by step back from the script's end (k = 0: last step): k | episodes | min Q data / policy | |a_data - a_policy| | data gripper, neutral", ds.meta.policies[policy].name, eps.len())?;
    let k_max = eps.iter().map(|&e| ds.episode_span(e, Span::Script).len()).max().unwrap_or(0);
    for k in 0..k_max {
        let rows: Vec<usize> = eps.iter().map(|&e| ds.episode_span(e, Span::Script)).filter(|r| k < r.len()).map(|r| r.end - 1 - k).collect();
        if rows.len() * 2 < eps.len() {
            break; // fewer than half the episodes are this long
        }
        let (o, a) = transitions(ds, &rows, l.device);
        let pi = l.act_deterministic(&o);
        let q = |act: &Tensor| l.q_min(&o, act).mean(tch::Kind::Float).double_value(&[]);
        let dist = (&a - &pi).square().sum_dim_intlist(1, false, tch::Kind::Float).sqrt().mean(tch::Kind::Float).double_value(&[]);
        let col = |i: usize| a.narrow(1, i as i64, 1).mean(tch::Kind::Float).double_value(&[]);
        writeln!(s, "{k} | {} | {:.1} / {:.1} | {dist:.2} | {:+.2}, {:+.2}", rows.len(), q(&a), q(&pi), col(GRIPPER_ACTION), col(NEUTRAL_ACTION))?;
    }
    Ok(s)
}

/// The mean over rows of a `[n, ACTION_DIM]` action tensor, each component as `+0.00`.
fn mean_action(actions: &Tensor) -> Result<String> {
    let m = Vec::<f64>::try_from(actions.mean_dim(0, false, tch::Kind::Double))?;
    Ok(m.iter().map(|x| format!("{x:+.2}")).collect::<Vec<_>>().join(" "))
}

/// The observations and actions of transitions `rows` of a state dataset, as `[n, D]` and
/// `[n, ACTION_DIM]` tensors on `device`.
fn transitions(ds: &Dataset, rows: &[usize], device: tch::Device) -> (Tensor, Tensor) {
    use crate::env::ACTION_DIM;
    let obs: Vec<f32> = rows.iter().flat_map(|&i| ds.state(ds.obs_index[i] as usize).to_vec()).collect();
    let act: Vec<f32> = rows.iter().flat_map(|&i| ds.actions[i * ACTION_DIM..(i + 1) * ACTION_DIM].to_vec()).collect();
    let o = Tensor::from_slice(&obs).view([-1, ds.meta.state_dim() as i64]).to_device(device);
    (o, Tensor::from_slice(&act).view([-1, ACTION_DIM as i64]).to_device(device))
}

/// The grasp's one decision, where a dataset's scripts close the gripper: states with
/// the gripper (latched) open and the end-effector within 2 cm (horizontally) of the object, in
/// bands of height above it. Per band: how often the data closes there, how often the learned
/// deterministic policy would, and min Q of the data's action with its gripper command set to
/// close (-0.75) and to open (+0.75), and at the policy's action as it is and with its gripper
/// command set to close. `None` for a layout without an end-effector, gripper flag and object
/// (`object_*` or the drawer's `target_*`), or with no such states in `ds`.
fn grasp_decisions(l: &crate::learn::actor_critic::ActorCritic, ds: &Dataset, name: &str) -> Result<Option<String>> {
    use crate::env::{ACTION_DIM, GRIPPER_ACTION};
    use std::fmt::Write;
    let layout = &ds.meta.observation_layout;
    let at = |name: &str| layout.iter().position(|n| n == name);
    let (Some(ee), Some(open), Some(obj)) = (at("ee_x"), at("gripper_open"), at("object_x").or_else(|| at("target_x"))) else {
        return Ok(None);
    };
    const BAND: f32 = 0.005;
    let mut bands: Vec<Vec<usize>> = vec![Vec::new(); 6];
    for i in 0..ds.len() {
        let o = ds.state(ds.obs_index[i] as usize);
        let dxy = ((o[ee] - o[obj]).powi(2) + (o[ee + 1] - o[obj + 1]).powi(2)).sqrt();
        let dz = o[ee + 2] - o[obj + 2];
        if o[open] > 0.5 && dxy < 0.02 && (0.0..BAND * bands.len() as f32).contains(&dz) {
            bands[(dz / BAND) as usize].push(i);
        }
    }
    if bands.iter().all(|r| r.is_empty()) {
        return Ok(None);
    }
    let mut s = String::new();
    writeln!(s, "grasp decisions ({name} data, gripper open, end-effector within 2 cm of the object in x-y), by height above it:")?;
    writeln!(s, "height | rows | data closes | policy closes | policy gripper | Q(a, close) | Q(a, open) | Q(pi) | Q(pi, close) | gripper sigma | samples close")?;
    const SWEEP: [f64; 11] = [-1.0, -0.8, -0.6, -0.4, -0.2, 0.0, 0.2, 0.4, 0.6, 0.8, 1.0];
    let mut sweeps = Vec::new();
    for (k, rows) in bands.iter().enumerate().filter(|(_, r)| !r.is_empty()) {
        let n = rows.len();
        let data_close = rows.iter().filter(|&&i| ds.actions[i * ACTION_DIM + GRIPPER_ACTION] < -0.5).count() as f64 / n as f64;
        let (o, a) = transitions(ds, rows, l.device);
        let with_grip = |a: &Tensor, v: f64| {
            let a = a.copy();
            let _ = a.narrow(1, GRIPPER_ACTION as i64, 1).fill_(v);
            l.q_min(&o, &a).mean(tch::Kind::Float).double_value(&[])
        };
        // One pass of the actor: its mode (as `act_deterministic`) and its gripper's spread.
        let d = tch::no_grad(|| l.acting_policy().dist(&o));
        let pi = tch::no_grad(|| d.mode());
        let g = pi.narrow(1, GRIPPER_ACTION as i64, 1);
        let pi_close = g.lt(-0.5).to_kind(tch::Kind::Float).mean(tch::Kind::Float).double_value(&[]);
        let q_pi = l.q_min(&o, &pi).mean(tch::Kind::Float).double_value(&[]);
        // The actor's own spread of the gripper command before the tanh, and how often its
        // samples close (tanh(μ + σε) < −0.5): Φ((atanh(−0.5) − μ)/σ), averaged over the rows.
        let (sigma, p_close) = tch::no_grad(|| {
            let mu = d.mean.narrow(1, GRIPPER_ACTION as i64, 1);
            let sd = d.log_std.narrow(1, GRIPPER_ACTION as i64, 1).exp();
            let z: Tensor = ((-0.5f64).atanh() - mu) / &sd;
            let p = ((z / std::f64::consts::SQRT_2).erf() + 1.0) * 0.5;
            (sd.mean(tch::Kind::Float).double_value(&[]), p.mean(tch::Kind::Float).double_value(&[]))
        });
        writeln!(
            s,
            "{:.1}-{:.1} cm | {n} | {data_close:.2} | {pi_close:.2} | {:+.2} | {:.2} | {:.2} | {q_pi:.2} | {:.2} | {sigma:.2} | {p_close:.2}",
            k as f32 * BAND * 100.0,
            (k + 1) as f32 * BAND * 100.0,
            g.mean(tch::Kind::Float).double_value(&[]),
            with_grip(&a, -0.75),
            with_grip(&a, 0.75),
            with_grip(&pi, -0.75)
        )?;
        sweeps.push((k, SWEEP.iter().map(|&v| with_grip(&pi, v)).collect::<Vec<f64>>()));
    }
    // The policy's action with its gripper command swept across [-1, 1]: where the deterministic
    // actor sits between "keep" (0) and "close" (< -0.5), and whether a valley lies between them.
    let _ = write!(s, "Q(pi with gripper g), per band, g =");
    for v in SWEEP {
        let _ = write!(s, " {v:+.1}");
    }
    s.push('\n');
    for (k, row) in sweeps {
        let _ = write!(s, "{:.1}-{:.1} cm |", k as f32 * BAND * 100.0, (k + 1) as f32 * BAND * 100.0);
        for q in row {
            let _ = write!(s, " {q:.2}");
        }
        s.push('\n');
    }
    Ok(Some(s))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `relative_inputs`: the end-effector minus every object of the layout, coordinate by
    /// coordinate (the drawer's target, bottle and two distractors); nothing without the key.
    #[test]
    fn relative_pairs_are_the_end_effector_minus_each_object() {
        let with = |line: &str| {
            let text = super::super::config::QUICKSTART.replacen("[learner]\n", &format!("[learner]\n{line}\n"), 1);
            Loaded::from_text(&text, Path::new("q.toml")).unwrap()
        };
        let names = ["ee_x", "ee_y", "ee_z", "ee_qw", "finger_opening", "target_x", "target_y", "target_z", "obstruction_x", "obstruction_y", "obstruction_z"];
        let layout: Vec<String> = names.iter().map(|s| s.to_string()).collect();
        assert_eq!(relative_pairs(&with("relative_inputs = true"), &layout), vec![[0, 5], [1, 6], [2, 7], [0, 8], [1, 9], [2, 10]]);
        assert!(relative_pairs(&with(""), &layout).is_empty());
        assert!(relative_pairs(&with("relative_inputs = false"), &layout).is_empty());
    }

    /// The prior's file name follows what is in it: `hold = "neutral"` is another dataset,
    /// `hold = "still"` the same bytes as no `hold`, so the same file.
    #[test]
    fn the_dataset_key_names_a_neutral_hold_only() {
        let with = |line: &str| {
            let text = super::super::config::QUICKSTART.replacen("[data.prior]\n", &format!("[data.prior]\n{line}\n"), 1);
            Loaded::from_text(&text, Path::new("q.toml")).unwrap()
        };
        let path = |l: &Loaded| dataset_path(l, DataKind::Prior, Path::new("out"));
        let (base, still, neutral) = (with(""), with("hold = \"still\""), with("hold = \"neutral\""));
        assert_eq!(path(&still), path(&base));
        assert_ne!(path(&neutral), path(&base));
        assert_eq!(dataset_path(&neutral, DataKind::Task, Path::new("out")), dataset_path(&base, DataKind::Task, Path::new("out")));
    }

    fn seconds(file: &Path) -> f64 {
        std::fs::read_to_string(file).unwrap().trim().parse().unwrap()
    }

    #[test]
    fn wall_time_is_on_disk_while_a_run_goes_and_adds_to_earlier_runs() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("wall_seconds.txt");
        std::fs::write(&file, "100.0\n").unwrap();
        let clock = WallClock::start(file.clone(), Duration::from_millis(20));
        let started = Instant::now();
        // Before the run ends: a run killed now keeps its time. Each tick syncs the file to disk,
        // which a loaded CI machine can hold up for a while, so wait for the first tick that
        // shows time passing rather than a fixed sleep.
        let during = loop {
            std::thread::sleep(Duration::from_millis(20));
            let s = seconds(&file);
            if s >= 100.1 {
                break s;
            }
            assert!(started.elapsed() < Duration::from_secs(60), "no tick in 60 s: the file still says {s}");
        };
        assert!(during < 100.0 + started.elapsed().as_secs_f64() + 0.051, "{during} after {:?}", started.elapsed());
        let lived = started.elapsed().as_secs_f64();
        let total = clock.finish().unwrap();
        assert!(total >= 100.0 + lived && total + 0.051 >= during, "{total} after {during}");
        assert!((seconds(&file) - total).abs() < 0.051, "{} against {total}", seconds(&file));
        // A run that returns early (an error) writes its time as it goes out of scope.
        let before = seconds(&file);
        let clock = WallClock::start(file.clone(), Duration::from_secs(3600));
        std::thread::sleep(Duration::from_millis(150));
        drop(clock);
        let after = seconds(&file);
        assert!(after >= before + 0.099, "{after} after {before}");
    }
}
