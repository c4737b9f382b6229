//! `cog`: the command-line front of the harness (render scenes, benchmarks, and more per issue).

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use cog::data::collect::{default_policies, CollectSpec};
use cog::data::{DataKind, Dataset, PolicyShare, Starts};
use cog::env::{Environment, ObsMode, TaskKind};
use cog::experiment::runner::{act_policy, evaluate, LearnedActor};
use cog::rollout::{Actor, RolloutOptions, Scripted};
use cog::mujoco::{Data, Model, RenderQuality, Renderer};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;
use std::time::Duration;

#[derive(Parser)]
#[command(name = "cog", version, about = "COG (Singh et al., CoRL 2020) on a simulated WidowX 250 in MuJoCo 2.2",
          long_about = "COG (Singh et al., CoRL 2020) on a simulated WidowX 250 in MuJoCo 2.2.\n\n\
                        Run `cog <command> --help` for each command's options.")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Render one frame of an MJCF scene, or of a task in an initial condition, to a PNG file.
    ///
    /// With --scene: the scene's initial state (after one forward pass) from a named fixed
    /// camera, or, without --camera, from a free camera that frames the whole model.
    /// With --task and --condition: the first frame of an episode from that initial condition
    /// (seeded by --seed), seen by the agent's camera.
    #[command(group(clap::ArgGroup::new("what").required(true).args(["scene", "task"])))]
    Render {
        /// The MJCF file to load.
        #[arg(long, value_name = "FILE.xml")]
        scene: Option<PathBuf>,
        /// A task: pick_place or drawer.
        #[arg(long, value_enum, requires = "condition")]
        task: Option<TaskKind>,
        /// The task's initial condition (pick_place: object_in_gripper, object_on_table; drawer:
        /// open_drawer, closed_drawer, blocked_top_open, blocked_obstacle).
        #[arg(long, value_name = "NAME")]
        condition: Option<String>,
        /// Seed of the episode's random offsets (with --task).
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// A camera defined in the scene (omit for an overview camera; tasks use `agent`).
        #[arg(long, value_name = "NAME")]
        camera: Option<String>,
        /// Image width and height in pixels.
        #[arg(long, default_value_t = 256, value_name = "PIXELS")]
        size: usize,
        /// `pretty` (shadows, reflections, 4× multisampling) or `fast` (as the agent sees it).
        #[arg(long, value_enum, default_value_t = Quality::Pretty)]
        quality: Quality,
        /// Where to write the PNG.
        #[arg(long, value_name = "FILE.png")]
        out: PathBuf,
    },
    /// Collect a dataset with scripted policies (prior: no rewards used; task: rewarded).
    ///
    /// Episodes run in parallel (one environment per worker) and stream into one .npz file,
    /// written as FILE.partial and renamed when complete. The same arguments and seed give the
    /// same bytes, whatever the worker count. Prints each policy's success rate.
    Collect {
        #[arg(long, value_enum)]
        task: TaskKind,
        #[arg(long, value_enum)]
        kind: DataKind,
        #[arg(long, value_enum, default_value_t = ObsMode::State)]
        obs: ObsMode,
        /// At least this many transitions (rounded up to whole episodes).
        #[arg(long)]
        transitions: usize,
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Policy mixture as NAME=WEIGHT,... (default: the paper's composition for the task and kind).
        #[arg(long, value_name = "NAME=W,...")]
        policies: Option<String>,
        /// Where episodes start: each policy from its own conditions, or (prior data) any.
        #[arg(long, value_enum, default_value_t = Starts::Own)]
        starts: Starts,
        /// Episode length in control steps (default: the task's, 40 pick-place, 80 drawer).
        #[arg(long)]
        episode_len: Option<usize>,
        /// Worker threads (default: all cores).
        #[arg(long)]
        workers: Option<usize>,
        /// The chance that a step of a suboptimal opening's dithered pull is a push
        /// (drawer_open_suboptimal, close_top_open_bottom_suboptimal; default 0.5, the original's).
        #[arg(long, value_name = "P")]
        reversal: Option<f64>,
        /// Half-widths in metres, x and y, of the target's random placement in the bottom drawer
        /// (drawer only; default 0.01,0.006). Evaluation always uses the default.
        #[arg(long, value_name = "X,Y", value_parser = parse_jitter)]
        target_jitter: Option<[f64; 2]>,
        /// What each script does once done, for the rest of the episode: hold still (ours) or
        /// press "neutral" every step (the original roboverse scripts).
        #[arg(long, value_enum, default_value_t = cog::scripted::Hold::Still)]
        hold: cog::scripted::Hold,
        /// Standard deviation of the gripper command's noise where it fills the gripper's three
        /// bands (closes and opens ±0.7 plus it, "keep" 0 plus it, each 0.01 clear of ±0.5; not
        /// in the paper), in (0, 0.5]. Default: N(0, 0.1) kept 0.1 clear, closes at about −0.9.
        #[arg(long, value_name = "SD")]
        gripper_noise: Option<f64>,
        /// Standard deviation (m, per axis) of a grasp's descent aim, drawn apart from its
        /// approach's N(0, 6 mm): 0 aims the descent at the object's centre. Read by
        /// take_target (the drawer's task data) and pick-place's grasp, grasp_hold and
        /// pick_place; not in the paper. Default: the descent aims where the approach did.
        #[arg(long, value_name = "SD")]
        descent_aim: Option<f64>,
        /// Standard deviation of the noise on the six motion dims (translation and rotation)
        /// before the ±0.9 clip, in (0, 0.5]. Default: 0.1, the original code's; the paper's
        /// Algorithms 1–3 write 0.2.
        #[arg(long, value_name = "SD")]
        motion_noise: Option<f64>,
        #[arg(long, value_name = "FILE.npz")]
        out: PathBuf,
    },
    /// Inspect a dataset file.
    #[command(subcommand)]
    Dataset(DatasetCmd),
    /// Record episodes of a policy as image sequences: frames, contact sheet, GIF and a CSV.
    Rollout {
        #[arg(long, value_enum)]
        task: TaskKind,
        #[arg(long, value_name = "NAME")]
        condition: String,
        /// `scripted:NAME` (see `cog collect --help`) or a policy checkpoint file.
        #[arg(long, value_name = "scripted:NAME|CHECKPOINT")]
        policy: String,
        #[arg(long, default_value_t = 1)]
        episodes: usize,
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Size of the large view in pixels (the agent view is always 48×48).
        #[arg(long, default_value_t = 256)]
        size: usize,
        /// Skip the numbered per-frame PNGs (contact sheet, GIF and CSV are still written).
        #[arg(long)]
        no_frames: bool,
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
    },
    /// Evaluate a saved policy from one initial condition and print its success rate.
    ///
    /// The policy file is a cell's `policy.pt` (or any file written by a learner's save_policy);
    /// its network says whether it sees pixels or states. Success = the task solved at the last
    /// step of the episode, as in the experiment runner's final evaluation (the same code).
    Eval {
        #[arg(long, value_name = "FILE")]
        checkpoint: PathBuf,
        #[arg(long, value_enum)]
        task: TaskKind,
        #[arg(long, value_name = "NAME")]
        condition: String,
        #[arg(long, default_value_t = 250)]
        trials: usize,
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Episode length (default: the task's).
        #[arg(long)]
        episode_len: Option<usize>,
        /// Also record this many episodes as image sequences into --rollouts DIR.
        #[arg(long, value_name = "DIR")]
        rollouts: Option<PathBuf>,
        #[arg(long, default_value_t = 2)]
        rollout_episodes: usize,
        /// Sample each action from the policy's tanh-Gaussian (a stream seeded by --seed) instead
        /// of taking its mode, tanh(mean). The experiment runner evaluates the mode, as the
        /// original code did (`MakeDeterministic`); this shows how much a policy's result hangs
        /// on a threshold its mode stops short of (results/README.md, session 25).
        #[arg(long)]
        stochastic: bool,
    },
    /// Print a run's learned Q along the episodes of its datasets (diagnosis of stitching).
    ///
    /// For the prior and the task data, split by whether each episode's script reached its goal,
    /// the mean of min(Q1, Q2) at each step of the scripts for the dataset's action and for the
    /// policy's action. If value propagates from the task data into the prior data, the prior's
    /// successful episodes should rise towards the task's start values and stand above the failed
    /// ones. Also the networks' health: how many hidden units of the actor and of Q1 are active
    /// anywhere in the data and per state, and at each prior skill's first step the actor's active
    /// units and the critic's gradient at the policy's action (an actor whose last layer has one
    /// unit or none left at a state cannot follow its critic there). Reads the run's config,
    /// datasets and the cell's last checkpoint.
    QProfile {
        /// The experiment config the run used.
        config: PathBuf,
        /// cog, no_prior, bc_init or sac.
        #[arg(long, default_value = "cog")]
        method: String,
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Also print, step by step and counted back from each episode's script end, min Q of the
        /// data's and the policy's action along this prior policy's successful episodes (e.g.
        /// move_obstruction): where along a skill the value stops.
        #[arg(long)]
        skill: Option<String>,
        /// Also run this many episodes of the checkpoint's own policy (its mode) from each initial
        /// condition, started as the final evaluation's first trials, and print whether each
        /// ended solved, when its task events happened, and min Q of the policy's action along
        /// it: the value the actor follows on the states it reaches itself.
        #[arg(long, default_value_t = 0, value_name = "N")]
        rollouts: usize,
        /// Read the checkpoint kept after N gradient steps (a run with `[training]
        /// keep_checkpoints = true`) instead of the cell's last periodic checkpoint.
        #[arg(long, value_name = "N")]
        step: Option<u64>,
        /// The run's output folder, if it was given to run-experiment as `--output` (default:
        /// the config's `output`).
        #[arg(long, value_name = "DIR")]
        output: Option<PathBuf>,
    },
    /// Print, per episode of a saved state policy, where the end-effector is after --step steps
    /// and what the robot touches then (geoms, forces, contact points and normals).
    ///
    /// The policy acts by its mode, from --condition, with the episode seeds `cog rollout
    /// --seed` uses, so the episodes are those of a rollout folder recorded with the same seed:
    /// read beside `scripts/chain_outcomes.py`, it says what holds an arm that commands a move
    /// and does not make it.
    Contacts {
        #[arg(long, value_name = "FILE")]
        policy: PathBuf,
        #[arg(long, value_enum)]
        task: TaskKind,
        #[arg(long, value_name = "NAME")]
        condition: String,
        #[arg(long, default_value_t = 30)]
        step: usize,
        #[arg(long, default_value_t = 0)]
        seed: u64,
        #[arg(long, default_value_t = 10)]
        episodes: u64,
    },
    /// How often a straight descent after the scripted top-drawer close passes the closed front,
    /// at several push heights (`[data.prior] push_drop`).
    ///
    /// From blocked 1: the scripted close until the drawer shuts, then straight down and a
    /// little back for 25 steps, the move the learned policies make there; passed = the
    /// end-effector below z 0.07. At the push site's height the gripper's servo box can catch
    /// on the front's top edge (results/README.md, session 34).
    PushProbe {
        /// Episodes per push height.
        #[arg(long, default_value_t = 60)]
        episodes: u64,
        #[arg(long, default_value_t = 7)]
        seed: u64,
    },
    /// Measure speed on this machine (one thread) and print a table.
    #[command(subcommand)]
    Bench(Bench),
}

#[derive(Subcommand)]
enum DatasetCmd {
    /// Size, episodes, success rates, reward counts and the metadata of a dataset.
    Info {
        #[arg(value_name = "FILE.npz")]
        file: PathBuf,
    },
}

#[derive(Subcommand)]
enum Bench {
    /// Physics steps (`mj_step`) per second.
    Physics {
        #[arg(long, default_value = "mjcf/test_scene.xml", value_name = "FILE.xml")]
        scene: PathBuf,
        /// Seconds to measure for.
        #[arg(long, default_value_t = 3.0)]
        seconds: f64,
    },
    /// Rendered frames per second (render + read back) at 48×48, 64×64 and 128×128.
    Render {
        #[arg(long, default_value = "mjcf/test_scene.xml", value_name = "FILE.xml")]
        scene: PathBuf,
        #[arg(long, default_value = "overview", value_name = "NAME")]
        camera: String,
        /// Image sizes to measure (square).
        #[arg(long, value_delimiter = ',', default_value = "48,64,128")]
        sizes: Vec<usize>,
        /// Seconds to measure each setting for.
        #[arg(long, default_value_t = 2.0)]
        seconds: f64,
    },
    /// Environment control steps per second for a task (physics + IK, and rendering, apart).
    Env {
        #[arg(long, value_enum, default_value_t = TaskKind::Drawer)]
        task: TaskKind,
        /// `state` (physics and control only) or `pixels` (plus the 48×48 agent image).
        #[arg(long, value_enum, default_value_t = ObsMode::State)]
        obs: ObsMode,
        /// Seconds to measure for.
        #[arg(long, default_value_t = 3.0)]
        seconds: f64,
    },
    /// Milliseconds per learner gradient step (CQL, SAC, BC) at batch 256, on random data.
    Learner {
        /// `pixels` (the paper's image network) or `state` (256×3 MLPs on a 10-dim vector).
        #[arg(long, default_value = "state", value_parser = ["pixels", "state"])]
        obs: String,
        /// libtorch intra-op threads.
        #[arg(long, default_value_t = 2)]
        threads: usize,
        /// Timed gradient steps per learner (after 2 warm-up steps).
        #[arg(long, default_value_t = 20)]
        steps: usize,
    },
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum Quality {
    Fast,
    Pretty,
}

impl From<Quality> for RenderQuality {
    fn from(q: Quality) -> Self {
        match q {
            Quality::Fast => RenderQuality::Fast,
            Quality::Pretty => RenderQuality::Pretty,
        }
    }
}

/// `X,Y` in metres, for `--target-jitter`.
fn parse_jitter(s: &str) -> std::result::Result<[f64; 2], String> {
    let two: Option<[f64; 2]> = s.split(',').map(|p| p.trim().parse::<f64>().ok()).collect::<Option<Vec<f64>>>().and_then(|v| v.try_into().ok());
    two.ok_or_else(|| format!("'{s}' is not two numbers X,Y (metres), e.g. 0.01,0.02"))
}

fn parse_policies(s: &str) -> Result<Vec<PolicyShare>> {
    s.split(',')
        .filter(|p| !p.trim().is_empty())
        .map(|p| {
            let (name, w) = p.split_once('=').map(|(n, w)| (n, Some(w))).unwrap_or((p, None));
            let weight = match w {
                Some(w) => w.trim().parse::<f64>().map_err(|_| anyhow::anyhow!("--policies: weight '{w}' of '{name}' is not a number"))?,
                None => 1.0,
            };
            Ok(PolicyShare { name: name.trim().to_string(), weight })
        })
        .collect()
}

#[allow(clippy::too_many_arguments)]
fn collect(task: TaskKind, kind: DataKind, obs: ObsMode, transitions: usize, seed: u64, policies: Option<String>, starts: Starts,
           episode_len: Option<usize>, workers: Option<usize>, reversal: Option<f64>, target_jitter: Option<[f64; 2]>, hold: cog::scripted::Hold, gripper_noise: Option<f64>, descent_aim: Option<f64>, motion_noise: Option<f64>, out: &Path) -> Result<()> {
    let policies = match policies {
        Some(p) => parse_policies(&p)?,
        None => default_policies(task, kind),
    };
    let options = cog::scripted::Options { reversal: reversal.unwrap_or(cog::scripted::REVERSAL), hold, push_drop: 0.0, gripper_noise, descent_aim, motion_noise };
    options.validate("--reversal")?;
    options.validate_gripper_noise("--gripper-noise")?;
    options.validate_motion_noise("--motion-noise")?;
    options.validate_descent_aim("--descent-aim")?;
    if descent_aim.is_some() && !cog::data::collect::mixture_reads(&policies, cog::scripted::reads_descent_aim) {
        anyhow::bail!("--descent-aim: only {} read it, and the mixture has none", cog::scripted::DESCENT_AIM_READERS);
    }
    if reversal.is_some() && !cog::data::collect::mixture_reads(&policies, cog::scripted::reads_reversal) {
        anyhow::bail!("--reversal: only the suboptimal openings read it, and the mixture has none (add drawer_open_suboptimal or close_top_open_bottom_suboptimal to --policies)");
    }
    let workers = workers.unwrap_or_else(|| std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1));
    if let Some(j) = target_jitter {
        cog::env::drawer::check_target_jitter(task, j, "--target-jitter")?;
    }
    let spec = CollectSpec { task, kind, obs, transitions, seed, policies, starts, episode_len: episode_len.unwrap_or(task.episode_len()), workers, options, target_jitter };
    let r = cog::data::collect::collect(&spec, out, std::io::IsTerminal::is_terminal(&std::io::stderr()))?;
    println!(
        "wrote {}: {} episodes, {} transitions in {:.1} s ({:.0} transitions/s, {} workers)",
        r.path.display(), r.episodes, r.transitions, r.seconds, r.transitions_per_second(), workers
    );
    println!("| policy | episodes | success rate |\n|---|---|---|");
    for p in &r.policies {
        if p.episodes > 0 {
            println!("| {} | {} | {:.1} % |", p.name, p.episodes, 100.0 * p.successes as f64 / p.episodes as f64);
        }
    }
    Ok(())
}

fn rollout(task: TaskKind, condition: &str, policy: &str, episodes: usize, seed: u64, size: usize, frames: bool, out: &Path) -> Result<()> {
    task.condition_index(condition)?;
    let mut env = Environment::new(task, ObsMode::State)?;
    let mut actor: Box<dyn Actor> = match policy.strip_prefix("scripted:") {
        Some(name) => Box::new(Scripted(cog::scripted::make(name)?)),
        None => {
            let p = cog::learn::Policy::load(std::path::Path::new(policy))
                .with_context(|| format!("--policy {policy}: not scripted:NAME and not a loadable policy file"))?;
            if p.meta.net.is_pixels() {
                env = Environment::new(task, ObsMode::Pixels)?;
            }
            Box::new(LearnedActor::deterministic(p))
        }
    };
    let opts = RolloutOptions { condition: condition.to_string(), episodes, seed, view_size: size, frames };
    let eps = cog::rollout::record(&mut env, actor.as_mut(), &opts, out)?;
    let ok = eps.iter().filter(|e| e.success_at_end).count();
    print!("wrote {} episodes under {} (task success at the end: {ok}/{}", eps.len(), out.display(), eps.len());
    let goals: Vec<bool> = eps.iter().filter_map(|e| e.own_goal).collect();
    if !goals.is_empty() {
        print!("; the scripted policy reached its own goal in {}/{}", goals.iter().filter(|&&g| g).count(), goals.len());
    }
    println!(")");
    Ok(())
}

#[allow(clippy::too_many_arguments)]
fn eval(checkpoint: &Path, task: TaskKind, condition: &str, trials: usize, seed: u64, episode_len: Option<usize>,
        rollouts: Option<PathBuf>, rollout_episodes: usize, stochastic: bool) -> Result<()> {
    task.condition_index(condition)?;
    let mut policy = cog::learn::Policy::load(checkpoint).with_context(|| format!("{}: cannot load the policy", checkpoint.display()))?;
    let obs = if policy.meta.net.is_pixels() { ObsMode::Pixels } else { ObsMode::State };
    let mut env = Environment::new(task, obs)?;
    if let Some(n) = episode_len {
        env.set_episode_len(n);
    }
    if obs == ObsMode::State && !policy.meta.net.obs_shape().contains(&(env.state_dim() as i64)) {
        anyhow::bail!("{}: the policy reads {:?} observations, task {} has {} state numbers", checkpoint.display(), policy.meta.net.obs_shape(), task.name(), env.state_dim());
    }
    let start = std::time::Instant::now();
    policy.reseed(seed);
    let k = evaluate(&mut env, &mut |o| act_policy(&mut policy, o, !stochastic), condition, trials, seed)?;
    println!(
        "{}: task {}, condition {condition}: success rate {:.3} ({k}/{trials} trials, seed {seed}, {} actions, {:.1} s)",
        checkpoint.display(), task.name(), k as f64 / trials as f64, if stochastic { "sampled" } else { "deterministic" },
        start.elapsed().as_secs_f64()
    );
    if let Some(dir) = rollouts {
        let opts = RolloutOptions { condition: condition.to_string(), episodes: rollout_episodes, seed, view_size: 256, frames: true };
        policy.reseed(seed);
        cog::rollout::record(&mut env, &mut LearnedActor { policy, deterministic: !stochastic }, &opts, &dir)?;
        println!("wrote {rollout_episodes} rollouts under {}", dir.display());
    }
    Ok(())
}

fn render_task(task: TaskKind, condition: &str, seed: u64, size: usize, quality: Quality, out: &PathBuf) -> Result<()> {
    let mut env = Environment::new(task, ObsMode::State)?;
    env.reset(condition, seed)?;
    let img = match quality {
        Quality::Pretty => env.render_view(size)?,
        Quality::Fast => {
            let model = env.sim.model.clone();
            Renderer::new(model, size, size, RenderQuality::Fast)?.render_camera(&mut env.sim.data, cog::env::AGENT_CAMERA)?
        }
    };
    img.save(out).with_context(|| format!("{}: cannot write the image", out.display()))?;
    println!("wrote {} ({size}x{size}, task {}, condition {condition}, seed {seed}, camera agent)", out.display(), task.name());
    Ok(())
}

fn render(scene: &PathBuf, camera: Option<&str>, size: usize, quality: Quality, out: &PathBuf) -> Result<()> {
    let model = Arc::new(Model::from_xml_path(scene)?);
    let mut data = Data::new(model.clone())?;
    let mut r = Renderer::new(model, size, size, quality.into())?;
    let img = match camera {
        Some(c) => r.render_camera(&mut data, c)?,
        None => r.render_overview(&mut data)?,
    };
    img.save(out).with_context(|| format!("{}: cannot write the image", out.display()))?;
    println!("wrote {} ({size}x{size}, {})", out.display(), camera.unwrap_or("overview camera"));
    Ok(())
}

fn bench(b: Bench) -> Result<()> {
    let machine = cog::bench::machine_description();
    match b {
        Bench::Physics { scene, seconds } => {
            let r = cog::bench::physics(&scene, Duration::from_secs_f64(seconds))?;
            println!("machine: {machine}");
            println!("| scene | mj_step per second (1 thread) |\n|---|---|");
            println!("| {} | {:.0} |", scene.display(), r);
        }
        Bench::Render { scene, camera, sizes, seconds } => {
            println!("machine: {machine}");
            println!("| scene | camera | size | quality | frames per second (1 thread) |\n|---|---|---|---|---|");
            for q in [RenderQuality::Fast, RenderQuality::Pretty] {
                for &s in &sizes {
                    let fps = cog::bench::render(&scene, Some(&camera), s, q, Duration::from_secs_f64(seconds))?;
                    println!("| {} | {camera} | {s}x{s} | {q:?} | {fps:.0} |", scene.display());
                }
            }
        }
        Bench::Env { task, obs, seconds } => {
            let r = cog::bench::env(task, obs, Duration::from_secs_f64(seconds))?;
            println!("machine: {machine}");
            println!("| task | observation | steps/s (1 thread) | of which physics+control | of which rendering |\n|---|---|---|---|---|");
            println!(
                "| {} | {} | {:.0} | {:.0} µs/step | {:.0} µs/step |",
                task.name(),
                obs.name(),
                r.steps_per_second,
                r.physics_us,
                r.render_us
            );
        }
        Bench::Learner { obs, threads, steps } => {
            let rows = cog::learn::bench::learner(obs == "pixels", threads, steps)?;
            println!("machine: {machine}");
            println!("| learner | observation | threads | ms per gradient step (batch 256, median) |\n|---|---|---|---|");
            for (name, ms) in rows {
                println!("| {name} | {obs} | {threads} | {ms:.1} |");
            }
            // This machine's speed varies over time (a shared host: its sgemm rate was seen at 114
            // and at 195 GFLOP/s per core on the same day), so the step times come with the rate.
            let (gflop, rate, floor) = cog::learn::bench::state_gemm_floor();
            println!("sgemm now, [1024x256]x[256x256] on {threads} threads: {rate:.0} GFLOP/s");
            if obs == "state" {
                println!("GEMM floor of a state CQL step: {gflop:.2} GFLOP in its fully connected layers / {rate:.0} GFLOP/s = {floor:.1} ms");
            }
        }
    }
    Ok(())
}

fn main() -> ExitCode {
    cog::learn::tune_allocator();
    cog::cli::quiet_broken_pipe();
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Render { scene, task, condition, seed, camera, size, quality, out } => match (scene, task) {
            (Some(scene), _) => render(&scene, camera.as_deref(), size, quality, &out),
            (None, Some(task)) => render_task(task, condition.as_deref().unwrap_or_default(), seed, size, quality, &out),
            (None, None) => unreachable!("clap requires --scene or --task"),
        },
        Command::Bench(b) => bench(b),
        Command::Contacts { policy, task, condition, step, seed, episodes } => {
            cog::rollout::contacts_at_step(&policy, task, &condition, step, seed, episodes).map(|s| print!("{s}"))
        }
        Command::PushProbe { episodes, seed } => (|| {
            for drop in [0.0, 0.006, 0.012, 0.018] {
                let r = cog::scripted::drawer::push_drop_probe(drop, episodes, seed)?;
                println!(
                    "push_drop {:.3}: {} of {episodes} shut, {} of those past the front (below z 0.07); mean ee y when shut {:.4}",
                    r.drop, r.shut, r.past_front, r.mean_shut_y
                );
            }
            Ok(())
        })(),
        Command::Collect { task, kind, obs, transitions, seed, policies, starts, episode_len, workers, reversal, target_jitter, hold, gripper_noise, descent_aim, motion_noise, out } => {
            collect(task, kind, obs, transitions, seed, policies, starts, episode_len, workers, reversal, target_jitter, hold, gripper_noise, descent_aim, motion_noise, &out)
        }
        Command::QProfile { config, method, seed, skill, rollouts, step, output } => (|| {
            let mut loaded = cog::experiment::config::Loaded::from_file(&config)?;
            if let Some(o) = output {
                loaded.config.output = Some(o);
            }
            let m: cog::experiment::config::Method = serde_json::from_value(serde_json::Value::String(method.clone()))
                .map_err(|_| anyhow::anyhow!("--method {method}: unknown (valid: cog, no_prior, bc_init, sac)"))?;
            print!("{}", cog::experiment::runner::q_profile(&loaded, m, seed, skill.as_deref(), rollouts, step)?);
            Ok(())
        })(),
        Command::Eval { checkpoint, task, condition, trials, seed, episode_len, rollouts, rollout_episodes, stochastic } => {
            eval(&checkpoint, task, &condition, trials, seed, episode_len, rollouts, rollout_episodes, stochastic)
        }
        Command::Dataset(DatasetCmd::Info { file }) => Dataset::open(&file).and_then(|d| d.info()).map(|s| {
            // A closed pipe (`cog dataset info F | head`) is not an error worth a panic.
            let _ = std::io::Write::write_all(&mut std::io::stdout().lock(), s.as_bytes());
        }),
        Command::Rollout { task, condition, policy, episodes, seed, size, no_frames, out } => {
            rollout(task, &condition, &policy, episodes, seed, size, !no_frames, &out)
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
