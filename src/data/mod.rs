//! Datasets: one uncompressed `.npz` per dataset (see [`npz`]), readable from Python with numpy
//! alone, streamed to disk while collecting and read back without loading the images whole.
//!
//! Arrays (`n` transitions, `e` episodes of fixed length `T`, `n_obs = e·(T+1)` observations —
//! each observation is stored once; the next observation follows from the episode boundaries):
//!
//! | key | dtype | shape | meaning |
//! |---|---|---|---|
//! | `observations` | float32 / uint8 | `[n_obs, D]` (state) / `[n_obs, 48, 48, 3]` (pixels, RGB, rows top-down) | what the agent sees |
//! | `robot_states` | float32 | `[n_obs, 9]` | end-effector position, quaternion, finger opening, gripper-open flag |
//! | `actions` | float32 | `[n, 8]` | the action taken |
//! | `rewards` | float32 | `[n]` | the environment's true reward after the action (also kept in prior data) |
//! | `events` | float32 | `[n, E]` | task events after the action (`metadata.event_names`) |
//! | `obs_index`, `next_obs_index` | int64 | `[n]` | row of `observations` before / after the action |
//! | `episode_starts` | int64 | `[e]` | first transition of each episode |
//! | `episode_policy`, `episode_condition` | uint8 | `[e]` | index into `metadata.policies` / `metadata.conditions` |
//! | `episode_success` | uint8 | `[e]` | whether the scripted policy reached its own goal |
//! | `episode_lengths` | int64 | `[e]` | steps until the script ended (its return to neutral included; `T` if it never did); the rest of the episode only holds still |
//! | `metadata` | uint8 | `[bytes]` | JSON: `json.loads(bytes(np.load(f)["metadata"]))` |
//!
//! In Python: `d = np.load("prior.npz"); s, s2 = d["observations"][d["obs_index"]], d["observations"][d["next_obs_index"]]`.

pub mod collect;
pub mod npz;
pub mod sampler;

use crate::env::{Observation, ACTION_DIM, IMAGE_SIZE, ROBOT_STATE_DIM};
use anyhow::{bail, Context, Result};
use npz::{ArraySpec, Dtype, NpzReader, NpzWriter};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

pub const FORMAT: &str = "cog-dataset";
/// 2: `episode_lengths` added.
pub const FORMAT_VERSION: u32 = 2;

/// Prior data (no rewards used in training) or task data (rewarded).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum DataKind {
    Prior,
    Task,
}

/// How much of each recorded episode training reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Span {
    /// Up to where its script ended (its return to neutral included).
    Script,
    /// Up to `k` steps past where its script ended: the hold an episode of a fixed length
    /// shorter than ours would have recorded.
    ScriptAnd(usize),
    /// The whole fixed-length episode, idle hold included.
    Whole,
}

/// Where the episodes of a collection start.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Starts {
    /// Each policy from the initial conditions it is for (`scripted::spec`): the paper's data,
    /// where each prior skill starts from the condition it undoes, so the start names the skill.
    #[default]
    Own,
    /// Every prior policy from any of the task's initial conditions, drawn uniformly: openings are
    /// also tried with the bottle in front of the drawer, bottle moves made from the open drawer,
    /// and so on, so the start no longer says which skill the data does next (task data always
    /// start from their own condition).
    Any,
}

/// One policy of the mixture and its share of the episodes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PolicyShare {
    pub name: String,
    pub weight: f64,
}

/// The dataset's self-description, stored as the `metadata` array.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Metadata {
    pub format: String,
    pub format_version: u32,
    pub task: String,
    pub kind: DataKind,
    /// `pixels` or `state`.
    pub obs_mode: String,
    pub seed: u64,
    pub episode_len: usize,
    pub episodes: usize,
    pub transitions: usize,
    pub policies: Vec<PolicyShare>,
    /// `scripted::Options::reversal`, where a policy of the mixture reads it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reversal: Option<f64>,
    /// The target's placement half-widths (m, x and y), where not the scene's default.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target_jitter: Option<[f64; 2]>,
    /// The scripts' action once done, where not the default (`scripted::Hold::Still`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hold: Option<crate::scripted::Hold>,
    /// `scripted::Options::push_drop` (m), where set and a policy of the mixture reads it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub push_drop: Option<f64>,
    /// `scripted::Options::gripper_noise`, where set.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gripper_noise: Option<f64>,
    /// `scripted::Options::descent_aim` (m), where set and a policy of the mixture reads it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub descent_aim: Option<f64>,
    /// `scripted::Options::motion_noise`, where set.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub motion_noise: Option<f64>,
    pub conditions: Vec<String>,
    /// Names of the `observations` columns (state), or a description of the image layout.
    pub observation_layout: Vec<String>,
    pub robot_state_layout: Vec<String>,
    pub event_names: Vec<String>,
    /// The program that wrote it.
    pub created_by: String,
}

impl Metadata {
    pub fn pixels(&self) -> bool {
        self.obs_mode == "pixels"
    }
    pub fn n_obs(&self) -> usize {
        self.episodes * (self.episode_len + 1)
    }
    /// Floats per state observation (0 for pixel datasets).
    pub fn state_dim(&self) -> usize {
        if self.pixels() {
            0
        } else {
            self.observation_layout.len()
        }
    }
}

/// One collected episode: `T + 1` observations and `T` transitions.
pub struct EpisodeRecord {
    pub observations: Vec<Observation>,
    pub actions: Vec<[f32; ACTION_DIM]>,
    pub rewards: Vec<f32>,
    pub events: Vec<Vec<f32>>,
    pub policy: u8,
    pub condition: u8,
    pub success: bool,
    /// Steps until the script ended (≤ T); the steps after it only hold still.
    pub script_len: usize,
}

/// Streams episodes, in order, into a dataset file.
pub struct DatasetWriter {
    npz: NpzWriter,
    meta: Metadata,
    written: usize,
    ix: [usize; 12],
}

const ARRAYS: [&str; 12] = [
    "observations",
    "robot_states",
    "actions",
    "rewards",
    "events",
    "obs_index",
    "next_obs_index",
    "episode_starts",
    "episode_policy",
    "episode_condition",
    "episode_success",
    "episode_lengths",
];

impl DatasetWriter {
    pub fn create(path: &Path, meta: Metadata) -> Result<DatasetWriter> {
        let (n, e, n_obs, t) = (meta.transitions, meta.episodes, meta.n_obs(), meta.episode_len);
        if n != e * t {
            bail!("dataset layout: {n} transitions is not {e} episodes of {t}");
        }
        let json = serde_json::to_vec(&meta)?;
        let obs = if meta.pixels() {
            ArraySpec::new("observations", Dtype::U8, &[n_obs, IMAGE_SIZE, IMAGE_SIZE, 3])
        } else {
            ArraySpec::new("observations", Dtype::F32, &[n_obs, meta.state_dim()])
        };
        let specs = vec![
            obs,
            ArraySpec::new("robot_states", Dtype::F32, &[n_obs, ROBOT_STATE_DIM]),
            ArraySpec::new("actions", Dtype::F32, &[n, ACTION_DIM]),
            ArraySpec::new("rewards", Dtype::F32, &[n]),
            ArraySpec::new("events", Dtype::F32, &[n, meta.event_names.len()]),
            ArraySpec::new("obs_index", Dtype::I64, &[n]),
            ArraySpec::new("next_obs_index", Dtype::I64, &[n]),
            ArraySpec::new("episode_starts", Dtype::I64, &[e]),
            ArraySpec::new("episode_policy", Dtype::U8, &[e]),
            ArraySpec::new("episode_condition", Dtype::U8, &[e]),
            ArraySpec::new("episode_success", Dtype::U8, &[e]),
            ArraySpec::new("episode_lengths", Dtype::I64, &[e]),
            ArraySpec::new("metadata", Dtype::U8, &[json.len()]),
        ];
        let mut npz = NpzWriter::create(path, &specs)?;
        let m = npz.index("metadata")?;
        npz.append(m, &json)?;
        let mut ix = [0usize; 12];
        for (i, name) in ARRAYS.iter().enumerate() {
            ix[i] = npz.index(name)?;
        }
        Ok(DatasetWriter { npz, meta, written: 0, ix })
    }

    pub fn episodes_written(&self) -> usize {
        self.written
    }

    pub fn write_episode(&mut self, ep: &EpisodeRecord) -> Result<()> {
        let t = self.meta.episode_len;
        let e = self.written;
        if e >= self.meta.episodes {
            bail!("dataset already holds its {} episodes", self.meta.episodes);
        }
        if ep.observations.len() != t + 1 || ep.actions.len() != t || ep.rewards.len() != t || ep.events.len() != t {
            bail!("episode {e} has {} observations and {} actions; expected {} and {t}", ep.observations.len(), ep.actions.len(), t + 1);
        }
        if ep.script_len > t {
            bail!("episode {e}: script length {} is longer than the episode ({t})", ep.script_len);
        }
        let [obs, robot, act, rew, evs, oi, noi, starts, pol, cond, succ, lens] = self.ix;
        for o in &ep.observations {
            if self.meta.pixels() {
                self.npz.append(obs, &o.image)?;
            } else {
                if o.state.len() != self.meta.state_dim() {
                    bail!("episode {e}: state observation has {} numbers, expected {}", o.state.len(), self.meta.state_dim());
                }
                self.npz.append_f32(obs, &o.state)?;
            }
            self.npz.append_f32(robot, &o.robot)?;
        }
        let flat: Vec<f32> = ep.actions.iter().flatten().copied().collect();
        self.npz.append_f32(act, &flat)?;
        self.npz.append_f32(rew, &ep.rewards)?;
        let flat: Vec<f32> = ep.events.iter().flatten().copied().collect();
        if flat.len() != t * self.meta.event_names.len() {
            bail!("episode {e}: wrong number of event values");
        }
        self.npz.append_f32(evs, &flat)?;
        let first_obs = (e * (t + 1)) as i64;
        let idx: Vec<i64> = (0..t as i64).map(|k| first_obs + k).collect();
        self.npz.append_i64(oi, &idx)?;
        let idx: Vec<i64> = (1..=t as i64).map(|k| first_obs + k).collect();
        self.npz.append_i64(noi, &idx)?;
        self.npz.append_i64(starts, &[(e * t) as i64])?;
        self.npz.append(pol, &[ep.policy])?;
        self.npz.append(cond, &[ep.condition])?;
        self.npz.append(succ, &[ep.success as u8])?;
        self.npz.append_i64(lens, &[ep.script_len as i64])?;
        self.written += 1;
        Ok(())
    }

    pub fn finish(self) -> Result<PathBuf> {
        if self.written != self.meta.episodes {
            bail!("dataset has {} of its {} episodes", self.written, self.meta.episodes);
        }
        self.npz.finish()
    }
}

/// A dataset opened for reading. The small arrays are in memory; observations are in memory for
/// `state` datasets and read on demand (positioned reads through the page cache) for `pixels`.
pub struct Dataset {
    pub meta: Metadata,
    reader: NpzReader,
    pub robot_states: Vec<f32>,
    pub actions: Vec<f32>,
    pub rewards: Vec<f32>,
    pub events: Vec<f32>,
    pub obs_index: Vec<i64>,
    pub next_obs_index: Vec<i64>,
    pub episode_starts: Vec<i64>,
    pub episode_policy: Vec<u8>,
    pub episode_condition: Vec<u8>,
    pub episode_success: Vec<u8>,
    /// Steps until each episode's script ended (≤ `episode_len`).
    pub episode_lengths: Vec<i64>,
    /// `state` datasets: all observations, row-major `[n_obs, D]`.
    pub states: Vec<f32>,
    /// Where the observations are in the file (pixel datasets read them on demand).
    obs_array: npz::Array,
}

impl std::fmt::Debug for Dataset {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Dataset({}, {} transitions)", self.path().display(), self.meta.transitions)
    }
}

impl Dataset {
    /// Opens and checks a dataset; a truncated, corrupt or foreign file is refused with a
    /// message naming the file and what is wrong.
    pub fn open(path: &Path) -> Result<Dataset> {
        let shown = path.display().to_string();
        if !path.is_file() {
            if npz::partial_path(path).is_file() {
                bail!("{shown}: not found, but {shown}.partial is: an interrupted collection (run it again to redo it)");
            }
            bail!("{shown}: no such dataset file");
        }
        let r = NpzReader::open(path)?;
        let meta_bytes = r.read_all_bytes("metadata").with_context(|| format!("{shown}: not a cog dataset"))?;
        let meta: Metadata = serde_json::from_slice(&meta_bytes).with_context(|| format!("{shown}: unreadable metadata"))?;
        if meta.format != FORMAT || meta.format_version != FORMAT_VERSION {
            bail!("{shown}: format {} version {}, this program reads {FORMAT} version {FORMAT_VERSION}", meta.format, meta.format_version);
        }
        let (n, e, n_obs) = (meta.transitions, meta.episodes, meta.n_obs());
        if meta.pixels() {
            r.expect("observations", Dtype::U8, &[Some(n_obs), Some(IMAGE_SIZE), Some(IMAGE_SIZE), Some(3)])?;
        } else {
            r.expect("observations", Dtype::F32, &[Some(n_obs), Some(meta.state_dim())])?;
        }
        r.expect("robot_states", Dtype::F32, &[Some(n_obs), Some(ROBOT_STATE_DIM)])?;
        r.expect("actions", Dtype::F32, &[Some(n), Some(ACTION_DIM)])?;
        r.expect("rewards", Dtype::F32, &[Some(n)])?;
        r.expect("events", Dtype::F32, &[Some(n), Some(meta.event_names.len())])?;
        for k in ["obs_index", "next_obs_index"] {
            r.expect(k, Dtype::I64, &[Some(n)])?;
        }
        r.expect("episode_starts", Dtype::I64, &[Some(e)])?;
        r.expect("episode_lengths", Dtype::I64, &[Some(e)])?;
        for k in ["episode_policy", "episode_condition", "episode_success"] {
            r.expect(k, Dtype::U8, &[Some(e)])?;
        }
        let states = if meta.pixels() { Vec::new() } else { r.read_f32("observations")? };
        let obs_array = r.array("observations")?.clone();
        let d = Dataset {
            robot_states: r.read_f32("robot_states")?,
            actions: r.read_f32("actions")?,
            rewards: r.read_f32("rewards")?,
            events: r.read_f32("events")?,
            obs_index: r.read_i64("obs_index")?,
            next_obs_index: r.read_i64("next_obs_index")?,
            episode_starts: r.read_i64("episode_starts")?,
            episode_policy: r.read_all_bytes("episode_policy")?,
            episode_condition: r.read_all_bytes("episode_condition")?,
            episode_success: r.read_all_bytes("episode_success")?,
            episode_lengths: r.read_i64("episode_lengths")?,
            states,
            obs_array,
            meta,
            reader: r,
        };
        let bad_index = d.obs_index.iter().chain(&d.next_obs_index).any(|&i| i < 0 || i as usize >= n_obs);
        if bad_index {
            bail!("{shown}: observation indices out of range");
        }
        if d.episode_lengths.iter().any(|&l| l < 0 || l as usize > d.meta.episode_len) {
            bail!("{shown}: episode_lengths: a length outside 0..={}", d.meta.episode_len);
        }
        Ok(d)
    }

    pub fn path(&self) -> &Path {
        self.reader.path()
    }
    pub fn len(&self) -> usize {
        self.meta.transitions
    }
    pub fn is_empty(&self) -> bool {
        self.meta.transitions == 0
    }

    /// Index of an event by name.
    pub fn event(&self, name: &str) -> Result<usize> {
        self.meta
            .event_names
            .iter()
            .position(|n| n == name)
            .with_context(|| format!("{}: no event '{name}' (events: {})", self.path().display(), self.meta.event_names.join(", ")))
    }

    /// Value of event `k` after transition `i`.
    pub fn event_value(&self, i: usize, k: usize) -> f32 {
        self.events[i * self.meta.event_names.len() + k]
    }

    /// Transitions `[first, last)` of episode `e` that `span` keeps (`Span::Script`: up to where
    /// its script ended, where the paper's scripted trajectories end).
    pub fn episode_span(&self, e: usize, span: Span) -> std::ops::Range<usize> {
        let t = self.meta.episode_len;
        let script = self.episode_lengths[e] as usize;
        let len = match span {
            Span::Script => script,
            Span::ScriptAnd(k) => (script + k).min(t),
            Span::Whole => t,
        };
        e * t..e * t + len
    }

    /// The episode a transition belongs to.
    pub fn episode_of(&self, i: usize) -> usize {
        i / self.meta.episode_len
    }

    /// Reads one pixel observation (48·48·3 bytes) into `out`.
    pub fn read_image(&self, obs_row: usize, out: &mut [u8]) -> Result<()> {
        self.reader.read_rows(&self.obs_array, obs_row, out)
    }

    /// One state observation.
    pub fn state(&self, obs_row: usize) -> &[f32] {
        let d = self.meta.state_dim();
        &self.states[obs_row * d..(obs_row + 1) * d]
    }

    /// A one-screen summary: size, episodes, success rates, rewards and the metadata.
    pub fn info(&self) -> Result<String> {
        use std::fmt::Write;
        let m = &self.meta;
        let bytes = std::fs::metadata(self.path())?.len();
        let mut s = String::new();
        writeln!(s, "{}", self.path().display())?;
        writeln!(s, "  {:.1} MB, {} {} data for task {}, {} observations", bytes as f64 / 1e6, m.kind_name(), m.obs_mode, m.task, m.n_obs())?;
        writeln!(s, "  {} episodes of {} steps = {} transitions, seed {}", m.episodes, m.episode_len, m.transitions, m.seed)?;
        let lens: Vec<usize> = self.episode_lengths.iter().map(|&l| l as usize).collect();
        let ended = lens.iter().filter(|&&l| l < m.episode_len).count();
        let mean_len = lens.iter().sum::<usize>() as f64 / lens.len().max(1) as f64;
        writeln!(s, "  scripts ended within their episode in {ended} of {} episodes, after {mean_len:.1} steps on average (the rest only holds still)", m.episodes)?;
        let rewarded = self.rewards.iter().filter(|&&r| r > 0.0).count();
        let rewarded_eps = (0..m.episodes)
            .filter(|&e| self.rewards[self.episode_span(e, Span::Whole)].iter().any(|&r| r > 0.0))
            .count();
        writeln!(s, "  reward > 0 on {rewarded} transitions ({:.1} %), in {rewarded_eps} episodes", 100.0 * rewarded as f64 / m.transitions.max(1) as f64)?;
        writeln!(s, "  policy success (its own goal, at the end of its episode):")?;
        for (pi, p) in m.policies.iter().enumerate() {
            let eps: Vec<usize> = (0..m.episodes).filter(|&e| self.episode_policy[e] as usize == pi).collect();
            let ok = eps.iter().filter(|&&e| self.episode_success[e] != 0).count();
            if !eps.is_empty() {
                writeln!(s, "    {:<24} {:>6} episodes  {:>5.1} %", p.name, eps.len(), 100.0 * ok as f64 / eps.len() as f64)?;
            }
        }
        writeln!(s, "  episodes per initial condition:")?;
        for (ci, c) in m.conditions.iter().enumerate() {
            let k = self.episode_condition.iter().filter(|&&x| x as usize == ci).count();
            writeln!(s, "    {c:<24} {k:>6}")?;
        }
        writeln!(s, "  events (fraction of episodes in which each is ever > 0.5):")?;
        for (k, name) in m.event_names.iter().enumerate() {
            let ever = (0..m.episodes)
                .filter(|&e| self.episode_span(e, Span::Whole).any(|i| self.event_value(i, k) > 0.5))
                .count();
            writeln!(s, "    {name:<28} {:>5.1} %", 100.0 * ever as f64 / m.episodes.max(1) as f64)?;
        }
        writeln!(s, "  metadata: {}", serde_json::to_string(m)?)?;
        Ok(s)
    }
}

impl Metadata {
    fn kind_name(&self) -> &'static str {
        match self.kind {
            DataKind::Prior => "prior",
            DataKind::Task => "task",
        }
    }
}
