//! Datasets: round trip, determinism across worker counts, refusal of truncated or interrupted
//! files, and that Python reads them with numpy alone.

use cog::data::collect::{collect, CollectSpec};
use cog::data::{DataKind, Dataset, DatasetWriter, EpisodeRecord, Metadata, PolicyShare, Span, FORMAT, FORMAT_VERSION};
use cog::env::{ObsMode, Observation, TaskKind};
use std::path::Path;

fn synthetic_meta(episodes: usize, t: usize, dim: usize) -> Metadata {
    Metadata {
        format: FORMAT.into(),
        format_version: FORMAT_VERSION,
        task: "pick_place".into(),
        kind: DataKind::Task,
        obs_mode: "state".into(),
        seed: 0,
        episode_len: t,
        episodes,
        transitions: episodes * t,
        policies: vec![PolicyShare { name: "a".into(), weight: 1.0 }, PolicyShare { name: "b".into(), weight: 2.0 }],
        reversal: None,
        target_jitter: None,
        hold: None,
        push_drop: None,
        gripper_noise: None,
        descent_aim: None,
        motion_noise: None,
        conditions: vec!["object_in_gripper".into(), "object_on_table".into()],
        observation_layout: (0..dim).map(|i| format!("x{i}")).collect(),
        robot_state_layout: (0..9).map(|i| format!("r{i}")).collect(),
        event_names: vec!["e0".into(), "e1".into()],
        created_by: "test".into(),
    }
}

fn synthetic_episode(e: usize, t: usize, dim: usize) -> EpisodeRecord {
    let v = |k: usize, j: usize| (e * 1000 + k * 10 + j) as f32 * 0.5;
    EpisodeRecord {
        observations: (0..=t)
            .map(|k| Observation {
                robot: std::array::from_fn(|j| v(k, j) + 0.25),
                image: Vec::new(),
                state: (0..dim).map(|j| v(k, j)).collect(),
            })
            .collect(),
        actions: (0..t).map(|k| std::array::from_fn(|j| -v(k, j))).collect(),
        rewards: (0..t).map(|k| (k == t - 1) as u8 as f32).collect(),
        events: (0..t).map(|k| vec![k as f32, e as f32]).collect(),
        policy: (e % 2) as u8,
        condition: 1,
        success: e % 3 == 0,
        script_len: t - e % 3,
    }
}

#[test]
fn a_written_dataset_reads_back_identically() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("syn.npz");
    let (episodes, t, dim) = (5, 7, 4);
    let meta = synthetic_meta(episodes, t, dim);
    let mut w = DatasetWriter::create(&path, meta.clone()).unwrap();
    let eps: Vec<_> = (0..episodes).map(|e| synthetic_episode(e, t, dim)).collect();
    for ep in &eps {
        w.write_episode(ep).unwrap();
    }
    assert!(!path.exists(), "nothing under the final name before finish");
    w.finish().unwrap();
    let d = Dataset::open(&path).unwrap();
    assert_eq!(d.meta, meta);
    for (e, ep) in eps.iter().enumerate() {
        for k in 0..t {
            let i = e * t + k;
            assert_eq!(d.state(d.obs_index[i] as usize), &ep.observations[k].state[..]);
            assert_eq!(d.state(d.next_obs_index[i] as usize), &ep.observations[k + 1].state[..]);
            assert_eq!(&d.actions[i * 8..(i + 1) * 8], &ep.actions[k][..]);
            assert_eq!(d.rewards[i], ep.rewards[k]);
            assert_eq!(d.event_value(i, 0), k as f32);
            assert_eq!(d.event_value(i, 1), e as f32);
            assert_eq!(&d.robot_states[d.obs_index[i] as usize * 9..][..9], &ep.observations[k].robot[..]);
        }
        assert_eq!(d.episode_starts[e], (e * t) as i64);
        assert_eq!(d.episode_success[e], ep.success as u8);
        assert_eq!(d.episode_lengths[e], ep.script_len as i64);
        assert_eq!(d.episode_policy[e], ep.policy);
    }
}

#[test]
fn an_unfinished_writer_leaves_only_a_partial_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("half.npz");
    let mut w = DatasetWriter::create(&path, synthetic_meta(4, 3, 2)).unwrap();
    w.write_episode(&synthetic_episode(0, 3, 2)).unwrap();
    let err = w.finish().unwrap_err().to_string();
    assert!(err.contains("1 of its 4 episodes"), "{err}");
    assert!(!path.exists());
    let err = Dataset::open(&path).unwrap_err().to_string();
    assert!(err.contains("half.npz") && err.contains("interrupted"), "{err}");
}

#[test]
fn truncated_and_corrupt_files_are_refused_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("full.npz");
    let mut w = DatasetWriter::create(&path, synthetic_meta(3, 5, 3)).unwrap();
    for e in 0..3 {
        w.write_episode(&synthetic_episode(e, 5, 3)).unwrap();
    }
    w.finish().unwrap();
    let bytes = std::fs::read(&path).unwrap();
    for cut in [0, 100, bytes.len() / 2, bytes.len() - 1] {
        let p = dir.path().join(format!("cut{cut}.npz"));
        std::fs::write(&p, &bytes[..cut]).unwrap();
        let err = Dataset::open(&p).unwrap_err().to_string();
        assert!(err.contains(&format!("cut{cut}.npz")), "{err}");
        assert!(err.contains("truncated") || err.contains("not a complete dataset"), "{err}");
    }
    // A file of the right length whose directory was damaged.
    let mut bad = bytes.clone();
    let n = bad.len();
    bad[n - 60] ^= 0xff;
    let p = dir.path().join("damaged.npz");
    std::fs::write(&p, &bad).unwrap();
    let err = Dataset::open(&p).unwrap_err().to_string();
    assert!(err.contains("damaged.npz"), "{err}");
    let err = Dataset::open(&dir.path().join("none.npz")).unwrap_err().to_string();
    assert!(err.contains("none.npz") && err.contains("no such"), "{err}");
}

fn random_spec(obs: ObsMode, workers: usize) -> CollectSpec {
    CollectSpec {
        task: TaskKind::Drawer,
        kind: DataKind::Prior,
        obs,
        transitions: 150,
        seed: 11,
        policies: vec![PolicyShare { name: "random".into(), weight: 1.0 }],
        starts: cog::data::Starts::Own,
        episode_len: 25,
        workers,
        options: Default::default(),
        target_jitter: None,
    }
}

#[test]
fn same_seed_gives_the_same_bytes_whatever_the_worker_count() {
    let dir = tempfile::tempdir().unwrap();
    let a = dir.path().join("a.npz");
    let b = dir.path().join("b.npz");
    let r = collect(&random_spec(ObsMode::State, 2), &a, false).unwrap();
    assert_eq!((r.episodes, r.transitions), (6, 150));
    collect(&random_spec(ObsMode::State, 1), &b, false).unwrap();
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    let mut other = random_spec(ObsMode::State, 2);
    other.seed = 12;
    collect(&other, &b, false).unwrap();
    assert_ne!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap(), "another seed, other data");
    let d = Dataset::open(&a).unwrap();
    assert_eq!(d.meta.state_dim(), 23);
    assert!(d.rewards.iter().all(|&r| r == 0.0), "random actions never take the target out");
}

#[test]
fn unknown_policies_are_refused_before_anything_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x.npz");
    let mut spec = random_spec(ObsMode::State, 1);
    spec.policies = vec![PolicyShare { name: "teleport".into(), weight: 1.0 }];
    let err = collect(&spec, &out, false).unwrap_err().to_string();
    assert!(err.contains("teleport"), "{err}");
    assert!(!out.exists() && !cog::data::npz::partial_path(&out).exists());
}

/// The numpy that scripts/setup.sh installs into .deps/numpy (or any numpy python3 finds).
fn python_with_numpy() -> Option<std::process::Command> {
    let local = Path::new(env!("CARGO_MANIFEST_DIR")).join(".deps/numpy");
    let mut c = std::process::Command::new("python3");
    if local.is_dir() {
        c.env("PYTHONPATH", &local);
    }
    let ok = std::process::Command::new("python3")
        .env("PYTHONPATH", &local)
        .args(["-c", "import numpy"])
        .status()
        .map(|s| s.success())
        .unwrap_or(false);
    ok.then_some(c)
}

#[test]
fn python_reads_a_pixel_dataset_with_numpy_alone() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("px.npz");
    collect(&random_spec(ObsMode::Pixels, 2), &path, false).unwrap();
    let d = Dataset::open(&path).unwrap();
    let mut img = vec![0u8; 48 * 48 * 3];
    d.read_image(d.next_obs_index[30] as usize, &mut img).unwrap();
    let mut py = python_with_numpy().expect("python3 with numpy (scripts/setup.sh installs it into .deps/numpy)");
    let script = r#"
import sys, json, numpy as np
d = np.load(sys.argv[1])
m = json.loads(bytes(d["metadata"]))
o = d["observations"]
assert o.shape == (6 * 26, 48, 48, 3) and o.dtype == np.uint8, o.shape
assert d["actions"].shape == (150, 8) and d["rewards"].shape == (150,)
assert m["task"] == "drawer" and m["obs_mode"] == "pixels"
sys.stdout.write(o[d["next_obs_index"][30]].tobytes().hex())
"#;
    let out = py.args(["-c", script, path.to_str().unwrap()]).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let hex: String = img.iter().map(|b| format!("{b:02x}")).collect();
    assert_eq!(String::from_utf8_lossy(&out.stdout), hex, "numpy sees the same image bytes");
}

#[test]
fn the_default_drawer_prior_never_touches_the_object_in_the_drawer() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("prior.npz");
    let spec = CollectSpec {
        task: TaskKind::Drawer,
        kind: DataKind::Prior,
        obs: ObsMode::State,
        transitions: 30 * 80,
        seed: 2,
        policies: cog::data::collect::default_policies(TaskKind::Drawer, DataKind::Prior),
        starts: cog::data::Starts::Own,
        episode_len: 80,
        workers: 2,
        options: Default::default(),
        target_jitter: None,
    };
    let r = collect(&spec, &path, false).unwrap();
    assert_eq!(r.episodes, 30);
    let d = Dataset::open(&path).unwrap();
    let touched = d.event("target_touched").unwrap();
    assert!((0..d.len()).all(|i| d.event_value(i, touched) == 0.0), "a prior policy touched the target");
    assert!(d.rewards.iter().all(|&r| r == 0.0));
    let opened = d.event("bottom_drawer_opened").unwrap();
    assert!((0..d.len()).any(|i| d.event_value(i, opened) == 1.0), "some prior episodes open the drawer");
    assert!(r.policies.iter().filter(|p| p.episodes > 0).count() >= 5, "the mixture is used");
}

/// `Starts::Any` starts every prior skill from any of the drawer's conditions (so the start no
/// longer names the skill), never touches the object in the drawer from them either, and is
/// refused for task data; `Starts::Own` keeps each skill to its own conditions.
#[test]
fn an_any_start_prior_starts_every_skill_anywhere_and_never_touches_the_target() {
    let dir = tempfile::tempdir().unwrap();
    let skills = ["drawer_open", "move_obstruction", "close_top_open_bottom"];
    let spec = |starts, kind| CollectSpec {
        task: TaskKind::Drawer,
        kind,
        obs: ObsMode::State,
        transitions: 36 * 80,
        seed: 3,
        policies: skills.iter().map(|n| PolicyShare { name: n.to_string(), weight: 1.0 }).collect(),
        starts,
        episode_len: 80,
        workers: 2,
        options: Default::default(),
        target_jitter: None,
    };
    let mut per_skill = Vec::new();
    for starts in [cog::data::Starts::Own, cog::data::Starts::Any] {
        let path = dir.path().join(format!("{starts:?}.npz"));
        collect(&spec(starts, DataKind::Prior), &path, false).unwrap();
        let d = Dataset::open(&path).unwrap();
        let touched = d.event("target_touched").unwrap();
        assert!((0..d.len()).all(|i| d.event_value(i, touched) == 0.0), "{starts:?}: a prior policy touched the target");
        let conditions: Vec<usize> = (0..skills.len())
            .map(|p| {
                let mut seen: Vec<u8> = (0..d.meta.episodes).filter(|&e| d.episode_policy[e] as usize == p).map(|e| d.episode_condition[e]).collect();
                seen.sort_unstable();
                seen.dedup();
                seen.len()
            })
            .collect();
        per_skill.push(conditions);
    }
    assert_eq!(per_skill[0], vec![1, 1, 1], "own starts: each skill from its one condition");
    assert!(per_skill[1].iter().all(|&n| n >= 3), "any starts: each skill from (nearly) every condition: {:?}", per_skill[1]);
    let err = collect(&spec(cog::data::Starts::Any, DataKind::Task), &dir.path().join("task.npz"), false).unwrap_err().to_string();
    assert!(err.contains("prior"), "{err}");
}

#[test]
fn episode_lengths_mark_where_each_script_ended_and_only_idling_follows() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("prior.npz");
    let spec = CollectSpec {
        task: TaskKind::PickPlace,
        kind: DataKind::Prior,
        obs: ObsMode::State,
        transitions: 12 * 40,
        seed: 5,
        policies: vec![PolicyShare { name: "grasp".into(), weight: 1.0 }],
        starts: cog::data::Starts::Own,
        episode_len: 40,
        workers: 2,
        options: Default::default(),
        target_jitter: None,
    };
    collect(&spec, &path, false).unwrap();
    let d = Dataset::open(&path).unwrap();
    let ended = d.episode_lengths.iter().filter(|&&l| (10..40).contains(&l)).count();
    assert!(ended >= 9, "grasp + lift + neutral return ends inside 40 steps: {:?}", d.episode_lengths);
    for e in 0..d.meta.episodes {
        let script = d.episode_span(e, Span::Script);
        // The script's last step may press "neutral"; nothing after it commands the gripper or neutral.
        for i in script.end..d.episode_span(e, Span::Whole).end {
            let a = &d.actions[i * 8..(i + 1) * 8];
            assert!(a[6].abs() < 0.5 && a[7] < 0.5, "episode {e} step {i}: not idle after its script ended: {a:?}");
        }
        assert!(d.actions[script.start * 8..script.end * 8].chunks(8).any(|a| a[7] > 0.5), "episode {e}: its script returns to neutral");
    }
    assert_eq!(d.meta.hold, None, "the default hold is not written into the metadata");
    // The original scripts' hold: "neutral" pressed on every step after the script, recorded in
    // the metadata; the scripts' own steps are the same bytes.
    let pressing = dir.path().join("prior_neutral.npz");
    let options = cog::scripted::Options { hold: cog::scripted::Hold::Neutral, ..Default::default() };
    collect(&CollectSpec { options, ..spec }, &pressing, false).unwrap();
    let n = Dataset::open(&pressing).unwrap();
    assert_eq!(n.meta.hold, Some(cog::scripted::Hold::Neutral));
    assert_eq!(n.episode_lengths, d.episode_lengths);
    let mut idle = 0;
    for e in 0..n.meta.episodes {
        let (script, all) = (n.episode_span(e, Span::Script), n.episode_span(e, Span::Whole));
        assert_eq!(n.actions[all.start * 8..script.end * 8], d.actions[all.start * 8..script.end * 8], "episode {e}: the script's steps changed");
        for i in script.end..all.end {
            let a = &n.actions[i * 8..(i + 1) * 8];
            assert!(a[6].abs() < 0.5 && a[7] > 0.5, "episode {e} step {i}: the neutral hold did not press neutral: {a:?}");
            idle += 1;
        }
    }
    assert!(idle > 100, "only {idle} hold steps");
}

#[test]
fn rollouts_write_frames_a_contact_sheet_a_gif_and_a_csv() {
    use cog::rollout::{record, RolloutOptions, Scripted};
    let dir = tempfile::tempdir().unwrap();
    let mut env = cog::env::Environment::new(TaskKind::PickPlace, ObsMode::State).unwrap();
    env.set_episode_len(12);
    let mut actor = Scripted(cog::scripted::make("place").unwrap());
    let opts = RolloutOptions { condition: "object_in_gripper".into(), episodes: 2, seed: 4, view_size: 96, frames: true };
    let eps = record(&mut env, &mut actor, &opts, dir.path()).unwrap();
    assert_eq!(eps.len(), 2);
    for (k, e) in eps.iter().enumerate() {
        let ep = dir.path().join(format!("episode_{k:03}"));
        assert_eq!(e.steps, 12);
        assert!(e.own_goal.is_some());
        for t in [0, 12] {
            let a = image::open(ep.join(format!("agent/{t:04}.png"))).unwrap();
            assert_eq!((a.width(), a.height()), (48, 48));
            let v = image::open(ep.join(format!("view/{t:04}.png"))).unwrap();
            assert_eq!((v.width(), v.height()), (96, 96));
        }
        assert!(!ep.join("agent/0013.png").exists());
        let sheet = image::open(ep.join("contact_sheet.png")).unwrap();
        assert!(sheet.width() > 128 * 5, "a grid of frames");
        let gif = std::fs::read(ep.join("episode.gif")).unwrap();
        assert_eq!(&gif[..6], b"GIF89a");
        let csv = std::fs::read_to_string(ep.join("steps.csv")).unwrap();
        assert_eq!(csv.lines().count(), 13, "header + one row per step");
        let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
        assert_eq!(&header[..4], &["t", "reward", "success", "object_grasped"]);
        // The state each action was chosen in, then the action; the first row's state is the reset's.
        let first = env.reset("object_in_gripper", e.seed).unwrap();
        let row: Vec<&str> = csv.lines().nth(1).unwrap().split(',').collect();
        assert_eq!(row.len(), header.len());
        let names = env.state_names();
        let at = header.iter().position(|h| *h == format!("s_{}", names[0])).expect("state columns");
        for (i, n) in names.iter().enumerate() {
            assert_eq!(header[at + i], format!("s_{n}"));
            let v: f32 = row[at + i].parse().unwrap();
            assert!((v - first.state[i]).abs() < 1e-4, "{n}: {v} vs {}", first.state[i]);
        }
        assert_eq!(header[at + names.len()], "a0");
    }
    let summary = std::fs::read_to_string(dir.path().join("episodes.csv")).unwrap();
    assert_eq!(summary.lines().count(), 3);
}

/// A drawer task dataset with `target_jitter` places its targets over the wider box, records the
/// half-widths in its metadata, and its scripted take-out still succeeds from there.
#[test]
fn a_widened_target_jitter_reaches_the_task_data_and_its_metadata() {
    let dir = tempfile::tempdir().unwrap();
    let spec = |jitter| CollectSpec {
        task: TaskKind::Drawer,
        kind: DataKind::Task,
        obs: ObsMode::State,
        transitions: 16 * 80,
        seed: 4,
        policies: cog::data::collect::default_policies(TaskKind::Drawer, DataKind::Task),
        starts: cog::data::Starts::Own,
        episode_len: 80,
        workers: 2,
        options: Default::default(),
        target_jitter: jitter,
    };
    let mut spreads = Vec::new();
    for (name, jitter) in [("default", None), ("wide", Some([0.01, 0.02]))] {
        let path = dir.path().join(format!("{name}.npz"));
        let r = collect(&spec(jitter), &path, false).unwrap();
        let d = Dataset::open(&path).unwrap();
        assert_eq!(d.meta.target_jitter, jitter);
        let y = d.meta.observation_layout.iter().position(|n| n == "target_y").unwrap();
        let starts: Vec<f32> = (0..d.meta.episodes).map(|e| d.state(e * (d.meta.episode_len + 1))[y]).collect();
        let spread = starts.iter().cloned().fold(f32::MIN, f32::max) - starts.iter().cloned().fold(f32::MAX, f32::min);
        println!("{name}: target y spread {spread:.4} m, {}/{} taken out", r.policies[0].successes, r.policies[0].episodes);
        assert!(r.policies[0].successes >= 12, "{name}: the scripted take-out succeeds in {}/16", r.policies[0].successes);
        spreads.push(spread);
    }
    assert!(spreads[0] <= 0.0121 && spreads[1] > 0.02, "target y spreads {spreads:?}");
}

/// `Options::descent_aim` is recorded in a dataset's metadata and changes its episodes where a
/// policy reads it (the drawer's `take_target`, pick-place's `grasp`); a mixture without one
/// does not read it, and its metadata does not say it.
#[test]
fn the_descent_aim_is_recorded_where_it_is_read() {
    let dir = tempfile::tempdir().unwrap();
    // Four episodes of one script, the descent aimed as `descent_aim` says.
    let of = |task, kind, name: &str, episode_len: usize, descent_aim| CollectSpec {
        task,
        kind,
        transitions: 4 * episode_len,
        seed: 5,
        policies: vec![PolicyShare { name: name.into(), weight: 1.0 }],
        episode_len,
        options: cog::scripted::Options { descent_aim, ..Default::default() },
        ..random_spec(ObsMode::State, 2)
    };
    let task = |descent_aim| of(TaskKind::Drawer, DataKind::Task, "take_target", 80, descent_aim);
    let (aimed, centred) = (dir.path().join("aimed.npz"), dir.path().join("centred.npz"));
    collect(&task(None), &aimed, false).unwrap();
    collect(&task(Some(0.0)), &centred, false).unwrap();
    let (a, c) = (Dataset::open(&aimed).unwrap(), Dataset::open(&centred).unwrap());
    assert_eq!((a.meta.descent_aim, c.meta.descent_aim), (None, Some(0.0)));
    assert_ne!(a.actions, c.actions, "a centred descent, other actions");
    let grasps = |descent_aim| of(TaskKind::PickPlace, DataKind::Prior, "grasp", 40, descent_aim);
    let [aimed, centred, drawn] = ["g_aimed.npz", "g_centred.npz", "g_drawn.npz"].map(|f| dir.path().join(f));
    collect(&grasps(None), &aimed, false).unwrap();
    collect(&grasps(Some(0.0)), &centred, false).unwrap();
    collect(&grasps(Some(0.003)), &drawn, false).unwrap();
    let [a, c, d] = [aimed, centred, drawn].map(|p| Dataset::open(&p).unwrap());
    assert_eq!((a.meta.descent_aim, c.meta.descent_aim, d.meta.descent_aim), (None, Some(0.0), Some(0.003)));
    assert!(a.actions != c.actions && c.actions != d.actions && a.actions != d.actions, "each descent aim, other grasps");
    // Centred, no draw is added: the approach and its noise are the same, so the first steps too.
    assert_eq!(a.actions[..3 * 8], c.actions[..3 * 8]);
    let mut prior = random_spec(ObsMode::State, 1);
    prior.options.descent_aim = Some(0.0);
    let p = dir.path().join("prior.npz");
    collect(&prior, &p, false).unwrap();
    assert_eq!(Dataset::open(&p).unwrap().meta.descent_aim, None);
}
