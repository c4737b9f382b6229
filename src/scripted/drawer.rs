//! Drawer scene: drawer opening/closing (Algorithm 3), the obstruction, the distractors, the
//! unhelpful behaviour (prior data, never touching the target object), and `take_target` (the
//! task data).

use super::motion::{self, dist3, gauss, mv, put_down, uniform, vertical, Goal, Grip, Point};
use super::pick_place::{aim_descent, randomised_grasp, tray_drop};
use super::{body, numeric, site, Check, Options};
use crate::env::Environment;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use std::f64::consts::FRAC_PI_2;

/// Most steps of "neutral" between two skills of one plan (a full return here as well would run
/// close-top-then-open-bottom past the episode's 80 steps in most episodes).
const BETWEEN_STEPS: usize = 8;
/// Fingers' opening axis along x (yaw +90°): the closed fingers lie along the bar handle.
const ALONG_X: f64 = FRAC_PI_2;
/// How close the approach above a handle comes before the descent starts (m). At version 10 the
/// 90° wrist turn on the way gave the arm time to settle; without it, a 2 cm threshold let the
/// arm's lag carry it on by up to a centimetre, onto the top drawer, as the descent began.
const APPROACH_WITHIN: f64 = 0.008;
/// Safe travel height above the scene (ee z).
const TRAVEL_Z: f64 = 0.12;
/// Height (ee z) of the approach to above the bottom drawer's handle, about the neutral pose's
/// (0.17), as the original's opening keeps its height until it is over the handle: the fingertips
/// (15 mm below) clear the open top drawer's front (top edge 0.145), so from blocked 1 the descent
/// lands on the top drawer's floor, which lies over the handle. To version 12 the approach ran at
/// `TRAVEL_Z`, swept into that front and shoved the top drawer shut on its way, and an opening
/// started from blocked 1 opened the bottom drawer 19 times in 20: blocked 1 did not block.
const APPROACH_Z: f64 = 0.175;
/// How far a pull or push is aimed: past the drawers' 10 cm travel, so that it ends at the end
/// stop (`PULLED_OPEN`, `PUSHED_CLOSED`) unless the fingers slip or the step limit comes first.
const SLIDE: f64 = 0.13;
/// Opened fraction at which a pull ends (the end stop is 1; the task counts > 0.95 as open).
const PULLED_OPEN: f32 = 0.99;
/// How far in front of the hook point (the gap behind the bar) a push closing the bottom drawer
/// starts: the bar (radius 6 mm) is 2 cm in front of the hook point, the closed fingers' half
/// width ~1 cm, plus 1.5 cm clearance.
const IN_FRONT_OF_BAR: f64 = 0.045;
/// Opened fraction at which a push ends (the task counts < 0.05 as closed).
const PUSHED_CLOSED: f32 = 0.005;

/// Which way a hooked stroke goes.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Stroke {
    /// Opening: from the gap behind the bar, along −y to the open end stop.
    Pull,
    /// Closing: from in front of the bar, along +y to the closed stop.
    Push,
    /// The suboptimal opening's pull: as `Pull`, but each step's command along y is reversed
    /// with probability `Options::reversal` (½ unless set), for up to `DITHERED_STEPS` steps.
    Dithered { reversal: f64 },
}

/// Most steps of the dithered pull: its net travel is a random walk that the closed stop
/// reflects, so it opens the drawer only sometimes (the original's dithering ran until the drawer
/// was open or the episode ended); 40 lets close-then-open end inside 80 steps nearly always.
const DITHERED_STEPS: usize = 40;
/// The dithered pull's speed, as a fraction of the pulls' (0.5–0.8): at full speed its reversals
/// jerked the drawer so that the object inside slid against the fingers in 1.5 % of the episodes
/// (the prior never touches it).
const DITHERED_SPEED: f64 = 0.5;

/// Opening: hook the bottom drawer's bar handle with closed fingers lined up along it, above the
/// hook point, down into the gap behind the bar, pull along −y until the drawer is at its open end
/// stop, straight back up. Closing (`Stroke::Push`): the same, but down in front of the bar, push it
/// along +y until the drawer is at its closed stop, hold 2 steps (the drawer rebounds ~1 cm off
/// the stop unless held), straight up. Pushing from in front of the bar keeps the end of a close
/// 4.5 cm away from the state where an opening pulls (fingers in the gap of the closed drawer):
/// from the gap, the data held still or lifted there in 31 % of its transitions (version 8),
/// and a policy stalled there (results/README.md, attempt "drawer, push in front").
/// Randomised: position along the bar ±2 cm, depth 3–4 cm, the reach threshold, and the speed.
/// `Stroke::Dithered` hooks as the opening does and then dithers (see `drawer_open_suboptimal`).
fn hook_and_move(env: &Environment, rng: &mut ChaCha8Rng, stroke: Stroke) -> Vec<Goal> {
    hook_and_move_from(env, rng, stroke, APPROACH_Z)
}

/// `hook_and_move` whose approach to above the hook point runs at `approach_z` (ee z).
fn hook_and_move_from(env: &Environment, rng: &mut ChaCha8Rng, stroke: Stroke, approach_z: f64) -> Vec<Goal> {
    let hook = site(env, "bottom_handle_hook");
    let jx = uniform(rng, -0.02, 0.02);
    let depth = uniform(rng, 0.03, 0.04);
    let reach = gauss(rng, 0.012, 0.004, 0.004, 0.02);
    let opened = Check::EventAbove("bottom_drawer_open_fraction", PULLED_OPEN);
    // (dy, oy, until, limit, reverse, pace): pace scales the speed drawn below.
    let (dy, oy, until, limit, reverse, pace) = match stroke {
        Stroke::Pull => (-SLIDE, 0.0, opened, 14, 0.0, 1.0),
        Stroke::Push => (SLIDE, -IN_FRONT_OF_BAR, Check::EventBelow("bottom_drawer_open_fraction", PUSHED_CLOSED), 14, 0.0, 1.0),
        Stroke::Dithered { reversal } => (-SLIDE, 0.0, opened, DITHERED_STEPS, reversal, DITHERED_SPEED),
    };
    let speed = uniform(rng, 0.5, 0.8) * pace;
    let mut goals = vec![
        mv(Point::Site { site: hook, offset: [jx, oy, 0.0], z: Some(approach_z) }, ALONG_X, Grip::Close, APPROACH_WITHIN, 16),
        Goal::Move { to: Point::Site { site: hook, offset: [jx, oy, 0.0], z: Some(depth) }, yaw: ALONG_X, grip: Grip::Close, within: reach, floor: f64::NEG_INFINITY, limit: 10, speed: 0.7 },
        Goal::Slide { dy, yaw: ALONG_X, grip: Grip::Close, until, limit, speed, reverse },
    ];
    if stroke == Stroke::Push {
        goals.push(Goal::Wait { grip: Grip::Keep, steps: 2 });
    }
    // Straight up (moving in y now would drag the drawer back).
    goals.push(mv(vertical(TRAVEL_Z), ALONG_X, Grip::Close, 0.02, 8));
    goals
}

/// Push the open top drawer closed with closed fingers, 3 cm in front of its front face, at
/// `drop` below the push site; then back off 4 cm and up 3 cm.
fn push_top_closed(env: &Environment, rng: &mut ChaCha8Rng, drop: f64) -> Vec<Goal> {
    let mut goals = push_top(env, rng, drop);
    goals.push(mv(Point::Anchor { offset: [0.0, -0.04, 0.03], z: None }, ALONG_X, Grip::Close, 0.02, 6));
    goals
}

/// The push of `push_top_closed` alone, ending where the drawer shut.
fn push_top(env: &Environment, rng: &mut ChaCha8Rng, drop: f64) -> Vec<Goal> {
    let push = site(env, "top_drawer_push");
    let jx = uniform(rng, -0.03, 0.03);
    let reach = gauss(rng, 0.012, 0.004, 0.004, 0.02);
    let until = Check::EventBelow("top_drawer_open_fraction", PUSHED_CLOSED);
    let speed = uniform(rng, 0.5, 0.8);
    let front = Point::Site { site: push, offset: [jx, -0.03, -drop], z: None };
    let above = Point::Site { site: push, offset: [jx, -0.03, 0.04 - drop], z: None };
    vec![
        mv(above, ALONG_X, Grip::Close, 0.02, 16),
        Goal::Move { to: front, yaw: ALONG_X, grip: Grip::Close, within: reach, floor: f64::NEG_INFINITY, limit: 8, speed: 0.7 },
        // The fingers start 3 cm in front of the drawer face.
        Goal::Slide { dy: SLIDE + 0.03, yaw: ALONG_X, grip: Grip::Close, until, limit: 14, speed, reverse: 0.0 },
    ]
}

fn finish(mut goals: Vec<Goal>, grip: Grip) -> Vec<Goal> {
    goals.push(Goal::Neutral { grip, steps: super::motion::NEUTRAL_RETURN_STEPS });
    goals
}

/// Algorithm 3, opening: from the closed drawer, hook, pull along −y, release, neutral.
pub fn drawer_open(env: &Environment, rng: &mut ChaCha8Rng, _: &Options) -> (Vec<Goal>, Check) {
    (finish(hook_and_move(env, rng, Stroke::Pull), Grip::Open), Check::EventAbove("bottom_drawer_open_fraction", 0.95))
}

/// The suboptimal opening of the original's per-condition priors (roboverse's
/// `DrawerOpenTransferSuboptimal`, read there, not copied): from the closed drawer, the opening's
/// approach and hook, then a pull at half the pulls' speed whose direction each step is a coin
/// flip (a push with probability `Options::reversal`, ½ as the original's), until the drawer is
/// open or `DITHERED_STEPS` have passed; straight up, neutral. Mixed with `drawer_open`, a prior of this one condition has partial success, as the
/// paper's 40–50 %, and at the hooked handle holds both directions: behaviour cloning imitates
/// their mixture, Q-learning can tell the pull that leads on to the task's start from the push.
/// Not in the paper's mixture (`default_policies`).
pub fn drawer_open_suboptimal(env: &Environment, rng: &mut ChaCha8Rng, opts: &Options) -> (Vec<Goal>, Check) {
    (finish(hook_and_move(env, rng, Stroke::Dithered { reversal: opts.reversal }), Grip::Open), Check::EventAbove("bottom_drawer_open_fraction", 0.95))
}

/// Algorithm 3, closing: from the open drawer, hook, push along +y, release, neutral.
pub fn drawer_close(env: &Environment, rng: &mut ChaCha8Rng, _: &Options) -> (Vec<Goal>, Check) {
    (finish(hook_and_move(env, rng, Stroke::Push), Grip::Open), Check::EventBelow("bottom_drawer_open_fraction", 0.05))
}

/// From blocked 1: push the top drawer closed, neutral.
pub fn top_drawer_close(env: &Environment, rng: &mut ChaCha8Rng, opts: &Options) -> (Vec<Goal>, Check) {
    (finish(push_top_closed(env, rng, opts.push_drop), Grip::Open), Check::Event("top_drawer_closed"))
}

/// Close the top drawer, neutral (= the closed-drawer start), then open the bottom one with `stroke`.
fn close_top_then_open(env: &Environment, rng: &mut ChaCha8Rng, stroke: Stroke, drop: f64) -> (Vec<Goal>, Check) {
    let mut goals = push_top_closed(env, rng, drop);
    goals.push(Goal::Neutral { grip: Grip::Open, steps: BETWEEN_STEPS });
    goals.extend(hook_and_move(env, rng, stroke));
    (finish(goals, Grip::Open), Check::EventAbove("bottom_drawer_open_fraction", 0.95))
}

/// From blocked 1: close the top drawer, neutral (= the closed-drawer start), open the bottom one.
pub fn close_top_open_bottom(env: &Environment, rng: &mut ChaCha8Rng, opts: &Options) -> (Vec<Goal>, Check) {
    close_top_then_open(env, rng, Stroke::Pull, opts.push_drop)
}

/// From blocked 1, as roboverse's `DrawerCloseOpenTransfer` runs it (read there, not copied):
/// close the top drawer, then straight on into the opening — no back-off, no neutral between —
/// whose approach runs at the push's height to above the hook point, then down into the gap.
/// The fingers leave the shut front backwards, so the gripper's servo box, which may overhang
/// the front's top edge after the push, slides off it before the descent (the straight descent
/// that COG's actor took from the push's end instead caught it there: results/README.md,
/// session 34). Not in the default mixture (`default_policies`).
pub fn close_top_open_bottom_direct(env: &Environment, rng: &mut ChaCha8Rng, opts: &Options) -> (Vec<Goal>, Check) {
    let push_z = env.sim.data.site_xpos(site(env, "top_drawer_push"))[2] - opts.push_drop;
    let mut goals = push_top(env, rng, opts.push_drop);
    goals.extend(hook_and_move_from(env, rng, Stroke::Pull, push_z));
    (finish(goals, Grip::Open), Check::EventAbove("bottom_drawer_open_fraction", 0.95))
}

/// The suboptimal close-then-open of the original's blocked-1 prior (roboverse's
/// `DrawerCloseOpenTransferSuboptimal`: its bottom opening is the suboptimal one): from blocked 1,
/// close the top drawer, neutral, then the dithered pull of `drawer_open_suboptimal`.
pub fn close_top_open_bottom_suboptimal(env: &Environment, rng: &mut ChaCha8Rng, opts: &Options) -> (Vec<Goal>, Check) {
    close_top_then_open(env, rng, Stroke::Dithered { reversal: opts.reversal }, opts.push_drop)
}

/// From blocked 2: grasp the bottle (fingers along x, clear of the handle), lift it over the
/// distractors, set it down in the parked box (where it stands in the other conditions), neutral.
pub fn move_obstruction(env: &Environment, rng: &mut ChaCha8Rng, _: &Options) -> (Vec<Goal>, Check) {
    let bottle = body(env, "obstruction");
    let lo: [f64; 2] = numeric(env, "obstruction_parked_low");
    let hi: [f64; 2] = numeric(env, "obstruction_parked_high");
    let mut g = randomised_grasp(rng, bottle, ALONG_X, 0.06, 0.16);
    // The bottle (10 cm) is taller than the pads reach above the end-effector, so the palm meets
    // its top first: the end-effector gets no lower than `reach` (7.5 cm standing). Close just
    // above it, the pads over the bottle's upper 3–4 cm, and at the latest 2 mm above it (a fast
    // descent overshoots the close window). To version 14 the approach aimed at 5.5–8.5 cm and
    // closed within 0.4–2.5 cm of that, so one move in six pressed on the top until the
    // approach's step limit and then closed: at the same state the data mostly did not close,
    // and COG's actor pressed there from blocked 2 (results/README.md, session 20).
    let ee_to_palm = dist3(env.sim.data.site_xpos(env.sim.robot.ee_site()), env.sim.data.site_xpos(site(env, "palm")));
    let reach = env.sim.data.site_xpos(site(env, "obstruction_top"))[2] - ee_to_palm;
    g.grasp_z = reach + gauss(rng, 0.004, 0.002, 0.001, 0.008);
    g.close_within = gauss(rng, 0.005, 0.002, 0.002, 0.009);
    g.floor_z = reach + 0.002;
    g.above_z = uniform(rng, 0.14, 0.16);
    let mut goals = motion::grasp(&g);
    let xy = [uniform(rng, lo[0], hi[0]), uniform(rng, lo[1], hi[1])];
    // Stood up where the openings' starts park it (results/README.md, scripts version 10).
    let rest_z = env.sim.data.xpos(bottle)[2];
    goals.extend(motion::put_down_body(bottle, xy, rest_z, uniform(rng, 0.07, 0.09), g.yaw, gauss(rng, 0.004, 0.002, 0.001, 0.008), g.above_z));
    (finish(goals, Grip::Open), Check::Event("obstruction_cleared"))
}

/// Which distractor, its grasp (cube: turn to its faces; cylinder: fingers along x, away from
/// the parked bottle), and its resting height.
fn distractor_grasp(env: &Environment, rng: &mut ChaCha8Rng) -> (usize, motion::GraspParams, f64) {
    let i = rng.gen_range(0..2usize);
    let b = body(env, if i == 0 { "distractor_0" } else { "distractor_1" });
    let half: [f64; 2] = numeric(env, "distractor_half_height");
    let yaw = if i == 0 { ALONG_X } else { motion::body_yaw(env, b, FRAC_PI_2) };
    let low_z = (half[i] + 0.0025).max(env.sim.robot.workspace_low[2]);
    (b, randomised_grasp(rng, b, yaw, low_z, 0.14), half[i])
}

/// Grasp one of the distractors, lift it, return to neutral holding it.
pub fn grasp_distractor(env: &Environment, rng: &mut ChaCha8Rng, _: &Options) -> (Vec<Goal>, Check) {
    let (b, g, half) = distractor_grasp(env, rng);
    (finish(motion::grasp(&g), Grip::Close), Check::Held { body: b, z: half + 0.05 })
}

/// Grasp a distractor and put it in the tray (half the time) or elsewhere on the table off the
/// bottom drawer's path and clear of the bottle and the tray; neutral.
pub fn pick_place_distractor(env: &Environment, rng: &mut ChaCha8Rng, _: &Options) -> (Vec<Goal>, Check) {
    let (b, g, half) = distractor_grasp(env, rng);
    let mut goals = motion::grasp(&g);
    let check = if rng.gen_bool(0.5) {
        let (_, drop) = tray_drop(env, rng, g.yaw);
        goals.extend(drop);
        let t = env.sim.data.site_xpos(site(env, "tray_center"));
        let [radius, max_z]: [f64; 2] = numeric(env, "tray_success");
        Check::RestsNear { body: b, xy: [t[0], t[1]], radius, max_z }
    } else {
        let bottle = env.sim.data.xpos(body(env, "obstruction"));
        let mut xy = [0.34, -0.07];
        for _ in 0..100 {
            let p = [uniform(rng, 0.30, 0.38), uniform(rng, -0.14, -0.03)];
            if motion::dist_xy([p[0], p[1], 0.0], bottle) > 0.075 {
                xy = p;
                break;
            }
        }
        goals.extend(put_down(xy, g.yaw, 0.14, g.grasp_z + uniform(rng, 0.005, 0.04), gauss(rng, 0.015, 0.005, 0.005, 0.03), 3));
        Check::RestsNear { body: b, xy, radius: 0.05, max_z: half + 0.01 }
    };
    (finish(goals, Grip::Open), check)
}

/// Unhelpful behaviour: put a distractor down in front of the closed bottom drawer (in its
/// path, blocking it); neutral. Success: the distractor rests in the drawer's path.
pub fn unhelpful(env: &Environment, rng: &mut ChaCha8Rng, _: &Options) -> (Vec<Goal>, Check) {
    let (b, g, half) = distractor_grasp(env, rng);
    let mut goals = motion::grasp(&g);
    // In front of the handle (y 0.105) and clear of an open top drawer's floor (y > 0.05).
    let xy = [uniform(rng, 0.29, 0.37), uniform(rng, 0.015, 0.04)];
    goals.extend(put_down(xy, g.yaw, 0.14, g.grasp_z + uniform(rng, 0.005, 0.02), gauss(rng, 0.015, 0.005, 0.005, 0.03), 3));
    let path = Check::RestsIn { body: b, low: [0.24, -0.025], high: [0.42, 0.145], max_z: half + 0.01 };
    (finish(goals, Grip::Open), path)
}

/// The task data: from the open drawer, grasp the target (fingers along x, between the drawer's
/// side walls), lift it out, return to neutral holding it. With `Options::descent_aim` the
/// descent aims at its own draw (after every draw of the grasp, so that without it the episode
/// is the same). Success: the task's `target_taken`.
pub fn take_target(env: &Environment, rng: &mut ChaCha8Rng, opts: &Options) -> (Vec<Goal>, Check) {
    let target = body(env, "target_object");
    let yaw = ALONG_X + motion::body_yaw(env, target, FRAC_PI_2);
    let mut g = randomised_grasp(rng, target, yaw, 0.03, 0.16);
    aim_descent(&mut g, rng, opts);
    (finish(motion::grasp(&g), Grip::Close), Check::Event("target_taken"))
}

/// One `push_drop_probe` row: how many of the episodes' closes shut the drawer, and how many of
/// those a straight descent then took past the front; the mean end-effector y when it shut.
#[derive(Debug, Clone, Copy)]
pub struct PushProbe {
    pub drop: f64,
    pub shut: usize,
    pub past_front: usize,
    pub mean_shut_y: f64,
}

/// From blocked 1, `episodes` scripted top-drawer closes (`top_drawer_close`, pushing `drop`
/// below the push site) until the drawer shuts, each followed by the learned policies' move
/// there, straight down and a little back (a = (0, −0.05, −0.72), fingers closed), for 25 steps:
/// past the front means the end-effector got below z 0.07 (results/README.md, session 34).
pub fn push_drop_probe(drop: f64, episodes: u64, seed: u64) -> anyhow::Result<PushProbe> {
    use rand::SeedableRng;
    let mut env = Environment::new(crate::env::TaskKind::Drawer, crate::env::ObsMode::State)?;
    let ee = env.sim.model.site("ee")?;
    let opts = Options { push_drop: drop, ..Default::default() };
    let (mut shut, mut past_front, mut ys) = (0, 0, 0.0);
    for k in 0..episodes {
        let s = crate::data::collect::episode_seed(seed, k);
        env.reset("blocked_top_open", s)?;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(s);
        let mut p = super::make_with("top_drawer_close", opts)?;
        p.reset(&env, &mut rng);
        let mut closed = false;
        for _ in 0..40 {
            let a = p.act(&env, &mut rng);
            env.step(&a)?;
            if motion::event(&env, "top_drawer_closed") > 0.5 {
                closed = true;
                break;
            }
        }
        if !closed {
            continue;
        }
        shut += 1;
        ys += env.sim.data.site_xpos(ee)[1];
        let mut a = [0f32; crate::env::ACTION_DIM];
        (a[1], a[2], a[6]) = (-0.05, -0.72, -1.0);
        for _ in 0..25 {
            env.step(&a)?;
        }
        past_front += (env.sim.data.site_xpos(ee)[2] < 0.07) as usize;
    }
    Ok(PushProbe { drop, shut, past_front, mean_shut_y: ys / shut.max(1) as f64 })
}
