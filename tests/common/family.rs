//! A family of missions of chosen sizes, for the generators' tests beyond the case study
//! (lint and synthesis of the FPGA core on every member): `vars` DBN variables (3 to 15),
//! hidden and sensor variables of `states` states (2 to 6), `scenarios` scenarios (2 to 10,
//! the last the emergency one) and, when asked, an MCDM with an external factor.
//!
//! Every member checks clean: a cue sensor with one state per flown scenario says which to
//! fly (so each is reachable), the health monitor's alarm says when to land, the other
//! variables are a persistent world, a chain of hidden variables under it and a few
//! sensors on the chain (few enough that the evidence combinations stay small). With
//! externals, a loaded fabric (`load = high`) takes a hardware placement's speed-up away,
//! so observing the factor moves placements (the core's lookup by it is exercised).

/// The size of a member.
#[derive(Clone, Copy, Debug)]
pub struct Shape {
    pub vars: usize,
    pub states: usize,
    pub scenarios: usize,
    pub externals: bool,
}

/// `n` positive probabilities in thousandths summing to exactly 1, uneven by `salt`.
fn row(n: usize, salt: usize) -> Vec<String> {
    let weights: Vec<usize> = (0..n).map(|j| 1 + (salt * 7 + j * 3) % 5).collect();
    let total: usize = weights.iter().sum();
    let mut parts: Vec<usize> = weights.iter().map(|w| w * 1000 / total).collect();
    parts[0] += 1000 - parts.iter().sum::<usize>();
    parts.iter().map(|p| format!("{:.3}", *p as f64 / 1000.0)).collect()
}

fn states(prefix: &str, n: usize) -> Vec<String> {
    (0..n).map(|k| format!("{prefix}{k}")).collect()
}

/// `var | parent { ... }` over the parent's `parent_states`, one uneven row each.
fn table(var: &str, parent: &str, own: &[String], parent_states: &[String], salt: usize) -> String {
    let mut s = format!("  {var} | {parent} {{\n");
    for (r, p) in parent_states.iter().enumerate() {
        let cells: Vec<String> = own.iter().zip(row(own.len(), salt + r)).map(|(x, q)| format!("{x} {q}")).collect();
        s += &format!("    {p}: {}\n", cells.join(" "));
    }
    s + "  }\n"
}

const HEAD: &str = "platform xc7z020 {\n  lut 53200\n  ff 106400\n  dsp 220\n  bram18 280\n  cpu_cores 2\n  clock 100 MHz\n  deadline 1000 ms\n}\n\nsignal health_monitor \"HM verdict\"\nsignal cue_signal\nsignal world_signal\n\n\
task motion_detection {\n  sw {\n    latency 78 ms\n  }\n  hw {\n    latency 35 ms\n    lut 13%\n    ff 7%\n    bram18 28%\n  }\n}\n\n\
task pose_estimation {\n  sw {\n    latency 252 ms\n  }\n  hw {\n    latency 127 ms\n    lut 9%\n    ff 2%\n    bram18 31%\n  }\n}\n\n\
task region_labeling {\n  sw {\n    latency 42 ms\n  }\n}\n\ntask emergency_landing {\n  sw {\n    latency 10 ms\n  }\n}\n\n";

const RUNS: [&str; 4] = [
    "motion_detection(front), pose_estimation(bottom)",
    "region_labeling(front)",
    "motion_detection(front), region_labeling(front)",
    "pose_estimation(bottom)",
];

/// The spec text of the member of `shape`.
pub fn spec(shape: Shape) -> String {
    let Shape { vars, states: n_states, scenarios, externals } = shape;
    assert!((3..=15).contains(&vars) && (2..=6).contains(&n_states) && (2..=10).contains(&scenarios));
    assert!(vars > 3 || scenarios == 2, "three variables leave no room for a cue");
    let flown = scenarios - 1;
    let mut s = format!(
        "mission family_v{vars}_s{n_states}_n{scenarios}{} {{\n  slice 1 s\n  horizon 10\n}}\n\n{HEAD}",
        if externals { "_x" } else { "" }
    );
    for k in 0..flown {
        s += &format!("scenario S{k} {{\n  run {}\n  priority {}\n}}\n\n", RUNS[k % RUNS.len()], k + 2);
    }
    s += "scenario Su {\n  run emergency_landing\n  priority 1\n  emergency\n}\n\n";
    let scen: Vec<String> = states("S", flown).into_iter().chain(["Su".to_string()]).collect();
    let cue = vars > 3;
    let modes = states("m", flown.max(2));
    // The variables past health, alarm, cue and decision: the world, then the chain.
    let extra = vars - if cue { 4 } else { 3 };
    let world = states("w", n_states);
    // Sensors on the chain while the evidence stays under 5,000 combinations.
    let mut combos = 2 * modes.len();
    let mut decls =
        String::from("network {\n  chance health {ok, failed}\n  sensor hm_alarm {off, on} reads health_monitor\n");
    let mut tables = String::from(
        "  initial health { ok 0.99 failed 0.01 }\n  health | health[t-1] {\n    ok: ok 0.995 failed 0.005\n    failed: {failed 1}\n  }\n  hm_alarm | health {\n    ok: {off 1}\n    failed: off 0.05 on 0.95\n  }\n",
    );
    if cue {
        decls += &format!("  sensor mode {{{}}} reads cue_signal\n", modes.join(", "));
        let cells: Vec<String> = modes.iter().zip(row(modes.len(), 0)).map(|(m, q)| format!("{m} {q}")).collect();
        tables += &format!("  mode {{ {} }}\n", cells.join(" "));
    }
    let mut parent = None::<String>;
    for e in 0..extra {
        let name = if e == 0 { "world".to_string() } else { format!("c{e}") };
        let own = if e == 0 { world.clone() } else { states(&format!("c{e}_"), n_states) };
        let sensor = e > 0 && e % 2 == 0 && combos * n_states <= 5000;
        let kind = if sensor { "sensor" } else { "chance" };
        let reads = if sensor { " reads world_signal" } else { "" };
        decls += &format!("  {kind} {name} {{{}}}{reads}\n", own.join(", "));
        match &parent {
            None => {
                let cells: Vec<String> = own.iter().zip(row(n_states, 1)).map(|(x, q)| format!("{x} {q}")).collect();
                tables += &format!("  initial world {{ {} }}\n", cells.join(" "));
                tables += &table("world", "world[t-1]", &own, &world, 2);
            }
            Some(p) => {
                let p_states = if p == "world" { world.clone() } else { states(&format!("{p}_"), n_states) };
                tables += &table(&name, p, &own, &p_states, e);
            }
        }
        if sensor {
            combos *= n_states;
        } else {
            parent = Some(name);
        }
    }
    decls += &format!("  decision scenario {{{}}}\n", scen.join(", "));
    if cue {
        tables += "  scenario | health, mode {\n";
        for (k, m) in modes.iter().enumerate() {
            tables += &format!("    ok, {m}: {{S{} 0.9 Su 0.1}}\n", k % flown);
        }
    } else {
        tables += "  scenario | health {\n    ok: {S0 0.9 Su 0.1}\n";
    }
    tables += if cue { "    failed, *: {Su 1}\n  }\n" } else { "    failed: {Su 1}\n  }\n" };
    s += &decls;
    s += "\n";
    s += &tables;
    s += "\n  failure hm_alarm = on\n}\n\n";
    s += if externals {
        "mcdm {\n  input scenario\n  external load {low, high}\n  subcriterion gain {high, low} from speedup {high 1.25}\n  criterion speedup {high, low} weight 0.5 utility {high 1 low 0}\n  criterion area {low, high} weight 0.5 utility {low 1 high 0} from area {high 0.35}\n  load { low 0.8 high 0.2 }\n  speedup | gain, load {\n    high, low: high 0.9 low 0.1\n    high, high: high 0.1 low 0.9\n    low, *: high 0.2 low 0.8\n  }\n}\n"
    } else {
        "mcdm {\n  input scenario\n  criterion speedup {high, low} weight 0.5 utility {high 1 low 0} from speedup {high 1.25}\n  criterion area {low, high} weight 0.5 utility {low 1 high 0} from area {high 0.35}\n}\n"
    };
    s
}

/// The members the FPGA tests lint and synthesise: every size limit reached by one of them.
pub const MEMBERS: [Shape; 6] = [
    Shape { vars: 3, states: 2, scenarios: 2, externals: false },
    Shape { vars: 6, states: 3, scenarios: 4, externals: true },
    Shape { vars: 9, states: 4, scenarios: 6, externals: false },
    Shape { vars: 12, states: 5, scenarios: 8, externals: true },
    Shape { vars: 13, states: 2, scenarios: 5, externals: true },
    Shape { vars: 15, states: 6, scenarios: 10, externals: true },
];
