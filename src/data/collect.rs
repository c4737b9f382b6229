//! Data collection: scripted policies run in parallel environments (one per worker thread) and
//! their episodes stream, in episode order, into one dataset file. The bytes depend only on the
//! spec and the seed, not on the number of workers.

use super::{DataKind, DatasetWriter, EpisodeRecord, Metadata, PolicyShare, Starts, FORMAT, FORMAT_VERSION};
use crate::env::{Action, Environment, ObsMode, TaskKind, ROBOT_STATE_NAMES};
use crate::scripted::{self, Policy};
use anyhow::{bail, Context, Result};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc;
use std::time::Instant;

/// What to collect.
#[derive(Debug, Clone)]
pub struct CollectSpec {
    pub task: TaskKind,
    pub kind: DataKind,
    pub obs: ObsMode,
    /// At least this many transitions (rounded up to whole episodes).
    pub transitions: usize,
    pub seed: u64,
    pub policies: Vec<PolicyShare>,
    /// Where episodes start ([`Starts::Any`] is for prior data only).
    pub starts: Starts,
    pub episode_len: usize,
    pub workers: usize,
    /// What the scripts may be told beyond their names (the suboptimal openings' reversal chance).
    pub options: scripted::Options,
    /// Half-widths (m, x and y) of the target's random placement in the drawer, where not the
    /// scene's default (`env::drawer::TARGET_JITTER`); drawer only.
    pub target_jitter: Option<[f64; 2]>,
}

/// A worker's environment for `spec`.
fn make_env(spec: &CollectSpec) -> Result<Environment> {
    let mut env = Environment::new(spec.task, spec.obs)?;
    env.set_episode_len(spec.episode_len.max(1));
    if let Some(j) = spec.target_jitter {
        env.set_target_jitter(j)?;
    }
    Ok(env)
}

/// Whether a policy of `policies` is one that `reads` (e.g. `scripted::reads_reversal`) says
/// reads an option: an option no policy of the mixture reads is refused, and left out of the
/// dataset's metadata.
pub fn mixture_reads(policies: &[PolicyShare], reads: fn(&str) -> bool) -> bool {
    policies.iter().any(|p| reads(&p.name))
}

/// The paper's data composition (Appendix A.1): pick-place prior = grasp attempts from the table,
/// task = place attempts from the gripper; drawer prior = drawer opening/closing (both drawers),
/// obstruction moving, grasping and pick-and-place of the other objects and unhelpful behaviour,
/// never the object in the drawer; task = taking the object out of the open drawer.
pub fn default_policies(task: TaskKind, kind: DataKind) -> Vec<PolicyShare> {
    let share = |name: &str, weight: f64| PolicyShare { name: name.to_string(), weight };
    match (task, kind) {
        (TaskKind::PickPlace, DataKind::Prior) => vec![share("grasp", 1.0)],
        (TaskKind::PickPlace, DataKind::Task) => vec![share("place", 1.0)],
        (TaskKind::Drawer, DataKind::Prior) => vec![
            share("drawer_open", 3.0),
            share("drawer_close", 1.0),
            share("top_drawer_close", 1.0),
            share("close_top_open_bottom", 2.0),
            share("move_obstruction", 2.0),
            share("grasp_distractor", 1.0),
            share("pick_place_distractor", 1.0),
            share("unhelpful", 1.0),
        ],
        (TaskKind::Drawer, DataKind::Task) => vec![share("take_target", 1.0)],
    }
}

/// Per-policy outcome of a collection.
#[derive(Debug, Clone)]
pub struct PolicyOutcome {
    pub name: String,
    pub episodes: usize,
    pub successes: usize,
}

#[derive(Debug, Clone)]
pub struct CollectReport {
    pub path: PathBuf,
    pub episodes: usize,
    pub transitions: usize,
    pub seconds: f64,
    pub policies: Vec<PolicyOutcome>,
}

impl CollectReport {
    pub fn transitions_per_second(&self) -> f64 {
        self.transitions as f64 / self.seconds.max(1e-9)
    }
}

/// A baseline that acts uniformly at random (never returns to neutral), from any condition.
struct RandomPolicy;

impl Policy for RandomPolicy {
    fn name(&self) -> &'static str {
        "random"
    }
    fn reset(&mut self, _: &Environment, _: &mut ChaCha8Rng) {}
    fn act(&mut self, _: &Environment, rng: &mut ChaCha8Rng) -> Action {
        std::array::from_fn(|i| if i == 7 { -1.0 } else { rng.gen_range(-1.0..=1.0) })
    }
    fn succeeded(&self, _: &Environment) -> bool {
        false
    }
}

fn make_policy(name: &str, options: scripted::Options) -> Result<Box<dyn Policy>> {
    if name == "random" {
        Ok(Box::new(RandomPolicy))
    } else {
        scripted::make_with(name, options)
    }
}

/// The initial conditions a policy starts from.
fn policy_conditions(task: TaskKind, name: &str) -> Result<Vec<&'static str>> {
    if name == "random" {
        return Ok(task.conditions().to_vec());
    }
    let spec = scripted::spec(name)?;
    if spec.task != task {
        bail!("scripted policy '{name}' is for task {}, not {}", spec.task.name(), task.name());
    }
    Ok(spec.conditions.to_vec())
}

/// SplitMix64: decorrelates the per-episode seeds derived from one run seed.
pub fn episode_seed(seed: u64, episode: u64) -> u64 {
    let mut z = seed.wrapping_add(0x9e37_79b9_7f4a_7c15u64.wrapping_mul(episode + 1));
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

struct Plan {
    /// Cumulative weights for choosing a policy.
    cumulative: Vec<f64>,
    conditions: Vec<Vec<&'static str>>,
    all_conditions: Vec<&'static str>,
}

impl Plan {
    fn new(spec: &CollectSpec) -> Result<Plan> {
        if spec.policies.is_empty() {
            bail!("no policies to collect with");
        }
        if spec.starts == Starts::Any && spec.kind == DataKind::Task {
            bail!("starts 'any' is for prior data: the task data start from the task's own condition");
        }
        let mut cumulative = Vec::new();
        let mut total = 0.0;
        let mut conditions = Vec::new();
        for p in &spec.policies {
            if !(p.weight > 0.0 && p.weight.is_finite()) {
                bail!("policy '{}' has weight {}; weights must be positive", p.name, p.weight);
            }
            make_policy(&p.name, spec.options)?;
            let own = policy_conditions(spec.task, &p.name)?;
            conditions.push(if spec.starts == Starts::Any { spec.task.conditions().to_vec() } else { own });
            total += p.weight;
            cumulative.push(total);
        }
        Ok(Plan { cumulative, conditions, all_conditions: spec.task.conditions().to_vec() })
    }

    /// (policy index, condition name) of episode `e`, from its own random stream.
    fn choose(&self, rng: &mut ChaCha8Rng) -> (usize, &'static str) {
        let total = *self.cumulative.last().unwrap();
        let x = rng.gen_range(0.0..total);
        let p = self.cumulative.iter().position(|&c| x < c).unwrap_or(self.cumulative.len() - 1);
        let cs = &self.conditions[p];
        (p, cs[rng.gen_range(0..cs.len())])
    }
}

fn run_episode(
    env: &mut Environment,
    policies: &mut HashMap<usize, Box<dyn Policy>>,
    spec: &CollectSpec,
    plan: &Plan,
    e: usize,
) -> Result<EpisodeRecord> {
    let mut rng = ChaCha8Rng::seed_from_u64(episode_seed(spec.seed, e as u64));
    let (pi, condition) = plan.choose(&mut rng);
    let policy = match policies.entry(pi) {
        std::collections::hash_map::Entry::Occupied(e) => e.into_mut(),
        std::collections::hash_map::Entry::Vacant(e) => e.insert(make_policy(&spec.policies[pi].name, spec.options)?),
    };
    let first = env.reset(condition, rng.gen())?;
    policy.reset(env, &mut rng);
    let t = spec.episode_len;
    let mut ep = EpisodeRecord {
        observations: Vec::with_capacity(t + 1),
        actions: Vec::with_capacity(t),
        rewards: Vec::with_capacity(t),
        events: Vec::with_capacity(t),
        policy: pi as u8,
        condition: plan.all_conditions.iter().position(|c| *c == condition).unwrap() as u8,
        success: false,
        script_len: t,
    };
    ep.observations.push(first);
    for k in 0..t {
        let a = policy.act(env, &mut rng);
        // The first action chosen after the script's end is the first idle one.
        if ep.script_len == t && policy.finished() {
            ep.script_len = k;
        }
        let step = env.step(&a).with_context(|| format!("episode {e} ({} from {condition})", spec.policies[pi].name))?;
        ep.actions.push(a);
        ep.rewards.push(step.reward);
        ep.events.push(step.events);
        ep.observations.push(step.observation);
    }
    ep.success = policy.succeeded(env);
    Ok(ep)
}

/// Collects a dataset into `out` (written as `out.partial`, renamed when complete).
pub fn collect(spec: &CollectSpec, out: &Path, show_progress: bool) -> Result<CollectReport> {
    if spec.policies.len() > 255 {
        bail!("at most 255 policies in one dataset");
    }
    let plan = Plan::new(spec)?;
    let t = spec.episode_len.max(1);
    let episodes = spec.transitions.div_ceil(t).max(1);
    let probe = make_env(spec)?;
    let observation_layout = match spec.obs {
        ObsMode::State => probe.state_names().iter().map(|s| s.to_string()).collect(),
        ObsMode::Pixels => vec![format!("rgb image {0}x{0}x3 uint8, rows top-down, camera agent", crate::env::IMAGE_SIZE)],
    };
    let meta = Metadata {
        format: FORMAT.into(),
        format_version: FORMAT_VERSION,
        task: spec.task.name().into(),
        kind: spec.kind,
        obs_mode: spec.obs.name().into(),
        seed: spec.seed,
        episode_len: t,
        episodes,
        transitions: episodes * t,
        policies: spec.policies.clone(),
        reversal: mixture_reads(&spec.policies, scripted::reads_reversal).then_some(spec.options.reversal),
        target_jitter: spec.target_jitter,
        hold: (spec.options.hold != scripted::Hold::Still).then_some(spec.options.hold),
        push_drop: (spec.options.push_drop != 0.0 && mixture_reads(&spec.policies, scripted::reads_push_drop)).then_some(spec.options.push_drop),
        gripper_noise: spec.options.gripper_noise,
        descent_aim: spec.options.descent_aim.filter(|_| mixture_reads(&spec.policies, scripted::reads_descent_aim)),
        motion_noise: spec.options.motion_noise,
        conditions: spec.task.conditions().iter().map(|s| s.to_string()).collect(),
        observation_layout,
        robot_state_layout: ROBOT_STATE_NAMES.iter().map(|s| s.to_string()).collect(),
        event_names: probe.event_names().iter().map(|s| s.to_string()).collect(),
        created_by: format!("cog {}", env!("CARGO_PKG_VERSION")),
    };
    drop(probe);
    let mut writer = DatasetWriter::create(out, meta)?;
    let start = Instant::now();
    let bar = if show_progress {
        let b = indicatif::ProgressBar::new((episodes * t) as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} transitions  {per_sec}  eta {eta}")
                .unwrap()
                .progress_chars("=> "),
        );
        b.set_prefix(format!("collect {} {}", spec.task.name(), if spec.kind == DataKind::Prior { "prior" } else { "task" }));
        b
    } else {
        indicatif::ProgressBar::hidden()
    };
    let next = AtomicUsize::new(0);
    let stop = AtomicBool::new(false);
    let workers = spec.workers.clamp(1, 64).min(episodes);
    let mut outcomes: Vec<PolicyOutcome> =
        spec.policies.iter().map(|p| PolicyOutcome { name: p.name.clone(), episodes: 0, successes: 0 }).collect();
    let result: Result<()> = std::thread::scope(|s| {
        let (tx, rx) = mpsc::sync_channel::<(usize, Result<EpisodeRecord>)>(4 * workers);
        for _ in 0..workers {
            let tx = tx.clone();
            let (next, stop, plan) = (&next, &stop, &plan);
            s.spawn(move || {
                let mut env = match make_env(spec) {
                    Ok(env) => env,
                    Err(e) => {
                        let _ = tx.send((usize::MAX, Err(e)));
                        return;
                    }
                };
                let mut policies = HashMap::new();
                while !stop.load(Ordering::Relaxed) {
                    let e = next.fetch_add(1, Ordering::Relaxed);
                    if e >= episodes {
                        break;
                    }
                    let r = run_episode(&mut env, &mut policies, spec, plan, e);
                    if tx.send((e, r)).is_err() {
                        break;
                    }
                }
            });
        }
        drop(tx);
        // Write in episode order: later episodes wait in `pending` for earlier ones.
        let mut pending = BTreeMap::new();
        for (e, r) in rx {
            match r {
                Ok(ep) => {
                    pending.insert(e, ep);
                }
                Err(err) => {
                    stop.store(true, Ordering::Relaxed);
                    return Err(err);
                }
            }
            while let Some(ep) = pending.remove(&writer.episodes_written()) {
                let o = &mut outcomes[ep.policy as usize];
                o.episodes += 1;
                o.successes += ep.success as usize;
                if let Err(err) = writer.write_episode(&ep) {
                    stop.store(true, Ordering::Relaxed);
                    return Err(err);
                }
                bar.inc(t as u64);
            }
        }
        Ok(())
    });
    bar.finish_and_clear();
    result?;
    let path = writer.finish()?;
    Ok(CollectReport {
        path,
        episodes,
        transitions: episodes * t,
        seconds: start.elapsed().as_secs_f64(),
        policies: outcomes,
    })
}
