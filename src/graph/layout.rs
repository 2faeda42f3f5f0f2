//! A layered layout: each block (DBN, then MCDM below it) in its own band; within a band,
//! a variable's layer is the longest path of same-slice arcs above it (parents over
//! children), and the order within a layer is improved by barycentre sweeps, which untangle
//! most crossings. Deterministic: the same graph gives the same picture.

use super::Graph;
use crate::model::NetId;

/// Where one node's box is (its centre and size), in pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rect {
    /// Centre x.
    pub x: f64,
    /// Centre y.
    pub y: f64,
    /// Width.
    pub w: f64,
    /// Height.
    pub h: f64,
}

/// A block's band.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Band {
    /// Which block.
    pub net: NetId,
    /// Its top edge.
    pub top: f64,
    /// Its height.
    pub height: f64,
}

/// The whole picture's geometry.
#[derive(Clone, Debug, PartialEq)]
pub struct Layout {
    /// One box per node.
    pub boxes: Vec<Rect>,
    /// One band per block that has variables.
    pub bands: Vec<Band>,
    /// The picture's size.
    pub width: f64,
    /// The picture's height.
    pub height: f64,
}

/// Pixels per character of the 12 px label font (DejaVu Sans averages about 7).
pub const CHAR_WIDTH: f64 = 7.2;
const NODE_HEIGHT: f64 = 40.0;
const GAP_X: f64 = 28.0;
const LAYER_GAP: f64 = 64.0;
const BAND_PAD: f64 = 34.0;
const MARGIN: f64 = 20.0;

/// The width of a node's box: its name and its state count.
pub fn node_width(label_len: usize) -> f64 {
    (label_len as f64 * CHAR_WIDTH + 28.0).max(76.0)
}

/// How many columns `text` takes when drawn (a CJK character two, a combining mark none).
pub fn columns(text: &str) -> usize {
    unicode_width::UnicodeWidthStr::width(text)
}

/// The columns of a node's labels: its name, and the smaller line under it (its title and
/// state count), which is drawn at three quarters of the size.
fn label_columns(n: &super::Node) -> usize {
    let sub = n.title.as_ref().map_or(0, |t| columns(t) + 3) + 9;
    columns(&n.name).max(sub * 3 / 4)
}

/// Lays `g` out.
pub fn layout(g: &Graph) -> Layout {
    let mut boxes = vec![Rect { x: 0.0, y: 0.0, w: 0.0, h: NODE_HEIGHT }; g.nodes.len()];
    let mut bands = Vec::new();
    let mut rows: Vec<Vec<usize>> = Vec::new();
    let mut top = MARGIN;
    let mut width: f64 = 0.0;
    for net in [NetId::Dbn, NetId::Mcdm] {
        let members: Vec<usize> = (0..g.nodes.len()).filter(|&k| g.nodes[k].net == net).collect();
        if members.is_empty() {
            continue;
        }
        let layers = order_layers(g, &members);
        let y0 = top + BAND_PAD;
        for (l, layer) in layers.iter().enumerate() {
            for &k in layer {
                boxes[k].w = node_width(label_columns(&g.nodes[k]));
                boxes[k].y = y0 + l as f64 * (NODE_HEIGHT + LAYER_GAP) + NODE_HEIGHT / 2.0;
            }
            width = width.max(row_width(&boxes, layer));
        }
        let height = BAND_PAD + layers.len() as f64 * (NODE_HEIGHT + LAYER_GAP) - LAYER_GAP + BAND_PAD / 2.0;
        bands.push(Band { net, top, height });
        top += height + BAND_PAD / 2.0;
        rows.extend(layers);
    }
    // Each row from its left edge, centred in the widest row's width.
    let total = width + 2.0 * MARGIN;
    for row in &rows {
        let mut x = (total - row_width(&boxes, row)) / 2.0;
        for &k in row {
            boxes[k].x = x + boxes[k].w / 2.0;
            x += boxes[k].w + GAP_X;
        }
    }
    Layout { boxes, bands, width: total, height: top + MARGIN / 2.0 }
}

/// A row's boxes side by side with their gaps.
fn row_width(boxes: &[Rect], row: &[usize]) -> f64 {
    row.iter().map(|&k| boxes[k].w).sum::<f64>() + GAP_X * (row.len() as f64 - 1.0)
}

/// The band's layers, each in the order the sweeps settled on.
fn order_layers(g: &Graph, members: &[usize]) -> Vec<Vec<usize>> {
    let inside = |k: usize| members.contains(&k);
    let arcs: Vec<(usize, usize)> =
        g.edges.iter().filter(|e| e.lag == Some(0) && inside(e.from) && inside(e.to)).map(|e| (e.from, e.to)).collect();
    // Longest path from the roots; at most n rounds, so a cycle (a refuted spec) ends too.
    let mut layer = vec![0usize; g.nodes.len()];
    for _ in 0..members.len() {
        let mut changed = false;
        for &(a, b) in &arcs {
            if layer[b] < layer[a] + 1 && layer[a] < members.len() {
                layer[b] = layer[a] + 1;
                changed = true;
            }
        }
        if !changed {
            break;
        }
    }
    let depth = members.iter().map(|&k| layer[k]).max().unwrap_or(0);
    let mut layers: Vec<Vec<usize>> = vec![Vec::new(); depth + 1];
    for &k in members {
        layers[layer[k]].push(k);
    }
    layers.retain(|l| !l.is_empty());
    let neighbours = |k: usize| {
        arcs.iter().filter_map(move |&(a, b)| {
            if a == k {
                Some(b)
            } else if b == k {
                Some(a)
            } else {
                None
            }
        })
    };
    for sweep in 0..8 {
        let down = sweep % 2 == 0;
        let n = layers.len();
        for step in 1..n {
            let l = if down { step } else { n - 1 - step };
            let reference = if down { l - 1 } else { l + 1 };
            let pos: Vec<(usize, f64)> = layers[reference].iter().enumerate().map(|(i, &k)| (k, i as f64)).collect();
            let current: Vec<usize> = layers[l].clone();
            let mut keyed: Vec<(f64, usize, usize)> = current
                .iter()
                .enumerate()
                .map(|(i, &k)| {
                    let ps: Vec<f64> =
                        neighbours(k).filter_map(|m| pos.iter().find(|(q, _)| *q == m).map(|p| p.1)).collect();
                    let key = if ps.is_empty() { i as f64 } else { ps.iter().sum::<f64>() / ps.len() as f64 };
                    (key, i, k)
                })
                .collect();
            keyed.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            layers[l] = keyed.into_iter().map(|t| t.2).collect();
        }
    }
    layers
}
