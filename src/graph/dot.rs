//! The graph as Graphviz DOT: one cluster per block, the same shapes and arc styles as the
//! SVG, so `dot -Tsvg` draws the same picture with Graphviz's own layout.

use super::{Graph, kind_label};
use crate::model::{NetId, VarKind};
use std::fmt::Write;

fn quote(s: &str) -> String {
    crate::escape::dot(s)
}

fn style(kind: VarKind) -> &'static str {
    match kind {
        VarKind::Chance => "shape=ellipse, style=filled, fillcolor=\"#ffffff\"",
        VarKind::Sensor => "shape=ellipse, style=filled, fillcolor=\"#dbeafe\"",
        VarKind::Source => "shape=ellipse, style=filled, fillcolor=\"#dcfce7\"",
        VarKind::Decision => "shape=box, style=filled, fillcolor=\"#fed7aa\"",
        VarKind::Input => "shape=box, style=\"filled,dashed\", fillcolor=\"#ffedd5\"",
        VarKind::External => "shape=box, style=\"filled,rounded\", fillcolor=\"#e5e7eb\"",
        VarKind::Subcriterion => "shape=ellipse, style=filled, fillcolor=\"#fef9c3\"",
        VarKind::Criterion => "shape=hexagon, style=filled, fillcolor=\"#ede9fe\"",
    }
}

/// The DOT text of `g`, named `title`. Node ids are `dbn_NAME` and `mcdm_NAME` (a name
/// may be declared in both blocks).
pub fn dot(g: &Graph, title: &str) -> String {
    let id = |k: usize| {
        let n = &g.nodes[k];
        quote(&format!("{}_{}", if n.net == NetId::Dbn { "dbn" } else { "mcdm" }, n.name))
    };
    let mut out = String::new();
    let _ = writeln!(out, "digraph {} {{", quote(title));
    let _ =
        writeln!(out, "  rankdir=TB;\n  node [fontname=\"DejaVu Sans\", fontsize=11];\n  edge [color=\"#374151\"];");
    for (net, label) in [
        (NetId::Dbn, "network: one slice; dashed arcs from the previous slice (t-1)"),
        (NetId::Mcdm, "mcdm: the placement network"),
    ] {
        let members: Vec<usize> = (0..g.nodes.len()).filter(|&k| g.nodes[k].net == net).collect();
        if members.is_empty() {
            continue;
        }
        let name = if net == NetId::Dbn { "cluster_dbn" } else { "cluster_mcdm" };
        let _ = writeln!(out, "  subgraph {name} {{\n    label={};", quote(label));
        for k in members {
            let n = &g.nodes[k];
            let pen = if n.interface { ", penwidth=2.5" } else { "" };
            // The name escaped as a whole; DOT's `\n` line break added after.
            let shown = n.title.as_ref().map_or(n.name.clone(), |t| format!("{}\n{t}", n.name));
            let label = quote(&shown);
            let text = format!("{}\\n{} states\"", &label[..label.len() - 1], n.states);
            let _ = writeln!(
                out,
                "    {} [label={}, tooltip={}, {}{pen}];",
                id(k),
                text,
                quote(kind_label(n.kind)),
                style(n.kind)
            );
        }
        let _ = writeln!(out, "  }}");
    }
    for e in &g.edges {
        let attrs = match e.lag {
            Some(0) => String::new(),
            Some(l) => format!(" [style=dashed, color=\"#b45309\", label=\"t-{l}\", constraint=false]"),
            None => " [style=dotted]".into(),
        };
        let _ = writeln!(out, "  {} -> {}{attrs};", id(e.from), id(e.to));
    }
    let _ = writeln!(out, "}}");
    out
}
