//! What the reconfigurable regions hold between slices, and what a placement costs to load.
//!
//! A configuration names, per region, the task whose partial bitstream it holds. At
//! take-off each region holds the first task (in declaration order) that loads into it: the
//! boot image configures it. A placement that puts a region's task in fabric needs that
//! task loaded: when the region holds another, the slice loads the bitstream through the
//! configuration port first, and the region holds the task afterwards. A placement that
//! runs the task on the cores leaves the region as it is. Configurations are numbered in
//! mixed radix over the regions (digit k = the region's k-th task), so the engine's state
//! is one number, take-off is configuration 0, and a spec without regions has only it.

use super::placement::{Site, in_regions};
use super::{Model, Scenario};

/// Per region, the task it holds (an index into `Model::tasks`).
pub type Loaded = Vec<Option<usize>>;

/// The configurations of a model's regions.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Configurations {
    /// Per region, the tasks that load into it, in declaration order.
    hosted: Vec<Vec<usize>>,
}

impl Configurations {
    /// The regions of `model` and the tasks each can hold.
    pub fn of(model: &Model) -> Configurations {
        let hosted = (0..model.platform.regions.len())
            .map(|r| {
                (0..model.tasks.len())
                    .filter(|&t| model.tasks[t].hw.as_ref().and_then(|h| h.region) == Some(r))
                    .collect()
            })
            .collect();
        Configurations { hosted }
    }

    /// How many configurations there are (1 without regions).
    pub fn count(&self) -> usize {
        self.hosted.iter().map(|h| h.len().max(1)).product()
    }

    /// The number of `loaded`.
    pub fn index(&self, loaded: &[Option<usize>]) -> usize {
        self.hosted.iter().zip(loaded).rev().fold(0, |acc, (h, l)| {
            let digit = l.and_then(|t| h.iter().position(|&x| x == t)).unwrap_or(0);
            acc * h.len().max(1) + digit
        })
    }

    /// The configuration numbered `index` (a region no task loads into holds nothing).
    pub fn decode(&self, mut index: usize) -> Loaded {
        self.hosted
            .iter()
            .map(|h| {
                let radix = h.len().max(1);
                let digit = index % radix;
                index /= radix;
                h.get(digit).copied()
            })
            .collect()
    }

    /// What the regions hold after the placement `sites` of `scenario` ran from `loaded`.
    pub fn after(&self, model: &Model, scenario: &Scenario, sites: &[Site], loaded: &[Option<usize>]) -> Loaded {
        let mut next = loaded.to_vec();
        next.resize(self.hosted.len(), None);
        for (r, t) in in_regions(model, scenario, sites) {
            next[r] = Some(t);
        }
        next
    }
}

/// What a configuration holds, as reports write it: `rp0=pose_estimation rp1=-`.
pub fn describe(model: &Model, loaded: &[Option<usize>]) -> String {
    model
        .platform
        .regions
        .iter()
        .zip(loaded)
        .map(|(r, t)| format!("{}={}", r.name, t.map_or("-", |t| model.tasks[t].name.as_str())))
        .collect::<Vec<_>>()
        .join(" ")
}
