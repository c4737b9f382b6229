//! The report module on a synthetic experiment: 2 methods × 2 seeds × 2 initial conditions (plus a
//! third method with no cell at all), with curves and diagnostics, one cell unfinished.
//! Every expected number is worked out by hand below, not by the code under test.

use cog::experiment::report::{
    curves_size, diagnostics_size, paper_comparison_markdown, table_markdown, write_report, ReportExtras,
};
use cog::experiment::results::{CellResult, DiagPoint, EvalPoint, FinalEval, Results};
use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::path::{Path, PathBuf};

fn curve(points: &[(u64, f64, f64)]) -> Vec<EvalPoint> {
    points
        .iter()
        .map(|&(step, open, closed)| EvalPoint {
            step,
            success: BTreeMap::from([("open_drawer".to_string(), open), ("closed_drawer".to_string(), closed)]),
            episodes: 10,
        })
        .collect()
}

fn diags(keys: &[&str], steps: &[u64], scale: f64) -> Vec<DiagPoint> {
    steps
        .iter()
        .enumerate()
        .map(|(i, &step)| DiagPoint {
            step,
            values: keys
                .iter()
                .enumerate()
                .map(|(k, key)| (key.to_string(), scale * (1.0 + k as f64) * (1.0 + (i as f64 * 0.7).sin())))
                .collect(),
        })
        .collect()
}

fn fe(successes: usize) -> FinalEval {
    FinalEval { trials: 250, successes }
}

fn cell(method: &str, seed: u64, finals: Option<(usize, usize)>, curve: Vec<EvalPoint>, diagnostics: Vec<DiagPoint>) -> CellResult {
    CellResult {
        method: method.into(),
        seed,
        steps: curve.last().map(|p| p.step).unwrap_or(0),
        wall_seconds: 123.4,
        curve,
        diagnostics,
        final_eval: match finals {
            Some((open, closed)) => {
                BTreeMap::from([("open_drawer".to_string(), fe(open)), ("closed_drawer".to_string(), fe(closed))])
            }
            None => BTreeMap::new(),
        },
    }
}

fn synthetic() -> Results {
    let steps = [0u64, 1000, 2000, 3000, 4000];
    let cog_keys = ["q_data", "q_loss", "policy_loss", "cql_term", "alpha"];
    Results {
        name: "synthetic".into(),
        task: "drawer".into(),
        obs: "state".into(),
        // sac has no cell at all: its column must show "–".
        methods: vec!["cog".into(), "bc_all".into(), "sac".into()],
        seeds: vec![0, 1],
        conditions: vec!["open_drawer".into(), "closed_drawer".into()],
        config_hash: "0123456789abcdef".into(),
        code_version: "cog 0.1.0 (test)".into(),
        machine: "test machine, 2 cores".into(),
        wall_seconds: 3725.0,
        cells: vec![
            // cog: open 245/250 = 0.98 and 240/250 = 0.96; closed 170/250 = 0.68 and 150/250 = 0.60.
            cell(
                "cog",
                0,
                Some((245, 170)),
                curve(&[(0, 0.0, 0.0), (1000, 0.5, 0.2), (2000, 0.8, 0.5), (3000, 0.9, 0.6), (4000, 1.0, 0.7)]),
                diags(&cog_keys, &steps, 1.0),
            ),
            cell(
                "cog",
                1,
                Some((240, 150)),
                curve(&[(0, 0.0, 0.0), (1000, 0.3, 0.1), (2000, 0.7, 0.3), (3000, 0.9, 0.5), (4000, 0.9, 0.6)]),
                diags(&cog_keys, &steps, 2.0),
            ),
            // bc_all: seed 0 finished (open 160/250 = 0.64, closed 60/250 = 0.24), seed 1 not yet.
            cell(
                "bc_all",
                0,
                Some((160, 60)),
                curve(&[(0, 0.0, 0.0), (1000, 0.4, 0.1), (2000, 0.6, 0.2), (3000, 0.6, 0.2), (4000, 0.65, 0.25)]),
                diags(&["bc_loss"], &steps, 3.0),
            ),
            cell(
                "bc_all",
                1,
                None,
                curve(&[(0, 0.0, 0.0), (1000, 0.2, 0.05), (2000, 0.5, 0.1)]),
                diags(&["bc_loss"], &steps[..3], 3.0),
            ),
        ],
    }
}

fn extras() -> ReportExtras {
    ReportExtras {
        config_path: PathBuf::from("configs/synthetic.toml"),
        config_text: "name = \"synthetic\"\ntask = \"drawer\"\n# a fence inside: ```\n".into(),
        command_line: "run-experiment configs/synthetic.toml --out runs/synthetic".into(),
        rollouts: vec![
            ("cog".into(), "open_drawer".into(), PathBuf::from("rollouts/cog-s0/open_drawer")),
            ("cog".into(), "closed_drawer".into(), PathBuf::from("rollouts/cog-s0/closed_drawer/sheet.png")),
        ],
    }
}

/// The cells of the markdown table row whose label is `label`.
fn row<'a>(table: &'a str, label: &str) -> Vec<&'a str> {
    let line = table
        .lines()
        .find(|l| l.starts_with(&format!("| {label} |")))
        .unwrap_or_else(|| panic!("no row {label:?} in\n{table}"));
    line.trim().trim_matches('|').split('|').map(str::trim).skip(1).collect()
}

// Hand-computed: mean and population std (ddof = 0) of two rates a, b is (a+b)/2 and |a-b|/2.
const COG_OPEN: &str = "0.97 (0.01)"; // 0.98, 0.96
const COG_CLOSED: &str = "0.64 (0.04)"; // 0.68, 0.60
const BC_OPEN: &str = "0.64 (0.00) [1/2 seeds]"; // 0.64 only
const BC_CLOSED: &str = "0.24 (0.00) [1/2 seeds]"; // 0.24 only

#[test]
fn table_markdown_has_rows_columns_and_hand_computed_cells() {
    let t = table_markdown(&synthetic());
    let header = t.lines().next().unwrap();
    assert_eq!(header, "| task / initial condition | COG | BC all | SAC |");
    assert_eq!(row(&t, "drawer: open drawer (training condition)"), [COG_OPEN, BC_OPEN, "–"]);
    assert_eq!(row(&t, "drawer: closed drawer"), [COG_CLOSED, BC_CLOSED, "–"]);
    assert_eq!(row(&t, "seeds × trials per seed"), ["2 × 250", "1/2 × 250", "0/2 × –"]);
    // The training condition comes first.
    assert!(t.find("open drawer (training condition)").unwrap() < t.find("closed drawer").unwrap());
    assert!(t.contains("ddof = 0"), "the table must say how std is computed:\n{t}");
}

#[test]
fn paper_comparison_puts_table1_beside_ours() {
    let p = paper_comparison_markdown(&synthetic());
    // COG, open drawer: paper 0.98 (0.02); ours as in the table.
    assert_eq!(row(&p, "open drawer (training condition)"), [
        format!("0.98 (0.02) / {COG_OPEN}"),
        format!("0.63 (0.01) / {BC_OPEN}"),
        "0.00 / –".to_string()
    ]);
    assert_eq!(row(&p, "closed drawer"), [
        format!("0.68 (0.07) / {COG_CLOSED}"),
        format!("0.23 (0.01) / {BC_CLOSED}"),
        "– / –".to_string()
    ]);
    // The paper's blocked rows exist even though this experiment did not run them.
    let blocked = row(&p, "blocked 2 (object in front of the closed drawer)");
    assert_eq!(blocked[0], "0.76 (0.09) / not run");
    let mut r = synthetic();
    r.task = "pick_place".into();
    assert!(paper_comparison_markdown(&r).contains("| object in gripper (training condition) | 1.00 (0.00) /"));
}

fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            walk(&p, out);
        } else {
            out.push(p);
        }
    }
}

fn check_png(path: &Path, size: (u32, u32), must_have: &[[u8; 3]]) {
    let img = image::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display())).to_rgb8();
    assert_eq!(img.dimensions(), size, "{}", path.display());
    let mut counts: HashMap<[u8; 3], usize> = HashMap::new();
    for p in img.pixels() {
        *counts.entry(p.0).or_default() += 1;
    }
    // Anti-aliased text, lines and bands give hundreds of colours; a blank image has one.
    assert!(counts.len() > 100, "{}: only {} distinct colours", path.display(), counts.len());
    let white = counts.get(&[255, 255, 255]).copied().unwrap_or(0);
    assert!(white < (size.0 * size.1) as usize * 97 / 100, "{}: almost all white", path.display());
    for c in must_have {
        let n = counts.get(c).copied().unwrap_or(0);
        assert!(n > 50, "{}: colour {c:?} drawn on only {n} pixels", path.display());
    }
}

#[test]
fn write_report_writes_every_file_atomically_and_readably() {
    let results = synthetic();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("report");
    let extra = extras();
    // Twice: the second run overwrites the first in place.
    write_report(&results, &out, &extra).unwrap();
    let written = write_report(&results, &out, &extra).unwrap();

    let rel: BTreeSet<String> = written
        .iter()
        .map(|p| p.strip_prefix(&out).unwrap().to_string_lossy().replace('\\', "/"))
        .collect();
    let expected: BTreeSet<String> = [
        "table.md",
        "table.csv",
        "results.json",
        "curves.png",
        "diagnostics/cog-s0.png",
        "diagnostics/cog-s1.png",
        "diagnostics/bc_all-s0.png",
        "diagnostics/bc_all-s1.png",
        "summary.md",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    assert_eq!(rel, expected);
    assert_eq!(written.last().unwrap(), &out.join("summary.md"));

    // No leftovers: the directory holds exactly what was returned.
    let mut all = Vec::new();
    walk(&out, &mut all);
    assert!(all.iter().all(|p| !p.to_string_lossy().ends_with(".partial")), "{all:?}");
    assert_eq!(all.iter().cloned().collect::<BTreeSet<_>>(), written.iter().cloned().collect::<BTreeSet<_>>());

    // table.md
    let table = std::fs::read_to_string(out.join("table.md")).unwrap();
    assert_eq!(row(&table, "drawer: open drawer (training condition)"), [COG_OPEN, BC_OPEN, "–"]);
    assert_eq!(row(&table, "drawer: closed drawer"), [COG_CLOSED, BC_CLOSED, "–"]);

    // table.csv round-trips the numbers.
    let csv = std::fs::read_to_string(out.join("table.csv")).unwrap();
    let mut lines = csv.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| head.iter().position(|h| *h == name).unwrap_or_else(|| panic!("no column {name}"));
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 2 * 3, "one row per (condition, method)");
    // (condition, method) -> (per-seed successes out of 250, planned seeds)
    let want: [(&str, &str, &[u64], &[usize]); 6] = [
        ("open_drawer", "cog", &[0, 1], &[245, 240]),
        ("open_drawer", "bc_all", &[0], &[160]),
        ("open_drawer", "sac", &[], &[]),
        ("closed_drawer", "cog", &[0, 1], &[170, 150]),
        ("closed_drawer", "bc_all", &[0], &[60]),
        ("closed_drawer", "sac", &[], &[]),
    ];
    for (i, (cond, method, seeds, succ)) in want.iter().enumerate() {
        let r = &rows[i];
        assert_eq!((r[col("condition")], r[col("method")]), (*cond, *method));
        assert_eq!(r[col("training_condition")], if *cond == "open_drawer" { "true" } else { "false" });
        assert_eq!(r[col("n_seeds")], seeds.len().to_string());
        assert_eq!(r[col("n_seeds_planned")], "2");
        let list = |s: &str| -> Vec<String> { s.split(';').filter(|x| !x.is_empty()).map(String::from).collect() };
        assert_eq!(list(r[col("seeds")]), seeds.iter().map(|s| s.to_string()).collect::<Vec<_>>());
        let rates: Vec<f64> = list(r[col("rates")]).iter().map(|x| x.parse().unwrap()).collect();
        let want_rates: Vec<f64> = succ.iter().map(|&s| s as f64 / 250.0).collect();
        assert_eq!(rates, want_rates, "{cond} {method}");
        if succ.is_empty() {
            assert_eq!((r[col("mean")], r[col("std")], r[col("trials_per_seed")]), ("", "", ""));
        } else {
            let mean: f64 = r[col("mean")].parse().unwrap();
            let std: f64 = r[col("std")].parse().unwrap();
            let m = want_rates.iter().sum::<f64>() / want_rates.len() as f64;
            let sd = (want_rates.iter().map(|x| (x - m).powi(2)).sum::<f64>() / want_rates.len() as f64).sqrt();
            assert!((mean - m).abs() < 1e-12 && (std - sd).abs() < 1e-12, "{cond} {method}: {mean} {std}");
            assert_eq!(r[col("trials_per_seed")], "250");
        }
    }
    let cog_closed_std: f64 = rows[3][col("std")].parse().unwrap();
    assert!((cog_closed_std - 0.04).abs() < 1e-12);

    // results.json deserialises back equal.
    let back: Results = serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap();
    assert_eq!(back, results);

    // Plots: the right size, not blank, the methods' colours drawn (COG red, BC all green).
    let red = [214, 39, 40];
    let green = [44, 160, 44];
    check_png(&out.join("curves.png"), curves_size(2), &[red, green]);
    assert_eq!(curves_size(2), (1120, 488));
    check_png(&out.join("diagnostics/cog-s0.png"), diagnostics_size(5), &[]);
    check_png(&out.join("diagnostics/bc_all-s1.png"), diagnostics_size(1), &[]);

    // summary.md links everything and states the run.
    let summary = std::fs::read_to_string(out.join("summary.md")).unwrap();
    for r in rel.iter().filter(|r| *r != "summary.md") {
        assert!(summary.contains(&format!("]({r})")), "summary.md does not link {r}:\n{summary}");
    }
    for (_, _, p) in &extra.rollouts {
        assert!(summary.contains(&format!("]({})", p.display())), "summary.md does not link {}", p.display());
    }
    assert!(summary.contains("![learning curves](curves.png)"));
    for needle in [
        "test machine, 2 cores",
        "cog 0.1.0 (test)",
        "0123456789abcdef",
        "1h 02m 05s",
        "configs/synthetic.toml",
        &extra.command_line,
        "name = \"synthetic\"",
        COG_OPEN,
        BC_CLOSED,
        "unfinished",
    ] {
        assert!(summary.contains(needle), "summary.md lacks {needle:?}:\n{summary}");
    }
    // The config, which holds a ``` of its own, sits in a longer fence.
    assert!(summary.contains("````toml\nname = \"synthetic\""), "{summary}");
}
