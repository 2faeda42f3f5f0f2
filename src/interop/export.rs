//! A spec's networks out: GeNIe XDSL (the DBN with its temporal arcs, and the MCDM's
//! decision and utility part) and BIF (the static slice-0 network).
//!
//! Tables are written in full (every parent configuration, last parent fastest), each
//! entry the exact decimal the spec wrote. What GeNIe has no notion of (variable kinds,
//! `reads`, failures, rules, derived levels) rides along as `sortie_*` node properties,
//! so `sortie import` gives back the same networks.

use crate::model::num::{Q, show};
use crate::model::{Cpt, CptRow, Network, Parent, RowMatch, VarKind};
use std::collections::BTreeMap;
use std::fmt::Write;

/// Why a network cannot be written in a format.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ExportError {
    /// A parent reaches back more than one slice (GeNIe orders > 1 are not written).
    LongLag { var: String, parent: String, lag: u32 },
    /// A slice-0 table beside a transition table with no temporal parent: GeNIe uses one
    /// table in every slice unless the node has a temporal arc.
    InitialWithoutTemporal(String),
    /// Some parent configuration of this variable's table has no row (`rows_cover` is
    /// refuted); a full table cannot be written.
    Uncovered(String),
    /// The same-slice arcs have a cycle through this variable (the `acyclic` obligation
    /// refutes such a spec; XDSL lists parents before children, so it cannot be written).
    Cycle(String),
}

impl std::fmt::Display for ExportError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ExportError::LongLag { var, parent, lag } => {
                write!(f, "`{var}` depends on `{parent}[t-{lag}]`; only one-slice temporal arcs are written")
            }
            ExportError::InitialWithoutTemporal(v) => write!(
                f,
                "`{v}` has an `initial` table that differs from its table for later slices, but no \
                 `[t-1]` parent; GeNIe has one table per node then"
            ),
            ExportError::Uncovered(v) => {
                write!(f, "a parent configuration of `{v}` has no row (`sortie check` refutes `rows_cover`)")
            }
            ExportError::Cycle(v) => write!(f, "the slice's arcs have a cycle through `{v}`"),
        }
    }
}

impl std::error::Error for ExportError {}

/// The row a parent assignment selects (first match wins), as written; `None` where no row
/// covers it (a spec whose `rows_cover` obligation is refuted).
fn row_at<'a>(cpt: &'a Cpt, state_of: &dyn Fn(Parent) -> usize) -> Option<&'a CptRow> {
    cpt.rows.iter().find(|r| match &r.key {
        RowMatch::Otherwise => true,
        RowMatch::Pattern(p) => p.iter().zip(&cpt.parents).all(|(m, par)| m.is_none_or(|m| m == state_of(*par))),
    })
}

/// A row's entries as the spec wrote them (a renormalised row: times its written sum).
fn written(row: &CptRow) -> Vec<Q> {
    row.probs.iter().map(|p| row.written_sum.as_ref().map_or_else(|| p.clone(), |w| p * w)).collect()
}

/// The full table of `cpt` over `over` (parents and lags), last fastest: the row that
/// covers each configuration (its entries are the child's states, fastest of all).
fn table<'c>(net: &Network, var: usize, cpt: &'c Cpt, over: &[Parent]) -> Result<Vec<&'c CptRow>, ExportError> {
    if over == cpt.parents.as_slice() {
        // The table's own order: the expansion has each configuration's row.
        let ex = crate::model::expand::expand(net, cpt);
        return ex
            .row_of
            .iter()
            .map(|r| r.map(|r| &cpt.rows[r]).ok_or_else(|| ExportError::Uncovered(net.vars[var].name.clone())))
            .collect();
    }
    let cards: Vec<usize> = over.iter().map(|p| net.vars[p.var].states.len()).collect();
    let n: usize = cards.iter().product();
    let mut out = Vec::with_capacity(n);
    for cfg in 0..n {
        let states = crate::model::expand::decode(cfg, &cards);
        let state_of = |p: Parent| over.iter().position(|o| *o == p).map_or(0, |k| states[k]);
        out.push(row_at(cpt, &state_of).ok_or_else(|| ExportError::Uncovered(net.vars[var].name.clone()))?);
    }
    Ok(out)
}

/// Whether two tables hold the same numbers.
fn same_table(a: &[&CptRow], b: &[&CptRow]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| std::ptr::eq(*x, *y) || written(x) == written(y))
}

/// A table's entries, space-separated: each row's text is made once however many
/// configurations it covers (a `default` row can cover a million).
fn join_table(rows: &[&CptRow], sep: &str) -> String {
    let mut shown: std::collections::HashMap<*const CptRow, String> = std::collections::HashMap::new();
    let mut out = String::new();
    for (k, &row) in rows.iter().enumerate() {
        if k > 0 {
            out.push_str(sep);
        }
        let text = shown
            .entry(row as *const CptRow)
            .or_insert_with(|| written(row).iter().map(show).collect::<Vec<_>>().join(sep));
        out.push_str(text);
    }
    out
}

/// Tables of more configurations than this are written with a BIF `default` row.
const BIF_DEFAULT_FROM: usize = 4096;

fn join(qs: &[Q]) -> String {
    qs.iter().map(show).collect::<Vec<_>>().join(" ")
}

fn esc(s: &str) -> String {
    crate::escape::xml(s)
}

/// Variables in an order where every same-slice parent comes first.
fn topological(net: &Network) -> Result<Vec<usize>, ExportError> {
    let n = net.vars.len();
    let parents: Vec<Vec<usize>> = (0..n)
        .map(|v| {
            let mut ps: Vec<usize> = [net.cpt[v].as_ref(), net.initial[v].as_ref()]
                .into_iter()
                .flatten()
                .flat_map(|c| c.parents.iter().filter(|p| p.lag == 0).map(|p| p.var))
                .collect();
            ps.sort_unstable();
            ps.dedup();
            ps
        })
        .collect();
    let mut done = vec![false; n];
    let mut order = Vec::with_capacity(n);
    while order.len() < n {
        let next = (0..n).find(|&v| !done[v] && parents[v].iter().all(|&p| done[p]));
        let Some(v) = next else {
            let v = (0..n).find(|&v| !done[v]).expect("some left");
            return Err(ExportError::Cycle(net.vars[v].name.clone()));
        };
        done[v] = true;
        order.push(v);
    }
    Ok(order)
}

/// The networks under the names of the files they came from (each `id` attribute), where
/// `fits` accepts every one and they stay distinct; else under the spec's names. The MCDM's
/// inputs follow the DBN variables they are.
fn file_named(dbn: &Network, mcdm: Option<&Network>, fits: fn(&str) -> bool) -> (Network, Option<Network>) {
    let rename = |net: &Network| -> Option<Network> {
        let mut out = net.clone();
        for v in &mut out.vars {
            let states: Vec<String> = (0..v.states.len()).map(|k| v.file_state(k).to_string()).collect();
            let distinct = states.iter().enumerate().all(|(k, s)| !states[..k].contains(s));
            if !distinct || !states.iter().all(|s| fits(s)) {
                return None;
            }
            v.name = v.file_name().to_string();
            v.states = states;
            v.meta.attributes.retain(|(_, k, _)| k != crate::model::ID_ATTRIBUTE);
        }
        let names: Vec<&str> = out.vars.iter().map(|v| v.name.as_str()).collect();
        let distinct = names.iter().enumerate().all(|(k, n)| !names[..k].contains(n));
        (distinct && names.iter().all(|n| fits(n))).then_some(out)
    };
    let Some(d) = rename(dbn) else { return (dbn.clone(), mcdm.cloned()) };
    let m = mcdm.map(|m| {
        let mut m = rename(m).unwrap_or_else(|| m.clone());
        for v in m.vars.iter_mut().filter(|v| v.kind == VarKind::Input) {
            if let Some(k) = dbn.var_index(&v.name).or_else(|| dbn.vars.iter().position(|x| x.file_name() == v.name)) {
                v.name = d.vars[k].name.clone();
                v.states = d.vars[k].states.clone();
            }
        }
        m
    });
    (d, m)
}

/// A name XDSL can hold as an id: its parent lists are split on whitespace.
fn fits_xdsl(name: &str) -> bool {
    !name.is_empty() && !name.contains(char::is_whitespace)
}

/// A variable's title and attributes as BIF `property` clauses, which the BIF reader gives
/// back (`bif::var_meta`); a value with `;` or a line break cannot be one and is left out.
fn bif_properties(out: &mut String, v: &crate::model::Var) {
    let fits = |x: &str| !x.contains([';', '\n', '\r']);
    if let Some(t) = v.meta.title.as_deref().filter(|t| fits(t)) {
        let _ = writeln!(out, "  property title = \"{t}\" ;");
    }
    for (s, k, x) in v.meta.attributes.iter().filter(|(_, _, x)| fits(x)) {
        let key = s.map_or(k.clone(), |s| format!("{}.{k}", v.states[s]));
        let _ = writeln!(out, "  property {key} = \"{x}\" ;");
    }
}

/// A name BIF reads as one word.
fn fits_bif(name: &str) -> bool {
    !name.is_empty() && !name.contains(|c: char| c.is_whitespace() || c == '"' || crate::bif::PUNCT.contains(c))
}

/// A variable's (or state `state`'s) attributes as XML attributes, the `id` aside (it is
/// the element's id).
fn xml_attributes(var: &crate::model::Var, state: Option<usize>) -> String {
    let mut out = String::new();
    for (_, k, v) in var.meta.attributes.iter().filter(|(s, k, _)| *s == state && k != crate::model::ID_ATTRIBUTE) {
        let _ = write!(out, " {k}=\"{}\"", esc(v));
    }
    out
}

/// What `reads` names, for the `sortie_reads` property.
pub type ReadsName<'a> = &'a dyn Fn(&crate::model::Reads) -> String;

/// The DBN (and MCDM) as XDSL. `numslices` is GeNIe's unrolling length (the mission's
/// horizon).
pub fn to_xdsl(
    name: &str,
    dbn: &Network,
    mcdm: Option<&Network>,
    numslices: u64,
    reads: ReadsName,
) -> Result<String, ExportError> {
    let (dbn, mcdm) = file_named(dbn, mcdm, fits_xdsl);
    let (dbn, mcdm) = (&dbn, mcdm.as_ref());
    if let Some((v, _, p)) = dbn.long_lag() {
        return Err(ExportError::LongLag {
            var: dbn.vars[v].name.clone(),
            parent: dbn.vars[p.var].name.clone(),
            lag: p.lag,
        });
    }
    let dynamic = !dbn.interface().is_empty();
    let mut out = String::new();
    let _ = writeln!(out, "<?xml version=\"1.0\" encoding=\"UTF-8\"?>");
    let _ = writeln!(out, "<!-- Written by sortie export. -->");
    let _ = writeln!(out, "<smile version=\"1.0\" id=\"{}\" numsamples=\"10000\" discsamples=\"10000\">", esc(name));
    let _ = writeln!(out, "  <nodes>");
    let mut temporal = String::new();
    let failures: BTreeMap<usize, Vec<usize>> = dbn.failures.iter().fold(BTreeMap::new(), |mut m, &(v, s)| {
        m.entry(v).or_insert_with(Vec::new).push(s);
        m
    });
    for v in topological(dbn)? {
        let var = &dbn.vars[v];
        let cpt = dbn.cpt[v].as_ref().expect("a DBN variable has a CPT");
        let start = dbn.cpt_at_start(v).expect("has a CPT");
        // One node's parents serve both tables: the transition's same-slice parents, then
        // any the slice-0 table adds.
        let mut statics: Vec<Parent> = cpt.parents.iter().filter(|p| p.lag == 0).copied().collect();
        for p in &start.parents {
            if !statics.contains(p) {
                statics.push(*p);
            }
        }
        let temporals: Vec<Parent> = cpt.parents.iter().filter(|p| p.lag == 1).copied().collect();
        let first = table(dbn, v, start, &statics)?;
        if temporals.is_empty() && !same_table(&first, &table(dbn, v, cpt, &statics)?) {
            return Err(ExportError::InitialWithoutTemporal(var.name.clone()));
        }
        let plate = if dynamic { " dynamic=\"plate\"" } else { "" };
        let _ = writeln!(out, "    <cpt id=\"{}\"{plate}{}>", esc(&var.name), xml_attributes(var, None));
        states(&mut out, var);
        let props = dbn_properties(dbn, v, failures.get(&v), reads);
        properties(&mut out, &props);
        parents_elem(&mut out, &statics, &|p| dbn.vars[p].name.clone());
        let _ = writeln!(out, "      <probabilities>{}</probabilities>", join_table(&first, " "));
        let _ = writeln!(out, "    </cpt>");
        if !temporals.is_empty() {
            temporal_cpt(&mut temporal, dbn, v, &statics, &temporals)?;
        }
    }
    let mut ids: Vec<String> = dbn.vars.iter().map(|v| v.name.clone()).collect();
    let mut extra = Vec::new();
    if let Some(m) = mcdm {
        let (mcdm_ids, utilities) = mcdm_nodes(&mut out, dbn, m, reads)?;
        ids.extend(mcdm_ids);
        extra = utilities;
    }
    let _ = writeln!(out, "  </nodes>");
    if dynamic {
        let _ = writeln!(out, "  <dynamic numslices=\"{numslices}\">");
        out.push_str(&temporal);
        let _ = writeln!(out, "  </dynamic>");
    }
    genie_extension(&mut out, name, dbn, mcdm, &ids, &extra, dynamic);
    let _ = writeln!(out, "</smile>");
    Ok(out)
}

/// Node `v`'s order-1 table in `<dynamic>`: its slice-to-slice parents after the static ones.
fn temporal_cpt(
    out: &mut String,
    dbn: &Network,
    v: usize,
    statics: &[Parent],
    temporals: &[Parent],
) -> Result<(), ExportError> {
    let cpt = dbn.cpt[v].as_ref().expect("a DBN variable has a CPT");
    let mut over = statics.to_vec();
    over.extend(temporals);
    let _ = writeln!(out, "    <cpt id=\"{}\" order=\"1\">", esc(&dbn.vars[v].name));
    parents_elem(out, temporals, &|p| dbn.vars[p].name.clone());
    let _ = writeln!(out, "      <probabilities>{}</probabilities>", join_table(&table(dbn, v, cpt, &over)?, " "));
    let _ = writeln!(out, "    </cpt>");
    Ok(())
}

/// The `sortie_*` properties of DBN node `v`: what XDSL has no element for (its kind,
/// what a sensor reads, the failures and decision rules), so an import restores them.
fn dbn_properties(
    dbn: &Network,
    v: usize,
    failures: Option<&Vec<usize>>,
    reads: ReadsName,
) -> Vec<(&'static str, String)> {
    let var = &dbn.vars[v];
    let mut props: Vec<(&'static str, String)> = Vec::new();
    if var.kind != VarKind::Chance {
        props.push(("sortie_kind", var.kind.keyword().to_string()));
    }
    if let Some(r) = &var.reads {
        props.push(("sortie_reads", reads(r)));
    }
    if let Some(a) = &var.above {
        props.push(("sortie_above", show(a)));
    }
    if let Some(ss) = failures {
        props.push(("sortie_failure", ss.iter().map(|&s| var.states[s].as_str()).collect::<Vec<_>>().join(" ")));
    }
    if var.kind == VarKind::Decision {
        if !dbn.thresholds.is_empty() {
            let ts: Vec<String> =
                dbn.thresholds.iter().map(|t| format!("{} {}", var.states[t.state], show(&t.at_least))).collect();
            props.push(("sortie_threshold", ts.join(" ")));
        }
        let immediate: Vec<String> =
            (0..dbn.thresholds.len()).filter(|&k| dbn.thresholds[k].immediate).map(|k| k.to_string()).collect();
        if !immediate.is_empty() {
            props.push(("sortie_immediate", immediate.join(" ")));
        }
        if let Some(s) = dbn.fallback {
            props.push(("sortie_fallback", var.states[s].clone()));
        }
        if let Some(m) = &dbn.hold.margin {
            props.push(("sortie_hysteresis", show(m)));
        }
        if let Some(d) = dbn.hold.dwell {
            props.push(("sortie_dwell", d.to_string()));
        }
    }
    props
}

fn states(out: &mut String, var: &crate::model::Var) {
    for (k, s) in var.states.iter().enumerate() {
        let _ = writeln!(out, "      <state id=\"{}\"{} />", esc(s), xml_attributes(var, Some(k)));
    }
}

fn properties(out: &mut String, props: &[(&str, String)]) {
    for (k, v) in props {
        let _ = writeln!(out, "      <property id=\"{k}\">{}</property>", esc(v));
    }
}

fn parents_elem(out: &mut String, ps: &[Parent], name: &dyn Fn(usize) -> String) {
    if !ps.is_empty() {
        let names: Vec<String> = ps.iter().map(|p| esc(&name(p.var))).collect();
        let _ = writeln!(out, "      <parents>{}</parents>", names.join(" "));
    }
}

/// The MCDM: its variables as nodes outside the temporal plate (ids that clash with the
/// DBN's get an `mcdm_` prefix, the spec's name kept in `sortie_name`), the input and
/// the derived levels as decision nodes (set from outside, as the engine sets them), each
/// criterion's utilities as a utility node, and the weights in one MAU node.
/// GeNIe's display: each node where `sortie graph` draws it (the utility nodes under their
/// criteria, the MAU at the bottom), and the temporal plate around the DBN.
fn genie_extension(
    out: &mut String,
    name: &str,
    dbn: &Network,
    mcdm: Option<&Network>,
    ids: &[String],
    utilities: &[(String, Option<usize>)],
    dynamic: bool,
) {
    let g = crate::graph::Graph::new(dbn, mcdm);
    let lay = crate::graph::layout::layout(&g);
    let _ = writeln!(out, "  <extensions>");
    let _ = writeln!(out, "    <genie version=\"1.0\" app=\"sortie\" name=\"{}\">", esc(name));
    if dynamic && let Some(band) = lay.bands.first() {
        let _ = writeln!(
            out,
            "      <plate leftwidth=\"40\" rightwidth=\"40\">10 {:.0} {:.0} {:.0}</plate>",
            band.top,
            lay.width - 10.0,
            band.top + band.height
        );
    }
    let titles: Vec<Option<&str>> =
        dbn.vars.iter().chain(mcdm.iter().flat_map(|m| &m.vars)).map(|v| v.meta.title.as_deref()).collect();
    let mut node = |id: &str, title: Option<&str>, r: crate::graph::layout::Rect| {
        let _ = writeln!(out, "      <node id=\"{}\">", esc(id));
        let _ = writeln!(out, "        <name>{}</name>", esc(title.unwrap_or(id)));
        let _ = writeln!(out, "        <interior color=\"e5f6f7\" />\n        <outline color=\"000080\" />");
        let _ = writeln!(out, "        <font color=\"000000\" name=\"Arial\" size=\"8\" />");
        let (x0, y0) = (r.x - r.w / 2.0, r.y - r.h / 2.0);
        let _ = writeln!(out, "        <position>{x0:.0} {y0:.0} {:.0} {:.0}</position>", x0 + r.w, y0 + r.h);
        let _ = writeln!(out, "      </node>");
    };
    for (k, b) in lay.boxes.iter().enumerate() {
        node(&ids[k], titles.get(k).copied().flatten(), *b);
    }
    for (id, criterion) in utilities {
        let r = match criterion {
            Some(c) => {
                let b = lay.boxes[dbn.vars.len() + c];
                crate::graph::layout::Rect { y: b.y + 70.0, ..b }
            }
            None => crate::graph::layout::Rect { x: lay.width / 2.0, y: lay.height + 110.0, w: 140.0, h: 40.0 },
        };
        node(id, None, r);
    }
    let _ = writeln!(out, "    </genie>");
    let _ = writeln!(out, "  </extensions>");
}

/// The MCDM's nodes; returns the XDSL id of each MCDM variable, and the utility and MAU
/// nodes with the criterion each scores (`None`: the MAU).
type McdmIds = (Vec<String>, Vec<(String, Option<usize>)>);

fn mcdm_nodes(out: &mut String, dbn: &Network, m: &Network, reads: ReadsName) -> Result<McdmIds, ExportError> {
    let mut taken: Vec<String> = dbn.vars.iter().map(|v| v.name.clone()).collect();
    let mut fresh = |want: &str| {
        let mut id = want.to_string();
        while taken.contains(&id) {
            id = format!("mcdm_{id}");
        }
        taken.push(id.clone());
        id
    };
    let ids: Vec<String> = m.vars.iter().map(|v| fresh(&v.name)).collect();
    for v in topological(m)? {
        let var = &m.vars[v];
        let mut props: Vec<(&str, String)> =
            vec![("sortie_net", "mcdm".into()), ("sortie_kind", var.kind.keyword().into())];
        if ids[v] != var.name {
            props.push(("sortie_name", var.name.clone()));
        }
        if let Some(r) = &var.reads {
            props.push(("sortie_reads", reads(r)));
        }
        if let Some(d) = &var.derived {
            let cuts: Vec<String> = d.cuts.iter().map(|(s, q)| format!("{} {}", var.states[*s], show(q))).collect();
            props.push(("sortie_from", format!("{} {}", d.figure.name(), cuts.join(" ")).trim_end().to_string()));
        }
        let cpt = m.cpt[v].as_ref().filter(|_| var.derived.is_none());
        let tag = if cpt.is_some() { "cpt" } else { "decision" };
        let _ = writeln!(out, "    <{tag} id=\"{}\"{}>", esc(&ids[v]), xml_attributes(var, None));
        states(out, var);
        properties(out, &props);
        if let Some(c) = cpt {
            parents_elem(out, &c.parents, &|p| ids[p].clone());
            let _ =
                writeln!(out, "      <probabilities>{}</probabilities>", join_table(&table(m, v, c, &c.parents)?, " "));
        }
        let _ = writeln!(out, "    </{tag}>");
    }
    let mut utility_ids = Vec::new();
    let mut weights = Vec::new();
    for (v, var) in m.vars.iter().enumerate().filter(|(_, v)| v.kind == VarKind::Criterion) {
        let id = fresh(&format!("utility_{}", var.name));
        let _ = writeln!(out, "    <utility id=\"{}\">", esc(&id));
        let _ = writeln!(out, "      <parents>{}</parents>", esc(&ids[v]));
        let _ = writeln!(out, "      <utilities>{}</utilities>", join(&var.utility));
        let _ = writeln!(out, "    </utility>");
        weights.push(var.weight.clone().unwrap_or_else(|| Q::from_integer(1.into())));
        utility_ids.push((id, Some(v)));
    }
    if !utility_ids.is_empty() {
        let id = fresh("expected_utility");
        let _ = writeln!(out, "    <mau id=\"{}\">", esc(&id));
        let _ = writeln!(
            out,
            "      <parents>{}</parents>",
            utility_ids.iter().map(|u| esc(&u.0)).collect::<Vec<_>>().join(" ")
        );
        let _ = writeln!(out, "      <weights>{}</weights>", join(&weights));
        let _ = writeln!(out, "    </mau>");
        utility_ids.push((id, None));
    }
    Ok((ids, utility_ids))
}

/// The static slice-0 network as BIF (the bnlearn dialect `sortie infer` and pgmpy read).
pub fn to_bif(name: &str, net: &Network) -> Result<String, ExportError> {
    let (net, _) = file_named(net, None, fits_bif);
    let net = &net;
    topological(net)?;
    let mut out = String::new();
    let _ = writeln!(out, "network {name} {{\n}}");
    for v in &net.vars {
        let _ = writeln!(out, "variable {} {{", v.name);
        let _ = writeln!(out, "  type discrete [ {} ] {{ {} }};", v.states.len(), v.states.join(", "));
        bif_properties(&mut out, v);
        let _ = writeln!(out, "}}");
    }
    for (k, v) in net.vars.iter().enumerate() {
        let Some(cpt) = net.cpt_at_start(k) else { continue };
        let ps: Vec<&str> = cpt.parents.iter().map(|p| net.vars[p.var].name.as_str()).collect();
        if ps.is_empty() {
            let _ = writeln!(out, "probability ( {} ) {{", v.name);
            let t = table(net, k, cpt, &[])?;
            let _ = writeln!(out, "  table {};", join_table(&t, ", "));
        } else {
            let _ = writeln!(out, "probability ( {} | {} ) {{", v.name, ps.join(", "));
            let cards: Vec<usize> = cpt.parents.iter().map(|p| net.vars[p.var].states.len()).collect();
            let ex = crate::model::expand::expand(net, cpt);
            let mut text: Vec<Option<String>> = vec![None; cpt.rows.len()];
            let mut row_text = |r: usize| -> String {
                text[r]
                    .get_or_insert_with(|| written(&cpt.rows[r]).iter().map(show).collect::<Vec<_>>().join(", "))
                    .clone()
            };
            // A large table written config by config would be megabytes for one `default`
            // row: there the row covering the most configurations is BIF's `default`.
            let default = (ex.row_of.len() > BIF_DEFAULT_FROM).then(|| {
                let mut count = vec![0usize; cpt.rows.len()];
                ex.row_of.iter().flatten().for_each(|&r| count[r] += 1);
                (0..count.len()).max_by_key(|&r| (count[r], std::cmp::Reverse(r)))
            });
            let default = default.flatten();
            for (cfg, row) in ex.row_of.iter().enumerate() {
                let row = row.ok_or_else(|| ExportError::Uncovered(v.name.clone()))?;
                if Some(row) == default {
                    continue;
                }
                let states = crate::model::expand::decode(cfg, &cards);
                let names: Vec<&str> =
                    cpt.parents.iter().zip(&states).map(|(p, &s)| net.vars[p.var].states[s].as_str()).collect();
                let _ = writeln!(out, "  ({}) {};", names.join(", "), row_text(row));
            }
            if let Some(r) = default {
                let _ = writeln!(out, "  default {};", row_text(r));
            }
        }
        let _ = writeln!(out, "}}");
    }
    Ok(out)
}
