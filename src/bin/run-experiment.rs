//! `run-experiment CONFIG.toml`: the experiment runner (collection, training, evaluation, report).
//!
//! Not built yet: this binary exists so the crate's layout is final; it says so and exits with
//! status 2 rather than pretending to run anything.
use std::process::ExitCode;

fn main() -> ExitCode {
    eprintln!(
        "run-experiment: the experiment runner is not implemented yet (tracked as issue 6); \
         for now use `cog render` and `cog bench` (see `cog --help`)"
    );
    ExitCode::from(2)
}
