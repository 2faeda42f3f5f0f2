//! Object recognition by bottom-up visual attention: an Itti-Koch saliency map from the
//! intensity and orientation channels, centre-surround differences across a Gaussian
//! pyramid (centres at levels 2..=4, surrounds 3 or 4 levels coarser), the map
//! normalisation operator N(.), and the most salient region matched against a target
//! template by normalised cross-correlation.

use super::labeling::label;
use super::{GrayImage, Map, blur5};

/// The pyramid level the saliency map lives at (1/16 of the frame per side).
pub const MAP_LEVEL: usize = 4;

fn downsample(m: &Map) -> Map {
    let b = blur5(m);
    let (w, h) = (m.width.div_ceil(2).max(1), m.height.div_ceil(2).max(1));
    let mut out = Map::new(w, h);
    for y in 0..h {
        for x in 0..w {
            out.data[y * w + x] = b.at((2 * x).min(m.width - 1), (2 * y).min(m.height - 1));
        }
    }
    out
}

fn pyramid(m: &Map, levels: usize) -> Vec<Map> {
    let mut out = vec![m.clone()];
    for _ in 1..levels {
        let next = downsample(out.last().expect("non-empty"));
        out.push(next);
    }
    out
}

/// `m` resampled (nearest) to `w` x `h`.
fn resize(m: &Map, w: usize, h: usize) -> Map {
    let mut out = Map::new(w, h);
    for y in 0..h {
        for x in 0..w {
            let sx = (x * m.width / w).min(m.width - 1);
            let sy = (y * m.height / h).min(m.height - 1);
            out.data[y * w + x] = m.at(sx, sy);
        }
    }
    out
}

/// N(.): scale to [0, 1], then weight by (1 - mean of the other local maxima)^2, which
/// promotes maps with one strong peak over maps with many comparable ones.
fn normalise(m: &Map) -> Map {
    let max = m.data.iter().copied().fold(0.0f32, f32::max);
    if max <= 0.0 {
        return Map::new(m.width, m.height);
    }
    let scaled: Vec<f32> = m.data.iter().map(|v| v / max).collect();
    let (w, h) = (m.width, m.height);
    let mut peaks = Vec::new();
    for y in 1..h.saturating_sub(1) {
        for x in 1..w.saturating_sub(1) {
            let v = scaled[y * w + x];
            let neighbours = [(0, 1), (2, 1), (1, 0), (1, 2), (0, 0), (2, 0), (0, 2), (2, 2)];
            if v > 0.05 && v < 1.0 && neighbours.iter().all(|&(dx, dy)| scaled[(y + dy - 1) * w + x + dx - 1] <= v) {
                peaks.push(v);
            }
        }
    }
    let mean = if peaks.is_empty() { 0.0 } else { peaks.iter().sum::<f32>() / peaks.len() as f32 };
    let weight = (1.0 - mean).powi(2);
    Map { width: w, height: h, data: scaled.into_iter().map(|v| v * weight).collect() }
}

/// Oriented edge energy |cos(theta) gx + sin(theta) gy| by central differences.
fn orientation(m: &Map, theta: f32) -> Map {
    let (w, h) = (m.width, m.height);
    let (c, s) = (theta.cos(), theta.sin());
    let mut out = Map::new(w, h);
    for y in 1..h.saturating_sub(1) {
        for x in 1..w.saturating_sub(1) {
            let gx = (m.at(x + 1, y) - m.at(x - 1, y)) * 0.5;
            let gy = (m.at(x, y + 1) - m.at(x, y - 1)) * 0.5;
            out.data[y * w + x] = (c * gx + s * gy).abs();
        }
    }
    out
}

/// Across-scale sum of the normalised centre-surround maps of one feature pyramid.
fn conspicuity(levels: &[Map]) -> Map {
    let target = &levels[MAP_LEVEL];
    let mut sum = Map::new(target.width, target.height);
    for c in 2..=4 {
        for delta in [3, 4] {
            let s = c + delta;
            if s >= levels.len() {
                continue;
            }
            let centre = &levels[c];
            let surround = resize(&levels[s], centre.width, centre.height);
            let diff = Map {
                width: centre.width,
                height: centre.height,
                data: centre.data.iter().zip(&surround.data).map(|(a, b)| (a - b).abs()).collect(),
            };
            let n = resize(&normalise(&diff), target.width, target.height);
            sum.data.iter_mut().zip(&n.data).for_each(|(a, b)| *a += b);
        }
    }
    sum
}

/// The saliency map of a frame, at pyramid level `MAP_LEVEL`.
pub fn saliency(img: &GrayImage) -> Map {
    if img.width() == 0 || img.height() == 0 {
        return Map::new(1, 1);
    }
    let intensity = pyramid(&Map::from_gray(img), 9);
    let i_bar = normalise(&conspicuity(&intensity));
    let mut o_bar = Map::new(i_bar.width, i_bar.height);
    for k in 0..4 {
        let theta = k as f32 * std::f32::consts::FRAC_PI_4;
        let levels: Vec<Map> = intensity.iter().map(|m| orientation(m, theta)).collect();
        let n = normalise(&conspicuity(&levels));
        o_bar.data.iter_mut().zip(&n.data).for_each(|(a, b)| *a += b);
    }
    let o_bar = normalise(&o_bar);
    Map {
        width: i_bar.width,
        height: i_bar.height,
        data: i_bar.data.iter().zip(&o_bar.data).map(|(a, b)| (a + b) * 0.5).collect(),
    }
}

/// The most salient region: the connected part of the map at or above half its maximum
/// that holds the maximum, in frame pixels.
#[derive(Clone, Debug, PartialEq)]
pub struct Salient {
    /// The peak, in frame pixels.
    pub peak: (u32, u32),
    /// Bounding box in frame pixels: min x, min y, max x, max y.
    pub bbox: [u32; 4],
    /// Saliency at the peak (map units).
    pub value: f32,
}

/// Finds the most salient region of `img`.
pub fn most_salient(img: &GrayImage) -> Salient {
    let s = saliency(img);
    let (px, py, value) = s.argmax();
    let binary = GrayImage::from_raw(
        s.width as u32,
        s.height as u32,
        s.data.iter().map(|&v| if value > 0.0 && v >= 0.5 * value { 255 } else { 0 }).collect(),
    )
    .expect("sizes");
    let labels = label(&binary);
    let l = labels.labels[py * s.width + px];
    let scale_x = img.width() as f32 / s.width as f32;
    let scale_y = img.height() as f32 / s.height as f32;
    let bbox = labels
        .regions
        .get((l as usize).wrapping_sub(1))
        .map_or([px as u32, py as u32, px as u32, py as u32], |r| r.bbox);
    let to_px = |v: u32, scale: f32, limit: u32| ((v as f32 + 0.5) * scale).min(limit as f32 - 1.0) as u32;
    Salient {
        peak: (to_px(px as u32, scale_x, img.width()), to_px(py as u32, scale_y, img.height())),
        bbox: [
            (bbox[0] as f32 * scale_x) as u32,
            (bbox[1] as f32 * scale_y) as u32,
            to_px(bbox[2], scale_x, img.width()),
            to_px(bbox[3], scale_y, img.height()),
        ],
        value,
    }
}

/// Best normalised cross-correlation of `template` placed with its centre within
/// `radius` pixels of `around`; returns (score in [-1, 1], centre), or `None` when the
/// template fits nowhere there (larger than the image, or flat).
pub fn match_template(
    img: &GrayImage,
    template: &GrayImage,
    around: (u32, u32),
    radius: u32,
) -> Option<(f32, (u32, u32))> {
    let (tw, th) = (template.width() as usize, template.height() as usize);
    let n = (tw * th) as f64;
    let t = template.as_raw();
    let t_sum: f64 = t.iter().map(|&v| v as f64).sum();
    let t_mean = t_sum / n.max(1.0);
    // The template, centred: then sum(p * tc) = sum((p - mean_p) * tc) for any patch p.
    let tc: Vec<f64> = t.iter().map(|&v| v as f64 - t_mean).collect();
    let t_norm = tc.iter().map(|v| v * v).sum::<f64>().sqrt();
    let mut best: Option<(f32, (u32, u32))> = None;
    if t_norm == 0.0 {
        return None;
    }
    let (w, h) = (img.width() as i64, img.height() as i64);
    let px = img.as_raw();
    let r = radius as i64;
    for cy in around.1 as i64 - r..=around.1 as i64 + r {
        for cx in around.0 as i64 - r..=around.0 as i64 + r {
            let (x0, y0) = (cx - tw as i64 / 2, cy - th as i64 / 2);
            if x0 < 0 || y0 < 0 || x0 + tw as i64 > w || y0 + th as i64 > h {
                continue;
            }
            // One pass: sum p, sum p^2 and sum p * tc.
            let (mut s, mut s2, mut st) = (0.0f64, 0.0f64, 0.0f64);
            for (ty, trow) in tc.chunks_exact(tw).enumerate() {
                let start = (y0 as usize + ty) * w as usize + x0 as usize;
                for (&p, &q) in px[start..start + tw].iter().zip(trow) {
                    let p = p as f64;
                    s += p;
                    s2 += p * p;
                    st += p * q;
                }
            }
            let var = s2 - s * s / n;
            if var <= 0.0 {
                continue;
            }
            let score = (st / (var.sqrt() * t_norm)) as f32;
            if best.is_none_or(|b| score > b.0) {
                best = Some((score, (cx as u32, cy as u32)));
            }
        }
    }
    best
}
