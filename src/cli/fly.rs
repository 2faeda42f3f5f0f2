//! `sortie fly`: the closed loop over recorded or rendered frames (`flight::Flight`), and
//! `sortie vision synth --mission`: a timeline rendered into such frames
//! (`flight::render`).

use crate::report::Report;
use crate::run::RunFormat;
use anyhow::{Context, Result, anyhow, bail};
use serde::Serialize;
use sortie::engine::Step;
use sortie::engine::trace::{Column, TraceReader};
use sortie::flight::frames::FrameDir;
use sortie::flight::render::{Options as RenderOptions, render};
use sortie::flight::timeline::Timeline;
use sortie::flight::video::{Cameras, Source, Video};
use sortie::flight::{Flight, SliceReport, WallClock};
use sortie::model::num::to_f64;
use sortie::model::{CameraId, Model, Reads, VarKind};
use sortie::spec::render::render_with;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// What `fly` reads and prints.
pub struct FlyOptions {
    /// `NAME=DIR`, `NAME=VIDEO` or `NAME=URL` per camera.
    pub cameras: Vec<String>,
    /// The non-vision sources, a trace.
    pub sources: Option<PathBuf>,
    /// Slices to fly (default: the sources' rows, else the frames').
    pub slices: Option<u64>,
    /// Output format.
    pub format: RunFormat,
    /// Text: the `run --explain` block per slice.
    pub explain: bool,
    /// Draw the posterior over time.
    pub plot: Option<PathBuf>,
    /// Fly a spec whose obligations are refuted.
    pub gate: crate::Gate,
}

/// Sources files are traces; the same limit as `run`'s.
const MAX_SOURCES: u64 = 1 << 30;

/// How long a video camera may give no frame before its frames count as missing.
const STALL: std::time::Duration = std::time::Duration::from_secs(5);

/// The cameras' sources, in the model's camera order: a folder of numbered frames, or a
/// video file or stream URL that ffmpeg decodes at the camera's rate.
pub fn cameras(model: &Model, args: &[String]) -> Result<Cameras> {
    let mut dirs: Vec<Option<Source>> = (0..model.cameras.len()).map(|_| None).collect();
    let names = || model.cameras.iter().map(|c| c.name.as_str()).collect::<Vec<_>>().join(", ");
    for arg in args {
        let (name, dir) = arg.split_once('=').ok_or_else(|| {
            anyhow!("--camera {arg}: expected NAME=DIR, NAME=VIDEO or NAME=URL (the spec's cameras: {})", names())
        })?;
        let c = model
            .cameras
            .iter()
            .position(|c| c.name == name)
            .ok_or_else(|| anyhow!("--camera {arg}: the spec has no camera `{name}` (it has {})", names()))?;
        if dirs[c].is_some() {
            bail!("--camera {name} is given twice");
        }
        let path = Path::new(dir);
        dirs[c] = Some(if dir.contains("://") || path.is_file() {
            let rate = model.cameras[c].rate_hz.to_string();
            Source::Video(Video::open(dir, &rate, STALL).map_err(|e| anyhow!("--camera {name}: {e}"))?)
        } else {
            Source::Dir(FrameDir::open(path).map_err(|e| anyhow!("--camera {name}: {e}"))?)
        });
    }
    Ok(Cameras(dirs))
}

/// The frame folders among the cameras' sources (`None` for a camera without one).
fn folders(cams: &Cameras) -> Vec<Option<&FrameDir>> {
    cams.0.iter().map(|s| if let Some(Source::Dir(d)) = s { Some(d) } else { None }).collect()
}

/// One sources row: (DBN evidence, MCDM evidence).
type SourceRow = (Vec<Option<u16>>, Vec<Option<u16>>);

/// The sources trace's rows, checked whole before the flight, and the DBN variables it has
/// a column for.
fn sources(model: &Model, flight: &Flight<'_>, path: &Path) -> Result<(Vec<SourceRow>, Vec<usize>)> {
    let src = crate::files::read_text(path, MAX_SOURCES)?;
    let name = path.display().to_string();
    let render = |d| crate::rendered(render_with(&name, &src, &[d], crate::color()));
    let (net, mcdm) = (&model.dbn, model.mcdm.as_ref());
    let mut reader = TraceReader::new(net, mcdm, &src).map_err(render)?;
    for c in reader.columns() {
        if let Column::Dbn(v) = *c
            && flight.from_vision(v)
        {
            let reads = net.vars[v].reads.as_ref().map_or_else(String::new, |r| model.reads_name(r));
            bail!(
                "{name}: `{}` reads {reads}, a vision task: `fly` computes it from the frames, so the sources cannot give it",
                net.vars[v].name
            );
        }
    }
    let given = reader.columns().iter().filter_map(|c| if let Column::Dbn(v) = *c { Some(v) } else { None }).collect();
    let mut rows = Vec::new();
    let mut ev = vec![None; net.vars.len()];
    let mut mcdm_ev = vec![None; mcdm.map_or(0, |m| m.vars.len())];
    while let Some(row) = reader.next_row(net, mcdm, &mut ev, &mut mcdm_ev) {
        row.map_err(render)?;
        rows.push((ev.clone(), mcdm_ev.clone()));
    }
    Ok((rows, given))
}

/// A warning per sensor on a detector of the user's own (a task without a kind) that the
/// sources do not give: nothing else can, so it stays unobserved.
fn warn_outside(model: &Model, given: &[usize]) {
    for (v, var) in model.dbn.vars.iter().enumerate() {
        if let Some(r @ Reads::Task(..)) = &var.reads
            && var.kind == VarKind::Sensor
            && !model.from_vision(v)
            && !given.contains(&v)
        {
            eprintln!(
                "warning: `{}` reads {}, a task without a vision kind: its state comes from --sources, which has no `{}` column, so it stays unobserved",
                var.name,
                model.reads_name(r),
                var.name
            );
        }
    }
}

/// Per task and site, over the flight: for the closing table.
#[derive(Default, Serialize)]
struct TaskTotals {
    task: String,
    site: &'static str,
    runs: u64,
    /// Slices whose frames failed.
    failed: u64,
    #[serde(skip)]
    walls_ms: Vec<f64>,
    median_ms: f64,
    declared_ms: Option<f64>,
    /// The declared SW latency (the paper's ARM figure), for the ratio.
    declared_sw_ms: Option<f64>,
    /// Measured here over declared on the ARM: this machine's speed against the paper's.
    ratio_to_declared_sw: Option<f64>,
}

#[derive(Serialize)]
struct Summary {
    slices: u64,
    frame_problems: u64,
    overruns: u64,
    vision_ms: f64,
    decision_ms: f64,
    peak_rss_mb: Option<f64>,
    machine: &'static str,
    tasks: Vec<TaskTotals>,
}

/// The process's peak resident set (Linux's `VmHWM`), in MB.
pub fn peak_rss_mb() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

fn median(xs: &mut [f64]) -> f64 {
    if xs.is_empty() {
        return 0.0;
    }
    xs.sort_by(f64::total_cmp);
    xs[xs.len() / 2]
}

/// The JSON of one slice: what `run` prints, then the loop's own fields.
#[derive(Serialize)]
struct FlySlice<'a, S: Serialize> {
    #[serde(flatten)]
    step: S,
    flown: Option<&'a str>,
    tasks: Vec<TaskJson<'a>>,
    vision_ms: f64,
    decision_ms: f64,
    measured_ms: f64,
    overrun: bool,
}

#[derive(Serialize)]
struct TaskJson<'a> {
    task: &'a str,
    camera: Option<&'a str>,
    site: &'static str,
    measure: Option<f64>,
    evidence: std::collections::BTreeMap<&'a str, &'a str>,
    wall_ms: f64,
    declared_ms: Option<f64>,
    problem: Option<String>,
}

fn ms(d: std::time::Duration) -> f64 {
    d.as_secs_f64() * 1000.0
}

fn task_json<'a>(model: &'a Model, r: &SliceReport) -> Vec<TaskJson<'a>> {
    r.tasks
        .iter()
        .map(|t| TaskJson {
            task: &model.tasks[t.run.task].name,
            camera: t.run.camera.map(|c| model.cameras[c.0].name.as_str()),
            site: t.run.site.name(),
            measure: t.measure.map(|m| m.value()),
            evidence: t
                .evidence
                .iter()
                .map(|&(v, s)| (model.dbn.vars[v].name.as_str(), model.dbn.vars[v].states[s as usize].as_str()))
                .collect(),
            wall_ms: ms(t.wall),
            declared_ms: t.declared_ms,
            problem: t.problem.as_ref().map(|p| p.to_string()),
        })
        .collect()
}

/// `motion_detection(front)=hw`
fn run_name(model: &Model, t: &sortie::flight::TaskReport) -> String {
    let task = &model.tasks[t.run.task].name;
    match t.run.camera {
        Some(c) => format!("{task}({})={}", model.cameras[c.0].name, t.run.site.name()),
        None => format!("{task}={}", t.run.site.name()),
    }
}

/// The text lines of the loop under `run`'s line.
fn text_tasks(out: &mut impl Write, model: &Model, r: &SliceReport) -> Result<()> {
    for t in &r.tasks {
        let declared = t.declared_ms.map_or_else(String::new, |d| format!(", declared {d} ms {}", t.run.site.name()));
        let seen = match (&t.problem, t.measure) {
            (Some(p), _) => format!("no frames ({p}): its sensors are unobserved"),
            (None, None) if model.tasks[t.run.task].kind.is_none() => {
                "its measure comes from outside (--sources)".into()
            }
            (None, None) => "no measure".into(),
            (None, Some(m)) => {
                let ev: Vec<String> = t
                    .evidence
                    .iter()
                    .map(|&(v, s)| format!("{}={}", model.dbn.vars[v].name, model.dbn.vars[v].states[s as usize]))
                    .collect();
                format!(
                    "measure {}{}",
                    m.value(),
                    if ev.is_empty() { String::new() } else { format!(" -> {}", ev.join(" ")) }
                )
            }
        };
        writeln!(out, "       ran {}: {seen}  [{:.1} ms{declared}]", run_name(model, t), ms(t.wall))?;
    }
    let over = if r.overrun { "  OVERRUN: the measured slice exceeds the deadline" } else { "" };
    writeln!(out, "       decision {:.3} ms, slice {:.1} ms measured{over}", ms(r.decision_wall), r.measured_ms)?;
    Ok(())
}

/// Without `--slices`, a camera folder sets the flight's length from its highest frame
/// number only when at least one frame in this many is present.
const FRAMES_PER_PRESENT: u64 = 100;

/// `sortie fly SPEC --camera NAME=SRC ... [--sources FILE]`.
pub fn fly(spec: &Path, opts: &FlyOptions) -> Result<ExitCode> {
    let model = crate::load(spec, opts.gate)?;
    let mut frames = cameras(&model, &opts.cameras)?;
    if let Some(plot) = &opts.plot {
        check_plot(spec, opts, plot, &frames)?;
    }
    let mut flight = Flight::new(&model).map_err(|e| anyhow!("{}: {e}", spec.display()))?;
    let (rows, given) = match &opts.sources {
        Some(p) => sources(&model, &flight, p).map(|(r, g)| (Some(r), g))?,
        None => (None, Vec::new()),
    };
    warn_unwatched(&model, &frames);
    warn_outside(&model, &given);
    let slices = flight_length(&model, opts, rows.as_ref().map(Vec::len), &frames)?;
    let d = model.dbn.decision().ok_or_else(|| anyhow!("the network has no decision variable"))?;
    let report = Report::new(&model, d);
    let states = &model.dbn.vars[d].states;
    let mut clock = WallClock::default();
    let mut out = std::io::BufWriter::new(std::io::stdout().lock());
    let (n_dbn, n_mcdm) = (model.dbn.vars.len(), model.mcdm.as_ref().map_or(0, |m| m.vars.len()));
    let (none, mcdm_none) = (vec![None; n_dbn], vec![None; n_mcdm]);
    let mut summary = Summary::new();
    let mut history = Vec::new();
    write_head(&mut out, &report, opts.format)?;
    if let (Some(r), Some(n)) = (&rows, slices)
        && (r.len() as u64) < n
    {
        eprintln!("warning: the sources end before slice {n}: later slices observe no source");
    }
    // Without a length, a flight on videos goes on until every stream has ended.
    for t in 0.. {
        if slices.map_or_else(|| frames.all_ended(), |n| t >= n) {
            break;
        }
        let (ev, mcdm_ev) = rows.as_ref().and_then(|r| r.get(t as usize)).map_or((&none, &mcdm_none), |(a, b)| (a, b));
        let r = flight.slice(&mut frames, ev, mcdm_ev, &mut clock).map_err(|e| anyhow!("t={t}: {e}"))?;
        summary.tally(&model, t, &r);
        let step = flight.last();
        let fallback = flight.engine().decider().and_then(|dec| dec.fallback_reason(&step.choice));
        if opts.plot.is_some() {
            history.push(report.record(&step));
        }
        let flown = r.flown.map(|k| states[k as usize].as_str());
        let slice = Slice { t, report: &r, step: &step, fallback: fallback.as_deref(), flown };
        write_slice(&mut out, &model, &report, opts, &slice)?;
        summary.slices = t + 1;
        for (c, given, why) in frames.newly_ended() {
            let why = if why.is_empty() { String::new() } else { format!(": {why}") };
            eprintln!("warning: t={t}: camera {}: the stream ended after {given} frame(s){why}", model.cameras[c].name);
        }
    }
    summary.finish();
    match opts.format {
        RunFormat::Json => {
            write!(out, "\n], \"summary\": ")?;
            serde_json::to_writer(&mut out, &summary)?;
            writeln!(out, "}}")?;
        }
        RunFormat::Text => text_summary(&mut out, &summary)?,
        RunFormat::Csv => text_summary(&mut std::io::stderr(), &summary)?,
    }
    out.flush()?;
    if let Some(plot) = &opts.plot {
        crate::plot::draw(plot, states, &history)?;
    }
    Ok(ExitCode::SUCCESS)
}

/// The plot is not written over the spec, the sources or any frame: a plot inside a camera
/// folder would replace a frame.
fn check_plot(spec: &Path, opts: &FlyOptions, plot: &Path, cams: &Cameras) -> Result<()> {
    crate::plot::check_extension(plot)?;
    let mut inputs: Vec<&Path> = vec![spec];
    inputs.extend(opts.sources.as_deref());
    for s in cams.0.iter().flatten() {
        inputs.push(match s {
            Source::Dir(d) => d.dir(),
            Source::Video(v) => Path::new(v.source()),
        });
    }
    crate::files::check_output(plot, &inputs)
}

/// A camera some task watches but no `--camera` names: its tasks' sensors stay unobserved.
fn warn_unwatched(model: &Model, cams: &Cameras) {
    for (c, cam) in model.cameras.iter().enumerate() {
        // Only a task of a vision kind reads frames; a detector of the user's own does not.
        let watched = |r: &sortie::model::TaskRun| {
            r.camera == Some(CameraId(c)) && model.tasks[r.task].kind.and_then(|k| k.measure()).is_some()
        };
        if cams.0[c].is_none() && model.scenarios.iter().any(|s| s.runs.iter().any(watched)) {
            eprintln!(
                "warning: no --camera {}=DIR: the tasks on it see no frames and their sensors stay unobserved",
                cam.name
            );
        }
    }
}

/// The number of slices: `--slices`, else the sources' rows, else the frame folders';
/// `None` (fly until the streams end) when only videos could tell.
fn flight_length(model: &Model, opts: &FlyOptions, rows: Option<usize>, cams: &Cameras) -> Result<Option<u64>> {
    let dirs = folders(cams);
    // The frames give the length only where they are dense enough to mean it: one stray
    // `frame999999999999999999.png` must not set a flight of 10^17 slices.
    let mut from_frames = None;
    for (cam, d) in model.cameras.iter().zip(dirs) {
        let Some(d) = d else { continue };
        if d.last > FRAMES_PER_PRESENT * d.count + 1000 {
            bail!(
                "{}: the highest frame number is {} but the folder holds {} frame(s); pass --slices N to fly that \
                 far through the gaps",
                d.path(d.last).display(),
                d.last,
                d.count
            );
        }
        from_frames = from_frames.max(Some(d.last / cam.frames_per_slice as u64 + 1));
    }
    let length = opts.slices.or(rows.map(|r| r as u64)).or(from_frames);
    let videos = cams.0.iter().flatten().any(|s| matches!(s, Source::Video(_)));
    match length {
        Some(n) => Ok(Some(n)),
        None if videos => Ok(None),
        None => bail!("nothing gives the flight's length: pass --camera, --sources or --slices"),
    }
}

/// What comes before the first slice: JSON's opening, CSV's header.
fn write_head(out: &mut impl Write, report: &Report, format: RunFormat) -> Result<()> {
    match format {
        RunFormat::Json => write!(out, "{{\"steps\": [")?,
        RunFormat::Csv => {
            let mut head = Vec::new();
            report.begin(&mut head, RunFormat::Csv)?;
            let head = String::from_utf8(head)?;
            writeln!(out, "{},flown,ran,vision_ms,decision_ms,measured_ms,overrun", head.trim_end())?;
        }
        RunFormat::Text => {}
    }
    Ok(())
}

/// One flown slice, as `write_slice` prints it.
struct Slice<'a> {
    t: u64,
    report: &'a SliceReport,
    step: &'a Step<'a>,
    fallback: Option<&'a str>,
    /// The scenario flown this slice (decided by the last one).
    flown: Option<&'a str>,
}

fn write_slice(out: &mut impl Write, model: &Model, report: &Report, opts: &FlyOptions, s: &Slice) -> Result<()> {
    let (r, step, flown) = (s.report, s.step, s.flown);
    match opts.format {
        RunFormat::Text => {
            if opts.explain {
                report.explain(out, step, s.fallback)?;
            } else {
                report.line(out, step, s.fallback)?;
            }
            text_tasks(out, model, r)?;
        }
        RunFormat::Json => {
            write!(out, "{}\n  ", if s.t == 0 { "" } else { "," })?;
            let slice = FlySlice {
                step: report.json(step, s.fallback, None),
                flown,
                tasks: task_json(model, r),
                vision_ms: r.tasks.iter().map(|x| ms(x.wall)).sum(),
                decision_ms: ms(r.decision_wall),
                measured_ms: r.measured_ms,
                overrun: r.overrun,
            };
            serde_json::to_writer(&mut *out, &slice)?;
        }
        RunFormat::Csv => {
            let mut row = Vec::new();
            report.csv(&mut row, step)?;
            let ran: Vec<String> = r.tasks.iter().map(|x| run_name(model, x)).collect();
            writeln!(
                out,
                "{},{},{},{:.3},{:.3},{:.3},{}",
                String::from_utf8(row)?.trim_end(),
                flown.unwrap_or(""),
                ran.join(";"),
                r.tasks.iter().map(|x| ms(x.wall)).sum::<f64>(),
                ms(r.decision_wall),
                r.measured_ms,
                r.overrun
            )?;
        }
    }
    Ok(())
}

impl Summary {
    fn new() -> Self {
        Summary {
            slices: 0,
            frame_problems: 0,
            overruns: 0,
            vision_ms: 0.0,
            decision_ms: 0.0,
            peak_rss_mb: None,
            machine: "measured times are this machine's (SW code for every placement; no accelerator here); declared times are the spec's, for the board",
            tasks: Vec::new(),
        }
    }

    /// Adds slice `t`'s task runs and times (and warns of its frame problems).
    fn tally(&mut self, model: &Model, t: u64, r: &SliceReport) {
        for task in &r.tasks {
            if let Some(p) = &task.problem {
                self.frame_problems += 1;
                eprintln!("warning: t={t}: {}: {p}; its sensors are unobserved", run_name(model, task));
            }
            let name = &model.tasks[task.run.task].name;
            let site = task.run.site.name();
            let k = match self.tasks.iter().position(|x| x.task == *name && x.site == site) {
                Some(k) => k,
                None => {
                    let declared_sw = model.tasks[task.run.task]
                        .sw
                        .as_ref()
                        .and_then(|i| i.latency_ms.as_ref())
                        .map(|l| to_f64(&l.value));
                    self.tasks.push(TaskTotals {
                        task: name.clone(),
                        site,
                        declared_ms: task.declared_ms,
                        declared_sw_ms: declared_sw,
                        ..TaskTotals::default()
                    });
                    self.tasks.len() - 1
                }
            };
            let totals = &mut self.tasks[k];
            totals.runs += 1;
            if task.problem.is_some() {
                totals.failed += 1;
            } else {
                totals.walls_ms.push(ms(task.wall));
            }
            self.vision_ms += ms(task.wall);
        }
        self.decision_ms += ms(r.decision_wall);
        self.overruns += r.overrun as u64;
    }

    /// The medians, ratios and peak memory, once the flight is over.
    fn finish(&mut self) {
        for x in &mut self.tasks {
            x.median_ms = median(&mut x.walls_ms);
            x.ratio_to_declared_sw = x.declared_sw_ms.filter(|&d| d > 0.0).map(|d| x.median_ms / d);
        }
        self.peak_rss_mb = peak_rss_mb();
    }
}

fn text_summary(out: &mut impl Write, s: &Summary) -> Result<()> {
    writeln!(
        out,
        "flight: {} slices, {} frame problem(s), {} overrun(s); vision {:.1} ms, decision {:.2} ms in all; peak RSS {}",
        s.slices,
        s.frame_problems,
        s.overruns,
        s.vision_ms,
        s.decision_ms,
        s.peak_rss_mb.map_or_else(|| "unknown".into(), |m| format!("{m:.1} MB"))
    )?;
    writeln!(out, "{}", s.machine)?;
    writeln!(
        out,
        "  {:<22} {:<4} {:>6} {:>11} {:>12} {:>14}",
        "task", "site", "runs", "median ms", "declared ms", "x declared SW"
    )?;
    for t in &s.tasks {
        let opt = |v: Option<f64>, p: usize| v.map_or_else(|| "-".into(), |v| format!("{v:.p$}"));
        writeln!(
            out,
            "  {} {:<4} {:>6} {:>11.2} {:>12} {:>14}",
            crate::report::padded(&t.task, 22),
            t.site,
            t.runs,
            t.median_ms,
            opt(t.declared_ms, 0),
            opt(t.ratio_to_declared_sw, 3)
        )?;
    }
    Ok(())
}

/// `sortie vision synth --mission SPEC --timeline FILE --out DIR`.
pub fn synth(spec: &Path, timeline: &Path, out: &Path, opts: &RenderOptions) -> Result<ExitCode> {
    crate::files::OutputDir::check(out, &[spec, timeline])?;
    let model = crate::load(spec, crate::Gate { refuted: true, unknown: true, cache: false })?;
    let text = crate::files::read_text(timeline, 1 << 20)?;
    let tl = Timeline::parse(&text, &model).map_err(|e| anyhow!("{}: {e}", timeline.display()))?;
    let mut folder = crate::files::OutputDir::begin(out, &[spec, timeline])?;
    let done = render(&model, &tl, opts, folder.path()).with_context(|| format!("cannot render {}", out.display()))?;
    for cam in &model.cameras {
        folder.record(&format!("{}/", cam.name));
    }
    folder.record("sources.csv");
    folder.record("truth.json");
    folder.finish()?;
    let per: Vec<String> =
        model.cameras.iter().zip(&done.frames).map(|(c, n)| format!("{} {n} frames", c.name)).collect();
    println!(
        "{}: {} slices of {} x {} ({}), sources.csv, truth.json",
        out.display(),
        done.slices,
        opts.width,
        opts.height,
        per.join(", ")
    );
    Ok(ExitCode::SUCCESS)
}
