//! HLS-ready C99 of the fixed-point decision core, generated from a bundle in Q1.N: the
//! slice plans as straight-line forward and adjoint passes (one statement per node), the
//! tables as `static const` arrays, and the rest of `Mission::step` (indicators, the
//! fail-safe's consistent part, normalisation by one reciprocal, prediction, ranking, rules,
//! placement lookup by the MCDM's external factors) as bounded loops. No allocation, fixed-width integers only, and the
//! arithmetic of `compiled::fixed::Q` exactly (128-bit products and quotients built from
//! 64-bit halves, so no compiler extension is needed). Plus a testbench that runs the
//! golden vectors (`sortie vectors`) and exits non-zero on the first mismatch.

use super::fill;
use crate::compiled::bundle::Bundle;
use crate::compiled::filter::PlanRef;
use crate::compiled::fixed::Q;
use crate::compiled::mission::{Mission, Placement, Scenarios};
use crate::compiled::{ABSENT, Node};
use std::fmt::Write;

/// The generated files.
pub struct Hls {
    /// `decision_core.h`.
    pub header: String,
    /// `decision_core.c`.
    pub source: String,
    /// `tb.c`.
    pub testbench: String,
}

fn array(out: &mut String, ty: &str, name: &str, xs: impl IntoIterator<Item = String>) {
    let xs: Vec<String> = xs.into_iter().collect();
    // C99 has no empty arrays: a table with no entries gets one unused zero.
    let body = if xs.is_empty() { "0".to_string() } else { xs.join(", ") };
    let _ = writeln!(out, "static const {ty} {name}[{}] = {{{body}}};", xs.len().max(1));
}

/// One plan as a forward and an adjoint function.
fn plan_functions<const N: u32>(out: &mut String, name: &str, p: &PlanRef<'_, Q<N>>) {
    let n = p.nodes.len();
    let _ = writeln!(out, "\n/* The {name} plan: {n} nodes in topological order, by level. */");
    let _ = writeln!(out, "static void {name}_forward(const uint64_t *ind, const uint64_t *belief, uint64_t *v) {{");
    let _ = writeln!(out, "    (void)ind;\n    (void)belief;");
    for (k, node) in p.nodes.iter().enumerate() {
        let rhs = match *node {
            Node::Zero => "0".to_string(),
            Node::One => "Q_ONE".to_string(),
            Node::Param(i) => format!("0x{:x}u /* p{i} */", p.params[i as usize].0),
            Node::Indicator(i) => format!("ind[{i}]"),
            Node::Belief(i) => format!("belief[{i}]"),
            Node::Add(a, b) => format!("v[{a}] + v[{b}]"),
            Node::Mul(a, b) => format!("q_mul(v[{a}], v[{b}])"),
        };
        let _ = writeln!(out, "    v[{k}] = {rhs};");
    }
    let _ = writeln!(out, "}}\n");
    let _ = writeln!(out, "static void {name}_backward(const uint64_t *v, uint64_t *d) {{");
    let _ = writeln!(out, "    for (int k = 0; k < {n}; k++) d[k] = 0;");
    let _ = writeln!(out, "    d[{}] = Q_ONE;", p.root);
    // The order of `compiled::backward`: from the root down, operand a before b.
    for k in (0..=p.root as usize).rev() {
        match p.nodes[k] {
            Node::Add(a, b) => {
                let _ = writeln!(out, "    d[{a}] += d[{k}];\n    d[{b}] += d[{k}];");
            }
            Node::Mul(a, b) => {
                let _ = writeln!(out, "    d[{a}] += q_mul(d[{k}], v[{b}]);\n    d[{b}] += q_mul(d[{k}], v[{a}]);");
            }
            _ => {}
        }
    }
    let _ = writeln!(out, "}}");
    array(out, "uint32_t", &format!("{name}_indicator_node"), p.indicator_node.iter().map(|&x| format!("0x{x:x}u")));
    array(out, "uint32_t", &format!("{name}_outputs"), p.outputs.iter().map(|x| x.to_string()));
    let _ = writeln!(out, "#define {}_ROOT {}\n#define {}_NODES {n}", name.to_uppercase(), p.root, name.to_uppercase());
}

const ARITHMETIC: &str = r#"
/* Q1.N arithmetic, exactly as `compiled::fixed::Q`: products and quotients rounded to
   nearest (ties up) in 128 bits, saturating to UINT64_MAX when the result does not fit. */
static uint64_t q_mul(uint64_t a, uint64_t b) {
    uint64_t a0 = a & 0xffffffffu, a1 = a >> 32, b0 = b & 0xffffffffu, b1 = b >> 32;
    uint64_t p00 = a0 * b0, p01 = a0 * b1, p10 = a1 * b0, p11 = a1 * b1;
    uint64_t mid = (p00 >> 32) + (p01 & 0xffffffffu) + (p10 & 0xffffffffu);
    uint64_t lo = (mid << 32) | (p00 & 0xffffffffu);
    uint64_t hi = p11 + (p01 >> 32) + (p10 >> 32) + (mid >> 32);
    uint64_t lo2 = lo + Q_HALF;
    hi += lo2 < lo;
    if (hi >> Q_FRAC) return UINT64_MAX;
    return (hi << (64 - Q_FRAC)) | (lo2 >> Q_FRAC);
}

/* ((a << N) + b / 2) / b by restoring division over 128 bits. */
static uint64_t q_div(uint64_t a, uint64_t b) {
    if (b == 0) return UINT64_MAX;
    uint64_t hi = a >> (64 - Q_FRAC), lo = a << Q_FRAC;
    uint64_t add = b >> 1;
    lo += add;
    hi += lo < add;
    uint64_t qhi = 0, qlo = 0, r = 0;
    for (int i = 127; i >= 0; i--) {
        uint64_t bit = i >= 64 ? (hi >> (i - 64)) & 1 : (lo >> i) & 1;
        uint64_t top = r >> 63;
        r = (r << 1) | bit;
        if (top || r >= b) {
            r -= b;
            if (i >= 64) qhi |= (uint64_t)1 << (i - 64); else qlo |= (uint64_t)1 << i;
        }
    }
    return qhi ? UINT64_MAX : qlo;
}
"#;

const STEP: &str = r#"
/* Indicators for evidence (-1 = unobserved), then the forward pass: P(e_t | past). */
static uint64_t evidence_mass(int t, const int32_t *ev, const uint64_t *belief, uint64_t *ind, uint64_t *v) {
    for (int x = 0; x < SORTIE_VARS; x++) {
        int end = x + 1 < SORTIE_VARS ? (int)indicator_offset[x + 1] : SORTIE_INDICATORS;
        for (int k = (int)indicator_offset[x]; k < end; k++)
            ind[k] = (ev[x] < 0 || ev[x] == k - (int)indicator_offset[x]) ? Q_ONE : 0;
    }
    if (t == 0) { initial_forward(ind, belief, v); return v[INITIAL_ROOT]; }
    transition_forward(ind, belief, v);
    return v[TRANSITION_ROOT];
}

int sortie_fpga_slice(int t, const int32_t ev[SORTIE_VARS], const int32_t *ext,
                      uint64_t belief[SORTIE_INTERFACE], {STATE_PARAM}sortie_fpga_out *out) {
    static uint64_t v[SORTIE_NODES], d[SORTIE_NODES], ind[SORTIE_INDICATORS], marg[SORTIE_INDICATORS];
    int32_t kept[SORTIE_VARS];
{STATE_CHECK}    for (int x = 0; x < SORTIE_VARS; x++)
        if (ev[x] < -1 || (ev[x] >= 0 && ev[x] >= (int)((x + 1 < SORTIE_VARS ? indicator_offset[x + 1] : SORTIE_INDICATORS) - indicator_offset[x])))
            return -1;
    uint64_t pe = evidence_mass(t, ev, belief, ind, v);
    out->fail_safe = 0;
    if (pe == 0) {
        /* Fail safe: declared failures first, then every other observation in variable
           order, each kept while the kept evidence stays possible. */
        out->fail_safe = 1;
        for (int x = 0; x < SORTIE_VARS; x++) kept[x] = -1;
        for (int k = 0; k < SORTIE_FAILURES + SORTIE_VARS; k++) {
            int x = k < SORTIE_FAILURES ? (int)failures[2 * k] : k - SORTIE_FAILURES;
            if (ev[x] < 0 || kept[x] >= 0) continue;
            if (k < SORTIE_FAILURES && ev[x] != (int32_t)failures[2 * k + 1]) continue;
            kept[x] = ev[x];
            if (evidence_mass(t, kept, belief, ind, v) == 0) kept[x] = -1;
        }
        pe = evidence_mass(t, kept, belief, ind, v);
        if (pe == 0) return -2;
    }
    const uint32_t *ind_node = t == 0 ? initial_indicator_node : transition_indicator_node;
    const uint32_t *outputs = t == 0 ? initial_outputs : transition_outputs;
    if (t == 0) initial_backward(v, d); else transition_backward(v, d);
    uint64_t inv = q_div(Q_ONE, pe);
    for (int k = 0; k < SORTIE_INDICATORS; k++) {
        /* A posterior is stored as at most 1 (rounding can take it just above). */
        uint64_t m = q_mul(q_mul(ind_node[k] == 0xffffffffu ? 0 : d[ind_node[k]], ind[k]), inv);
        marg[k] = m > Q_ONE ? Q_ONE : m;
    }
    for (int i = 0; i < SORTIE_INTERFACE; i++) belief[i] = q_mul(v[outputs[i]], inv);
    uint64_t mass = 0;
    for (int s = 0; s < SORTIE_STATES; s++) {
        uint64_t x = 0;
        for (int i = 0; i < SORTIE_INTERFACE; i++) x += q_mul(prediction[s * SORTIE_INTERFACE + i], belief[i]);
        out->prediction[s] = x;
        mass += x;
    }
    if (mass > 0)
        for (int s = 0; s < SORTIE_STATES; s++) out->prediction[s] = q_div(out->prediction[s], mass);
    out->p_evidence = out->fail_safe ? 0 : pe;
    const uint64_t *post = &marg[indicator_offset[SORTIE_DECISION_VAR]];
    for (int s = 0; s < SORTIE_STATES; s++) out->posterior[s] = post[s];
    /* The argmax, ties to the more urgent priority, then the lower index. */
    int best = 0;
    for (int s = 1; s < SORTIE_STATES; s++)
        if (post[s] > post[best] || (post[s] == post[best] && priority[s] < priority[best])) best = s;
    int chosen = best, rule = 0{THR_DECL};
    for (int k = 0; k < SORTIE_FAILURES && SORTIE_EMERGENCY >= 0; k++)
        if (ev[failures[2 * k]] == (int32_t)failures[2 * k + 1]) { chosen = SORTIE_EMERGENCY; rule = 1; break; }
    for (int k = 0; k < SORTIE_THRESHOLDS && rule == 0; k++)
        if (post[threshold_state[k]] >= threshold_at[k]) { chosen = (int)threshold_state[k]; rule = 2;{THR_SET} }
    if (out->fail_safe && rule != 1) chosen = SORTIE_EMERGENCY;
{HOLD}    out->fallback_from = -1;
    out->decision = chosen;
    out->placement = -1;
    if (chosen < 0) return 0;
    /* The external factors' evidence code: mixed radix, digit 0 unobserved, s + 1 state s. */
    uint32_t code = 0;
    for (int e = 0; e < SORTIE_EXTERNALS; e++) {
        uint32_t digit = ext[e] >= 0 && ext[e] < (int32_t)external_card[e] ? (uint32_t)ext[e] + 1 : 0;
        code = code * (external_card[e] + 1) + digit;
    }
    uint32_t k = choice[{ROW_CHOSEN}SORTIE_CODES + code];
    if (k == 0xffffffffu) {
        out->fallback_from = chosen;
        if (SORTIE_FALLBACK >= 0 && SORTIE_FALLBACK != chosen) {
            out->decision = SORTIE_FALLBACK;
            k = choice[{ROW_FALLBACK}SORTIE_CODES + code];
        }
    }
    out->placement = k == 0xffffffffu ? -1 : (int32_t)k;
{NEXT_CONFIG}    return 0;
}
"#;

/// The hold stage (`decide::Holds::apply`), after the failure and threshold rules.
const HOLD: &str = r#"    /* Hysteresis and dwell: the failure rule, the fail-safe, an immediate threshold rule
       and the emergency scenario pass at once; any other proposal replaces the held
       scenario only once it has led it by its margin in each of its last `dwell` slices. */
    if (chosen >= 0) {
        int h = state->held;
        int bypass = out->fail_safe || rule == 1 || (rule == 2 && threshold_immediate[thr]);
        if (h < 0 || h >= SORTIE_STATES || bypass || h == chosen || chosen == SORTIE_EMERGENCY
            || (hold_margin[chosen] == 0 && hold_dwell[chosen] <= 1)) {
            state->held = chosen; state->challenger = -1; state->streak = 0;
        } else {
            uint64_t bar = post[h] + hold_margin[chosen];
            if (bar < post[h]) bar = UINT64_MAX;
            if (hold_margin[chosen] != 0 && post[chosen] < bar) {
                state->challenger = -1; state->streak = 0; chosen = h;
            } else {
                uint32_t streak = state->challenger == chosen ? (state->streak == UINT32_MAX ? UINT32_MAX : state->streak + 1) : 1;
                if (streak >= hold_dwell[chosen]) { state->held = chosen; state->challenger = -1; state->streak = 0; }
                else { state->challenger = chosen; state->streak = streak; chosen = h; }
            }
        }
    }
"#;

/// What the regions hold after the placement ran.
const NEXT_CONFIG: &str = "    if (out->placement >= 0)
        state->config = next_config[state->config * SORTIE_ALTS + alt_base[out->decision] + (uint32_t)out->placement];
";

/// The testbench reads the state words after the externals...
const TB_READ_STATE: &str = "        sortie_fpga_state state;
        uint32_t sw[4];
        for (int j = 0; j < 4; j++) { if (!word(in, &sw[j])) goto short_file; }
        state.held = (int32_t)sw[0]; state.challenger = (int32_t)sw[1]; state.streak = sw[2]; state.config = sw[3];
";

/// ... and compares the state after the slice after the fail-safe flag.
const TB_PUT_STATE: &str = "        got[m++] = (uint32_t)state.held;
        got[m++] = (uint32_t)state.challenger;
        got[m++] = state.streak;
        got[m++] = state.config;
";

const TESTBENCH: &str = r#"/* Runs the golden vectors through the generated core; exits non-zero on the first
   mismatch. Usage: tb inputs.hex outputs.hex */
#include <stdio.h>
#include "decision_core.h"

static int word(FILE *f, uint32_t *w) { return fscanf(f, "%x", w) == 1; }

int main(int argc, char **argv) {
    if (argc != 3) { fprintf(stderr, "usage: tb inputs.hex outputs.hex\n"); return 2; }
    FILE *in = fopen(argv[1], "r"), *want = fopen(argv[2], "r");
    if (!in || !want) { printf("FAILED cannot open the vector files\n"); return 1; }
    long n = 0;
    uint32_t kind;
    while (word(in, &kind)) {
        int32_t ev[SORTIE_VARS];
        uint64_t belief[SORTIE_INTERFACE];
        uint32_t w;
        for (int x = 0; x < SORTIE_VARS; x++) { if (!word(in, &w)) goto short_file; ev[x] = w == 0xffffffffu ? -1 : (int32_t)w; }
        for (int i = 0; i < SORTIE_INTERFACE; i++) { if (!word(in, &w)) goto short_file; belief[i] = w; }
        int32_t ext[SORTIE_EXTERNALS + 1];
        for (int e = 0; e < SORTIE_EXTERNALS; e++) { if (!word(in, &w)) goto short_file; ext[e] = w == 0xffffffffu ? -1 : (int32_t)w; }
{TB_READ_STATE}        sortie_fpga_out out;
        if (sortie_fpga_slice((int)kind, ev, ext, belief, {TB_STATE_ARG}&out) != 0) { printf("FAILED vector %ld: the core refused it\n", n); return 1; }
        uint32_t got[1 + SORTIE_INTERFACE + SORTIE_STATES + 3{TB_STATE_WORDS}];
        int m = 0;
        got[m++] = (uint32_t)out.p_evidence;
        for (int i = 0; i < SORTIE_INTERFACE; i++) got[m++] = (uint32_t)belief[i];
        for (int s = 0; s < SORTIE_STATES; s++) got[m++] = (uint32_t)out.posterior[s];
        got[m++] = (uint32_t)out.decision;
        got[m++] = (uint32_t)out.placement;
        got[m++] = (uint32_t)out.fail_safe;
{TB_PUT_STATE}        for (int j = 0; j < m; j++) {
            if (!word(want, &w)) goto short_file;
            if (w != got[j]) { printf("FAILED vector %ld word %d: got %08x, expected %08x\n", n, j, got[j], w); return 1; }
        }
        n++;
    }
    printf("TESTBENCH OK %ld vectors\n", n);
    return 0;
short_file:
    printf("FAILED vector %ld: the vector files end early\n", n);
    return 1;
}
"#;

/// The C of `bundle` (a mission in Q1.N); `command` regenerates it (quoted in every file).
pub fn generate<const N: u32>(bundle: &Bundle<'_, Q<N>>, command: &str) -> Hls {
    let m = bundle.mission();
    let sc = m.scenarios.expect("the generator runs on missions with scenarios");
    let placement = sc.placement.expect("missions have placement tables");
    let stateful = m.carries_state();
    let head = format!("/* Generated by `{}`; do not edit. */\n", crate::escape::c_comment(command));
    let h = header(&head, &m, stateful);
    let mut c = head.clone();
    let _ = writeln!(c, "#include \"decision_core.h\"\n{ARITHMETIC}");
    array(&mut c, "uint32_t", "indicator_offset", m.transition.indicator_offset.iter().map(|x| x.to_string()));
    plan_functions(&mut c, "initial", &m.initial);
    plan_functions(&mut c, "transition", &m.transition);
    let pred = m.prediction.map_or(&[][..], |p| p.matrix);
    array(&mut c, "uint64_t", "prediction", pred.iter().map(|q| format!("0x{:x}u", q.0)));
    array(&mut c, "uint32_t", "priority", sc.priority.iter().map(|x| x.to_string()));
    array(&mut c, "uint32_t", "threshold_state", sc.thresholds.state.iter().map(|x| x.to_string()));
    array(&mut c, "uint64_t", "threshold_at", sc.thresholds.at_least.iter().map(|q| format!("0x{:x}u", q.0)));
    array(&mut c, "uint32_t", "failures", sc.failures.iter().flatten().map(|x| x.to_string()));
    array(&mut c, "uint32_t", "choice", placement.choice.iter().map(|&x| format!("0x{x:x}u")));
    array(&mut c, "uint32_t", "external_card", placement.externals.iter().map(|&[_, card]| card.to_string()));
    if stateful {
        state_tables(&mut c, &sc, &placement);
    }
    let step = fill(
        STEP,
        stateful,
        &[
            ("{STATE_PARAM}", "", "sortie_fpga_state *state, "),
            ("{STATE_CHECK}", "", "    if (state->config >= SORTIE_CONFIGS) return -1;\n"),
            ("{THR_DECL}", "", ", thr = 0"),
            ("{THR_SET}", "", " thr = k;"),
            ("{HOLD}", "", HOLD),
            ("{ROW_CHOSEN}", "chosen * ", "(state->config * SORTIE_STATES + (uint32_t)chosen) * "),
            ("{ROW_FALLBACK}", "SORTIE_FALLBACK * ", "(state->config * SORTIE_STATES + SORTIE_FALLBACK) * "),
            ("{NEXT_CONFIG}", "", NEXT_CONFIG),
        ],
    );
    c.push_str(&step);
    let testbench = fill(
        TESTBENCH,
        stateful,
        &[
            ("{TB_READ_STATE}", "", TB_READ_STATE),
            ("{TB_STATE_ARG}", "", "&state, "),
            ("{TB_STATE_WORDS}", "", " + 4"),
            ("{TB_PUT_STATE}", "", TB_PUT_STATE),
        ],
    );
    Hls { header: h, source: c, testbench: format!("{head}{testbench}") }
}

/// The hold stage's tables (per scenario its margin and dwell, per threshold rule whether
/// it is `immediate`) and the regions' (each scenario's first alternative, and the
/// configuration after each alternative from each configuration).
fn state_tables<const N: u32>(c: &mut String, sc: &Scenarios<'_, Q<N>>, placement: &Placement<'_>) {
    let n = sc.priority.len();
    let per_state = |xs: &[u32]| (0..n).map(|s| xs.get(s).copied().unwrap_or(0).to_string()).collect::<Vec<_>>();
    let rules = sc.thresholds.state.len();
    let immediate = (0..rules).map(|k| sc.thresholds.immediate.get(k).copied().unwrap_or(0).to_string());
    array(c, "uint32_t", "threshold_immediate", immediate);
    let margins = (0..n).map(|s| format!("0x{:x}u", sc.holds.margin.get(s).map_or(0, |q| q.0)));
    array(c, "uint64_t", "hold_margin", margins);
    array(c, "uint32_t", "hold_dwell", per_state(sc.holds.dwell));
    array(c, "uint32_t", "alt_base", placement.alt_base.iter().map(|x| x.to_string()));
    array(c, "uint32_t", "next_config", placement.next_config.iter().map(|x| x.to_string()));
}

/// `decision_core.h`: the sizes, the output (and, with `stateful`, the state) structs and
/// `sortie_fpga_slice`.
fn header<const N: u32>(head: &str, m: &Mission<'_, Q<N>>, stateful: bool) -> String {
    let ram = m.ram();
    let sc = m.scenarios.expect("the generator runs on missions with scenarios");
    let placement = sc.placement.expect("missions have placement tables");
    let mut h = head.to_string();
    let _ = writeln!(h, "#ifndef SORTIE_DECISION_CORE_H\n#define SORTIE_DECISION_CORE_H\n#include <stdint.h>\n");
    let _ = writeln!(
        h,
        "#define Q_FRAC {N}\n#define Q_ONE ((uint64_t)1 << Q_FRAC)\n#define Q_HALF ((uint64_t)1 << (Q_FRAC - 1))"
    );
    let _ = writeln!(h, "#define SORTIE_VARS {}\n#define SORTIE_INDICATORS {}", ram.vars, ram.indicators);
    let _ = writeln!(
        h,
        "#define SORTIE_INTERFACE {}\n#define SORTIE_STATES {}\n#define SORTIE_NODES {}",
        ram.belief, ram.states, ram.nodes
    );
    let _ = writeln!(h, "#define SORTIE_DECISION_VAR {}", sc.var);
    let signed = |x: u32| if x == ABSENT { -1 } else { x as i64 };
    let _ = writeln!(
        h,
        "#define SORTIE_EMERGENCY {}\n#define SORTIE_FALLBACK {}",
        signed(sc.emergency),
        signed(sc.fallback)
    );
    let _ = writeln!(
        h,
        "#define SORTIE_FAILURES {}\n#define SORTIE_THRESHOLDS {}",
        sc.failures.len(),
        sc.thresholds.state.len()
    );
    let _ = writeln!(
        h,
        "#define SORTIE_CODES {}\n#define SORTIE_EXTERNALS {}\n",
        placement.n_codes,
        placement.externals.len()
    );
    let _ = writeln!(
        h,
        "/* One slice's outputs, in Q1.{N} words. */\ntypedef struct {{\n    uint64_t p_evidence;\n    uint64_t posterior[SORTIE_STATES];\n    uint64_t prediction[SORTIE_STATES];\n    int32_t decision, placement, fallback_from, fail_safe;\n}} sortie_fpga_out;\n"
    );
    if stateful {
        let _ = writeln!(
            h,
            "#define SORTIE_CONFIGS {}\n#define SORTIE_ALTS {}\n\n/* What the decision carries from one slice to the next: the held scenario and the\n   challenger waiting to replace it (-1: none), the slices in a row the challenger has led,\n   and the configuration of the reconfigurable regions (0: take-off). */\ntypedef struct {{\n    int32_t held, challenger;\n    uint32_t streak, config;\n}} sortie_fpga_state;\n",
            placement.n_configs,
            placement.alt_base.last().copied().unwrap_or(0)
        );
    }
    let (state_param, state_doc) = if stateful {
        (
            "sortie_fpga_state *state, ",
            "\n   `state` is the decision state before the slice, replaced by the state after it.\n   Returns 0, or -1 for evidence or a configuration out of range. */",
        )
    } else {
        ("", "\n   Returns 0, or -1 for evidence out of range. */")
    };
    let _ = writeln!(
        h,
        "/* One slice: t = 0 is slice 0 (the initial plan; belief ignored), else a later slice\n   from `belief`, which is replaced by the next belief. ev[x] is the observed state of\n   variable x or -1; ext[e] the state of the MCDM's external factor e or -1 (SORTIE_EXTERNALS\n   of them, in declaration order; a state out of range counts as unobserved).{state_doc}\nint sortie_fpga_slice(int t, const int32_t ev[SORTIE_VARS], const int32_t *ext, uint64_t belief[SORTIE_INTERFACE], {state_param}sortie_fpga_out *out);\n\n#endif"
    );
    h
}
