//! Feasibility of a HW/SW placement: fabric resources and the slice deadline, in exact
//! rational arithmetic (percentages resolve against the device's real capacities).
//!
//! A placement assigns each of a scenario's tasks to fabric (HW) or the ARM cores (SW).
//! It fits when the HW tasks' fabric use plus the decision core's reservation is within
//! every resource of the platform (LUT, FF, DSP, BRAM18), and the slice latency is within
//! the deadline. The latency model: SW tasks share the platform's CPU cores, scheduled
//! longest-processing-time first (each task to the least-loaded core); HW tasks run side by
//! side in fabric; the slice takes the longer of the two, plus the decision core's latency.

use crate::model::num::{Q, show};
use crate::model::{Amount, Figure, Implementation, Model, Resources, Scenario};
use num_traits::Zero;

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

/// A placement's cost and verdict.
#[derive(Clone, Debug, PartialEq)]
pub struct Fit {
    /// Fabric use including the decision core's reservation.
    pub fabric: Resources<Q>,
    /// Slice latency in milliseconds.
    pub latency_ms: Q,
    /// Why the placement is not eligible, if it is not (every reason, joined by `; `).
    pub infeasible: Option<String>,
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

fn amount(f: &Option<Figure<Amount>>, capacity: u64) -> Q {
    f.as_ref().map_or_else(Q::zero, |f| f.value.resolve(capacity))
}

fn fabric_of(imp: &Implementation, cap: &Resources<u64>) -> Resources<Q> {
    Resources {
        lut: amount(&imp.fabric.lut, cap.lut),
        ff: amount(&imp.fabric.ff, cap.ff),
        dsp: amount(&imp.fabric.dsp, cap.dsp),
        bram18: amount(&imp.fabric.bram18, cap.bram18),
    }
}

/// Shows a rational count as a decimal with at most two places (e.g. `201.2`).
pub fn show_amount(q: &Q) -> String {
    let f = crate::model::num::to_f64(q);
    let s = format!("{f:.2}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// Evaluates `sites` (one per task of `scenario`, in `run` order) on the model's platform.
pub fn fit(model: &Model, scenario: &Scenario, sites: &[Site]) -> Fit {
    let cap = &model.platform.capacity;
    let core = &model.decision_core;
    let mut reasons = Vec::new();
    let mut fabric = fabric_of(core, cap);
    let mut sw = Vec::new();
    let mut hw = Q::zero();
    if sites.len() != scenario.runs.len() {
        reasons.push(format!("{} sites for {} tasks", sites.len(), scenario.runs.len()));
    }
    for (run, &site) in scenario.runs.iter().zip(sites) {
        let task = &model.tasks[run.task];
        let imp = match site {
            Site::Hw => task.hw.as_ref(),
            Site::Sw => task.sw.as_ref(),
        };
        let Some(imp) = imp else {
            reasons.push(format!("`{}` has no {} implementation", task.name, site.name().to_uppercase()));
            continue;
        };
        let Some(latency) = imp.latency_ms.as_ref().map(|f| f.value.clone()) else {
            reasons.push(format!("`{}` has no {} latency", task.name, site.name().to_uppercase()));
            continue;
        };
        match site {
            Site::Hw => {
                let f = fabric_of(imp, cap);
                fabric.lut += f.lut;
                fabric.ff += f.ff;
                fabric.dsp += f.dsp;
                fabric.bram18 += f.bram18;
                hw = hw.max(latency);
            }
            Site::Sw => sw.push(latency),
        }
    }
    for (name, used, have) in [
        ("LUT", &fabric.lut, cap.lut),
        ("FF", &fabric.ff, cap.ff),
        ("DSP", &fabric.dsp, cap.dsp),
        ("BRAM18", &fabric.bram18, cap.bram18),
    ] {
        if *used > Q::from_integer(have.into()) {
            reasons.push(format!("{name} {} exceeds the device's {have}", show_amount(used)));
        }
    }
    let sw_ms = lpt_makespan(&sw, model.platform.cpu_cores);
    let core_ms = core.latency_ms.as_ref().map_or_else(Q::zero, |f| f.value.clone());
    let latency_ms = sw_ms.clone().max(hw.clone()) + core_ms.clone();
    let deadline = &model.platform.deadline_ms;
    if latency_ms > *deadline {
        reasons.push(format!(
            "latency {} ms exceeds the {} ms deadline (SW {} ms on {} core(s), HW {} ms, decision core {} ms)",
            show(&latency_ms),
            show(deadline),
            show(&sw_ms),
            model.platform.cpu_cores,
            show(&hw),
            show(&core_ms)
        ));
    }
    Fit { fabric, latency_ms, infeasible: (!reasons.is_empty()).then(|| reasons.join("; ")) }
}
