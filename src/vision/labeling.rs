//! Region labeling: thresholding, then connected components with 8-connectivity by a
//! two-pass scan with union-find (the decision-tree neighbourhood of Wu, Otoo and Suzuki:
//! when the pixel above is set, it already joins every other labelled neighbour).
//!
//! Labels are 1..=n in order of each region's first pixel in raster order; 0 is background.
//! Per region: area, bounding box and centroid.

use super::GrayImage;

/// One connected region.
#[derive(Clone, Debug, PartialEq)]
pub struct Region {
    /// Its label (1-based).
    pub label: u32,
    /// Pixels.
    pub area: u32,
    /// Bounding box: min x, min y, max x, max y (inclusive).
    pub bbox: [u32; 4],
    /// Centroid (x, y).
    pub centroid: (f64, f64),
}

/// The labels and regions of a binary image.
#[derive(Clone, Debug, PartialEq)]
pub struct Labels {
    /// Width.
    pub width: u32,
    /// Height.
    pub height: u32,
    /// One label per pixel, row-major.
    pub labels: Vec<u32>,
    /// Regions by label (`regions[k]` has label k + 1).
    pub regions: Vec<Region>,
}

impl Labels {
    /// The largest region (the obstacle in S1), ties to the smaller label.
    pub fn largest(&self) -> Option<&Region> {
        self.regions.iter().max_by(|a, b| a.area.cmp(&b.area).then(b.label.cmp(&a.label)))
    }
}

/// Pixels at or above `threshold` become foreground (255).
pub fn threshold(img: &GrayImage, threshold: u8) -> GrayImage {
    let px = img.as_raw().iter().map(|&p| if p >= threshold { 255 } else { 0 }).collect();
    GrayImage::from_raw(img.width(), img.height(), px).expect("same size")
}

fn find(parent: &mut [u32], mut x: u32) -> u32 {
    while parent[x as usize] != x {
        // Path halving: every other node points to its grandparent.
        let p = parent[x as usize];
        parent[x as usize] = parent[p as usize];
        x = parent[x as usize];
    }
    x
}

/// Joins two sets; the smaller root wins, so a root is its set's first provisional label.
fn union(parent: &mut [u32], a: u32, b: u32) -> u32 {
    let (ra, rb) = (find(parent, a), find(parent, b));
    let (lo, hi) = if ra < rb { (ra, rb) } else { (rb, ra) };
    parent[hi as usize] = lo;
    lo
}

/// Final labels of the provisional ones: roots numbered in increasing order (= order of
/// first appearance), every other label its root's number; and how many there are.
fn final_labels(parent: &mut [u32]) -> (Vec<u32>, u32) {
    let mut final_of = vec![0u32; parent.len()];
    let mut n = 0u32;
    for k in 1..parent.len() as u32 {
        let r = find(parent, k);
        if r == k {
            n += 1;
            final_of[k as usize] = n;
        } else {
            final_of[k as usize] = final_of[r as usize];
        }
    }
    (final_of, n)
}

/// Labels the nonzero pixels of `binary` (8-connectivity).
pub fn label(binary: &GrayImage) -> Labels {
    let (w, h) = (binary.width() as usize, binary.height() as usize);
    let px = binary.as_raw();
    let mut labels = vec![0u32; w * h];
    // Provisional label 0 is the background; parent[0] = 0.
    let mut parent: Vec<u32> = vec![0];
    for y in 0..h {
        for x in 0..w {
            let i = y * w + x;
            if px[i] == 0 {
                continue;
            }
            let get = |dx: isize, dy: isize, labels: &[u32]| -> u32 {
                let (xx, yy) = (x as isize + dx, y as isize + dy);
                if xx < 0 || yy < 0 || xx >= w as isize { 0 } else { labels[yy as usize * w + xx as usize] }
            };
            let n = get(0, -1, &labels);
            let l = if n != 0 {
                n
            } else {
                let (ne, nw, wl) = (get(1, -1, &labels), get(-1, -1, &labels), get(-1, 0, &labels));
                match (ne != 0, nw != 0 || wl != 0) {
                    (true, true) => union(&mut parent, ne, if wl != 0 { wl } else { nw }),
                    (true, false) => ne,
                    (false, true) => {
                        if wl != 0 {
                            wl
                        } else {
                            nw
                        }
                    }
                    (false, false) => {
                        let next = parent.len() as u32;
                        parent.push(next);
                        next
                    }
                }
            };
            labels[i] = l;
        }
    }
    let (final_of, n) = final_labels(&mut parent);
    let mut acc = vec![(0u32, [u32::MAX, u32::MAX, 0u32, 0u32], 0u64, 0u64); n as usize];
    for y in 0..h {
        for x in 0..w {
            let i = y * w + x;
            let l = final_of[labels[i] as usize];
            labels[i] = l;
            if l != 0 {
                let a = &mut acc[l as usize - 1];
                a.0 += 1;
                a.1[0] = a.1[0].min(x as u32);
                a.1[1] = a.1[1].min(y as u32);
                a.1[2] = a.1[2].max(x as u32);
                a.1[3] = a.1[3].max(y as u32);
                a.2 += x as u64;
                a.3 += y as u64;
            }
        }
    }
    let regions = acc
        .into_iter()
        .enumerate()
        .map(|(k, (area, bbox, sx, sy))| Region {
            label: k as u32 + 1,
            area,
            bbox,
            centroid: (sx as f64 / area as f64, sy as f64 / area as f64),
        })
        .collect();
    Labels { width: w as u32, height: h as u32, labels, regions }
}
