//! `run-experiment [CONFIG.toml]`: from nothing to the paper's Table 1 — collects the datasets,
//! trains every (method, seed) cell, evaluates from every initial condition and writes the
//! report (table.md, table.csv, results.json, curves, rollouts, summary.md).
use clap::Parser;
use cog::experiment::config::{Loaded, QUICKSTART};
use cog::experiment::runner::{run, RunOptions};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "run-experiment",
    version,
    about = "Run a COG experiment from a TOML config (collect, train, evaluate, report)",
    long_about = "Run a COG experiment from a TOML config: collect the datasets (once, shared by every \
                  cell), train each (method, seed) cell with checkpoints, evaluate from every initial \
                  condition, and write table.md, table.csv, results.json, learning curves, rollouts and \
                  summary.md into the output folder.\n\nRe-running the same command resumes: finished \
                  cells are skipped and unfinished ones continue from their last checkpoint.\n\nWithout \
                  CONFIG it runs the built-in quickstart (configs/quickstart.toml)."
)]
struct Cli {
    /// The experiment config (see configs/*.toml). Omit it for the built-in quickstart.
    config: Option<PathBuf>,
    /// Only check the config, and say what would run: for each cell of the output folder whether
    /// it is finished, resumes, extends (with --extend) or is new, or why the run would refuse it.
    /// Writes nothing.
    #[arg(long)]
    check: bool,
    /// Start over: remove earlier cells, rollouts and reports of this output folder first.
    #[arg(long)]
    fresh: bool,
    /// Train longer: continue cells that the output folder holds trained for fewer
    /// `training.gradient_steps` with otherwise the same settings from their last checkpoint
    /// (their records are replaced by the longer run's; on CPU the same as training it from
    /// scratch). Without it such cells are refused.
    #[arg(long)]
    extend: bool,
    /// Take the finished cells (their records and policies) and the datasets of another run's
    /// output folder instead of computing them again, where this config's settings are theirs:
    /// how seeds or methods run separately make one table. A cell this folder already holds is
    /// kept; one computed there with other settings is refused. May be given more than once (the
    /// first folder holding a cell wins).
    #[arg(long, value_name = "RUN_DIR")]
    reuse: Vec<PathBuf>,
    /// Output folder (overrides the config's `output`).
    #[arg(long, value_name = "DIR")]
    output: Option<PathBuf>,
}

fn main() -> ExitCode {
    cog::learn::tune_allocator();
    cog::cli::quiet_broken_pipe();
    let cli = Cli::parse();
    let loaded = match &cli.config {
        Some(path) => Loaded::from_file(path),
        None => {
            eprintln!("run-experiment: no config given; running the built-in quickstart (configs/quickstart.toml)");
            Loaded::from_text(QUICKSTART, std::path::Path::new("configs/quickstart.toml"))
        }
    };
    let mut loaded = match loaded {
        Ok(l) => l,
        Err(e) => {
            eprintln!("error: {e:#}");
            return ExitCode::FAILURE;
        }
    };
    if let Some(o) = cli.output {
        loaded.config.output = Some(o);
    }
    let c = &loaded.config;
    let cells = c.methods.len() * c.seeds.len();
    let summary = format!(
        "{}: task {}, {} observations, {} methods x {} seeds = {cells} cells, {} gradient steps each, \
         final evaluation {} trials x {} conditions, {} workers, output {}, settings hash {}",
        loaded.path.display(),
        c.task.name(),
        if c.obs == cog::env::ObsMode::Pixels { "pixel" } else { "state" },
        c.methods.len(),
        c.seeds.len(),
        c.training.gradient_steps,
        c.eval.final_trials,
        loaded.conditions().len(),
        loaded.workers(),
        loaded.output_dir().display(),
        loaded.settings_hash
    );
    if cli.check {
        if cli.fresh {
            println!("ok: {summary}\n  every cell new (--fresh removes the output folder's cells, not its datasets){}", if cli.reuse.is_empty() { "" } else { "; then --reuse takes the cells it finds" });
            return ExitCode::SUCCESS;
        }
        return match cog::experiment::runner::plan(&loaded, cli.extend, &cli.reuse) {
            Ok(lines) => {
                println!("ok: {summary}");
                for l in lines {
                    println!("  {l}");
                }
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("error: {e:#}");
                ExitCode::FAILURE
            }
        };
    }
    eprintln!("{summary}");
    let opts = RunOptions {
        fresh: cli.fresh,
        extend: cli.extend,
        reuse: cli.reuse,
        progress: std::io::IsTerminal::is_terminal(&std::io::stderr()),
        command_line: std::env::args().collect::<Vec<_>>().join(" "),
    };
    match run(&loaded, &opts) {
        Ok(out) => {
            println!("done: see {}/summary.md (table: {}/table.md)", out.display(), out.display());
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
