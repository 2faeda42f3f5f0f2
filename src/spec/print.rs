//! The canonical printer behind `sortie fmt`: one construct per line, comments kept.
//!
//! Comments are re-attached by position: a comment is printed before the first node that
//! starts after it, or at the end of the previous line when it sat on that node's last
//! source line. Nothing is dropped, and printing printed output changes nothing.

use super::ast::*;
use super::span::Span;

const INDENT: &str = "  ";

/// Prints `ast` canonically. `src` and `comments` come from the same parse; pass `""` and
/// `&[]` to print a tree built in memory.
pub fn print(ast: &Ast, src: &str, comments: &[Comment]) -> String {
    let mut p = Printer { out: String::new(), src, comments, next: 0, prev_end: None, depth: 0 };
    for (k, item) in ast.items.iter().enumerate() {
        if k > 0 {
            p.out.push('\n');
        }
        p.item(item);
    }
    p.flush_comments(u32::MAX);
    p.out
}

struct Printer<'a> {
    out: String,
    src: &'a str,
    comments: &'a [Comment],
    next: usize,
    /// Source end of the last node printed on its own line.
    prev_end: Option<u32>,
    depth: usize,
}

impl Printer<'_> {
    /// Emits the comments that start before `offset`.
    fn flush_comments(&mut self, offset: u32) {
        while let Some(c) = self.comments.get(self.next) {
            if c.span.start >= offset {
                break;
            }
            self.next += 1;
            let trailing = self.prev_end.is_some_and(|end| {
                c.text.starts_with("//")
                    && !self.src.get(end as usize..c.span.start as usize).unwrap_or("\n").contains('\n')
                    && !self.out.ends_with("\n\n")
            });
            if trailing && self.out.ends_with('\n') {
                self.out.pop();
                self.out.push(' ');
                self.out.push_str(&c.text);
                self.out.push('\n');
            } else {
                self.blank_line_if_source_had_one(c.span.start);
                self.indent();
                self.out.push_str(&c.text);
                self.out.push('\n');
                self.prev_end = Some(c.span.end);
            }
        }
    }

    /// Keeps (at most) one blank line where the source had one, between nodes of a block.
    fn blank_line_if_source_had_one(&mut self, start: u32) {
        let Some(end) = self.prev_end else { return };
        let gap = self.src.get(end as usize..start as usize).unwrap_or("");
        let had_blank = gap.lines().skip(1).any(|l| l.trim().is_empty()) && gap.matches('\n').count() >= 2;
        if had_blank && !self.out.ends_with("\n\n") && !self.out.ends_with("{\n") && !self.out.is_empty() {
            self.out.push('\n');
        }
    }

    fn indent(&mut self) {
        for _ in 0..self.depth {
            self.out.push_str(INDENT);
        }
    }

    /// Prints one line for the node at `span`; comments inside it trail the line.
    fn line(&mut self, span: Span, text: &str) {
        self.flush_comments(span.start);
        self.blank_line_if_source_had_one(span.start);
        self.indent();
        self.out.push_str(text);
        self.out.push('\n');
        self.prev_end = Some(span.end);
    }

    /// Opens a block whose header line is `text` and whose body follows.
    fn open(&mut self, span: Span, text: &str) {
        self.flush_comments(span.start);
        self.blank_line_if_source_had_one(span.start);
        self.indent();
        self.out.push_str(text);
        self.out.push_str(" {\n");
        self.prev_end = Some(span.start);
        self.depth += 1;
    }

    /// Closes the block whose whole span is `span`.
    fn close(&mut self, span: Span) {
        self.flush_comments(span.end.saturating_sub(1));
        self.depth -= 1;
        self.indent();
        self.out.push_str("}\n");
        self.prev_end = Some(span.end);
    }

    fn item(&mut self, item: &Item) {
        match item {
            Item::Mission(b) => self.fields("mission", b),
            Item::Platform(b) => self.fields("platform", b),
            Item::DecisionCore(b) => self.fields("decision_core", b),
            Item::Signal(s) => {
                let mut text = format!("signal {}", s.name.name);
                push_title(&mut text, s.title.as_ref());
                self.line(s.span, &text);
            }
            Item::Camera(c) => self.named("camera", &c.name, c.title.as_ref(), &c.fields, c.span),
            Item::Region(r) => self.named("region", &r.name, r.title.as_ref(), &r.fields, r.span),
            Item::Task(t) => {
                let mut head = format!("task {}", t.name.name);
                push_title(&mut head, t.title.as_ref());
                self.open(t.span, &head);
                if let Some(k) = &t.kind {
                    self.line(k.span, &format!("kind {}", k.name));
                }
                for f in &t.fields {
                    self.field(f);
                }
                for b in [&t.sw, &t.hw].into_iter().flatten() {
                    let key = b.name.as_ref().map_or("sw", |n| n.name.as_str()).to_string();
                    self.fields(&key, b);
                }
                self.close(t.span);
            }
            Item::Scenario(s) => {
                let mut head = format!("scenario {}", s.id.name);
                push_title(&mut head, s.title.as_ref());
                self.open(s.span, &head);
                if let Some(first) = s.runs.first() {
                    let runs: Vec<String> = s.runs.iter().map(run_text).collect();
                    let span = first.span.to(s.runs[s.runs.len() - 1].span);
                    self.line(span, &format!("run {}", runs.join(", ")));
                }
                if let Some(p) = &s.priority {
                    self.line(p.span, &format!("priority {}", p.text));
                }
                if let Some(sp) = s.emergency {
                    self.line(sp, "emergency");
                }
                if let Some(first) = s.pins.first() {
                    let pins: Vec<String> = s.pins.iter().map(|p| format!("{}={}", p.task.name, p.site.name)).collect();
                    let span = first.span.to(s.pins[s.pins.len() - 1].span);
                    self.line(span, &format!("pin {}", pins.join(", ")));
                }
                for (k, n) in [("hysteresis", &s.hysteresis), ("dwell", &s.dwell)] {
                    if let Some(n) = n {
                        self.line(n.span, &format!("{k} {}", n.text));
                    }
                }
                if let Some(c) = &s.command {
                    self.line(c.span, &command_text(c));
                }
                self.close(s.span);
            }
            Item::Network(n) => self.net("network", n),
            Item::Mcdm(n) => self.net("mcdm", n),
            Item::Telemetry(t) => {
                self.open(t.span, "telemetry");
                for r in &t.rules {
                    match r {
                        TelemetryRule::Measure { task, name, span } => {
                            self.line(*span, &format!("measure {} named {}", task.name, quoted(&name.value)))
                        }
                        TelemetryRule::State { var, state, condition, otherwise, span } => {
                            let mut text = format!("{} {} when {}", var.name, state.name, condition_text(condition));
                            if let Some(o) = otherwise {
                                text.push_str(&format!(" else {}", o.name));
                            }
                            self.line(*span, &text);
                        }
                    }
                }
                self.close(t.span);
            }
        }
    }

    fn fields(&mut self, keyword: &str, b: &Block) {
        let head = match (&b.name, keyword) {
            (Some(n), "mission" | "platform") => format!("{keyword} {}", n.name),
            _ => keyword.to_string(),
        };
        self.open(b.span, &head);
        self.body(b);
        self.close(b.span);
    }

    /// `KEYWORD NAME ["title"] { fields }`: a camera or a region.
    fn named(&mut self, keyword: &str, name: &Ident, title: Option<&Str>, b: &Block, span: Span) {
        let mut head = format!("{keyword} {}", name.name);
        push_title(&mut head, title);
        self.open(span, &head);
        self.body(b);
        self.close(span);
    }

    /// A block's fields and its `region` clause, in source order (so comments stay put).
    fn body(&mut self, b: &Block) {
        let region_at = b.region.as_ref().map_or(u32::MAX, |(k, _)| k.span.start);
        let mut region = b.region.as_ref();
        for f in &b.fields {
            if let Some((k, n)) = region.filter(|_| f.span.start > region_at) {
                self.line(k.span.to(n.span), &format!("region {}", n.name));
                region = None;
            }
            self.field(f);
        }
        if let Some((k, n)) = region {
            self.line(k.span.to(n.span), &format!("region {}", n.name));
        }
    }

    fn field(&mut self, f: &Field) {
        let mut text = format!("{} {}", f.key.name, f.value.text);
        if let Some(u) = &f.unit {
            if u.name != "%" {
                text.push(' ');
            }
            text.push_str(&u.name);
        }
        if f.assumed {
            text.push_str(" assumed");
        }
        self.line(f.span, &text);
    }

    fn net(&mut self, keyword: &str, n: &NetBlock) {
        self.open(n.span, keyword);
        for d in &n.decls {
            match d {
                Decl::Var(v) => self.line(v.span, &var_text(v)),
                Decl::Failure(f) => self.line(f.span, &format!("failure {} = {}", f.var.name, f.state.name)),
                Decl::Input(v, span) => self.line(*span, &format!("input {}", v.name)),
                Decl::Threshold(t) => {
                    let immediate = if t.immediate.is_some() { " immediate" } else { "" };
                    self.line(t.span, &format!("threshold {} >= {}{immediate}", t.state.name, t.at_least.text))
                }
                Decl::Hysteresis(p, span) => self.line(*span, &format!("hysteresis {}", p.text)),
                Decl::Dwell(n, span) => self.line(*span, &format!("dwell {}", n.text)),
                Decl::Switches(k, w, span) => self.line(*span, &format!("switches {} in {}", k.text, w.text)),
                Decl::Fallback(v, span) => self.line(*span, &format!("fallback {}", v.name)),
                Decl::Cpt(c) => self.cpt(c),
            }
        }
        self.close(n.span);
    }

    fn cpt(&mut self, c: &CptDecl) {
        let mut head = String::new();
        if c.initial {
            head.push_str("initial ");
        }
        head.push_str(&c.child.name);
        if !c.parents.is_empty() {
            let ps: Vec<String> = c
                .parents
                .iter()
                .map(|p| if p.lag == 0 { p.name.name.clone() } else { format!("{}[t-{}]", p.name.name, p.lag) })
                .collect();
            head.push_str(" | ");
            head.push_str(&ps.join(", "));
        }
        match c.rows.as_slice() {
            [row] if row.key == RowKey::Unconditional => {
                self.line(c.span, &format!("{head} {{ {} }}", dist_text(&row.dist)));
            }
            rows => {
                self.open(c.span, &head);
                for r in rows {
                    let key = match &r.key {
                        RowKey::Pattern(ps) => ps.iter().map(pat_text).collect::<Vec<_>>().join(", "),
                        RowKey::Otherwise(_) => "otherwise".into(),
                        RowKey::Unconditional => String::new(),
                    };
                    self.line(r.span, &format!("{key}: {}", dist_text(&r.dist)));
                }
                self.close(c.span);
            }
        }
    }
}

fn command_text(c: &CommandClause) -> String {
    match &c.mode {
        None => format!("command {}", c.action.name),
        Some(ModeArg::Name(n)) => format!("command {} {}", c.action.name, n.name),
        Some(ModeArg::Number(n)) => format!("command {} {}", c.action.name, n.text),
    }
}

fn condition_text(c: &Condition) -> String {
    match c {
        Condition::HeartbeatMissing { slices, .. } => format!("heartbeat missing {}", slices.text),
        Condition::Unhealthy { message, bits, .. } if bits.is_empty() => format!("{} unhealthy", message.name),
        Condition::Unhealthy { message, bits, .. } => {
            let names: Vec<&str> = bits.iter().map(|b| b.name.as_str()).collect();
            format!("{} unhealthy {{{}}}", message.name, names.join(", "))
        }
        Condition::Compare { message, field, above, value, .. } => {
            format!("{}.{} {} {}", message.name, field.name, if *above { "above" } else { "below" }, value.text)
        }
    }
}

fn push_title(text: &mut String, title: Option<&Str>) {
    if let Some(t) = title {
        text.push(' ');
        text.push_str(&quoted(&t.value));
    }
}

/// A string literal of `value`, with its escapes.
fn quoted(value: &str) -> String {
    format!("\"{}\"", value.replace('\\', "\\\\").replace('"', "\\\""))
}

fn run_text(r: &Run) -> String {
    match &r.camera {
        Some(c) => format!("{}({})", r.task.name, c.name),
        None => r.task.name.clone(),
    }
}

fn pat_text(p: &Pat) -> String {
    match p {
        Pat::Any(_) => "*".into(),
        Pat::State(s) => s.name.clone(),
    }
}

fn entries_text(es: &[(Ident, Number)]) -> String {
    es.iter().map(|(s, p)| format!("{} {}", s.name, p.text)).collect::<Vec<_>>().join(" ")
}

/// A distribution as it is printed.
pub fn dist_text(d: &Dist) -> String {
    match d {
        Dist::Named(es, _) => entries_text(es),
        Dist::Sparse(es, _) => format!("{{{}}}", entries_text(es)),
        Dist::Positional(ps, _) => format!("[{}]", ps.iter().map(|p| p.text.as_str()).collect::<Vec<_>>().join(" ")),
    }
}

fn var_text(v: &VarDecl) -> String {
    let states: Vec<&str> = v.states.iter().map(|s| s.name.as_str()).collect();
    let mut text = format!("{} {}", v.kind.name, v.name.name);
    push_title(&mut text, v.title.as_deref());
    text.push_str(&format!(" {{{}}}", states.join(", ")));
    if !v.attributes.is_empty() {
        let attrs: Vec<String> = v
            .attributes
            .iter()
            .map(|a| {
                let key = a.state.as_ref().map_or(a.key.name.clone(), |s| format!("{}.{}", s.name, a.key.name));
                format!("{key} = {}", quoted(&a.value.value))
            })
            .collect();
        text.push_str(&format!(" [{}]", attrs.join(", ")));
    }
    if let Some(r) = &v.reads {
        text.push_str(" reads ");
        text.push_str(&run_text(r));
    }
    if let Some(x) = &v.above {
        text.push_str(" above ");
        text.push_str(&x.text);
    }
    if let Some(w) = &v.weight {
        text.push_str(" weight ");
        text.push_str(&w.text);
    }
    if !v.utility.is_empty() {
        text.push_str(&format!(" utility {{{}}}", entries_text(&v.utility)));
    }
    if let Some(f) = &v.from {
        text.push_str(&format!(" from {} {{{}}}", f.figure.name, entries_text(&f.cuts)));
    }
    text
}
