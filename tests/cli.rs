//! The `cog` command line as a user meets it: outputs, exit codes and one-line errors.

use std::process::Command;

fn cog(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_cog")).args(args).output().expect("cog runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn render_writes_a_png() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("frame.png");
    let (code, stdout, stderr) =
        cog(&["render", "--scene", "mjcf/test_scene.xml", "--camera", "overview", "--size", "64", "--out", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("wrote"));
    let img = image::open(&out).unwrap().to_rgb8();
    assert_eq!(img.dimensions(), (64, 64));
}

#[test]
fn render_errors_are_one_line_with_status_1() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x.png");
    let out = out.to_str().unwrap();
    let (code, _, stderr) = cog(&["render", "--scene", "mjcf/missing.xml", "--out", out]);
    assert_eq!(code, 1);
    assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
    assert!(stderr.contains("mjcf/missing.xml"), "{stderr}");

    let bad = dir.path().join("bad.xml");
    std::fs::write(&bad, "<mujoco><worldbody><geom type='nonsense'/></worldbody></mujoco>").unwrap();
    let (code, _, stderr) = cog(&["render", "--scene", bad.to_str().unwrap(), "--out", out]);
    assert_eq!(code, 1);
    assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
    assert!(stderr.contains("bad.xml"), "{stderr}");

    let (code, _, stderr) = cog(&["render", "--scene", "mjcf/test_scene.xml", "--camera", "nope", "--out", out]);
    assert_eq!(code, 1);
    assert!(stderr.contains("camera") && stderr.contains("nope"), "{stderr}");
    assert!(!std::path::Path::new(out).exists(), "nothing written on error");
}

/// `cog collect --target-jitter` refuses what it cannot use before collecting anything: a
/// malformed pair (clap's error, status 2), pick-place, a half-width that would leave the drawer.
#[test]
fn collect_refuses_a_bad_target_jitter_before_writing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("d.npz");
    let out = out.to_str().unwrap();
    let base = ["collect", "--kind", "task", "--transitions", "80", "--workers", "1", "--out", out];
    let with = |task: &str, j: &str| {
        let mut a = base.to_vec();
        a.extend(["--task", task, "--target-jitter", j]);
        cog(&a)
    };
    let (code, _, stderr) = with("drawer", "0.01");
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("is not two numbers X,Y"), "{stderr}");
    let (code, _, stderr) = with("pick_place", "0.01,0.01");
    assert_eq!(code, 1, "{stderr}");
    assert!(stderr.contains("--target-jitter") && stderr.contains("only the drawer task"), "{stderr}");
    let (code, _, stderr) = with("drawer", "0.01,0.04");
    assert_eq!(code, 1, "{stderr}");
    assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
    assert!(stderr.contains("--target-jitter: y half-width 0.04"), "{stderr}");
    assert!(!std::path::Path::new(out).exists(), "nothing written on error");
}

/// `cog collect`'s options that only some scripts read are refused, before anything is
/// collected, where the mixture has none of those scripts (the default one or `--policies`).
#[test]
fn collect_refuses_an_option_no_policy_of_the_mixture_reads() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("d.npz");
    let out = out.to_str().unwrap();
    let base = ["collect", "--transitions", "80", "--workers", "1", "--out", out];
    let with = |extra: &[&str]| {
        let mut a = base.to_vec();
        a.extend(extra);
        cog(&a)
    };
    for (args, flag, says) in [
        (&["--task", "drawer", "--kind", "prior", "--descent-aim", "0"][..], "--descent-aim", "only take_target"),
        (&["--task", "drawer", "--kind", "task", "--policies", "random=1", "--descent-aim", "0"][..], "--descent-aim", "only take_target"),
        (&["--task", "drawer", "--kind", "prior", "--reversal", "0.3"][..], "--reversal", "only the suboptimal openings"),
        (&["--task", "drawer", "--kind", "prior", "--policies", "drawer_open=1", "--reversal", "0.3"][..], "--reversal", "only the suboptimal openings"),
    ] {
        let (code, _, stderr) = with(args);
        assert_eq!(code, 1, "{args:?}: {stderr}");
        assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
        assert!(stderr.contains(flag) && stderr.contains(says), "{args:?}: {stderr}");
        assert!(!std::path::Path::new(out).exists(), "nothing written on error");
    }
    // With a policy that reads it, the same option is taken.
    let (code, _, stderr) = with(&["--task", "drawer", "--kind", "task", "--descent-aim", "0"]);
    assert_eq!(code, 0, "{stderr}");
    assert!(std::path::Path::new(out).exists());
}

/// Piped into a reader that has gone (`run-experiment --check … | head -0`), the programs exit
/// quietly with status 0 rather than panic on the broken pipe. The read end is closed before
/// the program's first write in practice (it starts up first), and if it were not, the test
/// would pass without testing.
#[test]
fn a_closed_pipe_on_stdout_ends_the_program_quietly() {
    use std::process::Stdio;
    let mut child = Command::new(env!("CARGO_BIN_EXE_run-experiment"))
        .args(["--check", "configs/quickstart.toml"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run-experiment runs");
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert_eq!(out.status.code(), Some(0), "{stderr}");
}
