//! `sortie onboard`: the bundle flown on MAVLink telemetry (`sortie::onboard`), with the
//! flight log, the per-slice report of changes and commands, and the summary.

use anyhow::{Context, Result, anyhow, bail};
use sortie::onboard::link::{Endpoint, Link};
use sortie::onboard::log::FlightLog;
use sortie::onboard::measure::Measures;
use sortie::onboard::{COMPONENT_ID, Flight, FlightError, Options, SliceRecord};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Duration;

/// What `onboard` was asked.
pub struct OnboardArgs {
    pub mavlink: String,
    pub command: bool,
    pub cameras: Vec<String>,
    pub measures: Vec<String>,
    pub log: Option<PathBuf>,
    pub slices: Option<u64>,
    pub slice_ms: Option<f64>,
    pub retries: u32,
    pub system_id: u8,
}

/// `sortie onboard BUNDLE --mavlink URL ...`.
pub fn run(bundle: &Path, args: OnboardArgs) -> Result<ExitCode> {
    if !crate::build::is_bundle(bundle) {
        bail!(
            "{}: onboard flies a mission bundle, the artifact `check` proved: `sortie build {} -o mission.bin` first",
            bundle.display(),
            bundle.display()
        );
    }
    let (model, engine) = crate::build::open(bundle)?;
    // `build::open` checked it against the spec the bundle carries.
    let hash =
        *sortie::compiled::bundle::Bundle::<f64>::from_bytes(engine.bundle()).map_err(|e| anyhow!("{e}"))?.spec_hash();
    let endpoint: Endpoint = args.mavlink.parse().map_err(|e| anyhow!("--mavlink: {e}"))?;
    let measures = open_measures(&model, &args.measures)?;
    let slice = match args.slice_ms {
        Some(ms) if ms.is_finite() && (0.1..=3_600_000.0).contains(&ms) => Duration::from_secs_f64(ms / 1000.0),
        Some(ms) => bail!("--slice-ms must be 0.1 to 3,600,000, found {ms}"),
        None => Duration::from_secs_f64(sortie::model::num::to_f64(&model.mission.slice_ms) / 1000.0),
    };
    warn_unfed(&model, &args);
    let link = Link::open(&endpoint, args.system_id, COMPONENT_ID).map_err(|e| anyhow!("--mavlink: {e}"))?;
    let hex: String = hash.iter().map(|b| format!("{b:02x}")).collect();
    eprintln!(
        "onboard: {} ({}), spec sha256 {hex}; slice {} ms; MAVLink {}; commands {}",
        model.mission.name,
        bundle.display(),
        slice.as_secs_f64() * 1000.0,
        args.mavlink,
        if args.command { "on" } else { "off (announced and logged, not sent)" }
    );
    // The cameras open before the log, so a bad one leaves no log behind.
    let cameras = if args.cameras.is_empty() { None } else { Some(crate::fly::cameras(&model, &args.cameras)?) };
    let mut log = match &args.log {
        Some(p) => {
            // Written through, not renamed into place: a crash keeps the slices flown.
            let camera_paths: Vec<&Path> =
                args.cameras.iter().filter_map(|c| c.split_once('=')).map(|(_, src)| Path::new(src)).collect();
            crate::files::check_output(p, &[&[bundle][..], &camera_paths].concat())?;
            let f = std::fs::File::create(p).with_context(|| format!("cannot write {}", p.display()))?;
            Some(FlightLog::new(std::io::BufWriter::new(f), &model.dbn).map_err(FlightError::Log)?)
        }
        None => None,
    };
    let opts = Options { live: args.command, attempts: args.retries + 1, slice, slices: args.slices };
    let mut flight = Flight::new(&model, engine, link, measures, opts);
    if let Some(cameras) = cameras {
        flight = flight.with_frames(Box::new(cameras))?;
    }
    let stop = crate::signals::stop_on_signal();
    let summary = flight.fly(stop, |r| {
        report(r);
        match &mut log {
            Some(l) => l.row(&model.dbn, r).map_err(FlightError::Log),
            None => Ok(()),
        }
    })?;
    print_summary(&summary, &flight.counts());
    Ok(ExitCode::SUCCESS)
}

/// Says which observed variables nothing onboard can give: they stay unobserved all flight.
fn warn_unfed(model: &sortie::model::Model, args: &OnboardArgs) {
    if model.telemetry.rules.is_empty() {
        eprintln!("warning: the spec has no `telemetry` rules: no sensor or source reads the autopilot's messages");
    }
    let names = model.telemetry.value_names(&model.tasks);
    for (t, v) in sortie::onboard::listen::measured_sensors(model) {
        let task = &model.tasks[t].name;
        let by_udp = args.measures.iter().any(|m| m.split_once('=').is_some_and(|(k, _)| k == task));
        if !by_udp && !names.iter().any(|(u, _)| *u == t) {
            eprintln!(
                "warning: `{}` reads {task}, whose measure has no NAMED_VALUE_FLOAT name (give one with `measure {task} named \"...\"`) and no --measure: it stays unobserved",
                model.dbn.vars[v].name
            );
        }
    }
}

/// The `--measure TASK=SRC` listeners, each for a task without a vision kind.
fn open_measures(model: &sortie::model::Model, specs: &[String]) -> Result<Measures> {
    let mut measures = Measures::default();
    for m in specs {
        let (task, src) = m.split_once('=').ok_or_else(|| anyhow!("--measure `{m}`: expected TASK=udp:PORT"))?;
        let Some(t) = model.tasks.iter().position(|x| x.name == task) else {
            bail!("--measure `{m}`: the spec has no task `{task}`");
        };
        if let Some(kind) = model.tasks[t].kind {
            bail!("--measure `{m}`: `{task}` is a {} task; its measure comes from frames", kind.name());
        }
        if specs.iter().filter(|o| o.split_once('=').is_some_and(|(k, _)| k == task)).count() > 1 {
            bail!("--measure {task} is given twice");
        }
        measures.listen(t, src).map_err(|e| anyhow!("--measure `{m}`: {e}"))?;
    }
    Ok(measures)
}

fn print_summary(summary: &sortie::onboard::Summary, c: &sortie::onboard::frame::Counts) {
    let median = summary.costs_us.get(summary.costs_us.len() / 2).copied().unwrap_or(0);
    let max = summary.costs_us.last().copied().unwrap_or(0);
    println!(
        "onboard: {} slices, {} overrun(s), slice cost median {median} us (max {max} us), start at most {} us late",
        summary.slices, summary.overruns, summary.max_late_us
    );
    println!(
        "mavlink: {} frames (v1 {}, v2 {}); dropped {}: {} bad CRC, {} truncated, {} unknown id, {} bad payload, {} over the queue",
        c.frames,
        c.v1,
        c.v2,
        c.dropped(),
        c.bad_crc,
        c.truncated,
        c.unknown_id,
        c.bad_payload,
        c.overflow
    );
    println!(
        "commands: {} transmission(s), {} accepted, {} refused, {} failed",
        summary.sent, summary.accepted, summary.refused, summary.failed
    );
    if summary.malformed_measures > 0 {
        println!("measures: {} line(s) that were not a number, ignored", summary.malformed_measures);
    }
}

/// A line per slice that changed the decision or touched a command.
fn report(r: &SliceRecord) {
    if !(r.changed || !r.events.is_empty() || r.fail_safe.is_some()) {
        return;
    }
    let mut line = format!("t={} {}", r.t, r.scenario.as_deref().unwrap_or("-"));
    if let Some(p) = &r.placement {
        line.push_str(&format!(" [{p}]"));
    }
    if let Some(f) = &r.fail_safe {
        line.push_str(&format!(" fail-safe: {f}"));
    }
    for e in &r.events {
        line.push_str(&format!("; {e}"));
    }
    if let Some(us) = r.command_latency_us {
        line.push_str(&format!(" ({us} us after the telemetry)"));
    }
    println!("{line}");
}
