//! Rollouts people can look at: for each episode, the frames as numbered PNGs (the agent's 48×48
//! view and a larger pretty view), a contact sheet, an animated GIF, and a CSV of per-step reward,
//! success and events. Used by `cog rollout` for scripted policies and by the experiment runner
//! for learned ones.

use crate::env::{Action, Environment, Observation};
use anyhow::{Context, Result};
use image::{imageops, Delay, Frame, RgbImage, RgbaImage};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Anything that picks actions: a scripted policy or a learned one.
pub trait Actor {
    fn reset(&mut self, env: &Environment, rng: &mut ChaCha8Rng) -> Result<()>;
    fn act(&mut self, env: &Environment, obs: &Observation, rng: &mut ChaCha8Rng) -> Result<Action>;
    /// For scripted policies: whether the episode reached the policy's own goal (its skill),
    /// which for prior-data skills is not the task's success.
    fn own_goal(&self, _env: &Environment) -> Option<bool> {
        None
    }
}

/// A scripted policy as an actor.
pub struct Scripted(pub Box<dyn crate::scripted::Policy>);

impl Actor for Scripted {
    fn reset(&mut self, env: &Environment, rng: &mut ChaCha8Rng) -> Result<()> {
        self.0.reset(env, rng);
        Ok(())
    }
    fn act(&mut self, env: &Environment, _: &Observation, rng: &mut ChaCha8Rng) -> Result<Action> {
        Ok(self.0.act(env, rng))
    }
    fn own_goal(&self, env: &Environment) -> Option<bool> {
        Some(self.0.succeeded(env))
    }
}

#[derive(Debug, Clone)]
pub struct RolloutOptions {
    pub condition: String,
    pub episodes: usize,
    pub seed: u64,
    /// Size of the pretty view (square).
    pub view_size: usize,
    /// Write every frame as a PNG (the contact sheet and GIF are always written).
    pub frames: bool,
}

/// Outcome of one recorded episode.
#[derive(Debug, Clone)]
pub struct EpisodeSummary {
    pub dir: PathBuf,
    pub seed: u64,
    pub steps: usize,
    pub return_: f32,
    pub success_at_end: bool,
    pub success_ever: bool,
    /// Scripted policies: whether the policy reached its own goal.
    pub own_goal: Option<bool>,
}

/// Runs `opts.episodes` episodes of `actor` from `opts.condition` and writes them under `out`.
pub fn record(env: &mut Environment, actor: &mut dyn Actor, opts: &RolloutOptions, out: &Path) -> Result<Vec<EpisodeSummary>> {
    std::fs::create_dir_all(out).with_context(|| format!("{}: cannot create the folder", out.display()))?;
    let mut summaries = Vec::new();
    for k in 0..opts.episodes {
        let seed = crate::data::collect::episode_seed(opts.seed, k as u64);
        let dir = out.join(format!("episode_{k:03}"));
        summaries.push(record_episode(env, actor, opts, seed, &dir)?);
    }
    let mut csv = String::from("episode,condition,seed,steps,return,success_at_end,success_ever,policy_goal_reached\n");
    for (k, s) in summaries.iter().enumerate() {
        let goal = s.own_goal.map(|g| (g as u8).to_string()).unwrap_or_default();
        writeln!(csv, "{k},{},{},{},{},{},{},{goal}", opts.condition, s.seed, s.steps, s.return_, s.success_at_end as u8, s.success_ever as u8)?;
    }
    write_atomic(&out.join("episodes.csv"), csv.as_bytes())?;
    Ok(summaries)
}

fn record_episode(env: &mut Environment, actor: &mut dyn Actor, opts: &RolloutOptions, seed: u64, dir: &Path) -> Result<EpisodeSummary> {
    if opts.frames {
        std::fs::create_dir_all(dir.join("agent"))?;
        std::fs::create_dir_all(dir.join("view"))?;
    } else {
        std::fs::create_dir_all(dir)?;
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut obs = env.reset(&opts.condition, seed)?;
    actor.reset(env, &mut rng)?;
    let names = env.event_names();
    // Each row: the step's outcome (events after it), the state the action was chosen in, the action.
    let states: Vec<String> = env.state_names().iter().map(|n| format!("s_{n}")).collect();
    let mut csv = format!("t,reward,success,{},{},a0,a1,a2,a3,a4,a5,a6,a7\n", names.join(","), states.join(","));
    let mut views = Vec::new();
    let mut capture = |env: &mut Environment, t: usize| -> Result<()> {
        let view = env.render_view(opts.view_size)?;
        if opts.frames {
            env.render_agent_view()?.save(dir.join(format!("agent/{t:04}.png")))?;
            view.save(dir.join(format!("view/{t:04}.png")))?;
        }
        views.push(view);
        Ok(())
    };
    capture(env, 0)?;
    let (mut ret, mut ever, mut last) = (0.0f32, false, false);
    let mut t = 0;
    while t < env.episode_len() {
        let a = actor.act(env, &obs, &mut rng)?;
        let state: Vec<String> = env.true_state().iter().map(|v| format!("{v:.4}")).collect();
        let step = env.step(&a)?;
        t += 1;
        ret += step.reward;
        ever |= step.success;
        last = step.success;
        let ev: Vec<String> = step.events.iter().map(|v| format!("{v:.4}")).collect();
        let act: Vec<String> = a.iter().map(|v| format!("{v:.4}")).collect();
        writeln!(csv, "{t},{},{},{},{},{}", step.reward, step.success as u8, ev.join(","), state.join(","), act.join(","))?;
        obs = step.observation;
        capture(env, t)?;
    }
    write_atomic(&dir.join("steps.csv"), csv.as_bytes())?;
    contact_sheet(&views, 128, 10)?.save(dir.join("contact_sheet.png"))?;
    write_gif(&views, &dir.join("episode.gif"))?;
    let own_goal = actor.own_goal(env);
    Ok(EpisodeSummary { dir: dir.to_path_buf(), seed, steps: t, return_: ret, success_at_end: last, success_ever: ever, own_goal })
}

/// A grid of at most 40 evenly spaced frames (first and last included), `tile` pixels each.
pub fn contact_sheet(frames: &[RgbImage], tile: u32, cols: u32) -> Result<RgbImage> {
    let n = frames.len().max(1);
    let shown = n.min(40);
    let pick: Vec<usize> = (0..shown).map(|i| if shown == 1 { 0 } else { i * (n - 1) / (shown - 1) }).collect();
    let cols = cols.min(shown as u32).max(1);
    let rows = (shown as u32).div_ceil(cols);
    let gap = 2;
    let mut sheet = RgbImage::from_pixel(cols * (tile + gap) + gap, rows * (tile + gap) + gap, image::Rgb([255, 255, 255]));
    for (k, &i) in pick.iter().enumerate() {
        let small = imageops::resize(&frames[i], tile, tile, imageops::FilterType::Triangle);
        let (c, r) = (k as u32 % cols, k as u32 / cols);
        imageops::replace(&mut sheet, &small, (gap + c * (tile + gap)) as i64, (gap + r * (tile + gap)) as i64);
    }
    Ok(sheet)
}

/// An animated GIF at 12.5 frames per second (half the control rate), looping.
pub fn write_gif(frames: &[RgbImage], path: &Path) -> Result<()> {
    let tmp = path.with_extension("gif.partial");
    {
        let file = std::fs::File::create(&tmp).with_context(|| format!("{}: cannot create", tmp.display()))?;
        let mut enc = image::codecs::gif::GifEncoder::new_with_speed(std::io::BufWriter::new(file), 20);
        enc.set_repeat(image::codecs::gif::Repeat::Infinite)?;
        for f in frames {
            let rgba: RgbaImage = image::DynamicImage::ImageRgb8(f.clone()).to_rgba8();
            enc.encode_frame(Frame::from_parts(rgba, 0, 0, Delay::from_numer_denom_ms(80, 1)))?;
        }
    }
    std::fs::rename(&tmp, path).with_context(|| format!("{}: cannot write", path.display()))?;
    Ok(())
}

/// Writes a file under a temporary name (`NAME.partial`), syncs it, then renames it into place;
/// a failed write leaves neither file behind.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let tmp = crate::data::npz::partial_path(path);
    let write = || -> std::io::Result<()> {
        let mut f = std::fs::File::create(&tmp)?;
        std::io::Write::write_all(&mut f, bytes)?;
        f.sync_all()
    };
    if let Err(e) = write() {
        let _ = std::fs::remove_file(&tmp);
        return Err(e).with_context(|| format!("{}: cannot write", tmp.display()));
    }
    std::fs::rename(&tmp, path).with_context(|| format!("cannot rename {} to {}", tmp.display(), path.display()))
}

/// Copies `from` to `to` as [`write_atomic`] writes: under the temporary name, then renamed.
pub fn copy_atomic(from: &Path, to: &Path) -> Result<()> {
    let tmp = crate::data::npz::partial_path(to);
    let copy = || -> std::io::Result<()> {
        std::fs::copy(from, &tmp)?;
        std::fs::File::open(&tmp)?.sync_all()
    };
    if let Err(e) = copy() {
        let _ = std::fs::remove_file(&tmp);
        return Err(e).with_context(|| format!("cannot copy {} to {}", from.display(), tmp.display()));
    }
    std::fs::rename(&tmp, to).with_context(|| format!("cannot rename {} to {}", tmp.display(), to.display()))
}

/// For `episodes` episodes of a saved policy (its mode, as the final evaluation takes it) from
/// `condition`, with the episode seeds `cog rollout --seed seed` uses: one line per episode with
/// the end-effector's position after `step` steps and every contact of a robot geom then (geom
/// and body names, normal force, point and normal). What holds an arm that commands a move and
/// does not make it (results/README.md, session 34).
pub fn contacts_at_step(policy: &Path, task: crate::env::TaskKind, condition: &str, step: usize, seed: u64, episodes: u64) -> Result<String> {
    use crate::mujoco::ObjKind;
    let mut p = crate::learn::Policy::load(policy)?;
    let mut env = Environment::new(task, crate::env::ObsMode::State)?;
    let robot = env.sim.robot_geoms()?;
    let ee = env.sim.model.site("ee")?;
    let mut out = String::new();
    for k in 0..episodes {
        let mut obs = env.reset(condition, crate::data::collect::episode_seed(seed, k))?;
        for _ in 0..step {
            let a = p.act(crate::learn::Obs::State(&obs.state), true)?;
            obs = env.step(&a)?.observation;
        }
        let m = &env.sim.model;
        let name = |g: usize| format!("{}/{}", m.name(ObjKind::Geom, g).unwrap_or(format!("geom {g}")), m.name(ObjKind::Body, m.geom_body(g)).unwrap_or_default());
        let touching: Vec<String> = env
            .sim
            .data
            .contacts()
            .iter()
            .filter(|c| robot.contains(&c.geom1) || robot.contains(&c.geom2))
            .map(|c| {
                let (q, n) = (c.pos, c.normal);
                format!("{} - {} {:.1} N at ({:.3} {:.3} {:.3}) normal ({:.2} {:.2} {:.2})", name(c.geom1), name(c.geom2), c.normal_force, q[0], q[1], q[2], n[0], n[1], n[2])
            })
            .collect();
        let x = env.sim.data.site_xpos(ee);
        writeln!(out, "episode {k}: ee {:.4} {:.4} {:.4}; robot contacts: {}", x[0], x[1], x[2], if touching.is_empty() { "none".into() } else { touching.join("; ") })?;
    }
    Ok(out)
}
