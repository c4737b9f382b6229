//! What a task is: the scene it uses, its named initial conditions, the task-specific part of the
//! state observation, success, and the named events the scripted policies and reports read.

use super::Sim;
use anyhow::{bail, Result};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// The two tasks of the paper's Table 1.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum TaskKind {
    /// Put the object in the tray (training condition: object already in the gripper).
    #[value(name = "pick_place")]
    PickPlace,
    /// Take the object out of the bottom drawer (training condition: drawer open).
    Drawer,
}

impl TaskKind {
    pub fn name(self) -> &'static str {
        match self {
            TaskKind::PickPlace => "pick_place",
            TaskKind::Drawer => "drawer",
        }
    }

    pub fn parse(s: &str) -> Result<TaskKind> {
        match s {
            "pick_place" => Ok(TaskKind::PickPlace),
            "drawer" => Ok(TaskKind::Drawer),
            _ => bail!("unknown task '{s}' (valid: pick_place, drawer)"),
        }
    }

    /// The MJCF scene file, relative to the `mjcf/` folder.
    pub fn scene_file(self) -> &'static str {
        match self {
            TaskKind::PickPlace => "pick_place.xml",
            TaskKind::Drawer => "drawer.xml",
        }
    }

    /// Initial conditions by name; the first is the one the task data is collected from.
    pub fn conditions(self) -> &'static [&'static str] {
        match self {
            TaskKind::PickPlace => &["object_in_gripper", "object_on_table"],
            TaskKind::Drawer => &["open_drawer", "closed_drawer", "blocked_top_open", "blocked_obstacle"],
        }
    }

    /// Index of a condition, or an error that lists the valid names.
    pub fn condition_index(self, name: &str) -> Result<usize> {
        match self.conditions().iter().position(|c| *c == name) {
            Some(i) => Ok(i),
            None => bail!(
                "unknown initial condition '{name}' for task {} (valid: {})",
                self.name(),
                self.conditions().join(", ")
            ),
        }
    }

    /// Episode length in control steps (the paper evaluates 40 for pick-place, 80 for drawer).
    pub fn episode_len(self) -> usize {
        match self {
            TaskKind::PickPlace => 40,
            TaskKind::Drawer => 80,
        }
    }
}

/// A task's behaviour on top of the physics: the parts that differ between tasks.
pub trait Task: Send {
    fn kind(&self) -> TaskKind;

    /// Puts the scene in initial condition `condition` (an index into `kind().conditions()`),
    /// with small random offsets drawn from `rng`. The arm starts at its neutral pose unless the
    /// condition says otherwise.
    fn set_up(&mut self, sim: &mut Sim, condition: usize, rng: &mut ChaCha8Rng) -> Result<()>;

    /// Sets the half-widths (m, x and y) of the uniform random offset of the object the task is
    /// about from its place in the scene, for every later `set_up`. Only the drawer task has one.
    fn set_target_jitter(&mut self, _jitter: [f64; 2]) -> Result<()> {
        bail!("task {} has no target jitter setting (only drawer has)", self.kind().name())
    }

    /// Names of the task part of the `state` observation, in order.
    fn state_names(&self) -> &'static [&'static str];
    /// Appends the task part of the `state` observation (true object and drawer state).
    fn state_features(&self, sim: &Sim, out: &mut Vec<f32>);

    /// Names of the events reported in every step's info, in order.
    fn event_names(&self) -> &'static [&'static str];
    /// Whether the task is solved now, and the current value of every event.
    fn evaluate(&self, sim: &Sim, events: &mut Vec<f32>) -> bool;
}
