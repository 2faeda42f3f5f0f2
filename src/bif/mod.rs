//! Reads BIF files (the bnlearn dialect written by pgmpy and pyAgrum) into a static
//! `Network`. Numbers are kept exactly as written; rows that do not sum to 1 are reported
//! as warnings by the caller's obligations, never renormalised.

use crate::model::MAX_CPT_ENTRIES;
use crate::model::num::{Q, parse_decimal};
use crate::model::{Cpt, CptRow, Network, Parent, RowMatch, Var, VarKind};
use crate::spec::codes;
use crate::spec::{Diagnostic, Span};
use num_traits::{One, Zero};

#[derive(Clone, Copy, Debug, PartialEq)]
enum Tok<'a> {
    Word(&'a str),
    Punct(char),
}

/// Tokens on demand, one of lookahead: a large file is never held as a token list, so
/// the parse needs the text and the network, nothing proportional to the token count.
struct Lexer<'a> {
    src: &'a str,
    /// Where scanning resumes, after the token in `next`.
    at: usize,
    next: Option<(Tok<'a>, Span)>,
    end: usize,
}

/// The characters that end a BIF word (`interop::export` keeps names within them).
pub(crate) const PUNCT: &str = "{}()[],;|";

fn lex(src: &str) -> Lexer<'_> {
    let mut lx = Lexer { src, at: 0, next: None, end: src.len() };
    lx.bump();
    lx
}

impl<'a> Lexer<'a> {
    /// Scans the next token into the lookahead (or `None` at the end).
    fn bump(&mut self) {
        let (src, b) = (self.src, self.src.as_bytes());
        let mut k = self.at;
        self.next = None;
        while k < b.len() {
            let c = b[k] as char;
            if c.is_ascii_whitespace() {
                k += 1;
            } else if src[k..].starts_with("//") {
                k = src[k..].find('\n').map_or(b.len(), |n| k + n);
            } else if src[k..].starts_with("/*") {
                k = src[k + 2..].find("*/").map_or(b.len(), |n| k + 2 + n + 2);
            } else if PUNCT.contains(c) {
                self.next = Some((Tok::Punct(c), Span::new(k, k + 1)));
                k += 1;
                break;
            } else {
                let start = k;
                while k < b.len() && !(b[k] as char).is_ascii_whitespace() && !PUNCT.contains(b[k] as char) {
                    k += 1;
                }
                // Words are split on ASCII bytes only, so `start..k` lies on char boundaries.
                self.next = Some((Tok::Word(&src[start..k]), Span::new(start, k)));
                break;
            }
        }
        self.at = k;
    }
}

type R<T> = Result<T, Diagnostic>;

impl<'a> Lexer<'a> {
    fn peek(&self) -> Option<Tok<'a>> {
        self.next.map(|t| t.0)
    }

    fn span(&self) -> Span {
        self.next.map_or(Span::new(self.end, self.end), |t| t.1)
    }

    fn err<T>(&self, expected: &str) -> R<T> {
        let found = match self.peek() {
            None => "end of file".to_string(),
            Some(Tok::Word(w)) => format!("`{w}`"),
            Some(Tok::Punct(c)) => format!("`{c}`"),
        };
        Err(Diagnostic::error(
            codes::B0001,
            format!("expected {expected}, found {found}"),
            self.span(),
            format!("expected {expected}"),
        ))
    }

    fn punct(&mut self, c: char) -> R<()> {
        if self.peek() == Some(Tok::Punct(c)) {
            self.bump();
            Ok(())
        } else {
            self.err(&format!("`{c}`"))
        }
    }

    fn eat(&mut self, c: char) -> bool {
        let hit = self.peek() == Some(Tok::Punct(c));
        if hit {
            self.bump();
        }
        hit
    }

    fn word(&mut self, what: &str) -> R<(&'a str, Span)> {
        match self.peek() {
            Some(Tok::Word(w)) => {
                let sp = self.span();
                self.bump();
                Ok((w, sp))
            }
            _ => self.err(what),
        }
    }

    fn keyword(&mut self, kw: &str) -> R<()> {
        match self.peek() {
            Some(Tok::Word(w)) if w == kw => {
                self.bump();
                Ok(())
            }
            _ => self.err(&format!("`{kw}`")),
        }
    }

    /// The text of a `property ... ;` clause (after `property`, before `;`), trimmed; the
    /// lookahead is `property`.
    fn property_text(&mut self) -> R<&'a str> {
        let start = self.span().end as usize;
        self.bump();
        while let Some(t) = self.peek() {
            let at = self.span().start as usize;
            self.bump();
            if t == Tok::Punct(';') {
                return Ok(self.src[start..at].trim());
            }
        }
        self.err("`;`")
    }

    /// Skips a `property ... ;` clause.
    fn skip_to_semicolon(&mut self) -> R<()> {
        while let Some(t) = self.peek() {
            self.bump();
            if t == Tok::Punct(';') {
                return Ok(());
            }
        }
        self.err("`;`")
    }

    /// `{ ... }` with nested braces skipped.
    fn skip_block(&mut self) -> R<()> {
        self.punct('{')?;
        let mut depth = 1;
        while depth > 0 {
            match self.peek() {
                None => return self.err("`}`"),
                Some(Tok::Punct('{')) => depth += 1,
                Some(Tok::Punct('}')) => depth -= 1,
                _ => {}
            }
            self.bump();
        }
        Ok(())
    }
}

/// A BIF network: its name and the network.
#[derive(Clone, Debug)]
pub struct Bif {
    /// The `network` name.
    pub name: String,
    /// The variables (kind `chance`) and CPTs.
    pub network: Network,
}

/// The most variables a BIF network may declare (as a spec's network).
pub const MAX_BIF_VARS: usize = 4096;
/// The most parents of one table (as in a spec).
pub const MAX_BIF_PARENTS: usize = 16;

/// Parses a BIF file. Errors carry the span of the offending token.
pub fn parse_bif(src: &str) -> R<Bif> {
    let mut lx = lex(src);
    let mut name = String::new();
    let mut vars: Vec<Var> = Vec::new();
    let mut tables: Vec<(usize, Cpt, Span)> = Vec::new();
    let mut total_entries = 0usize;
    while let Some(t) = lx.peek() {
        match t {
            Tok::Word("network") => {
                lx.bump();
                name = lx.word("a network name")?.0.to_string();
                lx.skip_block()?;
            }
            Tok::Word("variable") => {
                lx.bump();
                let var = variable(&mut lx, &vars)?;
                vars.push(var);
            }
            Tok::Word("probability") => tables.push(probability(&mut lx, &vars, &mut total_entries)?),
            _ => return lx.err("`network`, `variable` or `probability`"),
        }
    }
    let end = lx.span();
    network(name, vars, tables, end)
}

/// `NAME { type discrete [N] { s, .. }; property ..; }`, after `variable`.
fn variable(lx: &mut Lexer<'_>, vars: &[Var]) -> R<Var> {
    let (vname, vspan) = lx.word("a variable name")?;
    if vars.len() >= MAX_BIF_VARS {
        return Err(Diagnostic::error(
            codes::B0014,
            format!("more than {MAX_BIF_VARS} variables"),
            vspan,
            "too many variables",
        ));
    }
    if vars.iter().any(|v| v.name == vname) {
        return Err(Diagnostic::error(codes::B0002, format!("variable `{vname}` is declared twice"), vspan, "again"));
    }
    lx.punct('{')?;
    let mut states = None;
    let mut properties = Vec::new();
    while !lx.eat('}') {
        match lx.peek() {
            Some(Tok::Word("type")) => {
                lx.bump();
                states = Some(type_clause(lx, vname)?);
            }
            Some(Tok::Word("property")) => properties.push(lx.property_text()?),
            _ => return lx.err("`type`, `property` or `}`"),
        }
    }
    let Some(states) = states else {
        return Err(Diagnostic::error(
            codes::B0004,
            format!("variable `{vname}` has no `type discrete` clause"),
            vspan,
            "no states",
        ));
    };
    Ok(Var {
        name: vname.to_string(),
        kind: VarKind::Chance,
        reads: None,
        weight: None,
        utility: vec![],
        above: None,
        derived: None,
        meta: var_meta(&properties, &states),
        states,
    })
}

/// A variable's title and attributes from its `property` clauses, as `export --to bif`
/// writes them (`property title = TEXT ;`, `property KEY = TEXT ;`, `property STATE.KEY = TEXT ;`,
/// the text optionally quoted, as bnlearn's `property "position = (x, y)" ;` is). Others
/// (no `=`, a key that is not an identifier, a state the variable lacks) are not kept.
fn var_meta(properties: &[&str], states: &[String]) -> crate::model::VarMeta {
    let unquote = |t: &str| -> String {
        let t = t.trim();
        t.strip_prefix('"').and_then(|x| x.strip_suffix('"')).unwrap_or(t).to_string()
    };
    let mut meta = crate::model::VarMeta::default();
    for p in properties {
        let Some((key, value)) = unquote(p).split_once('=').map(|(k, v)| (k.trim().to_string(), unquote(v))) else {
            continue;
        };
        // A key is an identifier (no `.`), a state name may hold dots: split at the last.
        let (state, key) = match key.rsplit_once('.') {
            Some((s, k)) => match states.iter().position(|x| x == s) {
                Some(i) => (Some(i), k),
                None => continue,
            },
            None => (None, key.as_str()),
        };
        if !crate::spec::lex::is_identifier(key) || meta.get(state, key).is_some() {
            continue;
        }
        if state.is_none() && key == "title" {
            meta.title.get_or_insert(value);
        } else {
            meta.attributes.push((state, key.to_string(), value));
        }
    }
    meta
}

/// `discrete [N] { s, .. };` after `type`: the states, each once, N of them.
fn type_clause(lx: &mut Lexer<'_>, vname: &str) -> R<Vec<String>> {
    lx.keyword("discrete")?;
    lx.punct('[')?;
    let (n, nspan) = lx.word("the number of states")?;
    lx.punct(']')?;
    lx.punct('{')?;
    let mut st = Vec::new();
    loop {
        let (state, sspan) = lx.word("a state name")?;
        if st.iter().any(|s: &String| s == state) {
            return Err(Diagnostic::error(
                codes::B0019,
                format!("state `{state}` of `{vname}` is listed twice"),
                sspan,
                "again",
            ));
        }
        st.push(state.to_string());
        if lx.eat('}') {
            break;
        }
        lx.punct(',')?;
    }
    lx.punct(';')?;
    if n.parse::<usize>().ok() != Some(st.len()) {
        return Err(Diagnostic::error(
            codes::B0003,
            format!("`[{n}]` but {} states are listed", st.len()),
            nspan,
            "state count mismatch",
        ));
    }
    Ok(st)
}

fn var_of(vars: &[Var], w: &str, sp: Span) -> R<usize> {
    vars.iter().position(|v| v.name == w).ok_or_else(|| {
        Diagnostic::error(codes::B0005, format!("unknown variable `{w}`"), sp, "not declared before this table")
    })
}

/// `( CHILD | PARENTS ) { rows }` after `probability` (at `start`): the child, its table
/// and the table's span. `total_entries` counts the network's entries so far.
fn probability(lx: &mut Lexer<'_>, vars: &[Var], total_entries: &mut usize) -> R<(usize, Cpt, Span)> {
    let start = lx.span();
    lx.bump();
    lx.punct('(')?;
    let (cname, cspan) = lx.word("a variable name")?;
    let child = var_of(vars, cname, cspan)?;
    let parents = if lx.eat('|') { parent_list(lx, vars, child)? } else { Vec::new() };
    lx.punct(')')?;
    let n_states = vars[child].states.len();
    let entries = parents
        .iter()
        .try_fold(n_states, |acc, p| acc.checked_mul(vars[p.var].states.len()))
        .filter(|&n| n <= MAX_CPT_ENTRIES);
    if entries.is_none() {
        return Err(Diagnostic::error(
            codes::B0012,
            format!("the table of `{cname}` would have more than {MAX_CPT_ENTRIES} entries"),
            start,
            "too many parent configurations",
        ));
    }
    *total_entries += entries.unwrap_or(0);
    if *total_entries > crate::model::lower_net::MAX_NETWORK_ENTRIES {
        return Err(Diagnostic::error(
            codes::B0012,
            format!(
                "with the table of `{cname}` the tables expand to more than {} entries in all",
                crate::model::lower_net::MAX_NETWORK_ENTRIES
            ),
            start,
            "too many entries in all",
        ));
    }
    lx.punct('{')?;
    let mut rows = Vec::new();
    while !lx.eat('}') {
        let Some(key) = row_key(lx, vars, &parents)? else { continue };
        let probs = row_probs(lx)?;
        if probs.len() != n_states {
            return Err(Diagnostic::error(
                codes::B0008,
                format!("{} probabilities for the {n_states} states of `{cname}`", probs.len()),
                start,
                "wrong row length",
            ));
        }
        rows.push(CptRow { key, probs, written_sum: None });
    }
    // `default` rows apply to whatever the explicit rows leave; move them last.
    rows.sort_by_key(|r| r.key == RowMatch::Otherwise);
    Ok((child, Cpt { parents, rows }, start))
}

/// `a, b, ..` after `|`: declared variables, none twice nor the child, at most `MAX_BIF_PARENTS`.
fn parent_list(lx: &mut Lexer<'_>, vars: &[Var], child: usize) -> R<Vec<Parent>> {
    let mut parents = Vec::new();
    loop {
        let (p, ps) = lx.word("a parent name")?;
        let var = var_of(vars, p, ps)?;
        if parents.iter().any(|q: &Parent| q.var == var) || var == child {
            let what = if var == child { "its own parent" } else { "a parent twice" };
            return Err(Diagnostic::error(codes::B0015, format!("`{p}` is {what}"), ps, "duplicate parent"));
        }
        if parents.len() >= MAX_BIF_PARENTS {
            return Err(Diagnostic::error(
                codes::B0016,
                format!("more than {MAX_BIF_PARENTS} parents"),
                ps,
                "too many parents",
            ));
        }
        parents.push(Parent { var, lag: 0 });
        if !lx.eat(',') {
            return Ok(parents);
        }
    }
}

/// A row's key: `table`, `default` or `(parent states)`; `None` after a skipped `property`.
fn row_key(lx: &mut Lexer<'_>, vars: &[Var], parents: &[Parent]) -> R<Option<RowMatch>> {
    Ok(Some(match lx.peek() {
        Some(Tok::Word("table")) if parents.is_empty() => {
            lx.bump();
            RowMatch::Pattern(vec![])
        }
        Some(Tok::Word("default")) => {
            lx.bump();
            RowMatch::Otherwise
        }
        Some(Tok::Word("property")) => {
            lx.skip_to_semicolon()?;
            return Ok(None);
        }
        Some(Tok::Punct('(')) if !parents.is_empty() => {
            lx.bump();
            let mut pat = Vec::new();
            for (k, p) in parents.iter().enumerate() {
                if k > 0 {
                    lx.punct(',')?;
                }
                let (s, sp) = lx.word("a parent state")?;
                let pv = &vars[p.var];
                let idx = pv.states.iter().position(|x| x == s).ok_or_else(|| {
                    Diagnostic::error(
                        codes::B0006,
                        format!("`{s}` is not a state of `{}`", pv.name),
                        sp,
                        "unknown state",
                    )
                })?;
                pat.push(Some(idx));
            }
            lx.punct(')')?;
            RowMatch::Pattern(pat)
        }
        _ => {
            return lx.err(if parents.is_empty() {
                "`table` or `}`"
            } else {
                "`(` parent states `)`, `default` or `}`"
            });
        }
    }))
}

/// `p, p, .. ;`: probabilities in [0, 1] that f64 can hold.
fn row_probs(lx: &mut Lexer<'_>) -> R<Vec<Q>> {
    let mut probs = Vec::new();
    loop {
        let (w, sp) = lx.word("a probability")?;
        let p = parse_decimal(w).map_err(|e| Diagnostic::error(codes::B0007, e.to_string(), sp, "not a number"))?;
        let f = crate::model::num::to_f64(&p);
        if p < Q::zero() || p > Q::one() || (!p.is_zero() && f < f64::MIN_POSITIVE) {
            return Err(Diagnostic::error(
                codes::B0017,
                format!("`{w}` is not a probability in [0, 1] that f64 can hold"),
                sp,
                "out of range",
            ));
        }
        probs.push(p);
        if lx.eat(';') {
            return Ok(probs);
        }
        if !lx.eat(',') {
            return lx.err("`,` or `;`");
        }
    }
}

/// The parsed variables and tables as a network: one complete table per variable and no
/// cycle. `end` is where an empty file's error points.
fn network(name: String, vars: Vec<Var>, tables: Vec<(usize, Cpt, Span)>, end: Span) -> R<Bif> {
    let n = vars.len();
    if n == 0 {
        return Err(Diagnostic::error(codes::B0018, "the network has no variables", end, "empty network"));
    }
    let mut cpt: Vec<Option<Cpt>> = vec![None; n];
    let mut spans = vec![Span::new(0, 0); n];
    // The variables as a network, once, for the row-coverage check of every table.
    let probe = Network { vars, ..Network::default() };
    let vars = &probe.vars;
    for (child, table, span) in tables {
        spans[child] = span;
        if cpt[child].is_some() {
            return Err(Diagnostic::error(
                codes::B0009,
                format!("a second table for `{}`", vars[child].name),
                span,
                "duplicate",
            ));
        }
        // Every parent configuration needs a row: the engine relies on complete tables.
        if let Some(cfg) = crate::model::expand::expand(&probe, &table).first_uncovered() {
            let config = crate::model::expand::describe_config(&probe, &table, cfg);
            return Err(Diagnostic::error(
                codes::B0011,
                format!("the table of `{}` has no row for {config}", vars[child].name),
                span,
                "incomplete table",
            ));
        }
        cpt[child] = Some(table);
    }
    if let Some(v) = cpt.iter().position(Option::is_none) {
        return Err(Diagnostic::error(
            codes::B0010,
            format!("variable `{}` has no probability table", vars[v].name),
            Span::new(0, 0),
            "missing table",
        ));
    }
    let parents: Vec<Vec<usize>> =
        cpt.iter().map(|c| c.as_ref().map_or(Vec::new(), |c| c.parents.iter().map(|p| p.var).collect())).collect();
    if let Some(cycle) = crate::model::acyclic::find_cycle(&parents) {
        let names: Vec<&str> = cycle.iter().map(|&v| vars[v].name.as_str()).collect();
        let span = spans[cycle[0]];
        return Err(Diagnostic::error(
            codes::B0013,
            format!("the network has the cycle {}", names.join(" -> ")),
            span,
            "in this table",
        )
        .with_note("a Bayesian network is a DAG; this table's parents lead back to its child"));
    }
    Ok(Bif { name, network: Network { vars: probe.vars, cpt, initial: vec![None; n], ..Network::default() } })
}
