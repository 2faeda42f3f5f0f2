//! Lowering: syntax tree -> `Model`. Resolves names, converts units, checks shapes, and
//! reports every error it can find in one pass.

use super::num::{Q, parse_decimal, show, to_u64};
use super::*;
use crate::spec::ast::{self, Item};
use crate::spec::codes;
use crate::spec::{Diagnostic, Span};
use num_traits::Zero;

/// The fields of a `mission` block.
pub const MISSION_FIELDS: &[&str] = &["slice", "horizon", "tolerance", "interface_limit"];
/// The fields of a `platform` block.
pub const PLATFORM_FIELDS: &[&str] = &["lut", "ff", "dsp", "bram18", "cpu_cores", "clock", "deadline", "config_port"];
/// The platform fields every spec gives (`config_port` only a spec with regions needs).
const PLATFORM_REQUIRED: &[&str] = &["lut", "ff", "dsp", "bram18", "cpu_cores", "clock", "deadline"];
/// The fields of a task's `sw` block.
pub const SW_FIELDS: &[&str] = &["latency", "energy"];
/// Fields of a task itself, beside its `sw`/`hw` blocks (`kind` takes a word, which the
/// parser reads; the numeric fields are the rest).
pub const TASK_FIELDS: &[&str] = &["kind", "period"];
/// The fields of a `camera` item.
pub const CAMERA_FIELDS: &[&str] = &["rate"];
/// The fields of the `decision_core` block.
pub const FABRIC_FIELDS: &[&str] = &["latency", "energy", "lut", "ff", "dsp", "bram18"];
/// The fields of a task's `hw` block (`region` takes a name, which the parser reads).
pub const HW_FIELDS: &[&str] =
    &["latency", "energy", "lut", "ff", "dsp", "bram18", "bitstream", "load_energy", "region"];
/// The fields of a `region` item.
pub const REGION_FIELDS: &[&str] = &["lut", "ff", "dsp", "bram18"];

/// Every block's fields, as `spec/LANGUAGE.md` names the blocks in its field tables
/// (`tests/docs.rs` checks each table lists every field lowering accepts).
pub const FIELDS: &[(&str, &[&str])] = &[
    ("mission", MISSION_FIELDS),
    ("platform", PLATFORM_FIELDS),
    ("decision_core", FABRIC_FIELDS),
    ("camera", CAMERA_FIELDS),
    ("region", REGION_FIELDS),
    ("task", TASK_FIELDS),
    ("task sw", SW_FIELDS),
    ("task hw", HW_FIELDS),
];

/// The outcome of lowering: a model when there were no errors, and all diagnostics.
#[derive(Clone, Debug, Default)]
pub struct Lowered {
    /// The model, if the spec validated.
    pub model: Option<Model>,
    /// Where each model part came from.
    pub spans: SpanTable,
    /// Errors and warnings.
    pub diagnostics: Vec<Diagnostic>,
}

/// Whether `ast` is a network file: only `network` and `mcdm` blocks, no mission items.
/// `infer`, `graph` and `export` read one; `run` and `build` need a mission.
pub fn is_network_file(ast: &ast::Ast) -> bool {
    !ast.items.is_empty() && ast.items.iter().all(|i| matches!(i, Item::Network(_) | Item::Mcdm(_)))
}

/// The networks of a network file.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Networks {
    /// The `network` block (empty when the file has none).
    pub dbn: Network,
    /// The `mcdm` block, if any.
    pub mcdm: Option<Network>,
}

/// The outcome of lowering a network file.
#[derive(Clone, Debug, Default)]
pub struct LoweredNetworks {
    /// The networks, if the file validated.
    pub networks: Option<Networks>,
    /// Where each part came from.
    pub spans: SpanTable,
    /// Errors and warnings.
    pub diagnostics: Vec<Diagnostic>,
}

/// Lowers a network file (`is_network_file`): the same checks as a mission's networks,
/// less what needs the mission's items. No decision variable is required and its states
/// are free; an `mcdm` block may have no `input`; a sensor reads nothing (`reads` names a
/// task or signal, which only a mission declares).
pub fn lower_networks(ast: &ast::Ast) -> LoweredNetworks {
    let mut cx = Cx { network_file: true, ..Cx::default() };
    let names = Names { tasks: &[], signals: &[], scenarios: &[], cameras: &[] };
    let nets: Vec<&ast::NetBlock> =
        ast.items.iter().filter_map(|i| if let Item::Network(n) = i { Some(n) } else { None }).collect();
    let mcdms: Vec<&ast::NetBlock> =
        ast.items.iter().filter_map(|i| if let Item::Mcdm(n) = i { Some(n) } else { None }).collect();
    if nets.len() > 1 {
        cx.duplicate_block("network", nets[1].span, nets[0].span);
    }
    if mcdms.len() > 1 {
        cx.duplicate_block("mcdm", mcdms[1].span, mcdms[0].span);
    }
    let dbn = match nets.first() {
        Some(n) => cx.network(NetId::Dbn, n, &names, None),
        None => Some(Network::default()),
    };
    let mcdm = match (mcdms.first(), &dbn) {
        (Some(n), Some(d)) => cx.network(NetId::Mcdm, n, &names, Some(d)).map(Some),
        (Some(_), None) => None,
        (None, _) => Some(None),
    };
    let ok = !cx.diags.iter().any(Diagnostic::is_error);
    let networks = match (dbn, mcdm) {
        (Some(dbn), Some(mcdm)) if ok => Some(Networks { dbn, mcdm }),
        _ => None,
    };
    LoweredNetworks { networks, spans: cx.spans, diagnostics: cx.diags }
}

/// Lowers a parsed spec.
pub fn lower(ast: &ast::Ast) -> Lowered {
    let mut cx = Cx::default();
    let model = cx.model(ast);
    let ok = !cx.diags.iter().any(Diagnostic::is_error);
    Lowered { model: if ok { model } else { None }, spans: cx.spans, diagnostics: cx.diags }
}

/// The range of a field's value.
#[derive(Clone, Copy, Debug)]
pub(super) enum Range {
    /// > 0.
    Positive,
    /// >= 0.
    NonNegative,
    /// In [0, 100].
    Percent,
    /// An integer count in [lo, hi].
    Count(u64, u64),
    /// |x| <= bound.
    Magnitude(u64),
    /// In [0, 1).
    Tolerance,
}

impl Range {
    fn bounds(self) -> (Q, bool, Option<Q>, bool) {
        let int = |n: u64| Q::from_integer(n.into());
        match self {
            Range::Positive => (int(0), true, None, false),
            Range::NonNegative => (int(0), false, None, false),
            Range::Percent => (int(0), false, Some(int(100)), false),
            Range::Count(lo, hi) => (int(lo), false, Some(int(hi)), false),
            Range::Magnitude(m) => (-int(m), false, Some(int(m)), false),
            Range::Tolerance => (int(0), false, Some(int(1)), true),
        }
    }

    fn describe(self) -> String {
        match self {
            Range::Positive => "> 0".into(),
            Range::NonNegative => ">= 0".into(),
            Range::Percent => "in [0%, 100%]".into(),
            Range::Count(lo, hi) => format!("in [{lo}, {hi}]"),
            Range::Magnitude(m) => format!("in [-{m}, {m}]"),
            Range::Tolerance => "in [0, 1)".into(),
        }
    }
}

/// The longest `dwell`, in slices.
pub const MAX_DWELL: u64 = 10_000;
/// The longest horizon a bounded check explores.
pub const MAX_HORIZON: u64 = 10_000;
/// The most CPU cores (the scheduler keeps one load per core).
pub const MAX_CORES: u64 = 1024;
/// The largest fabric count of a device or an implementation.
pub const MAX_FABRIC: u64 = 1_000_000_000;
/// The largest `interface_limit`: at 2^17 states the slice plans take about 0.5 GB and
/// 15 s to compile and check (17 persistent binary variables); every doubling doubles both,
/// and past 2^20 compilation exhausts memory.
pub const MAX_INTERFACE_LIMIT: u64 = 1 << 17;
/// The largest magnitude of a utility, weight or `above` measure: EU sums stay far from
/// f64's range.
pub const MAX_MAGNITUDE: u64 = 1_000_000_000_000;

#[derive(Default)]
pub(super) struct Cx {
    pub(super) diags: Vec<Diagnostic>,
    pub(super) spans: SpanTable,
    /// Lowering a network file: no mission items to resolve against.
    pub(super) network_file: bool,
    /// CPT entries so far, every table expanded (bounded by `MAX_NETWORK_ENTRIES`).
    pub(super) entries: usize,
}

impl Cx {
    pub(super) fn error(
        &mut self,
        code: &'static str,
        message: impl Into<String>,
        span: Span,
        label: impl Into<String>,
    ) {
        self.diags.push(Diagnostic::error(code, message, span, label));
    }

    /// A literal as an exact rational. The engine computes in f64, so a value beyond f64's
    /// range, or non-zero and below its smallest normal number, is an error here rather
    /// than a silent infinity or zero later.
    pub(super) fn number(&mut self, n: &ast::Number) -> Option<Q> {
        let q = match parse_decimal(&n.text) {
            Ok(q) => q,
            Err(e) => {
                self.error(codes::E0100, e.to_string(), n.span, "not a usable number");
                return None;
            }
        };
        let f = super::num::to_f64(&q).abs();
        if !f.is_finite() {
            self.error(codes::E0160, format!("`{}` is beyond the range of f64", n.text), n.span, "too large");
            return None;
        }
        if !q.is_zero() && f < f64::MIN_POSITIVE {
            self.error(
                codes::E0161,
                format!("`{}` underflows f64 (non-zero values need a magnitude of at least 2.2e-308)", n.text),
                n.span,
                "too small",
            );
            return None;
        }
        Some(q)
    }

    /// Checks that `q` lies in `range`, with a located error naming the field.
    pub(super) fn in_range(&mut self, q: &Q, range: Range, what: &str, span: Span) -> bool {
        let (lo, lo_open, hi, hi_open) = range.bounds();
        let below = q < &lo || (lo_open && *q == lo);
        let above = hi.as_ref().is_some_and(|h| q > h || (hi_open && q == h));
        if below || above {
            self.error(
                codes::E0162,
                format!("{what} must be {}, found {}", range.describe(), super::num::show(q)),
                span,
                "out of range",
            );
            return false;
        }
        true
    }

    pub(super) fn whole(&mut self, n: &ast::Number, what: &str) -> Option<u64> {
        let q = self.number(n)?;
        let v = to_u64(&q);
        if v.is_none() {
            self.error(
                codes::E0101,
                format!("{what} must be a whole number >= 0, found {}", n.text),
                n.span,
                "expected a whole number",
            );
        }
        v
    }

    /// `hysteresis P` (a probability) and `dwell N` (1 to `MAX_DWELL` slices), as declared
    /// in the network or in a scenario.
    pub(super) fn hold(&mut self, margin: Option<&ast::Number>, dwell: Option<&ast::Number>) -> Hold {
        let margin = margin.and_then(|n| {
            let q = self.number(n)?;
            self.in_range(&q, Range::Count(0, 1), "`hysteresis` (a lead in posterior)", n.span).then_some(q)
        });
        let dwell = dwell.and_then(|n| {
            let d = self.whole(n, "`dwell`")?;
            self.in_range(&Q::from_integer(d.into()), Range::Count(1, MAX_DWELL), "`dwell` (slices)", n.span)
                .then_some(d as u32)
        });
        Hold { margin, dwell }
    }

    fn model(&mut self, ast: &ast::Ast) -> Option<Model> {
        let Items {
            mission,
            platform,
            core,
            signals,
            tasks: task_items,
            cameras: camera_items,
            regions: region_items,
            scenarios: scenario_items,
            nets,
            mcdms,
            telemetry,
        } = self.items(ast);
        let mission = match mission {
            Some(b) => self.mission(b),
            None => self.missing("the spec has no `mission` header", "expected `mission NAME { slice .. horizon .. }`"),
        };
        let platform = match platform {
            Some(b) => self.platform(b),
            None => self.missing("the spec has no `platform` block", "expected `platform NAME { lut .. }`"),
        };
        let decision_core = match core {
            Some(b) => {
                self.spans.0.insert(Site::DecisionCore, b.span);
                self.implementation(b, FABRIC_FIELDS, "decision_core")
            }
            None => Implementation::default(),
        };
        let regions = self.regions(&region_items);
        let tasks = self.tasks(&task_items, &regions);
        let platform = platform.map(|p| Platform { regions, ..p });
        if let Some(p) = &platform {
            self.check_regions(p, &task_items, &tasks);
        }
        let signals_list = signals;
        let cameras = self.cameras(&camera_items, mission.as_ref());
        let scenarios = self.scenarios(&scenario_items, &task_items, &cameras);
        if nets.len() > 1 {
            self.duplicate_block("network", nets[1].span, nets[0].span);
        }
        if mcdms.len() > 1 {
            self.duplicate_block("mcdm", mcdms[1].span, mcdms[0].span);
        }
        let names = Names { tasks: &tasks, signals: &signals_list, scenarios: &scenarios, cameras: &cameras };
        let dbn = match nets.first() {
            Some(n) => self.network(NetId::Dbn, n, &names, None),
            None => self.missing("the spec has no `network` block", "expected `network { .. }`"),
        };
        let mcdm = match (mcdms.first(), &dbn) {
            (Some(n), Some(d)) => self.network(NetId::Mcdm, n, &names, Some(d)),
            _ => None,
        };
        if !mcdms.is_empty() && mcdm.is_none() {
            return None;
        }
        self.unread_fields(&task_items, core, mcdm.as_ref());
        let (mut dbn, mut mcdm) = (dbn?, mcdm);
        let telemetry = self.telemetry(&telemetry, &dbn, &tasks);
        self.check_commands(&scenario_items, &scenarios, !telemetry.is_empty());
        if let Some(tol) = mission.as_ref().and_then(|m: &Mission| m.tolerance.clone()) {
            self.renormalise(NetId::Dbn, &mut dbn, &tol);
            if let Some(m) = &mut mcdm {
                self.renormalise(NetId::Mcdm, m, &tol);
            }
        }
        Some(Model {
            mission: mission?,
            platform: platform?,
            decision_core,
            decision_core_source: CoreSource::Spec,
            signals: signals_list,
            cameras,
            tasks,
            scenarios,
            dbn,
            mcdm,
            telemetry,
        })
    }

    /// A required block the spec lacks (`E0102`, at the file's start).
    fn missing<T>(&mut self, message: &str, label: &str) -> Option<T> {
        self.error(codes::E0102, message, Span::new(0, 0), label);
        None
    }

    /// The spec's items by kind: the single blocks (each reported when given twice), the
    /// signals (once each) and the lists.
    fn items<'a>(&mut self, ast: &'a ast::Ast) -> Items<'a> {
        let mut it = Items::default();
        let mut signal_spans: Vec<Span> = Vec::new();
        let mut signal_index: std::collections::HashMap<&str, usize> = std::collections::HashMap::new();
        for item in &ast.items {
            let span = item.span();
            match item {
                Item::Mission(b) => self.once(&mut it.mission, b, span, "mission"),
                Item::Platform(b) => self.once(&mut it.platform, b, span, "platform"),
                Item::DecisionCore(b) => self.once(&mut it.core, b, span, "decision_core"),
                Item::Signal(s) => {
                    if let Some(&k) = signal_index.get(s.name.name.as_str()) {
                        self.duplicate("signal", &s.name, signal_spans[k]);
                    } else {
                        signal_index.insert(s.name.name.as_str(), it.signals.len());
                        it.signals.push(Signal {
                            name: s.name.name.clone(),
                            title: s.title.as_ref().map(|t| t.value.clone()),
                        });
                        signal_spans.push(s.name.span);
                    }
                }
                Item::Task(t) => it.tasks.push(t),
                Item::Camera(c) => it.cameras.push(c),
                Item::Region(r) => it.regions.push(r),
                Item::Scenario(s) => it.scenarios.push(s),
                Item::Network(n) => it.nets.push(n),
                Item::Mcdm(n) => it.mcdms.push(n),
                Item::Telemetry(t) => it.telemetry.push(t),
            }
        }
        it
    }

    /// Warns (`W0004`) at a figure that only a derived criterion reads when none is derived
    /// from it: `energy` without `from energy`, `period` without `from headroom`. One warning
    /// per field name, at its first use, counting the others.
    fn unread_fields(&mut self, tasks: &[&ast::Task], core: Option<&ast::Block>, mcdm: Option<&Network>) {
        let derived_from = |k: FigureKind| {
            mcdm.is_some_and(|m| m.vars.iter().any(|v| v.derived.as_ref().is_some_and(|d| d.figure == k)))
        };
        for (key, figure) in
            [("energy", FigureKind::Energy), ("load_energy", FigureKind::Energy), ("period", FigureKind::Headroom)]
        {
            if derived_from(figure) {
                continue;
            }
            let blocks = tasks.iter().flat_map(|t| [t.sw.as_ref(), t.hw.as_ref()]).flatten().chain(core);
            let in_blocks = blocks.flat_map(|b| b.fields.iter());
            let uses: Vec<Span> = tasks
                .iter()
                .flat_map(|t| t.fields.iter())
                .chain(in_blocks)
                .filter(|f| f.key.name == key)
                .map(|f| f.span)
                .collect();
            let Some(&first) = uses.iter().min_by_key(|s| s.start) else { continue };
            let mut d = Diagnostic::warning(
                codes::W0004,
                format!("`{key}` is read by nothing: no MCDM criterion is derived `from {}`", figure.name()),
                first,
                "unread",
            )
            .with_note(
                "derive a criterion or subcriterion from it (LANGUAGE.md, \"Derived criteria\"), or delete the field",
            );
            if uses.len() > 1 {
                d = d.with_note(format!("{} more `{key}` field(s) in this spec are unread too", uses.len() - 1));
            }
            self.diags.push(d);
        }
    }

    /// Divides every row that `tolerance` accepts but that does not sum to exactly 1 by
    /// its sum (exact rationals), so P(e) and the likelihood are probabilities, and notes
    /// each such row. Rows further from 1 are left for the `normalized` obligation to refute.
    fn renormalise(&mut self, net_id: NetId, net: &mut Network, tolerance: &Q) {
        use num_traits::{One, Signed, Zero};
        for (var, initial) in (0..net.vars.len()).flat_map(|v| [(v, true), (v, false)]) {
            let name = net.vars[var].name.clone();
            let cpt = if initial { &mut net.initial[var] } else { &mut net.cpt[var] };
            let Some(cpt) = cpt else { continue };
            for (r, row) in cpt.rows.iter_mut().enumerate() {
                let sum: Q = row.probs.iter().sum();
                if sum.is_one() || sum.is_zero() || (&sum - Q::one()).abs() > *tolerance {
                    continue;
                }
                row.probs.iter_mut().for_each(|p| *p = &*p / &sum);
                let key = CptKey { net: net_id, var, initial };
                let span = self.spans.0.get(&Site::Row(key, r)).copied().unwrap_or_default();
                let what = if initial { format!("initial `{name}`") } else { format!("`{name}`") };
                self.diags.push(
                    Diagnostic::warning(
                        codes::W0002,
                        format!(
                            "this row of {what} sums to {}, within the tolerance {}: it is used renormalised \
                             (each entry divided by {})",
                            show(&sum),
                            show(tolerance),
                            show(&sum)
                        ),
                        span,
                        "renormalised",
                    )
                    .with_note("write the row to sum to 1 to use it as written"),
                );
                row.written_sum = Some(sum);
            }
        }
    }

    fn once<'a>(&mut self, slot: &mut Option<&'a ast::Block>, b: &'a ast::Block, span: Span, what: &str) {
        match slot {
            Some(prev) => {
                let prev = prev.span;
                self.duplicate_block(what, span, prev);
            }
            None => *slot = Some(b),
        }
    }

    fn duplicate_block(&mut self, what: &str, span: Span, prev: Span) {
        self.diags.push(
            Diagnostic::error(
                codes::E0103,
                format!("a second `{what}` block"),
                Span::new(span.start as usize, span.start as usize + what.len()),
                "not allowed",
            )
            .with_label(Span::new(prev.start as usize, prev.start as usize + what.len()), "the first one is here"),
        );
    }

    pub(super) fn duplicate(&mut self, what: &str, name: &ast::Ident, prev: Span) {
        self.diags.push(
            Diagnostic::error(
                codes::E0104,
                format!("{what} `{}` is declared twice", name.name),
                name.span,
                "declared again here",
            )
            .with_label(prev, "first declared here"),
        );
    }

    /// Reads the fields of `b`, each allowed key once; unknown keys are errors.
    pub(super) fn fields<'a>(&mut self, b: &'a ast::Block, allowed: &[&str], what: &str) -> Vec<&'a ast::Field> {
        let mut seen: Vec<(&str, Span)> = Vec::new();
        let mut out = Vec::new();
        for f in &b.fields {
            if !allowed.contains(&f.key.name.as_str()) {
                let list = allowed.iter().map(|k| format!("`{k}`")).collect::<Vec<_>>().join(", ");
                self.diags.push(
                    Diagnostic::error(
                        codes::E0105,
                        format!("unknown field `{}` in {what}", f.key.name),
                        f.key.span,
                        "unknown field",
                    )
                    .with_note(format!("expected one of {list}")),
                );
                continue;
            }
            if let Some((_, prev)) = seen.iter().find(|(k, _)| *k == f.key.name) {
                let prev = *prev;
                self.duplicate("field", &f.key, prev);
                continue;
            }
            seen.push((&f.key.name, f.key.span));
            out.push(f);
        }
        if let Some((k, _)) = b.region.as_ref().filter(|_| !allowed.contains(&"region")) {
            let list = allowed.iter().map(|k| format!("`{k}`")).collect::<Vec<_>>().join(", ");
            self.diags.push(
                Diagnostic::error(codes::E0105, format!("unknown field `region` in {what}"), k.span, "unknown field")
                    .with_note(format!("expected one of {list}; only an `hw` block loads into a region")),
            );
        }
        out
    }

    fn require(&mut self, b: &ast::Block, got: &[&ast::Field], keys: &[&str], what: &str) -> bool {
        let mut ok = true;
        for k in keys {
            if !got.iter().any(|f| f.key.name == *k) {
                let span =
                    b.name.as_ref().map_or(Span::new(b.span.start as usize, b.span.start as usize + 1), |n| n.span);
                self.error(
                    codes::E0106,
                    format!("{what} lacks the field `{k}`"),
                    span,
                    format!("expected a `{k}` field in this block"),
                );
                ok = false;
            }
        }
        ok
    }

    /// Converts a field's value to the canonical unit of its kind.
    fn quantity(&mut self, f: &ast::Field, kind: UnitKind) -> Option<Q> {
        let v = self.number(&f.value)?;
        let unit = f.unit.as_ref().map(|u| u.name.as_str());
        let scale = match (kind, unit) {
            (UnitKind::Count, None) => Some(1.0),
            (UnitKind::Time, Some("ns")) => Some(1e-6),
            (UnitKind::Time, Some("us")) => Some(1e-3),
            (UnitKind::Time, Some("ms")) => Some(1.0),
            (UnitKind::Time, Some("s")) => Some(1e3),
            (UnitKind::Freq, Some("Hz")) => Some(1.0),
            (UnitKind::Freq, Some("kHz")) => Some(1e3),
            (UnitKind::Freq, Some("MHz")) => Some(1e6),
            (UnitKind::Freq, Some("GHz")) => Some(1e9),
            (UnitKind::Energy, Some("uJ")) => Some(1e-3),
            (UnitKind::Energy, Some("mJ")) => Some(1.0),
            (UnitKind::Energy, Some("J")) => Some(1e3),
            (UnitKind::Size, Some(u)) | (UnitKind::Rate, Some(u)) => {
                let per_second = u.ends_with("/s");
                let bytes = match u.trim_end_matches("/s") {
                    "B" => Some(1.0),
                    "kB" => Some(1e3),
                    "KiB" => Some(1024.0),
                    "MB" => Some(1e6),
                    "MiB" => Some(1_048_576.0),
                    "GB" => Some(1e9),
                    _ => None,
                };
                bytes.filter(|_| per_second == (kind == UnitKind::Rate))
            }
            _ => None,
        };
        let Some(scale) = scale else {
            let span = f.unit.as_ref().map_or(f.value.span, |u| u.span);
            self.diags.push(
                Diagnostic::error(
                    codes::E0107,
                    format!("`{}` needs {}", f.key.name, kind.expected()),
                    span,
                    "wrong or missing unit",
                )
                .with_note(format!("expected {}", kind.expected())),
            );
            return None;
        };
        // The scales are powers of ten or of two, exact in `{:e}`; build them exactly.
        let factor = parse_decimal(&format!("{scale:e}")).ok()?;
        Some(v * factor)
    }

    /// A task or decision-core figure (latency, energy): >= 0 (zero is instant or free).
    fn figure_q(&mut self, f: &ast::Field, kind: UnitKind) -> Option<Figure<Q>> {
        Some(Figure { value: self.ranged(f, kind, Range::NonNegative)?, assumed: f.assumed })
    }

    fn no_assumed(&mut self, f: &ast::Field) {
        if f.assumed {
            self.error(
                codes::E0108,
                format!("`{}` cannot be marked `assumed`", f.key.name),
                f.span,
                "only task and decision-core figures can be assumed",
            );
        }
    }

    fn mission(&mut self, b: &ast::Block) -> Option<Mission> {
        self.spans.0.insert(Site::Mission, b.span);
        let got = self.fields(b, MISSION_FIELDS, "mission");
        let ok = self.require(b, &got, &["slice", "horizon"], "mission");
        let mut m = Mission {
            name: b.name.as_ref()?.name.clone(),
            slice_ms: Q::default(),
            horizon: 0,
            tolerance: None,
            interface_limit: None,
        };
        for f in got {
            self.no_assumed(f);
            match f.key.name.as_str() {
                "slice" => m.slice_ms = self.ranged(f, UnitKind::Time, Range::Positive)?,
                "horizon" => m.horizon = self.ranged_count(f, Range::Count(1, MAX_HORIZON))? as u32,
                "tolerance" => m.tolerance = Some(self.ranged(f, UnitKind::Count, Range::Tolerance)?),
                _ => m.interface_limit = Some(self.ranged_count(f, Range::Count(1, MAX_INTERFACE_LIMIT))?),
            }
        }
        ok.then_some(m)
    }

    /// A quantity in its unit, within `range`.
    fn ranged(&mut self, f: &ast::Field, kind: UnitKind, range: Range) -> Option<Q> {
        let q = self.quantity(f, kind)?;
        let what = format!("`{}`", f.key.name);
        self.in_range(&q, range, &what, f.value.span).then_some(q)
    }

    /// A plain count within `range`.
    fn ranged_count(&mut self, f: &ast::Field, range: Range) -> Option<u64> {
        let n = self.count_field(f)?;
        let what = format!("`{}`", f.key.name);
        self.in_range(&Q::from_integer(n.into()), range, &what, f.value.span).then_some(n)
    }

    fn count_field(&mut self, f: &ast::Field) -> Option<u64> {
        if let Some(u) = &f.unit {
            self.error(codes::E0107, format!("`{}` is a plain count", f.key.name), u.span, "unexpected unit");
            return None;
        }
        self.whole(&f.value, &format!("`{}`", f.key.name))
    }

    fn platform(&mut self, b: &ast::Block) -> Option<Platform> {
        self.spans.0.insert(Site::Platform, b.span);
        let got = self.fields(b, PLATFORM_FIELDS, "platform");
        let ok = self.require(b, &got, PLATFORM_REQUIRED, "platform");
        let mut p = Platform {
            name: b.name.as_ref()?.name.clone(),
            capacity: Resources::default(),
            cpu_cores: 0,
            clock_hz: Q::default(),
            deadline_ms: Q::default(),
            config_port_bps: None,
            regions: Vec::new(),
        };
        let mut good = ok;
        for f in got {
            self.no_assumed(f);
            let v = match f.key.name.as_str() {
                "clock" => self.ranged(f, UnitKind::Freq, Range::Positive).map(|q| p.clock_hz = q),
                "deadline" => self.ranged(f, UnitKind::Time, Range::Positive).map(|q| p.deadline_ms = q),
                "config_port" => self.ranged(f, UnitKind::Rate, Range::Positive).map(|q| p.config_port_bps = Some(q)),
                "cpu_cores" => self.ranged_count(f, Range::Count(1, MAX_CORES)).map(|n| p.cpu_cores = n as u32),
                key => self.ranged_count(f, Range::Count(0, MAX_FABRIC)).map(|n| match key {
                    "lut" => p.capacity.lut = n,
                    "ff" => p.capacity.ff = n,
                    "dsp" => p.capacity.dsp = n,
                    _ => p.capacity.bram18 = n,
                }),
            };
            good &= v.is_some();
        }
        good.then_some(p)
    }

    /// A fabric field (`lut 13%`, `bram18 79`): a count or a share of the device.
    pub(super) fn fabric_amount(&mut self, f: &ast::Field) -> Option<Figure<Amount>> {
        let v = self.number(&f.value)?;
        let what = format!("`{}`", f.key.name);
        let amount = match f.unit.as_ref().map(|u| u.name.as_str()) {
            Some("%") if self.in_range(&v, Range::Percent, &what, f.value.span) => Amount::Percent(v),
            None if self.in_range(&v, Range::Count(0, MAX_FABRIC), &what, f.value.span) => Amount::Count(v),
            Some("%") | None => return None,
            Some(_) => {
                self.error(
                    codes::E0107,
                    format!("`{}` is a count or a percentage", f.key.name),
                    f.span,
                    "expected a count or `N%`",
                );
                return None;
            }
        };
        Some(Figure { value: amount, assumed: f.assumed })
    }

    /// A task's `sw`/`hw` block or the decision core, with the fields `keys` allows.
    fn implementation(&mut self, b: &ast::Block, keys: &[&str], what: &str) -> Implementation {
        let got = self.fields(b, keys, what);
        let mut imp = Implementation::default();
        for f in got {
            match f.key.name.as_str() {
                "latency" => imp.latency_ms = self.figure_q(f, UnitKind::Time),
                "energy" => imp.energy_mj = self.figure_q(f, UnitKind::Energy),
                "load_energy" => imp.load_energy_mj = self.figure_q(f, UnitKind::Energy),
                "bitstream" => {
                    imp.bitstream_bytes = self
                        .ranged(f, UnitKind::Size, Range::Positive)
                        .map(|value| Figure { value, assumed: f.assumed });
                }
                key => {
                    let fig = self.fabric_amount(f);
                    match key {
                        "lut" => imp.fabric.lut = fig,
                        "ff" => imp.fabric.ff = fig,
                        "dsp" => imp.fabric.dsp = fig,
                        _ => imp.fabric.bram18 = fig,
                    }
                }
            }
        }
        if imp.latency_ms.is_none() && !b.fields.iter().any(|f| f.key.name == "latency") {
            let span = b.name.as_ref().map_or(b.span, |n| n.span);
            self.error(
                codes::E0106,
                format!("{what} lacks the field `latency`"),
                span,
                "expected a `latency` field in this block",
            );
        }
        imp
    }

    fn tasks(&mut self, items: &[&ast::Task], regions: &[Region]) -> Vec<Task> {
        let mut out: Vec<Task> = Vec::new();
        let mut first: std::collections::HashMap<&str, Span> = std::collections::HashMap::new();
        for t in items {
            if let Some(&prev) = first.get(t.name.name.as_str()) {
                self.duplicate("task", &t.name, prev);
                continue;
            }
            first.insert(t.name.name.as_str(), t.name.span);
            self.spans.0.insert(Site::Task(out.len()), t.name.span);
            let sw =
                t.sw.as_ref().map(|b| self.implementation(b, SW_FIELDS, &format!("the sw block of `{}`", t.name.name)));
            let hw = t.hw.as_ref().map(|b| {
                let what = format!("the hw block of `{}`", t.name.name);
                let mut imp = self.implementation(b, HW_FIELDS, &what);
                self.hw_region(&mut imp, b, regions, &what);
                imp
            });
            if sw.is_none() && hw.is_none() {
                self.error(
                    codes::E0110,
                    format!("task `{}` has neither a `sw` nor a `hw` block", t.name.name),
                    t.name.span,
                    "it cannot run anywhere",
                );
            }
            let own = ast::Block { name: None, fields: t.fields.clone(), region: None, span: t.span };
            let mut period_ms = None;
            for f in self.fields(&own, TASK_FIELDS, &format!("task `{}`", t.name.name)) {
                // "period": the only task-level field.
                period_ms =
                    self.ranged(f, UnitKind::Time, Range::Positive).map(|value| Figure { value, assumed: f.assumed });
            }
            let kind = t.kind.as_ref().and_then(|k| {
                let kind = TaskKind::from_name(&k.name);
                if kind.is_none() {
                    let list = TaskKind::ALL.iter().map(|k| format!("`{}`", k.name())).collect::<Vec<_>>().join(", ");
                    self.diags.push(
                        Diagnostic::error(
                            codes::E0117,
                            format!("unknown task kind `{}`", k.name),
                            k.span,
                            "unknown kind",
                        )
                        .with_note(format!("expected one of {list}")),
                    );
                }
                kind
            });
            out.push(Task {
                name: t.name.name.clone(),
                title: t.title.as_ref().map(|s| s.value.clone()),
                kind,
                period_ms,
                sw,
                hw,
            });
        }
        out
    }

    /// Holds the runs named in the scenario's `pin` clause to their sites: each must be a
    /// task the scenario runs, once, at a site it has an implementation for.
    fn pins(&mut self, s: &ast::Scenario, runs: &mut [TaskRun], tasks: &[&ast::Task]) {
        for p in &s.pins {
            let site = match p.site.name.as_str() {
                "hw" => super::placement::Site::Hw,
                "sw" => super::placement::Site::Sw,
                other => {
                    self.error(codes::E0163, format!("`{other}` is not a site"), p.site.span, "expected `hw` or `sw`");
                    continue;
                }
            };
            let Some(k) = tasks.iter().position(|t| t.name.name == p.task.name) else {
                self.task_ref(&p.task, tasks);
                continue;
            };
            let Some(run) = runs.iter_mut().find(|r| r.task == k) else {
                self.error(
                    codes::E0164,
                    format!("scenario `{}` does not run `{}`", s.id.name, p.task.name),
                    p.task.span,
                    "only a task in the `run` list can be pinned",
                );
                continue;
            };
            let has = match site {
                super::placement::Site::Hw => tasks[k].hw.is_some(),
                super::placement::Site::Sw => tasks[k].sw.is_some(),
            };
            if !has {
                self.error(
                    codes::E0165,
                    format!("`{}` has no {} implementation to pin it to", p.task.name, site.name().to_uppercase()),
                    p.span,
                    format!("no `{}` block in task `{}`", site.name(), p.task.name),
                );
            } else if run.pin.is_some() {
                self.error(codes::E0164, format!("`{}` is pinned twice", p.task.name), p.span, "already pinned");
            } else {
                run.pin = Some(site);
            }
        }
    }

    fn scenarios(&mut self, items: &[&ast::Scenario], tasks: &[&ast::Task], cameras: &[Camera]) -> Vec<Scenario> {
        let mut out: Vec<Scenario> = Vec::new();
        let mut emergencies: Vec<Span> = Vec::new();
        let mut first: std::collections::HashMap<&str, Span> = std::collections::HashMap::new();
        let mut by_priority: std::collections::HashMap<u64, (&str, Span)> = std::collections::HashMap::new();
        for s in items {
            if let Some(&prev) = first.get(s.id.name.as_str()) {
                self.duplicate("scenario", &s.id, prev);
                continue;
            }
            first.insert(s.id.name.as_str(), s.id.span);
            self.spans.0.insert(Site::Scenario(out.len()), s.id.span);
            let runs = self.scenario_runs(s, tasks, cameras);
            let priority = self.priority(s, &mut by_priority);
            if let Some(sp) = s.emergency {
                emergencies.push(sp);
            }
            let hold = self.scenario_hold(s, out.len());
            out.push(Scenario {
                id: s.id.name.clone(),
                title: s.title.as_ref().map(|t| t.value.clone()),
                runs,
                priority: u32::try_from(priority).unwrap_or(u32::MAX),
                emergency: s.emergency.is_some(),
                hold,
                command: s.command.as_ref().and_then(|c| self.command(c)),
            });
        }
        self.check_emergencies(items, &emergencies);
        out
    }

    /// A scenario's own `hysteresis` and `dwell`. The emergency scenario has none: the
    /// emergency is never delayed.
    fn scenario_hold(&mut self, s: &ast::Scenario, k: usize) -> Hold {
        let clauses = [s.hysteresis.as_ref(), s.dwell.as_ref()];
        if let (Some(_), Some(n)) = (s.emergency, clauses.iter().flatten().next()) {
            self.error(
                codes::E0172,
                format!("the emergency scenario `{}` cannot wait: it is flown the slice it is decided", s.id.name),
                n.span,
                "hysteresis or dwell on the emergency scenario",
            );
            return Hold::default();
        }
        if let Some(n) = clauses.iter().flatten().next() {
            self.spans.0.insert(Site::ScenarioHold(k), n.span);
        }
        self.hold(s.hysteresis.as_ref(), s.dwell.as_ref())
    }

    /// A scenario's task runs: known tasks on known cameras, each once, pinned where the
    /// scenario says, at most `MAX_RUNS`.
    fn scenario_runs(&mut self, s: &ast::Scenario, tasks: &[&ast::Task], cameras: &[Camera]) -> Vec<TaskRun> {
        let mut runs = Vec::new();
        for r in &s.runs {
            let Some(task) = self.task_ref(&r.task, tasks) else { continue };
            let camera = r.camera.as_ref().and_then(|c| self.camera(c, cameras));
            if runs.iter().any(|x: &TaskRun| x.task == task) {
                self.error(
                    codes::E0111,
                    format!("scenario `{}` runs `{}` twice", s.id.name, r.task.name),
                    r.span,
                    "already listed",
                );
            }
            runs.push(TaskRun { task, camera, pin: None });
        }
        self.pins(s, &mut runs, tasks);
        if runs.len() > MAX_RUNS {
            self.error(
                codes::E0112,
                format!("scenario `{}` runs {} tasks, the limit is {MAX_RUNS}", s.id.name, runs.len()),
                s.id.span,
                "too many tasks",
            );
        }
        runs
    }

    /// A scenario's priority (1 when missing or bad, after the error); a warning when
    /// another scenario has the same one.
    fn priority<'a>(
        &mut self,
        s: &'a ast::Scenario,
        by_priority: &mut std::collections::HashMap<u64, (&'a str, Span)>,
    ) -> u64 {
        let priority = match &s.priority {
            Some(p) => self.whole(p, "a priority").filter(|&n| n >= 1).unwrap_or_else(|| {
                self.error(
                    codes::E0113,
                    "a priority is a whole number >= 1 (1 = most urgent)",
                    p.span,
                    "expected 1, 2, ...",
                );
                1
            }),
            None => {
                self.error(
                    codes::E0106,
                    format!("scenario `{}` lacks a `priority`", s.id.name),
                    s.id.span,
                    "expected `priority N` in this block",
                );
                1
            }
        };
        if let Some(p) = &s.priority {
            match by_priority.get(&priority) {
                Some(&(other, at)) => self.diags.push(
                    Diagnostic::warning(
                        codes::W0003,
                        format!("scenarios `{other}` and `{}` share priority {priority}", s.id.name),
                        p.span,
                        "the same priority again",
                    )
                    .with_label(at, format!("`{other}` has it"))
                    .with_note(
                        "when their posteriors tie, the decision variable's state order decides between \
                         them; give each scenario its own priority to say which is more urgent",
                    ),
                ),
                None => {
                    by_priority.insert(priority, (s.id.name.as_str(), p.span));
                }
            }
        }
        priority
    }

    /// Exactly one scenario is the emergency landing.
    fn check_emergencies(&mut self, items: &[&ast::Scenario], emergencies: &[Span]) {
        match emergencies {
            [] if !items.is_empty() => {
                self.error(
                    codes::E0114,
                    "no scenario is marked `emergency`",
                    items[0].id.span,
                    "one scenario (Su) must be the emergency landing",
                );
            }
            [] => self.error(
                codes::E0114,
                "the spec declares no scenarios",
                Span::new(0, 0),
                "expected `scenario ID \"title\" { .. }`",
            ),
            [_] => {}
            [first, rest @ ..] => {
                for sp in rest {
                    self.diags.push(
                        Diagnostic::error(
                            codes::E0114,
                            "more than one scenario is marked `emergency`",
                            *sp,
                            "second emergency",
                        )
                        .with_label(*first, "first emergency"),
                    );
                }
            }
        }
    }

    pub(super) fn task_ref(&mut self, name: &ast::Ident, tasks: &[&ast::Task]) -> Option<usize> {
        let mut seen = Vec::new();
        for t in tasks {
            if !seen.contains(&t.name.name.as_str()) {
                seen.push(&t.name.name);
            }
        }
        let found = seen.iter().position(|t| *t == name.name);
        if found.is_none() {
            self.diags.push(unknown("task", name, &seen));
        }
        found
    }

    pub(super) fn camera(&mut self, c: &ast::Ident, cameras: &[Camera]) -> Option<CameraId> {
        let found = cameras.iter().position(|k| k.name == c.name).map(CameraId);
        if found.is_none() {
            let names: Vec<&str> = cameras.iter().map(|k| k.name.as_str()).collect();
            let mut d = unknown("camera", c, &names);
            d.code = codes::E0115;
            d = d.with_note("a camera is declared with `camera NAME { rate .. }`");
            self.diags.push(d);
        }
        found
    }

    /// The `camera` items, or the paper's pair when there are none. A rate must give a
    /// whole number of frames per slice, so every slice sees the same frames.
    fn cameras(&mut self, items: &[&ast::Camera], mission: Option<&Mission>) -> Vec<Camera> {
        let slice_ms = mission.map_or_else(|| Q::from_integer(1000.into()), |m| m.slice_ms.clone());
        if items.is_empty() {
            return Camera::paper_pair(&slice_ms);
        }
        let mut out: Vec<Camera> = Vec::new();
        let mut first: std::collections::HashMap<&str, Span> = std::collections::HashMap::new();
        for c in items {
            if let Some(&prev) = first.get(c.name.name.as_str()) {
                self.duplicate("camera", &c.name, prev);
                continue;
            }
            first.insert(c.name.name.as_str(), c.name.span);
            let what = format!("camera `{}`", c.name.name);
            let got = self.fields(&c.fields, CAMERA_FIELDS, &what);
            let block = ast::Block { name: Some(c.name.clone()), ..c.fields.clone() };
            // A camera in error is still declared (no model is built), so the runs that
            // name it are not reported as unknown too.
            let (mut rate_hz, mut frames_per_slice) = (Q::zero(), 1);
            if self.require(&block, &got, &["rate"], &what)
                && let Some(rate) = self.ranged(got[0], UnitKind::Freq, Range::Positive)
            {
                match super::frames_per_slice(&rate, &slice_ms) {
                    Some(n) => frames_per_slice = n,
                    None => self.error(
                        codes::E0116,
                        format!(
                            "{what}: {} Hz over a slice of {} ms is not a whole number of frames from 1 to {MAX_FRAMES_PER_SLICE}",
                            show(&rate),
                            show(&slice_ms)
                        ),
                        got[0].span,
                        "every slice must see the same whole number of frames",
                    ),
                }
                rate_hz = rate;
            }
            out.push(Camera {
                name: c.name.name.clone(),
                title: c.title.as_ref().map(|s| s.value.clone()),
                rate_hz,
                frames_per_slice,
            });
        }
        out
    }
}

/// Most tasks one scenario may run (2^n placement alternatives).
pub const MAX_RUNS: usize = 8;

/// Names the network lowering resolves against.
pub(super) struct Names<'a> {
    pub(super) tasks: &'a [Task],
    pub(super) signals: &'a [Signal],
    pub(super) scenarios: &'a [Scenario],
    pub(super) cameras: &'a [Camera],
}

/// "unknown X `y`" with the closest candidates.
pub(super) fn unknown(what: &str, name: &ast::Ident, candidates: &[&str]) -> Diagnostic {
    let mut d = Diagnostic::error(
        codes::E0120,
        format!("unknown {what} `{}`", name.name),
        name.span,
        format!("no {what} of this name"),
    );
    if let Some(best) = closest(&name.name, candidates) {
        d = d.with_note(format!("did you mean `{best}`?"));
    } else if !candidates.is_empty() && candidates.len() <= 12 {
        let list = candidates.iter().map(|c| format!("`{c}`")).collect::<Vec<_>>().join(", ");
        d = d.with_note(format!("expected one of {list}"));
    }
    d
}

/// A spec's items sorted by kind (`Cx::items`).
#[derive(Default)]
struct Items<'a> {
    mission: Option<&'a ast::Block>,
    platform: Option<&'a ast::Block>,
    core: Option<&'a ast::Block>,
    signals: Vec<Signal>,
    tasks: Vec<&'a ast::Task>,
    cameras: Vec<&'a ast::Camera>,
    regions: Vec<&'a ast::Region>,
    scenarios: Vec<&'a ast::Scenario>,
    nets: Vec<&'a ast::NetBlock>,
    mcdms: Vec<&'a ast::NetBlock>,
    telemetry: Vec<&'a ast::Telemetry>,
}

fn closest<'a>(name: &str, candidates: &[&'a str]) -> Option<&'a str> {
    candidates
        .iter()
        .map(|c| (edit_distance(name, c), *c))
        .filter(|(d, c)| *d <= 2.max(c.len() / 4) && *d > 0)
        .min()
        .map(|(_, c)| c)
}

fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut cur = vec![i + 1];
        for (j, cb) in b.iter().enumerate() {
            let sub = prev[j] + usize::from(ca != *cb);
            cur.push(sub.min(prev[j + 1] + 1).min(cur[j] + 1));
        }
        prev = cur;
    }
    prev[b.len()]
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum UnitKind {
    Count,
    Time,
    Freq,
    Energy,
    /// Bytes.
    Size,
    /// Bytes per second.
    Rate,
}

impl UnitKind {
    fn expected(self) -> &'static str {
        match self {
            UnitKind::Count => "a plain number",
            UnitKind::Time => "a time unit (`ns`, `us`, `ms` or `s`)",
            UnitKind::Freq => "a frequency unit (`Hz`, `kHz`, `MHz` or `GHz`)",
            UnitKind::Energy => "an energy unit (`uJ`, `mJ` or `J`)",
            UnitKind::Size => "a size unit (`B`, `kB`, `KiB`, `MB`, `MiB` or `GB`)",
            UnitKind::Rate => "a rate unit (`B/s`, `kB/s`, `KiB/s`, `MB/s`, `MiB/s` or `GB/s`)",
        }
    }
}
