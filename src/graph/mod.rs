//! A picture of a spec's networks: the DBN's slice with its temporal arcs marked, the
//! sensors and sources, the decision, and the MCDM below it, laid out in layers (`layout`)
//! and written as SVG (`svg`, no Graphviz needed) or DOT (`dot`, for those who have it).

pub mod dot;
pub mod layout;
pub mod svg;

use crate::model::{NetId, Network, VarKind};

/// One variable to draw.
#[derive(Clone, Debug, PartialEq)]
pub struct Node {
    /// Its name (as the file it came from has it, where it was renamed).
    pub name: String,
    /// Its title, when it has one.
    pub title: Option<String>,
    /// Its role.
    pub kind: VarKind,
    /// Which block it is declared in.
    pub net: NetId,
    /// How many states.
    pub states: usize,
    /// Carried to the next slice (a `[t-1]` parent of something).
    pub interface: bool,
}

/// An arc: `from` is a parent of `to`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Edge {
    /// The parent's node index.
    pub from: usize,
    /// The child's node index.
    pub to: usize,
    /// 0 within the slice, 1 from the previous slice; `None` for the MCDM input's link
    /// to the DBN variable it reads.
    pub lag: Option<u32>,
}

/// The networks as nodes and arcs (every arc of every table, slice 0's and later ones',
/// once).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Graph {
    /// DBN variables first, then the MCDM's.
    pub nodes: Vec<Node>,
    /// Distinct arcs.
    pub edges: Vec<Edge>,
}

impl Graph {
    /// The graph of a DBN and its MCDM.
    pub fn new(dbn: &Network, mcdm: Option<&Network>) -> Graph {
        let mut g = Graph::default();
        g.add(NetId::Dbn, dbn, 0);
        if let Some(m) = mcdm {
            let offset = g.nodes.len();
            g.add(NetId::Mcdm, m, offset);
            for (k, v) in m.vars.iter().enumerate().filter(|(_, v)| v.kind == VarKind::Input) {
                if let Some(src) = dbn.var_index(&v.name) {
                    g.edges.push(Edge { from: src, to: offset + k, lag: None });
                }
            }
        }
        g
    }

    fn add(&mut self, net: NetId, n: &Network, offset: usize) {
        let interface = n.interface();
        for (k, v) in n.vars.iter().enumerate() {
            self.nodes.push(Node {
                // A network read from BIF or XDSL is drawn under the file's names.
                name: v.file_name().to_string(),
                title: v.meta.title.clone(),
                kind: v.kind,
                net,
                states: v.states.len(),
                interface: interface.contains(&k),
            });
        }
        for (k, v) in n.vars.iter().enumerate() {
            // A derived variable's table is synthesized, not an arc of the spec.
            if v.derived.is_some() {
                continue;
            }
            for cpt in [&n.initial[k], &n.cpt[k]].into_iter().flatten() {
                for p in &cpt.parents {
                    let e = Edge { from: offset + p.var, to: offset + k, lag: Some(p.lag) };
                    if !self.edges.contains(&e) {
                        self.edges.push(e);
                    }
                }
            }
        }
    }
}

/// What a kind is called in the legend.
pub fn kind_label(kind: VarKind) -> &'static str {
    match kind {
        VarKind::Chance => "hidden (chance)",
        VarKind::Sensor => "sensor",
        VarKind::Source => "source",
        VarKind::Decision => "decision",
        VarKind::Input => "mcdm input",
        VarKind::External => "external factor",
        VarKind::Subcriterion => "subcriterion",
        VarKind::Criterion => "criterion (utility)",
    }
}
