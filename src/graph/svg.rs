//! The layout as SVG: one shape per variable kind, same-slice arcs solid, arcs from the
//! previous slice dashed and marked `t-1`, the MCDM's input dotted from the DBN variable it
//! reads, and a legend of the kinds drawn. Plain SVG 1.1 text, deterministic.

use super::layout::{CHAR_WIDTH, Layout, Rect, layout};
use super::{Edge, Graph, kind_label};
use crate::model::{NetId, VarKind};
use std::fmt::Write;

fn esc(s: &str) -> String {
    crate::escape::xml(s)
}

/// Fill colour per kind.
fn fill(kind: VarKind) -> &'static str {
    match kind {
        VarKind::Chance => "#ffffff",
        VarKind::Sensor => "#dbeafe",
        VarKind::Source => "#dcfce7",
        VarKind::Decision => "#fed7aa",
        VarKind::Input => "#ffedd5",
        VarKind::External => "#e5e7eb",
        VarKind::Subcriterion => "#fef9c3",
        VarKind::Criterion => "#ede9fe",
    }
}

/// The shape of a kind, drawn around box `r`.
fn shape(out: &mut String, kind: VarKind, r: &Rect, thick: bool) {
    let stroke =
        if thick { "stroke=\"#1f2937\" stroke-width=\"2.5\"" } else { "stroke=\"#374151\" stroke-width=\"1.2\"" };
    let f = fill(kind);
    let (x0, y0) = (r.x - r.w / 2.0, r.y - r.h / 2.0);
    match kind {
        k if round(k) => {
            let _ = writeln!(
                out,
                "  <ellipse cx=\"{:.1}\" cy=\"{:.1}\" rx=\"{:.1}\" ry=\"{:.1}\" fill=\"{f}\" {stroke}/>",
                r.x,
                r.y,
                r.w / 2.0,
                r.h / 2.0
            );
        }
        VarKind::Criterion => {
            // A hexagon: a utility-bearing node.
            let d = 12.0;
            let pts = [
                (x0, r.y),
                (x0 + d, y0),
                (x0 + r.w - d, y0),
                (x0 + r.w, r.y),
                (x0 + r.w - d, y0 + r.h),
                (x0 + d, y0 + r.h),
            ];
            let p: Vec<String> = pts.iter().map(|(x, y)| format!("{x:.1},{y:.1}")).collect();
            let _ = writeln!(out, "  <polygon points=\"{}\" fill=\"{f}\" {stroke}/>", p.join(" "));
        }
        _ => {
            let rx = if kind == VarKind::External { 10 } else { 0 };
            let dash = if kind == VarKind::Input { " stroke-dasharray=\"4 3\"" } else { "" };
            let _ = writeln!(
                out,
                "  <rect x=\"{x0:.1}\" y=\"{y0:.1}\" width=\"{:.1}\" height=\"{:.1}\" rx=\"{rx}\" fill=\"{f}\" {stroke}{dash}/>",
                r.w, r.h
            );
        }
    }
}

/// Where the segment from the centre of `a` (drawn as `kind`) towards `(tx, ty)` leaves
/// its outline: the ellipse for the round kinds, the box for the others.
fn exit(a: &Rect, kind: VarKind, tx: f64, ty: f64) -> (f64, f64) {
    let (dx, dy) = (tx - a.x, ty - a.y);
    let (rx, ry) = (a.w / 2.0, a.h / 2.0);
    let s = if round(kind) {
        1.0 / ((dx / rx).powi(2) + (dy / ry).powi(2)).sqrt()
    } else {
        let sx = if dx == 0.0 { f64::INFINITY } else { rx / dx.abs() };
        let sy = if dy == 0.0 { f64::INFINITY } else { ry / dy.abs() };
        sx.min(sy)
    };
    let s = if s.is_finite() { s.min(1.0) } else { 0.0 };
    (a.x + dx * s, a.y + dy * s)
}

fn round(kind: VarKind) -> bool {
    matches!(kind, VarKind::Chance | VarKind::Sensor | VarKind::Source | VarKind::Subcriterion)
}

/// The picture of `g`, titled `title`.
pub fn svg(g: &Graph, title: &str) -> String {
    let lay: Layout = layout(g);
    let legend_h = 30.0;
    let (w, h) = (lay.width.max(560.0), lay.height + legend_h);
    let mut out = String::new();
    let _ = writeln!(
        out,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w:.0}\" height=\"{h:.0}\" viewBox=\"0 0 {w:.0} {h:.0}\" font-family=\"DejaVu Sans, Verdana, sans-serif\">"
    );
    let _ = writeln!(out, "  <title>{}</title>", esc(title));
    out.push_str(concat!(
        "  <defs>\n",
        "    <marker id=\"arrow\" viewBox=\"0 0 10 10\" refX=\"10\" refY=\"5\" markerWidth=\"7\" markerHeight=\"7\" orient=\"auto-start-reverse\">\n",
        "      <path d=\"M0,0 L10,5 L0,10 z\" fill=\"#374151\"/>\n",
        "    </marker>\n",
        "  </defs>\n",
    ));
    let _ = writeln!(out, "  <rect width=\"100%\" height=\"100%\" fill=\"#ffffff\"/>");
    bands(&mut out, &lay, w);
    for e in &g.edges {
        edge(&mut out, g, &lay, e);
    }
    nodes(&mut out, g, &lay);
    legend(&mut out, g, &lay);
    let _ = writeln!(out, "</svg>");
    out
}

/// The background band of each network, with its caption.
fn bands(out: &mut String, lay: &Layout, w: f64) {
    for b in &lay.bands {
        let what = match b.net {
            NetId::Dbn => {
                "network: one slice; dashed arcs come from the previous slice (t-1), thick outlines are carried to the next"
            }
            NetId::Mcdm => "mcdm: the placement network, scored per scenario",
        };
        let _ = writeln!(
            out,
            "  <rect x=\"6\" y=\"{:.1}\" width=\"{:.1}\" height=\"{:.1}\" rx=\"8\" fill=\"{}\" stroke=\"#d1d5db\"/>",
            b.top,
            w - 12.0,
            b.height,
            if b.net == NetId::Dbn { "#f8fafc" } else { "#faf5ff" }
        );
        let _ = writeln!(
            out,
            "  <text x=\"16\" y=\"{:.1}\" font-size=\"12\" fill=\"#4b5563\">{}</text>",
            b.top + 18.0,
            esc(what)
        );
    }
}

/// One arc: a loop for `x[t-1] -> x`, a dashed curve from the previous slice, else a line
/// (dotted for the MCDM's arcs, which have no lag).
fn edge(out: &mut String, g: &Graph, lay: &Layout, e: &Edge) {
    let (a, b) = (&lay.boxes[e.from], &lay.boxes[e.to]);
    let (ka, kb) = (g.nodes[e.from].kind, g.nodes[e.to].kind);
    match e.lag {
        Some(l) if l > 0 && e.from == e.to => {
            // x[t-1] -> x: a loop on the right of the node.
            let (x, y) = (a.x + a.w / 2.0, a.y);
            let _ = writeln!(
                out,
                "  <path d=\"M{:.1},{:.1} C{:.1},{:.1} {:.1},{:.1} {:.1},{:.1}\" fill=\"none\" stroke=\"#b45309\" stroke-width=\"1.4\" stroke-dasharray=\"5 3\" marker-end=\"url(#arrow)\"/>",
                x - 6.0,
                y - a.h / 2.0 + 2.0,
                x + 30.0,
                y - a.h / 2.0 - 22.0,
                x + 34.0,
                y + a.h / 2.0 + 18.0,
                x - 4.0,
                y + a.h / 2.0 - 2.0
            );
            let _ = writeln!(
                out,
                "  <text x=\"{:.1}\" y=\"{:.1}\" font-size=\"10\" fill=\"#b45309\">t-1</text>",
                x + 22.0,
                y + 4.0
            );
        }
        Some(l) if l > 0 => {
            let (x1, y1) = exit(a, ka, b.x, b.y);
            let (x2, y2) = exit(b, kb, a.x, a.y);
            let (mx, my) = ((x1 + x2) / 2.0 + 24.0, (y1 + y2) / 2.0 - 24.0);
            let _ = writeln!(
                out,
                "  <path d=\"M{x1:.1},{y1:.1} Q{mx:.1},{my:.1} {x2:.1},{y2:.1}\" fill=\"none\" stroke=\"#b45309\" stroke-width=\"1.4\" stroke-dasharray=\"5 3\" marker-end=\"url(#arrow)\"/>"
            );
            let _ =
                writeln!(out, "  <text x=\"{:.1}\" y=\"{:.1}\" font-size=\"10\" fill=\"#b45309\">t-1</text>", mx, my);
        }
        lag => {
            let (x1, y1) = exit(a, ka, b.x, b.y);
            let (x2, y2) = exit(b, kb, a.x, a.y);
            let style = if lag.is_none() { " stroke-dasharray=\"2 3\"" } else { "" };
            let _ = writeln!(
                out,
                "  <line x1=\"{x1:.1}\" y1=\"{y1:.1}\" x2=\"{x2:.1}\" y2=\"{y2:.1}\" stroke=\"#374151\" stroke-width=\"1.2\"{style} marker-end=\"url(#arrow)\"/>"
            );
        }
    }
}

/// Each variable's shape, name and number of states.
fn nodes(out: &mut String, g: &Graph, lay: &Layout) {
    for (k, n) in g.nodes.iter().enumerate() {
        let r = &lay.boxes[k];
        shape(out, n.kind, r, n.interface);
        let _ = writeln!(
            out,
            "  <text x=\"{:.1}\" y=\"{:.1}\" font-size=\"12\" text-anchor=\"middle\" fill=\"#111827\">{}</text>",
            r.x,
            r.y + 1.0,
            esc(&n.name)
        );
        let _ = writeln!(
            out,
            "  <text x=\"{:.1}\" y=\"{:.1}\" font-size=\"9\" text-anchor=\"middle\" fill=\"#6b7280\">{}{} states</text>",
            r.x,
            r.y + 13.0,
            n.title.as_ref().map_or(String::new(), |t| format!("{} · ", esc(t))),
            n.states
        );
    }
}

/// The legend: the kinds drawn, left to right.
fn legend(out: &mut String, g: &Graph, lay: &Layout) {
    let mut x = 16.0;
    let y = lay.height + 8.0;
    let mut kinds: Vec<VarKind> = Vec::new();
    for n in &g.nodes {
        if !kinds.contains(&n.kind) {
            kinds.push(n.kind);
        }
    }
    for kind in kinds {
        let text = kind_label(kind);
        let r = Rect { x: x + 14.0, y: y + 8.0, w: 28.0, h: 14.0 };
        shape(out, kind, &r, false);
        let _ = writeln!(
            out,
            "  <text x=\"{:.1}\" y=\"{:.1}\" font-size=\"11\" fill=\"#374151\">{}</text>",
            x + 34.0,
            y + 12.0,
            esc(text)
        );
        x += 44.0 + text.len() as f64 * CHAR_WIDTH * 0.9;
    }
}
