//! run-experiment end to end on a tiny config: collection, two methods, two seeds, evaluation,
//! table, plots and rollouts; resume after a simulated kill; bad configs refused.

use std::path::Path;
use std::process::Command;

fn tiny_config(out: &Path, methods: &str, extra: &str) -> String {
    format!(
        r#"
name = "tiny"
task = "pick_place"
obs = "state"
methods = [{methods}]
seeds = [0, 1]
workers = {workers}
output = "{out}"

[data.prior]
transitions = 400
seed = 3

[data.task]
transitions = 200
seed = 4

[training]
gradient_steps = 60
checkpoint_every = 20

[eval]
every = 20
episodes = 1
final_trials = 2
rollouts = 1
rollout_size = 64

[learner]
batch_size = 32
hidden = [32, 32]
bc_warmstart_steps = 10
{extra}
"#,
        out = out.display(),
        workers = if extra.contains("workers") { "1" } else { "2" },
    )
}

fn run_experiment(args: &[&str], env: &[(&str, &str)]) -> (i32, String, String) {
    let mut c = Command::new(env!("CARGO_BIN_EXE_run-experiment"));
    c.args(args);
    for (k, v) in env {
        c.env(k, v);
    }
    let o = c.output().unwrap();
    (o.status.code().unwrap_or(-1), String::from_utf8_lossy(&o.stdout).into(), String::from_utf8_lossy(&o.stderr).into())
}

#[test]
fn a_tiny_experiment_runs_end_to_end() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let cfg = dir.path().join("tiny.toml");
    std::fs::write(&cfg, tiny_config(&out, r#""bc_all", "cog""#, "")).unwrap();
    let (code, stdout, stderr) = run_experiment(&[cfg.to_str().unwrap()], &[]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("summary.md"), "{stdout}");
    // Without a terminal the progress bars give way to one log line per evaluation.
    assert!(stderr.contains("cog-s0 step ") && stderr.contains("steps/s since the last") && stderr.contains("q_data"), "{stderr}");
    // Each method's training data are named before the cells start.
    assert!(stderr.contains("bc_all: ") && stderr.contains("of each batch from the task data (the union, uniformly)"), "{stderr}");

    let table = std::fs::read_to_string(out.join("table.md")).unwrap();
    assert!(table.contains("BC all") && table.contains("COG"), "{table}");
    for row in ["object in gripper", "object on the table"] {
        let line = table.lines().find(|l| l.contains(row)).unwrap_or_else(|| panic!("no row {row}:\n{table}"));
        let cells: Vec<&str> = line.split('|').map(str::trim).filter(|c| !c.is_empty()).skip(1).collect();
        assert_eq!(cells.len(), 2, "{line}");
        for c in cells {
            let (mean, std) = c.split_once(" (").unwrap_or_else(|| panic!("not 'mean (std)': {c}"));
            assert!(mean.parse::<f64>().is_ok() && std.trim_end_matches(')').parse::<f64>().is_ok(), "not 'mean (std)': {c}");
        }
    }
    let csv = std::fs::read_to_string(out.join("table.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 2 * 2, "{csv}");
    let results: cog::experiment::results::Results = serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap();
    assert_eq!(results.cells.len(), 4);
    for c in &results.cells {
        assert_eq!(c.steps, 60);
        assert_eq!(c.curve.iter().map(|p| p.step).collect::<Vec<_>>(), vec![20, 40, 60]);
        assert_eq!(c.final_eval.len(), 2);
        assert!(c.final_eval.values().all(|f| f.trials == 2));
    }
    let curves = image::open(out.join("curves.png")).unwrap();
    assert!(curves.width() > 300);
    for m in ["bc_all", "cog"] {
        for c in ["object_in_gripper", "object_on_table"] {
            let ep = out.join("rollouts").join(m).join(c).join("episode_000");
            assert!(ep.join("contact_sheet.png").exists() && ep.join("episode.gif").exists(), "{}", ep.display());
        }
    }
    assert!(out.join("diagnostics/cog-s0.png").exists());
    let summary = std::fs::read_to_string(out.join("summary.md")).unwrap();
    assert!(summary.contains("table.md") && summary.contains("curves.png"));
    // The datasets were collected once, into the output folder.
    assert_eq!(std::fs::read_dir(out.join("data")).unwrap().count(), 2);

    // A second run finds everything finished and redoes nothing.
    let before = std::fs::metadata(out.join("cells/cog-s1/result.json")).unwrap().modified().unwrap();
    let (code, _, stderr) = run_experiment(&[cfg.to_str().unwrap()], &[]);
    assert_eq!(code, 0, "{stderr}");
    assert_eq!(std::fs::metadata(out.join("cells/cog-s1/result.json")).unwrap().modified().unwrap(), before);

    // cog eval on a saved policy uses the same evaluation.
    let policy = out.join("cells/cog-s0/policy.pt");
    let o = Command::new(env!("CARGO_BIN_EXE_cog"))
        .args(["eval", "--checkpoint", policy.to_str().unwrap(), "--task", "pick_place", "--condition", "object_on_table", "--trials", "2"])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success() && text.contains("success rate") && text.contains("/2 trials"), "{text}{}", String::from_utf8_lossy(&o.stderr));
    // --stochastic samples the actions from a stream seeded by --seed: the same seed gives the
    // same episodes, and they are not the mode's.
    let steps = |name: &str, extra: &[&str]| {
        let dir = out.join(name);
        let mut args = vec!["eval", "--checkpoint", policy.to_str().unwrap(), "--task", "pick_place", "--condition", "object_in_gripper",
            "--trials", "1", "--seed", "3", "--rollouts", dir.to_str().unwrap(), "--rollout-episodes", "1"];
        args.extend_from_slice(extra);
        let o = Command::new(env!("CARGO_BIN_EXE_cog")).args(&args).output().unwrap();
        let text = String::from_utf8_lossy(&o.stdout).to_string();
        assert!(o.status.success(), "{text}{}", String::from_utf8_lossy(&o.stderr));
        (text, std::fs::read_to_string(dir.join("episode_000/steps.csv")).unwrap())
    };
    let (det, det_steps) = steps("eval_mode", &[]);
    let (sto, sto_steps) = steps("eval_sampled", &["--stochastic"]);
    let (_, sto_again) = steps("eval_sampled_again", &["--stochastic"]);
    assert!(det.contains("deterministic actions") && sto.contains("sampled actions"), "{det}{sto}");
    assert_eq!(sto_steps, sto_again, "the same seed must give the same sampled episode");
    assert_ne!(sto_steps, det_steps, "sampled actions must differ from the mode's");
    let o = Command::new(env!("CARGO_BIN_EXE_cog"))
        .args(["eval", "--checkpoint", policy.to_str().unwrap(), "--task", "pick_place", "--condition", "in_tray"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("object_in_gripper, object_on_table"));

    // cog q-profile reads the cell's checkpoint and prints Q along both datasets' episodes.
    let o = Command::new(env!("CARGO_BIN_EXE_cog")).args(["q-profile", cfg.to_str().unwrap(), "--method", "cog", "--seed", "1"]).output().unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success() && text.contains("cog-s1 at step") && text.contains("prior data") && text.contains("task data") && text.contains(" t0 "), "{text}{}", String::from_utf8_lossy(&o.stderr));
    assert!(text.contains("grasp decisions") && text.contains("Q(pi, close) | gripper sigma | samples close"), "{text}");
    assert!(text.contains("successful episodes by skill and initial condition"), "{text}");
    assert!(!text.contains("the checkpoint's own policy"), "{text}");
    // --rollouts N adds N episodes of the checkpoint's own policy per initial condition, with Q along each.
    let o = Command::new(env!("CARGO_BIN_EXE_cog")).args(["q-profile", cfg.to_str().unwrap(), "--seed", "1", "--rollouts", "2"]).output().unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success() && text.contains("the checkpoint's own policy"), "{text}{}", String::from_utf8_lossy(&o.stderr));
    for condition in ["object_in_gripper", "object_on_table"] {
        for k in 0..2 {
            let line = text.lines().find(|l| l.starts_with(&format!("{condition} episode {k} ("))).unwrap_or_else(|| panic!("no {condition} episode {k}: {text}"));
            assert!(line.contains("solved") && line.contains(" t0 ") && line.contains(" t38 "), "{line}");
        }
    }
    assert!(!text.contains("object_on_table episode 2 ("), "{text}");
    // --skill adds one prior policy's step-by-step profile; a policy the prior lacks is an error naming those it has.
    let o = Command::new(env!("CARGO_BIN_EXE_cog")).args(["q-profile", cfg.to_str().unwrap(), "--seed", "1", "--skill", "grasp"]).output().unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success() && text.contains("grasp's ") && text.contains("step by step back from the script's end"), "{text}{}", String::from_utf8_lossy(&o.stderr));
    let o = Command::new(env!("CARGO_BIN_EXE_cog")).args(["q-profile", cfg.to_str().unwrap(), "--seed", "1", "--skill", "move_obstruction"]).output().unwrap();
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("--skill move_obstruction: not a policy of the prior data") && err.contains("grasp"), "{err}");
    let o = Command::new(env!("CARGO_BIN_EXE_cog")).args(["q-profile", cfg.to_str().unwrap(), "--method", "bc_all"]).output().unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("not an RL method"), "{}", String::from_utf8_lossy(&o.stderr));
    // A run made with `run-experiment --output DIR` is found with `q-profile --output DIR`.
    let elsewhere = dir.path().join("elsewhere.toml");
    std::fs::write(&elsewhere, tiny_config(&dir.path().join("nowhere"), r#""bc_all", "cog""#, "")).unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_cog")).args(["q-profile", elsewhere.to_str().unwrap(), "--seed", "1"]).output().unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("no checkpoint"), "{}", String::from_utf8_lossy(&o.stderr));
    let o = Command::new(env!("CARGO_BIN_EXE_cog")).args(["q-profile", elsewhere.to_str().unwrap(), "--seed", "1", "--output", out.to_str().unwrap()]).output().unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success() && text.contains("cog-s1 at step"), "{text}{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn a_killed_run_resumes_without_redoing_finished_cells() {
    let dir = tempfile::tempdir().unwrap();
    let (killed, clean) = (dir.path().join("killed"), dir.path().join("clean"));
    let cfg_k = dir.path().join("k.toml");
    let cfg_c = dir.path().join("c.toml");
    // One worker: cells run in order; bc_all-s0 checkpoints at steps 20 and 40 and finishes, then
    // bc_all-s1 is killed right after its checkpoint at step 40.
    std::fs::write(&cfg_k, tiny_config(&killed, r#""bc_all""#, "# workers=1")).unwrap();
    std::fs::write(&cfg_c, tiny_config(&clean, r#""bc_all""#, "# workers=1")).unwrap();
    let (code, _, stderr) = run_experiment(&[cfg_k.to_str().unwrap()], &[("COG_TEST_KILL_AFTER_CHECKPOINTS", "4")]);
    assert_eq!(code, 137, "{stderr}");
    let first = killed.join("cells/bc_all-s0/result.json");
    assert!(first.exists(), "the first cell finished before the kill");
    assert!(!killed.join("cells/bc_all-s1/result.json").exists());
    assert!(!killed.join("table.md").exists(), "no report from an unfinished run");
    let stamp = std::fs::metadata(&first).unwrap().modified().unwrap();
    let (code, plan, stderr) = run_experiment(&["--check", cfg_k.to_str().unwrap()], &[]);
    assert_eq!(code, 0, "{stderr}");
    assert!(plan.contains("bc_all-s0: finished\n") && plan.contains("bc_all-s1: resumes from step 40\n"), "{plan}");
    let (_, plan, _) = run_experiment(&["--check", cfg_c.to_str().unwrap()], &[]);
    assert!(plan.contains("bc_all-s0: new\n") && plan.contains("bc_all-s1: new\n"), "{plan}");

    let (code, _, stderr) = run_experiment(&[cfg_k.to_str().unwrap()], &[]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stderr.contains("1 of 2 cells already finished"), "{stderr}");
    assert_eq!(std::fs::metadata(&first).unwrap().modified().unwrap(), stamp, "the finished cell was not redone");

    // The resumed cell ends exactly where an uninterrupted run does (CPU, same seed).
    let (code, _, stderr) = run_experiment(&[cfg_c.to_str().unwrap()], &[]);
    assert_eq!(code, 0, "{stderr}");
    let read = |p: &Path| {
        let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap();
        (v["result"]["curve"].clone(), v["result"]["diagnostics"].clone(), v["result"]["final_eval"].clone())
    };
    assert_eq!(read(&killed.join("cells/bc_all-s1/result.json")), read(&clean.join("cells/bc_all-s1/result.json")));
}

#[test]
fn finished_cells_are_reused_by_configs_with_the_same_settings() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let hash_of = |p: &Path| -> String {
        let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap();
        v["config_hash"].as_str().unwrap().to_string()
    };
    let first = dir.path().join("first.toml");
    std::fs::write(&first, tiny_config(&out, r#""bc_all""#, "")).unwrap();
    let (code, _, stderr) = run_experiment(&[first.to_str().unwrap()], &[]);
    assert_eq!(code, 0, "{stderr}");
    let s0 = out.join("cells/bc_all-s0/result.json");
    let stamp = std::fs::metadata(&s0).unwrap().modified().unwrap();

    // Another name, a comment, one worker and a third seed: only the new seed trains.
    let more_text = tiny_config(&out, r#""bc_all""#, "# workers=1").replace("seeds = [0, 1]", "seeds = [0, 1, 2]").replace(r#"name = "tiny""#, r#"name = "tiny_more""#);
    let more = dir.path().join("more.toml");
    std::fs::write(&more, &more_text).unwrap();
    let (code, _, stderr) = run_experiment(&[more.to_str().unwrap()], &[]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stderr.contains("2 of 3 cells already finished"), "{stderr}");
    assert_eq!(std::fs::metadata(&s0).unwrap().modified().unwrap(), stamp, "the finished cell was not redone");
    assert!(out.join("cells/bc_all-s2/result.json").exists());

    // A record from before the settings hash carries its config file's hash: it is taken when
    // that file is this config, and stamped with the settings hash.
    let s1 = out.join("cells/bc_all-s1/result.json");
    let mut v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&s1).unwrap()).unwrap();
    v["config_hash"] = format!("{:016x}", cog::experiment::config::fnv1a64(more_text.as_bytes())).into();
    std::fs::write(&s1, serde_json::to_vec(&v).unwrap()).unwrap();
    let (code, _, stderr) = run_experiment(&[more.to_str().unwrap()], &[]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stderr.contains("3 of 3 cells already finished"), "{stderr}");
    assert_eq!(hash_of(&s1), hash_of(&s0));

    // The report's rollouts are its first seed's: a run of seed 2 alone in this folder records
    // seed 2's, and the run of seeds 0-2 after it records seed 0's again.
    let recorded_by = || std::fs::read_to_string(out.join("rollouts/bc_all/object_on_table/policy.txt")).unwrap().trim().to_string();
    assert_eq!(recorded_by(), "bc_all-s0 after 60 steps");
    let only2 = dir.path().join("only2.toml");
    std::fs::write(&only2, more_text.replace("seeds = [0, 1, 2]", "seeds = [2]")).unwrap();
    let (code, _, stderr) = run_experiment(&[only2.to_str().unwrap()], &[]);
    assert_eq!(code, 0, "{stderr}");
    assert_eq!(recorded_by(), "bc_all-s2 after 60 steps");
    let (code, _, stderr) = run_experiment(&[more.to_str().unwrap()], &[]);
    assert_eq!(code, 0, "{stderr}");
    assert_eq!(recorded_by(), "bc_all-s0 after 60 steps");

    // A cell folder copied into another run with the same settings is taken as it is.
    let copied = dir.path().join("copied");
    std::fs::create_dir_all(copied.join("cells")).unwrap();
    for sub in ["data", "cells/bc_all-s2"] {
        std::fs::create_dir_all(copied.join(sub)).unwrap();
        for f in std::fs::read_dir(out.join(sub)).unwrap() {
            let f = f.unwrap().path();
            std::fs::copy(&f, copied.join(sub).join(f.file_name().unwrap())).unwrap();
        }
    }
    let other = dir.path().join("other.toml");
    std::fs::write(&other, tiny_config(&copied, r#""bc_all""#, "").replace("seeds = [0, 1]", "seeds = [2]")).unwrap();
    let (code, _, stderr) = run_experiment(&[other.to_str().unwrap()], &[]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stderr.contains("1 of 1 cells already finished"), "{stderr}");
    assert!(copied.join("table.md").exists());

    // Settings BC all does not read (CQL's α, the discount, BC-init's phase, the warm start)
    // keep its cells: their records carry the cell's own hash, not the whole config's.
    let rl_text = more_text
        .replace("bc_warmstart_steps = 10", "bc_warmstart_steps = 20\ncql_alpha = 3.0\ndiscount = 0.9")
        .replace("checkpoint_every = 20", "checkpoint_every = 20\nbc_init_steps = 7");
    let rl = dir.path().join("rl.toml");
    std::fs::write(&rl, &rl_text).unwrap();
    let (code, _, stderr) = run_experiment(&[rl.to_str().unwrap()], &[]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stderr.contains("3 of 3 cells already finished"), "{stderr}");
    assert_eq!(std::fs::metadata(&s0).unwrap().modified().unwrap(), stamp, "the finished cell was not redone");
    let hash_printed = |p: &Path| {
        let (code, out, err) = run_experiment(&["--check", p.to_str().unwrap()], &[]);
        assert_eq!(code, 0, "{err}");
        format!("{out}{err}").split("settings hash ").nth(1).unwrap().trim().to_string()
    };
    assert_ne!(hash_printed(&more), hash_printed(&rl), "the whole config's hash moved");
    let (_, plan, _) = run_experiment(&["--check", rl.to_str().unwrap()], &[]);
    assert!(["bc_all-s0: finished", "bc_all-s1: finished", "bc_all-s2: finished"].iter().all(|l| plan.contains(l)), "{plan}");
    // And the first config still takes them.
    let (code, _, stderr) = run_experiment(&[more.to_str().unwrap()], &[]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stderr.contains("3 of 3 cells already finished"), "{stderr}");

    // A changed learner setting is refused, naming the cell and what to do.
    let changed = dir.path().join("changed.toml");
    std::fs::write(&changed, more_text.replace("batch_size = 32", "batch_size = 16")).unwrap();
    let (code, _, stderr) = run_experiment(&[changed.to_str().unwrap()], &[]);
    assert_eq!(code, 1, "{stderr}");
    let line = stderr.trim().lines().last().unwrap();
    assert!(line.contains("bc_all-s0") && line.contains("other settings") && line.contains("--fresh"), "{stderr}");
    assert_eq!(std::fs::metadata(&s0).unwrap().modified().unwrap(), stamp, "the refused run changed nothing");
    assert_eq!(std::fs::read_to_string(out.join("config.toml")).unwrap(), more_text, "the run's config.toml is the last one that ran");
}

#[test]
fn reuse_takes_other_runs_finished_cells_and_datasets_into_one_table() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b, c) = (dir.path().join("a"), dir.path().join("b"), dir.path().join("c"));
    let cfg = |out: &Path, seeds: &str, name: &str| {
        let p = dir.path().join(format!("{name}.toml"));
        std::fs::write(&p, tiny_config(out, r#""bc_all""#, "").replace("seeds = [0, 1]", seeds)).unwrap();
        p
    };
    let (cfg_a, cfg_b, cfg_c) = (cfg(&a, "seeds = [0, 1]", "a"), cfg(&b, "seeds = [2]", "b"), cfg(&c, "seeds = [0, 1, 2]", "c"));
    for p in [&cfg_a, &cfg_b] {
        let (code, _, stderr) = run_experiment(&[p.to_str().unwrap()], &[]);
        assert_eq!(code, 0, "{stderr}");
    }
    let (sa, sb, sc) = (a.to_str().unwrap(), b.to_str().unwrap(), cfg_c.to_str().unwrap());

    // --check says where each cell would come from and writes nothing.
    let (code, plan, stderr) = run_experiment(&["--check", sc, "--reuse", sa, "--reuse", sb], &[]);
    assert_eq!(code, 0, "{stderr}");
    for (cell, from) in [("bc_all-s0", &a), ("bc_all-s1", &a), ("bc_all-s2", &b)] {
        let line = format!("{cell}: finished in {}; reused", from.join("cells").join(cell).display());
        assert!(plan.contains(&line), "{line} not in {plan}");
    }
    assert!(!c.exists(), "--check wrote {}", c.display());

    // The run takes the three cells and both datasets, trains and collects nothing, and its
    // table holds every seed's rates as their own runs computed them.
    let (code, _, stderr) = run_experiment(&[sc, "--reuse", sa, "--reuse", sb], &[]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stderr.contains("3 of 3 cells already finished") && !stderr.contains("collected"), "{stderr}");
    assert_eq!(stderr.matches(": reused from ").count(), 5, "three cells and two datasets: {stderr}");
    let cells_of = |run: &Path| -> Vec<serde_json::Value> {
        let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(run.join("results.json")).unwrap()).unwrap();
        v["cells"].as_array().unwrap().clone()
    };
    let mut theirs = cells_of(&a);
    theirs.extend(cells_of(&b));
    assert_eq!(cells_of(&c), theirs);
    for (cell, from) in [("bc_all-s0", &a), ("bc_all-s2", &b)] {
        for f in ["result.json", "policy.pt"] {
            assert_eq!(std::fs::read(c.join("cells").join(cell).join(f)).unwrap(), std::fs::read(from.join("cells").join(cell).join(f)).unwrap(), "{cell}/{f}");
        }
    }
    for f in std::fs::read_dir(a.join("data")).unwrap() {
        let f = f.unwrap().path();
        assert_eq!(std::fs::read(&f).unwrap(), std::fs::read(c.join("data").join(f.file_name().unwrap())).unwrap());
    }
    // Again: the folder's own cells are kept, nothing is taken twice.
    let (code, _, stderr) = run_experiment(&[sc, "--reuse", sa], &[]);
    assert_eq!(code, 0, "{stderr}");
    assert!(!stderr.contains("reused from"), "{stderr}");

    // Cells computed with other settings are refused, naming the record; nothing is written.
    let d = dir.path().join("d");
    let changed = dir.path().join("changed.toml");
    std::fs::write(&changed, tiny_config(&d, r#""bc_all""#, "").replace("batch_size = 32", "batch_size = 16")).unwrap();
    for check in [true, false] {
        let mut args = vec![changed.to_str().unwrap(), "--reuse", sa];
        if check {
            args.insert(0, "--check");
        }
        let (code, _, stderr) = run_experiment(&args, &[]);
        assert_eq!(code, 1, "{stderr}");
        let line = stderr.trim().lines().last().unwrap();
        let record = a.join("cells/bc_all-s0/result.json");
        assert!(line.contains(&record.display().to_string()) && line.contains("other settings") && line.contains(&format!("leave {sa} out")), "{stderr}");
        assert!(!d.join("cells").exists(), "the refused run wrote cells");
    }
    // A folder that is not a run's output.
    let (code, _, stderr) = run_experiment(&[sc, "--reuse", dir.path().join("nothing").to_str().unwrap()], &[]);
    assert_eq!(code, 1, "{stderr}");
    assert!(stderr.trim().lines().last().unwrap().contains("not a run folder"), "{stderr}");
}

#[test]
fn kept_checkpoints_change_nothing_and_q_profile_reads_them() {
    let dir = tempfile::tempdir().unwrap();
    let (plain, kept) = (dir.path().join("plain"), dir.path().join("kept"));
    let text = |out: &Path, keep: bool| {
        let t = tiny_config(out, r#""cog""#, "# workers=1").replace("seeds = [0, 1]", "seeds = [0]");
        if keep {
            t.replace("checkpoint_every = 20\n", "checkpoint_every = 20\nkeep_checkpoints = true\n")
        } else {
            t
        }
    };
    let (plain_cfg, kept_cfg) = (dir.path().join("plain.toml"), dir.path().join("kept.toml"));
    std::fs::write(&plain_cfg, text(&plain, false)).unwrap();
    std::fs::write(&kept_cfg, text(&kept, true)).unwrap();
    assert!(std::fs::read_to_string(&kept_cfg).unwrap().contains("keep_checkpoints = true"));
    for cfg in [&plain_cfg, &kept_cfg] {
        let (code, _, stderr) = run_experiment(&[cfg.to_str().unwrap()], &[]);
        assert_eq!(code, 0, "{stderr}");
    }
    // The same training, the same record, the same settings hash.
    let read = |out: &Path| {
        let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("cells/cog-s0/result.json")).unwrap()).unwrap();
        (v["config_hash"].clone(), v["result"]["curve"].clone(), v["result"]["diagnostics"].clone(), v["result"]["final_eval"].clone())
    };
    assert_eq!(read(&plain), read(&kept));
    assert!(!plain.join("cells/cog-s0/checkpoints").exists());
    // Every periodic checkpoint and the final learner, each with its policy; the last is the cell's policy.
    let ck = kept.join("cells/cog-s0/checkpoints");
    for step in [20, 40, 60] {
        assert!(ck.join(format!("phase0-step{step:06}.ckpt")).exists() && ck.join(format!("policy-step{step:06}.pt")).exists(), "step {step}");
    }
    assert_eq!(std::fs::read_dir(&ck).unwrap().count(), 6);
    let weights = |p: &Path| -> Vec<(String, Vec<f32>)> {
        let mut v: Vec<(String, Vec<f32>)> = tch::Tensor::load_multi(p)
            .unwrap()
            .into_iter()
            .filter(|(_, t)| t.kind() == tch::Kind::Float)
            .map(|(n, t)| (n, Vec::<f32>::try_from(t.flatten(0, -1)).unwrap()))
            .collect();
        v.sort_by(|a, b| a.0.cmp(&b.0));
        v
    };
    let last = weights(&ck.join("policy-step000060.pt"));
    assert!(last.len() >= 4, "{:?}", last.iter().map(|w| &w.0).collect::<Vec<_>>());
    assert_eq!(last, weights(&kept.join("cells/cog-s0/policy.pt")));
    assert_ne!(weights(&ck.join("policy-step000020.pt")), last);
    // q-profile --step N reads the learner kept at N; a step not kept is an error listing those that are.
    let q_profile = |cfg: &Path, step: &str| Command::new(env!("CARGO_BIN_EXE_cog")).args(["q-profile", cfg.to_str().unwrap(), "--step", step]).output().unwrap();
    for step in ["20", "60"] {
        let o = q_profile(&kept_cfg, step);
        let out = String::from_utf8_lossy(&o.stdout);
        assert!(o.status.success() && out.starts_with(&format!("cog-s0 at step {step} (")), "{out}{}", String::from_utf8_lossy(&o.stderr));
    }
    let o = q_profile(&kept_cfg, "50");
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("phase0-step000050.ckpt: no such kept checkpoint (kept: 20, 40, 60)"), "{err}");
    let o = q_profile(&plain_cfg, "20");
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("(kept: none)") && err.contains("keep_checkpoints = true"), "{err}");
}

#[test]
fn extend_trains_finished_cells_on_to_a_longer_config_as_a_fresh_run_would() {
    let dir = tempfile::tempdir().unwrap();
    let (short, fresh) = (dir.path().join("short"), dir.path().join("fresh"));
    let one_seed = |out: &Path, steps: u64, bc_init_steps: &str| {
        tiny_config(out, r#""cog", "bc_init""#, "# workers=1")
            .replace("seeds = [0, 1]", "seeds = [0]")
            .replace("gradient_steps = 60\n", &format!("gradient_steps = {steps}\n{bc_init_steps}"))
    };
    let write = |name: &str, text: String| {
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        p.to_str().unwrap().to_string()
    };
    let short_cfg = write("short.toml", one_seed(&short, 60, "bc_init_steps = 20\n"));
    let (code, _, stderr) = run_experiment(&[&short_cfg], &[]);
    assert_eq!(code, 0, "{stderr}");
    let stamp = |out: &Path| std::fs::read_to_string(out.join("rollouts/cog/object_on_table/policy.txt")).unwrap().trim().to_string();
    assert_eq!(stamp(&short), "cog-s0 after 60 steps");

    // The same settings with 100 steps: refused without --extend, naming it and changing nothing.
    let long_text = one_seed(&short, 100, "bc_init_steps = 20\n");
    let long_cfg = write("long.toml", long_text.clone());
    let record = short.join("cells/cog-s0/result.json");
    let before = std::fs::read(&record).unwrap();
    let (code, _, stderr) = run_experiment(&[&long_cfg], &[]);
    assert_eq!(code, 1, "{stderr}");
    let line = stderr.trim().lines().last().unwrap();
    assert!(line.contains("cog-s0") && line.contains("trained for 60 gradient steps") && line.contains("--extend"), "{stderr}");
    assert_eq!(std::fs::read(&record).unwrap(), before, "the refused run changed nothing");
    // `--check` says the same, and with --extend what would extend.
    let (code, _, stderr) = run_experiment(&["--check", &long_cfg], &[]);
    assert_eq!(code, 1, "{stderr}");
    assert!(stderr.contains("cog-s0/result.json: trained for 60 gradient steps") && stderr.contains("--extend"), "{stderr}");
    let (code, stdout, stderr) = run_experiment(&["--check", "--extend", &long_cfg], &[]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("cog-s0: trained for 60 steps; extends to 100") && stdout.contains("bc_init-s0: trained for 60 steps"), "{stdout}");
    assert_eq!(std::fs::read(&record).unwrap(), before, "--check changed nothing");
    // Records from before they carried their step count: a finished one tells it by its steps.
    for f in ["result.json", "progress.json"] {
        let p = short.join("cells/bc_init-s0").join(f);
        let mut v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap();
        assert!(v.as_object_mut().unwrap().remove("gradient_steps").is_some(), "{f}");
        std::fs::write(&p, serde_json::to_vec(&v).unwrap()).unwrap();
    }
    let bc_init_only = write("bc_init_only.toml", long_text.replace(r#""cog", "bc_init""#, r#""bc_init""#));
    let (code, _, stderr) = run_experiment(&[&bc_init_only], &[]);
    assert_eq!(code, 1, "{stderr}");
    let line = stderr.trim().lines().last().unwrap();
    assert!(line.contains("bc_init-s0/result.json: trained for 60 gradient steps"), "{stderr}");
    // A shorter run stopped before it finished has only its progress record: refused as well.
    std::fs::remove_file(&record).unwrap();
    let cog_only = write("cog_only.toml", long_text.replace(r#""cog", "bc_init""#, r#""cog""#));
    let (code, _, stderr) = run_experiment(&[&cog_only], &[]);
    assert_eq!(code, 1, "{stderr}");
    assert!(stderr.contains("cog-s0/progress.json: trained for 60 gradient steps") && stderr.contains("--extend"), "{stderr}");

    // With --extend both cells continue from their checkpoint at step 40 (BC-init's: 20 + 40)...
    let (code, _, stderr) = run_experiment(&[&long_cfg, "--extend"], &[]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stderr.contains("cog-s0: extending its run of 60 steps from its checkpoint at step 40"), "{stderr}");
    assert!(stderr.contains("bc_init-s0: extending its run of 60 steps from its checkpoint at step 60"), "{stderr}");
    assert_eq!(stamp(&short), "cog-s0 after 100 steps", "the rollouts are the longer run's");
    // ...and end where the longer config trained from scratch ends (CPU, same seed).
    let fresh_cfg = write("fresh.toml", one_seed(&fresh, 100, "bc_init_steps = 20\n"));
    let (code, _, stderr) = run_experiment(&[&fresh_cfg], &[]);
    assert_eq!(code, 0, "{stderr}");
    let read = |p: &Path| {
        let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap();
        (v["config_hash"].clone(), v["result"]["steps"].clone(), v["result"]["curve"].clone(), v["result"]["diagnostics"].clone(), v["result"]["final_eval"].clone())
    };
    for cell in ["cog-s0", "bc_init-s0"] {
        let f = format!("cells/{cell}/result.json");
        assert_eq!(read(&short.join(&f)), read(&fresh.join(&f)), "{cell}");
    }
    // Run again, the extended cells are finished.
    let (code, _, stderr) = run_experiment(&[&long_cfg], &[]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stderr.contains("2 of 2 cells already finished"), "{stderr}");

    // BC-init's first phase is half the steps where `bc_init_steps` is not set: it would move.
    let half = dir.path().join("half");
    let half_short = write("half_short.toml", one_seed(&half, 60, "").replace(r#""cog", "bc_init""#, r#""bc_init""#));
    let (code, _, stderr) = run_experiment(&[&half_short], &[]);
    assert_eq!(code, 0, "{stderr}");
    let half_long = write("half_long.toml", one_seed(&half, 100, "").replace(r#""cog", "bc_init""#, r#""bc_init""#));
    let (code, _, stderr) = run_experiment(&[&half_long, "--extend"], &[]);
    assert_eq!(code, 1, "{stderr}");
    assert!(stderr.contains("other settings"), "{stderr}");
}

#[test]
fn bad_configs_are_refused_with_one_line_naming_file_and_key() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("never");
    let good = tiny_config(&out, r#""cog""#, "");
    let mut cases = vec![
        (good.replace("[eval]\nevery = 20", "[eval]\nevery = 20\nevry = 3"), "eval.evry", "unknown field"),
        (good.replace(r#"methods = ["cog"]"#, r#"methods = ["cog", "dqn"]"#), "methods[1]", "unknown variant `dqn`"),
        (good.replace("final_trials = 2", "final_trials = 2\nconditions = [\"object_in_tray\"]"), "eval.conditions", "valid: object_in_gripper, object_on_table"),
        (good.replace("gradient_steps = 60", "gradient_steps = \"many\""), "training.gradient_steps", "invalid type"),
        (good.replace("gradient_steps = 60", "gradient_steps = 60\ntask_share = 1.0"), "training.task_share", "between 0 and 1"),
        (good.replace("gradient_steps = 60", "gradient_steps = 60\ntask_share = 0.5").replace(r#"methods = ["cog"]"#, r#"methods = ["no_prior", "bc_init"]"#), "training.task_share", "train on prior and task data together"),
        (good.replace("seed = 3", "seed = 3\npolicies = { teleport = 1.0 }"), "data.prior.policies", "teleport"),
        (good.replace("seed = 3", "seed = 3\nend_with_script = \"yes\""), "data.prior.end_with_script", "invalid type"),
        (good.replace("seed = 3", "seed = 3\nstarts = \"anywhere\""), "data.prior.starts", "unknown variant `anywhere`"),
        (good.replace("seed = 3", "seed = 3\nhold = \"forever\""), "data.prior.hold", "unknown variant `forever`"),
        (good.replace("seed = 3", "seed = 3\nhold_steps = 8"), "data.prior.hold_steps", "end_with_script = false"),
        (good.replace("seed = 3", "seed = 3\nhold_steps = -1\nend_with_script = false"), "data.prior.hold_steps", "invalid value"),
        (good.replace("seed = 4", "seed = 4\nstarts = \"any\""), "data.task.starts", "own condition"),
        (good.replace("seed = 3", "seed = 3\nreversal = 0.3"), "data.prior.reversal", "only the suboptimal openings read it"),
        (good.replace("seed = 3", "seed = 3\nreversal = 1.5"), "data.prior.reversal", "not a probability"),
        (good.replace("seed = 3", "seed = 3\npush_drop = 0.01"), "data.prior.push_drop", "only the drawer's top-drawer closes read it"),
        (good.replace("task = \"pick_place\"", "task = \"drawer\"").replace("seed = 3", "seed = 3\npush_drop = 0.05"), "data.prior.push_drop", "is not in [0, 0.03]"),
        (good.replace("seed = 3", "seed = 3\ngripper_noise = 0.0"), "data.prior.gripper_noise", "is not a standard deviation in (0, 0.5]"),
        (good.replace("seed = 3", "seed = 3\ngripper_noise = 0.6"), "data.prior.gripper_noise", "is not a standard deviation in (0, 0.5]"),
        (good.replace("seed = 4", "seed = 4\nmotion_noise = 0.0"), "data.task.motion_noise", "is not a standard deviation in (0, 0.5]"),
        (good.replace("seed = 3", "seed = 3\nmotion_noise = 0.7"), "data.prior.motion_noise", "is not a standard deviation in (0, 0.5]"),
        (good.replace("seed = 4", "seed = 4\ndescent_aim = 0.0"), "data.task.descent_aim", "only take_target (the drawer's task data) and pick-place's grasp"),
        (good.replace("task = \"pick_place\"", "task = \"drawer\"").replace("seed = 3", "seed = 3\ndescent_aim = 0.0"), "data.prior.descent_aim", "this mixture has none"),
        (
            good.replace("task = \"pick_place\"", "task = \"drawer\"").replace("seed = 4", "seed = 4\ndescent_aim = 0.01"),
            "data.task.descent_aim",
            "is not a standard deviation in [0, 0.006]",
        ),
        (good.replace("seed = 4", "seed = 4\ntarget_jitter = [0.01, 0.02]"), "data.task.target_jitter", "only the drawer task"),
        (
            good.replace("task = \"pick_place\"", "task = \"drawer\"").replace("seed = 4", "seed = 4\ntarget_jitter = [0.01, 0.05]"),
            "data.task.target_jitter",
            "y half-width 0.05 m is outside",
        ),
        (good.replace("seed = 4", "seed = 4\ntarget_jitter = [0.01]"), "data.task.target_jitter", "invalid length"),
        (format!("{good}\n[learner.advantage_bc]\ntemprature = 10.0\n"), "learner.advantage_bc.temprature", "unknown field"),
        (format!("{good}\n[learner.advantage_bc]\nexpectile = 1.0\n"), "learner.advantage_bc.expectile", "strictly between 0 and 1"),
        (format!("{good}\n[learner.advantage_bc]\ntemperature = 0.0\n"), "learner.advantage_bc.temperature", "positive"),
        (format!("{good}\n[learner.policy_lr_decay]\nfrom = 10\nto = 50\n"), "learner.policy_lr_decay", "missing field `final_lr`"),
        (format!("{good}\n[learner.policy_lr_decay]\nfrom = 50\nto = 50\nfinal_lr = 1e-4\n"), "learner.policy_lr_decay.to", "must be above"),
        (format!("{good}\n[learner.recycle_dormant]\nevery = 0\nthreshold = 0.1\n"), "learner.recycle_dormant.every", "at least 1"),
        (format!("{good}\n[learner.recycle_dormant]\nevery = 100\nthreshold = 1.5\n"), "learner.recycle_dormant.threshold", "must be in [0, 1)"),
        (format!("{good}\n[learner.recycle_dormant]\nevery = 100\n"), "learner.recycle_dormant", "missing field `threshold`"),
        (format!("{good}\n[learner.policy_average]\ndecay = 1.0\n"), "learner.policy_average.decay", "must be in [0, 1)"),
        (format!("{good}\n[learner.policy_average]\nfrom = 100\n"), "learner.policy_average", "missing field `decay`"),
        (format!("{good}\n[learner.policy_average]\ndecay = 0.99\nform = 100\n"), "learner.policy_average.form", "unknown field"),
        (good.replace("[learner]\n", "[learner]\nactor_layer_norm = \"batch\"\n"), "learner.actor_layer_norm", "unknown variant `batch`, expected `affine` or `plain`"),
        (good.replace("[learner]\n", "[learner]\nactor_layer_norm = \"affine\"\n").replace(r#"obs = "state""#, r#"obs = "pixels""#), "learner.actor_layer_norm", "only the state MLPs"),
        (good.replace("[learner]\n", "[learner]\nactor_leaky_relu = true\n").replace(r#"obs = "state""#, r#"obs = "pixels""#), "learner.actor_leaky_relu", "only the state MLPs"),
        (good.replace("[learner]\n", "[learner]\nactor_leaky_relu = 0.01\n"), "learner.actor_leaky_relu", "invalid type"),
        (
            format!("{}\n[learner.recycle_dormant]\nevery = 100\nthreshold = 0.1\n", good.replace("[learner]\n", "[learner]\nactor_layer_norm = \"affine\"\n")),
            "learner.actor_layer_norm",
            "remove one of",
        ),
    ];
    // Tables only the RL learners read, in a config whose methods are BC alone.
    let bc_only = good.replace(r#"methods = ["cog"]"#, r#"methods = ["bc_all"]"#);
    for (table, keys) in [("learner.policy_lr_decay", "from = 10\nto = 50\nfinal_lr = 1e-4"), ("learner.recycle_dormant", "every = 100\nthreshold = 0.1"), ("learner.policy_average", "decay = 0.99")] {
        cases.push((format!("{bc_only}\n[{table}]\n{keys}\n"), table, "only the RL methods"));
    }
    for (i, (text, key, what)) in cases.iter().enumerate() {
        let p = dir.path().join(format!("bad{i}.toml"));
        std::fs::write(&p, text).unwrap();
        let (code, _, stderr) = run_experiment(&["--check", p.to_str().unwrap()], &[]);
        assert_eq!(code, 1, "{stderr}");
        let line = stderr.trim();
        assert_eq!(line.lines().count(), 1, "{line}");
        assert!(line.contains(&format!("bad{i}.toml")) && line.contains(key) && line.contains(what), "{line}");
    }
    assert!(!out.exists(), "--check writes nothing");
    let (code, stdout, _) = run_experiment(&["--check"], &[]);
    assert_eq!(code, 0);
    assert!(stdout.contains("quickstart"), "{stdout}");
}

#[test]
fn a_tiny_pixel_experiment_trains_from_the_dataset_file() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("px");
    let cfg = dir.path().join("px.toml");
    let text = tiny_config(&out, r#""cog""#, "")
        .replace(r#"obs = "state""#, r#"obs = "pixels""#)
        .replace("seeds = [0, 1]", "seeds = [0]")
        .replace("gradient_steps = 60", "gradient_steps = 4")
        .replace("checkpoint_every = 20", "checkpoint_every = 2")
        .replace("[eval]\nevery = 20", "[eval]\nevery = 2")
        .replace("final_trials = 2", "final_trials = 1")
        .replace("rollouts = 1", "rollouts = 0")
        .replace("batch_size = 32", "batch_size = 8")
        .replace("hidden = [32, 32]\n", "");
    std::fs::write(&cfg, text).unwrap();
    let (code, _, stderr) = run_experiment(&[cfg.to_str().unwrap()], &[]);
    assert_eq!(code, 0, "{stderr}");
    let results: cog::experiment::results::Results = serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap();
    assert_eq!(results.obs, "pixels");
    assert_eq!(results.cells[0].steps, 4);
    assert!(results.cells[0].diagnostics.iter().all(|d| d.values["q_data"].is_finite()));
}

#[test]
fn the_dataset_sampler_zeroes_prior_rewards_and_pairs_observations() {
    use cog::data::collect::{collect, CollectSpec};
    use cog::data::{DataKind, Dataset, PolicyShare, Span};
    use cog::learn::Sampler;
    use rand::SeedableRng;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("task.npz");
    let spec = CollectSpec {
        task: cog::env::TaskKind::PickPlace,
        kind: DataKind::Task,
        obs: cog::env::ObsMode::Pixels,
        transitions: 80,
        seed: 9,
        policies: vec![PolicyShare { name: "place".into(), weight: 1.0 }],
        starts: cog::data::Starts::Own,
        episode_len: 40,
        workers: 1,
        options: Default::default(),
        target_jitter: None,
    };
    collect(&spec, &path, false).unwrap();
    let ds = Dataset::open(&path).unwrap();
    assert!(ds.rewards.iter().any(|&r| r > 0.0));
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    for zero in [true, false] {
        let mut s = cog::data::sampler::DatasetSampler::new();
        assert_eq!(s.add(&ds, zero, Span::Whole, |_| true).unwrap(), 80);
        // Only up to each script's end: the recorded lengths, and fewer than all 80.
        let scripted: i64 = ds.episode_lengths.iter().sum();
        assert!(scripted < 80, "the place script ends before its 40 steps: {:?}", ds.episode_lengths);
        assert_eq!(cog::data::sampler::DatasetSampler::new().add(&ds, zero, Span::Script, |_| true).unwrap() as i64, scripted);
        let b = s.sample(64, &mut rng, tch::Device::Cpu).unwrap();
        assert_eq!(b.obs.size(), vec![64, 48, 48, 3]);
        assert_eq!(b.obs.kind(), tch::Kind::Uint8);
        let total = b.reward.sum(tch::Kind::Float).double_value(&[]);
        assert_eq!(total == 0.0, zero, "rewards zeroed exactly when asked (sum {total})");
        // Every sampled (obs, next_obs) pair is a stored consecutive pair.
        let obs = Vec::<u8>::try_from(b.obs.view([-1])).unwrap();
        let next = Vec::<u8>::try_from(b.next_obs.view([-1])).unwrap();
        let mut img = vec![0u8; 48 * 48 * 3];
        for k in 0..8 {
            let o = &obs[k * 6912..(k + 1) * 6912];
            let i = (0..80).find(|&i| {
                ds.read_image(ds.obs_index[i] as usize, &mut img).unwrap();
                img == o
            });
            let i = i.expect("sampled observation is in the dataset");
            ds.read_image(ds.next_obs_index[i] as usize, &mut img).unwrap();
            assert_eq!(&img[..], &next[k * 6912..(k + 1) * 6912]);
        }
    }
}

#[test]
fn every_shipped_config_is_valid() {
    let mut n = 0;
    for entry in std::fs::read_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/configs")).unwrap() {
        let p = entry.unwrap().path();
        if p.extension().is_some_and(|e| e == "toml") {
            cog::experiment::config::Loaded::from_file(&p).unwrap_or_else(|e| panic!("{e:#}"));
            n += 1;
        }
    }
    assert!(n >= 5, "quickstart, two paper configs, two CPU-scale configs");
}

#[test]
fn prior_episodes_train_up_to_where_their_scripts_ended_or_a_few_steps_past() {
    use cog::data::collect::{collect, CollectSpec};
    use cog::data::{DataKind, Dataset, PolicyShare};
    use rand::SeedableRng;
    use cog::experiment::{buffers::for_method, config::Method};
    let dir = tempfile::tempdir().unwrap();
    let spec = |kind, name: &str, seed| CollectSpec {
        task: cog::env::TaskKind::PickPlace,
        kind,
        obs: cog::env::ObsMode::State,
        transitions: 4 * 40,
        seed,
        policies: vec![PolicyShare { name: name.into(), weight: 1.0 }],
        starts: cog::data::Starts::Own,
        episode_len: 40,
        workers: 1,
        options: Default::default(),
        target_jitter: None,
    };
    let (pp, tp) = (dir.path().join("prior.npz"), dir.path().join("task.npz"));
    collect(&spec(DataKind::Prior, "grasp", 1), &pp, false).unwrap();
    collect(&spec(DataKind::Task, "place", 2), &tp, false).unwrap();
    let (prior, task) = (Dataset::open(&pp).unwrap(), Dataset::open(&tp).unwrap());
    let scripted = |d: &Dataset| d.episode_lengths.iter().sum::<i64>() as usize;
    assert!(scripted(&prior) < 160, "grasp scripts end before 40 steps");
    let len = |m, so| for_method(m, &prior, &task, so, (1.0, 0.0), None).unwrap().0.len();
    use cog::data::Span::{Script, ScriptAnd, Whole};
    assert_eq!(len(Method::Cog, (Whole, Whole)), 320);
    assert_eq!(len(Method::Cog, (Script, Whole)), scripted(&prior) + 160);
    assert_eq!(len(Method::Cog, (Script, Script)), scripted(&prior) + scripted(&task));
    assert_eq!(len(Method::NoPrior, (Script, Whole)), 160);
    // k steps of each prior episode's hold: min(script + k, 40) per episode, between the two.
    let held = |k: usize| prior.episode_lengths.iter().map(|&l| (l as usize + k).min(40)).sum::<usize>();
    assert!(held(3) > scripted(&prior) && held(3) < 160, "{:?}", prior.episode_lengths);
    assert_eq!(len(Method::Cog, (ScriptAnd(3), Whole)), held(3) + 160);
    assert_eq!(len(Method::Cog, (ScriptAnd(0), Whole)), scripted(&prior) + 160);
    assert_eq!(len(Method::Cog, (ScriptAnd(40), Whole)), 320);
    // The original's --use-positive-rew: 0/1 → 4/10, prior rewards zeroed first.
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let (mut s, _) = for_method(Method::Cog, &prior, &task, (Script, Whole), (6.0, 4.0), None).unwrap();
    let r = Vec::<f32>::try_from(s.sample(512, &mut rng, tch::Device::Cpu).unwrap().reward).unwrap();
    assert!(r.iter().all(|&x| x == 4.0 || x == 10.0) && r.contains(&10.0) && r.contains(&4.0), "{r:?}");
    // training.task_share: that share of every batch comes from the task data (its rows
    // recognised by their observations), where the union gives it its share of the transitions.
    let task_rows: std::collections::HashSet<Vec<u32>> =
        task.obs_index.iter().map(|&o| task.state(o as usize).iter().map(|x| x.to_bits()).collect()).collect();
    let from_task = |s: &mut Box<dyn cog::learn::Sampler + '_>, rng: &mut rand_chacha::ChaCha8Rng| {
        let obs = s.sample(200, rng, tch::Device::Cpu).unwrap().obs;
        let v = Vec::<f32>::try_from(obs.view([-1])).unwrap();
        v.chunks(task.meta.state_dim()).filter(|row| task_rows.contains(&row.iter().map(|x| x.to_bits()).collect::<Vec<_>>())).count()
    };
    for share in [0.25, 0.5, 0.9] {
        let (mut s, _) = for_method(Method::Cog, &prior, &task, (Whole, Whole), (1.0, 0.0), Some(share)).unwrap();
        assert_eq!(s.len(), 320);
        for _ in 0..3 {
            assert_eq!(from_task(&mut s, &mut rng), (200.0 * share) as usize, "share {share}");
        }
    }
    let (mut union, _) = for_method(Method::Cog, &prior, &task, (Script, Whole), (1.0, 0.0), None).unwrap();
    let n = (0..10).map(|_| from_task(&mut union, &mut rng)).sum::<usize>() as f64 / 2000.0;
    let expected = 160.0 / (scripted(&prior) + 160) as f64;
    assert!((n - expected).abs() < 0.05, "uniform over the union: {n:.3} of a batch from the task data, expected {expected:.3}");
    // A share only splits phases with both data: "no prior data" and BC-init's phases are as without.
    assert_eq!(for_method(Method::NoPrior, &prior, &task, (Whole, Whole), (1.0, 0.0), Some(0.5)).unwrap().0.len(), 160);
    let (a, b) = for_method(Method::BcInit, &prior, &task, (Whole, Whole), (1.0, 0.0), Some(0.5)).unwrap();
    assert_eq!((a.len(), b.map(|b| b.len())), (160, Some(160)));
    // What each method trains on, in the line the run prints.
    use cog::experiment::buffers::makeup;
    let sp = scripted(&prior);
    assert_eq!(
        makeup(Method::Cog, &prior, &task, (Script, Whole), None),
        format!("cog: {sp} prior + 160 task transitions, {:.2} of each batch from the task data (the union, uniformly)", 160.0 / (sp + 160) as f64)
    );
    assert_eq!(makeup(Method::Sac, &prior, &task, (Whole, Whole), Some(0.75)), "sac: 160 prior + 160 task transitions, 0.75 of each batch from the task data (training.task_share)");
    assert_eq!(makeup(Method::NoPrior, &prior, &task, (Script, Whole), None), "no_prior: 160 task transitions");
    assert_eq!(makeup(Method::BcInit, &prior, &task, (Script, Whole), None), format!("bc_init: {sp} prior transitions, then 160 task transitions"));
    // BC oracle counts the successful episodes only (here, every one of these four succeeds).
    let good = |ds: &Dataset, span, task_data: bool| -> usize {
        (0..ds.meta.episodes)
            .filter(|&e| if task_data { ds.rewards[ds.episode_span(e, span)].iter().any(|&r| r > 0.0) } else { ds.episode_success[e] != 0 })
            .map(|e| ds.episode_span(e, span).len())
            .sum()
    };
    let (gp, gt) = (good(&prior, Script, false), good(&task, Whole, true));
    assert!(makeup(Method::BcOracle, &prior, &task, (Script, Whole), None).starts_with(&format!("bc_oracle: {gp} prior + {gt} task transitions, ")));
}

#[test]
fn state_inputs_are_standardised_by_the_training_data_and_the_policy_file_keeps_it() {
    use cog::learn::nets::{NetConfig, ObsNorm};
    use cog::learn::{Bc, BcConfig};
    let rows = [[1.0f32, 5.0, 0.0], [3.0, 5.0, 0.0], [2.0, 5.0, 0.0]];
    let n = ObsNorm::from_rows(3, rows.iter().map(|r| &r[..]));
    assert!((n.mean[0] - 2.0).abs() < 1e-6 && (n.mean[1] - 5.0).abs() < 1e-6);
    assert!((n.std[0] - (2.0f32 / 3.0).sqrt()).abs() < 1e-5);
    assert_eq!(n.std[1], ObsNorm::STD_FLOOR, "constant dimensions are floored, not divided by 0");
    // The same weights with and without the standardisation act differently; the saved policy
    // carries it, so the loaded policy acts as the trained one.
    let dir = tempfile::tempdir().unwrap();
    let net = NetConfig::mlp(3, vec![16]).with_norm(Some(n));
    let bc = Bc::new(&BcConfig { net, act_dim: 8, ..Default::default() }).unwrap();
    let path = dir.path().join("p.pt");
    bc.save_policy(&path).unwrap();
    let mut p = cog::learn::policy::Policy::load(&path).unwrap();
    let obs = tch::Tensor::from_slice(&[2.5f32, 5.0, 0.1]).view([1, 3]);
    let a = Vec::<f32>::try_from(p.act_batch(&obs, true).view([-1])).unwrap();
    let b = Vec::<f32>::try_from(bc.act_deterministic(&obs).view([-1])).unwrap();
    assert_eq!(a, b);
    let raw = NetConfig::mlp(3, vec![16]);
    let bc_raw = Bc::new(&BcConfig { net: raw, act_dim: 8, ..Default::default() }).unwrap();
    let c = Vec::<f32>::try_from(bc_raw.act_deterministic(&obs).view([-1])).unwrap();
    assert_ne!(a, c, "same seed, same weights: only the standardisation differs");
}

#[test]
fn bounded_targets_span_the_returns_the_mapped_rewards_allow() {
    use cog::experiment::config::Loaded;
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("tiny.toml");
    let plain = Loaded::from_text(&tiny_config(dir.path(), "\"cog\"", "bound_targets = true"), &p).unwrap();
    let (lo, hi) = plain.return_range(0.95);
    assert!(lo == 0.0 && (hi - 20.0).abs() < 1e-9, "0/1 rewards at γ 0.95: [{lo}, {hi}]");
    let mapped = Loaded::from_text(&tiny_config(dir.path(), "\"cog\"", "bound_targets = true\nreward_scale = 6.0\nreward_shift = 4.0"), &p).unwrap();
    let (lo, hi) = mapped.return_range(0.9);
    assert!((lo - 4.0).abs() < 1e-9 && (hi - 100.0).abs() < 1e-9, "rewards 4 or 10 at γ 0.9: [{lo}, {hi}]");
}
