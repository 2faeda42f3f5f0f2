//! `sortie smooth` and `sortie learn`: flight logs in, smoothed histories and learned
//! tables out.

use crate::run::RunFormat;
use anyhow::{Context, Result, anyhow, bail};
use sortie::interop::FileKind;
use sortie::learn::data::{Data, Flight};
use sortie::learn::em::{self, LearnError, Options, Prior};
use sortie::learn::smooth::{Smoothed, Smoother};
use sortie::model::{Network, SpanTable};
use sortie::spec::codes;
use sortie::spec::diag::Diagnostic;
use sortie::spec::render::render_with;
use sortie::spec::span::Span;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Data files are read whole, up to this size each.
const MAX_DATA: u64 = 1 << 30;

/// A spec as learning reads it: its text (a BIF or XDSL network as imported), the parse
/// the learned text is printed from, and the DBN (or a network file's network).
pub struct Spec {
    pub name: String,
    pub text: String,
    pub parsed: sortie::spec::Parsed,
    pub net: Network,
    pub mcdm: Option<Network>,
    pub spans: SpanTable,
}

fn fail(name: &str, text: &str, diags: &[Diagnostic]) -> anyhow::Error {
    crate::rendered(render_with(name, text, diags, crate::color()))
}

/// Reads a spec, a network file, or a BIF/XDSL network (as its imported spec text).
pub fn open(path: &Path) -> Result<Spec> {
    let src = crate::interop::read_source(path)?;
    let (name, text) = match src.kind {
        FileKind::Mission => (src.name.clone(), src.text.clone()),
        FileKind::Bif | FileKind::Xdsl => {
            let imported = crate::interop::import(&src)?;
            (format!("{} (as imported)", src.name), sortie::interop::spec_text(&imported, &src.name, false))
        }
    };
    let parsed = sortie::spec::parse(&text);
    if !parsed.diagnostics.is_empty() {
        return Err(fail(&name, &text, &parsed.diagnostics));
    }
    let (net, mcdm, spans) = if sortie::model::is_network_file(&parsed.ast) {
        let lowered = sortie::model::lower_networks(&parsed.ast);
        let errors: Vec<_> = lowered.diagnostics.iter().filter(|d| d.is_error()).cloned().collect();
        let networks = lowered.networks.filter(|_| errors.is_empty()).ok_or_else(|| fail(&name, &text, &errors))?;
        (networks.dbn, networks.mcdm, lowered.spans)
    } else {
        let (model, spans) = sortie::pipeline::load_model(&text).map_err(|d| fail(&name, &text, &d))?;
        (model.dbn, model.mcdm, spans)
    };
    if net.vars.is_empty() {
        bail!("{name}: no `network` block to learn or smooth");
    }
    if let Some((child, _, p)) = net.long_lag() {
        bail!(
            "{name}: `{}` has a parent {} slices back; smoothing needs lags of one slice",
            net.vars[child].name,
            p.lag
        );
    }
    Ok(Spec { name, text, parsed, net, mcdm, spans })
}

/// The data files, each checked whole.
fn read_data(spec: &Spec, files: &[PathBuf]) -> Result<(Data, Vec<(String, String)>)> {
    let mut data = Data::new(&spec.net);
    let mut texts = Vec::new();
    for (k, path) in files.iter().enumerate() {
        let text = crate::files::read_text(path, MAX_DATA)?;
        let name = path.display().to_string();
        data.read(&spec.net, spec.mcdm.as_ref(), k, &text).map_err(|d| fail(&name, &text, &[d]))?;
        texts.push((name, text));
    }
    Ok((data, texts))
}

/// A data row as a span (the whole line, for a caret under it).
fn row_span(text: &str, offset: u32) -> Span {
    let rest = &text[offset as usize..];
    let len = rest.find('\n').unwrap_or(rest.len());
    Span { start: offset, end: offset + rest[..len].trim_end().len() as u32 }
}

pub fn parse_prior(s: &str) -> Result<Prior, String> {
    let value = |v: &str, what: &str| -> Result<f64, String> {
        let x: f64 = v.parse().map_err(|_| format!("{what} must be a number, got `{v}`"))?;
        if !(x.is_finite() && x >= 0.0) {
            return Err(format!("{what} must be finite and at least 0, got `{v}`"));
        }
        Ok(x)
    };
    match s.split_once('=') {
        None if s == "none" => Ok(Prior::None),
        Some(("dirichlet", a)) => value(a, "the Dirichlet pseudo-count").map(Prior::Dirichlet),
        Some(("bdeu", e)) => value(e, "the BDeu equivalent sample size").map(Prior::Bdeu),
        _ => Err(format!("expected `none`, `dirichlet=A` or `bdeu=ESS`, got `{s}`")),
    }
}

pub struct LearnArgs<'a> {
    pub spec: &'a Path,
    pub data: &'a [PathBuf],
    pub output: &'a Path,
    pub report: Option<&'a Path>,
    pub prior: Prior,
    pub iterations: u32,
    pub tolerance: f64,
    pub fix: &'a [String],
}

/// `sortie learn`.
pub fn learn(a: &LearnArgs<'_>) -> Result<ExitCode> {
    let mut inputs: Vec<&Path> = vec![a.spec];
    inputs.extend(a.data.iter().map(PathBuf::as_path));
    crate::files::check_output(a.output, &inputs)?;
    if let Some(r) = a.report {
        crate::files::check_output(r, &inputs)?;
        crate::files::check_distinct(a.output, r)?;
    }
    anyhow::ensure!(a.tolerance.is_finite() && a.tolerance >= 0.0, "--tolerance must be finite and at least 0");
    let spec = open(a.spec)?;
    let mut fixed = Vec::new();
    for name in a.fix {
        let v = spec.net.var_index(name).ok_or_else(|| {
            let names: Vec<&str> = spec.net.vars.iter().map(|v| v.name.as_str()).collect();
            anyhow!("--fix {name}: no such variable in {} (variables: {})", spec.name, names.join(", "))
        })?;
        fixed.push(v);
    }
    let (data, texts) = read_data(&spec, a.data)?;
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let opts = Options { prior: a.prior, iterations: a.iterations, tolerance: a.tolerance, fixed, threads };
    let learned = em::learn(&spec.net, &data, &opts).map_err(|e| located(&spec, &data, &texts, &e))?;
    let text = sortie::learn::write::learned_text(&spec.text, &spec.parsed, &spec.net, &learned);
    crate::files::write_atomic(a.output, text.as_bytes())?;
    if let Some(r) = a.report {
        let mut report = sortie::learn::write::report(&spec.net, &spec.spans, &spec.text, &learned, a.prior);
        report["spec"] = serde_json::json!(spec.name);
        report["data"] = serde_json::json!({
            "files": texts.iter().map(|(n, _)| n.as_str()).collect::<Vec<_>>(),
            "flights": data.flights.len(),
            "slices": data.slices(),
        });
        let mut bytes = serde_json::to_vec_pretty(&report)?;
        bytes.push(b'\n');
        crate::files::write_atomic(r, &bytes)?;
    }
    let informative = em::informative(&spec.net, &data.has_column);
    let kept: Vec<&str> = (0..spec.net.vars.len())
        .filter(|&v| !informative[v] && spec.net.cpt[v].is_some())
        .map(|v| spec.net.vars[v].name.as_str())
        .collect();
    if !kept.is_empty() {
        eprintln!("note: kept as written, since no column of the data bears on them: {}", kept.join(", "));
    }
    summary(&spec, &data, &learned, a.output, &text);
    Ok(ExitCode::SUCCESS)
}

/// What was learned, and what `check` says of the result, on stderr.
fn summary(spec: &Spec, data: &Data, learned: &em::Learned, output: &Path, text: &str) {
    let counted = learned.rows.iter().filter(|r| r.method == em::Method::Counted).count();
    let em_rows = learned.rows.len() - counted;
    let little = learned.rows.iter().filter(|r| r.count() < sortie::learn::write::LITTLE_DATA).count();
    let plural = |n: usize, what: &str| if n == 1 { format!("1 {what}") } else { format!("{n} {what}s") };
    eprintln!(
        "learned {} of {} ({counted} counted, {em_rows} by EM) from {}, {}",
        plural(learned.rows.len(), "row"),
        spec.name,
        plural(data.flights.len(), "flight"),
        plural(data.slices(), "slice")
    );
    if let (Some(first), Some(last)) = (learned.history.first(), learned.history.last()) {
        let iterations = learned.history.len() - 1;
        let stop = if learned.converged { "converged" } else { "stopped at the iteration limit" };
        eprintln!("log-likelihood {first:.6} -> {last:.6} after {iterations} EM iterations ({stop})");
    }
    if !learned.decreased.is_empty() {
        eprintln!("warning: the EM objective decreased after iterations {:?}", learned.decreased);
    }
    if learned.checkpointed {
        eprintln!("note: long flights were smoothed with checkpoints (beliefs every sqrt(T) slices, recomputed)");
    }
    if little > 0 {
        eprintln!(
            "note: {little} rows rest on fewer than {} slices (flagged `little_data` in the report)",
            sortie::learn::write::LITTLE_DATA
        );
    }
    let zeroed =
        learned.rows.iter().flat_map(|r| r.start.iter().zip(&r.probs)).filter(|(s, p)| **s > 0.0 && **p == 0.0).count();
    if zeroed > 0 {
        eprintln!(
            "note: {} the spec had positive became 0 (no slice used them; a positive prior keeps them positive)",
            plural(zeroed, "entry").replace("entrys", "entries")
        );
    }
    for row in learned.rows.iter().filter(|r| r.contradicted.contains(&true)) {
        let var = &spec.net.vars[row.table.var];
        eprintln!(
            "note: `{}` row {}: the data uses an entry the spec set to 0; learned under the prior",
            var.name,
            row.row + 1
        );
    }
    let checked = sortie::pipeline::check_source_with(
        text,
        &sortie::obligations::Options { robustness: false, ..Default::default() },
    );
    let out = output.display();
    match &checked.report {
        _ if checked.has_errors() => eprintln!("error: {out} does not validate; please report this"),
        Some(r) => {
            let n = |s| r.obligations.iter().filter(|o| o.status == s).count();
            use sortie::obligations::Status;
            eprintln!(
                "{out}: {} proved, {} refuted, {} unknown (`sortie check {out}` shows each)",
                n(Status::Proved),
                n(Status::Refuted),
                n(Status::Unknown)
            );
        }
        None => {}
    }
}

/// A learning error located in its data file (and the spec row it is about).
fn located(spec: &Spec, data: &Data, texts: &[(String, String)], e: &LearnError) -> anyhow::Error {
    let at = |flight: usize, t: usize| {
        let f = &data.flights[flight];
        let (name, text) = &texts[f.file];
        (name.as_str(), text.as_str(), row_span(text, f.rows[t]))
    };
    match *e {
        LearnError::Impossible { flight, t, at_start } => {
            let (name, text, span) = at(flight, t);
            let label = if at_start { "probability 0 under the spec's tables" } else { "probability 0" };
            let d = Diagnostic::error(codes::L0001, e.to_string(), span, label).with_note(
                "a flight the tables rule out cannot be learned from: check the labels and evidence of this slice, \
                 or the spec's zeros it contradicts",
            );
            fail(name, text, &[d])
        }
        LearnError::Contradiction { table, row, state, flight, t } => {
            let (name, text, span) = at(flight, t);
            let var = &spec.net.vars[table.var];
            let d = Diagnostic::error(codes::L0002, e.to_string(), span, "this slice").with_note(format!(
                "`{}` = {} has probability 0 in the spec's row; a positive prior (--prior dirichlet=1) lets the data \
                 move it",
                var.name, var.states[state]
            ));
            let site = sortie::model::Site::Row(table, row);
            let s = Diagnostic::error(codes::L0002, "the structural zero", spec.spans.get(site), "this row");
            // Two files, one rendered error: the data slice and the spec row it contradicts.
            let (data, row) = (
                render_with(name, text, &[d], crate::color()),
                render_with(&spec.name, &spec.text, &[s], crate::color()),
            );
            crate::rendered(format!("{}\n{row}", data.trim_end()))
        }
        LearnError::NoData => anyhow!("the data files hold no slices"),
    }
}

pub struct SmoothArgs<'a> {
    pub spec: &'a Path,
    pub trace: &'a Path,
    pub format: RunFormat,
    pub viterbi: bool,
    pub plot: Option<&'a Path>,
    pub variable: Option<&'a str>,
}

/// `sortie smooth`.
pub fn smooth(a: &SmoothArgs<'_>) -> Result<ExitCode> {
    let (format, viterbi) = (a.format, a.viterbi);
    if let Some(p) = a.plot {
        crate::plot::check_extension(p)?;
        crate::files::check_output(p, &[a.spec, a.trace])?;
    }
    let spec = open(a.spec)?;
    let trace = a.trace;
    let (data, texts) = read_data(&spec, std::slice::from_ref(&trace.to_path_buf()))?;
    let net = &spec.net;
    // The plotted variable: as asked, else the decision variable, else the first hidden one.
    let plotted = match a.variable {
        Some(name) => Some(net.var_index(name).ok_or_else(|| anyhow!("--variable {name}: no such variable"))?),
        None => net.decision().or_else(|| (0..net.vars.len()).find(|&v| !net.vars[v].kind.is_observable())),
    };
    let smoother = Smoother::new(net);
    let n = net.vars.len();
    let per = smoother.n_indicators();
    let offsets = smoother.initial.plan.indicator_offset.clone();
    let mut out = std::io::BufWriter::new(std::io::stdout().lock());
    let impossible = |flight: usize, t: usize| {
        let f = &data.flights[flight];
        let (name, text) = &texts[f.file];
        let d = Diagnostic::error(
            codes::L0001,
            format!("slice t = {t} has probability 0 given the slices before it"),
            row_span(text, f.rows[t]),
            "impossible evidence",
        )
        .with_note("smoothing conditions on every slice, so evidence the model rules out has no smoothed history");
        fail(name, text, &[d])
    };
    if format == RunFormat::Json {
        write!(out, "{{\"flights\": [")?;
    }
    if format == RunFormat::Csv {
        writeln!(out, "flight,t,variable,state,probability{}", if viterbi { ",most_probable" } else { "" })?;
    }
    for (fi, flight) in data.flights.iter().enumerate() {
        let smoothed = smoother.smooth(&flight.evidence).map_err(|e| impossible(fi, e.t))?;
        let best =
            if viterbi { Some(smoother.viterbi(&flight.evidence).map_err(|e| impossible(fi, e.t))?) } else { None };
        let h = History { net, per, offsets: &offsets, smoothed: &smoothed, best: best.as_ref(), len: flight.len() };
        match format {
            RunFormat::Text => h.text(&mut out, fi, |t| flight.slice(t, n))?,
            RunFormat::Csv => h.csv(&mut out, fi)?,
            RunFormat::Json => {
                write!(out, "{}\n  ", if fi == 0 { "" } else { "," })?;
                serde_json::to_writer(&mut out, &h.json())?;
            }
        }
    }
    if format == RunFormat::Json {
        writeln!(out, "\n]}}")?;
    }
    if let (Some(path), Some(v), Some(flight)) = (a.plot, plotted, data.flights.first()) {
        let smoothed = smoother.smooth(&flight.evidence).map_err(|e| impossible(0, e.t))?;
        plot_smoothed(path, net, v, flight, &smoothed, (per, &offsets))?;
    }
    out.flush().context("cannot write to stdout")?;
    Ok(ExitCode::SUCCESS)
}

/// The filtered and smoothed marginals of variable `v` over the first flight, drawn.
fn plot_smoothed(
    path: &Path,
    net: &Network,
    v: usize,
    flight: &Flight,
    smoothed: &Smoothed,
    (per, offsets): (usize, &[u32]),
) -> Result<()> {
    let n = net.vars.len();
    let mut engine = sortie::engine::Engine::for_network(net, u64::MAX).map_err(|e| anyhow!("{e}"))?;
    let (start, k) = (offsets[v] as usize, net.vars[v].states.len());
    let mut filtered = Vec::new();
    let mut smooth_rows = Vec::new();
    for t in 0..flight.len() {
        engine.step(flight.slice(t, n)).map_err(|e| anyhow!("slice {t}: {e}"))?;
        filtered.push(engine.marginal(v).to_vec());
        smooth_rows.push(smoothed.marginals[t * per + start..t * per + start + k].to_vec());
    }
    crate::plot::draw_smoothed(path, &net.vars[v].name, &net.vars[v].states, &smooth_rows, &filtered)
}

/// One flight's smoothing, as `smooth` prints it.
struct History<'a> {
    net: &'a Network,
    /// Indicators per slice in `smoothed.marginals`.
    per: usize,
    offsets: &'a [u32],
    smoothed: &'a Smoothed,
    /// The most probable history (slice-major states) and its ln P, with `--viterbi`.
    best: Option<&'a (Vec<u16>, f64)>,
    len: usize,
}

impl History<'_> {
    fn marginal(&self, t: usize, v: usize) -> &[f64] {
        let start = t * self.per + self.offsets[v] as usize;
        &self.smoothed.marginals[start..start + self.net.vars[v].states.len()]
    }

    /// The most probable history's state of `v` at `t`.
    fn best_state(&self, t: usize, v: usize) -> Option<usize> {
        self.best.map(|(states, _)| states[t * self.net.vars.len() + v] as usize)
    }

    fn memory(&self) -> &'static str {
        if self.smoothed.checkpointed { "checkpointed" } else { "stored" }
    }

    /// Per slice the hidden variables' marginals (and the most probable states), then the
    /// flight's line.
    fn text<'e>(&self, out: &mut impl Write, fi: usize, slice: impl Fn(usize) -> &'e [Option<u16>]) -> Result<()> {
        let net = self.net;
        let n = net.vars.len();
        for t in 0..self.len {
            let ev = slice(t);
            write!(out, "t={t}")?;
            for v in (0..n).filter(|&v| ev[v].is_none()) {
                let var = &net.vars[v];
                let cells: Vec<String> =
                    var.states.iter().zip(self.marginal(t, v)).map(|(s, p)| format!("{s} {p:.4}")).collect();
                write!(out, "  {}: {}", var.name, cells.join(" "))?;
            }
            if self.best.is_some() {
                let cells: Vec<String> = (0..n)
                    .filter(|&v| ev[v].is_none())
                    .filter_map(|v| {
                        self.best_state(t, v).map(|s| format!("{}={}", net.vars[v].name, net.vars[v].states[s]))
                    })
                    .collect();
                write!(out, "  | most probable: {}", cells.join(" "))?;
            }
            writeln!(out)?;
        }
        write!(out, "flight {fi}: {} slices, log-likelihood {:.6}", self.len, self.smoothed.log_likelihood)?;
        if let Some((_, lp)) = self.best {
            write!(out, ", most probable history ln P = {lp:.6}")?;
        }
        writeln!(out, " (forward beliefs {})", self.memory())?;
        Ok(())
    }

    /// One row per slice, variable and state.
    fn csv(&self, out: &mut impl Write, fi: usize) -> Result<()> {
        let net = self.net;
        for t in 0..self.len {
            for v in 0..net.vars.len() {
                for (s, p) in self.marginal(t, v).iter().enumerate() {
                    write!(out, "{fi},{t},{},{},{p}", net.vars[v].name, net.vars[v].states[s])?;
                    if let Some(b) = self.best_state(t, v) {
                        write!(out, ",{}", u8::from(b == s))?;
                    }
                    writeln!(out)?;
                }
            }
        }
        Ok(())
    }

    fn json(&self) -> serde_json::Value {
        let net = self.net;
        let n = net.vars.len();
        let slices: Vec<serde_json::Value> = (0..self.len)
            .map(|t| {
                let marginals: serde_json::Map<String, serde_json::Value> = (0..n)
                    .map(|v| {
                        let var = &net.vars[v];
                        let m =
                            var.states.iter().zip(self.marginal(t, v)).map(|(s, &p)| (s.clone(), p.into())).collect();
                        (var.name.clone(), serde_json::Value::Object(m))
                    })
                    .collect();
                let mut slice = serde_json::json!({ "t": t, "marginals": marginals });
                if self.best.is_some() {
                    let path: serde_json::Map<String, serde_json::Value> = (0..n)
                        .filter_map(|v| {
                            self.best_state(t, v)
                                .map(|s| (net.vars[v].name.clone(), net.vars[v].states[s].clone().into()))
                        })
                        .collect();
                    slice["most_probable"] = serde_json::Value::Object(path);
                }
                slice
            })
            .collect();
        let mut f = serde_json::json!({
            "slices": slices,
            "log_likelihood": self.smoothed.log_likelihood,
            "memory": self.memory(),
        });
        if let Some((_, lp)) = self.best {
            f["most_probable_log_probability"] = (*lp).into();
        }
        f
    }
}
