//! What learning writes: the input spec with only its learned numbers changed (exact
//! decimals, each row summing to exactly 1, a comment on each learned row saying what it
//! rests on, printed by `fmt`'s printer), and the report of every learned row with its
//! 95% credible interval.

use super::em::{Learned, Method, Prior, Row};
use crate::model::{Network, RowMatch, SpanTable};
use crate::spec::Parsed;
use crate::spec::ast::{Comment, CptDecl, Decl, Dist, Ident, Item, Number};
use crate::spec::span::Span;
use serde_json::{Value, json};
use statrs::distribution::{Beta, ContinuousCDF};

/// A row with less (expected) data than this is flagged in the report.
pub const LITTLE_DATA: f64 = 10.0;

/// The comment every learned row carries; a comment starting so is replaced when a learned
/// spec is learned again.
pub const COMMENT_MARK: &str = "// learned";

/// The most decimals a learned entry is written with.
const MAX_DECIMALS: u32 = 38;

/// Decimal strings for a distribution: each positive entry positive (enough decimals for
/// four significant digits of the smallest), zeros kept, the largest entry taking what
/// the others' rounding leaves so that the row sums to exactly 1.
pub fn decimals(probs: &[f64]) -> Vec<String> {
    let smallest = probs.iter().copied().filter(|&p| p > 0.0).fold(1.0f64, f64::min);
    let digits = (9.0f64).max((-smallest.log10()).ceil() + 4.0).min(MAX_DECIMALS as f64) as u32;
    let one = 10u128.pow(digits);
    let largest = (0..probs.len()).max_by(|&a, &b| probs[a].total_cmp(&probs[b]).then(b.cmp(&a))).unwrap_or(0);
    let mut units: Vec<u128> =
        probs.iter().map(|&p| if p > 0.0 { ((p * one as f64).round() as u128).max(1) } else { 0 }).collect();
    units[largest] = 0;
    let others: u128 = units.iter().sum();
    units[largest] = one.saturating_sub(others);
    units.iter().map(|&u| show(u, digits)).collect()
}

fn show(units: u128, digits: u32) -> String {
    let one = 10u128.pow(digits);
    if units >= one {
        return "1".into();
    }
    if units == 0 {
        return "0".into();
    }
    let frac = format!("{units:0width$}", width = digits as usize);
    format!("0.{}", frac.trim_end_matches('0'))
}

/// The text of a learned spec: `src` (already parsed as `parsed`) with the numbers of each
/// row some slice used replaced and a comment added, printed canonically.
pub fn learned_text(src: &str, parsed: &Parsed, net: &Network, learned: &Learned) -> String {
    let mut ast = parsed.ast.clone();
    let mut comments: Vec<Comment> = parsed.comments.clone();
    let mut added: Vec<Comment> = Vec::new();
    let mut drop: Vec<u32> = Vec::new();
    for item in &mut ast.items {
        let Item::Network(block) = item else { continue };
        for decl in &mut block.decls {
            let Decl::Cpt(c) = decl else { continue };
            let Some(var) = net.var_index(&c.child.name) else { continue };
            // A row no slice used is left as written, without a comment.
            let used = |r: &&Row| r.table.var == var && r.table.initial == c.initial && r.count() > 0.0;
            for row in learned.rows.iter().filter(used) {
                let at = comment_site(c, row.row);
                let text = format!("{COMMENT_MARK} from {}", describe(row));
                if let Some(old) = comments.iter().find(|k| k.span.start >= at && trails(src, at, k) && is_mark(k)) {
                    drop.push(old.span.start);
                }
                added.push(Comment { text, span: Span { start: at, end: at } });
                rewrite(&mut c.rows[row.row].dist, net, var, &row.probs);
            }
        }
        break;
    }
    comments.retain(|k| !drop.contains(&k.span.start));
    comments.extend(added);
    comments.sort_by_key(|k| k.span.start);
    crate::spec::print::print(&ast, src, &comments)
}

fn is_mark(c: &Comment) -> bool {
    c.text.starts_with(COMMENT_MARK)
}

/// Whether comment `c` sits on the line that ends at or after `at` (a trailing comment).
fn trails(src: &str, at: u32, c: &Comment) -> bool {
    src.get(at as usize..c.span.start as usize).is_some_and(|gap| !gap.contains('\n'))
}

/// Where a learned row's comment goes: after the row, or after the table when the table is
/// printed on one line (an unconditional table).
fn comment_site(c: &CptDecl, row: usize) -> u32 {
    let r = &c.rows[row];
    if r.key == crate::spec::ast::RowKey::Unconditional { c.span.end } else { r.span.end }
}

fn describe(row: &Row) -> String {
    let n = row.count();
    match row.method {
        Method::Counted if n.round() == 1.0 => "1 slice".into(),
        Method::Counted => format!("{} slices", n.round() as u64),
        Method::Em => format!("{n:.1} expected slices (EM)"),
    }
}

/// Replaces a distribution's numbers, keeping its form (a sparse row stays sparse unless a
/// structural zero was learned).
fn rewrite(dist: &mut Dist, net: &Network, var: usize, probs: &[f64]) {
    let text = decimals(probs);
    let states = &net.vars[var].states;
    let number = |k: usize, span: Span| Number { text: text[k].clone(), span };
    let index = |name: &str| states.iter().position(|s| s == name).unwrap_or(0);
    match dist {
        Dist::Named(es, _) => {
            for (id, n) in es.iter_mut() {
                *n = number(index(&id.name), n.span);
            }
        }
        Dist::Positional(ps, _) => {
            for (k, n) in ps.iter_mut().enumerate() {
                *n = number(k, n.span);
            }
        }
        Dist::Sparse(es, span) => {
            let listed: Vec<usize> = es.iter().map(|(id, _)| index(&id.name)).collect();
            if (0..probs.len()).all(|k| probs[k] == 0.0 || listed.contains(&k)) {
                for (id, n) in es.iter_mut() {
                    *n = number(index(&id.name), n.span);
                }
            } else {
                let span = *span;
                let entries = states
                    .iter()
                    .enumerate()
                    .map(|(k, s)| (Ident { name: s.clone(), span }, number(k, span)))
                    .collect();
                *dist = Dist::Named(entries, span);
            }
        }
    }
}

/// The 95% credible interval of each entry of a row: the marginal Beta of its Dirichlet
/// posterior (counts plus the prior's pseudo-counts; with no prior, Jeffreys' Dirichlet(1/2),
/// whose intervals keep their nominal coverage even for rows with few counts and extreme
/// probabilities, where the uniform prior's do not).
/// A structural zero's interval is [0, 0].
pub fn interval(row: &Row, prior: Prior) -> Vec<(f64, f64)> {
    let alpha: Vec<f64> = row
        .counts
        .iter()
        .zip(&row.prior)
        .zip(&row.start)
        .zip(&row.contradicted)
        .map(|(((c, a), s), z)| {
            if *s == 0.0 && !*z {
                0.0
            } else if prior == Prior::None || *a <= 0.0 {
                c + 0.5
            } else {
                c + a
            }
        })
        .collect();
    let total: f64 = alpha.iter().sum();
    alpha
        .iter()
        .map(|&a| {
            if a == 0.0 {
                (0.0, 0.0)
            } else if a >= total {
                (1.0, 1.0)
            } else {
                match Beta::new(a, total - a) {
                    Ok(b) => (b.inverse_cdf(0.025), b.inverse_cdf(0.975)),
                    Err(_) => (0.0, 1.0),
                }
            }
        })
        .collect()
}

/// The report: the log-likelihood history and one entry per learned row.
pub fn report(net: &Network, spans: &SpanTable, src: &str, learned: &Learned, prior: Prior) -> Value {
    let tables: Vec<Value> = learned.rows.iter().map(|row| row_json(net, spans, src, row, prior)).collect();
    let prior = match prior {
        Prior::None => json!("none"),
        Prior::Dirichlet(a) => json!({ "dirichlet": a }),
        Prior::Bdeu(e) => json!({ "bdeu": e }),
    };
    json!({
        "prior": prior,
        "iterations": learned.history.len().saturating_sub(1),
        "converged": learned.converged,
        "checkpointed": learned.checkpointed,
        "decreased": learned.decreased,
        "history": learned.history,
        "tables": tables,
    })
}

fn row_json(net: &Network, spans: &SpanTable, src: &str, row: &Row, prior: Prior) -> Value {
    let var = &net.vars[row.table.var];
    let cpt = if row.table.initial { &net.initial[row.table.var] } else { &net.cpt[row.table.var] };
    let cpt = cpt.as_ref().expect("a learned table exists");
    let mut parents = serde_json::Map::new();
    let mut otherwise = false;
    match &cpt.rows[row.row].key {
        RowMatch::Pattern(pat) => {
            for (p, m) in cpt.parents.iter().zip(pat) {
                let name = &net.vars[p.var].name;
                let key = if p.lag == 0 { name.clone() } else { format!("{name}[t-{}]", p.lag) };
                let state = m.map_or("*".to_string(), |s| net.vars[p.var].states[s].clone());
                parents.insert(key, json!(state));
            }
        }
        RowMatch::Otherwise => otherwise = true,
    }
    let by_state = |xs: &[f64]| -> Value {
        Value::Object(var.states.iter().zip(xs).map(|(s, &x)| (s.clone(), json!(x))).collect())
    };
    let iv = interval(row, prior);
    let interval =
        Value::Object(var.states.iter().zip(&iv).map(|(s, &(lo, hi))| (s.clone(), json!([lo, hi]))).collect());
    let site = crate::model::Site::Row(row.table, row.row);
    let (line, _) = crate::spec::span::line_col(src, spans.get(site).start);
    let counts = match &row.exact {
        Some(e) => Value::Object(var.states.iter().zip(e).map(|(s, &n)| (s.clone(), json!(n))).collect()),
        None => by_state(&row.counts),
    };
    let contradicted: Vec<&str> =
        var.states.iter().zip(&row.contradicted).filter(|(_, z)| **z).map(|(s, _)| s.as_str()).collect();
    let mut out = json!({
        "variable": var.name,
        "slice": if row.table.initial { "initial" } else { "transition" },
        "row": row.row,
        "line": line,
        "parents": parents,
        "method": match row.method { Method::Counted => "counted", Method::Em => "em" },
        "distribution": by_state(&row.probs),
        "count": row.count(),
        "counts": counts,
        "interval": interval,
        "approximate": row.method == Method::Em,
        "little_data": row.count() < LITTLE_DATA,
    });
    if otherwise {
        out["otherwise"] = json!(true);
    }
    if !contradicted.is_empty() {
        out["contradicted"] = json!(contradicted);
    }
    out
}
