//! The environments: initial conditions are what their names say (checked from simulator state),
//! actions do what they say, success fires exactly when the task is solved, and episodes are
//! deterministic.

use cog::env::{Action, Environment, ObsMode, TaskKind};

fn ev(env: &Environment, name: &str) -> f32 {
    let i = env.event_names().iter().position(|n| *n == name).unwrap_or_else(|| panic!("no event {name}"));
    env.events()[i]
}

fn ee(env: &Environment) -> [f64; 3] {
    env.sim.robot.ee_pos(&env.sim.data)
}

fn site(env: &Environment, name: &str) -> [f64; 3] {
    env.sim.data.site_xpos(env.sim.model.site(name).unwrap())
}

fn body(env: &Environment, name: &str) -> [f64; 3] {
    env.sim.data.xpos(env.sim.model.body(name).unwrap())
}

/// Proportional moves towards `target` for `steps` control steps; gripper command `g`.
fn go_to(env: &mut Environment, target: [f64; 3], g: f32, steps: usize) {
    for _ in 0..steps {
        let p = ee(env);
        let mut a: Action = [0.0; 8];
        for i in 0..3 {
            a[i] = (((target[i] - p[i]) / cog::env::robot::TRANSLATION_SCALE) as f32).clamp(-1.0, 1.0);
        }
        a[6] = g;
        env.step(&a).unwrap();
    }
}

fn hold(env: &mut Environment, g: f32, steps: usize) {
    let p = ee(env);
    go_to(env, p, g, steps);
}

fn dist2(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

#[test]
fn pick_place_conditions_are_what_they_say() {
    let mut env = Environment::new(TaskKind::PickPlace, ObsMode::State).unwrap();
    env.reset("object_in_gripper", 1).unwrap();
    assert_eq!(ev(&env, "object_grasped"), 1.0, "both finger pads touch the object");
    // Where a scripted grasp would leave it: within the scene's held_offset_* bounds of site ee.
    assert!(dist2(body(&env, "object"), ee(&env)) < 0.015);
    hold(&mut env, -1.0, 25); // one second holding still: the object stays in the gripper
    assert_eq!(ev(&env, "object_grasped"), 1.0);
    assert!(body(&env, "object")[2] > 0.12, "held object does not fall");

    env.reset("object_on_table", 1).unwrap();
    assert_eq!(ev(&env, "object_grasped"), 0.0);
    let o = body(&env, "object");
    assert!((o[2] - 0.0175).abs() < 0.002, "object rests on the table: z {}", o[2]);
    assert_eq!(ev(&env, "object_in_tray"), 0.0);
    let err = env.reset("object_in_tray", 0).unwrap_err().to_string();
    assert!(err.contains("object_in_tray") && err.contains("object_in_gripper, object_on_table"), "{err}");
}

#[test]
fn drawer_conditions_are_what_they_say() {
    let mut env = Environment::new(TaskKind::Drawer, ObsMode::State).unwrap();
    let inside = |env: &Environment| {
        let t = body(env, "target_object");
        let d = body(env, "bottom_drawer");
        (t[0] - d[0]).abs() < 0.04 && (t[1] - d[1] - 0.055).abs() < 0.03 && t[2] < 0.04
    };
    env.reset("open_drawer", 3).unwrap();
    assert!(ev(&env, "bottom_drawer_open_fraction") > 0.95);
    assert_eq!(ev(&env, "top_drawer_closed"), 1.0);
    assert!(inside(&env), "target inside the open bottom drawer");
    assert_eq!(ev(&env, "obstruction_cleared"), 1.0);

    env.reset("closed_drawer", 3).unwrap();
    assert!(ev(&env, "bottom_drawer_open_fraction") < 0.05);
    assert!(inside(&env));
    assert_eq!(ev(&env, "obstruction_cleared"), 1.0);

    env.reset("blocked_top_open", 3).unwrap();
    assert!(ev(&env, "bottom_drawer_open_fraction") < 0.05);
    assert!(ev(&env, "top_drawer_open_fraction") > 0.95, "top drawer open over the bottom handle");
    assert!(inside(&env));

    env.reset("blocked_obstacle", 3).unwrap();
    assert!(ev(&env, "bottom_drawer_open_fraction") < 0.05);
    assert_eq!(ev(&env, "top_drawer_closed"), 1.0);
    assert_eq!(ev(&env, "obstruction_cleared"), 0.0, "bottle in front of the closed drawer");
    let b = body(&env, "obstruction");
    let h = site(&env, "bottom_handle");
    assert!((b[0] - h[0]).abs() < 0.03 && b[1] < h[1] && h[1] - b[1] < 0.08, "bottle {b:?} in front of handle {h:?}");
    for _ in 0..25 {
        env.step(&[0.0; 8]).unwrap();
    }
    assert_eq!(ev(&env, "obstruction_cleared"), 0.0, "the bottle stands still");
    assert_eq!(ev(&env, "target_taken"), 0.0);

    let err = env.reset("blocked_drawer_3", 0).unwrap_err().to_string();
    assert!(err.contains("open_drawer, closed_drawer, blocked_top_open, blocked_obstacle"), "{err}");
}

#[test]
fn translation_actions_move_the_end_effector_that_way() {
    let mut env = Environment::new(TaskKind::PickPlace, ObsMode::State).unwrap();
    for axis in 0..3 {
        for sign in [1.0f32, -1.0] {
            env.reset("object_on_table", 0).unwrap();
            go_to(&mut env, [0.29, 0.0, 0.10], 1.0, 10); // the middle of the workspace box
            let p0 = ee(&env);
            let mut a: Action = [0.0; 8];
            a[axis] = 0.5 * sign;
            for _ in 0..3 {
                env.step(&a).unwrap();
            }
            let p1 = ee(&env);
            let moved = (p1[axis] - p0[axis]) * sign as f64;
            assert!(moved > 0.038 && moved < 0.05, "axis {axis} sign {sign}: moved {moved}, commanded 0.045");
            for other in (0..3).filter(|&o| o != axis) {
                assert!((p1[other] - p0[other]).abs() < 0.005, "axis {axis} sign {sign}: drift on {other}: {p0:?} -> {p1:?}");
            }
        }
    }
}

#[test]
fn actions_out_of_range_are_clipped_and_nan_is_refused() {
    let mut env = Environment::new(TaskKind::PickPlace, ObsMode::State).unwrap();
    env.reset("object_on_table", 0).unwrap();
    let before = env.sim.data.qpos().to_vec();
    let err = env.step(&[0.0, f32::NAN, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]).unwrap_err().to_string();
    assert!(err.contains("action[1]"), "{err}");
    assert_eq!(env.sim.data.qpos(), &before[..], "nothing was simulated");
    let mut a = env.clone_for_test();
    let s1 = a.step(&[50.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]).unwrap();
    let mut b = env.clone_for_test();
    let s2 = b.step(&[1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]).unwrap();
    assert_eq!(s1.observation, s2.observation, "50 is clipped to 1");
}

trait CloneForTest {
    fn clone_for_test(&self) -> Environment;
}
impl CloneForTest for Environment {
    fn clone_for_test(&self) -> Environment {
        let mut e = Environment::new(self.kind(), self.obs_mode()).unwrap();
        e.reset(self.condition(), 0).unwrap();
        e
    }
}

#[test]
fn closing_on_the_object_and_lifting_raises_it() {
    let mut env = Environment::new(TaskKind::PickPlace, ObsMode::State).unwrap();
    env.reset("object_on_table", 7).unwrap();
    let o = body(&env, "object");
    go_to(&mut env, [o[0], o[1], 0.10], 1.0, 12);
    go_to(&mut env, [o[0], o[1], 0.02], 1.0, 10);
    hold(&mut env, -1.0, 8);
    assert_eq!(ev(&env, "object_grasped"), 1.0);
    go_to(&mut env, [o[0], o[1], 0.15], -1.0, 10);
    assert!(body(&env, "object")[2] > 0.10, "object lifted to {}", body(&env, "object")[2]);
    assert_eq!(ev(&env, "object_lifted"), 1.0);

    // With the gripper open the same motion leaves the object on the table.
    env.reset("object_on_table", 7).unwrap();
    go_to(&mut env, [o[0], o[1], 0.10], 1.0, 12);
    go_to(&mut env, [o[0], o[1], 0.02], 1.0, 10);
    hold(&mut env, 0.0, 8);
    go_to(&mut env, [o[0], o[1], 0.15], 0.0, 10);
    assert!(body(&env, "object")[2] < 0.03);
}

#[test]
fn success_fires_when_the_object_is_in_the_tray_and_not_before() {
    let mut env = Environment::new(TaskKind::PickPlace, ObsMode::State).unwrap();
    env.reset("object_in_gripper", 2).unwrap();
    let tray = site(&env, "tray_center");
    let mut successes_before = 0;
    for target in [[0.28, -0.05, 0.15], [tray[0], tray[1], 0.12], [tray[0], tray[1], 0.09]] {
        for _ in 0..8 {
            let p = ee(&env);
            let mut a: Action = [0.0; 8];
            for i in 0..3 {
                a[i] = (((target[i] - p[i]) / 0.03) as f32).clamp(-1.0, 1.0);
            }
            a[6] = -1.0;
            successes_before += env.step(&a).unwrap().success as u32;
        }
    }
    assert_eq!(successes_before, 0, "no success while the object is carried");
    let mut last = None;
    for _ in 0..10 {
        last = Some(env.step(&[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0]).unwrap());
    }
    let last = last.unwrap();
    assert!(last.success && last.reward == 1.0, "object dropped in the tray: {:?}", body(&env, "object"));

    // Dropped beside the tray: no success.
    env.reset("object_in_gripper", 2).unwrap();
    go_to(&mut env, [0.30, 0.10, 0.08], -1.0, 12);
    for _ in 0..10 {
        assert!(!env.step(&[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0]).unwrap().success);
    }
}

/// Closed fingers lined up along the handle bar, hooked behind it, then pulled towards −y.
fn hook_and_pull(env: &mut Environment) -> f64 {
    let hook = site(env, "bottom_handle_hook");
    // Turn the fingers to lie along x (yaw +90°) while above the handle.
    let above = [hook[0], hook[1], 0.17];
    for _ in 0..12 {
        let p = ee(env);
        let mut a: Action = [0.0; 8];
        for i in 0..3 {
            a[i] = (((above[i] - p[i]) / 0.03) as f32).clamp(-1.0, 1.0);
        }
        a[5] = 1.0;
        a[6] = -1.0;
        env.step(&a).unwrap();
    }
    go_to(env, [hook[0], hook[1], 0.035], -1.0, 12);
    let reached = ee(env)[2];
    go_to(env, [hook[0], hook[1] - 0.12, 0.035], -1.0, 20);
    reached
}

#[test]
fn pulling_the_hooked_handle_opens_the_drawer_unless_the_top_drawer_covers_it() {
    let mut env = Environment::new(TaskKind::Drawer, ObsMode::State).unwrap();
    env.reset("closed_drawer", 0).unwrap();
    let z = hook_and_pull(&mut env);
    assert!(z < 0.05, "the fingers reach down to the hook: ee z {z}");
    let opened = ev(&env, "bottom_drawer_open_fraction");
    assert!(opened > 0.9, "drawer opened to {opened}");

    env.reset("blocked_top_open", 0).unwrap();
    let z = hook_and_pull(&mut env);
    assert!(z > 0.07, "the open top drawer stops the descent above the handle: ee z {z}");
    let opened = ev(&env, "bottom_drawer_open_fraction");
    assert!(opened < 0.1, "the open top drawer keeps the gripper off the bottom handle: {opened}");
    assert!(ev(&env, "top_drawer_open_fraction") > 0.8, "and the top drawer is still open");
}

#[test]
fn same_seed_same_episode_bit_for_bit() {
    let run = |seed: u64, mode: ObsMode| {
        let mut env = Environment::new(TaskKind::Drawer, mode).unwrap();
        let mut obs = vec![env.reset("closed_drawer", seed).unwrap()];
        for k in 0..15 {
            let a: Action = [0.3, -0.5, if k < 5 { -0.4 } else { 0.4 }, 0.0, 0.0, 0.2, if k % 4 == 0 { -1.0 } else { 1.0 }, 0.0];
            obs.push(env.step(&a).unwrap().observation);
        }
        obs
    };
    assert_eq!(run(5, ObsMode::State), run(5, ObsMode::State));
    assert_ne!(run(5, ObsMode::State)[0], run(6, ObsMode::State)[0], "seeds change the initial offsets");
    let px = run(5, ObsMode::Pixels);
    assert_eq!(px, run(5, ObsMode::Pixels));
    assert_eq!(px[0].image.len(), 48 * 48 * 3);
    assert_ne!(px[0].image, px[15].image, "the image follows the arm");
}

/// The drawer's target starts within `TARGET_JITTER` of its place in the drawer, and within a
/// wider box once `set_target_jitter` widens it (the task data's `target_jitter`); the same seed
/// draws the same offsets scaled; pick-place and out-of-drawer half-widths are refused.
#[test]
fn the_target_jitter_sets_how_far_the_target_starts_from_its_place() {
    use cog::env::drawer::TARGET_JITTER;
    let offsets = |jitter: Option<[f64; 2]>| {
        let mut env = Environment::new(TaskKind::Drawer, ObsMode::State).unwrap();
        if let Some(j) = jitter {
            env.set_target_jitter(j).unwrap();
        }
        (0..60u64)
            .map(|seed| {
                env.reset("open_drawer", seed).unwrap();
                let (t, d) = (body(&env, "target_object"), body(&env, "bottom_drawer"));
                [t[0] - d[0], t[1] - d[1]]
            })
            .collect::<Vec<_>>()
    };
    let spread = |o: &[[f64; 2]], i: usize| o.iter().map(|p| p[i]).fold(f64::MIN, f64::max) - o.iter().map(|p| p[i]).fold(f64::MAX, f64::min);
    let default = offsets(None);
    assert_eq!(default, offsets(Some(TARGET_JITTER)), "the default half-widths are TARGET_JITTER");
    let wide = offsets(Some([TARGET_JITTER[0], 0.02]));
    let (sd, sw) = (spread(&default, 1), spread(&wide, 1));
    assert!(sd <= 2.0 * TARGET_JITTER[1] + 1e-9 && sd > TARGET_JITTER[1], "default y spread {sd}");
    assert!(sw > 0.03 && sw <= 0.04 + 1e-9, "widened y spread {sw}");
    for (d, w) in default.iter().zip(&wide) {
        assert!((d[0] - w[0]).abs() < 1e-9, "x is drawn as before");
    }
    let mut env = Environment::new(TaskKind::Drawer, ObsMode::State).unwrap();
    let err = env.set_target_jitter([0.01, 0.05]).unwrap_err().to_string();
    assert!(err.contains("y half-width 0.05"), "{err}");
    let err = env.set_target_jitter([f64::NAN, 0.0]).unwrap_err().to_string();
    assert!(err.contains("x half-width"), "{err}");
    let mut pp = Environment::new(TaskKind::PickPlace, ObsMode::State).unwrap();
    let err = pp.set_target_jitter([0.01, 0.01]).unwrap_err().to_string();
    assert!(err.contains("only drawer"), "{err}");
}

/// One "neutral" step lasts `NEUTRAL_PERIODS` control periods, as the original's did: from the
/// kind of pose version 10's drawer skills ended in (4 cm up, moved aside, the wrist turned 90°), one press
/// takes the arm more than half the way back (measured: 1.75 rad of joint error to 0.67) and
/// two bring every joint to its neutral angle — where eight one-period presses left the wrist
/// ~28° off (attempt "drawer, policy lr").
#[test]
fn a_neutral_step_brings_the_arm_more_than_half_way_home() {
    let mut env = Environment::new(TaskKind::Drawer, ObsMode::State).unwrap();
    env.reset("closed_drawer", 0).unwrap();
    let err = |env: &Environment| env.sim.robot.neutral_error(&env.sim.data);
    let start = ee(&env);
    let mut turn: Action = [0.0; 8];
    // 9° of yaw per step, away from the drawer scene's neutral yaw (+90°, at the +1.6 rad limit).
    turn[5] = -0.9;
    for _ in 0..10 {
        env.step(&turn).unwrap();
    }
    go_to(&mut env, [start[0] + 0.05, start[1] - 0.06, start[2] + 0.04], 0.0, 8);
    let away = err(&env);
    assert!(away > 1.0, "the set-up should turn the wrist ~90° (max joint error {away:.2} rad)");
    let mut press: Action = [0.0; 8];
    press[7] = 1.0;
    env.step(&press).unwrap();
    let one = err(&env);
    env.step(&press).unwrap();
    let two = err(&env);
    println!("max joint error from neutral: {away:.3} rad, after one press {one:.3}, after two {two:.3}");
    assert!(one < 0.5 * away, "one press: {one:.3} rad left of {away:.3}");
    assert!(two < 0.05, "two presses: {two:.3} rad left");
}

/// Each scene's neutral pose points the gripper straight down, with the fingers opening along y in
/// pick-place and along x (yaw +90°, the drawer skills' orientation) in the drawer scene, and the
/// scripted returns to neutral aim at that yaw (`Robot::neutral_yaw`).
#[test]
fn neutral_yaw_is_the_scenes() {
    use cog::env::{Environment, ObsMode, TaskKind};
    for (task, want) in [(TaskKind::PickPlace, 0.0), (TaskKind::Drawer, std::f64::consts::FRAC_PI_2)] {
        let env = Environment::new(task, ObsMode::State).unwrap();
        let yaw = env.sim.robot.neutral_yaw;
        assert!((yaw - want).abs() < 1e-3, "{}: neutral yaw {yaw}, expected {want}", task.name());
    }
}
