//! Binary patch descriptors (BRIEF-style: 256 intensity comparisons in a smoothed 31x31
//! patch, the pairs drawn once from a fixed seed) and matching by Hamming distance with
//! Lowe's ratio test.

use super::harris::Corner;
use super::{GrayImage, Map, blur5};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

/// Half-size of the descriptor patch.
pub const PATCH: i32 = 15;

/// A 256-bit descriptor.
pub type Descriptor = [u64; 4];

fn pairs() -> Vec<(i32, i32, i32, i32)> {
    // A fixed seed: descriptors must be comparable across runs and machines.
    let mut rng = StdRng::seed_from_u64(0x5eed_b21e);
    (0..256)
        .map(|_| {
            let mut c = || rng.random_range(-PATCH..=PATCH);
            (c(), c(), c(), c())
        })
        .collect()
}

/// Descriptors of `corners` (which must lie at least `PATCH` pixels inside the image;
/// the Harris border default guarantees it). Corners too near the border are skipped.
pub fn describe(img: &GrayImage, corners: &[Corner]) -> Vec<(Corner, Descriptor)> {
    let smooth = blur5(&Map::from_gray(img));
    let pairs = pairs();
    let (w, h) = (smooth.width as i32, smooth.height as i32);
    corners
        .iter()
        .filter(|c| {
            let (x, y) = (c.x as i32, c.y as i32);
            x >= PATCH && y >= PATCH && x < w - PATCH && y < h - PATCH
        })
        .map(|c| {
            let mut d = [0u64; 4];
            for (bit, &(x1, y1, x2, y2)) in pairs.iter().enumerate() {
                let a = smooth.at((c.x as i32 + x1) as usize, (c.y as i32 + y1) as usize);
                let b = smooth.at((c.x as i32 + x2) as usize, (c.y as i32 + y2) as usize);
                if a < b {
                    d[bit / 64] |= 1 << (bit % 64);
                }
            }
            (*c, d)
        })
        .collect()
}

/// Hamming distance.
pub fn distance(a: &Descriptor, b: &Descriptor) -> u32 {
    a.iter().zip(b).map(|(x, y)| (x ^ y).count_ones()).sum()
}

/// The nearest of `among` to `d` by Hamming distance: (its index, its distance, the
/// second-nearest's distance); distances are `u32::MAX` when there is none.
pub fn nearest_two<'a>(d: &Descriptor, among: impl Iterator<Item = &'a Descriptor>) -> (usize, u32, u32) {
    let (mut best, mut second, mut at) = (u32::MAX, u32::MAX, 0);
    for (j, db) in among.enumerate() {
        let dist = distance(d, db);
        if dist < best {
            second = best;
            best = dist;
            at = j;
        } else if dist < second {
            second = dist;
        }
    }
    (at, best, second)
}

/// Matches `a` to `b`: for each descriptor of `a`, its nearest in `b` when the nearest is
/// clearly better than the second (distance < ratio * second). Returns index pairs.
pub fn match_ratio(a: &[(Corner, Descriptor)], b: &[(Corner, Descriptor)], ratio: f32) -> Vec<(usize, usize)> {
    a.iter()
        .enumerate()
        .filter_map(|(i, (_, da))| {
            let (at, best, second) = nearest_two(da, b.iter().map(|(_, d)| d));
            (best != u32::MAX && (best as f32) < ratio * second as f32).then_some((i, at))
        })
        .collect()
}
