//! `sortie run` (filter a trace and decide per slice), `sortie trace` (sample a seeded
//! trace from the spec's own DBN) and `sortie plan` (dump a compiled plan).

use crate::report::Report;
use anyhow::{Context, Result, anyhow};
use sortie::compile::{SliceKind, compile, compile_prediction};
use sortie::engine::Engine;
use sortie::engine::sample::Sampler;
use sortie::engine::trace::{TraceReader, header};
use sortie::model::Model;
use sortie::spec::render::render_with;
use std::io::Write;
use std::path::Path;
use std::process::ExitCode;

/// Output of `run`.
#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum RunFormat {
    Text,
    Json,
    Csv,
}

/// Traces may be long; they are read whole (and validated before any output) up to this size.
const MAX_TRACE: u64 = 1 << 30;

fn read_trace(path: &Path) -> Result<String> {
    crate::files::read_text(path, MAX_TRACE)
}

/// Runs every row of the trace through `f` (DBN evidence, MCDM evidence); the first bad
/// row is an error.
fn for_each_row(
    model: &Model,
    name: &str,
    src: &str,
    mut f: impl FnMut(&[Option<u16>], &[Option<u16>]) -> Result<()>,
) -> Result<()> {
    let render = |d| crate::rendered(render_with(name, src, &[d], crate::color()));
    let (net, mcdm) = (&model.dbn, model.mcdm.as_ref());
    let mut reader = TraceReader::new(net, mcdm, src).map_err(render)?;
    let mut ev = vec![None; net.vars.len()];
    let mut mcdm_ev = vec![None; mcdm.map_or(0, |m| m.vars.len())];
    while let Some(row) = reader.next_row(net, mcdm, &mut ev, &mut mcdm_ev) {
        row.map_err(render)?;
        f(&ev, &mcdm_ev)?;
    }
    Ok(())
}

/// What `run` prints and draws.
pub struct RunOptions {
    /// Output format.
    pub format: RunFormat,
    /// Add every variable's marginal to JSON.
    pub marginals: bool,
    /// Print the ranking, every placement alternative and every rejection.
    pub explain: bool,
    /// Draw the posterior over time (SVG or PNG by extension).
    pub plot: Option<std::path::PathBuf>,
    /// Run even when obligations are refuted.
    pub gate: crate::Gate,
}

/// `sortie run SPEC|BUNDLE --trace TRACE`.
pub fn run(spec: &Path, trace: &Path, opts: &RunOptions) -> Result<ExitCode> {
    // A bundle is run by the core reader from its bytes; a spec is built into one first.
    let (model, mut engine) = if crate::build::is_bundle(spec) {
        crate::build::open(spec)?
    } else {
        let model = crate::load(spec, opts.gate)?;
        let engine = Engine::new(&model).map_err(|e| anyhow!("{}: {e}", spec.display()))?;
        (model, engine)
    };
    let net = &model.dbn;
    let d = engine.decision_var().ok_or_else(|| anyhow!("{}: the network has no decision variable", spec.display()))?;
    let src = read_trace(trace)?;
    let name = trace.display().to_string();
    if let Some(plot) = &opts.plot {
        crate::plot::check_extension(plot)?;
        crate::files::check_output(plot, &[spec, trace])?;
    }
    // Validate the whole trace first, so that a bad row never leaves half an output behind.
    for_each_row(&model, &name, &src, |_, _| Ok(()))?;
    let report = Report::new(&model, d);
    let mut out = std::io::BufWriter::new(std::io::stdout().lock());
    report.begin(&mut out, opts.format)?;
    let mut history = Vec::new();
    for_each_row(&model, &name, &src, |ev, mcdm_ev| {
        engine.advance(ev, mcdm_ev).map_err(|e| anyhow!("slice rejected: {e}"))?;
        let step = engine.last();
        let reason = engine.decider().and_then(|dec| dec.fallback_reason(&step.choice));
        let fallback = reason.as_deref();
        if opts.plot.is_some() {
            history.push(report.record(&step));
        }
        match opts.format {
            RunFormat::Text if opts.explain => report.explain(&mut out, &step, fallback)?,
            RunFormat::Text => report.line(&mut out, &step, fallback)?,
            RunFormat::Json => {
                write!(out, "{}\n  ", if step.t == 0 { "" } else { "," })?;
                let marginals = opts.marginals.then_some(crate::step_json::Marginals(net, &engine));
                serde_json::to_writer(&mut out, &report.json(&step, fallback, marginals))?;
            }
            RunFormat::Csv => report.csv(&mut out, &step)?,
        }
        Ok(())
    })?;
    report.end(&mut out, opts.format)?;
    out.flush()?;
    if let Some(plot) = &opts.plot {
        crate::plot::draw(plot, &net.vars[d].states, &history)?;
    }
    Ok(ExitCode::SUCCESS)
}

/// `sortie trace SPEC --slices N --seed S`: a trace sampled from the spec's DBN.
pub fn trace(
    spec: &Path,
    slices: u64,
    seed: u64,
    missing: f64,
    truth: Option<&Path>,
    output: Option<&Path>,
) -> Result<ExitCode> {
    anyhow::ensure!((0.0..=1.0).contains(&missing), "--missing must be a probability, got {missing}");
    for t in truth.iter().chain(output.iter()) {
        crate::files::check_output(t, &[spec])?;
    }
    if let (Some(t), Some(o)) = (truth, output) {
        crate::files::check_distinct(t, o)?;
    }
    let model = crate::load_checked(spec)?;
    let net = &model.dbn;
    let observed: Vec<usize> = net.observed();
    let mut sampler = Sampler::new(net, seed);
    let mut ev = vec![None; net.vars.len()];
    let mut file = output.map(crate::files::Progressive::create).transpose()?;
    let mut stdout = std::io::BufWriter::new(std::io::stdout().lock());
    let out: &mut dyn Write = match &mut file {
        Some(f) => f.writer(),
        None => &mut stdout,
    };
    let mut hidden = match truth {
        Some(t) => {
            let mut w = crate::files::Progressive::create(t)?;
            let names: Vec<&str> = net.vars.iter().map(|v| v.name.as_str()).collect();
            writeln!(w.writer(), "t,{}", names.join(","))?;
            Some(w)
        }
        None => None,
    };
    writeln!(out, "{}", header(net, &observed))?;
    for t in 0..slices {
        sampler.next_evidence(&observed, missing, &mut ev);
        if let Some(w) = &mut hidden {
            let cells: Vec<&str> =
                sampler.state().iter().enumerate().map(|(v, &s)| net.vars[v].states[s].as_str()).collect();
            writeln!(w.writer(), "{t},{}", cells.join(","))?;
        }
        write!(out, "{t}")?;
        for &v in &observed {
            let cell = ev[v].map_or("", |s| net.vars[v].states[s as usize].as_str());
            write!(out, ",{cell}")?;
        }
        writeln!(out)?;
    }
    out.flush()?;
    if let Some(w) = hidden {
        w.finish()?;
    }
    if let Some(f) = file {
        f.finish()?;
    }
    Ok(ExitCode::SUCCESS)
}

/// Which plan `sortie plan` prints.
#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum PlanSlice {
    Static,
    Initial,
    Transition,
    Prediction,
}

/// `sortie plan NET [--slice ...] [--output FILE]`: the text dump, or the binary form when
/// the output file ends in `.bin`.
/// `sortie plan`'s default limit on clique entries: 2^24, about a gigabyte of circuit.
pub const PLAN_MAX_ENTRIES: u128 = 1 << 24;

pub fn plan(net_path: &Path, slice: Option<PlanSlice>, output: Option<&Path>, max_entries: u128) -> Result<ExitCode> {
    if let Some(out) = output {
        crate::files::check_output(out, &[net_path])?;
    }
    let (net, is_mission) = crate::infer::load_with_kind(net_path)?;
    sortie::infer::order_within(&net, max_entries).map_err(|e| anyhow!("{}: {e}", net_path.display()))?;
    let slice = slice.unwrap_or(if is_mission { PlanSlice::Transition } else { PlanSlice::Static });
    let plan = match slice {
        PlanSlice::Static => compile(&net, SliceKind::Static),
        PlanSlice::Initial => compile(&net, SliceKind::Initial),
        PlanSlice::Transition => compile(&net, SliceKind::Transition),
        PlanSlice::Prediction => {
            let d = net.decision().ok_or_else(|| anyhow!("the network has no decision variable to predict"))?;
            compile_prediction(&net, d)
        }
    };
    match output {
        Some(file) if file.extension().is_some_and(|x| x == "bin") => {
            crate::files::write_atomic(file, &plan.to_bytes())?
        }
        Some(file) => crate::files::write_atomic(file, plan.dump_text(&net).as_bytes())?,
        None => {
            // A closed pipe (`| head`) is the reader's choice, not an error.
            let res = std::io::stdout().lock().write_all(plan.dump_text(&net).as_bytes());
            if res.as_ref().is_err_and(|e| e.kind() != std::io::ErrorKind::BrokenPipe) {
                res.context("cannot write to stdout")?;
            }
        }
    }
    Ok(ExitCode::SUCCESS)
}
