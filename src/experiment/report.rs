//! The report of an experiment, drawn from [`Results`] alone (so it can be redrawn without
//! re-running anything): `table.md` (the layout of the paper's Table 1), `table.csv`,
//! `results.json`, the learning curves `curves.png` (like the paper's Figure 10), one diagnostics
//! plot per (method, seed) cell in `diagnostics/`, and `summary.md`, which links them all.
//!
//! Every file is written atomically: to `NAME.partial`, then renamed, so a reader never sees half
//! a file and an interrupted report leaves the previous one intact.
//!
//! Plots are drawn with `plotters` into a pixel buffer (no fontconfig, freetype or GL: this process
//! also loads MuJoCo, whose loader must never see libGL) and encoded with `image`. Text needs a
//! TrueType font read at run time, DejaVu Sans from Debian's `fonts-dejavu-core`
//! (`scripts/setup.sh` installs it).

use super::results::{CellResult, Results};
use anyhow::{anyhow, Context, Result};
use plotters::prelude::*;
use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// The font every plot's text is drawn with.
pub const FONT_PATH: &str = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf";

/// What `summary.md` needs that is not in [`Results`].
#[derive(Debug, Clone, Default)]
pub struct ReportExtras {
    /// The config file, as given on the command line.
    pub config_path: PathBuf,
    /// Its text (embedded in `summary.md`).
    pub config_text: String,
    /// The command line that ran the experiment.
    pub command_line: String,
    /// Rollout folders or contact sheets: `(method, condition, path relative to out_dir)`.
    pub rollouts: Vec<(String, String, PathBuf)>,
}

// ------------------------------------------------------------------------------------------------
// Names

/// The paper's name of a method (Table 1's column headers); unknown methods keep their own name.
pub fn method_label(method: &str) -> &str {
    match method {
        "cog" => "COG",
        "no_prior" => "No prior data",
        "bc_init" => "BC-init",
        "bc_all" => "BC all",
        "bc_oracle" => "BC oracle",
        "sac" => "SAC",
        other => other,
    }
}

fn task_label(task: &str) -> &str {
    match task {
        "pick_place" => "place in tray",
        "drawer" => "drawer",
        other => other,
    }
}

/// A readable name of an initial condition (Table 1's row names); unknown ones keep their name.
pub fn condition_label(condition: &str) -> String {
    match condition {
        "object_in_gripper" => "object in gripper".into(),
        "object_on_table" => "object on the table, must be picked".into(),
        "open_drawer" => "open drawer".into(),
        "closed_drawer" => "closed drawer".into(),
        "blocked_top_open" => "blocked 1 (top drawer open, covers the handle)".into(),
        "blocked_obstacle" => "blocked 2 (object in front of the closed drawer)".into(),
        other => other.replace('_', " "),
    }
}

/// The row label of `condition` in `table.md`: task, condition, and "(training condition)" for
/// the first of `results.conditions`.
pub fn row_label(results: &Results, condition: &str) -> String {
    let training = results.conditions.first().map(String::as_str) == Some(condition);
    format!(
        "{}: {}{}",
        task_label(&results.task),
        condition_label(condition),
        if training { " (training condition)" } else { "" }
    )
}

// ------------------------------------------------------------------------------------------------
// Statistics

/// The final success rates of one (condition, method) cell of the table.
#[derive(Debug, Clone, PartialEq)]
pub struct CellStats {
    /// `(seed, rate, trials)` of every finished seed, in `results.seeds` order.
    pub per_seed: Vec<(u64, f64, usize)>,
    /// How many seeds the experiment plans for this method.
    pub planned: usize,
}

impl CellStats {
    pub fn n(&self) -> usize {
        self.per_seed.len()
    }
    /// Mean over finished seeds (None without any).
    pub fn mean(&self) -> Option<f64> {
        (!self.per_seed.is_empty())
            .then(|| self.per_seed.iter().map(|s| s.1).sum::<f64>() / self.per_seed.len() as f64)
    }
    /// Standard deviation over finished seeds, ddof = 0 (None without any).
    pub fn std(&self) -> Option<f64> {
        let m = self.mean()?;
        let var =
            self.per_seed.iter().map(|s| (s.1 - m) * (s.1 - m)).sum::<f64>() / self.per_seed.len() as f64;
        Some(var.sqrt())
    }
    /// The distinct trial counts per seed.
    pub fn trials(&self) -> BTreeSet<usize> {
        self.per_seed.iter().map(|s| s.2).collect()
    }
    /// "mean (std)", "mean (std) [k/n seeds]" while seeds are missing, "–" without any.
    pub fn cell_text(&self) -> String {
        match (self.mean(), self.std()) {
            (Some(m), Some(s)) => {
                let mut t = format!("{m:.2} ({s:.2})");
                if self.n() < self.planned {
                    let _ = write!(t, " [{}/{} seeds]", self.n(), self.planned);
                }
                t
            }
            _ => "–".into(),
        }
    }
}

fn seed_order(results: &Results, seed: u64) -> (usize, u64) {
    (results.seeds.iter().position(|&s| s == seed).unwrap_or(usize::MAX), seed)
}

/// A cell is finished when its final evaluation exists.
fn finished(cell: &CellResult) -> bool {
    !cell.final_eval.is_empty()
}

fn cells_of<'a>(results: &'a Results, method: &'a str) -> impl Iterator<Item = &'a CellResult> + 'a {
    results.cells.iter().filter(move |c| c.method == method)
}

/// The statistics of `method` from initial condition `condition`.
pub fn cell_stats(results: &Results, method: &str, condition: &str) -> CellStats {
    let mut per_seed: Vec<(u64, f64, usize)> = Vec::new();
    for cell in cells_of(results, method).filter(|c| finished(c)) {
        if per_seed.iter().any(|s| s.0 == cell.seed) {
            continue; // a duplicated cell counts once
        }
        if let Some(fe) = cell.final_eval.get(condition) {
            per_seed.push((cell.seed, fe.rate(), fe.trials));
        }
    }
    per_seed.sort_by_key(|s| seed_order(results, s.0));
    let seeds_seen: BTreeSet<u64> = cells_of(results, method).map(|c| c.seed).collect();
    let planned = results.seeds.len().max(seeds_seen.len());
    CellStats { per_seed, planned }
}

fn trials_text(t: &BTreeSet<usize>) -> String {
    match (t.first(), t.last()) {
        (Some(a), Some(b)) if a == b => a.to_string(),
        (Some(a), Some(b)) => format!("{a}–{b}"),
        _ => "–".into(),
    }
}

// ------------------------------------------------------------------------------------------------
// Tables

/// Table 1's layout: rows = initial conditions (training condition first), columns = methods,
/// cells "mean (std)" of the final success rate over seeds; a last row gives seeds × trials per
/// seed; a note under the table says how to read it.
pub fn table_markdown(results: &Results) -> String {
    let mut s = String::new();
    s.push_str("| task / initial condition |");
    for m in &results.methods {
        let _ = write!(s, " {} |", method_label(m));
    }
    s.push_str("\n|---|");
    for _ in &results.methods {
        s.push_str("---|");
    }
    s.push('\n');
    for cond in &results.conditions {
        let _ = write!(s, "| {} |", row_label(results, cond));
        for m in &results.methods {
            let _ = write!(s, " {} |", cell_stats(results, m, cond).cell_text());
        }
        s.push('\n');
    }
    s.push_str("| seeds × trials per seed |");
    for m in &results.methods {
        let stats: Vec<CellStats> = results.conditions.iter().map(|c| cell_stats(results, m, c)).collect();
        let n = stats.iter().map(CellStats::n).max().unwrap_or(0);
        let planned = stats.iter().map(|c| c.planned).max().unwrap_or(results.seeds.len());
        let trials: BTreeSet<usize> = stats.iter().flat_map(|c| c.trials()).collect();
        let seeds = if n < planned { format!("{n}/{planned}") } else { n.to_string() };
        let _ = write!(s, " {seeds} × {} |", trials_text(&trials));
    }
    s.push('\n');
    let _ = write!(
        s,
        "\nSuccess rate of the final policy, mean (std) over seeds; std is the population standard \
         deviation over seeds (ddof = 0). Each seed's rate is over the number of evaluation trials \
         in the last row, from each initial condition. \"[k/n seeds]\": only k of the n seeds have \
         finished; \"–\": no finished seed. Task `{}`, {} observations.\n",
        results.task, results.obs
    );
    s
}

/// `table.csv`: one row per (condition, method). Numbers are written in Rust's shortest exact
/// form, so they read back bit for bit; `seeds`, `rates` and (when they differ between seeds)
/// `trials_per_seed` are `;`-separated lists in seed order; `mean`/`std` are empty without seeds.
pub fn table_csv(results: &Results) -> String {
    let mut s = String::from(
        "task,condition,training_condition,method,method_name,mean,std,n_seeds,n_seeds_planned,trials_per_seed,seeds,rates\n",
    );
    for (ci, cond) in results.conditions.iter().enumerate() {
        for m in &results.methods {
            let st = cell_stats(results, m, cond);
            let opt = |v: Option<f64>| v.map(|x| x.to_string()).unwrap_or_default();
            let trials = st.trials();
            let trials = if trials.len() <= 1 {
                trials.first().map(|t| t.to_string()).unwrap_or_default()
            } else {
                join(st.per_seed.iter().map(|p| p.2.to_string()))
            };
            let fields = [
                results.task.clone(),
                cond.clone(),
                (ci == 0).to_string(),
                m.clone(),
                method_label(m).to_string(),
                opt(st.mean()),
                opt(st.std()),
                st.n().to_string(),
                st.planned.to_string(),
                trials,
                join(st.per_seed.iter().map(|p| p.0.to_string())),
                join(st.per_seed.iter().map(|p| p.1.to_string())),
            ];
            let line: Vec<String> = fields.iter().map(|f| csv_field(f)).collect();
            s.push_str(&line.join(","));
            s.push('\n');
        }
    }
    s
}

fn join(it: impl Iterator<Item = String>) -> String {
    it.collect::<Vec<_>>().join(";")
}

fn csv_field(f: &str) -> String {
    if f.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", f.replace('"', "\"\""))
    } else {
        f.to_string()
    }
}

/// One entry of the paper's Table 1: `Some((mean, std))`, std `None` where the paper gives none;
/// `None` where the paper has "–".
pub type PaperEntry = Option<(f64, Option<f64>)>;

/// The paper's Table 1 (Singh et al., CoRL 2020, "Results for simulated experiments"): mean (std)
/// success rate over 3 seeds, 250 trials each, per (task, initial condition), in the column order
/// of [`PAPER_METHODS`]. `None`: SAC, which diverged in the paper's runs (shown as "–" there) —
/// except on the training conditions, where the paper reports 0.00 without a std.
pub const PAPER_TABLE1: &[(&str, &str, [PaperEntry; 6])] = &[
    // task, condition: no prior, BC-init, BC all, BC oracle, SAC, COG
    ("pick_place", "object_in_gripper", [
        Some((1.00, Some(0.00))), Some((1.00, Some(0.00))), Some((0.94, Some(0.01))),
        Some((0.95, Some(0.01))), Some((0.00, None)), Some((1.00, Some(0.00))),
    ]),
    ("pick_place", "object_on_table", [
        Some((0.00, Some(0.00))), Some((0.00, Some(0.00))), Some((0.02, Some(0.00))),
        Some((0.02, Some(0.01))), None, Some((0.96, Some(0.04))),
    ]),
    ("drawer", "open_drawer", [
        Some((0.98, Some(0.01))), Some((0.99, Some(0.00))), Some((0.63, Some(0.01))),
        Some((0.82, Some(0.01))), Some((0.00, None)), Some((0.98, Some(0.02))),
    ]),
    ("drawer", "closed_drawer", [
        Some((0.00, Some(0.00))), Some((0.00, Some(0.00))), Some((0.23, Some(0.01))),
        Some((0.27, Some(0.03))), None, Some((0.68, Some(0.07))),
    ]),
    ("drawer", "blocked_top_open", [
        Some((0.00, Some(0.00))), Some((0.00, Some(0.00))), Some((0.34, Some(0.03))),
        Some((0.35, Some(0.03))), None, Some((0.78, Some(0.07))),
    ]),
    ("drawer", "blocked_obstacle", [
        Some((0.00, Some(0.00))), Some((0.00, Some(0.00))), Some((0.22, Some(0.03))),
        Some((0.25, Some(0.01))), None, Some((0.76, Some(0.09))),
    ]),
];

/// The method of each column of [`PAPER_TABLE1`].
pub const PAPER_METHODS: [&str; 6] = ["no_prior", "bc_init", "bc_all", "bc_oracle", "sac", "cog"];

/// The paper's Table 1 entry for (task, condition, method): `Some(None)` where the paper has "–".
pub fn paper_value(task: &str, condition: &str, method: &str) -> Option<PaperEntry> {
    let col = PAPER_METHODS.iter().position(|&m| m == method)?;
    PAPER_TABLE1.iter().find(|r| r.0 == task && r.1 == condition).map(|r| r.2[col])
}

/// "paper vs ours" for the task's rows of Table 1, one column per method of `results`.
pub fn paper_comparison_markdown(results: &Results) -> String {
    let rows: Vec<&str> =
        PAPER_TABLE1.iter().filter(|r| r.0 == results.task).map(|r| r.1).collect();
    if rows.is_empty() {
        return format!("The paper's Table 1 has no rows for task `{}`.\n", results.task);
    }
    let mut s = String::from("| initial condition (paper / ours) |");
    for m in &results.methods {
        let _ = write!(s, " {} |", method_label(m));
    }
    s.push_str("\n|---|");
    for _ in &results.methods {
        s.push_str("---|");
    }
    s.push('\n');
    for cond in rows {
        let training = PAPER_TABLE1.iter().find(|r| r.0 == results.task).map(|r| r.1) == Some(cond);
        let _ = write!(
            s,
            "| {}{} |",
            condition_label(cond),
            if training { " (training condition)" } else { "" }
        );
        let run = results.conditions.iter().any(|c| c == cond);
        for m in &results.methods {
            let paper = match paper_value(&results.task, cond, m) {
                None => "n/a".to_string(),
                Some(None) => "–".to_string(),
                Some(Some((mean, Some(std)))) => format!("{mean:.2} ({std:.2})"),
                Some(Some((mean, None))) => format!("{mean:.2}"),
            };
            let ours =
                if run { cell_stats(results, m, cond).cell_text() } else { "not run".to_string() };
            let _ = write!(s, " {paper} / {ours} |");
        }
        s.push('\n');
    }
    s.push_str(
        "\nPaper: Table 1 of Singh et al. (CoRL 2020), mean (std) over 3 seeds of 250 trials; \
         \"–\": SAC diverged (not reported); \"n/a\": a method the paper did not run. \
         Ours: as in the table above.\n",
    );
    s
}

// ------------------------------------------------------------------------------------------------
// Files

/// Results files are written under `NAME.partial`, synced, then renamed (one helper for the crate).
pub use crate::rollout::write_atomic;

fn diagnostics_name(cell: &CellResult) -> String {
    format!("diagnostics/{}-s{}.png", cell.method, cell.seed)
}

/// A relative path as a markdown link target (forward slashes, `<...>` when it has spaces).
fn link_target(p: &Path) -> String {
    let s = p.to_string_lossy().replace('\\', "/");
    if s.contains([' ', '(', ')']) {
        format!("<{s}>")
    } else {
        s
    }
}

fn fmt_duration(secs: f64) -> String {
    let t = secs.max(0.0).round() as u64;
    let (h, m, s) = (t / 3600, t / 60 % 60, t % 60);
    if h > 0 {
        format!("{h}h {m:02}m {s:02}s ({secs:.0} s)")
    } else if m > 0 {
        format!("{m}m {s:02}s ({secs:.0} s)")
    } else {
        format!("{secs:.1} s")
    }
}

/// A code fence longer than any run of backticks in `text`.
fn fence_for(text: &str) -> String {
    let mut longest = 0;
    let mut run = 0;
    for c in text.chars() {
        run = if c == '`' { run + 1 } else { 0 };
        longest = longest.max(run);
    }
    "`".repeat((longest + 1).max(3))
}

/// Writes the whole report into `out_dir` (created if missing): `table.md`, `table.csv`,
/// `results.json`, `curves.png`, `diagnostics/<method>-s<seed>.png` for every cell with
/// diagnostics, and `summary.md` last. Returns the paths written, in that order.
pub fn write_report(results: &Results, out_dir: &Path, extra: &ReportExtras) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(out_dir).with_context(|| format!("creating {}", out_dir.display()))?;
    let mut written: Vec<PathBuf> = Vec::new();
    let mut put = |rel: &str, bytes: &[u8]| -> Result<()> {
        let path = out_dir.join(rel);
        write_atomic(&path, bytes)?;
        written.push(path);
        Ok(())
    };

    let table = table_markdown(results);
    put(
        "table.md",
        format!("# {}: {} ({} observations)\n\n{table}", results.name, results.task, results.obs).as_bytes(),
    )?;
    put("table.csv", table_csv(results).as_bytes())?;
    let mut json = serde_json::to_string_pretty(results).context("serialising results")?;
    json.push('\n');
    put("results.json", json.as_bytes())?;
    put("curves.png", &curves_png(results)?)?;

    let mut diag_files: Vec<(&CellResult, Option<String>)> = Vec::new();
    let mut cells: Vec<&CellResult> = results.cells.iter().collect();
    cells.sort_by_key(|c| {
        (results.methods.iter().position(|m| *m == c.method).unwrap_or(usize::MAX), seed_order(results, c.seed))
    });
    for cell in cells {
        match diagnostics_png(cell)? {
            Some(png) => {
                std::fs::create_dir_all(out_dir.join("diagnostics"))?;
                let rel = diagnostics_name(cell);
                put(&rel, &png)?;
                diag_files.push((cell, Some(rel)));
            }
            None => diag_files.push((cell, None)),
        }
    }

    let summary = summary_markdown(results, extra, &table, &diag_files);
    put("summary.md", summary.as_bytes())?;
    Ok(written)
}

fn summary_markdown(
    results: &Results,
    extra: &ReportExtras,
    table: &str,
    diag_files: &[(&CellResult, Option<String>)],
) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# Experiment `{}`: {} ({} observations)\n", results.name, results.task, results.obs);
    let _ = writeln!(s, "- machine: {}", results.machine);
    let _ = writeln!(s, "- wall time: {}", fmt_duration(results.wall_seconds));
    let _ = writeln!(s, "- code version: {}", results.code_version);
    let _ = writeln!(s, "- config: `{}` (FNV-1a 64 hash `{}`)", extra.config_path.display(), results.config_hash);
    let _ = writeln!(s, "- methods: {}; seeds: {:?}", results.methods.join(", "), results.seeds);
    let fence = fence_for(&extra.command_line);
    let _ = writeln!(s, "- command line:\n\n{fence}\n{}\n{fence}\n", extra.command_line.trim_end());

    let _ = writeln!(s, "## Final success rates ([table.md](table.md), [table.csv](table.csv))\n\n{table}");
    let _ = writeln!(s, "## Paper vs ours\n\n{}", paper_comparison_markdown(results));

    s.push_str("## Learning curves\n\n[curves.png](curves.png): success rate against gradient steps per \
                initial condition, mean over seeds with a ±1 std band.\n\n![learning curves](curves.png)\n\n");

    s.push_str("## Cells\n\n| method | seed | status | gradient steps | wall time | diagnostics |\n|---|---|---|---|---|---|\n");
    for (cell, rel) in diag_files {
        let status = if finished(cell) { "finished" } else { "unfinished" };
        let diag = match rel {
            Some(r) => format!("[{r}]({})", link_target(Path::new(r))),
            None => "none recorded".into(),
        };
        let _ = writeln!(
            s,
            "| {} | {} | {status} | {} | {} | {diag} |",
            method_label(&cell.method),
            cell.seed,
            cell.steps,
            fmt_duration(cell.wall_seconds)
        );
    }
    s.push('\n');

    s.push_str("## Rollouts\n\n");
    if extra.rollouts.is_empty() {
        s.push_str("No rollouts recorded.\n\n");
    } else {
        s.push_str("| method | initial condition | rollout |\n|---|---|---|\n");
        for (m, c, p) in &extra.rollouts {
            let _ = writeln!(
                s,
                "| {} | {} | [{}]({}) |",
                method_label(m),
                condition_label(c),
                p.display(),
                link_target(p)
            );
        }
        s.push('\n');
    }

    let _ = writeln!(s, "## Files\n\n- [table.md](table.md)\n- [table.csv](table.csv)\n- [results.json](results.json): every seed's numbers\n- [curves.png](curves.png)\n- diagnostics per cell: `diagnostics/<method>-s<seed>.png`, linked in the cells table above\n");

    let fence = fence_for(&extra.config_text);
    let _ = writeln!(
        s,
        "## Config (`{}`)\n\n{fence}toml\n{}\n{fence}",
        extra.config_path.display(),
        extra.config_text.trim_end()
    );
    s
}

// ------------------------------------------------------------------------------------------------
// Plots

static FONT: OnceLock<std::result::Result<(), String>> = OnceLock::new();

/// Registers DejaVu Sans as plotters' "sans-serif" (once per process).
fn ensure_font() -> Result<()> {
    FONT.get_or_init(|| {
        let bytes = std::fs::read(FONT_PATH).map_err(|e| {
            format!("font {FONT_PATH} not readable ({e}): run scripts/setup.sh (it installs fonts-dejavu-core)")
        })?;
        let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
        plotters::style::register_font("sans-serif", FontStyle::Normal, bytes)
            .map_err(|_| format!("{FONT_PATH} is not a usable TrueType font: run scripts/setup.sh"))
    })
    .clone()
    .map_err(|e| anyhow!(e))
}

const FONT_FAMILY: &str = "sans-serif";
/// Size of one learning-curve panel, and of the title and legend strips of `curves.png`.
const CURVE_PANEL: (u32, u32) = (560, 400);
const TITLE_H: u32 = 44;
const LEGEND_H: u32 = 44;
/// Size of one diagnostics panel.
const DIAG_PANEL: (u32, u32) = (400, 280);

fn grid(n: usize) -> (usize, usize) {
    let n = n.max(1);
    let cols = match n {
        1 | 2 => n,
        3 | 4 => 2,
        _ => 3,
    };
    (n.div_ceil(cols), cols)
}

/// The pixel size of `curves.png` for `n_conditions` panels.
pub fn curves_size(n_conditions: usize) -> (u32, u32) {
    let (rows, cols) = grid(n_conditions);
    (cols as u32 * CURVE_PANEL.0, TITLE_H + rows as u32 * CURVE_PANEL.1 + LEGEND_H)
}

/// The pixel size of a diagnostics plot with `n_keys` panels.
pub fn diagnostics_size(n_keys: usize) -> (u32, u32) {
    let cols = n_keys.clamp(1, 3);
    let rows = n_keys.max(1).div_ceil(cols);
    (cols as u32 * DIAG_PANEL.0, TITLE_H + rows as u32 * DIAG_PANEL.1)
}

/// Colours per method (matplotlib's tab10), fixed by name so every figure agrees.
fn method_color(method: &str, index: usize) -> RGBColor {
    const TAB10: [RGBColor; 10] = [
        RGBColor(31, 119, 180),
        RGBColor(255, 127, 14),
        RGBColor(44, 160, 44),
        RGBColor(214, 39, 40),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
        RGBColor(227, 119, 194),
        RGBColor(127, 127, 127),
        RGBColor(188, 189, 34),
        RGBColor(23, 190, 207),
    ];
    match method {
        "cog" => TAB10[3],
        "no_prior" => TAB10[0],
        "bc_init" => TAB10[1],
        "bc_all" => TAB10[2],
        "bc_oracle" => TAB10[4],
        "sac" => TAB10[5],
        _ => TAB10[6 + index % 4],
    }
}

fn fmt_steps(v: f64) -> String {
    let a = v.abs();
    let trim = |s: String| {
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    };
    if a >= 1e6 {
        format!("{}M", trim(format!("{:.2}", v / 1e6)))
    } else if a >= 1e3 {
        format!("{}k", trim(format!("{:.1}", v / 1e3)))
    } else {
        trim(format!("{v:.1}"))
    }
}

fn fmt_value(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 {
        "0".into()
    } else if !(1e-2..1e4).contains(&a) {
        format!("{v:.1e}")
    } else if a >= 100.0 {
        format!("{v:.0}")
    } else if a >= 1.0 {
        format!("{v:.2}")
    } else {
        format!("{v:.3}")
    }
}

type PlotResult<T> = std::result::Result<T, Box<dyn std::error::Error + Send + Sync>>;

fn encode_png(buf: Vec<u8>, (w, h): (u32, u32)) -> Result<Vec<u8>> {
    let img = image::RgbImage::from_raw(w, h, buf).ok_or_else(|| anyhow!("plot buffer size mismatch"))?;
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png).context("encoding a PNG")?;
    Ok(out.into_inner())
}

/// Mean and std (ddof = 0) across seeds at every evaluation step of `method` from `condition`:
/// `(step, mean, std, n_seeds)`. A step counts the seeds that evaluated at it.
pub fn curve_stats(results: &Results, method: &str, condition: &str) -> Vec<(u64, f64, f64, usize)> {
    let mut by_step: BTreeMap<u64, Vec<f64>> = BTreeMap::new();
    let mut seen = BTreeSet::new();
    for cell in cells_of(results, method) {
        if !seen.insert(cell.seed) {
            continue;
        }
        for p in &cell.curve {
            if let Some(&v) = p.success.get(condition) {
                if v.is_finite() {
                    by_step.entry(p.step).or_default().push(v);
                }
            }
        }
    }
    by_step
        .into_iter()
        .map(|(step, v)| {
            let n = v.len() as f64;
            let m = v.iter().sum::<f64>() / n;
            let sd = (v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / n).sqrt();
            (step, m, sd, v.len())
        })
        .collect()
}

/// `curves.png`: a panel per initial condition, success rate against gradient steps, a line per
/// method (mean over seeds) with a ±1 std band; a shared legend in its own strip at the bottom.
pub fn curves_png(results: &Results) -> Result<Vec<u8>> {
    ensure_font()?;
    let size = curves_size(results.conditions.len());
    let mut buf = vec![255u8; (size.0 * size.1 * 3) as usize];
    draw_curves(results, &mut buf, size).map_err(|e| anyhow!("drawing curves.png: {e}"))?;
    encode_png(buf, size)
}

fn draw_curves(results: &Results, buf: &mut [u8], size: (u32, u32)) -> PlotResult<()> {
    let root = BitMapBackend::with_buffer(buf, size).into_drawing_area();
    root.fill(&WHITE)?;
    let (title, rest) = root.split_vertically(TITLE_H);
    let (panels, legend) = rest.split_vertically(size.1 - TITLE_H - LEGEND_H);
    let seeds = results.seeds.len();
    title.titled(
        &format!(
            "{}: {} ({}) — success rate, mean ± 1 std over {} seed{}",
            results.name,
            task_label(&results.task),
            results.obs,
            seeds,
            if seeds == 1 { "" } else { "s" }
        ),
        (FONT_FAMILY, 22),
    )?;

    let x_max = results
        .cells
        .iter()
        .flat_map(|c| c.curve.iter().map(|p| p.step))
        .max()
        .unwrap_or(0)
        .max(1) as f64;
    let (rows, cols) = grid(results.conditions.len());
    let areas = panels.split_evenly((rows, cols));
    for (ci, (cond, area)) in results.conditions.iter().zip(areas.iter()).enumerate() {
        let caption = format!(
            "{}{}",
            condition_label(cond),
            if ci == 0 { " (training)" } else { "" }
        );
        let mut chart = ChartBuilder::on(area)
            .caption(caption, (FONT_FAMILY, 18))
            .margin(10)
            .margin_right(32)
            .x_label_area_size(42)
            .y_label_area_size(52)
            .build_cartesian_2d(0f64..x_max, 0f64..1.02f64)?;
        chart
            .configure_mesh()
            .x_desc("gradient steps")
            .y_desc("success rate")
            .x_labels(6)
            .y_labels(6)
            .x_label_formatter(&|v| fmt_steps(*v))
            .y_label_formatter(&|v| format!("{v:.1}"))
            .label_style((FONT_FAMILY, 14))
            .axis_desc_style((FONT_FAMILY, 15))
            .light_line_style(RGBColor(235, 235, 235))
            .bold_line_style(RGBColor(210, 210, 210))
            .draw()?;
        for (mi, m) in results.methods.iter().enumerate() {
            let color = method_color(m, mi);
            let pts = curve_stats(results, m, cond);
            if pts.is_empty() {
                continue;
            }
            if pts.iter().any(|p| p.2 > 0.0) {
                let mut poly: Vec<(f64, f64)> =
                    pts.iter().map(|p| (p.0 as f64, (p.1 + p.2).min(1.0))).collect();
                poly.extend(pts.iter().rev().map(|p| (p.0 as f64, (p.1 - p.2).max(0.0))));
                chart.draw_series(std::iter::once(Polygon::new(poly, color.mix(0.18).filled())))?;
            }
            let line: Vec<(f64, f64)> = pts.iter().map(|p| (p.0 as f64, p.1)).collect();
            if line.len() == 1 {
                chart.draw_series(std::iter::once(Circle::new(line[0], 4, color.filled())))?;
            } else {
                chart.draw_series(LineSeries::new(line, color.stroke_width(2)))?;
            }
        }
    }

    // The legend, in its own strip so it never covers a line.
    let names: Vec<String> = results
        .methods
        .iter()
        .map(|m| {
            let drawn = results.conditions.iter().any(|c| !curve_stats(results, m, c).is_empty());
            format!("{}{}", method_label(m), if drawn { "" } else { " (no data yet)" })
        })
        .collect();
    let font = TextStyle::from((FONT_FAMILY, 16).into_font());
    let widths: Vec<i32> = names
        .iter()
        .map(|n| legend.estimate_text_size(n, &font).map(|s| s.0 as i32).unwrap_or(8 * n.len() as i32))
        .collect();
    let item_w = |i: usize| 34 + widths[i] + 28;
    let total: i32 = (0..names.len()).map(item_w).sum();
    let mut x = ((size.0 as i32 - total) / 2).max(8);
    let y = (LEGEND_H / 2) as i32;
    for (i, (m, name)) in results.methods.iter().zip(&names).enumerate() {
        let color = method_color(m, i);
        legend.draw(&Rectangle::new([(x, y - 7), (x + 26, y + 7)], color.mix(0.18).filled()))?;
        legend.draw(&PathElement::new(vec![(x, y), (x + 26, y)], color.stroke_width(3)))?;
        legend.draw(&Text::new(name.clone(), (x + 34, y - 8), font.clone()))?;
        x += item_w(i);
    }
    root.present()?;
    Ok(())
}

/// The diagnostics plot of one cell: a panel per key of its diagnostics (Q values, losses, α, …)
/// against gradient steps; None when the cell has no diagnostics.
pub fn diagnostics_png(cell: &CellResult) -> Result<Option<Vec<u8>>> {
    let keys: BTreeSet<&str> =
        cell.diagnostics.iter().flat_map(|d| d.values.keys().map(String::as_str)).collect();
    if keys.is_empty() {
        return Ok(None);
    }
    ensure_font()?;
    // Q values first ("q_data" and friends), then losses, then the rest (alpha, ...).
    let mut keys: Vec<&str> = keys.into_iter().collect();
    keys.sort_by_key(|k| (diag_kind(k), *k));
    let size = diagnostics_size(keys.len());
    let mut buf = vec![255u8; (size.0 * size.1 * 3) as usize];
    draw_diagnostics(cell, &keys, &mut buf, size)
        .map_err(|e| anyhow!("drawing {}: {e}", diagnostics_name(cell)))?;
    Ok(Some(encode_png(buf, size)?))
}

/// 0: a Q value (`q_data`, `q_policy`, ...), 1: a loss or the CQL term, 2: anything else.
fn diag_kind(key: &str) -> u8 {
    if key.contains("loss") || key.starts_with("cql") {
        1
    } else if key.starts_with("q_") || key.starts_with("q1") || key.starts_with("q2") || key == "q" {
        0
    } else {
        2
    }
}

fn draw_diagnostics(cell: &CellResult, keys: &[&str], buf: &mut [u8], size: (u32, u32)) -> PlotResult<()> {
    let root = BitMapBackend::with_buffer(buf, size).into_drawing_area();
    root.fill(&WHITE)?;
    let (title, panels) = root.split_vertically(TITLE_H);
    title.titled(
        &format!(
            "{} seed {}: training diagnostics ({} gradient steps{})",
            method_label(&cell.method),
            cell.seed,
            cell.steps,
            if finished(cell) { "" } else { ", unfinished" }
        ),
        (FONT_FAMILY, 20),
    )?;
    let cols = keys.len().clamp(1, 3);
    let rows = keys.len().div_ceil(cols);
    let areas = panels.split_evenly((rows, cols));
    let x_max = cell.diagnostics.iter().map(|d| d.step).max().unwrap_or(0).max(1) as f64;
    let x_min = cell.diagnostics.iter().map(|d| d.step).min().unwrap_or(0) as f64;
    let x_min = if x_min >= x_max { 0.0 } else { x_min };
    for (i, (key, area)) in keys.iter().zip(areas.iter()).enumerate() {
        let pts: Vec<(f64, f64)> = cell
            .diagnostics
            .iter()
            .filter_map(|d| d.values.get(*key).map(|&v| (d.step as f64, v)))
            .filter(|p| p.1.is_finite())
            .collect();
        let (lo, hi) = pts.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p.1), b.max(p.1)));
        let (lo, hi) = if !lo.is_finite() {
            (0.0, 1.0)
        } else if hi - lo <= f64::EPSILON * hi.abs().max(1.0) {
            let pad = (hi.abs() * 0.05).max(1e-3);
            (lo - pad, hi + pad)
        } else {
            let pad = (hi - lo) * 0.06;
            (lo - pad, hi + pad)
        };
        let color = match diag_kind(key) {
            0 => RGBColor(31, 119, 180),
            1 => RGBColor(214, 39, 40),
            _ => RGBColor(44, 160, 44),
        };
        let mut chart = ChartBuilder::on(area)
            .caption(*key, (FONT_FAMILY, 16))
            .margin(8)
            .margin_right(26)
            .x_label_area_size(34)
            .y_label_area_size(58)
            .build_cartesian_2d(x_min..x_max, lo..hi)?;
        chart
            .configure_mesh()
            .x_labels(5)
            .y_labels(5)
            .x_label_formatter(&|v| fmt_steps(*v))
            .y_label_formatter(&|v| fmt_value(*v))
            .label_style((FONT_FAMILY, 12))
            .axis_desc_style((FONT_FAMILY, 13))
            .x_desc(if i + cols >= keys.len() { "gradient steps" } else { "" })
            .light_line_style(RGBColor(235, 235, 235))
            .bold_line_style(RGBColor(210, 210, 210))
            .draw()?;
        if pts.len() == 1 {
            chart.draw_series(std::iter::once(Circle::new(pts[0], 3, color.filled())))?;
        } else if pts.is_empty() {
            continue;
        } else {
            chart.draw_series(LineSeries::new(pts, color.stroke_width(2)))?;
        }
    }
    root.present()?;
    Ok(())
}

/// Whether `path` is a leftover of an interrupted [`write_atomic`] (`NAME.partial`).
pub fn is_partial(path: &Path) -> bool {
    path.extension().is_some_and(|e| e == "partial")
}
