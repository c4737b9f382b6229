//! Scripted policies: the experts and not-so-experts that collect the prior and task data
//! (Appendix A.1 of the paper). They read the true simulator state (privileged information) and
//! act through the same 8-number action interface as the learned policies.
//!
//! Every policy is a short plan of goals ([`motion`]) drawn afresh in `reset` (randomised grasp
//! heights, aim errors, thresholds, drop points), run with proportional control and N(0, 0.1)
//! action noise, and every plan ends with the neutral action, holding what it grasped where that
//! makes sense: the end states of one skill are the start states of the next (and of the task
//! data), which is what lets Q-learning stitch them.
//!
//! Use: `let s = spec(name)?; env.set_episode_len(s.episode_len); env.reset(condition, seed)`,
//! then `policy.reset(&env, rng)` and `policy.act` → `env.step` until truncated, then
//! `policy.succeeded(&env)`.

pub mod drawer;
pub mod motion;
pub mod pick_place;

use crate::env::{Action, Environment, TaskKind};
use anyhow::Result;
use motion::{Goal, Plan};
use rand_chacha::ChaCha8Rng;

/// A scripted behaviour for one episode at a time.
pub trait Policy: Send {
    /// The policy's name, as `make` takes it.
    fn name(&self) -> &'static str;
    /// Starts an episode; `env` has just been reset. Draw the episode's random thresholds here.
    fn reset(&mut self, env: &Environment, rng: &mut ChaCha8Rng);
    /// The next action (noise included, already clipped to [-1, 1]).
    fn act(&mut self, env: &Environment, rng: &mut ChaCha8Rng) -> Action;
    /// Whether the attempt achieved the policy's own goal, judged from the environment's events
    /// at the end of the episode (for success-rate reports and the tests' bands).
    fn succeeded(&self, env: &Environment) -> bool;
    /// Whether the script has run its last step (its return to neutral included): from here on
    /// it only holds still. The paper's scripts end the trajectory there (Algorithm 3, "End
    /// scripted trajectory"); datasets record where (`episode_lengths`). Never, for a policy
    /// without a script.
    fn finished(&self) -> bool {
        false
    }
}

/// Every policy `make` knows, pick-place first.
pub const NAMES: &[&str] = &[
    "grasp",
    "grasp_hold",
    "grasp_retry",
    "pick_place",
    "place",
    "drawer_open",
    "drawer_open_suboptimal",
    "drawer_close",
    "top_drawer_close",
    "close_top_open_bottom",
    "close_top_open_bottom_suboptimal",
    "close_top_open_bottom_direct",
    "move_obstruction",
    "grasp_distractor",
    "pick_place_distractor",
    "unhelpful",
    "take_target",
];

/// Version of what a collection records (the scripts' behaviour, the state layout), part of an
/// experiment's dataset key: raise it whenever a change makes the same seed collect different
/// data, so that `run-experiment` does not reuse a dataset collected by the old code.
/// 2: gripper commands only where they change the latch (`motion::grip_command`).
/// 3: pick-place's "object in gripper" starts the cube where scripted grasps leave it.
/// 4: the final return to neutral runs until the arm is there (up to 30 steps, was 8).
/// 5: the return presses "neutral" for at most 8 steps, then turns the wrist back with rotation
///    commands (30 steps in all at most).
/// 6: the return turns the wrist back first, where the skill ended, then presses "neutral" (at
///    most 8 steps, until the arm is there; 30 in all at most).
/// 7: the environment's "neutral" step lasts `env::NEUTRAL_PERIODS` control periods, as the
///    original's did (its return now takes 1–2 presses).
/// 8: the drawer pulls and pushes end when the drawer is at its end stop (a function of the
///    observed state), not after a travel drawn per episode.
/// 9: closing the bottom drawer pushes its bar from in front instead of from inside the gap
///    behind it (where openings start their pull).
/// 10: the bottle moves set the bottle down standing in the parked box (aimed at where the
///    bottle lands, lowered until it touches down, fingers raised clear before neutral), and the
///    bottle has torsional and rolling friction (condim 6 in mjcf/drawer.xml), so that the moves
///    end where the openings from the closed drawer start.
/// 11: the drawer scene's neutral pose has the fingers opening along x (wrist_rotate −90°), the
///    orientation every drawer skill works in, so that no drawer skill turns the wrist 90° and
///    back (~20 of its ~47 steps at version 10): the skills chained from blocked 2 took
///    131–157 steps against the 80 of an evaluation (tests/scripted.rs, `chain_lengths`).
/// 12: a grasp lifts as soon as its fingers have stopped closing (`motion::Goal::Squeeze`,
///    usually the step after the close), not after a squeeze of 7–9 steps drawn per episode: the
///    data mostly stayed where it also lifted, and COG's actor stalled there.
/// 13: the drawer openings and closings approach the handle at about the neutral height (0.175)
///    and descend there, so that from blocked 1 the open top drawer's floor stops them; at
///    version 12 the approach at 0.12 shoved the top drawer shut and blocked 1 did not block.
/// 14: the bottle moves' put-down rises as soon as the fingers have stopped opening
///    (`motion::Goal::Release`, usually the step after the open), not after a fixed wait of 4: the data
///    mostly stayed where it also rose, and COG's actor stalled there from blocked 2 on its own
///    prior (results/README.md, session 19).
/// 15: the bottle moves' grasp closes just above the height at which the palm meets the bottle's
///    top, and wherever the descent is once the end-effector is that low (`GraspParams::floor_z`):
///    to version 14 it aimed below that height, one move in six pressed on the top with the
///    fingers open until the approach's step limit, and COG's actor pressed there from blocked 2
///    (results/README.md, session 20). The bottle move's success 0.88 → 0.97.
///
/// Added without a raise, as no mixture that existed draws them (the others' streams are
/// unchanged): `drawer_open_suboptimal` and `close_top_open_bottom_suboptimal` (session 15),
/// for priors of one condition as the original's (results/README.md); `grasp_retry` (session 38),
/// for a pick-place prior whose grasps retry when the cube did not come up with them;
/// `close_top_open_bottom_direct` (session 40), the close-then-open that runs on from the close
/// into the opening without the neutral between, as the original's.
///
/// Up to 15 the version was one for both tasks; from here on each task's scripts have their own
/// (`scripts_version`), so a change to one task's scripts keeps the other task's cells.
pub const SCRIPTS_VERSION: u32 = 15;

/// The version of `task`'s scripts (see `SCRIPTS_VERSION`): part of its datasets' names and of
/// its cells' settings hashes.
pub fn scripts_version(task: TaskKind) -> u32 {
    match task {
        TaskKind::PickPlace => SCRIPTS_VERSION,
        TaskKind::Drawer => SCRIPTS_VERSION,
    }
}

/// What a policy is for: the task (scene) it runs in, the initial conditions it starts from (the
/// collector picks among them, e.g. uniformly), the episode length it needs, and whether its data
/// is task data (labelled with the task's reward) or reward-free prior data.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PolicySpec {
    pub task: TaskKind,
    pub conditions: &'static [&'static str],
    pub episode_len: usize,
    /// true: the task data (pick-place `place`, drawer `take_target`); false: prior data.
    pub task_data: bool,
}

const ALL_DRAWER: &[&str] = &["open_drawer", "closed_drawer", "blocked_top_open", "blocked_obstacle"];

/// The spec of policy `name`, or an error listing the valid names.
pub fn spec(name: &str) -> Result<PolicySpec> {
    use TaskKind::{Drawer, PickPlace};
    let s = |task: TaskKind, conditions: &'static [&'static str], task_data: bool| PolicySpec {
        task,
        conditions,
        episode_len: task.episode_len(),
        task_data,
    };
    Ok(match name {
        "grasp" => s(PickPlace, &["object_on_table"], false),
        "grasp_hold" => s(PickPlace, &["object_on_table"], false),
        "grasp_retry" => s(PickPlace, &["object_on_table"], false),
        "pick_place" => s(PickPlace, &["object_on_table"], false),
        "place" => s(PickPlace, &["object_in_gripper"], true),
        "drawer_open" => s(Drawer, &["closed_drawer"], false),
        "drawer_open_suboptimal" => s(Drawer, &["closed_drawer"], false),
        "drawer_close" => s(Drawer, &["open_drawer"], false),
        "top_drawer_close" => s(Drawer, &["blocked_top_open"], false),
        "close_top_open_bottom" => s(Drawer, &["blocked_top_open"], false),
        "close_top_open_bottom_suboptimal" => s(Drawer, &["blocked_top_open"], false),
        "close_top_open_bottom_direct" => s(Drawer, &["blocked_top_open"], false),
        "move_obstruction" => s(Drawer, &["blocked_obstacle"], false),
        "grasp_distractor" => s(Drawer, ALL_DRAWER, false),
        "pick_place_distractor" => s(Drawer, ALL_DRAWER, false),
        "unhelpful" => s(Drawer, &["closed_drawer", "blocked_top_open"], false),
        "take_target" => s(Drawer, &["open_drawer"], true),
        _ => anyhow::bail!("unknown scripted policy '{name}' (valid: {})", NAMES.join(", ")),
    })
}

/// What a collection may set about the scripts beyond which of them run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Options {
    /// The chance that a step of a suboptimal opening's dithered pull is a push
    /// (`drawer_open_suboptimal`, `close_top_open_bottom_suboptimal`); no other script reads it.
    pub reversal: f64,
    /// What every script does once its plan is done, for the rest of the fixed-length episode.
    pub hold: Hold,
    /// How far below the `top_drawer_push` site (m) the top drawer's closes push (0: at it; the
    /// scripts that close the top drawer, see `reads_push_drop`). Lower, the gripper's servo box
    /// ends the push below the closed front's top edge instead of over it (results/README.md,
    /// session 34).
    pub push_drop: f64,
    /// The standard deviation of the gripper dimension's noise where it fills the gripper's
    /// three bands ([`motion::noisy_spread_gripper`], not in the paper); `None`: N(0, 0.1) kept
    /// clear of the thresholds by 0.1 ([`motion::noisy`]).
    pub gripper_noise: Option<f64>,
    /// The standard deviation (m, per axis) of a grasp's descent aim, drawn apart from its
    /// approach's (the policies of `reads_descent_aim`; not in the paper): the
    /// approach still aims at the randomised point of Algorithm 1 (N(0, 6 mm)), the descent at a
    /// second draw, so a descent that starts off the target's centre moves back toward it (0:
    /// at the centre). `None`: the descent aims where the approach did (results/README.md,
    /// session 45).
    pub descent_aim: Option<f64>,
    /// The standard deviation of the noise on the six motion dims (translation and rotation)
    /// before the ±0.9 clip; `None`: [`motion::NOISE_STD`], N(0, 0.1) as in the original code's
    /// scripts. The paper's Algorithms 1–3 write N(0, 0.2). The gripper and neutral dims keep
    /// N(0, 0.1) inside their bands either way.
    pub motion_noise: Option<f64>,
}

/// The action of a script whose plan is done (its return to neutral included).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Deserialize, serde::Serialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Hold {
    /// Hold the arm still where the plan left it (at neutral), no neutral press: ours by
    /// default, so that idling there does not teach "press neutral" at the state the task
    /// data starts from.
    #[default]
    Still,
    /// Press "neutral" every step (0.7 in the neutral dimension, zeros elsewhere, before the
    /// noise), as roboverse's scripts do once `done` (e.g. `DrawerOpenTransfer`'s last branch:
    /// `neutral_action = [0.7]`) while the collection runs the episode to its fixed length.
    Neutral,
}

/// The neutral dimension's command in a [`Hold::Neutral`] hold (roboverse's value).
pub const HOLD_NEUTRAL_PRESS: f64 = 0.7;

impl Hold {
    pub fn name(self) -> &'static str {
        match self {
            Hold::Still => "still",
            Hold::Neutral => "neutral",
        }
    }
}

/// roboverse's `DrawerOpenTransferSuboptimal` pushes instead of pulling with probability ½ (read
/// there, see `drawer::drawer_open_suboptimal`).
pub const REVERSAL: f64 = 0.5;

impl Default for Options {
    fn default() -> Self {
        Options { reversal: REVERSAL, hold: Hold::Still, push_drop: 0.0, gripper_noise: None, descent_aim: None, motion_noise: None }
    }
}

impl Options {
    /// Checks the values, naming the field as `field` (e.g. "data.prior.reversal").
    pub fn validate(&self, field: &str) -> Result<()> {
        if !(0.0..1.0).contains(&self.reversal) {
            anyhow::bail!("{field}: {} is not a probability in [0, 1) (1 would never pull)", self.reversal);
        }
        Ok(())
    }

    /// Checks `gripper_noise`, naming the field as `field` (e.g. "data.prior.gripper_noise").
    pub fn validate_gripper_noise(&self, field: &str) -> Result<()> {
        check_noise_sd(field, self.gripper_noise, MAX_GRIPPER_NOISE, "for the default gripper noise")
    }

    /// Checks `motion_noise`, naming the field as `field` (e.g. "data.prior.motion_noise").
    pub fn validate_motion_noise(&self, field: &str) -> Result<()> {
        check_noise_sd(field, self.motion_noise, MAX_MOTION_NOISE, "for the original code's 0.1; the paper's appendix writes 0.2")
    }

    /// Checks `descent_aim`, naming the field as `field` (e.g. "data.task.descent_aim").
    pub fn validate_descent_aim(&self, field: &str) -> Result<()> {
        if let Some(sd) = self.descent_aim {
            if !(0.0..=MAX_DESCENT_AIM).contains(&sd) {
                anyhow::bail!("{field}: {sd} m is not a standard deviation in [0, {MAX_DESCENT_AIM}] (0 aims the descent at the target's centre; leave it out to aim it where the approach aimed)");
            }
        }
        Ok(())
    }

    /// Checks `push_drop`, naming the field as `field` (e.g. "data.prior.push_drop").
    pub fn validate_push_drop(&self, field: &str) -> Result<()> {
        if !(0.0..=MAX_PUSH_DROP).contains(&self.push_drop) {
            anyhow::bail!("{field}: {} m is not in [0, {MAX_PUSH_DROP}] (lower, the fingers would pass under the top drawer's front)", self.push_drop);
        }
        Ok(())
    }
}

/// A noise setting's check: `sd`, where set, is a standard deviation in (0, `max`]; `unset` says
/// what leaving it out gives.
fn check_noise_sd(field: &str, sd: Option<f64>, max: f64, unset: &str) -> Result<()> {
    if let Some(sd) = sd {
        if !(sd > 0.0 && sd <= max) {
            anyhow::bail!("{field}: {sd} is not a standard deviation in (0, {max}] (leave it out {unset})");
        }
    }
    Ok(())
}

/// The largest `Options::gripper_noise`: wider, most closes and keeps would sit at their bands' edges.
pub const MAX_GRIPPER_NOISE: f64 = 0.5;

/// The largest `Options::motion_noise`: wider, most large commands would sit at the ±0.9 clip.
pub const MAX_MOTION_NOISE: f64 = 0.5;

/// The largest `Options::push_drop` (m): 3 cm below the push site (`mjcf/drawer.xml`, 30 mm
/// above the drawer frame's origin) is the bottom edge of the top drawer's front (2 mm above it).
pub const MAX_PUSH_DROP: f64 = 0.03;

/// The largest `Options::descent_aim` (m): the approach's own aim error (`randomised_grasp`).
pub const MAX_DESCENT_AIM: f64 = 0.006;

/// Whether policy `name` reads `Options::descent_aim`: the drawer's task data's grasp of the
/// target, and pick-place's grasps of the object (the prior's `grasp` and `grasp_hold`, and
/// `pick_place`; not `grasp_retry`, whose retries aim where they re-approach).
pub fn reads_descent_aim(name: &str) -> bool {
    matches!(name, "take_target" | "grasp" | "grasp_hold" | "pick_place")
}

/// The scripts `reads_descent_aim` accepts, as the errors refusing the option name them.
pub const DESCENT_AIM_READERS: &str = "take_target (the drawer's task data) and pick-place's grasp, grasp_hold and pick_place";

/// Whether policy `name` reads `Options::push_drop` (it closes the top drawer).
pub fn reads_push_drop(name: &str) -> bool {
    matches!(name, "top_drawer_close" | "close_top_open_bottom" | "close_top_open_bottom_suboptimal" | "close_top_open_bottom_direct")
}

/// Whether policy `name` reads `Options::reversal`.
pub fn reads_reversal(name: &str) -> bool {
    matches!(name, "drawer_open_suboptimal" | "close_top_open_bottom_suboptimal")
}

/// Builds a policy by name with the default options; an unknown name is an error listing the
/// valid ones.
pub fn make(name: &str) -> Result<Box<dyn Policy>> {
    make_with(name, Options::default())
}

/// Builds a policy by name with `options`.
pub fn make_with(name: &str, options: Options) -> Result<Box<dyn Policy>> {
    spec(name)?;
    options.validate("options.reversal")?;
    options.validate_gripper_noise("options.gripper_noise")?;
    options.validate_motion_noise("options.motion_noise")?;
    let (name, build): (&'static str, Build) = match name {
        "grasp" => ("grasp", pick_place::grasp),
        "grasp_hold" => ("grasp_hold", pick_place::grasp_hold),
        "grasp_retry" => ("grasp_retry", pick_place::grasp_retry),
        "pick_place" => ("pick_place", pick_place::pick_place),
        "place" => ("place", pick_place::place),
        "drawer_open" => ("drawer_open", drawer::drawer_open),
        "drawer_open_suboptimal" => ("drawer_open_suboptimal", drawer::drawer_open_suboptimal),
        "drawer_close" => ("drawer_close", drawer::drawer_close),
        "top_drawer_close" => ("top_drawer_close", drawer::top_drawer_close),
        "close_top_open_bottom" => ("close_top_open_bottom", drawer::close_top_open_bottom),
        "close_top_open_bottom_suboptimal" => ("close_top_open_bottom_suboptimal", drawer::close_top_open_bottom_suboptimal),
        "close_top_open_bottom_direct" => ("close_top_open_bottom_direct", drawer::close_top_open_bottom_direct),
        "move_obstruction" => ("move_obstruction", drawer::move_obstruction),
        "grasp_distractor" => ("grasp_distractor", drawer::grasp_distractor),
        "pick_place_distractor" => ("pick_place_distractor", drawer::pick_place_distractor),
        "unhelpful" => ("unhelpful", drawer::unhelpful),
        "take_target" => ("take_target", drawer::take_target),
        _ => unreachable!("spec() accepted '{name}' but make() does not build it"),
    };
    Ok(Box::new(Scripted { name, build, options, plan: None, check: Check::Never }))
}

/// How a policy judges its own success at the end of the episode.
#[derive(Debug, Clone, Copy)]
pub enum Check {
    /// An event of the task is 1.
    Event(&'static str),
    /// An event is above / below a value.
    EventAbove(&'static str, f32),
    EventBelow(&'static str, f32),
    /// Both finger pads touch `body` and it is higher than `z`.
    Held { body: usize, z: f64 },
    /// `body` rests within `radius` (xy) of `xy`, below height `max_z`, and is not held.
    RestsNear { body: usize, xy: [f64; 2], radius: f64, max_z: f64 },
    /// `body` rests (below `max_z`, not held) inside the xy box.
    RestsIn { body: usize, low: [f64; 2], high: [f64; 2], max_z: f64 },
    Never,
}

impl Check {
    pub fn holds(&self, env: &Environment) -> bool {
        let held = |body: usize| {
            let m = &env.sim.model;
            let pads = [m.geom("left_pad").expect("left_pad"), m.geom("right_pad").expect("right_pad")];
            let geoms = env.sim.body_geoms(body);
            pads.iter().all(|&p| env.sim.touching(&[p], &geoms))
        };
        match *self {
            Check::Event(e) => motion::event(env, e) > 0.5,
            Check::EventAbove(e, v) => motion::event(env, e) > v,
            Check::EventBelow(e, v) => motion::event(env, e) < v,
            Check::Held { body, z } => held(body) && env.sim.data.xpos(body)[2] > z,
            Check::RestsNear { body, xy, radius, max_z } => {
                let p = env.sim.data.xpos(body);
                motion::dist_xy(p, [xy[0], xy[1], 0.0]) < radius && p[2] < max_z && !held(body)
            }
            Check::RestsIn { body, low, high, max_z } => {
                let p = env.sim.data.xpos(body);
                (0..2).all(|i| p[i] > low[i] && p[i] < high[i]) && p[2] < max_z && !held(body)
            }
            Check::Never => false,
        }
    }
}

/// Draws one episode's plan and success check from the freshly reset environment.
pub type Build = fn(&Environment, &mut ChaCha8Rng, &Options) -> (Vec<Goal>, Check);

/// A policy made of a plan builder: all scripted policies are one of these.
pub struct Scripted {
    name: &'static str,
    build: Build,
    options: Options,
    plan: Option<Plan>,
    check: Check,
}

impl Scripted {
    /// The goal being run (for tests and debugging).
    pub fn stage(&self) -> Option<usize> {
        self.plan.as_ref().map(|p| p.stage())
    }
}

impl Policy for Scripted {
    fn name(&self) -> &'static str {
        self.name
    }

    fn reset(&mut self, env: &Environment, rng: &mut ChaCha8Rng) {
        let (goals, check) = (self.build)(env, rng, &self.options);
        self.plan = Some(Plan::new(env, goals, &self.options));
        self.check = check;
    }

    fn act(&mut self, env: &Environment, rng: &mut ChaCha8Rng) -> Action {
        if self.plan.is_none() {
            self.reset(env, rng);
        }
        self.plan.as_mut().unwrap().act(env, rng)
    }

    fn succeeded(&self, env: &Environment) -> bool {
        self.check.holds(env)
    }

    fn finished(&self) -> bool {
        self.plan.as_ref().is_some_and(|p| p.finished())
    }
}

/// Looks up a name in the scene; the scenes are fixed, so a miss is a programming error.
pub(crate) fn body(env: &Environment, name: &str) -> usize {
    env.sim.model.body(name).unwrap_or_else(|e| panic!("scripted policy: {e}"))
}

pub(crate) fn site(env: &Environment, name: &str) -> usize {
    env.sim.model.site(name).unwrap_or_else(|e| panic!("scripted policy: {e}"))
}

pub(crate) fn numeric<const N: usize>(env: &Environment, name: &str) -> [f64; N] {
    let v = env.sim.model.numeric(name).unwrap_or_else(|e| panic!("scripted policy: {e}"));
    v.try_into().unwrap_or_else(|_| panic!("scripted policy: numeric {name} must have {N} numbers"))
}
