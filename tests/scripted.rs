//! The scripted policies: names and specs, success rates pinned into bands around what was
//! measured (so a regression in control or physics shows), and the drawer prior policies never
//! touching the target object.
//!
//! Measure all rates (≥ 100 episodes each):
//! `SCRIPTED_EPISODES=100 cargo test --release --test scripted -- --ignored --nocapture measure`
//! (`SCRIPTED_POLICIES=a,b` restricts the policies).

use cog::env::{Environment, ObsMode};
use cog::scripted;
use cog::scripted::motion::event;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

#[derive(Debug, Default, Clone, Copy)]
struct Tally {
    episodes: usize,
    successes: usize,
    /// Episodes in which the robot touched the drawer's target object at some step.
    touched_target: usize,
}

impl Tally {
    fn rate(&self) -> f64 {
        self.successes as f64 / self.episodes.max(1) as f64
    }
    fn add(&mut self, o: Tally) {
        self.episodes += o.episodes;
        self.successes += o.successes;
        self.touched_target += o.touched_target;
    }
}

/// Runs `n` episodes of `name` (its own conditions in turn, seeds base..base+n) on two threads.
fn run(name: &str, n: usize, base: u64) -> Tally {
    run_in(name, scripted::spec(name).unwrap().conditions, n, base)
}

/// `run` from the given initial conditions (in turn) instead of the policy's own.
fn run_in(name: &str, conditions: &[&str], n: usize, base: u64) -> Tally {
    let spec = scripted::spec(name).unwrap();
    let worker = |k: usize| {
        let mut env = Environment::new(spec.task, ObsMode::State).unwrap();
        env.set_episode_len(spec.episode_len);
        let touched = env.event_names().iter().position(|e| *e == "target_touched");
        let mut policy = scripted::make(name).unwrap();
        let mut t = Tally::default();
        for e in (k..n).step_by(2) {
            let seed = base + e as u64;
            let condition = conditions[e % conditions.len()];
            env.reset(condition, seed).unwrap();
            let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5eed);
            policy.reset(&env, &mut rng);
            let mut touched_now = touched.is_some_and(|i| env.events()[i] > 0.5);
            loop {
                let a = policy.act(&env, &mut rng);
                let s = env.step(&a).unwrap();
                touched_now |= touched.is_some_and(|i| s.events[i] > 0.5);
                if s.truncated {
                    break;
                }
            }
            t.episodes += 1;
            t.successes += policy.succeeded(&env) as usize;
            t.touched_target += touched_now as usize;
        }
        t
    };
    let mut total = Tally::default();
    std::thread::scope(|s| {
        let h: Vec<_> = (0..2).map(|k| s.spawn(move || worker(k))).collect();
        for h in h {
            total.add(h.join().unwrap());
        }
    });
    total
}

/// Success rates measured over 100 episodes (seeds 10000..10099, `measure`), MuJoCo 2.2.2 (grasp_hold,
/// added in session 26, draws the same grasps as grasp; grasp_retry added in session 38),
/// scripts version 15 (versions 13–14: move_obstruction 0.88, the rest as now; version 12: drawer_open 0.79, drawer_close 0.99, close_top_open_bottom
/// 0.76, the rest as now; version 11: grasp 0.79, pick_place 0.67, move_obstruction 0.91,
/// grasp_distractor 0.41, pick_place_distractor 0.49, unhelpful 0.45, the rest as now; over 400
/// episodes grasp 0.70 against 0.76, pick_place 0.80 against 0.75, move_obstruction 0.87 against
/// 0.85).
const MEASURED: &[(&str, f64)] = &[
    ("grasp", 0.68),
    ("grasp_hold", 0.68),
    ("grasp_retry", 0.95),
    ("pick_place", 0.83),
    ("place", 0.97),
    ("drawer_open", 0.92),
    ("drawer_open_suboptimal", 0.06),
    ("drawer_close", 1.00),
    ("top_drawer_close", 0.95),
    ("close_top_open_bottom", 0.85),
    ("close_top_open_bottom_suboptimal", 0.08),
    ("close_top_open_bottom_direct", 0.84),
    ("move_obstruction", 0.97),
    ("grasp_distractor", 0.38),
    ("pick_place_distractor", 0.46),
    ("unhelpful", 0.38),
    ("take_target", 0.73),
];
/// Band around the measured rate that the 50-episode runs must fall in.
const BAND: f64 = 0.15;

#[test]
fn names_specs_and_errors() {
    assert_eq!(scripted::NAMES.len(), MEASURED.len());
    for (name, _) in MEASURED {
        assert!(scripted::NAMES.contains(name));
        let s = scripted::spec(name).unwrap();
        let p = scripted::make(name).unwrap();
        assert_eq!(p.name(), *name);
        for c in s.conditions {
            s.task.condition_index(c).unwrap();
        }
        assert!(s.episode_len >= s.task.episode_len());
    }
    assert_eq!(scripted::NAMES.iter().filter(|n| scripted::spec(n).unwrap().task_data).count(), 2);
    let err = scripted::make("open_sesame").err().unwrap().to_string();
    assert!(err.contains("open_sesame") && err.contains("drawer_open") && err.contains("take_target"), "{err}");
    assert!(scripted::spec("nope").is_err());
}

fn check_band(names: &[&str]) {
    let mut bad = Vec::new();
    for name in names {
        let want = MEASURED.iter().find(|(n, _)| n == name).unwrap().1;
        let t = run(name, 50, 10_000);
        println!("{name}: {}/{} = {:.2} (measured {want:.2})", t.successes, t.episodes, t.rate());
        if (t.rate() - want).abs() > BAND {
            bad.push(format!("{name}: {:.2} outside {want:.2} ± {BAND}", t.rate()));
        }
        if scripted::spec(name).unwrap().task.name() == "drawer" && !scripted::spec(name).unwrap().task_data {
            assert_eq!(t.touched_target, 0, "{name} touched the target object");
        }
    }
    assert!(bad.is_empty(), "{bad:?}");
}

#[test]
fn pick_place_success_rates_stay_in_their_bands() {
    check_band(&["grasp", "grasp_hold", "grasp_retry", "pick_place", "place"]);
}

#[test]
fn drawer_skill_success_rates_stay_in_their_bands() {
    check_band(&["drawer_open", "drawer_open_suboptimal", "drawer_close", "top_drawer_close", "close_top_open_bottom", "close_top_open_bottom_suboptimal", "close_top_open_bottom_direct", "move_obstruction"]);
}

#[test]
fn drawer_object_success_rates_stay_in_their_bands() {
    check_band(&["grasp_distractor", "pick_place_distractor", "unhelpful", "take_target"]);
}

/// The drawer prior data never touches the object inside the drawer: over seeds the band tests
/// do not use, no step of any prior policy's episode has robot–target contact (and the task
/// policy does touch it, so the event is live).
#[test]
fn drawer_prior_policies_never_touch_the_target() {
    for name in scripted::NAMES {
        let s = scripted::spec(name).unwrap();
        if s.task.name() != "drawer" {
            continue;
        }
        let t = run(name, 40, 30_000);
        if s.task_data {
            assert!(t.touched_target > t.episodes / 2, "{name}: the target_touched event fires when grasping it");
        } else {
            assert_eq!(t.touched_target, 0, "{name}: touched the target in {} of {} episodes", t.touched_target, t.episodes);
        }
    }
}

#[test]
#[ignore]
fn measure() {
    let n: usize = std::env::var("SCRIPTED_EPISODES").ok().and_then(|v| v.parse().ok()).unwrap_or(100);
    let only = std::env::var("SCRIPTED_POLICIES").ok();
    for name in scripted::NAMES {
        if only.as_ref().is_some_and(|o| !o.split(',').any(|x| x == *name)) {
            continue;
        }
        let t0 = std::time::Instant::now();
        let t = run(name, n, 10_000);
        println!(
            "{name:24} {:3}/{:3} = {:.2}  target touched in {:3} episodes  ({:.1} s)",
            t.successes,
            t.episodes,
            t.rate(),
            t.touched_target,
            t0.elapsed().as_secs_f64()
        );
    }
}

/// Each drawer prior skill started from every drawer condition, as `starts = "any"` collects
/// them: success (by the skill's own check) and episodes that touch the target, per condition.
/// `SCRIPTED_EPISODES=20 cargo test --release --test scripted -- --ignored --nocapture start_anywhere`
#[test]
#[ignore]
fn start_anywhere() {
    let n: usize = std::env::var("SCRIPTED_EPISODES").ok().and_then(|v| v.parse().ok()).unwrap_or(20);
    for name in scripted::NAMES.iter().filter(|n| scripted::spec(n).unwrap().task.name() == "drawer" && !scripted::spec(n).unwrap().task_data) {
        let mut line = format!("{name:22}");
        for c in cog::env::TaskKind::Drawer.conditions() {
            let t = run_in(name, &[c], n, 70_000);
            line += &format!(" | {c}: {:2}/{n} ok, {} touch the target", t.successes, t.touched_target);
        }
        println!("{line}");
    }
}

/// Prints one episode step by step: `SCRIPTED_TRACE=policy:seed`.
#[test]
#[ignore]
fn trace() {
    let v = std::env::var("SCRIPTED_TRACE").unwrap_or_else(|_| "drawer_open:10000".into());
    let (name, seed) = v.split_once(':').unwrap();
    let seed: u64 = seed.parse().unwrap();
    let spec = scripted::spec(name).unwrap();
    let mut env = Environment::new(spec.task, ObsMode::State).unwrap();
    env.set_episode_len(spec.episode_len);
    env.reset(spec.conditions[(seed - 10_000) as usize % spec.conditions.len()], seed).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5eed);
    let mut policy = scripted::make(name).unwrap();
    policy.reset(&env, &mut rng);
    println!("{:?}", env.event_names());
    loop {
        let a = policy.act(&env, &mut rng);
        let s = env.step(&a).unwrap();
        let p = env.sim.robot.ee_pos(&env.sim.data);
        let mut ev: Vec<String> = s.events.iter().map(|v| format!("{v:.2}")).collect();
        for b in ["object", "distractor_0", "distractor_1", "obstruction", "target_object"] {
            if let Ok(id) = env.sim.model.body(b) {
                let q = env.sim.data.xpos(id);
                ev.push(format!("{b} [{:.3} {:.3} {:.3}]", q[0], q[1], q[2]));
            }
        }
        println!("{:2} a [{}] ee [{:.3} {:.3} {:.3}] fing {:.4} ({:.3} m/s) | {}", env.t(), a.iter().map(|v| format!("{v:5.2}")).collect::<Vec<_>>().join(" "), p[0], p[1], p[2], env.sim.robot.finger_opening(&env.sim.data), env.sim.robot.finger_opening_rate(&env.sim.data), ev.join(" "));
        if s.truncated {
            break;
        }
    }
    println!("succeeded {}", policy.succeeded(&env));
}

/// As in the original's scripts, a gripper command is sent only at the step that changes the
/// latch (the grasp's close, the place's open); every other step "keeps" (|a| < 0.5).
#[test]
fn gripper_commands_only_where_the_latch_changes() {
    use cog::env::GRIPPER_ACTION;
    for (name, want_close, want_open) in [("grasp", 1, 0), ("place", 0, 1)] {
        let (spec, mut env, mut policy) = script_env(name);
        for e in 0..6u64 {
            env.reset(spec.conditions[0], 500 + e).unwrap();
            let mut rng = ChaCha8Rng::seed_from_u64(e);
            policy.reset(&env, &mut rng);
            let (mut close, mut open) = (0, 0);
            loop {
                let a = policy.act(&env, &mut rng);
                close += (a[GRIPPER_ACTION] < -0.5) as usize;
                open += (a[GRIPPER_ACTION] > 0.5) as usize;
                if env.step(&a).unwrap().truncated {
                    break;
                }
            }
            assert!(close <= want_close && open <= want_open, "{name} episode {e}: {close} close and {open} open commands");
            if policy.succeeded(&env) {
                assert_eq!((close, open), (want_close, want_open), "{name} episode {e} succeeded");
            }
        }
    }
}

/// With `Options::gripper_noise` the gripper commands fill their bands — closes in [−0.9, −0.51],
/// "keep" within ±0.49, opens in [0.51, 0.9], some of each within 0.1 of the thresholds, where
/// the default noise leaves none — and the latch still changes only where the script commands it
/// (noise never flips it): one close per grasp, one open per place, as without.
#[test]
fn spread_gripper_noise_fills_the_bands_and_never_flips_the_latch() {
    use cog::env::GRIPPER_ACTION;
    for sd in [None, Some(0.2)] {
        let (mut near_close, mut near_keep) = (0, 0);
        for (name, want_close, want_open) in [("grasp", 1, 0), ("place", 0, 1)] {
            let (spec, mut env, _) = script_env(name);
            let mut policy = scripted::make_with(name, scripted::Options { gripper_noise: sd, ..Default::default() }).unwrap();
            for e in 0..8u64 {
                env.reset(spec.conditions[0], 600 + e).unwrap();
                let (mut close, mut open) = (0, 0);
                run_script_observing(&mut env, policy.as_mut(), &mut ChaCha8Rng::seed_from_u64(e), |_, a| {
                    let g = a[GRIPPER_ACTION];
                    assert!(g.abs() <= 0.9 && (g.abs() <= 0.4901 || g.abs() >= 0.5099), "{name} {sd:?}: gripper action {g}");
                    close += (g < -0.5) as usize;
                    open += (g > 0.5) as usize;
                    near_close += (-0.6..-0.5).contains(&g) as usize;
                    near_keep += (-0.5..-0.4).contains(&g) as usize;
                });
                assert!(close <= want_close && open <= want_open, "{name} {sd:?} episode {e}: {close} closes, {open} opens");
            }
        }
        match sd {
            None => assert_eq!((near_close, near_keep), (0, 0), "the default noise reached within 0.1 of the threshold"),
            Some(_) => assert!(near_close > 0 && near_keep > 0, "gripper_noise 0.2: {near_close} closes and {near_keep} keeps within 0.1 of the threshold"),
        }
    }
    assert!(scripted::make_with("grasp", scripted::Options { gripper_noise: Some(0.0), ..Default::default() }).is_err());
}

/// `Options::motion_noise` sets the noise on the six motion dims: at 0.1 (the default's value) a
/// script's actions are the default's bit for bit; at 0.2 (the paper's Algorithms 1–3) the roll
/// and pitch commands, whose noiseless values stay near 0 (the gripper kept pointing down), spread
/// about twice as wide, while the gripper dimension keeps its default noise inside its bands.
#[test]
fn motion_noise_sets_the_spread_of_the_motion_dims_only() {
    use cog::env::GRIPPER_ACTION;
    let (spec, mut env, _) = script_env("grasp");
    let mut run = |motion_noise: Option<f64>| {
        let mut policy = scripted::make_with("grasp", scripted::Options { motion_noise, ..Default::default() }).unwrap();
        let mut actions = Vec::new();
        for e in 0..6u64 {
            env.reset(spec.conditions[0], 700 + e).unwrap();
            run_script_observing(&mut env, policy.as_mut(), &mut ChaCha8Rng::seed_from_u64(e), |_, a| actions.push(*a));
        }
        actions
    };
    let (default, same, wide) = (run(None), run(Some(0.1)), run(Some(0.2)));
    assert_eq!(default, same, "motion_noise 0.1 changed the default's actions");
    let rms = |acts: &[cog::env::Action], k: usize| (acts.iter().map(|a| (a[k] as f64).powi(2)).sum::<f64>() / acts.len() as f64).sqrt();
    for k in [3, 4] {
        let (d, w) = (rms(&default, k), rms(&wide, k));
        assert!((0.08..0.16).contains(&d), "dim {k}: rms {d:.3} at the default noise");
        assert!(w > 1.6 * d, "dim {k}: rms {w:.3} at motion_noise 0.2 against {d:.3} at the default");
    }
    for a in &wide {
        let g = a[GRIPPER_ACTION];
        assert!(g.abs() <= 0.9 && (g.abs() <= 0.4 || g.abs() >= 0.6), "gripper action {g} outside the default's bands");
        assert!(a[..6].iter().all(|v| v.abs() <= 0.9), "a motion action past the ±0.9 clip: {a:?}");
    }
    assert!(scripted::make_with("grasp", scripted::Options { motion_noise: Some(0.0), ..Default::default() }).is_err());
    assert!(scripted::make_with("grasp", scripted::Options { motion_noise: Some(0.6), ..Default::default() }).is_err());
}

/// `grasp_retry` opens its fingers again only where the cube has not come up with them (never
/// while it is lifted), closes at most 1 + `GRASP_RETRIES` times, ends its script within the
/// episode unless it used every retry, retries in some episodes and
/// succeeds in most of those, and so succeeds more often than `grasp` from the same starts.
#[test]
fn grasp_retry_retries_only_grasps_that_lost_the_cube() {
    use cog::env::GRIPPER_ACTION;
    use cog::scripted::pick_place::GRASP_RETRIES;
    let mut rates = Vec::new();
    for name in ["grasp", "grasp_retry"] {
        let (spec, mut env, mut policy) = script_env(name);
        let lifted = env.event_names().iter().position(|e| *e == "object_lifted").unwrap();
        let (mut successes, mut retried, mut retried_successes) = (0, 0, 0);
        for seed in 30_000..30_040u64 {
            env.reset(spec.conditions[0], seed).unwrap();
            let (mut closes, mut opens) = (0, 0);
            let mut bad_open = None;
            run_script_observing(&mut env, policy.as_mut(), &mut ChaCha8Rng::seed_from_u64(seed ^ 0x5eed), |env, a| {
                closes += (a[GRIPPER_ACTION] < -0.5) as usize;
                if a[GRIPPER_ACTION] > 0.5 {
                    opens += 1;
                    if env.events()[lifted] > 0.5 {
                        bad_open = Some(env.t());
                    }
                }
            });
            // Only a grasp retried twice may run out of the 40 steps before its return to neutral ends.
            assert!(policy.finished() || closes == 1 + GRASP_RETRIES, "{name} seed {seed}: the script did not end within the episode ({closes} closes)");
            assert_eq!(bad_open, None, "{name} seed {seed}: opened the fingers with the cube lifted in them");
            assert!(closes <= 1 + GRASP_RETRIES && opens + 1 == closes.max(1), "{name} seed {seed}: {closes} closes, {opens} opens");
            let ok = policy.succeeded(&env);
            successes += ok as usize;
            if closes > 1 {
                retried += 1;
                retried_successes += ok as usize;
            }
        }
        if name == "grasp" {
            assert_eq!(retried, 0, "grasp closed more than once");
        } else {
            assert!(retried >= 4 && 2 * retried_successes > retried, "grasp_retry: {retried} of 40 episodes retried, {retried_successes} of them held the cube at the end");
        }
        rates.push(successes as f64 / 40.0);
    }
    assert!(rates[1] > rates[0] + 0.1, "grasp_retry {:.2} against grasp {:.2} from the same starts", rates[1], rates[0]);
}

/// The task data's "object in gripper" start is the prior's successful grasps' end: the cube's
/// offset from site ee where the grasp scripts finish (arm back at neutral, waist 0) and where
/// the condition's set-up puts it agree in mean (3 mm) and spread, and the set-up's cube stays
/// held. (This is how the scene's `held_offset_*` numbers were measured, over the prior data.)
/// A scripted policy by name, its spec, and a state-mode environment of its task with the
/// policy's episode length.
fn script_env(name: &str) -> (scripted::PolicySpec, Environment, Box<dyn scripted::Policy>) {
    let spec = scripted::spec(name).unwrap();
    let mut env = Environment::new(spec.task, ObsMode::State).unwrap();
    env.set_episode_len(spec.episode_len);
    (spec, env, scripted::make(name).unwrap())
}

/// Runs `policy` from the episode `env` was just reset to until its script ends (or the episode
/// is truncated), with the collection's policy seed for `seed`.
fn run_script(env: &mut Environment, policy: &mut dyn scripted::Policy, seed: u64) {
    run_script_observing(env, policy, &mut ChaCha8Rng::seed_from_u64(seed ^ 0x5eed), |_, _| {});
}

/// Runs a script to its end as `run_script`, calling `each(env, action)` before every step with
/// the state the action was chosen in.
fn run_script_observing(env: &mut Environment, policy: &mut dyn scripted::Policy, rng: &mut ChaCha8Rng, mut each: impl FnMut(&Environment, &cog::env::Action)) {
    policy.reset(env, rng);
    while !policy.finished() {
        let a = policy.act(env, rng);
        each(env, &a);
        if env.step(&a).unwrap().truncated {
            break;
        }
    }
}

/// `grasp_hold` (Algorithm 1 as written) ends its script lifted above where the cube lay and then
/// holds it there for the rest of the episode; `grasp` ends at neutral, the task data's start.
#[test]
fn grasp_hold_holds_the_cube_where_it_lifted_it() {
    use cog::scripted::motion::{dist3, dist_xy, ee};
    let obj = |env: &Environment| env.sim.data.xpos(env.sim.model.body("object").unwrap());
    let mut ends = Vec::new();
    for name in ["grasp_hold", "grasp"] {
        let (_, mut env, mut policy) = script_env(name);
        let (mut held, mut far_from_start, mut stayed) = (0, 0, 0);
        let mut end = Vec::new();
        for seed in 20_000..20_020u64 {
            env.reset("object_on_table", seed).unwrap();
            let start = obj(&env);
            let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5eed);
            run_script_observing(&mut env, policy.as_mut(), &mut rng, |_, _| {});
            assert!(policy.finished(), "{name} seed {seed}: the script did not end within the episode");
            if !policy.succeeded(&env) {
                continue;
            }
            held += 1;
            let at_end = ee(&env);
            end.push(at_end);
            if dist_xy(at_end, start) > 0.05 {
                far_from_start += 1;
            }
            // The idle hold after the script: the arm stays put and keeps the cube.
            let mut truncated = false;
            while !truncated {
                let a = policy.act(&env, &mut rng);
                truncated = env.step(&a).unwrap().truncated;
            }
            if dist3(ee(&env), at_end) < 0.02 && policy.succeeded(&env) && obj(&env)[2] > 0.08 {
                stayed += 1;
            }
        }
        assert!(held >= 8, "{name}: only {held} of 20 grasps held the cube");
        assert_eq!(stayed, held, "{name}: the arm moved or dropped the cube during the idle hold");
        if name == "grasp_hold" {
            assert_eq!(far_from_start, 0, "grasp_hold: {far_from_start} of {held} scripts ended more than 5 cm (xy) from where the cube lay");
        }
        ends.push(end);
    }
    // grasp's ends (neutral) lie well away from grasp_hold's (above the cube's random spots).
    let (hold, neutral) = (&ends[0], &ends[1]);
    let spread = |v: &[[f64; 3]]| {
        let m = [0, 1, 2].map(|i| v.iter().map(|p| p[i]).sum::<f64>() / v.len() as f64);
        v.iter().map(|&p| dist_xy(p, m)).fold(0.0, f64::max)
    };
    assert!(spread(neutral) < 0.03, "grasp's ends spread {:.3} m, expected all at neutral", spread(neutral));
    assert!(spread(hold) > 0.05, "grasp_hold's ends spread only {:.3} m: not where the cubes lay", spread(hold));
}

#[test]
fn held_cube_starts_where_scripted_grasps_leave_it() {
    use cog::env::TaskKind;
    let obj = |env: &Environment| env.sim.data.xpos(env.sim.model.body("object").unwrap());
    let ee = |env: &Environment| env.sim.robot.ee_pos(&env.sim.data);
    let stats = |v: &[f64]| {
        let m = v.iter().sum::<f64>() / v.len() as f64;
        (m, (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / v.len() as f64).sqrt())
    };
    let (_, mut env, mut policy) = script_env("grasp");
    let (mut along, mut down) = (vec![], vec![]);
    for seed in 20_000..20_060u64 {
        env.reset("object_on_table", seed).unwrap();
        run_script(&mut env, policy.as_mut(), seed);
        if policy.finished() && policy.succeeded(&env) {
            let (o, e) = (obj(&env), ee(&env));
            along.push(o[0] - e[0]);
            down.push(o[2] - e[2]);
        }
    }
    assert!(along.len() >= 30, "only {} of 60 grasps succeeded", along.len());
    let mut env = Environment::new(TaskKind::PickPlace, ObsMode::State).unwrap();
    let (mut s_along, mut s_down) = (vec![], vec![]);
    for seed in 0..100u64 {
        env.reset("object_in_gripper", seed).unwrap();
        let (o, e) = (obj(&env), ee(&env));
        let yaw = e[1].atan2(e[0]);
        s_along.push((o[0] - e[0]) * yaw.cos() + (o[1] - e[1]) * yaw.sin());
        s_down.push(o[2] - e[2]);
        if seed < 10 {
            for _ in 0..25 {
                env.step(&[0.0; 8]).unwrap();
            }
            assert!(obj(&env)[2] > 0.12, "seed {seed}: the held cube fell");
        }
    }
    for (name, real, set) in [("along", &along, &s_along), ("down", &down, &s_down)] {
        let ((rm, rs), (sm, ss)) = (stats(real), stats(set));
        println!("{name}: grasps {:.1} ± {:.1} mm ({} grasps), set-up {:.1} ± {:.1} mm", rm * 1e3, rs * 1e3, real.len(), sm * 1e3, ss * 1e3);
        assert!((rm - sm).abs() < 0.003, "{name}: grasps leave the cube at {rm:.4} m, the set-up puts it at {sm:.4} m");
        assert!(ss > 0.5 * rs && ss < 1.5 * rs, "{name}: spread {ss:.4} m against the grasps' {rs:.4} m");
    }
}

/// Every drawer skill ends with the gripper back near its neutral pose — the wrist's 90° turn
/// undone — so that a skill's last state (as the learners observe it) is close to the state the
/// next skill, and the task data, start from. With 8 steps of "press neutral" and nothing after,
/// the drawer skills stopped ~28° short at the wrist; turning the wrist back first and then
/// pressing (measured: version 6, one-period presses, within 8.4 mm and 1.2°; version 7, the long
/// neutral step, 6.6 mm and 1.2°; version 5, presses then the turn: 11 mm and 5.4°).
#[test]
fn drawer_skills_end_back_at_neutral() {
    let mut short = Vec::new();
    let mut worst = (0.0f64, 0.0f64);
    for name in ["drawer_open", "drawer_close", "top_drawer_close", "move_obstruction"] {
        let (spec, mut env, mut policy) = script_env(name);
        for k in 0..3u64 {
            let seed = 30_000 + k;
            env.reset(spec.conditions[k as usize % spec.conditions.len()], seed).unwrap();
            let robot = &env.sim.robot;
            let (p0, q0) = (robot.ee_pos(&env.sim.data), robot.ee_quat(&env.sim.data));
            run_script(&mut env, policy.as_mut(), seed);
            let robot = &env.sim.robot;
            let (p, q) = (robot.ee_pos(&env.sim.data), robot.ee_quat(&env.sim.data));
            let dp = (0..3).map(|i| (p[i] - p0[i]).powi(2)).sum::<f64>().sqrt();
            let dot = (0..4).map(|i| q[i] * q0[i]).sum::<f64>().abs().min(1.0);
            let angle = 2.0 * dot.acos();
            worst = (worst.0.max(dp), worst.1.max(angle));
            if !policy.finished() || dp > 0.015 || angle > 8f64.to_radians() {
                short.push(format!("{name} seed {seed}: finished {}, {:.1} mm and {:.1}° from the start pose", policy.finished(), dp * 1e3, angle.to_degrees()));
            }
        }
    }
    println!("worst end: {:.1} mm, {:.1}° from the neutral start pose", worst.0 * 1e3, worst.1.to_degrees());
    assert!(short.is_empty(), "skills that did not end at neutral: {short:#?}");
}

/// Once a script is done it holds for the rest of the episode: by default still, never pressing
/// "neutral" (the neutral dimension stays below 0.5); with `Hold::Neutral` it presses neutral
/// every step (0.7 plus noise, the original scripts' hold) with the other dimensions noise about
/// zero. Either way the arm stays at the neutral pose where the return left it.
#[test]
fn a_finished_script_holds_still_or_presses_neutral_as_told() {
    let spec = scripted::spec("drawer_open").unwrap();
    let mut env = Environment::new(spec.task, ObsMode::State).unwrap();
    env.set_episode_len(spec.episode_len);
    for hold in [scripted::Hold::Still, scripted::Hold::Neutral] {
        let mut policy = scripted::make_with("drawer_open", scripted::Options { hold, ..Default::default() }).unwrap();
        let seed = 31_000;
        env.reset(spec.conditions[0], seed).unwrap();
        let rng = &mut ChaCha8Rng::seed_from_u64(seed);
        run_script_observing(&mut env, policy.as_mut(), rng, |_, _| {});
        assert!(policy.finished(), "{hold:?}: drawer_open did not finish within the episode");
        let p0 = env.sim.robot.ee_pos(&env.sim.data);
        let (mut presses, mut steps, mut largest_other) = (0usize, 0usize, 0.0f32);
        for _ in 0..12 {
            let a = policy.act(&env, rng);
            presses += (a[7] > 0.5) as usize;
            largest_other = largest_other.max(a[..6].iter().fold(0.0f32, |m, v| m.max(v.abs())));
            steps += 1;
            if env.step(&a).unwrap().truncated {
                break;
            }
        }
        let p = env.sim.robot.ee_pos(&env.sim.data);
        let drift = (0..3).map(|i| (p[i] - p0[i]).powi(2)).sum::<f64>().sqrt();
        println!("{hold:?}: {presses} of {steps} hold steps press neutral; largest other command {largest_other:.2}; drift {:.1} mm", drift * 1e3);
        assert!(steps >= 10, "{hold:?}: only {steps} steps left after the script");
        match hold {
            scripted::Hold::Still => assert_eq!(presses, 0, "the still hold pressed neutral"),
            scripted::Hold::Neutral => {
                assert_eq!(presses, steps, "the neutral hold pressed neutral in {presses} of {steps} steps");
                assert!(largest_other < 0.6, "the neutral hold commanded {largest_other:.2} in a motion dimension");
            }
        }
        assert!(drift < 0.02, "{hold:?}: the arm drifted {:.1} mm during the hold", drift * 1e3);
    }
}

/// Blocked 1 blocks: the open top drawer's floor lies over the bottom drawer's handle, so an
/// opening started there (it does not know about the top drawer) does not open the bottom drawer,
/// while close-top-then-open-bottom does. To scripts version 12 the opening's approach ran low,
/// swept into the open top drawer's front and shoved it shut, and opened the bottom drawer 19
/// times in 20 from blocked 1 (`start_anywhere`), so blocked 1 asked no more than the closed drawer.
#[test]
fn an_opening_from_blocked_1_is_stopped_by_the_top_drawer() {
    let count = |name: &str| {
        let (_, mut env, mut policy) = script_env(name);
        let mut opened = 0;
        for k in 0..8u64 {
            env.reset("blocked_top_open", 45_000 + k).unwrap();
            run_script(&mut env, policy.as_mut(), 45_000 + k);
            opened += (event(&env, "bottom_drawer_open_fraction") > 0.95) as usize;
        }
        opened
    };
    let (direct, closing_first) = (count("drawer_open"), count("close_top_open_bottom"));
    assert!(direct <= 1, "an opening from blocked 1 opened the bottom drawer {direct} times in 8");
    assert!(closing_first >= 5, "close-top-then-open-bottom opened it only {closing_first} times in 8");
}

/// A grasp lifts as soon as its fingers have stopped closing: no step starts from a closed grip
/// whose fingers no longer close and holds still instead of lifting. To scripts version 11 the
/// squeeze held still for a drawn 7–9 steps while the fingers stopped closing after one (8 steps
/// held per grasp here with a 9-step squeeze, 0.2 now), so the data both stayed and lifted at the same grip: of the
/// drawer prior's transitions holding the bottle where it stood, 1,878 were near-still and 304
/// lifted (results/README.md, session 12; `scripts/squeeze_actions.py`), and COG's actor stalled
/// there from blocked 2. Counted from the close command to the first lift.
#[test]
fn grasps_lift_once_the_fingers_settle() {
    use cog::env::GRIPPER_ACTION;
    use cog::scripted::motion::grip_settled;
    let (mut grasps, mut squeeze_steps, mut settled_holds) = (0usize, 0usize, Vec::new());
    for name in ["grasp", "move_obstruction", "take_target"] {
        let seeds: Vec<u64> = (0..6u64).map(|k| 40_000 + k).collect();
        let (n, held, settled) = holds_before_the_rise(name, &seeds, |_, a| a[GRIPPER_ACTION] < -0.5, grip_settled);
        grasps += n;
        squeeze_steps += held;
        settled_holds.extend(settled);
    }
    println!("{grasps} grasps, {squeeze_steps} steps held between the close and the lift");
    assert!(grasps >= 15, "only {grasps} grasps closed");
    assert!(settled_holds.is_empty(), "held still with the fingers settled: {settled_holds:#?}");
}

/// Runs `name`'s script from its first condition for each of `seeds` and watches the steps from
/// an action that `starts` (a gripper command in a given state; each is counted) to the first rise after it (z
/// action above 0.5, the rise's ~0.9 against a hold's 0 ± the noise's 0.1): (actions that
/// started, steps held in between, the held steps that began with `settled` already true).
fn holds_before_the_rise(name: &str, seeds: &[u64], starts: fn(&Environment, &cog::env::Action) -> bool, settled: fn(&Environment) -> bool) -> (usize, usize, Vec<String>) {
    let (spec, mut env, mut policy) = script_env(name);
    let (mut started, mut held, mut settled_holds) = (0usize, 0usize, Vec::new());
    for &seed in seeds {
        env.reset(spec.conditions[0], seed).unwrap();
        let (mut holding, mut risen) = (false, false);
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5eed);
        run_script_observing(&mut env, policy.as_mut(), &mut rng, |env, a| {
            if risen {
                return;
            }
            if starts(env, a) {
                holding = true;
                started += 1;
                return;
            }
            if !holding {
                return;
            }
            if a[2] > 0.5 {
                risen = true;
                return;
            }
            held += 1;
            if settled(env) {
                settled_holds.push(format!("{name} seed {seed} step {}", env.t()));
            }
        });
    }
    (started, held, settled_holds)
}

/// A bottle's put-down rises as soon as the fingers have stopped opening: no step between the
/// open command and the first rise starts with the latch open and the fingers settled. To
/// scripts version 13 the put-down held still for a fixed 4 steps after the open while the
/// fingers stopped opening within one or two, so the data both stayed and rose at the same
/// state: of the blocked-2 prior's transitions with the fingers open around the set-down bottle,
/// 1,014 were near-still and 421 rose (results/README.md, session 19;
/// `scripts/release_actions.py`), and COG's actor stalled there. Counted from the open
/// command (gripper action above 0.5) with the bottle standing on the table (a bottle dropped on
/// the way is not put down: the rise after its open is a move down to the retreat height) to
/// the first rise.
#[test]
fn put_downs_rise_once_the_fingers_settle() {
    use cog::env::GRIPPER_ACTION;
    use cog::scripted::motion::grip_released;
    // The bottle moves start with the gripper open, so their first open command is the release.
    let seeds: Vec<u64> = (41_000..41_008u64).collect();
    let standing = |env: &Environment, a: &cog::env::Action| {
        let d = &env.sim.data;
        let centre = d.xpos(env.sim.model.body("obstruction").unwrap());
        let top = d.site_xpos(env.sim.model.site("obstruction_top").unwrap());
        a[GRIPPER_ACTION] > 0.5 && top[2] - centre[2] > 0.045 && centre[2] < 0.06
    };
    let (releases, held_steps, settled_holds) = holds_before_the_rise("move_obstruction", &seeds, standing, grip_released);
    println!("{releases} releases, {held_steps} steps held between the open and the rise");
    assert!(releases >= 6, "only {releases} of 8 bottle moves released the bottle");
    assert!(settled_holds.is_empty(), "held still with the fingers settled open: {settled_holds:#?}");
}

/// A bottle's grasp closes before the palm meets the bottle's top: no step before the close
/// command starts with the end-effector within 1 mm of the height at which the palm (site
/// `palm`) touches the standing bottle's top (site `obstruction_top`), where it can get no lower.
/// To scripts version 14 the approach aimed 5.5–8.5 cm up, below that height (7.5 cm), and one
/// move in six pressed on the top with the fingers open until the approach's step limit ended it:
/// of the blocked-2 prior's steps with the fingers open around the standing bottle and the
/// end-effector that low, 247 of 599 closed (results/README.md, session 20), and COG's
/// actor pressed there. (Version 14 here: 24 such steps in 7 of 24 moves.)
#[test]
fn bottle_grasps_close_before_the_palm_meets_its_top() {
    use cog::env::GRIPPER_ACTION;
    use cog::scripted::motion::dist3;
    let (spec, mut env, mut policy) = script_env("move_obstruction");
    let (mut closes, mut pressing) = (0usize, Vec::new());
    for seed in 42_000..42_024u64 {
        env.reset(spec.conditions[0], seed).unwrap();
        let palm = env.sim.model.site("palm").unwrap();
        let top = env.sim.model.site("obstruction_top").unwrap();
        let d = &env.sim.data;
        let reach = d.site_xpos(top)[2] - dist3(d.site_xpos(env.sim.robot.ee_site()), d.site_xpos(palm));
        let mut closed = false;
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5eed);
        run_script_observing(&mut env, policy.as_mut(), &mut rng, |env, a| {
            if closed {
                return;
            }
            if a[GRIPPER_ACTION] < -0.5 {
                closed = true;
                closes += 1;
                return;
            }
            let z = env.sim.robot.ee_pos(&env.sim.data)[2];
            if z < reach + 0.001 {
                pressing.push(format!("seed {seed} step {}: ee z {z:.4}, palm's reach {reach:.4}", env.t()));
            }
        });
    }
    println!("{closes} closes, {} steps at the bottle's top before the close", pressing.len());
    assert!(closes >= 20, "only {closes} of 24 bottle moves closed the gripper");
    assert!(pressing.is_empty(), "pressed on the bottle's top with the fingers open: {pressing:#?}");
}

/// A drawer pull ends when the drawer is at its open end stop, a push when it is at its closed
/// one: the opened fraction is in the observation, so the data never both drags on and lets go
/// at the same state. Scripts version 7 pulled on for a travel drawn per episode (0.09–0.14 m
/// for a 0.10 m drawer), and the policies learnt from it went on pulling against the end stop
/// for the rest of the episode (results/README.md, attempt "drawer, end stop"). Counted: steps
/// that start with the fingers down in the handle's gap (ee below 7 cm) and the drawer past the
/// stop's threshold, and whose action still drags along y by more than 0.5 (the pulls' speeds are
/// 0.5–0.8; the action noise's σ is 0.1); and their mean drag, which must be near 0.
#[test]
fn drawer_pulls_and_pushes_end_at_the_end_stop() {
    let mut at_stop = 0usize;
    let mut drag_sum = 0.0f64;
    let mut dragging = Vec::new();
    for (name, open) in [("drawer_open", true), ("drawer_close", false), ("close_top_open_bottom", true)] {
        let (spec, mut env, mut policy) = script_env(name);
        for seed in 31_000..31_020u64 {
            env.reset(spec.conditions[0], seed).unwrap();
            run_script_observing(&mut env, policy.as_mut(), &mut ChaCha8Rng::seed_from_u64(seed), |env, a| {
                let f = event(env, "bottom_drawer_open_fraction");
                let z = env.sim.robot.ee_pos(&env.sim.data)[2];
                let stopped = if open { f > 0.99 } else { f < 0.005 };
                if stopped && z < 0.07 {
                    at_stop += 1;
                    let drag = if open { -a[1] } else { a[1] };
                    drag_sum += drag as f64;
                    if drag > 0.5 {
                        dragging.push(format!("{name} seed {seed} step {}: fraction {f:.3}, y action {:.2}", env.t(), a[1]));
                    }
                }
            });
        }
    }
    assert!(at_stop > 20, "only {at_stop} steps at an end stop: the test does not see the pulls' ends");
    let mean = drag_sum / at_stop as f64;
    println!("{at_stop} steps at an end stop, mean drag {mean:.3}");
    assert!(dragging.is_empty() && mean < 0.1, "{} of {at_stop} steps at the end stop still drag the drawer (mean {mean:.2}): {dragging:#?}", dragging.len());
}

/// The end-effector within 1.5 cm (y) of the hook point and below 6 cm: the fingers down in the
/// gap behind the bottom drawer's bar, where the openings pull from.
fn fingers_in_the_handles_gap(env: &Environment, hook: usize) -> bool {
    let (p, h) = (env.sim.robot.ee_pos(&env.sim.data), env.sim.data.site_xpos(hook));
    (p[1] - h[1]).abs() < 0.015 && p[2] < 0.06
}

/// Closing the bottom drawer pushes its bar from in front, so that a close never holds still or
/// lifts with the fingers in the gap behind the bar of the closed drawer — where every opening
/// starts its pull. Scripts version 8 pushed from inside the gap, and 31 % of the prior's
/// transitions at that state (drawer closed, fingers in the gap) were a close's hold and lift;
/// a COG policy then stalled there with near-zero actions (results/README.md, attempt "drawer,
/// push in front"). Counted: steps of `drawer_close` that start with the drawer closed (< 0.05)
/// and the end-effector within 1.5 cm (y) and below 6 cm of the hook point in the gap.
#[test]
fn a_drawer_close_never_ends_in_the_handles_gap() {
    let (spec, mut env, mut policy) = script_env("drawer_close");
    let hook = env.sim.model.site("bottom_handle_hook").unwrap();
    let (mut closed, mut in_gap, mut successes) = (0usize, Vec::new(), 0usize);
    for seed in 32_000..32_020u64 {
        env.reset(spec.conditions[0], seed).unwrap();
        run_script_observing(&mut env, policy.as_mut(), &mut ChaCha8Rng::seed_from_u64(seed), |env, _| {
            if event(env, "bottom_drawer_open_fraction") < 0.05 {
                closed += 1;
                if fingers_in_the_handles_gap(env, hook) {
                    let (p, h) = (env.sim.robot.ee_pos(&env.sim.data), env.sim.data.site_xpos(hook));
                    in_gap.push(format!("seed {seed} step {}: ee y {:.3} z {:.3}, hook y {:.3}", env.t(), p[1], p[2], h[1]));
                }
            }
        });
        successes += policy.succeeded(&env) as usize;
    }
    assert!(successes >= 10 && closed > 20, "only {successes} of 20 closes succeeded ({closed} steps at the closed drawer): the test does not see their ends");
    assert!(in_gap.is_empty(), "{} of {closed} steps at the closed drawer with the fingers in the handle's gap: {in_gap:#?}", in_gap.len());
}

/// The suboptimal openings (`drawer_open_suboptimal`, `close_top_open_bottom_suboptimal`, for
/// per-condition priors) reach the state the openings pull from — fingers down in the closed
/// drawer's handle gap — and there push along +y in about half of their steps where
/// `drawer_open` and `close_top_open_bottom` always pull along −y; each ends its script (neutral)
/// inside the episode, nearly always (the dithered pull runs up to 40 steps). That look-alike
/// start with both directions after it is what a prior mixing the two is for
/// (`src/scripted/drawer.rs`).
#[test]
fn the_suboptimal_opening_dithers_where_the_opening_pulls() {
    let mut bad = Vec::new();
    for (name, dithers) in [("drawer_open", false), ("drawer_open_suboptimal", true), ("close_top_open_bottom", false), ("close_top_open_bottom_suboptimal", true)] {
        let (spec, mut env, mut policy) = script_env(name);
        let hook = env.sim.model.site("bottom_handle_hook").unwrap();
        let (mut hooked, mut pushes, mut steps, mut finished) = (0usize, 0usize, 0usize, 0usize);
        for seed in 34_000..34_020u64 {
            env.reset(spec.conditions[0], seed).unwrap();
            let mut entered = false;
            run_script_observing(&mut env, policy.as_mut(), &mut ChaCha8Rng::seed_from_u64(seed), |env, a| {
                if event(env, "bottom_drawer_open_fraction") < 0.05 && fingers_in_the_handles_gap(env, hook) {
                    entered = true;
                    pushes += (a[1] > 0.2) as usize;
                    steps += 1;
                }
            });
            hooked += entered as usize;
            finished += policy.finished() as usize;
        }
        let share = pushes as f64 / steps.max(1) as f64;
        println!("{name}: {hooked}/20 reach the gap; there {pushes} of {steps} steps push along +y; {finished}/20 finish");
        assert!(hooked >= 15, "{name}: only {hooked} of 20 episodes reach the handle's gap");
        assert!(finished >= 18, "{name}: the script ended inside the episode in only {finished} of 20");
        if (dithers && share < 0.3) || (!dithers && share > 0.05) {
            bad.push(format!("{name}: {share:.2} of its steps in the gap push"));
        }
    }
    assert!(bad.is_empty(), "{bad:?}");
}

/// `Options::reversal` sets the dithered pull's chance of pushing: at 0.2 the suboptimal opening
/// pushes in fewer of its steps at the handle's gap than at the default ½, and opens the drawer
/// more often (measured over 200 episodes each: 0.5 → 10 %, 0.35 → 52 %, 0.2 → 76 %).
#[test]
fn the_reversal_chance_sets_how_often_the_dithered_pull_pushes() {
    let spec = scripted::spec("drawer_open_suboptimal").unwrap();
    let mut env = Environment::new(spec.task, ObsMode::State).unwrap();
    env.set_episode_len(spec.episode_len);
    let hook = env.sim.model.site("bottom_handle_hook").unwrap();
    let mut seen = Vec::new();
    for reversal in [scripted::REVERSAL, 0.2] {
        let mut policy = scripted::make_with("drawer_open_suboptimal", scripted::Options { reversal, ..Default::default() }).unwrap();
        let (mut pushes, mut steps, mut opened) = (0usize, 0usize, 0usize);
        for seed in 35_000..35_020u64 {
            env.reset(spec.conditions[0], seed).unwrap();
            run_script_observing(&mut env, policy.as_mut(), &mut ChaCha8Rng::seed_from_u64(seed), |env, a| {
                if event(env, "bottom_drawer_open_fraction") < 0.05 && fingers_in_the_handles_gap(env, hook) {
                    pushes += (a[1] > 0.2) as usize;
                    steps += 1;
                }
            });
            opened += policy.succeeded(&env) as usize;
        }
        let share = pushes as f64 / steps.max(1) as f64;
        println!("reversal {reversal}: {share:.2} of {steps} steps in the gap push; {opened}/20 open the drawer");
        seen.push((share, opened));
    }
    let ((share_half, opened_half), (share_low, opened_low)) = (seen[0], seen[1]);
    assert!(share_low < share_half - 0.1, "reversal 0.2 pushes in {share_low:.2} of the gap's steps, ½ in {share_half:.2}");
    assert!(opened_low > opened_half + 4, "reversal 0.2 opens {opened_low}/20, ½ opens {opened_half}/20");
    assert!(scripted::make_with("drawer_open_suboptimal", scripted::Options { reversal: 1.0, ..Default::default() }).is_err());
}

/// The bottle moves (`move_obstruction`, from blocked 2) leave the bottle standing where the
/// openings from the closed drawer start with it: upright (its centre within 3 mm of its resting
/// height) in the parked box of the scene (`obstruction_parked_low/high`, within 1 cm), so that
/// the prior data links "move the bottle" to "open the drawer". Scripts version 9 left it so in
/// 30 % of its successful moves (the others dropped it, tipped, or let it roll off the table,
/// and COG scored 0 from blocked 2 in every run: results/README.md, scripts version 10);
/// measured at version 10: ~78 % of 90.
#[test]
fn bottle_moves_leave_the_bottle_standing_where_openings_start() {
    let (spec, mut env, mut policy) = script_env("move_obstruction");
    let bottle = env.sim.model.body("obstruction").unwrap();
    let lo = env.sim.model.numeric("obstruction_parked_low").unwrap().to_vec();
    let hi = env.sim.model.numeric("obstruction_parked_high").unwrap().to_vec();
    let (mut successes, mut standing, mut elsewhere) = (0usize, 0usize, Vec::new());
    for seed in 33_000..33_040u64 {
        env.reset(spec.conditions[0], seed).unwrap();
        let rest_z = env.sim.data.xpos(bottle)[2];
        run_script_observing(&mut env, policy.as_mut(), &mut ChaCha8Rng::seed_from_u64(seed), |_, _| {});
        if !policy.succeeded(&env) {
            continue;
        }
        successes += 1;
        let p = env.sim.data.xpos(bottle);
        let in_box = (0..2).all(|i| p[i] >= lo[i] - 0.01 && p[i] <= hi[i] + 0.01);
        if in_box && (p[2] - rest_z).abs() < 0.003 {
            standing += 1;
        } else {
            elsewhere.push(format!("seed {seed}: bottle at ({:.3}, {:.3}, {:.3})", p[0], p[1], p[2]));
        }
    }
    println!("{standing} of {successes} successful bottle moves leave it standing in the parked box");
    assert!(successes >= 30, "only {successes} of 40 bottle moves succeeded");
    assert!(standing as f64 >= 0.6 * successes as f64, "only {standing} of {successes} successful bottle moves leave the bottle standing in the parked box: {elsewhere:#?}");
}

/// Runs the scripts `names` one after another from `condition` in one episode without a step
/// limit, each to its end (its return to neutral included) and the next from where it stopped,
/// stopping after a script that fails: the step at which the task first succeeds (`None` if it
/// never does) and each script's length.
fn chain(env: &mut Environment, condition: &str, names: &[&str], seed: u64) -> (Option<usize>, Vec<usize>) {
    env.set_episode_len(1_000);
    env.reset(condition, seed).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5eed);
    let (mut first_success, mut lengths) = (None, Vec::new());
    for name in names {
        let mut policy = scripted::make(name).unwrap();
        policy.reset(env, &mut rng);
        let t0 = env.t();
        while !policy.finished() {
            let a = policy.act(env, &mut rng);
            let s = env.step(&a).unwrap();
            if s.success && first_success.is_none() {
                first_success = Some(env.t());
            }
            if s.truncated {
                return (first_success, lengths);
            }
        }
        lengths.push(env.t() - t0);
        if !policy.succeeded(env) {
            break;
        }
    }
    (first_success, lengths)
}

/// The chains of skills COG composes from the drawer's novel conditions fit the paper's 80-step
/// evaluation: most successful chains from the closed drawer and blocked 1, and a good part of
/// those from blocked 2, first succeed within 80 steps. At scripts version 10 (every drawer
/// skill turned the wrist 90° and back) none from blocked 1 or 2 did: 90–110 and 131–157 steps
/// (results/README.md, session 11); version 11: closed 37–55, blocked 1 49–69, blocked 2 72–94.
#[test]
fn drawer_skill_chains_fit_the_evaluation() {
    let mut env = Environment::new(cog::env::TaskKind::Drawer, ObsMode::State).unwrap();
    let horizon = cog::env::TaskKind::Drawer.episode_len();
    for (condition, names, share) in [
        ("closed_drawer", &["drawer_open", "take_target"][..], 0.9),
        ("blocked_top_open", &["close_top_open_bottom", "take_target"][..], 0.9),
        ("blocked_obstacle", &["move_obstruction", "drawer_open", "take_target"][..], 0.3),
    ] {
        let steps: Vec<usize> = (41_000..41_020).filter_map(|seed| chain(&mut env, condition, names, seed).0).collect();
        let fit = steps.iter().filter(|&&t| t <= horizon).count();
        assert!(steps.len() >= 5, "{condition}: only {} of 20 chains succeeded", steps.len());
        assert!(fit as f64 >= share * steps.len() as f64, "{condition}: {fit} of {} successful chains first succeed within {horizon} steps: {steps:?}", steps.len());
    }
}

/// The prior's skills chained as COG must chain them from each initial condition, each script run
/// to its end (its return to neutral included) and the next started where it stopped, in one
/// episode without a step limit: at which step the task first succeeds (the target taken out of
/// the drawer; the object in the tray), against the paper's evaluation length (80 steps for the
/// drawer, 40 for pick-place). Prints, per chain, the successful chains' first-success steps
/// (median, range), how many fit in the evaluation, and each script's median length.
/// `SCRIPTED_EPISODES=40 cargo test --release --test scripted -- --ignored --nocapture chain_lengths`
#[test]
#[ignore]
fn chain_lengths() {
    let n: u64 = std::env::var("SCRIPTED_EPISODES").ok().and_then(|v| v.parse().ok()).unwrap_or(40);
    use cog::env::TaskKind::{Drawer, PickPlace};
    let chains: &[(cog::env::TaskKind, &str, &[&str])] = &[
        (PickPlace, "object_in_gripper", &["place"]),
        (PickPlace, "object_on_table", &["grasp", "place"]),
        (Drawer, "open_drawer", &["take_target"]),
        (Drawer, "closed_drawer", &["drawer_open", "take_target"]),
        (Drawer, "blocked_top_open", &["close_top_open_bottom", "take_target"]),
        (Drawer, "blocked_top_open", &["close_top_open_bottom_direct", "take_target"]),
        (Drawer, "blocked_top_open", &["top_drawer_close", "drawer_open", "take_target"]),
        (Drawer, "blocked_top_open", &["drawer_open", "take_target"]),
        (Drawer, "blocked_obstacle", &["move_obstruction", "drawer_open", "take_target"]),
    ];
    for &(task, condition, names) in chains {
        let horizon = task.episode_len();
        let mut env = Environment::new(task, ObsMode::State).unwrap();
        let mut steps = Vec::new();
        let mut skill_steps = vec![Vec::new(); names.len()];
        for seed in 40_000..40_000 + n {
            let (first, lengths) = chain(&mut env, condition, names, seed);
            for (k, l) in lengths.into_iter().enumerate() {
                skill_steps[k].push(l);
            }
            steps.extend(first);
        }
        steps.sort_unstable();
        let fit = steps.iter().filter(|&&t| t <= horizon).count();
        let med = |v: &mut Vec<usize>| {
            v.sort_unstable();
            v.get(v.len() / 2).copied().unwrap_or(0)
        };
        let per_skill: Vec<String> = names.iter().zip(skill_steps.iter_mut()).map(|(nm, v)| format!("{nm} {}", med(v))).collect();
        println!(
            "{condition:17} {:55} {:2}/{n} chains succeed; first success at step median {:3} (range {:3}–{:3}); {fit} within {horizon}; median steps per script: {}",
            names.join(" → "),
            steps.len(),
            steps.get(steps.len() / 2).copied().unwrap_or(0),
            steps.first().copied().unwrap_or(0),
            steps.last().copied().unwrap_or(0),
            per_skill.join(", ")
        );
    }
}

/// From blocked 1, a straight descent right after the top drawer shuts (the learned policies'
/// move there) catches the gripper's servo box on the closed front's top edge in a third of the
/// closes at the push site's height; pushing 18 mm lower (`Options::push_drop`) still shuts the
/// drawer and lets nearly every such descent pass (results/README.md, session 34; `cog
/// push-probe` prints the same for more drops and episodes).
#[test]
fn lower_top_drawer_pushes_let_a_straight_descent_pass_the_front() {
    let at_site = scripted::drawer::push_drop_probe(0.0, 30, 7).unwrap();
    let lower = scripted::drawer::push_drop_probe(0.018, 30, 7).unwrap();
    assert_eq!((at_site.shut, lower.shut), (30, 30), "every close shuts the drawer");
    assert!(at_site.past_front <= 24, "at the site's height some descents catch: {at_site:?}");
    assert!(lower.past_front >= 27 && lower.past_front > at_site.past_front + 3, "18 mm lower they pass: {lower:?} against {at_site:?}");
}

/// `close_top_open_bottom_direct` runs on from the top drawer's close into the bottom opening, as
/// roboverse's `DrawerCloseOpenTransfer` does: between the close and the fingers' arrival in the
/// bottom handle's gap it never rises more than 3 cm above the push (the neutral pose is ~7 cm
/// higher), and it gets there in fewer steps than `close_top_open_bottom`, which backs off, goes
/// to neutral and approaches from the neutral height (and does rise). Same seeds for both.
#[test]
fn the_direct_close_then_open_runs_on_from_the_close() {
    let mut summary = Vec::new();
    for name in ["close_top_open_bottom", "close_top_open_bottom_direct"] {
        let (spec, mut env, mut policy) = script_env(name);
        let hook = env.sim.model.site("bottom_handle_hook").unwrap();
        let push = env.sim.model.site("top_drawer_push").unwrap();
        let (mut reached, mut steps, mut highest) = (0usize, 0usize, f64::NEG_INFINITY);
        for seed in 33_000..33_020u64 {
            env.reset(spec.conditions[0], seed).unwrap();
            let push_z = env.sim.data.site_xpos(push)[2];
            let (mut closed_at, mut top, mut done) = (None, f64::NEG_INFINITY, false);
            run_script_observing(&mut env, policy.as_mut(), &mut ChaCha8Rng::seed_from_u64(seed), |env, _| {
                if done {
                    return;
                }
                if closed_at.is_none() && event(env, "top_drawer_closed") > 0.5 {
                    closed_at = Some(env.t());
                }
                if let Some(t0) = closed_at {
                    top = top.max(env.sim.robot.ee_pos(&env.sim.data)[2] - push_z);
                    if fingers_in_the_handles_gap(env, hook) {
                        reached += 1;
                        steps += env.t() - t0;
                        done = true;
                    }
                }
            });
            if done {
                highest = highest.max(top);
            }
        }
        assert!(reached >= 15, "{name}: only {reached} of 20 episodes closed the top drawer and reached the bottom handle's gap");
        summary.push((name, steps as f64 / reached as f64, highest));
    }
    println!("{summary:?}");
    let [(_, neutral_steps, neutral_top), (_, direct_steps, direct_top)] = summary[..] else { unreachable!() };
    assert!(neutral_top > 0.05, "close_top_open_bottom rose only {neutral_top:.3} m above the push: the test does not see its neutral");
    assert!(direct_top < 0.03, "the direct close-then-open rose {direct_top:.3} m above the push between the close and the handle");
    assert!(direct_steps + 5.0 < neutral_steps, "the direct close-then-open took {direct_steps:.1} steps from the close to the handle, against {neutral_steps:.1} with the neutral between");
}

/// `Options::descent_aim`: with 0 a grasp's descent aims at its object's centre, so its closes
/// sit nearer the centre in x and y than those of the default descent, which aims where the
/// approach did (Algorithm 1's N(0, 6 mm) per axis); the drawer's `take_target` and pick-place's
/// `grasp`, the same seeds, 30 grasps each. A spread above 6 mm is refused; which scripts read it.
#[test]
fn a_centred_descent_closes_nearer_the_targets_centre() {
    use cog::env::GRIPPER_ACTION;
    use cog::scripted::motion::dist_xy;
    for (name, body) in [("take_target", "target_object"), ("grasp", "object")] {
        let mut mean_offset = Vec::new();
        for descent_aim in [None, Some(0.0)] {
            let (spec, mut env, _) = script_env(name);
            let target = env.sim.model.body(body).unwrap();
            let mut policy = scripted::make_with(name, scripted::Options { descent_aim, ..Default::default() }).unwrap();
            let mut offsets = Vec::new();
            for seed in 45_000..45_030u64 {
                env.reset(spec.conditions[0], seed).unwrap();
                let mut at_close = None;
                run_script_observing(&mut env, policy.as_mut(), &mut ChaCha8Rng::seed_from_u64(seed), |env, a| {
                    if at_close.is_none() && a[GRIPPER_ACTION] < -0.5 {
                        at_close = Some(dist_xy(env.sim.robot.ee_pos(&env.sim.data), env.sim.data.xpos(target)));
                    }
                });
                offsets.push(at_close.unwrap_or_else(|| panic!("{name}, descent_aim {descent_aim:?}, seed {seed}: the grasp never closed")));
            }
            mean_offset.push(offsets.iter().sum::<f64>() / offsets.len() as f64);
        }
        let (aimed, centred) = (mean_offset[0], mean_offset[1]);
        eprintln!("{name}: mean xy offset at the close over 30 grasps: {centred:.4} m centred, {aimed:.4} m aimed as the approach");
        assert!(centred < 0.7 * aimed && centred < 0.006, "{name}: mean xy offset at the close: {centred:.4} m centred against {aimed:.4} m aimed as the approach");
    }
    assert!(scripted::Options { descent_aim: Some(0.007), ..Default::default() }.validate_descent_aim("f").is_err());
    for name in ["take_target", "grasp", "grasp_hold", "pick_place"] {
        assert!(scripted::reads_descent_aim(name), "{name}");
    }
    assert!(!scripted::reads_descent_aim("grasp_retry") && !scripted::reads_descent_aim("place") && !scripted::reads_descent_aim("drawer_open"));
}
