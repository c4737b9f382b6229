//! What an experiment produces, as stored in `results.json` (and per cell in `cells/*/result.json`):
//! every seed's numbers, so tables and plots can be redrawn without re-running anything.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// One evaluation during training: success rate per initial condition at a gradient step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EvalPoint {
    pub step: u64,
    /// condition name -> success rate in [0, 1] over `episodes` episodes.
    pub success: BTreeMap<String, f64>,
    pub episodes: usize,
}

/// Training diagnostics at a gradient step (means over the steps since the last point):
/// e.g. `q_data` (mean Q on dataset actions), `q_loss`, `policy_loss`, `cql_term`, `alpha`,
/// `bc_loss`. Which keys exist depends on the method.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DiagPoint {
    pub step: u64,
    pub values: BTreeMap<String, f64>,
}

/// The final evaluation of one cell from one initial condition.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FinalEval {
    pub trials: usize,
    pub successes: usize,
}

impl FinalEval {
    pub fn rate(&self) -> f64 {
        self.successes as f64 / self.trials.max(1) as f64
    }
}

/// One (method, seed) cell of the grid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CellResult {
    pub method: String,
    pub seed: u64,
    /// Gradient steps taken (for bc_init: pre-training steps included).
    pub steps: u64,
    /// Seconds spent on this cell (summed over resumed runs).
    pub wall_seconds: f64,
    pub curve: Vec<EvalPoint>,
    pub diagnostics: Vec<DiagPoint>,
    /// condition -> final evaluation; empty while the cell is unfinished.
    pub final_eval: BTreeMap<String, FinalEval>,
}

/// The whole experiment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Results {
    pub name: String,
    pub task: String,
    /// `pixels` or `state`.
    pub obs: String,
    /// Methods in column order (cog, no_prior, bc_init, bc_all, bc_oracle, sac).
    pub methods: Vec<String>,
    pub seeds: Vec<u64>,
    /// Initial conditions in row order (the training condition first).
    pub conditions: Vec<String>,
    /// FNV-1a 64 of the config file's bytes, hex.
    pub config_hash: String,
    /// `cog <version>` plus the git commit when known.
    pub code_version: String,
    /// CPU model and core count (or GPU name).
    pub machine: String,
    pub wall_seconds: f64,
    pub cells: Vec<CellResult>,
}
