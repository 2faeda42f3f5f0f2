//! Path planning on an occupancy grid derived from the ground image: breadth-first search
//! for a shortest 4-connected path (every step costs 1).

use super::GrayImage;
use std::collections::VecDeque;

/// A grid of free (`false`) and occupied (`true`) cells.
#[derive(Clone, Debug, PartialEq)]
pub struct Grid {
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// Row-major occupancy.
    pub occupied: Vec<bool>,
}

impl Grid {
    /// Cells of `cell` x `cell` pixels; a cell is occupied when its mean gray level is
    /// below `threshold` (obstacles are dark on the ground image).
    pub fn from_image(img: &GrayImage, cell: u32, threshold: u8) -> Grid {
        let cell = cell.max(1);
        let (w, h) = (img.width().div_ceil(cell) as usize, img.height().div_ceil(cell) as usize);
        let mut occupied = vec![false; w * h];
        for (k, o) in occupied.iter_mut().enumerate() {
            let (cx, cy) = ((k % w) as u32 * cell, (k / w) as u32 * cell);
            let (mut sum, mut n) = (0u64, 0u64);
            for y in cy..(cy + cell).min(img.height()) {
                for x in cx..(cx + cell).min(img.width()) {
                    sum += img.get_pixel(x, y)[0] as u64;
                    n += 1;
                }
            }
            *o = n > 0 && sum < threshold as u64 * n;
        }
        Grid { width: w, height: h, occupied }
    }

    fn free(&self, x: usize, y: usize) -> bool {
        x < self.width && y < self.height && !self.occupied[y * self.width + x]
    }
}

/// A shortest path from `from` to `to` (both included), or `None` when `to` cannot be
/// reached or either end is occupied.
pub fn bfs(grid: &Grid, from: (usize, usize), to: (usize, usize)) -> Option<Vec<(usize, usize)>> {
    if !grid.free(from.0, from.1) || !grid.free(to.0, to.1) {
        return None;
    }
    let w = grid.width;
    let mut prev = vec![usize::MAX; w * grid.height];
    let start = from.1 * w + from.0;
    prev[start] = start;
    let mut queue = VecDeque::from([from]);
    while let Some((x, y)) = queue.pop_front() {
        if (x, y) == to {
            let mut path = vec![to];
            let mut k = to.1 * w + to.0;
            while k != start {
                k = prev[k];
                path.push((k % w, k / w));
            }
            path.reverse();
            return Some(path);
        }
        let here = y * w + x;
        for (dx, dy) in [(1isize, 0isize), (-1, 0), (0, 1), (0, -1)] {
            let (nx, ny) = (x as isize + dx, y as isize + dy);
            if nx < 0 || ny < 0 {
                continue;
            }
            let (nx, ny) = (nx as usize, ny as usize);
            if grid.free(nx, ny) && prev[ny * w + nx] == usize::MAX {
                prev[ny * w + nx] = here;
                queue.push_back((nx, ny));
            }
        }
    }
    None
}
