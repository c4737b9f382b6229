//! Motion primitives shared by the scripted policies: a plan is a list of goals (move towards a
//! point, drag a drawer to its end stop, wait with a gripper command, return to neutral), run one
//! control step at a time with proportional control on the end-effector position and yaw, plus
//! the policies' action noise.
//!
//! Points are re-read from the simulator every step (a grasp follows the object it aims at), and
//! each move ends when the end-effector is within its (randomised) threshold of the point, or after
//! its step limit; the plan then goes on with the next goal whatever happened (like the paper's
//! scripts, which do not check that a grasp held).

use super::Check;
use crate::env::robot::{down_relative_rpy, Gripper, ROTATION_SCALE, TRANSLATION_SCALE};
use crate::env::{Action, Environment, ACTION_DIM, GRIPPER_ACTION};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

/// Standard deviation of the Gaussian action noise (N(0, 0.1), the original code's scripts'); the
/// six motion dims' by default (`Options::motion_noise`), the gripper and neutral dims' always.
pub const NOISE_STD: f64 = 0.1;
/// Scripted actions are clipped to ±0.9 after the noise, as the original's were: dataset actions
/// at exactly ±1 sit where tanh saturates, so a tanh-Gaussian policy fitted to them (BC, and the
/// policy terms of CQL's log-sum-exp) gets unbounded log-densities.
pub const ACTION_CLIP: f64 = 0.9;
/// Proportional gain: action = GAIN · error / TRANSLATION_SCALE (then clipped).
pub const GAIN: f64 = 0.8;
/// Gain on the orientation error (roll, pitch towards 0, yaw towards the goal's yaw).
pub const ROT_GAIN: f64 = 0.7;
/// A move also waits for the yaw to be within this of its goal (rad).
const YAW_TOLERANCE: f64 = 0.15;

/// The gripper command of a goal.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Grip {
    Open,
    Close,
    /// Neither: the gripper keeps its latched state.
    Keep,
}

impl Grip {
    fn value(self) -> f64 {
        match self {
            Grip::Open => 1.0,
            Grip::Close => -1.0,
            Grip::Keep => 0.0,
        }
    }
}

/// The gripper command a goal sends: its `grip` while the latch is not there yet, then "keep"
/// (0) — as the original's scripts, whose gripper action is 0 but at the step that closes (−0.7)
/// or opens (+0.7). Sending "open" through a whole approach and "close" through a whole carry
/// made the data's gripper dimension two modes at ±0.75 with nothing between, and CQL's policy
/// at the grasp stayed in the "open" mode although its Q-function rated closing ~4 higher
/// (`cog q-profile`, results/README.md attempt S): gradient steps on the tanh-Gaussian cannot
/// cross the low-valued "keep" band between the modes.
fn grip_command(env: &Environment, grip: Grip) -> f64 {
    match (grip, env.sim.robot.gripper) {
        (Grip::Open, Gripper::Open) | (Grip::Close, Gripper::Closed) | (Grip::Keep, _) => 0.0,
        (g, _) => g.value(),
    }
}

/// Where a move goes. `z: Some(h)` replaces the point's height by `h` (absolute, m).
#[derive(Debug, Clone, Copy)]
pub enum Point {
    Fixed([f64; 3]),
    /// A body's position (xpos) plus an offset.
    Body { body: usize, offset: [f64; 3], z: Option<f64> },
    /// A site's position plus an offset.
    Site { site: usize, offset: [f64; 3], z: Option<f64> },
    /// Where the end-effector was when this goal began, plus an offset.
    Anchor { offset: [f64; 3], z: Option<f64> },
    /// The end-effector point that brings held `body`'s position to `to`: `to` plus the
    /// end-effector's current offset from the body (what a grasp off the body's centre, or a slip
    /// in the fingers, adds to a put-down).
    Carried { body: usize, to: [f64; 3] },
}

#[derive(Debug, Clone, Copy)]
pub enum Goal {
    /// Proportional moves towards `to` with the fingers' opening axis at `yaw` (rad from +y);
    /// done when within `within` m (and the yaw within tolerance), when the end-effector is no
    /// higher than `floor` (absolute, m; `f64::NEG_INFINITY` but for a grasp's descent onto a
    /// body it cannot get below, [`GraspParams::floor_z`]), or after `limit` steps. `speed` caps
    /// each translation action's magnitude (1 = 3 cm per step).
    Move { to: Point, yaw: f64, grip: Grip, within: f64, floor: f64, limit: usize, speed: f64 },
    /// Holds the end-effector where it was when the goal began, for `steps` steps.
    Wait { grip: Grip, steps: usize },
    /// Closes the gripper and holds the end-effector where the goal began until the fingers have
    /// stopped closing (the latch closed and the fingers no longer closing faster than
    /// [`SETTLED_FINGER_SPEED`]), or after `limit` steps: usually one step, the close, after which
    /// the fingers rebound off the object. Its end is a function of the state, as the drawer
    /// slides' is. To version 11 a grasp held still for a drawn 7–9 steps after the close, so the
    /// data both stayed and lifted at one and the same grip, mostly stayed, and COG's actor
    /// stalled there from blocked 2 (results/README.md, session 12).
    Squeeze { limit: usize },
    /// Opens the gripper and holds the end-effector where the goal began until the fingers have
    /// stopped opening (the latch open and the fingers no longer opening faster than
    /// [`SETTLED_FINGER_SPEED`]), or after `limit` steps: usually one step, the open. The
    /// release's counterpart of [`Goal::Squeeze`]: to version 13 a put-down held still for a
    /// fixed 4 steps after the open, so the data both stayed and rose with the fingers open
    /// around the bottle, mostly stayed, and COG's actor stalled there from blocked 2
    /// (results/README.md, session 19; `scripts/release_actions.py`).
    Release { limit: usize },
    /// The neutral action for `steps` steps (the arm servos to its neutral joint pose).
    Neutral { grip: Grip, steps: usize },
    /// Drags a drawer by `dy` along y from where the goal began (−: open, +: closed) with the
    /// fingers hooked in or pushing on it, until `until` holds (the drawer at its end stop: an
    /// `EventAbove` / `EventBelow` of its opened fraction), the end-effector is within 1 cm of the
    /// point, or after `limit` steps. Its end is a function of
    /// the state (the drawer's opened fraction is observed), not of a travel drawn per episode:
    /// at the same state the data never both pulls on and lets go (results/README.md, attempt
    /// "drawer, end stop"). `reverse`: the chance that a step's command along y is reversed
    /// (0 for every script but the suboptimal opening's dithered pull).
    Slide { dy: f64, yaw: f64, grip: Grip, until: Check, limit: usize, speed: f64, reverse: f64 },
    /// Takes no step: if `check` holds now, the plan skips the next `skip` goals (a grasp's
    /// retries, once the object has come up with the fingers), else it goes on with the next one.
    SkipIf { check: Check, skip: usize },
}

/// A move at full speed.
pub fn mv(to: Point, yaw: f64, grip: Grip, within: f64, limit: usize) -> Goal {
    Goal::Move { to, yaw, grip, within, floor: f64::NEG_INFINITY, limit, speed: 1.0 }
}

/// A body's xy at an absolute height.
pub fn above_body(body: usize, offset: [f64; 2], z: f64) -> Point {
    Point::Body { body, offset: [offset[0], offset[1], 0.0], z: Some(z) }
}

/// The point `dz`/absolute `z` straight above (or below) where the goal began.
pub fn vertical(z: f64) -> Point {
    Point::Anchor { offset: [0.0; 3], z: Some(z) }
}

pub fn resolve(env: &Environment, p: &Point, anchor: [f64; 3]) -> [f64; 3] {
    let (base, offset, z) = match *p {
        Point::Fixed(x) => return x,
        Point::Body { body, offset, z } => (env.sim.data.xpos(body), offset, z),
        Point::Site { site, offset, z } => (env.sim.data.site_xpos(site), offset, z),
        Point::Anchor { offset, z } => (anchor, offset, z),
        Point::Carried { body, to } => {
            let (e, b) = (ee(env), env.sim.data.xpos(body));
            return [to[0] + e[0] - b[0], to[1] + e[1] - b[1], to[2] + e[2] - b[2]];
        }
    };
    let mut out = [base[0] + offset[0], base[1] + offset[1], base[2] + offset[2]];
    if let Some(z) = z {
        out[2] = z;
    }
    out
}

/// Most steps of the return to neutral that ends every plan: where the skill ended, turn the
/// gripper back to its neutral yaw with ordinary rotation commands, holding the position (up to
/// `NEUTRAL_RETURN_STEPS − NEUTRAL_PRESS_STEPS` steps), then "press neutral" for up to
/// `NEUTRAL_PRESS_STEPS`, until the arm is there (the servos bring every joint back within 3–8
/// steps once the wrist is turned; the wrist alone needed 10–17 after version 10's drawer skills,
/// which turned it 90°; from version 11 the drawer scene's neutral yaw is theirs). Cutting the press at 8 with nothing else left the gripper ~28° off its neutral
/// orientation, so the drawer prior's skill ends were not the task's starts; pressing it all the
/// way filled the states next to neutral with "press neutral", where that action does nothing,
/// and the BC-initialised actor kept pressing it at the task's start; turning the wrist back
/// *after* the presses (version 5) held the arm beside the neutral pose with near-zero moves
/// while it turned, which a policy fitted there averages with the skills' first steps into a
/// near-zero move at the closed drawer's start (results/README.md, attempts "drawer, full
/// returns", "drawer, settle" and "drawer, turn first").
pub const NEUTRAL_RETURN_STEPS: usize = 30;
/// Steps of "press neutral" at most, after the wrist's turn.
pub const NEUTRAL_PRESS_STEPS: usize = 8;
/// Closing speed (m/s) below which a closed grip counts as settled ([`Goal::Squeeze`]): the
/// fingers close at ~0.3 m/s and, at the end of the close's control step, have overshot onto the
/// object and bounce back open (on a bottle they go on creeping open by ~1 mm per step).
pub const SETTLED_FINGER_SPEED: f64 = 0.01;
/// Yaw error (rad) below which the wrist's turn ends.
const SETTLE_YAW_TOLERANCE: f64 = 0.03;
/// Joint-angle error (rad) below which the arm counts as back at neutral.
const NEUTRAL_TOLERANCE: f64 = 0.03;

/// A list of goals run in order; after the last one the arm holds still where it is.
pub struct Plan {
    goals: Vec<Goal>,
    i: usize,
    t: usize,
    anchor: [f64; 3],
    yaw: f64,
    /// The step of the current "neutral" goal at which its presses began (`None` while the
    /// wrist is still turning back).
    press_from: Option<usize>,
    /// What to do once every goal is done.
    hold: super::Hold,
    /// `Options::gripper_noise`: the gripper dimension's noise (None: [`noisy`]'s).
    gripper_noise: Option<f64>,
    /// `Options::motion_noise`, resolved: the six motion dims' noise.
    motion_noise: f64,
}

impl Plan {
    /// `goals` run in order, then `options.hold` for the rest of the episode, with the action
    /// noise of `options.gripper_noise` and `options.motion_noise`.
    pub fn new(env: &Environment, goals: Vec<Goal>, options: &super::Options) -> Plan {
        Plan {
            goals,
            i: 0,
            t: 0,
            anchor: ee(env),
            yaw: env.sim.robot.neutral_yaw,
            press_from: None,
            hold: options.hold,
            gripper_noise: options.gripper_noise,
            motion_noise: options.motion_noise.unwrap_or(NOISE_STD),
        }
    }

    /// Index of the goal being run (`goals.len()` once all are done).
    pub fn stage(&self) -> usize {
        self.i
    }

    pub fn finished(&self) -> bool {
        self.i >= self.goals.len()
    }

    fn advance(&mut self, env: &Environment) {
        self.i += 1;
        self.t = 0;
        self.press_from = None;
        self.anchor = ee(env);
    }

    /// The next action, noise included.
    pub fn act(&mut self, env: &Environment, rng: &mut ChaCha8Rng) -> Action {
        let p = ee(env);
        let rpy = down_relative_rpy(&env.sim.data.site_xmat(env.sim.robot.ee_site()));
        let mut cmd = [0.0f64; ACTION_DIM];
        loop {
            let Some(goal) = self.goals.get(self.i).copied() else {
                // Done: by default hold still where the last goal left the arm (at neutral), the
                // gripper latched as it is. Not the neutral action: a skill's end state is the
                // next skill's (or the task's) start state, and idling there must not teach
                // "press neutral" at the very state the task data starts from. `Hold::Neutral`
                // presses it, as the original scripts did.
                match self.hold {
                    super::Hold::Still => steer(&mut cmd, p, self.anchor, 1.0),
                    super::Hold::Neutral => cmd[7] = super::HOLD_NEUTRAL_PRESS,
                }
                break;
            };
            match goal {
                Goal::Move { to, yaw, grip, within, floor, limit, speed } => {
                    let target = resolve(env, &to, self.anchor);
                    let reached = (dist3(p, target) < within && wrap(yaw - rpy[2]).abs() < YAW_TOLERANCE) || p[2] <= floor;
                    if reached || self.t >= limit {
                        self.advance(env);
                        continue;
                    }
                    self.yaw = yaw;
                    steer(&mut cmd, p, target, speed);
                    cmd[GRIPPER_ACTION] = grip_command(env, grip);
                }
                Goal::Slide { dy, yaw, grip, until, limit, speed, reverse } => {
                    let target = [self.anchor[0], self.anchor[1] + dy, self.anchor[2]];
                    if until.holds(env) || dist3(p, target) < 0.01 || self.t >= limit {
                        self.advance(env);
                        continue;
                    }
                    self.yaw = yaw;
                    steer(&mut cmd, p, target, speed);
                    // Drawn only where it can happen, so that the other scripts' streams are as before.
                    if reverse > 0.0 && rng.gen_bool(reverse) {
                        cmd[1] = -cmd[1];
                    }
                    cmd[GRIPPER_ACTION] = grip_command(env, grip);
                }
                Goal::SkipIf { check, skip } => {
                    if check.holds(env) {
                        self.i += skip;
                    }
                    self.advance(env);
                    continue;
                }
                Goal::Wait { grip, steps } => {
                    if self.t >= steps {
                        self.advance(env);
                        continue;
                    }
                    steer(&mut cmd, p, self.anchor, 1.0);
                    cmd[GRIPPER_ACTION] = grip_command(env, grip);
                }
                Goal::Squeeze { limit } => {
                    if grip_settled(env) || self.t >= limit {
                        self.advance(env);
                        continue;
                    }
                    steer(&mut cmd, p, self.anchor, 1.0);
                    cmd[GRIPPER_ACTION] = grip_command(env, Grip::Close);
                }
                Goal::Release { limit } => {
                    if grip_released(env) || self.t >= limit {
                        self.advance(env);
                        continue;
                    }
                    steer(&mut cmd, p, self.anchor, 1.0);
                    cmd[GRIPPER_ACTION] = grip_command(env, Grip::Open);
                }
                Goal::Neutral { grip, steps } => {
                    // First turn the wrist back to the neutral yaw where the skill ended (up to
                    // `steps − NEUTRAL_PRESS_STEPS` steps, holding the position), then press
                    // "neutral" (at most `NEUTRAL_PRESS_STEPS`) and stop once the arm is there:
                    // the idle steps that follow must not teach "press neutral" at the neutral
                    // pose itself, and the wrist's turn must not hold the arm beside it either.
                    let there = env.sim.robot.neutral_error(&env.sim.data) < NEUTRAL_TOLERANCE;
                    let turn_steps = steps.saturating_sub(NEUTRAL_PRESS_STEPS);
                    if self.press_from.is_none() && (self.t >= turn_steps || wrap(env.sim.robot.neutral_yaw - rpy[2]).abs() < SETTLE_YAW_TOLERANCE) {
                        self.press_from = Some(self.t);
                    }
                    let presses = self.press_from.map_or(0, |t0| self.t - t0);
                    if self.t >= steps || presses >= NEUTRAL_PRESS_STEPS || (presses > 0 && there) {
                        self.advance(env);
                        continue;
                    }
                    self.yaw = env.sim.robot.neutral_yaw;
                    cmd[GRIPPER_ACTION] = grip_command(env, grip);
                    if self.press_from.is_some() {
                        cmd[7] = 1.0;
                    } else {
                        steer(&mut cmd, p, self.anchor, 1.0);
                    }
                }
            }
            break;
        }
        if cmd[7] < 0.5 {
            // Keep the gripper pointing down, turned to the goal's yaw.
            cmd[3] = (ROT_GAIN * (0.0 - rpy[0]) / ROTATION_SCALE).clamp(-1.0, 1.0);
            cmd[4] = (ROT_GAIN * (0.0 - rpy[1]) / ROTATION_SCALE).clamp(-1.0, 1.0);
            cmd[5] = (ROT_GAIN * wrap(self.yaw - rpy[2]) / ROTATION_SCALE).clamp(-1.0, 1.0);
        }
        self.t += 1;
        match self.gripper_noise {
            None => noisy(&cmd, rng, self.motion_noise),
            Some(sd) => noisy_spread_gripper(&cmd, rng, self.motion_noise, sd),
        }
    }
}

/// The translation command that moves the end-effector from `p` towards `target`, each axis
/// clipped to ±`limit`.
fn steer(cmd: &mut [f64; ACTION_DIM], p: [f64; 3], target: [f64; 3], limit: f64) {
    for k in 0..3 {
        cmd[k] = (GAIN * (target[k] - p[k]) / TRANSLATION_SCALE).clamp(-limit, limit);
    }
}

/// Adds N(0, `motion_sd`) to the six motion dims and N(0, NOISE_STD) to the other two, and clips
/// to ±ACTION_CLIP; the gripper and neutral dims are kept inside the band of their command (open
/// > 0.5, close < -0.5, neither in between), so noise never flips the gripper or triggers a
/// neutral move. One standard normal draw per dim whatever `motion_sd` is, so at NOISE_STD the
/// actions are the default's bit for bit.
pub fn noisy(cmd: &[f64; ACTION_DIM], rng: &mut ChaCha8Rng, motion_sd: f64) -> Action {
    let (motion, band) = (Normal::new(0.0, motion_sd).unwrap(), Normal::new(0.0, NOISE_STD).unwrap());
    let mut a = [0.0f32; ACTION_DIM];
    for k in 0..ACTION_DIM {
        let v = cmd[k] + if k < 6 { motion.sample(rng) } else { band.sample(rng) };
        let v = if k < 6 {
            v.clamp(-ACTION_CLIP, ACTION_CLIP)
        } else if cmd[k] > 0.5 {
            v.clamp(0.6, ACTION_CLIP)
        } else if cmd[k] < -0.5 {
            v.clamp(-ACTION_CLIP, -0.6)
        } else {
            v.clamp(-0.4, 0.4)
        };
        a[k] = v as f32;
    }
    a
}

/// The gripper command's magnitude with [`noisy_spread_gripper`]: roboverse's scripts close with
/// −0.7 and open with +0.7.
pub const SPREAD_GRIP_COMMAND: f64 = 0.7;
/// How close to the latch's thresholds (±0.5) [`noisy_spread_gripper`] lets the gripper dimension
/// go: its bands are [−0.9, −0.51] (close), [−0.49, 0.49] (keep) and [0.51, 0.9] (open).
pub const SPREAD_GRIP_MARGIN: f64 = 0.01;

/// [`noisy`], but the gripper dimension's noise fills its three bands instead of leaving gaps
/// between them (`Options::gripper_noise`, not in the paper): a close or an open is
/// ±`SPREAD_GRIP_COMMAND` plus N(0, `sd`), a "keep" 0 plus N(0, `sd`), each clipped to within
/// `SPREAD_GRIP_MARGIN` of the thresholds, so noise still never flips the latch. With [`noisy`]'s
/// ±1 commands and N(0, 0.1) clipped to [0.6, 0.9] and [−0.4, 0.4], almost every close is −0.9
/// and no action of the data lies between −0.6 and −0.4, where pick-place's critics rate the
/// gripper command lower than at "keep" or the close; on data from this the valley is gone, but
/// the actors close no more often, less in most seeds (results/README.md, session 38). The
/// other dimensions are [`noisy`]'s (the same draws; the gripper's own noise is one draw more).
pub fn noisy_spread_gripper(cmd: &[f64; ACTION_DIM], rng: &mut ChaCha8Rng, motion_sd: f64, sd: f64) -> Action {
    let g = cmd[GRIPPER_ACTION];
    let mut a = noisy(cmd, rng, motion_sd);
    let n = Normal::new(0.0, sd).unwrap().sample(rng);
    let (lo, hi) = (0.5 + SPREAD_GRIP_MARGIN, 0.5 - SPREAD_GRIP_MARGIN);
    a[GRIPPER_ACTION] = if g > 0.5 {
        (SPREAD_GRIP_COMMAND + n).clamp(lo, ACTION_CLIP)
    } else if g < -0.5 {
        (-SPREAD_GRIP_COMMAND + n).clamp(-ACTION_CLIP, -lo)
    } else {
        (g + n).clamp(-hi, hi)
    } as f32;
    a
}

/// Whether a closed grip has settled: the latch closed and the fingers no longer closing faster
/// than [`SETTLED_FINGER_SPEED`] (where [`Goal::Squeeze`] ends).
pub fn grip_settled(env: &Environment) -> bool {
    env.sim.robot.gripper == Gripper::Closed && env.sim.robot.finger_opening_rate(&env.sim.data) > -SETTLED_FINGER_SPEED
}

/// Whether an opened grip has settled: the latch open and the fingers no longer opening faster
/// than [`SETTLED_FINGER_SPEED`] (where [`Goal::Release`] ends).
pub fn grip_released(env: &Environment) -> bool {
    env.sim.robot.gripper == Gripper::Open && env.sim.robot.finger_opening_rate(&env.sim.data) < SETTLED_FINGER_SPEED
}

pub fn ee(env: &Environment) -> [f64; 3] {
    env.sim.robot.ee_pos(&env.sim.data)
}

pub fn dist3(a: [f64; 3], b: [f64; 3]) -> f64 {
    (0..3).map(|i| (a[i] - b[i]).powi(2)).sum::<f64>().sqrt()
}

pub fn dist_xy(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

/// Wraps an angle to (-π, π].
pub fn wrap(a: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    let mut a = a % tau;
    if a > std::f64::consts::PI {
        a -= tau;
    } else if a <= -std::f64::consts::PI {
        a += tau;
    }
    a
}

/// A body's yaw about the vertical, reduced modulo `period` into (-period/2, period/2] (a cube
/// looks the same every π/2: the gripper turns by the least angle that lines up with its faces).
pub fn body_yaw(env: &Environment, body: usize, period: f64) -> f64 {
    let [w, x, y, z] = env.sim.data.xquat(body);
    let yaw = (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z));
    let mut r = yaw % period;
    if r > period / 2.0 {
        r -= period;
    } else if r <= -period / 2.0 {
        r += period;
    }
    r
}

/// A value of event `name` now; panics on an unknown name (a programming error).
pub fn event(env: &Environment, name: &str) -> f32 {
    let i = env.event_names().iter().position(|n| *n == name).unwrap_or_else(|| panic!("no event {name}"));
    env.events()[i]
}

/// N(mean, sd) clipped to [lo, hi].
pub fn gauss(rng: &mut ChaCha8Rng, mean: f64, sd: f64, lo: f64, hi: f64) -> f64 {
    (mean + sd * Normal::new(0.0, 1.0).unwrap().sample(rng)).clamp(lo, hi)
}

pub fn uniform(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
    if hi > lo {
        rng.gen_range(lo..=hi)
    } else {
        lo
    }
}

/// Top-down grasp of `body`: above it at `above_z`, descend to `grasp_z` (ee height) aiming at
/// its centre plus `aim` (xy error), close when within `close_within`, hold still until the
/// fingers have stopped closing ([`Goal::Squeeze`]), lift to `lift_z`. `yaw` is the fingers'
/// opening axis. `floor_z`: close, wherever the descent is, once the end-effector is this low
/// (a body taller than the pads stops the palm; `f64::NEG_INFINITY` for the others).
pub struct GraspParams {
    pub body: usize,
    pub yaw: f64,
    /// The approach's aim: the offset (m, x and y) from the body's centre it moves above.
    pub aim: [f64; 2],
    /// The descent's aim (m, x and y): `aim` unless the script draws its own.
    pub descent_aim: [f64; 2],
    pub above_z: f64,
    pub grasp_z: f64,
    pub close_within: f64,
    pub floor_z: f64,
    pub lift_z: f64,
}

/// Most steps of a grasp's squeeze (version 11's longest fixed squeeze).
pub const SQUEEZE_LIMIT: usize = 9;
/// Steps a [`Goal::Release`] holds at most (the fixed wait it replaced at version 14 was 4).
pub const RELEASE_LIMIT: usize = 6;

pub fn grasp(g: &GraspParams) -> Vec<Goal> {
    vec![
        mv(above_body(g.body, g.aim, g.above_z), g.yaw, Grip::Open, 0.02, 14),
        Goal::Move { to: above_body(g.body, g.descent_aim, g.grasp_z), yaw: g.yaw, grip: Grip::Open, within: g.close_within, floor: g.floor_z, limit: 10, speed: 0.6 },
        Goal::Squeeze { limit: SQUEEZE_LIMIT },
        mv(vertical(g.lift_z), g.yaw, Grip::Close, 0.02, 8),
    ]
}

/// How high above its grasp height (m) a grasp of [`grasp_with_retries`] first lifts before it
/// checks that the body came with it, and where a retry's open fingers re-aim before descending
/// again: a step or two at the descent's speed, clear of the cube's top (the pads reach ~15 mm
/// below the end-effector).
pub const RETRY_RISE: f64 = 0.03;
/// Goals per retry in [`grasp_with_retries`]: the check, the open, the re-aim, the descent, the
/// close, the short lift.
const RETRY_GOALS: usize = 6;

/// [`grasp`], but its lift stops `RETRY_RISE` above the grasp height, and if the body has not
/// come up with the fingers there (`caught` does not hold) the grasp is retried, once per entry
/// of `retries` at most: open ([`Goal::Release`]), re-aim `RETRY_RISE` above that attempt's grasp
/// height over the body (its own aim error, read from where the body is now), descend, close and
/// lift a little again. The full lift follows the first attempt that `caught` the body, or the
/// last. Not in the paper, whose Algorithm 1 lifts whatever the close caught.
pub fn grasp_with_retries(g: &GraspParams, retries: &[GraspParams], caught: Check) -> Vec<Goal> {
    let mut goals = grasp(g);
    let lift = goals.pop().expect("a grasp ends with its lift");
    goals.push(mv(vertical(g.grasp_z + RETRY_RISE), g.yaw, Grip::Close, 0.01, 3));
    for (k, r) in retries.iter().enumerate() {
        // Caught: skip this retry's remaining goals and every later retry's, to the lift.
        goals.push(Goal::SkipIf { check: caught, skip: RETRY_GOALS - 1 + RETRY_GOALS * (retries.len() - 1 - k) });
        goals.push(Goal::Release { limit: RELEASE_LIMIT });
        goals.push(mv(above_body(r.body, r.aim, r.grasp_z + RETRY_RISE), r.yaw, Grip::Open, 0.01, 4));
        goals.push(Goal::Move { to: above_body(r.body, r.aim, r.grasp_z), yaw: r.yaw, grip: Grip::Open, within: r.close_within, floor: r.floor_z, limit: 6, speed: 0.6 });
        goals.push(Goal::Squeeze { limit: SQUEEZE_LIMIT });
        goals.push(mv(vertical(r.grasp_z + RETRY_RISE), r.yaw, Grip::Close, 0.01, 3));
    }
    goals.push(lift);
    goals
}

/// Set held `body` down standing at `xy`, its centre at `rest_z` when it stands on the table:
/// carry it with its centre `lift` above that, lower it until it touches down (the target lies
/// 5 mm below its resting height, so the gripper opens within `open_within` of touching down or
/// after the move's last step), open and hold until the fingers have stopped opening
/// ([`Goal::Release`]), then rise straight up to `retreat_z` before anything else, so that the
/// fingers clear a tall body's top. Aimed at where the body goes, not the end-effector:
/// [`Point::Carried`].
pub fn put_down_body(body: usize, xy: [f64; 2], rest_z: f64, lift: f64, yaw: f64, open_within: f64, retreat_z: f64) -> Vec<Goal> {
    vec![
        mv(Point::Carried { body, to: [xy[0], xy[1], rest_z + lift] }, yaw, Grip::Close, 0.025, 14),
        mv(Point::Carried { body, to: [xy[0], xy[1], rest_z - 0.005] }, yaw, Grip::Close, open_within + 0.005, 10),
        Goal::Release { limit: RELEASE_LIMIT },
        mv(Point::Anchor { offset: [0.0; 3], z: Some(retreat_z) }, yaw, Grip::Open, 0.015, 6),
    ]
}

/// Carry what is held to above `xy` at `carry_z`, lower to `drop_z`, open when within
/// `open_within` of that point, wait `settle` steps open, back up a little.
pub fn put_down(xy: [f64; 2], yaw: f64, carry_z: f64, drop_z: f64, open_within: f64, settle: usize) -> Vec<Goal> {
    vec![
        mv(Point::Fixed([xy[0], xy[1], carry_z]), yaw, Grip::Close, 0.025, 14),
        mv(Point::Fixed([xy[0], xy[1], drop_z]), yaw, Grip::Close, open_within, 8),
        Goal::Wait { grip: Grip::Open, steps: settle },
        mv(Point::Anchor { offset: [0.0, 0.0, 0.04], z: None }, yaw, Grip::Open, 0.015, 3),
    ]
}
