//! `sortie run` (filter a trace and decide per slice), `sortie trace` (sample a seeded
//! trace from the spec's own DBN) and `sortie plan` (dump a compiled plan).

use anyhow::{Context, Result, anyhow};
use serde_json::{Map, Value, json};
use sortie::compile::{SliceKind, compile, compile_prediction};
use sortie::engine::sample::Sampler;
use sortie::engine::trace::{TraceReader, header};
use sortie::engine::{Engine, Step};
use sortie::model::{Network, VarKind};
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
    let meta = std::fs::metadata(path).with_context(|| format!("cannot read {}", path.display()))?;
    anyhow::ensure!(meta.len() <= MAX_TRACE, "{} is {} bytes, the limit is {MAX_TRACE}", path.display(), meta.len());
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    String::from_utf8(bytes).with_context(|| format!("{} is not UTF-8 text", path.display()))
}

/// Runs every row of the trace through `f`; the first bad row is an error.
fn for_each_row(net: &Network, name: &str, src: &str, mut f: impl FnMut(&[Option<u16>]) -> Result<()>) -> Result<()> {
    let render = |d| crate::rendered(render_with(name, src, &[d], crate::color()));
    let mut reader = TraceReader::new(net, src).map_err(render)?;
    let mut ev = vec![None; net.vars.len()];
    while let Some(row) = reader.next_row(net, &mut ev) {
        row.map_err(render)?;
        f(&ev)?;
    }
    Ok(())
}

fn states_obj(names: &[String], ps: &[f64]) -> Value {
    Value::Object(names.iter().zip(ps).map(|(s, p)| (s.clone(), json!(p))).collect::<Map<_, _>>())
}

fn marginals_json(net: &Network, engine: &Engine) -> Value {
    let m: Map<String, Value> = net
        .vars
        .iter()
        .enumerate()
        .map(|(v, var)| (var.name.clone(), states_obj(&var.states, engine.marginal(v))))
        .collect();
    Value::Object(m)
}

fn step_json(net: &Network, d: usize, step: &Step<'_>) -> Value {
    let names = &net.vars[d].states;
    let mut o = json!({
        "t": step.t,
        "posterior": states_obj(names, step.posterior),
        "prediction": states_obj(names, step.prediction),
        "ranking": step.ranking.iter().map(|&k| names[k as usize].clone()).collect::<Vec<_>>(),
        "decision": step.decision.map(|k| names[k as usize].clone()),
        "p_evidence": step.p_evidence,
        "log_likelihood": if step.log_likelihood.is_finite() { json!(step.log_likelihood) } else { Value::Null },
    });
    if let Some(reason) = step.fail_safe {
        o["fail_safe"] = json!(reason.to_string());
    }
    o
}

fn write_text(out: &mut impl Write, net: &Network, d: usize, step: &Step<'_>) -> Result<()> {
    let names = &net.vars[d].states;
    let decision = step.decision.map_or("-", |k| names[k as usize].as_str());
    let top: Vec<String> = step
        .ranking
        .iter()
        .take(3)
        .map(|&k| format!("{} {:.4}", names[k as usize], step.posterior[k as usize]))
        .collect();
    let best_next =
        step.prediction.iter().enumerate().fold((0, f64::MIN), |a, (k, &p)| if p > a.1 { (k, p) } else { a });
    write!(
        out,
        "t={:<4} {decision:<4} [{}]  next {} {:.4}  loglik {:.6}",
        step.t,
        top.join(", "),
        names[best_next.0],
        best_next.1,
        step.log_likelihood
    )?;
    if let Some(reason) = step.fail_safe {
        write!(out, "  FAIL-SAFE: {reason}")?;
    }
    writeln!(out)?;
    Ok(())
}

/// `sortie run SPEC --trace TRACE`.
pub fn run(spec: &Path, trace: &Path, format: RunFormat, marginals: bool) -> Result<ExitCode> {
    let model = crate::load_checked(spec)?;
    let net = &model.dbn;
    let mut engine = Engine::new(&model).map_err(|e| anyhow!("{}: {e}", spec.display()))?;
    let d = engine.decision_var().ok_or_else(|| anyhow!("{}: the network has no decision variable", spec.display()))?;
    let src = read_trace(trace)?;
    let name = trace.display().to_string();
    // Validate the whole trace first, so that a bad row never leaves half an output behind.
    for_each_row(net, &name, &src, |_| Ok(()))?;
    let mut out = std::io::BufWriter::new(std::io::stdout().lock());
    let states = &net.vars[d].states;
    match format {
        RunFormat::Json => write!(out, "{{\"steps\": [")?,
        RunFormat::Csv => {
            let p: Vec<String> = states.iter().map(|s| format!("p_{s}")).collect();
            let n: Vec<String> = states.iter().map(|s| format!("next_{s}")).collect();
            writeln!(out, "t,decision,log_likelihood,{},{},fail_safe", p.join(","), n.join(","))?;
        }
        RunFormat::Text => {}
    }
    let mut first = true;
    for_each_row(net, &name, &src, |ev| {
        let step = engine.step(ev).map_err(|e| anyhow!("slice rejected: {e:?}"))?;
        match format {
            RunFormat::Text => write_text(&mut out, net, d, &step)?,
            RunFormat::Json => {
                let mut js = step_json(net, d, &step);
                if marginals {
                    js["marginals"] = marginals_json(net, &engine);
                }
                write!(out, "{}\n  {js}", if first { "" } else { "," })?;
            }
            RunFormat::Csv => {
                let dec = step.decision.map_or("", |k| states[k as usize].as_str());
                let nums: Vec<String> = step.posterior.iter().chain(step.prediction).map(|p| p.to_string()).collect();
                let reason = step.fail_safe.map_or(String::new(), |r| format!("{r:?}"));
                writeln!(out, "{},{dec},{},{},{reason}", step.t, step.log_likelihood, nums.join(","))?;
            }
        }
        first = false;
        Ok(())
    })?;
    if format == RunFormat::Json {
        writeln!(out, "\n]}}")?;
    }
    out.flush()?;
    Ok(ExitCode::SUCCESS)
}

/// `sortie trace SPEC --slices N --seed S`: a trace sampled from the spec's DBN.
pub fn trace(spec: &Path, slices: u64, seed: u64, missing: f64) -> Result<ExitCode> {
    anyhow::ensure!((0.0..=1.0).contains(&missing), "--missing must be a probability, got {missing}");
    let model = crate::load_checked(spec)?;
    let net = &model.dbn;
    let observed: Vec<usize> =
        (0..net.vars.len()).filter(|&v| matches!(net.vars[v].kind, VarKind::Sensor | VarKind::Source)).collect();
    let mut sampler = Sampler::new(net, seed);
    let mut ev = vec![None; net.vars.len()];
    let mut out = std::io::BufWriter::new(std::io::stdout().lock());
    writeln!(out, "{}", header(net, &observed))?;
    for t in 0..slices {
        sampler.next_evidence(&observed, missing, &mut ev);
        write!(out, "{t}")?;
        for &v in &observed {
            let cell = ev[v].map_or("", |s| net.vars[v].states[s as usize].as_str());
            write!(out, ",{cell}")?;
        }
        writeln!(out)?;
    }
    out.flush()?;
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
pub fn plan(net_path: &Path, slice: Option<PlanSlice>, output: Option<&Path>) -> Result<ExitCode> {
    let net = crate::infer::load(net_path)?;
    let is_bif = net_path.extension().is_some_and(|x| x == "bif");
    let slice = slice.unwrap_or(if is_bif { PlanSlice::Static } else { PlanSlice::Transition });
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
            std::fs::write(file, plan.to_bytes()).with_context(|| format!("cannot write {}", file.display()))?
        }
        Some(file) => {
            std::fs::write(file, plan.dump_text(&net)).with_context(|| format!("cannot write {}", file.display()))?
        }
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
