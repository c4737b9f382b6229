//! Environments in the dm_control style: a physics layer ([`Sim`]: model, data and the robot's
//! controller), a [`Task`] that sets up episodes and scores them, and an [`Environment`] loop that
//! applies each action for one control step (several physics steps).
//!
//! Action: 8 numbers in [-1, 1] — end-effector Δx, Δy, Δz (× [`robot::TRANSLATION_SCALE`] m),
//! Δroll, Δpitch, Δyaw (× [`robot::ROTATION_SCALE`] rad), gripper (> 0.5 open, < −0.5 close, else
//! hold), neutral (> 0.5 drives the arm towards its neutral joint pose, for [`NEUTRAL_PERIODS`]
//! control periods in this one step). Values outside
//! [-1, 1] are clipped; NaN or infinite values are refused with an error and nothing is simulated.
//!
//! Observation: the robot state (end-effector position (3), orientation quaternion w,x,y,z (4),
//! finger half-opening in m (1), gripper-open flag (1)), plus either a 48×48 RGB image from camera
//! `agent` (`pixels`, the paper's setting) or the task's true object/drawer state (`state`; see
//! each task's `state_names`).

pub mod drawer;
pub mod pick_place;
pub mod robot;
pub mod task;

pub use task::{Task, TaskKind};

use crate::mujoco::{Data, Model, RenderQuality, Renderer};
use anyhow::{bail, Context, Result};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use robot::{Gripper, Robot};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Control period (s): 25 Hz, the original's ~24 Hz rounded to whole 5 ms physics steps.
pub const CONTROL_PERIOD: f64 = 0.04;
/// How many control periods one "neutral" step lasts: the original's neutral action runs its
/// joint servos for 75 simulator steps after the step's usual 10 (roboverse `Widow250Env.step`
/// and `bullet.move_to_neutral`), so one press brings the arm most of the way home. With one
/// period per press the return took 10–17 presses (the wrist), and the presses filled the states
/// beside the neutral pose, where the learned policies then pressed it too (results/README.md,
/// attempts "drawer, full returns" and "drawer, fast neutral").
pub const NEUTRAL_PERIODS: f64 = 8.5;
pub const ACTION_DIM: usize = 8;
/// The gripper's action dimension: > 0.5 opens, < -0.5 closes, in between keeps the latch.
pub const GRIPPER_ACTION: usize = 6;
/// The "neutral" action dimension: > 0.5 sends the arm to its neutral pose (`NEUTRAL_PERIODS`).
pub const NEUTRAL_ACTION: usize = 7;
pub const ROBOT_STATE_DIM: usize = 9;
pub const ROBOT_STATE_NAMES: [&str; ROBOT_STATE_DIM] =
    ["ee_x", "ee_y", "ee_z", "ee_qw", "ee_qx", "ee_qy", "ee_qz", "finger_opening", "gripper_open"];
/// The agent's image size (the paper's 48×48).
pub const IMAGE_SIZE: usize = 48;
pub const AGENT_CAMERA: &str = "agent";

pub type Action = [f32; ACTION_DIM];

/// What the agent observes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum ObsMode {
    /// 48×48 RGB image plus the robot state (the paper's setting).
    Pixels,
    /// Robot state plus the true task state (affordable on a CPU).
    State,
}

impl ObsMode {
    /// The name configs and dataset metadata use: `pixels` or `state`.
    pub fn name(self) -> &'static str {
        match self {
            ObsMode::Pixels => "pixels",
            ObsMode::State => "state",
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct Observation {
    /// Robot state, see [`ROBOT_STATE_NAMES`].
    pub robot: [f32; ROBOT_STATE_DIM],
    /// `pixels`: IMAGE_SIZE×IMAGE_SIZE×3 RGB bytes, rows top-down. Empty in `state` mode.
    pub image: Vec<u8>,
    /// `state`: robot state followed by the task's state features. Empty in `pixels` mode.
    pub state: Vec<f32>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Step {
    pub observation: Observation,
    /// +1 while the task is solved, 0 otherwise.
    pub reward: f32,
    pub success: bool,
    /// The episode reached its fixed length (a time limit: there are no terminal states).
    pub truncated: bool,
    /// Event values in the order of [`Environment::event_names`].
    pub events: Vec<f32>,
}

/// The physics layer: model, data and the arm's controller.
pub struct Sim {
    pub model: Arc<Model>,
    pub data: Data,
    pub robot: Robot,
}

impl Sim {
    pub fn load(path: &Path) -> Result<Sim> {
        let model = Arc::new(Model::from_xml_path(path)?);
        let mut data = Data::new(model.clone())?;
        let mut robot = Robot::new(&model, CONTROL_PERIOD)?;
        robot.measure_neutral_yaw(&mut data);
        data.reset();
        Ok(Sim { model, data, robot })
    }

    /// Resets to a keyframe of the scene and puts the controller at rest there.
    pub fn reset_to(&mut self, key: &str) -> Result<()> {
        let k = self.model.keyframe(key)?;
        self.data.reset_keyframe(k);
        self.data.clear_warnings();
        self.robot.gripper = Gripper::Open;
        self.robot.sync_targets(&self.data);
        Ok(())
    }

    /// Sets a free joint's position and orientation (w, x, y, z) and zeroes its velocity.
    pub fn set_free_body(&mut self, joint: &str, pos: [f64; 3], quat: [f64; 4]) -> Result<()> {
        let j = self.model.joint(joint)?;
        let (qa, va) = (self.model.jnt_qposadr(j), self.model.jnt_dofadr(j));
        self.data.qpos_mut()[qa..qa + 3].copy_from_slice(&pos);
        self.data.qpos_mut()[qa + 3..qa + 7].copy_from_slice(&quat);
        self.data.qvel_mut()[va..va + 6].fill(0.0);
        Ok(())
    }

    /// Sets a slide or hinge joint and zeroes its velocity.
    pub fn set_joint(&mut self, joint: &str, value: f64) -> Result<()> {
        let j = self.model.joint(joint)?;
        let (qa, va) = (self.model.jnt_qposadr(j), self.model.jnt_dofadr(j));
        self.data.qpos_mut()[qa] = value;
        self.data.qvel_mut()[va] = 0.0;
        Ok(())
    }

    pub fn joint_value(&self, joint: usize) -> f64 {
        self.data.qpos()[self.model.jnt_qposadr(joint)]
    }

    /// Whether any contact touches both a geom of body set `a` and one of `b` (by geom ids).
    pub fn touching(&self, a: &[usize], b: &[usize]) -> bool {
        self.data
            .contact_pairs()
            .any(|(g1, g2)| (a.contains(&g1) && b.contains(&g2)) || (a.contains(&g2) && b.contains(&g1)))
    }

    /// All geoms of a body.
    pub fn body_geoms(&self, body: usize) -> Vec<usize> {
        (0..self.model.ngeom()).filter(|&g| self.model.geom_body(g) == body).collect()
    }

    /// All geoms of the robot (bodies below `base_link`).
    pub fn robot_geoms(&self) -> Result<Vec<usize>> {
        let base = self.model.body("base_link")?;
        let below = |mut b: usize| loop {
            if b == base {
                return true;
            }
            if b == 0 {
                return false;
            }
            b = self.model.body_parent(b);
        };
        Ok((0..self.model.ngeom()).filter(|&g| below(self.model.geom_body(g))).collect())
    }

    fn robot_state(&self) -> [f32; ROBOT_STATE_DIM] {
        let p = self.robot.ee_pos(&self.data);
        let q = self.robot.ee_quat(&self.data);
        [
            p[0] as f32,
            p[1] as f32,
            p[2] as f32,
            q[0] as f32,
            q[1] as f32,
            q[2] as f32,
            q[3] as f32,
            self.robot.finger_opening(&self.data) as f32,
            (self.robot.gripper == Gripper::Open) as u8 as f32,
        ]
    }
}

/// Where the scene files are: `$COG_MJCF_DIR`, else this checkout's `mjcf/`.
pub fn mjcf_dir() -> PathBuf {
    std::env::var_os("COG_MJCF_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/mjcf")))
}

pub fn make_task(kind: TaskKind, sim: &Sim) -> Result<Box<dyn Task>> {
    Ok(match kind {
        TaskKind::PickPlace => Box::new(pick_place::PickPlace::new(sim)?),
        TaskKind::Drawer => Box::new(drawer::Drawer::new(sim)?),
    })
}

/// One task in one scene, stepped at the control rate.
pub struct Environment {
    pub sim: Sim,
    task: Box<dyn Task>,
    obs_mode: ObsMode,
    agent_camera: usize,
    agent_view: Option<Renderer>,
    people_view: Option<Renderer>,
    substeps: usize,
    episode_len: usize,
    t: usize,
    condition: usize,
    rng: ChaCha8Rng,
    events: Vec<f32>,
}

impl Environment {
    pub fn new(kind: TaskKind, obs_mode: ObsMode) -> Result<Environment> {
        Self::from_scene(kind, obs_mode, &mjcf_dir().join(kind.scene_file()))
    }

    pub fn from_scene(kind: TaskKind, obs_mode: ObsMode, scene: &Path) -> Result<Environment> {
        let sim = Sim::load(scene)?;
        let task = make_task(kind, &sim)?;
        let agent_camera = sim.model.camera(AGENT_CAMERA)?;
        let agent_view = match obs_mode {
            ObsMode::Pixels => Some(Renderer::new(sim.model.clone(), IMAGE_SIZE, IMAGE_SIZE, RenderQuality::Fast)?),
            ObsMode::State => None,
        };
        let substeps = (CONTROL_PERIOD / sim.model.timestep()).round().max(1.0) as usize;
        Ok(Environment {
            sim,
            task,
            obs_mode,
            agent_camera,
            agent_view,
            people_view: None,
            substeps,
            episode_len: kind.episode_len(),
            t: 0,
            condition: 0,
            rng: ChaCha8Rng::seed_from_u64(0),
            events: Vec::new(),
        })
    }

    pub fn kind(&self) -> TaskKind {
        self.task.kind()
    }
    pub fn obs_mode(&self) -> ObsMode {
        self.obs_mode
    }
    pub fn episode_len(&self) -> usize {
        self.episode_len
    }
    pub fn set_episode_len(&mut self, n: usize) {
        self.episode_len = n.max(1);
    }
    /// Control steps taken in this episode.
    pub fn t(&self) -> usize {
        self.t
    }
    pub fn condition(&self) -> &'static str {
        self.kind().conditions()[self.condition]
    }
    pub fn event_names(&self) -> &'static [&'static str] {
        self.task.event_names()
    }
    /// Names of the `state` observation's entries.
    pub fn state_names(&self) -> Vec<&'static str> {
        ROBOT_STATE_NAMES.iter().copied().chain(self.task.state_names().iter().copied()).collect()
    }
    pub fn state_dim(&self) -> usize {
        ROBOT_STATE_DIM + self.task.state_names().len()
    }
    /// The low-dimensional state now (`state_names` order), whatever the observation mode.
    pub fn true_state(&self) -> Vec<f32> {
        let mut s = self.sim.robot_state().to_vec();
        self.task.state_features(&self.sim, &mut s);
        s
    }

    /// Widens or narrows where the task's object is placed in every later episode (drawer only:
    /// the target's half-widths in x and y, m; default `drawer::TARGET_JITTER`).
    pub fn set_target_jitter(&mut self, jitter: [f64; 2]) -> Result<()> {
        self.task.set_target_jitter(jitter)
    }

    /// Starts an episode from a named initial condition; the same seed gives the same episode.
    pub fn reset(&mut self, condition: &str, seed: u64) -> Result<Observation> {
        let c = self.kind().condition_index(condition)?;
        self.condition = c;
        self.rng = ChaCha8Rng::seed_from_u64(seed);
        self.task.set_up(&mut self.sim, c, &mut self.rng)?;
        self.sim.data.forward();
        self.sim.robot.sync_targets(&self.sim.data);
        self.t = 0;
        self.task.evaluate(&self.sim, &mut self.events);
        self.observe()
    }

    /// The current event values (see [`Environment::event_names`]).
    pub fn events(&self) -> &[f32] {
        &self.events
    }

    /// Applies one action for one control step.
    pub fn step(&mut self, action: &Action) -> Result<Step> {
        let mut a = [0.0f64; ACTION_DIM];
        for (i, &v) in action.iter().enumerate() {
            if !v.is_finite() {
                bail!("action[{i}] is {v}: actions must be finite numbers in [-1, 1]");
            }
            a[i] = (v as f64).clamp(-1.0, 1.0);
        }
        let neutral = a[NEUTRAL_ACTION] > 0.5;
        let sim = &mut self.sim;
        sim.robot.command(&sim.data, &a);
        let substeps = if neutral { (self.substeps as f64 * NEUTRAL_PERIODS).round() as usize } else { self.substeps };
        for k in 0..substeps {
            if neutral {
                sim.robot.servo_neutral(&mut sim.data);
            } else {
                sim.robot.servo(&mut sim.data, (k + 1) as f64 / self.substeps as f64);
            }
            sim.data
                .step()
                .with_context(|| format!("{} episode step {}", self.task.kind().name(), self.t))?;
        }
        if neutral {
            sim.robot.sync_targets(&sim.data);
        }
        self.t += 1;
        let success = self.task.evaluate(&self.sim, &mut self.events);
        Ok(Step {
            observation: self.observe()?,
            reward: success as u8 as f32,
            success,
            truncated: self.t >= self.episode_len,
            events: self.events.clone(),
        })
    }

    fn observe(&mut self) -> Result<Observation> {
        let robot = self.sim.robot_state();
        let mut obs = Observation { robot, image: Vec::new(), state: Vec::new() };
        match self.obs_mode {
            ObsMode::Pixels => {
                obs.image = vec![0u8; IMAGE_SIZE * IMAGE_SIZE * 3];
                let r = self.agent_view.as_mut().expect("pixel mode has a renderer");
                r.render_camera_id_into(&mut self.sim.data, self.agent_camera, &mut obs.image)?;
            }
            ObsMode::State => obs.state = self.true_state(),
        }
        Ok(obs)
    }

    /// The agent camera at `size`×`size` in the pretty setting, for people (rollouts, reports).
    pub fn render_view(&mut self, size: usize) -> Result<image::RgbImage> {
        let stale = self.people_view.as_ref().map_or(true, |r| r.width() != size);
        if stale {
            self.people_view = Some(Renderer::new(self.sim.model.clone(), size, size, RenderQuality::Pretty)?);
        }
        let r = self.people_view.as_mut().unwrap();
        Ok(r.render_camera(&mut self.sim.data, AGENT_CAMERA)?)
    }

    /// The agent's own 48×48 view as an image, in either observation mode.
    pub fn render_agent_view(&mut self) -> Result<image::RgbImage> {
        if self.agent_view.is_none() {
            self.agent_view = Some(Renderer::new(self.sim.model.clone(), IMAGE_SIZE, IMAGE_SIZE, RenderQuality::Fast)?);
        }
        Ok(self.agent_view.as_mut().unwrap().render_camera(&mut self.sim.data, AGENT_CAMERA)?)
    }
}
