//! `sortie simulate`: sampled missions scored against their hidden truth, on every core,
//! in shards that merge.

use anyhow::{Context, Result, anyhow, bail, ensure};
use serde_json::{Value, json};
use sortie::engine::simulate::{
    MAX_MISSIONS, MAX_THREADS, Runner, Study, StudyError, Summary, fly_parallel, proportion,
};
use sortie::model::Model;
use sortie::spec::render::render_with;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// What `sortie simulate` was asked.
#[derive(clap::Args)]
pub struct SimulateArgs {
    /// The `.mission` file the engine flies (not with --merge).
    #[arg(required_unless_present = "merge")]
    pub spec: Option<PathBuf>,
    /// Missions to sample.
    #[arg(long, default_value_t = 1000)]
    pub missions: u64,
    /// Slices per mission (at most 1,000,000).
    #[arg(long, default_value_t = 100)]
    pub slices: u64,
    /// Seed of the study (each mission's seed derives from it and the mission's index).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Sample the missions from this spec instead (same observed variables and states).
    #[arg(long)]
    pub truth: Option<PathBuf>,
    /// Probability that an observation is missing.
    #[arg(long, default_value_t = 0.0)]
    pub missing: f64,
    /// Threads (0: every core); the figures do not depend on it.
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Run the K-th of N disjoint parts of the missions (`--format json` writes a
    /// summary `--merge` joins).
    #[arg(long)]
    pub shard: Option<String>,
    /// Merge the JSON summaries of shards instead of simulating.
    #[arg(long, num_args = 1.., conflicts_with_all = ["spec", "truth", "shard"])]
    pub merge: Vec<PathBuf>,
    /// Output format.
    #[arg(long, value_enum, default_value_t = crate::Format::Text)]
    pub format: crate::Format,
    /// Fly a spec whose obligations are refuted.
    #[arg(long)]
    pub allow_refuted: bool,
    /// Fly a spec whose safety claims are unknown (not decided by `check`; implied by
    /// --allow-refuted).
    #[arg(long)]
    pub allow_unknown: bool,
    /// The true failure, `VAR=STATE` of the world (e.g. `health=failed`); by default a
    /// slice whose true scenario is the emergency one.
    #[arg(long)]
    pub failure: Option<String>,
    /// Draw the confusion matrix and the latency histogram (`.svg` or `.png`).
    #[arg(long)]
    pub plot: Option<PathBuf>,
}

/// The world: validated only (a world may refute what the spec proves), with its spans.
fn load_world(path: &Path) -> Result<(Model, sortie::model::SpanTable, String)> {
    let src = crate::read(path)?;
    let checked = sortie::pipeline::check_source_with(&src, &sortie::obligations::Options::wellformed_only());
    if checked.has_errors() {
        return Err(crate::rendered(render_with(
            &path.display().to_string(),
            &src,
            &checked.diagnostics,
            crate::color(),
        )));
    }
    let Some((m, spans)) = checked.model else {
        let name = path.display().to_string();
        return Err(crate::rendered(render_with(&name, &src, &[sortie::pipeline::no_mission()], crate::color())));
    };
    Ok((m, spans, src))
}

fn shard(spec: &str, missions: u64) -> Result<std::ops::Range<u64>> {
    let (k, n) = spec.split_once('/').ok_or_else(|| anyhow!("--shard is K/N (e.g. 2/4), got `{spec}`"))?;
    let (k, n): (u64, u64) = (k.parse()?, n.parse()?);
    ensure!(n >= 1 && (1..=n).contains(&k), "--shard {spec}: K must be 1 to N");
    let chunk = missions.div_ceil(n);
    Ok(((k - 1) * chunk).min(missions)..(k * chunk).min(missions))
}

/// `sortie simulate ...`.
pub fn simulate(a: &SimulateArgs, cache: bool) -> Result<ExitCode> {
    if !a.merge.is_empty() {
        return merge(&a.merge, a.format == crate::Format::Json, a.plot.as_deref());
    }
    let spec_path = a.spec.as_deref().ok_or_else(|| anyhow!("simulate needs a SPEC (or --merge FILES)"))?;
    if let Some(p) = &a.plot {
        crate::plot::check_extension(p)?;
    }
    ensure!((0.0..=1.0).contains(&a.missing), "--missing must be a probability, got {}", a.missing);
    ensure!(a.missions <= MAX_MISSIONS, "{}", StudyError::TooManyMissions(a.missions));
    ensure!(a.threads <= MAX_THREADS, "--threads must be 0 (every core) to {MAX_THREADS}, got {}", a.threads);
    if let Some(p) = &a.plot {
        let inputs: Vec<&Path> = std::iter::once(spec_path).chain(a.truth.as_deref()).collect();
        crate::files::check_output(p, &inputs)?;
    }
    let spec = crate::load(spec_path, crate::Gate { refuted: a.allow_refuted, unknown: a.allow_unknown, cache })?;
    let world = a.truth.as_deref().map(load_world).transpose()?;
    let (world_model, world_spans) = match &world {
        Some((m, s, _)) => (m, s.clone()),
        None => (&spec, sortie::model::SpanTable::default()),
    };
    let failure = match &a.failure {
        Some(f) => {
            let (v, st) = f.split_once('=').ok_or_else(|| anyhow!("--failure is VAR=STATE, got `{f}`"))?;
            let net = &world_model.dbn;
            let var = net
                .vars
                .iter()
                .position(|x| x.name == v)
                .ok_or_else(|| anyhow!("--failure: the world has no variable `{v}`"))?;
            let state = net.vars[var].states.iter().position(|x| x == st).ok_or_else(|| {
                anyhow!("--failure: `{st}` is not a state of `{v}` ({})", net.vars[var].states.join(", "))
            })?;
            Some((var, state))
        }
        None => None,
    };
    let study = Study { spec: &spec, world: world_model, slices: a.slices, seed: a.seed, missing: a.missing, failure };
    let runner = match Runner::new(&study, &world_spans) {
        Ok(r) => r,
        Err(StudyError::Mismatch(d)) => {
            let (path, src) = match (&a.truth, &world) {
                (Some(p), Some((_, _, src))) => (p.display().to_string(), src.as_str()),
                _ => (spec_path.display().to_string(), ""),
            };
            return Err(crate::rendered(render_with(&path, src, &[d], crate::color())));
        }
        Err(e) => bail!("{}: {e}", spec_path.display()),
    };
    let range = match &a.shard {
        Some(s) => shard(s, a.missions)?,
        None => 0..a.missions,
    };
    let threads = if a.threads == 0 { std::thread::available_parallelism().map_or(1, |n| n.get()) } else { a.threads };
    let start = std::time::Instant::now();
    let summary = fly_parallel(&runner, range.clone(), threads).map_err(|e| anyhow!("{e}"))?;
    let secs = start.elapsed().as_secs_f64();
    eprintln!(
        "{} missions x {} slices on {threads} thread(s) in {secs:.2} s ({:.0} slices/s per thread)",
        summary.missions,
        a.slices,
        summary.slices as f64 / secs.max(1e-9) / threads as f64
    );
    let states = spec.dbn.decision().map(|d| spec.dbn.vars[d].states.clone()).unwrap_or_default();
    let alternatives = runner.alternative_names();
    let study_json = json!({
        "spec": spec_path.display().to_string(),
        "truth": a.truth.as_ref().map(|p| p.display().to_string()),
        "missions": a.missions, "slices": a.slices, "seed": a.seed, "missing": a.missing,
        "slice_ms": sortie::model::num::to_f64(&spec.mission.slice_ms),
        "shard": a.shard, "range": [range.start, range.end], "scenarios": states, "alternatives": alternatives, "failure": a.failure,
    });
    report(&study_json, &summary, a.format == crate::Format::Json);
    if let Some(p) = &a.plot {
        draw(p, &study_json, &summary)?;
    }
    Ok(ExitCode::SUCCESS)
}

/// The largest shard summary read: its tables grow with the slices a mission has (a
/// 300,000-slice study's shard is tens of megabytes), and `validate` bounds them by it.
const MAX_SHARD_BYTES: u64 = 1 << 30;

fn merge(files: &[PathBuf], json_out: bool, plot: Option<&Path>) -> Result<ExitCode> {
    let mut total: Option<(Value, Summary)> = None;
    let mut ranges: Vec<(u64, u64, &Path)> = Vec::new();
    for f in files {
        let text = crate::files::read_text(f, MAX_SHARD_BYTES)?;
        let v: Value = serde_json::from_str(&text).with_context(|| format!("{}: not JSON", f.display()))?;
        let s = Summary::from_json(&v["summary"])
            .ok_or_else(|| anyhow!("{}: not a `simulate --format json` summary", f.display()))?;
        let study = v["study"].clone();
        let (lo, hi) = match (study["range"][0].as_u64(), study["range"][1].as_u64()) {
            (Some(lo), Some(hi)) if lo <= hi => (lo, hi),
            _ => bail!("{}: the study has no mission range", f.display()),
        };
        let slices =
            study["slices"].as_u64().ok_or_else(|| anyhow!("{}: the study has no slice count", f.display()))?;
        let alternatives: Vec<usize> = study["alternatives"]
            .as_array()
            .map(|a| a.iter().map(|x| x.as_array().map_or(0, Vec::len)).collect())
            .unwrap_or_default();
        s.validate(hi - lo, slices, &alternatives).map_err(|e| anyhow!("{}: {e}", f.display()))?;
        ranges.push((lo, hi, f));
        match &mut total {
            None => total = Some((study, s)),
            Some((first, t)) => {
                for key in
                    ["spec", "truth", "missions", "slices", "seed", "missing", "scenarios", "alternatives", "failure"]
                {
                    ensure!(first[key] == study[key], "{}: a shard of another study (`{key}` differs)", f.display());
                }
                t.checked_merge(&s).map_err(|e| anyhow!("{}: {e}", f.display()))?;
            }
        }
    }
    let (mut study, summary) = total.ok_or_else(|| anyhow!("--merge needs files"))?;
    // The shards must tile the study's missions exactly: no mission twice, none missing.
    let missions = study["missions"].as_u64().unwrap_or(0);
    ranges.sort_by_key(|r| (r.0, r.1));
    let mut next = 0;
    for &(lo, hi, f) in &ranges {
        ensure!(lo >= next, "{}: missions {lo}..{hi} overlap another shard's (the same shard twice?)", f.display());
        ensure!(lo == next, "missions {next}..{lo} are in no shard: a shard is missing");
        next = hi;
    }
    ensure!(next == missions, "missions {next}..{missions} are in no shard: a shard is missing");
    study["shard"] = Value::Null;
    study["range"] = json!([0, missions]);
    report(&study, &summary, json_out);
    if let Some(p) = plot {
        draw(p, &study, &summary)?;
    }
    Ok(ExitCode::SUCCESS)
}

/// Per scenario, its runs and their mean length in slices.
fn dwell_json(states: &[String], s: &Summary) -> serde_json::Map<String, Value> {
    states
        .iter()
        .zip(&s.dwell)
        .map(|(name, h)| {
            let runs: u64 = h.iter().sum();
            let mean = h.iter().enumerate().map(|(k, &c)| (k + 1) as f64 * c as f64).sum::<f64>() / runs.max(1) as f64;
            (name.clone(), json!({"runs": runs, "mean_slices": mean}))
        })
        .collect()
}

/// Per scenario, how often each of its placements was flown (those flown at all).
fn placements_json(states: &[String], study: &Value, s: &Summary) -> serde_json::Map<String, Value> {
    states
        .iter()
        .enumerate()
        .map(|(k, name)| {
            let names = study["alternatives"][k].as_array().cloned().unwrap_or_default();
            let counts: serde_json::Map<String, Value> = s
                .placements
                .get(k)
                .map(|row| {
                    row.iter()
                        .enumerate()
                        .filter(|(_, c)| **c > 0)
                        .map(|(i, c)| (names.get(i).and_then(Value::as_str).unwrap_or("?").to_string(), json!(c)))
                        .collect()
                })
                .unwrap_or_default();
            (name.clone(), Value::Object(counts))
        })
        .collect()
}

/// The figures with their 95% intervals, as text or JSON (with the mergeable counts).
fn report(study: &Value, s: &Summary, json_out: bool) {
    let states: Vec<String> = study["scenarios"]
        .as_array()
        .map(|a| a.iter().filter_map(|x| x.as_str().map(str::to_string)).collect())
        .unwrap_or_default();
    let agree: u64 = (0..states.len()).map(|k| s.confusion.get(k).and_then(|r| r.get(k)).copied().unwrap_or(0)).sum();
    let (acc, acc_lo, acc_hi) = proportion(agree, s.slices);
    let (fe, fe_lo, fe_hi) = proportion(s.false_emergency, s.healthy_slices);
    let (nv, nv_lo, nv_hi) = proportion(s.never, s.failures);
    let lat = s.latency_mean();
    let eu = (s.eu_slices > 0).then(|| s.eu_units as f64 / 1e9 / s.eu_slices as f64);
    let (dwell, placements) = (dwell_json(&states, s), placements_json(&states, study, s));
    let figures = json!({
        "agreement": {"p": acc, "ci95": [acc_lo, acc_hi]},
        "false_emergency_rate": {"p": fe, "ci95": [fe_lo, fe_hi], "slices": s.healthy_slices},
        "failure_latency": {
            "missions_with_failure": s.failures,
            "mean": lat.map(|l| l.0), "ci95_half_width": lat.map(|l| l.1),
            "median": s.latency_quantile(0.5), "p90": s.latency_quantile(0.9), "p99": s.latency_quantile(0.99),
            "never": {"p": nv, "ci95": [nv_lo, nv_hi]},
        },
        "dwell": dwell,
        "placements": placements,
        "infeasible_slices": s.infeasible,
        "mean_expected_utility": eu,
        "switches_per_hour": per_hour(study, s, s.switches, s.switches_sq),
        "loads_per_hour": per_hour(study, s, s.loads, s.loads_sq),
        "reconfigurations_per_hour": per_hour(study, s, s.reconfigurations, s.reconfigurations_sq),
        "load_us_per_hour": per_hour(study, s, s.load_us, s.load_us_sq),
    });
    if json_out {
        println!("{}", json!({"study": study, "figures": figures, "summary": s.to_json()}));
        return;
    }
    println!("{} missions, {} slices", s.missions, s.slices);
    println!("decided = true scenario  {:.4}  [{acc_lo:.4}, {acc_hi:.4}]", acc);
    println!(
        "false emergency rate     {fe:.5}  [{fe_lo:.5}, {fe_hi:.5}]  over {} slices before any true failure",
        s.healthy_slices
    );
    match lat {
        Some((m, h)) => println!(
            "failure -> emergency    mean {m:.3} +/- {h:.3} slices, median {}, p90 {}, p99 {}; never within the mission {nv:.4} [{nv_lo:.4}, {nv_hi:.4}] of {} failures",
            s.latency_quantile(0.5).unwrap_or(0),
            s.latency_quantile(0.9).unwrap_or(0),
            s.latency_quantile(0.99).unwrap_or(0),
            s.failures
        ),
        None => println!("failure -> emergency    no failure answered ({} failures)", s.failures),
    }
    println!("confusion (rows: decided, columns: true)  {}", states.join(" "));
    for (k, row) in s.confusion.iter().enumerate() {
        let name = states.get(k).map_or("none", String::as_str);
        println!("  {name:>8}  {}", row.iter().map(|c| format!("{c:>10}")).collect::<Vec<_>>().join(""));
    }
    for (name, counts) in &placements {
        if let Some(c) = counts.as_object().filter(|c| !c.is_empty()) {
            let list: Vec<String> = c.iter().map(|(p, n)| format!("{p} {n}")).collect();
            println!("placements of {name:>8}  {}", list.join(", "));
        }
    }
    if let Some(eu) = eu {
        println!("mean expected utility of the chosen placements {eu:.5}; infeasible slices {}", s.infeasible);
    }
    print_rates(&figures, s);
}

/// Switches, loads and reconfigurations per hour, with their intervals.
fn print_rates(figures: &Value, s: &Summary) {
    for (what, key) in [("scenario switches", "switches_per_hour"), ("hardware loads", "loads_per_hour")] {
        let f = &figures[key];
        println!(
            "{what:<18} {:.2} +/- {:.2} per hour ({} in all)",
            f["mean"].as_f64().unwrap_or(0.0),
            f["ci95_half_width"].as_f64().unwrap_or(0.0),
            f["count"]
        );
    }
    if s.reconfigurations > 0 {
        let (r, l) = (&figures["reconfigurations_per_hour"], &figures["load_us_per_hour"]);
        let f = |v: &Value, k: &str| v[k].as_f64().unwrap_or(0.0);
        println!(
            "{:<18} {:.2} +/- {:.2} per hour ({} in all), {:.3} +/- {:.3} ms of loads per hour",
            "reconfigurations",
            f(r, "mean"),
            f(r, "ci95_half_width"),
            r["count"],
            f(l, "mean") / 1000.0,
            f(l, "ci95_half_width") / 1000.0
        );
    }
}

/// Events per hour of flight: the per-mission mean scaled by the missions' length, with its
/// 95% half-width (missions are independent, so the interval is over them).
fn per_hour(study: &Value, s: &Summary, sum: u64, sq: u128) -> Value {
    let hours = study["slices"].as_f64().unwrap_or(0.0) * study["slice_ms"].as_f64().unwrap_or(0.0) / 3.6e6;
    let (mean, half) = s.per_mission(sum, sq);
    let scale = if hours > 0.0 { 1.0 / hours } else { 0.0 };
    json!({"mean": mean * scale, "ci95_half_width": half * scale, "count": sum})
}

/// The confusion matrix (left) and the latency histogram (right) on `root`.
fn render_study<DB: plotters::prelude::DrawingBackend>(
    root: plotters::prelude::DrawingArea<DB, plotters::coord::Shift>,
    states: &[String],
    s: &Summary,
    title: &str,
) -> Result<(), String> {
    use plotters::prelude::*;
    let n = states.len();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let (left, right) = root.split_horizontally(560);
    let mut chart = ChartBuilder::on(&left)
        .caption(format!("P(decided | true), {title}"), ("sans-serif", 16))
        .margin(12)
        .x_label_area_size(30)
        .y_label_area_size(50)
        .build_cartesian_2d(-0.5f64..n as f64 - 0.5, -0.5f64..n as f64 - 0.5)
        .map_err(|e| e.to_string())?;
    // Cells are centred on the integers, so every tick names one scenario.
    let name = |x: &f64| {
        if x.fract() == 0.0 && *x >= 0.0 { states.get(*x as usize).cloned().unwrap_or_default() } else { String::new() }
    };
    chart
        .configure_mesh()
        .disable_mesh()
        .x_labels(2 * n)
        .y_labels(2 * n)
        .x_label_formatter(&name)
        .y_label_formatter(&name)
        .x_desc("true")
        .y_desc("decided")
        .draw()
        .map_err(|e| e.to_string())?;
    for t in 0..n {
        let col: u64 = (0..s.confusion.len()).map(|d| s.confusion[d].get(t).copied().unwrap_or(0)).sum();
        for d in 0..n {
            let p = s.confusion.get(d).and_then(|r| r.get(t)).copied().unwrap_or(0) as f64 / col.max(1) as f64;
            let shade = (255.0 * (1.0 - p)) as u8;
            let (x, y) = (t as f64 - 0.5, d as f64 - 0.5);
            chart
                .draw_series([Rectangle::new([(x, y), (x + 1.0, y + 1.0)], RGBColor(shade, shade, 255).filled())])
                .map_err(|e| e.to_string())?;
            let ink = if p > 0.5 { WHITE } else { BLACK };
            chart
                .draw_series([Text::new(
                    format!("{p:.2}"),
                    (x + 0.2, y + 0.6),
                    ("sans-serif", 11).into_font().color(&ink),
                )])
                .map_err(|e| e.to_string())?;
        }
    }
    latency_histogram(&right, s)?;
    root.present().map_err(|e| e.to_string())
}

/// The histogram of failure -> emergency latencies, in slices.
fn latency_histogram<DB: plotters::prelude::DrawingBackend>(
    right: &plotters::prelude::DrawingArea<DB, plotters::coord::Shift>,
    s: &Summary,
) -> Result<(), String> {
    use plotters::prelude::*;
    let answered: u64 = s.latency.iter().sum();
    let shown = s.latency_quantile(0.999).unwrap_or(0).max(5) + 1;
    let top = s.latency.iter().take(shown).map(|&c| c as f64 / answered.max(1) as f64).fold(0.0, f64::max).max(0.01);
    let mut hist = ChartBuilder::on(right)
        .caption(
            format!("failure -> emergency latency ({} of {} failures answered)", answered, s.failures),
            ("sans-serif", 16),
        )
        .margin(12)
        .x_label_area_size(30)
        .y_label_area_size(50)
        .build_cartesian_2d(0f64..shown as f64, 0f64..top * 1.1)
        .map_err(|e| e.to_string())?;
    hist.configure_mesh().x_desc("slices").y_desc("fraction").draw().map_err(|e| e.to_string())?;
    hist.draw_series((0..shown).map(|k| {
        let f = s.latency.get(k).copied().unwrap_or(0) as f64 / answered.max(1) as f64;
        Rectangle::new([(k as f64 + 0.1, 0.0), (k as f64 + 0.9, f)], BLUE.mix(0.6).filled())
    }))
    .map_err(|e| e.to_string())?;
    Ok(())
}

/// The plot: P(decided | true scenario) as a matrix (darker is likelier) and the histogram
/// of failure -> emergency latencies.
fn draw(path: &Path, study: &Value, s: &Summary) -> Result<()> {
    use plotters::prelude::*;
    let states: Vec<String> = study["scenarios"]
        .as_array()
        .map(|a| a.iter().filter_map(|x| x.as_str().map(str::to_string)).collect())
        .unwrap_or_default();
    let title = format!("{} missions x {} slices", s.missions, study["slices"]);
    crate::plot::register_font()?;
    crate::files::write_via_temp(path, |tmp| {
        let res = if path.extension().is_some_and(|x| x == "png") {
            render_study(BitMapBackend::new(tmp, (1100, 520)).into_drawing_area(), &states, s, &title)
        } else {
            render_study(SVGBackend::new(tmp, (1100, 520)).into_drawing_area(), &states, s, &title)
        };
        res.map_err(|e| anyhow!("cannot draw {}: {e}", path.display()))
    })
}
