//! Generates the MuJoCo 2.2 + OSMesa bindings with bindgen and adds the link arguments for MuJoCo,
//! OSMesa and libtorch. Everything it needs comes from `scripts/setup.sh`.
use std::env;
use std::path::{Path, PathBuf};

fn fail(msg: &str) -> ! {
    // Cargo shows a build script's stderr; one line that says what to do.
    eprintln!("error: {msg}; run scripts/setup.sh (see README.md)");
    std::process::exit(1);
}

fn include_dirs() -> Vec<PathBuf> {
    let mut dirs: Vec<PathBuf> = Vec::new();
    if let Ok(d) = env::var("MUJOCO_INCLUDE_DIR") {
        dirs.push(d.into());
    }
    dirs.extend(["/usr/include", "/usr/local/include"].iter().map(PathBuf::from));
    dirs
}

fn find_lib(name: &str) -> bool {
    let candidates = [
        "/usr/lib/x86_64-linux-gnu",
        "/usr/lib/aarch64-linux-gnu",
        "/usr/lib",
        "/usr/local/lib",
    ];
    candidates.iter().any(|d| Path::new(d).join(name).exists())
}

/// The folder holding libtorch's shared libraries, as torch-sys finds it.
fn libtorch_lib_dir() -> PathBuf {
    if let Ok(dir) = env::var("LIBTORCH") {
        let lib = PathBuf::from(&dir).join("lib");
        if !lib.join("libtorch_cpu.so").exists() {
            fail(&format!("libtorch not found in {dir} (LIBTORCH)"));
        }
        return lib;
    }
    fail("LIBTORCH is not set (.cargo/config.toml sets it to .libtorch)");
}

/// What decides a binary's behaviour: a change to a tracked file here marks the build
/// "+uncommitted".
const CODE_PATHS: &[&str] = &["src", "build.rs", "Cargo.toml", "Cargo.lock", "mjcf", "configs"];

/// The commit the binary is built from (`COG_BUILD_COMMIT`, empty outside a git checkout), for
/// the "code version" of every result: asking git at run time would name whatever the checkout
/// holds by then, not what the running binary was built from. "+uncommitted" follows it when
/// tracked code (`CODE_PATHS`) differed from that commit at build time: such a result names the
/// commit it started from, not one that holds its code.
fn build_commit() {
    let git = |args: &[&str]| {
        std::process::Command::new("git")
            .args(args)
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
    };
    let mut commit = git(&["rev-parse", "--short", "HEAD"]).unwrap_or_default();
    let mut status = vec!["status", "--porcelain", "--untracked-files=no", "--"];
    status.extend_from_slice(CODE_PATHS);
    if !commit.is_empty() && git(&status).is_some_and(|s| !s.is_empty()) {
        commit.push_str("+uncommitted");
    }
    println!("cargo:rustc-env=COG_BUILD_COMMIT={commit}");
    // An edit may make the tree differ from the commit, or no longer differ.
    for p in CODE_PATHS {
        println!("cargo:rerun-if-changed={p}");
    }
    // A commit moves HEAD or the branch it points to; rerun then (and only then).
    if let Some(dir) = git(&["rev-parse", "--git-dir"]) {
        println!("cargo:rerun-if-changed={dir}/HEAD");
        if let Some(r) = git(&["symbolic-ref", "-q", "HEAD"]) {
            println!("cargo:rerun-if-changed={dir}/{r}");
        }
    }
}

fn main() {
    build_commit();
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-changed=src/mujoco/wrapper.h");
    println!("cargo:rerun-if-env-changed=LIBTORCH");
    println!("cargo:rerun-if-env-changed=MUJOCO_INCLUDE_DIR");

    let incs = include_dirs();
    if !incs.iter().any(|d| d.join("mujoco/mujoco.h").exists()) {
        fail("MuJoCo headers <mujoco/mujoco.h> not found (Debian package libmujoco-dev)");
    }
    if !incs.iter().any(|d| d.join("GL/osmesa.h").exists()) {
        fail("OSMesa header <GL/osmesa.h> not found (Debian package libosmesa6-dev)");
    }
    if !find_lib("libmujoco.so") {
        fail("libmujoco.so not found (Debian package libmujoco-dev)");
    }
    if !find_lib("libOSMesa.so") {
        fail("libOSMesa.so not found (Debian package libosmesa6-dev)");
    }

    let mut builder = bindgen::Builder::default()
        .header("src/mujoco/wrapper.h")
        .allowlist_function("mj_.*|mjr_.*|mjv_.*|mju_.*|OSMesa.*")
        .allowlist_type("mj.*|OSMesa.*")
        .allowlist_var("mj.*|mju_.*|OSMESA_.*|GL_UNSIGNED_BYTE|GL_RGBA")
        .default_enum_style(bindgen::EnumVariation::Consts)
        .prepend_enum_name(false)
        .layout_tests(false)
        .derive_default(true)
        .generate_comments(false);
    for d in &incs {
        builder = builder.clang_arg(format!("-I{}", d.display()));
    }
    let bindings = builder
        .generate()
        .unwrap_or_else(|e| fail(&format!("bindgen could not read <mujoco/mujoco.h>: {e}")));
    let out = PathBuf::from(env::var("OUT_DIR").unwrap()).join("mujoco_sys.rs");
    bindings
        .write_to_file(&out)
        .unwrap_or_else(|e| fail(&format!("cannot write {}: {e}", out.display())));

    println!("cargo:rustc-link-lib=dylib=mujoco");
    println!("cargo:rustc-link-lib=dylib=OSMesa");

    // tch's own link flags stop at the tch crate; every binary, test and bench of ours needs
    // libtorch on its rpath, and -ltorch kept even though no symbol of ours uses it directly
    // (without --no-as-needed the CUDA libraries are dropped and CUDA is never available).
    let lib = libtorch_lib_dir();
    println!("cargo:rustc-link-search=native={}", lib.display());
    println!("cargo:rustc-link-arg=-Wl,-rpath,{}", lib.display());
    println!("cargo:rustc-link-arg=-Wl,--no-as-needed");
    println!("cargo:rustc-link-arg=-ltorch");
    println!("cargo:rustc-link-arg=-Wl,--as-needed");
}
