//! Reads GeNIe's XDSL (SMILE's XML format) into the spec's syntax tree: `network` and
//! `mcdm` blocks whose names and numbers are as written, so lowering checks an imported
//! network exactly as it checks a written one.
//!
//! The format, as BayesFusion's GeNIe manual describes it ("XDSL file format",
//! support.bayesfusion.com/docs/GeNIe/saving_xdslfileformat.html, the page pgmpy's XDSL
//! reader cites; its `cpt` layout agrees with pgmpy's reader and writer): `<smile>`
//! holds `<nodes>` in topological order; a `<cpt>` has `<state id>`s, `<parents>` (ids
//! separated by spaces) and `<probabilities>` (the child's states fastest, then the parents
//! with the last parent fastest); a `<deterministic>` has `<resultingstates>` (one state id
//! per parent configuration); a `<decision>` has states; a `<utility>` has `<utilities>` (one
//! value per parent configuration); a `<mau>` has `<weights>` (one per parent utility node).
//! A dynamic network marks its temporal nodes `dynamic="plate"` and lists, in
//! `<dynamic numslices="N">`, a `<cpt id order="1">` per node with temporal parents: its
//! `<parents>` are the temporal ones, and its table runs over the node's parents in
//! `<nodes>` followed by those. `<extensions><genie>` holds display names and comments.
//! Nodes may carry `<property id="sortie_...">` (written by `sortie export`) with what the
//! spec has and GeNIe does not: variable kinds, `reads`, failures, rules, derived levels.

use super::names::{Namespace, Rename};
use crate::model::ID_ATTRIBUTE;
use crate::spec::Span;
use crate::spec::ast::*;
use crate::spec::codes;
use crate::spec::diag::Diagnostic;
use std::collections::BTreeMap;

/// An imported file: the blocks to print, with what the importer kept as comments.
#[derive(Clone, Debug, Default)]
pub struct Imported {
    /// The network's id (`<smile id>`).
    pub name: String,
    /// The `network` block (empty without chance nodes).
    pub dbn: NetBlock,
    /// The `mcdm` block, when the file has decision or utility nodes.
    pub mcdm: Option<NetBlock>,
    /// Comment lines per variable identifier: display names, comments, folded nodes.
    pub notes: BTreeMap<String, Vec<String>>,
    /// Names that changed to become identifiers.
    pub renames: Vec<Rename>,
}

type R<T> = Result<T, Diagnostic>;

fn err<T>(code: &'static str, n: roxmltree::Node, msg: impl Into<String>, label: impl Into<String>) -> R<T> {
    let r = n.range();
    // Point at the element's start tag, not its whole body.
    let end = (r.start + 1 + n.tag_name().name().len()).min(r.end);
    Err(Diagnostic::error(code, msg, Span::new(r.start, end), label))
}

fn child<'a, 'i>(n: roxmltree::Node<'a, 'i>, tag: &str) -> Option<roxmltree::Node<'a, 'i>> {
    n.children().find(|c| c.is_element() && c.has_tag_name(tag))
}

fn words<'a>(n: Option<roxmltree::Node<'a, '_>>) -> Vec<&'a str> {
    n.and_then(|n| n.text()).map(|t| t.split_ascii_whitespace().collect()).unwrap_or_default()
}

fn id_of<'a>(n: roxmltree::Node<'a, '_>) -> R<&'a str> {
    match n.attribute("id") {
        Some(id) => Ok(id),
        None => err(codes::X0002, n, format!("`<{}>` has no `id`", n.tag_name().name()), "expected an `id` attribute"),
    }
}

/// The deepest element nesting read: the XML parser recurses per level, so a file of
/// thousands of nested elements would overflow the stack before it says anything.
pub const MAX_DEPTH: usize = 256;

/// The byte offset of the first element deeper than `limit`, by a scan that only follows
/// tags (comments, CDATA, declarations and processing instructions skipped).
fn too_deep(src: &str, limit: usize) -> Option<usize> {
    let b = src.as_bytes();
    let mut depth = 0usize;
    let mut k = 0;
    while let Some(off) = b[k..].iter().position(|&c| c == b'<') {
        let at = k + off;
        let rest = &src[at..];
        let skip_to = |end: &str| rest.find(end).map(|e| at + e + end.len());
        let next = if rest.starts_with("<!--") {
            skip_to("-->")
        } else if rest.starts_with("<![CDATA[") {
            skip_to("]]>")
        } else if rest.starts_with("<?") {
            skip_to("?>")
        } else if rest.starts_with("<!") {
            skip_to(">")
        } else if rest.starts_with("</") {
            depth = depth.saturating_sub(1);
            skip_to(">")
        } else {
            // An opening tag; `>` inside a quoted attribute does not end it.
            let mut quote = None;
            let mut end = None;
            for (j, c) in rest.bytes().enumerate().skip(1) {
                match (quote, c) {
                    (Some(q), c) if c == q => quote = None,
                    (Some(_), _) => {}
                    (None, b'"' | b'\'') => quote = Some(c),
                    (None, b'>') => {
                        end = Some(j);
                        break;
                    }
                    _ => {}
                }
            }
            let end = end?;
            if rest.as_bytes()[end - 1] != b'/' {
                depth += 1;
                if depth > limit {
                    return Some(at);
                }
            }
            Some(at + end + 1)
        };
        k = next?;
    }
    None
}

/// A name a `sortie_` property holds (a task, a camera, a figure): it is written into the
/// spec as it stands, so it must be an identifier, or it could carry any text.
fn prop_ident(prop: &str, text: &str, n: &Node) -> R<Ident> {
    if !crate::spec::lex::is_identifier(text) {
        let shown = crate::escape::comment_line(text);
        return err(codes::X0010, n.elem, format!("`{prop}` `{shown}` of `{}` is not an identifier", n.id), "here");
    }
    Ok(ident(text))
}

fn ident(name: &str) -> Ident {
    Ident { name: name.to_string(), span: Span::default() }
}

/// A number as written when the spec's grammar reads it, else its exact decimal.
fn number(text: &str, at: roxmltree::Node) -> R<Number> {
    let q = match crate::model::num::parse_decimal(text) {
        Ok(q) => q,
        Err(e) => return err(codes::X0005, at, e.to_string(), "expected decimal numbers"),
    };
    let spec_form = text.strip_prefix('-').unwrap_or(text);
    let plain = spec_form.split(['e', 'E']).next().unwrap_or("");
    let ok = !plain.is_empty()
        && plain.split('.').all(|p| !p.is_empty() && p.bytes().all(|b| b.is_ascii_digit()))
        && plain.split('.').count() <= 2;
    let text = if ok { text.to_string() } else { crate::model::num::show(&q) };
    Ok(Number { text, span: Span::default() })
}

/// One node of `<nodes>`, as read.
struct Node<'a, 'i> {
    elem: roxmltree::Node<'a, 'i>,
    tag: &'a str,
    id: &'a str,
    states: Vec<&'a str>,
    parents: Vec<&'a str>,
    props: BTreeMap<&'a str, &'a str>,
}

/// The node kinds the spec has no faithful form for, with why.
const UNSUPPORTED: &[(&str, &str)] = &[
    ("noisymax", "a noisy-MAX node (its table is a parametric model; expand it to a `cpt` in GeNIe first)"),
    ("noisyadder", "a noisy-adder node (expand it to a `cpt` in GeNIe first)"),
    ("equation", "an equation node (continuous; the spec's variables are discrete)"),
    ("cast", "a cast node (continuous)"),
    ("submodel", "a submodel element in `<nodes>`"),
];

/// Reads XDSL text.
pub fn read(src: &str) -> R<Imported> {
    if let Some(at) = too_deep(src, MAX_DEPTH) {
        let msg = format!("elements nested deeper than {MAX_DEPTH} levels (an XDSL file needs five)");
        return Err(Diagnostic::error(codes::X0001, msg, Span::new(at, at), "too deep"));
    }
    let doc = roxmltree::Document::parse(src).map_err(|e| {
        let pos = e.pos();
        let offset = line_col_offset(src, pos.row as usize, pos.col as usize);
        Diagnostic::error(codes::X0001, format!("not well-formed XML: {e}"), Span::new(offset, offset), "here")
    })?;
    let root = doc.root_element();
    if !root.has_tag_name("smile") {
        return err(codes::X0001, root, "an XDSL file's root element is `<smile>`", "expected `<smile>`");
    }
    let Some(nodes_elem) = child(root, "nodes") else {
        return err(codes::X0001, root, "`<smile>` has no `<nodes>`", "expected `<nodes>`");
    };
    let mut nodes: Vec<Node> = Vec::new();
    let mut ids: BTreeMap<&str, usize> = BTreeMap::new();
    for e in nodes_elem.children().filter(|c| c.is_element()) {
        let tag = e.tag_name().name();
        if let Some((_, why)) = UNSUPPORTED.iter().find(|(t, _)| *t == tag) {
            let id = e.attribute("id").unwrap_or("?");
            return err(codes::X0003, e, format!("node `{id}` is {why}"), "not supported");
        }
        if !matches!(tag, "cpt" | "deterministic" | "decision" | "utility" | "mau") {
            return err(codes::X0003, e, format!("unknown node type `<{tag}>`"), "not supported");
        }
        let id = id_of(e)?;
        if ids.insert(id, nodes.len()).is_some() {
            return err(codes::X0004, e, format!("node `{id}` is declared twice"), "duplicate id");
        }
        let states = e.children().filter(|c| c.has_tag_name("state")).map(id_of).collect::<R<Vec<_>>>()?;
        let parents = words(child(e, "parents"));
        let mut props = BTreeMap::new();
        for p in e.children().filter(|c| c.has_tag_name("property")) {
            if let (Some(k), Some(v)) = (p.attribute("id"), p.text()) {
                props.insert(k, v.trim());
            }
        }
        if let Some(kind) = e.attribute("dynamic").filter(|d| *d != "plate") {
            return err(
                codes::X0003,
                e,
                format!("node `{id}` is a dynamic `{kind}` node (the spec's variables live in every slice)"),
                "only `plate` nodes are supported",
            );
        }
        nodes.push(Node { elem: e, tag, id, states, parents, props });
    }
    // GeNIe lists parents first; other writers (pgmpy) do not, and the spec does not care.
    for n in &nodes {
        if let Some(p) = n.parents.iter().find(|p| !ids.contains_key(**p)) {
            return err(
                codes::X0004,
                n.elem,
                format!("parent `{p}` of `{}` is not a node of the file", n.id),
                "unknown parent",
            );
        }
    }
    let temporal = read_dynamic(root, &nodes)?;
    let mut cx = Builder {
        nodes: &nodes,
        index: ids,
        marked: nodes.iter().any(|m| m.props.contains_key("sortie_net")),
        influence: nodes.iter().any(|m| matches!(m.tag, "decision" | "utility" | "mau")),
        vars: Namespace::default(),
        states: BTreeMap::new(),
        titles: genie_titles(root),
        out: Imported::default(),
    };
    cx.out.name = root.attribute("id").unwrap_or("network").to_string();
    cx.name_everything();
    cx.build(&temporal)?;
    cx.genie_notes(root);
    Ok(cx.out)
}

/// GeNIe's display name of each node that has one other than its id (on one line, as a
/// spec string is).
fn genie_titles<'a>(root: roxmltree::Node<'a, '_>) -> BTreeMap<&'a str, String> {
    let mut out = BTreeMap::new();
    let Some(genie) = child(root, "extensions").and_then(|e| child(e, "genie")) else { return out };
    for n in genie.descendants().filter(|d| d.has_tag_name("node")) {
        let (Some(id), Some(name)) = (n.attribute("id"), child(n, "name").and_then(|x| x.text())) else { continue };
        let title: String = name.trim().chars().map(|c| if c.is_control() { ' ' } else { c }).collect();
        if !title.is_empty() && title != id {
            out.insert(id, title);
        }
    }
    out
}

/// The byte offset of a 1-based row and column.
fn line_col_offset(src: &str, row: usize, col: usize) -> usize {
    let line_start: usize = src.split_inclusive('\n').take(row.saturating_sub(1)).map(str::len).sum();
    (line_start + col.saturating_sub(1)).min(src.len())
}

/// A node's transition table from `<dynamic>`: its temporal parents and probabilities.
struct Temporal<'a, 'i> {
    elem: roxmltree::Node<'a, 'i>,
    parents: Vec<&'a str>,
}

fn read_dynamic<'a, 'i>(
    root: roxmltree::Node<'a, 'i>,
    nodes: &[Node<'a, 'i>],
) -> R<BTreeMap<&'a str, Temporal<'a, 'i>>> {
    let mut out = BTreeMap::new();
    let Some(dynamic) = child(root, "dynamic") else {
        if let Some(n) = nodes.iter().find(|n| n.elem.attribute("dynamic").is_some()) {
            return err(
                codes::X0006,
                n.elem,
                format!("`{}` is a plate node but the file has no `<dynamic>`", n.id),
                "here",
            );
        }
        return Ok(out);
    };
    for e in dynamic.children().filter(|c| c.is_element()) {
        let id = id_of(e)?;
        if !e.has_tag_name("cpt") {
            return err(
                codes::X0003,
                e,
                format!("temporal `<{}>` for `{id}`", e.tag_name().name()),
                "only `cpt` tables are supported",
            );
        }
        let order = e.attribute("order").unwrap_or("1");
        if order != "1" {
            return err(
                codes::X0007,
                e,
                format!(
                    "`{id}` has temporal arcs of order {order}; the spec's parents reach back one slice (`x[t-1]`)"
                ),
                "order > 1 is not supported",
            );
        }
        let Some(node) = nodes.iter().find(|n| n.id == id) else {
            return err(codes::X0004, e, format!("temporal table for unknown node `{id}`"), "no such node");
        };
        if node.elem.attribute("dynamic") != Some("plate") || node.tag != "cpt" {
            return err(codes::X0006, e, format!("`{id}` has a temporal table but is not a plate `cpt` node"), "here");
        }
        let parents = words(child(e, "parents"));
        for p in &parents {
            let plate = nodes.iter().any(|n| n.id == *p && n.elem.attribute("dynamic") == Some("plate"));
            if !plate {
                return err(
                    codes::X0004,
                    e,
                    format!("temporal parent `{p}` of `{id}` is not a plate node"),
                    "unknown parent",
                );
            }
        }
        if out.insert(id, Temporal { elem: e, parents }).is_some() {
            return err(codes::X0004, e, format!("`{id}` has two temporal tables"), "duplicate");
        }
    }
    Ok(out)
}

struct Builder<'n, 'a, 'i> {
    nodes: &'n [Node<'a, 'i>],
    /// Each node's position in `nodes`, by id.
    index: BTreeMap<&'a str, usize>,
    /// Written by `sortie export`: nodes carry `sortie_net` where they belong to the MCDM.
    marked: bool,
    /// Has decision, utility or MAU nodes (an influence diagram, when not `marked`).
    influence: bool,
    vars: Namespace,
    states: BTreeMap<&'a str, Namespace>,
    /// GeNIe's display names (`<extensions><genie><node id><name>`), by node id.
    titles: BTreeMap<&'a str, String>,
    out: Imported,
}

/// XML attributes the importer reads itself (the rest are kept as the variable's).
const READ_ATTRIBUTES: &[&str] = &["id", "dynamic"];

impl<'a, 'i> Builder<'_, 'a, 'i> {
    /// Identifiers for every node and state, in file order (so renames are stable).
    fn name_everything(&mut self) {
        for n in self.nodes {
            let wanted = n.props.get("sortie_name").copied().unwrap_or(n.id);
            let name = self.vars.assign("variable", wanted, &mut self.out.renames);
            let mut ns = Namespace::default();
            for s in &n.states {
                ns.assign(&format!("state of `{name}`"), s, &mut self.out.renames);
            }
            self.states.insert(n.id, ns);
        }
    }

    fn var_name(&self, id: &str) -> String {
        let n = self.node(id);
        let wanted = n.props.get("sortie_name").copied().unwrap_or(n.id);
        self.vars.get(wanted).expect("named").to_string()
    }

    /// A state a `sortie_*` property names, which must be one of the node's.
    fn prop_state(&self, n: &Node, state: &str) -> R<String> {
        match self.states[n.id].get(state) {
            Some(s) => Ok(s.to_string()),
            None => err(
                codes::X0009,
                n.elem,
                format!("a `sortie_` property names `{state}`, not a state of `{}`", n.id),
                "here",
            ),
        }
    }

    fn state_name(&self, id: &str, state: &str) -> String {
        self.states[id].get(state).expect("named").to_string()
    }

    fn node(&self, id: &str) -> &Node<'a, 'i> {
        &self.nodes[self.index[id]]
    }

    fn is_mcdm(&self, n: &Node) -> bool {
        if self.marked {
            return n.props.get("sortie_net") == Some(&"mcdm") || matches!(n.tag, "utility" | "mau");
        }
        // Without sortie's marks, a file with decision or utility nodes is an influence
        // diagram: the whole of it is the placement network.
        self.influence
    }

    fn build(&mut self, temporal: &BTreeMap<&'a str, Temporal<'a, 'i>>) -> R<()> {
        let mut dbn = Vec::new();
        let mut mcdm = Vec::new();
        let mut criteria: BTreeMap<&str, (Vec<Number>, Option<Number>, roxmltree::Node)> = BTreeMap::new();
        self.utilities(&mut criteria)?;
        let any_mcdm = self.nodes.iter().any(|n| self.is_mcdm(n));
        if any_mcdm && !temporal.is_empty() && !self.marked {
            let n = self.nodes.iter().find(|n| matches!(n.tag, "decision" | "utility" | "mau")).expect("one");
            return err(
                codes::X0008,
                n.elem,
                format!("`{}`: a dynamic influence diagram; the spec's placement network is static", n.id),
                "decision and utility nodes need a static network",
            );
        }
        let mut inputs = Vec::new();
        let mut rules = Vec::new();
        for n in self.nodes.iter().filter(|n| matches!(n.tag, "cpt" | "deterministic" | "decision")) {
            let mcdm_node = self.is_mcdm(n);
            let name = self.var_name(n.id);
            let kind = self.kind(n, mcdm_node, criteria.contains_key(n.id))?;
            if kind == "input" {
                inputs.push(Decl::Input(ident(&name), Span::default()));
                continue;
            }
            let states: Vec<Ident> = n.states.iter().map(|s| ident(&self.state_name(n.id, s))).collect();
            if states.is_empty() {
                return err(codes::X0005, n.elem, format!("node `{}` has no states", n.id), "expected `<state id>`s");
            }
            let (utility, weight) = match criteria.get(n.id) {
                Some((us, w, _)) => (
                    states.iter().cloned().zip(us.iter().cloned()).collect(),
                    Some(w.clone().unwrap_or(Number { text: "1".into(), span: Span::default() })),
                ),
                None => (Vec::new(), None),
            };
            let title = self.titles.get(n.id).map(|t| Str { value: t.clone(), span: Span::default() });
            let attributes = self.attributes(n, &name, &states);
            let var = VarDecl {
                kind: ident(kind),
                name: ident(&name),
                title: title.map(Box::new),
                states,
                attributes,
                reads: self.reads(n)?,
                above: n.props.get("sortie_above").map(|a| number(a, n.elem)).transpose()?,
                weight,
                utility,
                from: self.from(n)?,
                span: Span::default(),
            };
            let decls = if mcdm_node { &mut mcdm } else { &mut dbn };
            decls.push(Decl::Var(var));
            decls.extend(self.node_tables(n, temporal)?.into_iter().map(Decl::Cpt));
            self.rules(n, &name, &mut rules)?;
        }
        for (id, (_, _, at)) in &criteria {
            if self.node(id).tag == "decision" && !self.node(id).props.contains_key("sortie_from") {
                return err(
                    codes::X0008,
                    *at,
                    format!("utility over decision `{id}`: the spec scores a placement through its criteria' states"),
                    "a utility's parent must be a chance node",
                );
            }
        }
        mcdm.splice(0..0, inputs);
        dbn.extend(rules);
        self.out.dbn = NetBlock { decls: dbn, span: Span::default() };
        self.out.mcdm = any_mcdm.then(|| NetBlock { decls: mcdm, span: Span::default() });
        Ok(())
    }

    /// A node's tables; a decision has none, and no informational arcs either.
    fn node_tables(&self, n: &Node<'a, 'i>, temporal: &BTreeMap<&'a str, Temporal<'a, 'i>>) -> R<Vec<CptDecl>> {
        if n.tag != "decision" {
            return self.tables(n, temporal.get(n.id));
        }
        if !n.parents.is_empty() && !n.props.contains_key("sortie_kind") {
            return err(
                codes::X0008,
                n.elem,
                format!(
                    "decision `{}` has informational arcs; the spec's decision is chosen before anything is observed",
                    n.id
                ),
                "a decision with parents is not supported",
            );
        }
        Ok(Vec::new())
    }

    /// Utility nodes fold into their one chance parent, which becomes a criterion; a
    /// `<mau>` gives each its weight.
    /// The one `<mau>` node's weight of each utility node it combines (none without one).
    fn mau_weights(&self) -> R<(usize, BTreeMap<&'a str, Number>)> {
        let mut weights: BTreeMap<&'a str, Number> = BTreeMap::new();
        let maus: Vec<&Node<'a, 'i>> = self.nodes.iter().filter(|n| n.tag == "mau").collect();
        if let [_, second, ..] = maus[..] {
            return err(
                codes::X0008,
                second.elem,
                "a second `<mau>` node; the spec has one expected utility",
                "not supported",
            );
        }
        if let Some(m) = maus.first() {
            let ws = words(child(m.elem, "weights"));
            if ws.len() != m.parents.len() {
                return err(
                    codes::X0005,
                    m.elem,
                    format!("`{}` has {} weight(s) for {} parent(s)", m.id, ws.len(), m.parents.len()),
                    "one weight per parent utility node",
                );
            }
            for (p, w) in m.parents.iter().zip(ws) {
                if self.node(p).tag != "utility" {
                    return err(
                        codes::X0008,
                        m.elem,
                        format!("`{}` combines `{p}`, which is not a utility node", m.id),
                        "here",
                    );
                }
                weights.insert(p, number(w, m.elem)?);
            }
        }
        Ok((maus.len(), weights))
    }

    fn utilities(
        &mut self,
        criteria: &mut BTreeMap<&'a str, (Vec<Number>, Option<Number>, roxmltree::Node<'a, 'i>)>,
    ) -> R<()> {
        let (maus, weights) = self.mau_weights()?;
        for u in self.nodes.iter().filter(|n| n.tag == "utility") {
            let [parent] = u.parents[..] else {
                return err(
                    codes::X0008,
                    u.elem,
                    format!(
                        "utility `{}` has {} parents; the spec's criterion has a utility per state of one variable",
                        u.id,
                        u.parents.len()
                    ),
                    "a utility node needs exactly one parent",
                );
            };
            let p = self.node(parent);
            let us = words(child(u.elem, "utilities"));
            if us.len() != p.states.len() {
                return err(
                    codes::X0005,
                    u.elem,
                    format!("`{}` has {} utilities for the {} states of `{parent}`", u.id, us.len(), p.states.len()),
                    "one utility per parent state",
                );
            }
            if criteria.contains_key(parent) {
                return err(
                    codes::X0008,
                    u.elem,
                    format!("`{parent}` has a second utility node `{}`", u.id),
                    "one per criterion",
                );
            }
            let us = us.into_iter().map(|x| number(x, u.elem)).collect::<R<Vec<_>>>()?;
            if maus > 0 && !weights.contains_key(u.id) {
                return err(
                    codes::X0008,
                    u.elem,
                    format!("utility `{}` is not combined by the `<mau>` node", u.id),
                    "here",
                );
            }
            criteria.insert(parent, (us, weights.get(u.id).cloned(), u.elem));
            if !self.marked {
                let name = self.var_name(parent);
                self.out.notes.entry(name).or_default().push(format!("utility node `{}` in the XDSL", u.id));
            }
        }
        Ok(())
    }

    fn kind(&self, n: &Node, mcdm: bool, criterion: bool) -> R<&'static str> {
        const KINDS: &[&str] =
            &["chance", "sensor", "source", "decision", "input", "external", "subcriterion", "criterion"];
        if let Some(k) = n.props.get("sortie_kind") {
            return match KINDS.iter().find(|x| *x == k) {
                Some(k) => Ok(k),
                None => err(codes::X0009, n.elem, format!("`sortie_kind` `{k}` is not a variable kind"), "here"),
            };
        }
        Ok(match (mcdm, n.tag) {
            (_, "decision") => "decision",
            (false, _) => "chance",
            (true, _) if criterion => "criterion",
            (true, _) if n.parents.is_empty() => "external",
            (true, _) => "subcriterion",
        })
    }

    fn reads(&self, n: &Node) -> R<Option<Run>> {
        let Some(r) = n.props.get("sortie_reads") else { return Ok(None) };
        let (task, camera) = match r.split_once('(') {
            Some((t, c)) => (t, Some(prop_ident("sortie_reads", c.strip_suffix(')').unwrap_or("("), n)?)),
            None => (*r, None),
        };
        Ok(Some(Run { task: prop_ident("sortie_reads", task, n)?, camera, span: Span::default() }))
    }

    fn from(&self, n: &Node) -> R<Option<Box<FromClause>>> {
        let Some(f) = n.props.get("sortie_from") else { return Ok(None) };
        let mut w = f.split_ascii_whitespace();
        let figure = w.next().unwrap_or("");
        let rest: Vec<&str> = w.collect();
        if !rest.len().is_multiple_of(2) {
            return err(codes::X0009, n.elem, format!("`sortie_from` `{f}` is not FIGURE STATE CUT ..."), "here");
        }
        let cuts = rest
            .chunks(2)
            .map(|c| Ok((ident(&self.prop_state(n, c[0])?), number(c[1], n.elem)?)))
            .collect::<R<Vec<_>>>()?;
        Ok(Some(Box::new(FromClause { figure: prop_ident("sortie_from", figure, n)?, cuts, span: Span::default() })))
    }

    /// Failures, thresholds and the fallback, kept by `sortie export` as properties.
    fn rules(&self, n: &Node, name: &str, out: &mut Vec<Decl>) -> R<()> {
        for s in
            n.props.get("sortie_failure").map(|f| f.split_ascii_whitespace().collect::<Vec<_>>()).unwrap_or_default()
        {
            out.push(Decl::Failure(FailureDecl {
                var: ident(name),
                state: ident(&self.prop_state(n, s)?),
                span: Span::default(),
            }));
        }
        let ts: Vec<&str> =
            n.props.get("sortie_threshold").map(|t| t.split_ascii_whitespace().collect()).unwrap_or_default();
        let immediate: Vec<&str> =
            n.props.get("sortie_immediate").map(|t| t.split_ascii_whitespace().collect()).unwrap_or_default();
        if let Some(k) = immediate.iter().find(|k| k.parse::<usize>().map_or(true, |k| 2 * k >= ts.len())) {
            return err(
                codes::X0009,
                n.elem,
                format!("`sortie_immediate` `{k}` is not a threshold rule's index"),
                "here",
            );
        }
        for (k, c) in ts.chunks(2).enumerate() {
            let [s, p] = c else { return err(codes::X0009, n.elem, "`sortie_threshold` is STATE P ...", "here") };
            out.push(Decl::Threshold(ThresholdDecl {
                state: ident(&self.prop_state(n, s)?),
                at_least: number(p, n.elem)?,
                immediate: immediate.contains(&k.to_string().as_str()).then(Span::default),
                span: Span::default(),
            }));
        }
        if let Some(s) = n.props.get("sortie_fallback") {
            out.push(Decl::Fallback(ident(&self.prop_state(n, s)?), Span::default()));
        }
        if let Some(m) = n.props.get("sortie_hysteresis") {
            out.push(Decl::Hysteresis(number(m, n.elem)?, Span::default()));
        }
        if let Some(d) = n.props.get("sortie_dwell") {
            out.push(Decl::Dwell(number(d, n.elem)?, Span::default()));
        }
        Ok(())
    }

    /// The node's table(s): the slice-0 one from `<nodes>` and, for a node with temporal
    /// parents, the transition table over its parents then the temporal ones.
    fn tables(&self, n: &Node, temporal: Option<&Temporal>) -> R<Vec<CptDecl>> {
        let parents: Vec<(&str, u32)> = n.parents.iter().map(|p| (*p, 0)).collect();
        let first = self.table(n, n.elem, &parents)?;
        let Some(t) = temporal else { return Ok(vec![CptDecl { initial: false, ..first }]) };
        let mut all = parents;
        all.extend(t.parents.iter().map(|p| (*p, 1)));
        let next = self.table(n, t.elem, &all)?;
        Ok(vec![CptDecl { initial: true, ..first }, CptDecl { initial: false, ..next }])
    }

    fn table(&self, n: &Node, at: roxmltree::Node, parents: &[(&str, u32)]) -> R<CptDecl> {
        let cards: Vec<usize> = parents.iter().map(|(p, _)| self.node(p).states.len()).collect();
        let configs =
            cards.iter().try_fold(1usize, |a, &c| a.checked_mul(c)).filter(|&c| c <= crate::model::MAX_CPT_ENTRIES);
        let Some(configs) = configs else {
            return err(codes::X0005, at, format!("`{}`'s table is too large", n.id), "too many parent configurations");
        };
        let child_name = self.var_name(n.id);
        let states: Vec<String> = n.states.iter().map(|s| self.state_name(n.id, s)).collect();
        let mut rows = Vec::with_capacity(configs);
        let deterministic = n.tag == "deterministic";
        let values =
            if deterministic { words(child(at, "resultingstates")) } else { words(child(at, "probabilities")) };
        let per_row = if deterministic { 1 } else { states.len() };
        if values.len() != configs * per_row {
            let what = if deterministic { "resulting states" } else { "probabilities" };
            return err(
                codes::X0005,
                child(at, if deterministic { "resultingstates" } else { "probabilities" }).unwrap_or(at),
                format!("`{}` has {} {what}, its table needs {}", n.id, values.len(), configs * per_row),
                format!("{} parent configuration(s) x {per_row}", configs),
            );
        }
        for (k, chunk) in values.chunks(per_row).enumerate() {
            let mut rest = k;
            let mut pats = vec![Pat::Any(Span::default()); parents.len()];
            for (j, (p, _)) in parents.iter().enumerate().rev() {
                let s = rest % cards[j];
                rest /= cards[j];
                pats[j] = Pat::State(ident(&self.state_name(p, self.node(p).states[s])));
            }
            let dist = if deterministic {
                let Some(s) = n.states.iter().position(|s| *s == chunk[0]) else {
                    return err(
                        codes::X0005,
                        at,
                        format!("`{}` is not a state of `{}`", chunk[0], n.id),
                        "unknown resulting state",
                    );
                };
                Dist::Sparse(
                    vec![(ident(&states[s]), Number { text: "1".into(), span: Span::default() })],
                    Span::default(),
                )
            } else {
                let entries =
                    states.iter().zip(chunk).map(|(s, x)| Ok((ident(s), number(x, at)?))).collect::<R<_>>()?;
                Dist::Named(entries, Span::default())
            };
            let key = if parents.is_empty() { RowKey::Unconditional } else { RowKey::Pattern(pats) };
            rows.push(Row { key, dist, span: Span::default() });
        }
        let parents = parents
            .iter()
            .map(|(p, lag)| ParentRef { name: ident(&self.var_name(p)), lag: *lag, span: Span::default() })
            .collect();
        Ok(CptDecl { initial: false, child: ident(&child_name), parents, rows, span: Span::default() })
    }

    /// What the spec keeps of a node beyond its structure: the XML attributes sortie does not
    /// read (GeNIe's `diagtype`, a state's `fault`, ...), and the file's name of the node and
    /// of each state that had to be renamed (`id`), so answers and exports use it again.
    fn attributes(&mut self, n: &Node, name: &str, states: &[Ident]) -> Vec<Attribute> {
        let wanted = n.props.get("sortie_name").copied().unwrap_or(n.id);
        let mut out = Vec::new();
        let mut keep = |state: Option<&Ident>, key: &str, value: &str, out: &mut Vec<Attribute>| {
            if crate::spec::lex::is_identifier(key) {
                let value = Str { value: value.to_string(), span: Span::default() };
                out.push(Attribute { state: state.cloned(), key: ident(key), value });
            } else {
                let shown = crate::escape::comment_line(&format!("{key}=\"{value}\""));
                self.out.notes.entry(name.to_string()).or_default().push(format!("attribute {shown} not kept"));
            }
        };
        if name != wanted {
            keep(None, ID_ATTRIBUTE, wanted, &mut out);
        }
        for a in n.elem.attributes().filter(|a| a.namespace().is_none() && !READ_ATTRIBUTES.contains(&a.name())) {
            keep(None, a.name(), a.value(), &mut out);
        }
        let elems = n.elem.children().filter(|c| c.has_tag_name("state"));
        for ((written, state), elem) in n.states.iter().zip(states).zip(elems) {
            if state.name != *written {
                keep(Some(state), ID_ATTRIBUTE, written, &mut out);
            }
            for a in elem.attributes().filter(|a| a.namespace().is_none() && a.name() != "id") {
                keep(Some(state), a.name(), a.value(), &mut out);
            }
        }
        out
    }

    /// GeNIe's comments, kept as comment lines on the variable.
    fn genie_notes(&mut self, root: roxmltree::Node) {
        let Some(genie) = child(root, "extensions").and_then(|e| child(e, "genie")) else { return };
        for n in genie.descendants().filter(|d| d.has_tag_name("node")) {
            let Some(id) = n.attribute("id") else { continue };
            if !self.nodes.iter().any(|m| m.id == id && m.tag != "utility" && m.tag != "mau") {
                continue;
            }
            let name = self.var_name(id);
            let notes = self.out.notes.entry(name.clone()).or_default();
            if let Some(c) = child(n, "comment").and_then(|x| x.text()).map(str::trim).filter(|t| !t.is_empty()) {
                notes.extend(c.lines().map(|l| l.trim().to_string()).filter(|l| !l.is_empty()));
            }
        }
        self.out.notes.retain(|_, v| !v.is_empty());
    }
}
