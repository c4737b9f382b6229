//! Pick-place scene: `grasp` (Algorithm 1, ending at neutral), `grasp_hold` (Algorithm 1 as
//! written, holding where it lifted), `grasp_retry` (`grasp` that retries a grasp whose cube
//! did not come up with it; not in the paper), `pick_place` (Algorithm 2) and `place` (the task data).

use super::motion::{self, gauss, put_down, uniform, GraspParams, Goal, Grip};
use super::{body, numeric, site, Check, Options};
use crate::env::Environment;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// Where drop points are drawn above the tray: its centre ± this (m, x and y).
const TRAY_AIM: f64 = 0.02;
/// The farthest a randomised grasp aims from the body's centre (m, per axis): its draws are clipped here.
pub(crate) const AIM_CLIP: f64 = 0.02;

/// The randomised top-down grasp of a small object (Algorithm 1), shared with the drawer scene:
/// aim error N(0, 6 mm) per axis, yaw error N(0, 0.1 rad), grasp height above `low_z` jittered
/// by |N(0, 10 mm)|, close when within N(12 mm, 5 mm) of the aim point, lift once the fingers have settled.
pub(crate) fn randomised_grasp(rng: &mut ChaCha8Rng, body: usize, yaw: f64, low_z: f64, lift_z: f64) -> GraspParams {
    let yaw = yaw + gauss(rng, 0.0, 0.1, -0.3, 0.3);
    let aim = [gauss(rng, 0.0, 0.006, -AIM_CLIP, AIM_CLIP), gauss(rng, 0.0, 0.006, -AIM_CLIP, AIM_CLIP)];
    GraspParams {
        body,
        yaw,
        aim,
        descent_aim: aim,
        above_z: uniform(rng, 0.09, 0.12),
        grasp_z: low_z + gauss(rng, 0.0, 0.01, -0.03, 0.03).abs(),
        close_within: gauss(rng, 0.012, 0.005, 0.004, 0.025),
        floor_z: f64::NEG_INFINITY,
        lift_z,
    }
}

/// Applies `Options::descent_aim` to a grasp drawn by [`randomised_grasp`]: its descent aims at a
/// draw of its own, N(0, sd) per axis (0: at the body's centre), drawn after every draw of the
/// grasp, so that without the option the episode is the same.
pub(crate) fn aim_descent(g: &mut GraspParams, rng: &mut ChaCha8Rng, opts: &Options) {
    if let Some(sd) = opts.descent_aim {
        g.descent_aim = if sd > 0.0 { [gauss(rng, 0.0, sd, -AIM_CLIP, AIM_CLIP), gauss(rng, 0.0, sd, -AIM_CLIP, AIM_CLIP)] } else { [0.0; 2] };
    }
}

/// The object's randomised grasp; `opts.descent_aim` read where `Some` (`grasp`, `grasp_hold`,
/// `pick_place`).
fn object_grasp(env: &Environment, rng: &mut ChaCha8Rng, opts: Option<&Options>) -> (usize, GraspParams) {
    let object = body(env, "object");
    let yaw = motion::body_yaw(env, object, std::f64::consts::FRAC_PI_2);
    let half: [f64; 1] = numeric(env, "object_half_height");
    // The end-effector sits 15 mm above the fingertips: ee at the cube's centre + 2.5 mm puts
    // the pads over most of its height (the workspace floor is 0.02).
    let low_z = (half[0] + 0.0025).max(env.sim.robot.workspace_low[2]);
    let mut g = randomised_grasp(rng, object, yaw, low_z, 0.14);
    if let Some(opts) = opts {
        aim_descent(&mut g, rng, opts);
    }
    (object, g)
}

/// Grasp the object on the table, lift it, and return to neutral holding it (= the
/// `object_in_gripper` start of the task data). Success: held and lifted at the end.
pub fn grasp(env: &Environment, rng: &mut ChaCha8Rng, options: &Options) -> (Vec<Goal>, Check) {
    let (mut goals, check) = grasp_hold(env, rng, options);
    goals.push(Goal::Neutral { grip: Grip::Close, steps: super::motion::NEUTRAL_RETURN_STEPS });
    (goals, check)
}

/// The paper's Algorithm 1 as written: grasp the object on the table, lift it, and hold it where
/// it was lifted ("action ← 0"), with no return to neutral. Its end states are then not the task
/// data's start (as in the original, whose task data start from one saved state), and its hold
/// is in the data when trained with `[data.prior] end_with_script = false`: the setting in which
/// imitation cannot pass from the prior's grasp into the task's place (results/README.md,
/// session 26). Success: held and lifted at the end. `grasp` is this plus the return.
pub fn grasp_hold(env: &Environment, rng: &mut ChaCha8Rng, options: &Options) -> (Vec<Goal>, Check) {
    let (object, g) = object_grasp(env, rng, Some(options));
    let half: [f64; 1] = numeric(env, "object_half_height");
    (motion::grasp(&g), Check::Held { body: object, z: half[0] + 0.05 })
}

/// Most retries of `grasp_retry`'s grasp: two fit in the prior's 40 steps with the return to
/// neutral (each takes ~8), and a grasp retried once still leaves time to place within an
/// evaluation's 40.
pub const GRASP_RETRIES: usize = 2;
/// How far off the table (m) a grasp of `grasp_retry` must have lifted the cube, `RETRY_RISE`
/// into its lift, to count as caught: half that rise.
const LIFTED: f64 = 0.015;

/// `grasp`, but a grasp that has not brought the cube up with it `motion::RETRY_RISE` into its
/// lift (both pads on it and it `LIFTED` off the table) is retried there, up to `GRASP_RETRIES`
/// times, each retry with grasp parameters of its own ([`motion::grasp_with_retries`]); then
/// lift and return to neutral. The scripted grasps that fail mostly touch the cube with both
/// pads at the close and lose it as they lift (session 38), so the check comes after a short
/// lift. Not in the paper: its grasps lift whatever they caught, and a policy learned from them
/// does not retry either (results/README.md, session 37); nor does one learned from these
/// (session 38). Success: held and lifted at the end.
pub fn grasp_retry(env: &Environment, rng: &mut ChaCha8Rng, _: &Options) -> (Vec<Goal>, Check) {
    let (object, g) = object_grasp(env, rng, None);
    let retries: Vec<GraspParams> = (0..GRASP_RETRIES).map(|_| object_grasp(env, rng, None).1).collect();
    let half: [f64; 1] = numeric(env, "object_half_height");
    let caught = Check::Held { body: object, z: half[0] + LIFTED };
    let mut goals = motion::grasp_with_retries(&g, &retries, caught);
    goals.push(Goal::Neutral { grip: Grip::Close, steps: super::motion::NEUTRAL_RETURN_STEPS });
    (goals, Check::Held { body: object, z: half[0] + 0.05 })
}

/// A drop above the tray: its centre ± `TRAY_AIM`, ee 8–12 cm high, open within N(2 cm, 1 cm).
pub(crate) fn tray_drop(env: &Environment, rng: &mut ChaCha8Rng, yaw: f64) -> ([f64; 2], Vec<Goal>) {
    let t = env.sim.data.site_xpos(site(env, "tray_center"));
    let xy = [t[0] + uniform(rng, -TRAY_AIM, TRAY_AIM), t[1] + uniform(rng, -TRAY_AIM, TRAY_AIM)];
    let drop_z = uniform(rng, 0.08, 0.12);
    let within = gauss(rng, 0.02, 0.01, 0.005, 0.04);
    (xy, put_down(xy, yaw, 0.14, drop_z, within, 3))
}

fn tray_check(env: &Environment, object: usize) -> Check {
    let t = env.sim.data.site_xpos(site(env, "tray_center"));
    let [radius, max_z]: [f64; 2] = numeric(env, "tray_success");
    Check::RestsNear { body: object, xy: [t[0], t[1]], radius, max_z }
}

/// Algorithm 2: grasp (as `grasp`), then carry to a drop point, in the tray half of the time and
/// elsewhere on the table (outside the tray) otherwise, open, and return to neutral.
/// Success: the object ends where it was dropped (in the tray, or within 5 cm of the table point).
pub fn pick_place(env: &Environment, rng: &mut ChaCha8Rng, options: &Options) -> (Vec<Goal>, Check) {
    let (object, g) = object_grasp(env, rng, Some(options));
    let mut goals = motion::grasp(&g);
    let check = if rng.gen_bool(0.5) {
        let (_, drop) = tray_drop(env, rng, g.yaw);
        goals.extend(drop);
        tray_check(env, object)
    } else {
        let (lo, hi) = (env.sim.robot.workspace_low, env.sim.robot.workspace_high);
        let t = env.sim.data.site_xpos(site(env, "tray_center"));
        let xy = loop {
            let p = [uniform(rng, lo[0] + 0.02, hi[0] - 0.02), uniform(rng, lo[1] + 0.02, hi[1] - 0.02)];
            if (p[0] - t[0]).abs() > 0.09 || (p[1] - t[1]).abs() > 0.09 {
                break p;
            }
        };
        let drop_z = uniform(rng, 0.04, 0.10);
        let within = gauss(rng, 0.02, 0.01, 0.005, 0.04);
        goals.extend(put_down(xy, g.yaw, 0.14, drop_z, within, 3));
        Check::RestsNear { body: object, xy, radius: 0.05, max_z: 0.03 }
    };
    goals.push(Goal::Neutral { grip: Grip::Open, steps: super::motion::NEUTRAL_RETURN_STEPS });
    (goals, check)
}

/// The task data: from `object_in_gripper`, carry to the tray, open, return to neutral.
/// Success: the object in the tray (the task's reward).
pub fn place(env: &Environment, rng: &mut ChaCha8Rng, _: &Options) -> (Vec<Goal>, Check) {
    let object = body(env, "object");
    let yaw = motion::body_yaw(env, object, std::f64::consts::FRAC_PI_2);
    let (_, mut goals) = tray_drop(env, rng, yaw);
    goals.push(Goal::Neutral { grip: Grip::Open, steps: super::motion::NEUTRAL_RETURN_STEPS });
    (goals, tray_check(env, object))
}
