//! The `.mission` grammar (see spec/LANGUAGE.md), built from nom parsers over `lex`.
//!
//! `parse` never panics and never fails: a top-level item that does not parse is
//! reported and skipped to the next line that starts with an item keyword.

use super::ast::*;
use super::codes;
use super::diag::Diagnostic;
use super::lex::*;
use super::span::Span;
use nom::Input;

/// Largest spec file accepted, in bytes.
pub const MAX_FILE: usize = 4 << 20;

/// Keywords that start a top-level item; recovery resynchronises on them.
pub const ITEM_KEYWORDS: &[&str] =
    &["mission", "platform", "decision_core", "signal", "camera", "task", "scenario", "network", "mcdm", "telemetry"];

/// The clauses a `scenario` block accepts (`spec/LANGUAGE.md` documents each; `tests/docs.rs`
/// checks the table lists them).
pub const SCENARIO_CLAUSES: &[&str] = &["run", "priority", "emergency", "pin", "hysteresis", "dwell", "command"];

/// The clauses a variable declaration accepts after its states, in this order.
pub const VARIABLE_CLAUSES: &[&str] = &["reads", "above", "weight", "utility", "from"];

/// Keywords that start a variable declaration inside `network` or `mcdm`.
pub const VAR_KINDS: &[&str] = &["chance", "sensor", "source", "decision", "external", "subcriterion", "criterion"];

/// The result of parsing: the tree, its comments, and every diagnostic found.
#[derive(Clone, Debug, Default)]
pub struct Parsed {
    /// The items that parsed.
    pub ast: Ast,
    /// All comments, for the formatter.
    pub comments: Vec<Comment>,
    /// Syntax errors (one per item that failed, at most).
    pub diagnostics: Vec<Diagnostic>,
}

/// Parses a whole spec.
pub fn parse(src: &str) -> Parsed {
    let mut out = Parsed::default();
    if src.len() > MAX_FILE {
        out.diagnostics.push(Diagnostic::error(
            codes::E0002,
            format!("spec is {} bytes, the limit is {MAX_FILE}", src.len()),
            Span::new(0, 0),
            "file too large",
        ));
        return out;
    }
    let (comments, unterminated) = scan_comments(src);
    out.comments = comments;
    if let Some(sp) = unterminated {
        out.diagnostics.push(Diagnostic::error(
            codes::E0001,
            "unterminated block comment",
            sp,
            "expected `*/` after this",
        ));
        return out;
    }
    let mut i = In::new(src);
    loop {
        i = skip(i);
        if i.fragment().is_empty() {
            break;
        }
        let mut inner = Vec::new();
        let res = item(i, &mut inner);
        out.diagnostics.extend(inner.iter().map(|e| syntax_error(src, e)));
        match res {
            Ok((rest, it)) => {
                out.ast.items.push(it);
                i = rest;
            }
            Err(nom::Err::Error(e) | nom::Err::Failure(e)) => {
                out.diagnostics.push(syntax_error(src, &e));
                match resync(src, e.offset.max(i.location_offset() + 1)) {
                    Some(at) => i = In::new(src).take_from(at),
                    None => break,
                }
            }
            Err(nom::Err::Incomplete(_)) => break,
        }
    }
    out
}

/// Builds the "expected ..., found ..." diagnostic.
fn syntax_error(src: &str, e: &PErr) -> Diagnostic {
    let (found, len) = describe_at(src, e.offset);
    let expected = join_alternatives(&e.expected);
    let (message, label) = match &e.message {
        Some(m) => (m.clone(), "limit exceeded here".to_string()),
        None => (format!("expected {expected}, found {found}"), format!("expected {expected}")),
    };
    Diagnostic::error(codes::E0001, message, Span::new(e.offset, e.offset + len), label)
}

fn join_alternatives(xs: &[&str]) -> String {
    match xs {
        [] => "something else".into(),
        [x] => (*x).into(),
        [init @ .., last] => format!("{} or {last}", init.join(", ")),
    }
}

/// The offset of the next line at or after `from` that starts with an item keyword.
fn resync(src: &str, mut from: usize) -> Option<usize> {
    while from < src.len() && !src.is_char_boundary(from) {
        from += 1;
    }
    let mut pos = src[..from.min(src.len())].rfind('\n').map_or(0, |k| k + 1);
    while pos < src.len() {
        let line_end = src[pos..].find('\n').map_or(src.len(), |k| pos + k);
        let line = &src[pos..line_end];
        // Items start at column 1; indented lines belong to a block.
        let start = pos;
        if start >= from
            && !line.starts_with(char::is_whitespace)
            && ITEM_KEYWORDS.iter().any(|k| peek_kw(In::new(src).take_from(start), k))
        {
            return Some(start);
        }
        pos = line_end + 1;
    }
    None
}

fn item<'a>(i: In<'a>, errors: &mut Vec<PErr>) -> PResult<'a, Item> {
    let i = skip(i);
    let start = i.location_offset();
    if peek_kw(i, "mission") || peek_kw(i, "platform") {
        let is_mission = peek_kw(i, "mission");
        let (i, _) = ident(i)?;
        let (i, name) = cut(ident(i))?;
        let (i, mut block) = cut(fields_block(i))?;
        block.name = Some(name);
        block.span = Span::new(start, block.span.end as usize);
        return Ok((i, if is_mission { Item::Mission(block) } else { Item::Platform(block) }));
    }
    if peek_kw(i, "decision_core") {
        let (i, _) = ident(i)?;
        let (i, mut block) = cut(fields_block(i))?;
        block.span = Span::new(start, block.span.end as usize);
        return Ok((i, Item::DecisionCore(block)));
    }
    if peek_kw(i, "signal") {
        let (i, _) = ident(i)?;
        let (i, name) = cut(ident(i))?;
        let (i, title) = opt_string(i)?;
        let span = Span::new(start, end_of(i));
        return Ok((i, Item::Signal(Signal { name, title, span })));
    }
    if peek_kw(i, "camera") {
        let (i, _) = ident(i)?;
        let (i, name) = cut(ident(i))?;
        let (i, title) = opt_string(i)?;
        let (i, fields) = cut(fields_block(i))?;
        let span = Span::new(start, end_of(i));
        return Ok((i, Item::Camera(Camera { name, title, fields, span })));
    }
    if peek_kw(i, "region") {
        let (i, _) = ident(i)?;
        let (i, name) = cut(ident(i))?;
        let (i, title) = opt_string(i)?;
        let (i, fields) = cut(fields_block(i))?;
        let span = Span::new(start, end_of(i));
        return Ok((i, Item::Region(Region { name, title, fields, span })));
    }
    if peek_kw(i, "task") {
        return task(i);
    }
    if peek_kw(i, "scenario") {
        return scenario(i);
    }
    if peek_kw(i, "network") || peek_kw(i, "mcdm") {
        let is_net = peek_kw(i, "network");
        let (i, _) = ident(i)?;
        let (i, block) = cut(net_block(i, start, errors))?;
        return Ok((i, if is_net { Item::Network(block) } else { Item::Mcdm(block) }));
    }
    if peek_kw(i, "telemetry") {
        return telemetry(i);
    }
    Err(nom::Err::Error(PErr { offset: start, expected: ITEM_EXPECTED.to_vec(), message: None }))
}

const ITEM_EXPECTED: &[&str] = &[
    "`mission`",
    "`platform`",
    "`decision_core`",
    "`signal`",
    "`camera`",
    "`region`",
    "`task`",
    "`scenario`",
    "`network`",
    "`mcdm`",
    "`telemetry`",
];

/// End offset of everything consumed so far (trailing trivia excluded).
fn end_of(i: In<'_>) -> usize {
    i.location_offset()
}

fn opt_string(i: In<'_>) -> PResult<'_, Option<Str>> {
    if peek_sym(i, '"') {
        let (i, s) = cut(string(i))?;
        Ok((i, Some(s)))
    } else {
        Ok((i, None))
    }
}

/// `{ field* }`
fn fields_block(i: In<'_>) -> PResult<'_, Block> {
    let (mut i, open) = sym('{', "`{`")(i)?;
    let (mut fields, mut region) = (Vec::new(), None);
    loop {
        if peek_sym(i, '}') {
            let (rest, close) = sym('}', "`}`")(i)?;
            return Ok((rest, Block { name: None, fields, region, span: open.to(close) }));
        }
        let (rest, key) = ident(i).map_err(|_| expect_err(i, &["a field name", "`}`"]))?;
        // `region NAME` names a region; every other field takes a number.
        if key.name == "region" && region.is_none() && ident(rest).is_ok() {
            let (rest, name) = ident(rest)?;
            region = Some((key, name));
            i = rest;
            continue;
        }
        let (rest, f) = field_value(rest, key)?;
        fields.push(f);
        i = rest;
    }
}

/// The rest of a field after its name: `value [unit] [assumed]`.
fn field_value(i: In<'_>, key: Ident) -> PResult<'_, Field> {
    let (rest, value) = cut(number(i))?;
    let (rest, unit) = unit(rest)?;
    let (rest, assumed) = match kw("assumed", "`assumed`")(rest) {
        Ok((r, _)) => (r, true),
        Err(_) => (rest, false),
    };
    let span = Span::new(key.span.start as usize, end_of(rest));
    Ok((rest, Field { key, value, unit, assumed, span }))
}

fn expect_err(i: In<'_>, what: &[&'static str]) -> nom::Err<PErr> {
    nom::Err::Failure(PErr { offset: skip(i).location_offset(), expected: what.to_vec(), message: None })
}

fn task(i: In<'_>) -> PResult<'_, Item> {
    let start = skip(i).location_offset();
    let (i, _) = ident(i)?;
    let (i, name) = cut(ident(i))?;
    let (i, title) = opt_string(i)?;
    let (mut i, _) = cut(sym('{', "`{`")(i))?;
    let (mut sw, mut hw, mut fields, mut kind) = (None, None, Vec::new(), None);
    loop {
        if peek_sym(i, '}') {
            let (rest, _) = sym('}', "`}`")(i)?;
            let span = Span::new(start, end_of(rest));
            return Ok((rest, Item::Task(Task { name, title, kind, fields, sw, hw, span })));
        }
        if peek_kw(i, "kind") {
            let (rest, key) = ident(i)?;
            let (rest, k) = cut(ident(rest))?;
            if kind.is_some() {
                return Err(nom::Err::Failure(PErr {
                    offset: key.span.start as usize,
                    expected: vec!["`}`"],
                    message: Some(format!("task `{}` has two `kind` clauses", name.name)),
                }));
            }
            kind = Some(k);
            i = rest;
            continue;
        }
        let is_sw = peek_kw(i, "sw");
        if !is_sw && !peek_kw(i, "hw") {
            // A task-level field (`period`); lowering says which names it knows.
            let (rest, key) = ident(i).map_err(|_| expect_err(i, &["`sw`", "`hw`", "a field name", "`}`"]))?;
            let (rest, f) = field_value(rest, key)?;
            fields.push(f);
            i = rest;
            continue;
        }
        let (rest, key) = ident(i)?;
        let (rest, mut block) = cut(fields_block(rest))?;
        block.span = key.span.to(block.span);
        block.name = Some(key);
        // A repeated `sw`/`hw` block is kept so that lowering can report it.
        let slot = if is_sw { &mut sw } else { &mut hw };
        if slot.is_some() {
            return Err(nom::Err::Failure(PErr {
                offset: block.span.start as usize,
                expected: vec!["`}`"],
                message: Some(format!("task `{}` has two `{}` blocks", name.name, if is_sw { "sw" } else { "hw" })),
            }));
        }
        *slot = Some(block);
        i = rest;
    }
}

fn scenario(i: In<'_>) -> PResult<'_, Item> {
    let start = skip(i).location_offset();
    let (i, _) = ident(i)?;
    let (i, id) = cut(ident(i))?;
    let (i, title) = opt_string(i)?;
    let (mut i, _) = cut(sym('{', "`{`")(i))?;
    let mut sc = Scenario {
        id,
        title,
        runs: Vec::new(),
        priority: None,
        emergency: None,
        pins: Vec::new(),
        hysteresis: None,
        dwell: None,
        command: None,
        span: Span::default(),
    };
    loop {
        if peek_sym(i, '}') {
            let (rest, _) = sym('}', "`}`")(i)?;
            sc.span = Span::new(start, end_of(rest));
            return Ok((rest, Item::Scenario(sc)));
        }
        let clause = SCENARIO_CLAUSES.iter().copied().find(|k| peek_kw(i, k));
        if clause == Some("run") {
            let (mut rest, _) = ident(i)?;
            loop {
                let (r, run) = cut(run_ref(rest))?;
                sc.runs.push(run);
                rest = r;
                match sym(',', "`,`")(rest) {
                    Ok((r, _)) => rest = r,
                    Err(_) => break,
                }
            }
            i = rest;
        } else if clause == Some("priority") {
            let (rest, _) = ident(i)?;
            let (rest, n) = cut(number(rest))?;
            sc.priority = Some(n);
            i = rest;
        } else if clause == Some("emergency") {
            let (rest, id) = ident(i)?;
            sc.emergency = Some(id.span);
            i = rest;
        } else if let Some(k @ ("hysteresis" | "dwell")) = clause {
            let (rest, _) = ident(i)?;
            let (rest, n) = cut(number(rest))?;
            *(if k == "dwell" { &mut sc.dwell } else { &mut sc.hysteresis }) = Some(n);
            i = rest;
        } else if clause == Some("pin") {
            let (mut rest, _) = ident(i)?;
            loop {
                let (r, task) = cut(ident(rest))?;
                let (r, _) = cut(sym('=', "`=`")(r))?;
                let (r, site) = cut(ident(r))?;
                let span = task.span.to(site.span);
                sc.pins.push(Pin { task, site, span });
                rest = r;
                match sym(',', "`,`")(rest) {
                    Ok((r, _)) => rest = r,
                    Err(_) => break,
                }
            }
            i = rest;
        } else if clause == Some("command") {
            let (rest, c) = command(i)?;
            sc.command = Some(c);
            i = rest;
        } else {
            return Err(expect_err(
                i,
                &["`run`", "`priority`", "`emergency`", "`pin`", "`hysteresis`", "`dwell`", "`command`", "`}`"],
            ));
        }
    }
}

/// `command ACTION [NAME|NUMBER]`; lowering says which actions it knows.
fn command(i: In<'_>) -> PResult<'_, CommandClause> {
    let (i, key) = ident(i)?;
    let (i, action) = cut(ident(i)
        .map_err(|_| expect_err(i, &["a command (`land`, `return_to_launch`, `loiter`, `hold`, `mode`, `none`)"])))?;
    let (i, mode) = if action.name != "mode" {
        (i, None)
    } else if let Ok((r, n)) = number(i) {
        (r, Some(ModeArg::Number(n)))
    } else {
        let (r, n) = ident(i).map_err(|_| expect_err(i, &["a mode name", "a custom mode number"]))?;
        (r, Some(ModeArg::Name(n)))
    };
    let span = Span::new(key.span.start as usize, end_of(i));
    Ok((i, CommandClause { action, mode, span }))
}

/// `telemetry { rule* }`, a rule being `VAR STATE when CONDITION [else STATE]` or
/// `measure TASK named "NAME"`.
fn telemetry(i: In<'_>) -> PResult<'_, Item> {
    let start = skip(i).location_offset();
    let (i, _) = ident(i)?;
    let (mut i, _) = cut(sym('{', "`{`")(i))?;
    let mut rules = Vec::new();
    loop {
        if peek_sym(i, '}') {
            let (rest, _) = sym('}', "`}`")(i)?;
            return Ok((rest, Item::Telemetry(Telemetry { rules, span: Span::new(start, end_of(rest)) })));
        }
        let (rest, first) = ident(i).map_err(|_| expect_err(i, &["a sensor or source", "`measure`", "`}`"]))?;
        if first.name == "measure" {
            let (rest, task) = cut(ident(rest))?;
            let (rest, _) = cut(kw("named", "`named`")(rest))?;
            let (rest, name) = cut(string(rest))?;
            let span = Span::new(first.span.start as usize, end_of(rest));
            rules.push(TelemetryRule::Measure { task, name, span });
            i = rest;
            continue;
        }
        let (rest, state) = cut(ident(rest).map_err(|_| expect_err(rest, &["a state"])))?;
        let (rest, _) = cut(kw("when", "`when`")(rest))?;
        let (rest, condition) = cut(condition(rest))?;
        let (rest, otherwise) = match kw("else", "`else`")(rest) {
            Ok((r, _)) => {
                let (r, s) = cut(ident(r).map_err(|_| expect_err(r, &["a state"])))?;
                (r, Some(s))
            }
            Err(_) => (rest, None),
        };
        let span = Span::new(first.span.start as usize, end_of(rest));
        rules.push(TelemetryRule::State { var: first, state, condition, otherwise, span });
        i = rest;
    }
}

/// `heartbeat missing N`, `MESSAGE unhealthy [{BIT, ...}]` or `MESSAGE.FIELD below|above X`.
fn condition(i: In<'_>) -> PResult<'_, Condition> {
    let (i, message) = ident(i).map_err(|_| expect_err(i, &["`heartbeat`", "a MAVLink message"]))?;
    let from = message.span.start as usize;
    if message.name == "heartbeat" && peek_kw(i, "missing") {
        let (i, _) = ident(i)?;
        let (i, slices) = cut(number(i))?;
        return Ok((i, Condition::HeartbeatMissing { slices, span: Span::new(from, end_of(i)) }));
    }
    if peek_kw(i, "unhealthy") {
        let (mut i, _) = ident(i)?;
        let mut bits = Vec::new();
        if peek_sym(i, '{') {
            let (mut r, _) = sym('{', "`{`")(i)?;
            loop {
                let (rr, bit) = cut(ident(r).map_err(|_| expect_err(r, &["a sensor bit"])))?;
                bits.push(bit);
                match sym(',', "`,`")(rr) {
                    Ok((rr, _)) => r = rr,
                    Err(_) => {
                        let (rr, _) = cut(sym('}', "`,` or `}`")(rr))?;
                        i = rr;
                        break;
                    }
                }
            }
        }
        return Ok((i, Condition::Unhealthy { message, bits, span: Span::new(from, end_of(i)) }));
    }
    let (i, _) = sym('.', "`.`")(i).map_err(|_| expect_err(i, &["`.FIELD`", "`unhealthy`", "`missing`"]))?;
    let (i, field) = cut(ident(i))?;
    let above = peek_kw(i, "above");
    let (i, _) = if above { kw("above", "`above`")(i) } else { cut(kw("below", "`below` or `above`")(i)) }?;
    let (i, value) = cut(number(i))?;
    Ok((i, Condition::Compare { message, field, above, value, span: Span::new(from, end_of(i)) }))
}

/// `task` or `task(camera)`
fn run_ref(i: In<'_>) -> PResult<'_, Run> {
    let (i, task) = ident(i)?;
    if peek_sym(i, '(') {
        let (i, _) = sym('(', "`(`")(i)?;
        let (i, cam) = cut(ident(i))?;
        let (i, _) = cut(sym(')', "`)`")(i))?;
        let span = Span::new(task.span.start as usize, end_of(i));
        Ok((i, Run { task, camera: Some(cam), span }))
    } else {
        let span = task.span;
        Ok((i, Run { task, camera: None, span }))
    }
}

/// A `network`/`mcdm` body. A declaration that fails to parse is recorded in `errors` and
/// skipped up to the next line indented no deeper than it, so one run reports them all.
fn net_block<'a>(i: In<'a>, start: usize, errors: &mut Vec<PErr>) -> PResult<'a, NetBlock> {
    let (mut i, _) = sym('{', "`{`")(i)?;
    let mut decls = Vec::new();
    loop {
        if peek_sym(i, '}') {
            let (rest, _) = sym('}', "`}`")(i)?;
            return Ok((rest, NetBlock { decls, span: Span::new(start, end_of(rest)) }));
        }
        if skip(i).fragment().is_empty() {
            return fail(skip(i), "`}`");
        }
        match decl(i) {
            Ok((rest, d)) => {
                decls.push(d);
                i = rest;
            }
            Err(nom::Err::Error(e) | nom::Err::Failure(e)) if errors.len() < MAX_ERRORS => {
                errors.push(e);
                i = skip_decl(skip(i));
            }
            Err(e) => return Err(e),
        }
    }
}

/// Errors recorded inside one block before giving up on it.
const MAX_ERRORS: usize = 64;

/// Skips to the next declaration indented no deeper than the failed one, or to the end of
/// the enclosing block.
fn skip_decl(i: In<'_>) -> In<'_> {
    let full = *i.fragment();
    let col = i.get_column() - 1;
    let mut pos = full.find('\n').map_or(full.len(), |k| k + 1);
    while pos < full.len() {
        let line_end = full[pos..].find('\n').map_or(full.len(), |k| pos + k);
        let line = &full[pos..line_end];
        let indent = line.len() - line.trim_start().len();
        let t = line.trim_start();
        // A declaration starts with a name; a `}` indented less closes the enclosing block.
        let starts_decl = t.starts_with(is_ident_start);
        if (starts_decl && indent <= col) || (t.starts_with('}') && indent < col) {
            return i.take_from(pos);
        }
        pos = line_end + 1;
    }
    i.take_from(full.len())
}

fn decl(i: In<'_>) -> PResult<'_, Decl> {
    let i = skip(i);
    let start = i.location_offset();
    if VAR_KINDS.iter().any(|k| peek_kw(i, k)) {
        return var_decl(i).map(|(r, v)| (r, Decl::Var(v)));
    }
    if peek_kw(i, "failure") {
        let (i, _) = ident(i)?;
        let (i, var) = cut(ident(i))?;
        let (i, _) = cut(sym('=', "`=`")(i))?;
        let (i, state) = cut(ident(i))?;
        return Ok((i, Decl::Failure(FailureDecl { var, state, span: Span::new(start, end_of(i)) })));
    }
    if peek_kw(i, "threshold") {
        let (i, _) = ident(i)?;
        let (i, state) = cut(ident(i))?;
        let (i, _) = cut(sym('>', "`>=`")(i))?;
        let (i, _) = cut(sym('=', "`>=`")(i))?;
        let (i, at_least) = cut(number(i))?;
        let (i, immediate) = if peek_kw(i, "immediate") {
            let (i, kw) = ident(i)?;
            (i, Some(kw.span))
        } else {
            (i, None)
        };
        let span = Span::new(start, end_of(i));
        return Ok((i, Decl::Threshold(ThresholdDecl { state, at_least, immediate, span })));
    }
    if peek_kw(i, "fallback") {
        let (i, _) = ident(i)?;
        let (i, state) = cut(ident(i))?;
        return Ok((i, Decl::Fallback(state, Span::new(start, end_of(i)))));
    }
    for k in ["hysteresis", "dwell"] {
        if peek_kw(i, k) {
            let (i, _) = ident(i)?;
            let (i, n) = cut(number(i))?;
            let span = Span::new(start, end_of(i));
            return Ok((i, if k == "dwell" { Decl::Dwell(n, span) } else { Decl::Hysteresis(n, span) }));
        }
    }
    if peek_kw(i, "switches") {
        let (i, _) = ident(i)?;
        let (i, at_most) = cut(number(i))?;
        let (i, _) = cut(kw("in", "`in`")(i))?;
        let (i, window) = cut(number(i))?;
        return Ok((i, Decl::Switches(at_most, window, Span::new(start, end_of(i)))));
    }
    if peek_kw(i, "input") {
        let (i, _) = ident(i)?;
        let (i, var) = cut(ident(i))?;
        return Ok((i, Decl::Input(var, Span::new(start, end_of(i)))));
    }
    let initial = peek_kw(i, "initial");
    let i = if initial { ident(i)?.0 } else { i };
    let (i, child) = ident(i).map_err(|_| {
        let mut what: Vec<&'static str> = VAR_KINDS.iter().map(|k| kw_label(k)).collect();
        what.extend([
            "`initial`",
            "`failure`",
            "`threshold`",
            "`fallback`",
            "`hysteresis`",
            "`dwell`",
            "`input`",
            "a CPT (`VAR | PARENTS { .. }`)",
            "`}`",
        ]);
        expect_err(i, &what)
    })?;
    cpt_rest(i, start, initial, child).map(|(r, c)| (r, Decl::Cpt(c)))
}

fn kw_label(k: &str) -> &'static str {
    match k {
        "chance" => "`chance`",
        "sensor" => "`sensor`",
        "source" => "`source`",
        "decision" => "`decision`",
        "external" => "`external`",
        "subcriterion" => "`subcriterion`",
        _ => "`criterion`",
    }
}

/// Maximum number of states in one `{..}` list, enforced while parsing so a huge list fails fast.
pub const MAX_STATES: usize = 256;

fn var_decl(i: In<'_>) -> PResult<'_, VarDecl> {
    let (i, kind) = ident(i)?;
    let (i, name) = cut(ident(i))?;
    let (i, title) = opt_string(i)?;
    let (mut i, _) = cut(sym('{', "`{`")(i))?;
    let mut states = Vec::new();
    loop {
        let (r, s) = cut(ident(i))?;
        states.push(s);
        if states.len() > MAX_STATES {
            return Err(nom::Err::Failure(PErr {
                offset: name.span.start as usize,
                expected: vec![],
                message: Some(format!("variable `{}` has more than {MAX_STATES} states", name.name)),
            }));
        }
        if let Ok((r, _)) = sym(',', "`,`")(r) {
            i = r;
            continue;
        }
        let (r, _) = sym('}', "`}`")(r).map_err(|_| expect_err(r, &["`,`", "`}`"]))?;
        i = r;
        break;
    }
    let (mut i, attributes) = if peek_sym(i, '[') { cut(attribute_list(i))? } else { (i, Vec::new()) };
    let mut v = VarDecl {
        kind,
        name,
        title: title.map(Box::new),
        states,
        attributes,
        reads: None,
        above: None,
        weight: None,
        utility: Vec::new(),
        from: None,
        span: Span::default(),
    };
    let clause = |i: In<'_>, k: &str| VARIABLE_CLAUSES.contains(&k) && peek_kw(i, k);
    if clause(i, "reads") {
        let (r, _) = ident(i)?;
        let (r, run) = cut(run_ref(r))?;
        v.reads = Some(run);
        i = r;
        if clause(i, "above") {
            let (r, _) = ident(i)?;
            let (r, x) = cut(number(r))?;
            v.above = Some(x);
            i = r;
        }
    }
    if clause(i, "weight") {
        let (r, _) = ident(i)?;
        let (r, w) = cut(number(r))?;
        v.weight = Some(w);
        i = r;
    }
    if clause(i, "utility") {
        let (r, _) = ident(i)?;
        let (r, (entries, _)) = cut(braced_entries(r))?;
        v.utility = entries;
        i = r;
    }
    if clause(i, "from") {
        let (r, kw) = ident(i)?;
        let (r, figure) = cut(ident(r))?;
        let (r, (cuts, body)) = cut(braced_entries(r))?;
        v.from = Some(Box::new(FromClause { figure, cuts, span: kw.span.to(body) }));
        i = r;
    }
    v.span = Span::new(v.kind.span.start as usize, end_of(i));
    Ok((i, v))
}

/// `[KEY = "VALUE", STATE.KEY = "VALUE", ...]` (the commas are optional, as in a positional row).
fn attribute_list(i: In<'_>) -> PResult<'_, Vec<Attribute>> {
    let (mut i, _) = sym('[', "`[`")(i)?;
    let mut out = Vec::new();
    loop {
        if let Ok((r, _)) = sym(']', "`]`")(i) {
            return Ok((r, out));
        }
        let (r, first) = ident(i).map_err(|_| expect_err(i, &["an attribute key", "`]`"]))?;
        let (r, state, key) = match sym('.', "`.`")(r) {
            Ok((r, _)) => {
                let (r, key) = ident(r)?;
                (r, Some(first), key)
            }
            Err(_) => (r, None, first),
        };
        let (r, _) = sym('=', "`=`")(r).map_err(|_| expect_err(r, &["`=`", "`.` and a key"]))?;
        let (r, value) = string(r)?;
        out.push(Attribute { state, key, value });
        i = sym(',', "`,`")(r).map_or(r, |(r, _)| r);
    }
}

/// `{ name number ... }`
fn braced_entries(i: In<'_>) -> PResult<'_, (Vec<(Ident, Number)>, Span)> {
    let (mut i, open) = sym('{', "`{`")(i)?;
    let mut entries = Vec::new();
    loop {
        if peek_sym(i, '}') {
            let (r, close) = sym('}', "`}`")(i)?;
            return Ok((r, (entries, open.to(close))));
        }
        let (r, name) = ident(i).map_err(|_| expect_err(i, &["a state name", "`}`"]))?;
        let (r, p) = cut(number(r))?;
        entries.push((name, p));
        i = r;
    }
}

/// Most parents one CPT may have.
pub const MAX_PARENTS: usize = 16;

fn cpt_rest(i: In<'_>, start: usize, initial: bool, child: Ident) -> PResult<'_, CptDecl> {
    let mut parents = Vec::new();
    let mut i = i;
    if peek_sym(i, '|') {
        let (mut r, _) = sym('|', "`|`")(i)?;
        loop {
            let (r2, p) = cut(parent_ref(r))?;
            parents.push(p);
            if parents.len() > MAX_PARENTS {
                return Err(nom::Err::Failure(PErr {
                    offset: child.span.start as usize,
                    expected: vec![],
                    message: Some(format!("`{}` has more than {MAX_PARENTS} parents", child.name)),
                }));
            }
            match sym(',', "`,`")(r2) {
                Ok((r3, _)) => r = r3,
                Err(_) => {
                    r = r2;
                    break;
                }
            }
        }
        i = r;
    }
    let (mut i, _) = sym('{', "`{`")(i)
        .map_err(|_| expect_err(i, if parents.is_empty() { &["`|`", "`{`"] } else { &["`,`", "`{`"] }))?;
    let mut rows = Vec::new();
    if parents.is_empty() {
        let (r, d) = cut(dist(i))?;
        let span = d.span();
        rows.push(Row { key: RowKey::Unconditional, dist: d, span });
        i = r;
    } else {
        while !peek_sym(i, '}') {
            let (r, row) = cut(row(i))?;
            rows.push(row);
            i = r;
        }
    }
    let (i, _) = cut(sym('}', "`}`")(i))?;
    Ok((i, CptDecl { initial, child, parents, rows, span: Span::new(start, end_of(i)) }))
}

fn parent_ref(i: In<'_>) -> PResult<'_, ParentRef> {
    let (i, name) = ident(i)?;
    if !peek_sym(i, '[') {
        let span = name.span;
        return Ok((i, ParentRef { name, lag: 0, span }));
    }
    let (i, _) = sym('[', "`[`")(i)?;
    let (i, _) = cut(kw("t", "`t`")(i))?;
    let (i, _) = cut(sym('-', "`-`")(i))?;
    let (i, n) = cut(number(i))?;
    let lag = match n.text.parse::<u32>() {
        Ok(k) if k >= 1 => k,
        _ => return Err(lag_err(&n)),
    };
    let (i, _) = cut(sym(']', "`]`")(i))?;
    let span = Span::new(name.span.start as usize, end_of(i));
    Ok((i, ParentRef { name, lag, span }))
}

fn lag_err(n: &Number) -> nom::Err<PErr> {
    nom::Err::Failure(PErr {
        offset: n.span.start as usize,
        expected: vec!["a whole number of slices (>= 1)"],
        message: None,
    })
}

fn row(i: In<'_>) -> PResult<'_, Row> {
    let i = skip(i);
    let start = i.location_offset();
    let (i, key) = if peek_kw(i, "otherwise") {
        let (r, id) = ident(i)?;
        (r, RowKey::Otherwise(id.span))
    } else {
        let mut pats = Vec::new();
        let mut r = i;
        loop {
            let (r2, p) = if peek_sym(r, '*') {
                let (r2, sp) = sym('*', "`*`")(r)?;
                (r2, Pat::Any(sp))
            } else {
                let (r2, id) = ident(r).map_err(|_| expect_err(r, &["a parent state", "`*`", "`otherwise`", "`}`"]))?;
                (r2, Pat::State(id))
            };
            pats.push(p);
            match sym(',', "`,`")(r2) {
                Ok((r3, _)) => r = r3,
                Err(_) => {
                    r = r2;
                    break;
                }
            }
        }
        (r, RowKey::Pattern(pats))
    };
    let (i, _) = sym(':', "`:`")(i).map_err(|_| expect_err(i, &["`,`", "`:`"]))?;
    let (i, d) = cut(dist(i))?;
    Ok((i, Row { key, dist: d, span: Span::new(start, end_of(i)) }))
}

/// `a 0.9 b 0.1` | `{a 1}` | `[0.9 0.1]`
fn dist(i: In<'_>) -> PResult<'_, Dist> {
    let i = skip(i);
    if peek_sym(i, '{') {
        let (r, (entries, span)) = braced_entries(i)?;
        return Ok((r, Dist::Sparse(entries, span)));
    }
    if peek_sym(i, '[') {
        let (mut r, open) = sym('[', "`[`")(i)?;
        let mut ps = Vec::new();
        loop {
            if peek_sym(r, ']') {
                let (r2, close) = sym(']', "`]`")(r)?;
                return Ok((r2, Dist::Positional(ps, open.to(close))));
            }
            let (r2, p) = number(r).map_err(|_| expect_err(r, &["a probability", "`]`"]))?;
            ps.push(p);
            r = sym(',', "`,`")(r2).map_or(r2, |(r3, _)| r3);
        }
    }
    let mut entries = Vec::new();
    let mut r = i;
    // An entry is a state followed by a number; anything else ends the distribution.
    while let Ok((r2, name)) = ident(r) {
        let Ok((r3, p)) = number(r2) else {
            // `state` followed by neither a number nor a row-key separator is a missing number.
            if !entries.is_empty() && !peek_sym(r2, ',') && !peek_sym(r2, ':') {
                return Err(expect_err(r2, &["a probability"]));
            }
            break;
        };
        entries.push((name, p));
        r = r3;
    }
    if entries.is_empty() {
        return fail(i, "a distribution (`state p ...`, `{state p}` or `[p ...]`)");
    }
    let span = entries[0].0.span.to(entries[entries.len() - 1].1.span);
    Ok((r, Dist::Named(entries, span)))
}
