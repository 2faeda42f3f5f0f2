//! Feasibility of a HW/SW placement: fabric resources and the slice deadline, in exact
//! rational arithmetic (percentages resolve against the device's real capacities).
//!
//! A placement assigns each of a scenario's tasks to fabric (HW) or the ARM cores (SW).
//! It fits when the HW tasks' fabric use plus the decision core's reservation is within
//! every resource of the platform (LUT, FF, DSP, BRAM18), and the slice latency is within
//! the deadline. The latency model: SW tasks share the platform's CPU cores; HW tasks run
//! side by side in fabric; the slice takes the longer of the two, plus the decision core's
//! latency.
//!
//! Reconfigurable regions (`model::regions`) are reserved in every placement; a task that
//! loads into one runs in the region's fabric, one task per region at a time. When the
//! region holds another bitstream the slice first loads the task's through the
//! configuration port: the fabric side then takes the loads plus the longest HW task.
//!
//! The SW schedule is decided exactly. Longest-processing-time first (each task to the
//! least-loaded core) is the fast path; it is a heuristic, so when it misses the deadline
//! the optimal makespan is computed by exhaustive search (few tasks per scenario), and the
//! fit says when the two differ. This is the one feasibility check: the engine's decision
//! and the `placement_fits` obligation both call `fit_loaded`.

use super::num::{Q, show};
use super::{Amount, Figure, FigureKind, Implementation, Model, Region, Resources, Scenario};
use num_traits::Zero;
use std::fmt;

/// Where a task runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Site {
    /// In fabric.
    Hw,
    /// On the ARM cores.
    Sw,
}

impl Site {
    /// `hw` or `sw`, as in the spec's placement patterns.
    pub fn name(self) -> &'static str {
        match self {
            Site::Hw => "hw",
            Site::Sw => "sw",
        }
    }
}

impl crate::model::Task {
    /// Its implementation at `site`, if it has one.
    pub fn implementation(&self, site: Site) -> Option<&Implementation> {
        match site {
            Site::Hw => self.hw.as_ref(),
            Site::Sw => self.sw.as_ref(),
        }
    }
}

/// A fabric resource.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Resource {
    /// Look-up tables.
    Lut,
    /// Flip-flops.
    Ff,
    /// DSP48E1 slices.
    Dsp,
    /// 18 Kb block RAMs.
    Bram18,
}

impl Resource {
    /// Every resource, in report order.
    pub const ALL: [Resource; 4] = [Resource::Lut, Resource::Ff, Resource::Dsp, Resource::Bram18];

    /// The name in reports.
    pub fn name(self) -> &'static str {
        match self {
            Resource::Lut => "LUT",
            Resource::Ff => "FF",
            Resource::Dsp => "DSP",
            Resource::Bram18 => "BRAM18",
        }
    }

    /// This resource of `r`.
    pub fn of<T>(self, r: &Resources<T>) -> &T {
        match self {
            Resource::Lut => &r.lut,
            Resource::Ff => &r.ff,
            Resource::Dsp => &r.dsp,
            Resource::Bram18 => &r.bram18,
        }
    }
}

/// Why a placement is not eligible.
// Reasons are built once per alternative when the decider is made, never per slice, so
// the size of the deadline variant costs nothing worth a box.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug, PartialEq)]
pub enum Infeasible {
    /// The pattern has a different number of sites than the scenario has tasks.
    Arity {
        /// Sites in the pattern.
        sites: usize,
        /// Tasks of the scenario.
        tasks: usize,
    },
    /// The task has no implementation on that side.
    NoImplementation {
        /// The task.
        task: String,
        /// The side asked for.
        site: Site,
    },
    /// The implementation declares no latency.
    NoLatency {
        /// The task.
        task: String,
        /// The side asked for.
        site: Site,
    },
    /// The HW tasks and the decision core need more of a resource than the device has.
    Overrun {
        /// The resource.
        resource: Resource,
        /// What the placement uses.
        used: Q,
        /// What the device has.
        capacity: u64,
    },
    /// Two tasks in fabric load into the same region, which holds one bitstream at a time.
    SharedRegion {
        /// The region.
        region: String,
        /// The two tasks.
        tasks: [String; 2],
    },
    /// The slice latency is above the deadline.
    Deadline {
        /// Slice latency (ms).
        latency_ms: Q,
        /// The platform's deadline (ms).
        deadline_ms: Q,
        /// The SW makespan (ms).
        sw_ms: Q,
        /// The CPU cores.
        cores: u32,
        /// The longest HW task (ms).
        hw_ms: Q,
        /// The decision core's latency (ms).
        core_ms: Q,
        /// The time loading partial bitstreams before the HW tasks run (ms).
        load_ms: Q,
    },
}

impl fmt::Display for Infeasible {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Infeasible::Arity { sites, tasks } => write!(f, "{sites} sites for {tasks} tasks"),
            Infeasible::NoImplementation { task, site } => {
                write!(f, "`{task}` has no {} implementation", site.name().to_uppercase())
            }
            Infeasible::NoLatency { task, site } => write!(f, "`{task}` has no {} latency", site.name().to_uppercase()),
            Infeasible::Overrun { resource, used, capacity } => {
                write!(f, "{} {} exceeds the device's {capacity}", resource.name(), show_amount(used))
            }
            Infeasible::SharedRegion { region, tasks: [a, b] } => {
                write!(f, "`{a}` and `{b}` both load into region `{region}`, which holds one at a time")
            }
            Infeasible::Deadline { latency_ms, deadline_ms, sw_ms, cores, hw_ms, core_ms, load_ms } => {
                let load =
                    if load_ms.is_zero() { String::new() } else { format!(" after {} ms of loads", show(load_ms)) };
                write!(
                    f,
                    "latency {} ms exceeds the {} ms deadline (SW {} ms on {cores} core(s), HW {} ms{load}, decision core {} ms)",
                    show(latency_ms),
                    show(deadline_ms),
                    show(sw_ms),
                    show(hw_ms),
                    show(core_ms)
                )
            }
        }
    }
}

/// A placement's cost and verdict.
#[derive(Clone, Debug, PartialEq)]
pub struct Fit {
    /// Fabric use including the decision core's reservation.
    pub fabric: Resources<Q>,
    /// Slice latency in milliseconds.
    pub latency_ms: Q,
    /// The LPT makespan, when the exact schedule is shorter and was used instead.
    pub lpt_ms: Option<Q>,
    /// Time spent loading partial bitstreams into regions before the HW tasks run (ms).
    pub load_ms: Q,
    /// The bitstreams it loads from what the regions held: (region, task).
    pub loads: Vec<(usize, usize)>,
    /// Why the placement is not eligible (empty when it fits).
    pub reasons: Vec<Infeasible>,
}

impl Fit {
    /// True when the placement is eligible.
    pub fn fits(&self) -> bool {
        self.reasons.is_empty()
    }

    /// Every reason, joined by `; `, or `None` when it fits.
    pub fn infeasible(&self) -> Option<String> {
        (!self.reasons.is_empty()).then(|| self.reasons.iter().map(ToString::to_string).collect::<Vec<_>>().join("; "))
    }
}

/// The sites of pattern `name` (`hw_sw` = first task in fabric, second on the cores).
pub fn parse_pattern(name: &str) -> Option<Vec<Site>> {
    name.split('_')
        .map(|p| match p {
            "hw" => Some(Site::Hw),
            "sw" => Some(Site::Sw),
            _ => None,
        })
        .collect()
}

/// Makespan of `latencies` on `cores` identical cores, longest processing time first.
pub fn lpt_makespan(latencies: &[Q], cores: u32) -> Q {
    let mut jobs = latencies.to_vec();
    jobs.sort_by(|a, b| b.cmp(a));
    let mut load = vec![Q::zero(); cores.max(1) as usize];
    for job in jobs {
        let least = (0..load.len()).min_by(|&a, &b| load[a].cmp(&load[b]).then(a.cmp(&b))).unwrap_or(0);
        load[least] += job;
    }
    load.into_iter().max().unwrap_or_else(Q::zero)
}

/// The most tasks `optimal_makespan` searches exhaustively.
pub const MAX_EXACT_TASKS: usize = 16;

/// The optimal makespan of `latencies` on `cores` identical cores, by branch and bound over
/// assignments (longest first; a task never goes to a second empty core, which removes the
/// cores' symmetry). `None` above `MAX_EXACT_TASKS` tasks.
pub fn optimal_makespan(latencies: &[Q], cores: u32) -> Option<Q> {
    if latencies.len() > MAX_EXACT_TASKS {
        return None;
    }
    let mut jobs = latencies.to_vec();
    jobs.sort_by(|a, b| b.cmp(a));
    let n_cores = (cores.max(1) as usize).min(jobs.len().max(1));
    let mut best = lpt_makespan(&jobs, n_cores as u32);
    let mut load = vec![Q::zero(); n_cores];
    fn search(jobs: &[Q], load: &mut [Q], current: &Q, best: &mut Q) {
        let Some((job, rest)) = jobs.split_first() else {
            if current < best {
                *best = current.clone();
            }
            return;
        };
        for c in 0..load.len() {
            if load[..c].iter().any(|l| l.is_zero()) && load[c].is_zero() {
                break;
            }
            let next = &load[c] + job;
            if next >= *best {
                continue;
            }
            let prev = std::mem::replace(&mut load[c], next);
            let cur = current.clone().max(load[c].clone());
            search(rest, load, &cur, best);
            load[c] = prev;
        }
    }
    search(&jobs, &mut load, &Q::zero(), &mut best);
    Some(best)
}

fn amount(f: &Option<Figure<Amount>>, capacity: u64) -> Q {
    f.as_ref().map_or_else(Q::zero, |f| f.value.resolve(capacity))
}

/// An implementation's fabric in whole units of the device `cap`.
pub fn fabric_of(imp: &Implementation, cap: &Resources<u64>) -> Resources<Q> {
    Resources {
        lut: amount(&imp.fabric.lut, cap.lut),
        ff: amount(&imp.fabric.ff, cap.ff),
        dsp: amount(&imp.fabric.dsp, cap.dsp),
        bram18: amount(&imp.fabric.bram18, cap.bram18),
    }
}

/// The placement's fabric tasks that load into a region: (region, task).
pub fn in_regions<'a>(
    model: &'a Model,
    scenario: &'a Scenario,
    sites: &'a [Site],
) -> impl Iterator<Item = (usize, usize)> + 'a {
    scenario.runs.iter().zip(sites).filter(|&(_, &s)| s == Site::Hw).filter_map(|(run, _)| {
        let region = model.tasks[run.task].hw.as_ref()?.region?;
        Some((region, run.task))
    })
}

/// The regions the placement `sites` of `scenario` loads from `loaded`: (region, task).
pub fn loads(model: &Model, scenario: &Scenario, sites: &[Site], loaded: &[Option<usize>]) -> Vec<(usize, usize)> {
    in_regions(model, scenario, sites).filter(|&(r, t)| loaded.get(r).copied().flatten() != Some(t)).collect()
}

/// Milliseconds to load task `task`'s partial bitstream through the configuration port.
pub fn load_ms(model: &Model, task: usize) -> Q {
    let bytes = model.tasks[task].hw.as_ref().and_then(|h| h.bitstream_bytes.as_ref()).map(|b| &b.value);
    match (bytes, &model.platform.config_port_bps) {
        (Some(b), Some(bps)) if !bps.is_zero() => b * Q::from_integer(1000.into()) / bps,
        _ => Q::zero(),
    }
}

/// A region's fabric in whole units of the device `cap`.
pub fn region_fabric(r: &Region, cap: &Resources<u64>) -> Resources<Q> {
    let imp = Implementation { fabric: r.fabric.clone(), ..Implementation::default() };
    fabric_of(&imp, cap)
}

/// Shows a rational count as a decimal with at most two places (e.g. `201.2`).
pub fn show_amount(q: &Q) -> String {
    let f = super::num::to_f64(q);
    let s = format!("{f:.2}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// Evaluates `sites` (one per task of `scenario`, in `run` order) on the model's platform,
/// as if every region held what the placement needs (no load time).
pub fn fit(model: &Model, scenario: &Scenario, sites: &[Site]) -> Fit {
    fit_loaded(model, scenario, sites, None)
}

/// The fabric reserved in every placement: the decision core and every region.
fn reserved(model: &Model) -> Resources<Q> {
    let cap = &model.platform.capacity;
    let mut fabric = fabric_of(&model.decision_core, cap);
    for r in &model.platform.regions {
        add(&mut fabric, &region_fabric(r, cap));
    }
    fabric
}

fn add(to: &mut Resources<Q>, f: &Resources<Q>) {
    to.lut += &f.lut;
    to.ff += &f.ff;
    to.dsp += &f.dsp;
    to.bram18 += &f.bram18;
}

/// Two fabric tasks of the placement that share a region, if any.
fn shared_region(model: &Model, scenario: &Scenario, sites: &[Site]) -> Option<Infeasible> {
    let placed: Vec<(usize, usize)> = in_regions(model, scenario, sites).collect();
    let (k, &(r, b)) = placed.iter().enumerate().find(|(k, (r, _))| placed[..*k].iter().any(|(q, _)| q == r))?;
    let a = placed[..k].iter().find(|(q, _)| *q == r)?.1;
    let tasks = [model.tasks[a].name.clone(), model.tasks[b].name.clone()];
    Some(Infeasible::SharedRegion { region: model.platform.regions[r].name.clone(), tasks })
}

/// Evaluates `sites` of `scenario` when the regions hold `loaded` (`None`: whatever the
/// placement needs): the fabric tasks of a region that holds another wait for its load.
pub fn fit_loaded(model: &Model, scenario: &Scenario, sites: &[Site], loaded: Option<&[Option<usize>]>) -> Fit {
    let cap = &model.platform.capacity;
    let core = &model.decision_core;
    let mut reasons = Vec::new();
    let mut fabric = reserved(model);
    let loads = loaded.map_or_else(Vec::new, |l| loads(model, scenario, sites, l));
    let load_ms: Q = loads.iter().map(|&(_, t)| load_ms(model, t)).sum();
    let mut sw = Vec::new();
    let mut hw = Q::zero();
    if sites.len() != scenario.runs.len() {
        reasons.push(Infeasible::Arity { sites: sites.len(), tasks: scenario.runs.len() });
    }
    for (run, &site) in scenario.runs.iter().zip(sites) {
        let task = &model.tasks[run.task];
        let Some(imp) = task.implementation(site) else {
            reasons.push(Infeasible::NoImplementation { task: task.name.clone(), site });
            continue;
        };
        let Some(latency) = imp.latency_ms.as_ref().map(|f| f.value.clone()) else {
            reasons.push(Infeasible::NoLatency { task: task.name.clone(), site });
            continue;
        };
        match site {
            Site::Hw => {
                // A region's task runs in the region's reserved fabric.
                if imp.region.is_none() {
                    add(&mut fabric, &fabric_of(imp, cap));
                }
                hw = hw.max(latency);
            }
            Site::Sw => sw.push(latency),
        }
    }
    reasons.extend(shared_region(model, scenario, sites));
    for resource in Resource::ALL {
        let (used, have) = (resource.of(&fabric), *resource.of(cap));
        if *used > Q::from_integer(have.into()) {
            reasons.push(Infeasible::Overrun { resource, used: used.clone(), capacity: have });
        }
    }
    let cores = model.platform.cpu_cores;
    let core_ms = core.latency_ms.as_ref().map_or_else(Q::zero, |f| f.value.clone());
    let deadline = &model.platform.deadline_ms;
    // Loads go through the one port before the fabric runs; the cores run meanwhile.
    let slice = |sw_ms: &Q| sw_ms.clone().max(&load_ms + &hw) + core_ms.clone();
    let mut sw_ms = lpt_makespan(&sw, cores);
    let mut lpt_ms = None;
    if slice(&sw_ms) > *deadline
        && let Some(opt) = optimal_makespan(&sw, cores).filter(|opt| *opt < sw_ms)
    {
        lpt_ms = Some(std::mem::replace(&mut sw_ms, opt));
    }
    let latency_ms = slice(&sw_ms);
    if latency_ms > *deadline {
        reasons.push(Infeasible::Deadline {
            latency_ms: latency_ms.clone(),
            deadline_ms: deadline.clone(),
            sw_ms,
            cores,
            hw_ms: hw,
            core_ms,
            load_ms: load_ms.clone(),
        });
    }
    Fit { fabric, latency_ms, lpt_ms, load_ms, loads, reasons }
}

/// The `energy` figure: the tasks' energies where they run, the decision core's, and the
/// declared energy of each load.
fn energy(model: &Model, scenario: &Scenario, sites: &[Site], placed: &Fit) -> Option<Q> {
    // The decision core runs in every slice; its energy, when declared, counts too.
    let mut sum = model.decision_core.energy_mj.as_ref().map_or_else(Q::zero, |e| e.value.clone());
    // A load costs its declared energy too.
    for &(_, t) in &placed.loads {
        sum += model.tasks[t]
            .hw
            .as_ref()
            .and_then(|h| h.load_energy_mj.as_ref())
            .map_or_else(Q::zero, |e| e.value.clone());
    }
    for (run, &site) in scenario.runs.iter().zip(sites) {
        let task = &model.tasks[run.task];
        let imp = task.implementation(site)?;
        sum += &imp.energy_mj.as_ref()?.value;
    }
    Some(sum)
}

/// A placement's figure, exact (LANGUAGE.md, "Derived criteria"); `None` where it is
/// undefined (an implementation without the figure, or fabric used where none is free).
///
/// - `latency`: the slice latency (`fit.latency_ms`).
/// - `speedup`: the scenario's slice latency with every task in SW (HW where it has no SW)
///   over this placement's; 1 when this placement's is 0.
/// - `area`: the largest share, over LUT, FF, DSP and BRAM18, of what the decision core
///   leaves free that the placement's HW tasks take.
/// - `energy`: the sum of the tasks' energies per slice (mJ) where they run.
/// - `efficiency`: (speedup - 1) / area, the speed-up gained per share of fabric; 0 when
///   nothing is in fabric.
pub fn figure(model: &Model, scenario: &Scenario, sites: &[Site], placed: &Fit, kind: FigureKind) -> Option<Q> {
    match kind {
        FigureKind::Latency => Some(placed.latency_ms.clone()),
        FigureKind::Reconfiguration => Some(placed.load_ms.clone()),
        FigureKind::Speedup => {
            let base: Vec<Site> = scenario
                .runs
                .iter()
                .map(|r| if model.tasks[r.task].sw.is_some() { Site::Sw } else { Site::Hw })
                .collect();
            let base = fit(model, scenario, &base).latency_ms;
            Some(if placed.latency_ms.is_zero() { Q::from_integer(1.into()) } else { base / &placed.latency_ms })
        }
        FigureKind::Area => {
            let cap = &model.platform.capacity;
            let core = fabric_of(&model.decision_core, cap);
            let mut share = Q::zero();
            for r in Resource::ALL {
                let used = r.of(&placed.fabric) - r.of(&core);
                let free = Q::from_integer((*r.of(cap)).into()) - r.of(&core);
                if used.is_zero() {
                    continue;
                }
                if free <= Q::zero() {
                    return None;
                }
                share = share.max(used / free);
            }
            Some(share)
        }
        FigureKind::Energy => energy(model, scenario, sites, placed),
        FigureKind::Efficiency => {
            let speedup = figure(model, scenario, sites, placed, FigureKind::Speedup)?;
            let area = figure(model, scenario, sites, placed, FigureKind::Area)?;
            Some(if area.is_zero() { Q::zero() } else { (speedup - Q::from_integer(1.into())) / area })
        }
        FigureKind::Headroom => {
            // A task of zero latency keeps up with anything; with no other task the figure
            // is undefined rather than an arbitrary large number.
            let mut least: Option<Q> = None;
            for (run, &site) in scenario.runs.iter().zip(sites) {
                let task = &model.tasks[run.task];
                let imp = task.implementation(site)?;
                let latency = &imp.latency_ms.as_ref()?.value;
                if latency.is_zero() {
                    continue;
                }
                let period = task.period_ms.as_ref().map_or(&model.mission.slice_ms, |p| &p.value);
                let h = period / latency;
                least = Some(match least {
                    Some(l) if l <= h => l,
                    _ => h,
                });
            }
            least
        }
    }
}
