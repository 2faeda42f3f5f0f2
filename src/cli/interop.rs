//! `sortie import` and `sortie export`, and the one reader of network sources: a file is
//! a mission spec, a network file, BIF or XDSL by its content, whatever its extension says.

use anyhow::{Result, anyhow, bail};
use sortie::interop::{FileKind, Imported, export, xdsl};
use sortie::model::{Model, Network, Networks};
use sortie::spec::codes;
use sortie::spec::render::render_with;
use std::path::Path;
use std::process::ExitCode;

/// The largest BIF or XDSL file read: the real limit is the clique entries (`infer
/// --max-entries`); this keeps a runaway file from exhausting memory while it is read.
pub const MAX_NETWORK_BYTES: u64 = 1 << 30;

/// A file's text and what its content says it is.
pub struct Source {
    pub kind: FileKind,
    pub text: String,
    pub name: String,
}

/// Reads `path` and tells its kind by content; says so when the extension disagrees.
pub fn read_source(path: &Path) -> Result<Source> {
    let text = crate::files::read_text(path, MAX_NETWORK_BYTES)?;
    let kind = FileKind::detect(&text, FileKind::from_extension(path));
    let name = path.display().to_string();
    if kind == FileKind::Mission && text.len() > sortie::spec::parse::MAX_FILE {
        bail!("{name}: {} bytes, the limit for a spec is {}", text.len(), sortie::spec::parse::MAX_FILE);
    }
    match FileKind::from_extension(path) {
        Some(ext) if ext != kind => eprintln!("note: {name}: the content is {kind}, not {ext}; read as {kind}"),
        None => eprintln!("note: {name}: read as {kind} (by its content)"),
        _ => {}
    }
    Ok(Source { kind, text, name })
}

/// A BIF or XDSL source as blocks of the spec.
pub fn import(src: &Source) -> Result<Imported> {
    match src.kind {
        FileKind::Bif => {
            let bif = sortie::bif::parse_bif(&src.text)
                .map_err(|d| crate::rendered(render_with(&src.name, &src.text, &[d], crate::color())))?;
            Ok(sortie::interop::from_bif(&bif))
        }
        FileKind::Xdsl => {
            xdsl::read(&src.text).map_err(|d| crate::rendered(render_with(&src.name, &src.text, &[d], crate::color())))
        }
        FileKind::Mission => bail!("{}: already a `.mission` spec; there is nothing to import", src.name),
    }
}

/// What a source holds once validated: a mission, or the networks of a network file.
pub enum Loaded {
    Mission(Box<Model>),
    Networks(Box<Networks>),
}

impl Loaded {
    pub fn dbn(&self) -> &Network {
        match self {
            Loaded::Mission(m) => &m.dbn,
            Loaded::Networks(n) => &n.dbn,
        }
    }

    pub fn mcdm(&self) -> Option<&Network> {
        match self {
            Loaded::Mission(m) => m.mcdm.as_ref(),
            Loaded::Networks(n) => n.mcdm.as_ref(),
        }
    }
}

/// Loads any network source: a mission that checks clean (`checked`) or validates, a
/// network file, or BIF/XDSL through the same lowering as a written spec.
pub fn load(path: &Path, checked: bool) -> Result<Loaded> {
    let src = read_source(path)?;
    match src.kind {
        FileKind::Mission => {
            let parsed = sortie::spec::parse(&src.text);
            if parsed.diagnostics.is_empty() && sortie::model::is_network_file(&parsed.ast) {
                return lower_network_file(&src.name, &src.text);
            }
            if checked {
                return Ok(Loaded::Mission(Box::new(crate::load_checked(path)?)));
            }
            let (model, _) = sortie::pipeline::load_model(&src.text)
                .map_err(|d| crate::rendered(render_with(&src.name, &src.text, &d, crate::color())))?;
            Ok(Loaded::Mission(Box::new(model)))
        }
        FileKind::Bif => {
            let bif = sortie::bif::parse_bif(&src.text)
                .map_err(|d| crate::rendered(render_with(&src.name, &src.text, &[d], crate::color())))?;
            // Named as `import` names it: answers give the file's names back (`id`).
            let dbn = sortie::interop::spec_named(bif.network, &mut Vec::new());
            let networks = Networks { dbn, mcdm: None };
            // The BIF reader locates its own errors; what the gate refutes is named.
            well_formed(&src.name, "", &networks, &sortie::model::SpanTable::default())?;
            Ok(Loaded::Networks(Box::new(networks)))
        }
        FileKind::Xdsl => {
            let imported = import(&src)?;
            let text = sortie::interop::spec_text(&imported, &src.name, false);
            lower_network_file(&format!("{} (as imported)", src.name), &text)
        }
    }
}

fn lower_network_file(name: &str, text: &str) -> Result<Loaded> {
    let parsed = sortie::spec::parse(text);
    let checked = sortie::pipeline::check_networks(&parsed);
    let errors: Vec<_> = checked.diagnostics.iter().filter(|d| d.is_error()).cloned().collect();
    if !errors.is_empty() {
        return Err(crate::rendered(render_with(name, text, &errors, crate::color())));
    }
    let (networks, spans) = checked.networks.ok_or_else(|| anyhow!("{name}: the networks do not validate"))?;
    well_formed(name, text, &networks, &spans)?;
    Ok(Loaded::Networks(Box::new(networks)))
}

/// How far a row may sum from 1 for `infer`, `graph` and `export` to read a network file
/// (used as written, with a note): bnlearn's files round to 10^-8.
const NETWORK_ROW_TOLERANCE: &str = "0.000001";

/// The one well-formedness gate of network files, whatever their language: the same
/// obligations `check` proves (entries in [0, 1], rows that cover every configuration and
/// sum to 1 within `NETWORK_ROW_TOLERANCE`, no cycle, lags of one slice). A refuted one is
/// an error: a cyclic or negative table has no distribution to query.
fn well_formed(name: &str, text: &str, n: &Networks, spans: &sortie::model::SpanTable) -> Result<()> {
    use sortie::obligations::{Kind, Status};
    let tol = sortie::model::num::parse_decimal(NETWORK_ROW_TOLERANCE).expect("a decimal");
    let limit = sortie::model::Mission::DEFAULT_INTERFACE_LIMIT;
    let report = sortie::obligations::check_networks(&n.dbn, n.mcdm.as_ref(), &tol, limit, spans);
    let gate = [Kind::Normalized, Kind::UnitInterval, Kind::RowsCover, Kind::Acyclic, Kind::TemporalLag];
    let refuted: Vec<_> =
        report.obligations.iter().filter(|o| o.status == Status::Refuted && gate.contains(&o.kind)).collect();
    if refuted.is_empty() {
        return Ok(());
    }
    let mut lines = Vec::new();
    for o in refuted {
        if text.is_empty() {
            lines.push(format!("{name}: refuted {}: {}", o.id, o.message));
        } else {
            let (line, col) = sortie::spec::span::line_col(text, o.span.start);
            lines.push(format!("{name}:{line}:{col}: refuted {}: {}", o.id, o.message));
        }
    }
    lines.push(format!("{name}: the network is not well formed (`sortie check {name}` shows every obligation)"));
    Err(crate::rendered(lines.join("\n")))
}

/// `sortie import FILE [--as-network] [-o OUT]`.
pub fn run_import(path: &Path, as_network: bool, output: Option<&Path>) -> Result<ExitCode> {
    let src = read_source(path)?;
    let imported = import(&src)?;
    let text = sortie::interop::spec_text(&imported, &src.name, as_network);
    // The output is checked like any spec (a network file's rules; blocks to paste name
    // tasks only the mission declares, so their `reads` are left to the mission's check).
    let parsed = sortie::spec::parse(&text);
    let checked = sortie::pipeline::check_networks(&parsed);
    let errors: Vec<_> = checked
        .diagnostics
        .iter()
        .filter(|d| d.is_error() && !(as_network && d.code == codes::E0170))
        .cloned()
        .collect();
    if !errors.is_empty() {
        let shown = render_with(&format!("{} (as imported)", src.name), &text, &errors, crate::color());
        return Err(crate::rendered(format!("{shown}\nthe imported network does not validate")));
    }
    if !imported.renames.is_empty() {
        eprintln!(
            "note: {}: {} name(s) changed to become identifiers (each is a comment in the spec)",
            src.name,
            imported.renames.len()
        );
    }
    write_output(output, path, &text)
}

/// `text` to `output` (never over the input `path`), or to standard output.
fn write_output(output: Option<&Path>, path: &Path, text: &str) -> Result<ExitCode> {
    match output {
        Some(out) => {
            crate::files::check_output(out, &[path])?;
            crate::files::write_atomic(out, text.as_bytes())?;
            eprintln!("{}: written from {}", out.display(), path.display());
        }
        None => print!("{text}"),
    }
    Ok(ExitCode::SUCCESS)
}

/// Formats `sortie export` writes.
#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ExportFormat {
    /// GeNIe XDSL: the DBN with its temporal arcs, and the MCDM's decision and utility nodes.
    Xdsl,
    /// BIF: the static slice-0 network.
    Bif,
}

/// `sortie export SPEC --to xdsl|bif [-o OUT]`.
pub fn run_export(path: &Path, to: ExportFormat, output: Option<&Path>) -> Result<ExitCode> {
    let loaded = load(path, false)?;
    let stem = path.file_stem().and_then(|s| s.to_str()).map(sortie::interop::names::identifier);
    let name = match &loaded {
        Loaded::Mission(m) => m.mission.name.clone(),
        Loaded::Networks(_) => stem.unwrap_or_else(|| "network".into()),
    };
    let text = match to {
        ExportFormat::Xdsl => {
            let none = |_: &sortie::model::Reads| String::new();
            let (slices, reads): (u64, &dyn Fn(&sortie::model::Reads) -> String) = match &loaded {
                Loaded::Mission(m) => (m.mission.horizon.into(), &|r| m.reads_name(r)),
                Loaded::Networks(_) => (10, &none),
            };
            export::to_xdsl(&name, loaded.dbn(), loaded.mcdm(), slices, reads)
                .map_err(|e| anyhow!("{}: {e}", path.display()))?
        }
        ExportFormat::Bif => export::to_bif(&name, loaded.dbn()).map_err(|e| anyhow!("{}: {e}", path.display()))?,
    };
    write_output(output, path, &text)
}

/// Formats `sortie graph` writes.
#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum GraphFormat {
    /// SVG, laid out by sortie (no Graphviz needed).
    Svg,
    /// Graphviz DOT, for `dot -Tsvg` or `-Tpdf`.
    Dot,
}

/// `sortie graph SPEC [--format svg|dot] [-o OUT]`.
pub fn run_graph(path: &Path, format: GraphFormat, output: Option<&Path>) -> Result<ExitCode> {
    let loaded = load(path, false)?;
    let g = sortie::graph::Graph::new(loaded.dbn(), loaded.mcdm());
    let title = match &loaded {
        Loaded::Mission(m) => format!("{}: the mission's networks", m.mission.name),
        Loaded::Networks(_) => format!("{}: networks", path.display()),
    };
    let text = match format {
        GraphFormat::Svg => sortie::graph::svg::svg(&g, &title),
        GraphFormat::Dot => sortie::graph::dot::dot(&g, &title),
    };
    write_output(output, path, &text)
}
