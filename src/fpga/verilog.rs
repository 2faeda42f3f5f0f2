//! Verilog-2005 of the fixed-point decision core, generated from a bundle in Q1.N: K lanes
//! (each a W x W multiplier with rounding, an adder and an indicator gate; lane 0 also
//! multiplies by the reciprocal of P(e)) run the plans' microprogram (`fpga::schedule`)
//! over K block-RAM banks, and a controller does what is not straight-line: the
//! indicators from the evidence, the reciprocal (a restoring divider, overlapped with the
//! adjoint pass), the fail-safe's search for the consistent part of the evidence, the
//! argmax, the rules and the placement lookup. Bit-exact with `Mission::<Q<N>>::step`: the
//! words are `compiled::fixed::Q`'s, W bits wide because the range analysis
//! (`fixed_point_sound`) proves no value or adjoint reaches 2^(W-N).
//!
//! Files: `decision_core.v` (the core, one module `decision_core` with the ports of an HLS
//! kernel: `ap_clk`, `ap_rst_n`, `s_axi_control_*`, `interrupt`; `fpga::axi` is its slave
//! and register map), `program.hex` (the microprogram, `$readmemh`), `bank<k>.hex` (bank
//! k's initial contents: 0, 1 and the CPT parameters), `regmap.json` and
//! `decision_core_regs.h` (the register map for software), `sortie_hw.h` and `sortie_hw.c`
//! (the C driver, `fpga::driver`), `tb.v` (replays the golden
//! vectors over the AXI4-Lite bus and prints one `TESTBENCH OK ...` or `FAILED ...` line).

use super::axi::{self, RegisterMap, bits};
use super::schedule::{Cycle, Layout, PlanProgram, plan_program};
use crate::compiled::ABSENT;
use crate::compiled::bundle::Bundle;
use crate::compiled::fixed::Q;
use crate::compiled::mission::{Placement, Scenarios};
use std::fmt::Write;

/// The generated files.
pub struct Verilog {
    /// `(name, contents)`: `decision_core.v`, `program.hex`, `bank<k>.hex`, `tb.v`.
    pub files: Vec<(String, String)>,
    /// Microprogram length (instructions, one a cycle).
    pub instructions: usize,
    /// Operations in the microprogram (both plans).
    pub operations: usize,
    /// Lanes (multipliers).
    pub lanes: usize,
    /// Word width of the datapath.
    pub word_bits: u32,
    /// Cycles of a later slice whose evidence is possible, when no threshold rule fires:
    /// the longest slice but the fail-safe's (each candidate observation there adds one
    /// indicator load and forward pass).
    pub cycles: usize,
}

fn case_rom(out: &mut String, name: &str, width: u32, xs: &[u64]) {
    let _ = writeln!(out, "  function [{}:0] {name};\n    input [15:0] k;\n    begin\n      case (k)", width - 1);
    for (k, x) in xs.iter().enumerate() {
        let _ = writeln!(out, "        {k}: {name} = {width}'h{x:x};");
    }
    let _ = writeln!(out, "        default: {name} = {{{width}{{1'b1}}}};\n      endcase\n    end\n  endfunction");
}

/// The microinstruction fields (LSB first): per bank its two read addresses, then per lane
/// opcode (3 bits), a's bank, b's bank, the gate's indicator and the destination.
struct Fields {
    aw: u32,
    sb: u32,
    ib: u32,
    lanes: usize,
}

impl Fields {
    fn lane_width(&self) -> u32 {
        3 + 2 * self.sb + self.ib + self.aw
    }
    fn port(&self, bank: usize, side: usize) -> u32 {
        (2 * bank + side) as u32 * self.aw
    }
    fn lane(&self, l: usize) -> u32 {
        2 * self.lanes as u32 * self.aw + l as u32 * self.lane_width()
    }
    fn width(&self) -> u32 {
        self.lane(self.lanes)
    }
    /// One cycle as a hex word.
    fn word(&self, c: &Cycle) -> String {
        let mut bitsv = vec![false; self.width() as usize];
        let mut put = |at: u32, w: u32, x: u64| {
            for i in 0..w {
                bitsv[(at + i) as usize] = (x >> i) & 1 == 1;
            }
        };
        for (b, ports) in c.ports.iter().enumerate() {
            for (side, a) in ports.iter().enumerate() {
                put(self.port(b, side), self.aw, a.unwrap_or(0) as u64);
            }
        }
        for (l, slot) in c.lanes.iter().enumerate() {
            let Some(s) = slot else { continue };
            let at = self.lane(l);
            put(at, 3, s.op.code());
            put(at + 3, self.sb, s.a_bank as u64);
            put(at + 3 + self.sb, self.sb, s.b_bank as u64);
            put(at + 3 + 2 * self.sb, self.ib, u64::from(s.ind));
            put(at + 3 + 2 * self.sb + self.ib, self.aw, s.dst as u64);
        }
        let digits = self.width().div_ceil(4) as usize;
        (0..digits)
            .rev()
            .map(|d| {
                let nib = (0..4).fold(0u32, |acc, i| acc | (u32::from(*bitsv.get(d * 4 + i).unwrap_or(&false)) << i));
                char::from_digit(nib, 16).unwrap_or('0')
            })
            .collect()
    }
}

/// The Verilog of `bundle` (a mission in Q1.N) on `lanes` lanes with `word_bits`-bit words
/// (at least N + 1; `compile::range::word_bits` sizes them); `command` regenerates it.
// Kept whole (tests/architecture.rs, CLEARER_WHOLE): a template whose localparams, ROMs
// and cycle count are read together against `CORE_HEAD` and `CONTROLLER`.
pub fn generate<const N: u32>(bundle: &Bundle<'_, Q<N>>, lanes: usize, word_bits: u32, command: &str) -> Verilog {
    let m = bundle.mission();
    let ram = m.ram();
    let sc = m.scenarios.expect("the generator runs on missions with scenarios");
    let placement = sc.placement.expect("missions have placement tables");
    let (n_ind, n_if, n_states, n_vars) = (ram.indicators, ram.belief, ram.states, ram.vars);
    let k = lanes.max(1);
    let w = word_bits.max(N + 1);
    let qw = 2 * N + 1;
    let consts = 1 + n_if + n_ind;
    let p0 = consts + 2;
    let p1 = p0 + m.initial.params.len();
    let free = p1 + m.transition.params.len();
    let dec_at = m.transition.indicator_offset[sc.var as usize] as usize;
    let posterior = (dec_at, dec_at + n_states);
    let l = Layout { root: 0, belief: 1, marginals: 1 + n_if, posterior, consts, free };
    let prog0: PlanProgram = plan_program(&m.initial, p0, &l, k);
    let prog1: PlanProgram = plan_program(&m.transition, p1, &l, k);
    let depth = prog0.depth.max(prog1.depth).max(free);
    let f = Fields { aw: bits(depth), sb: bits(k), ib: bits(n_ind), lanes: k };
    let mut cycles: Vec<&Cycle> = Vec::new();
    let mut marks = Vec::new();
    for p in [&prog0, &prog1] {
        for seg in [&p.forward, &p.backward, &p.normalise] {
            marks.push(cycles.len());
            cycles.extend(seg.iter());
        }
    }
    marks.push(cycles.len());
    let nop = Cycle { ports: vec![[None; 2]; k], lanes: vec![None; k] };
    let head = format!("// Generated by `{}`; do not edit.\n", crate::escape::comment_line(command));
    let mut program = head.clone();
    for c in cycles.iter().copied().chain([&nop]) {
        let _ = writeln!(program, "{}", f.word(c));
    }
    let mut bank_init = vec![0u64; depth];
    bank_init[consts + 1] = 1 << N;
    for (i, q) in m.initial.params.iter().chain(m.transition.params).enumerate() {
        bank_init[p0 + i] = q.0;
    }
    let wd = w.div_ceil(4) as usize;
    let bank_hex: String = head.clone() + &bank_init.iter().map(|x| format!("{x:0wd$x}\n")).collect::<String>();
    let off = &m.transition.indicator_offset;
    let ind_var: Vec<usize> = (0..n_ind).map(|j| off.partition_point(|&o| o as usize <= j) - 1).collect();
    let dec_off = off[sc.var as usize] as usize;
    let none16 = |x: u32| if x == ABSENT { 0xffff } else { u64::from(x) };
    let names = bundle.names();
    let var_names: Vec<&str> = (0..n_vars).map(|v| names.get(v)).collect();
    let scenario_names: Vec<&str> = (0..n_states).map(|s| names.get(n_vars + dec_off + s)).collect();
    let n_alts = placement.alt_base[n_states] as usize;
    let mut at = n_vars + n_ind + n_alts;
    let mut external_names = Vec::new();
    for &[_, card] in placement.externals {
        external_names.push(names.get(at));
        at += 1 + card as usize;
    }
    let stateful = m.carries_state();
    let map = RegisterMap::new(&var_names, n_if, (&scenario_names, &external_names), N, stateful);
    let mut c = head.clone();
    c.push_str(&axi::ports(map.addr_bits));
    c.push_str("  wire clk = ap_clk, rst = !ap_rst_n;\n");
    let _ = writeln!(
        c,
        "  localparam W = {w}, QW = {qw}, FRAC = {N}, AW = {}, DEPTH = {depth}, IW = {}, NPROG = {}, PCW = {};",
        f.aw,
        f.width(),
        cycles.len() + 1,
        bits(cycles.len() + 2)
    );
    let _ = writeln!(c, "  localparam NVARS = {n_vars}, NIND = {n_ind}, NSTATES = {n_states}, VW = {};", bits(n_vars));
    // The rounding constants, as wide as the sums they are added in.
    let _ = writeln!(
        c,
        "  localparam [FRAC+W-1:0] HALF = {}'h{:x};\n  localparam [W+QW-1:0] HALFW = {}'h{:x};\n  localparam [QW-1:0] DNUM0 = {qw}'h{:x};",
        N + w,
        1u128 << (N - 1),
        w + qw,
        1u128 << (N - 1),
        1u128 << (2 * N)
    );
    let _ = writeln!(c, "  localparam NFAIL = {}, NTHR = {};", sc.failures.len(), sc.thresholds.state.len());
    let _ = writeln!(
        c,
        "  localparam [15:0] EMERG = 16'h{:x}, FALLB = 16'h{:x};",
        none16(sc.emergency),
        none16(sc.fallback)
    );
    let _ =
        writeln!(c, "  localparam [AW-1:0] ROOT = {}, BEL = {}, DEC = {};", l.root, l.belief, l.marginals + dec_off);
    let _ = writeln!(
        c,
        "  localparam [PCW-1:0] F0 = {}, B0 = {}, N0 = {}, F1 = {}, B1 = {}, N1 = {}, END = {};",
        marks[0], marks[1], marks[2], marks[3], marks[4], marks[5], marks[6]
    );
    case_rom(&mut c, "prio", 32, &sc.priority.iter().map(|&x| u64::from(x)).collect::<Vec<_>>());
    case_rom(&mut c, "fail_var", bits(n_vars), &sc.failures.iter().map(|f| u64::from(f[0])).collect::<Vec<_>>());
    case_rom(&mut c, "fail_state", 16, &sc.failures.iter().map(|f| u64::from(f[1])).collect::<Vec<_>>());
    case_rom(&mut c, "thr_state", 16, &sc.thresholds.state.iter().map(|&x| u64::from(x)).collect::<Vec<_>>());
    case_rom(&mut c, "thr_at", 64, &sc.thresholds.at_least.iter().map(|q| q.0).collect::<Vec<_>>());
    if stateful {
        state_roms(&mut c, &sc, &placement);
    }
    choice_rom(
        &mut c,
        (n_states, placement.n_codes as usize),
        stateful.then_some(placement.n_configs),
        placement.choice,
    );
    c.push_str(CORE_HEAD);
    if stateful {
        c.push_str(STATE_REGS);
    }
    c.push_str(&axi::slave_rtl(&map, n_vars, n_if, n_states, placement.externals.len()));
    lanes_rtl(&mut c, &f);
    c.push_str(&glue(&f, (w, qw), n_vars, map.index_bits, stateful));
    c.push_str(&externals_rtl(placement.externals, map.index_bits, placement.n_codes as usize));
    // The indicators of the evidence the plans run on, all at once.
    c.push_str("  always @(posedge clk) if (st == S_IND) begin\n");
    for (j, &v) in ind_var.iter().enumerate() {
        let s = j - off[v] as usize;
        let _ = writeln!(c, "    ind_bits[{j}] <= cur[{v}] == NONE || cur[{v}] == {s};");
    }
    c.push_str("  end\n");
    c.push_str(&axi::read_rtl(stateful));
    c.push_str(&controller(stateful));
    let mut tb = head.clone();
    let _ = writeln!(
        tb,
        "`timescale 1ns/1ps\nmodule tb;\n  localparam NVARS = {n_vars}, NIF = {n_if}, NSTATES = {n_states}, NEXT = {}, A = {};",
        placement.externals.len(),
        map.addr_bits
    );
    let region = |r: u32| map.region(r);
    let _ = writeln!(
        tb,
        "  localparam CTRL = 'h0, KIND = 'h10, CYCLES = 'h14, PE = 'h18, DECISION = 'h1c, PLACEMENT = 'h20, FAIL_SAFE = 'h24;\n  localparam EV = 'h{:x}, BEL = 'h{:x}, POST = 'h{:x}, EXT = 'h{:x};",
        region(1),
        region(2),
        region(3),
        region(4)
    );
    tb.push_str(&testbench(stateful, map.region(5)));
    // The controller's cycles (see `CONTROLLER`): the indicators, each segment (its
    // instructions, one more cycle, then three while the pipeline drains), the root read,
    // the wait for the reciprocal, the argmax, the failure and threshold rules, the choice.
    let seg = |n: usize| n + if n > 0 { 4 } else { 2 };
    let (lf, lb, ln) = (prog1.forward.len(), prog1.backward.len(), prog1.normalise.len());
    let wait = (qw as usize + 2).saturating_sub(seg(lb) + 1).max(1);
    let total = 1
        + seg(lf)
        + 2
        + seg(lb)
        + wait
        + seg(ln)
        + (n_states + 1)
        + (sc.failures.len() + 1)
        + (2 * sc.thresholds.state.len() + 1)
        + if stateful { 3 } else { 0 }
        + 1;
    let c_head = format!("/* Generated by `{}`; do not edit. */\n", crate::escape::c_comment(command));
    let regs_h = map.c_header(&c_head);
    let mut files = vec![
        ("decision_core.v".to_string(), c),
        ("program.hex".to_string(), program),
        ("tb.v".to_string(), tb),
        ("regmap.json".to_string(), map.json("decision_core", total)),
        ("decision_core_regs.h".to_string(), regs_h),
    ];
    let sizes = (n_vars, n_if, n_states, placement.externals.len());
    let (hw_h, hw_c) = super::driver::generate(&c_head, sizes, 1 << map.addr_bits, total, stateful);
    files.push(("sortie_hw.h".to_string(), hw_h));
    files.push(("sortie_hw.c".to_string(), hw_c));
    for b in 0..k {
        files.push((format!("bank{b}.hex"), bank_hex.clone()));
    }
    Verilog {
        files,
        instructions: cycles.len(),
        operations: prog0.operations + prog1.operations,
        lanes: k,
        word_bits: w,
        cycles: total,
    }
}

/// The low `from` bits of signal `name` as `to` bits: zero-extended, or their low bits
/// (the caller adds the dropped high bits to the core's `unused` bundle).
fn fit(name: &str, from: u32, to: u32) -> String {
    if from > to {
        format!("{name}[{}:0]", to - 1)
    } else if from == to {
        format!("{name}[{}:0]", from - 1)
    } else {
        format!("{{{{{}{{1'b0}}}}, {name}[{}:0]}}", to - from, from - 1)
    }
}

/// The high bits `from - 1 .. to` of `name` a `fit` down to `to` bits drops (none when it widens).
fn dropped(name: &str, from: u32, to: u32) -> Option<String> {
    (from > to).then(|| format!("{name}[{}:{to}]", from - 1))
}

/// The placement table as a ROM over (scenario, evidence code of the external factors):
/// `choice(s, code)` is the alternative the bundle's table names, `0xffff` none. With
/// `configs`, over (configuration of the regions, scenario, code): `choice(cfg, s, code)`.
fn choice_rom(c: &mut String, (n_states, n_codes): (usize, usize), configs: Option<u32>, table: &[u32]) {
    let (sw, cw) = (bits(n_states), bits(n_codes));
    let _ = writeln!(c, "  localparam SW = {sw}, CW = {cw};");
    let (cfw, cfg_in, cfg_key) = match configs {
        Some(n) => (bits(n as usize), "    input [CFW-1:0] cfg;\n", "cfg, "),
        None => (0, "", ""),
    };
    let _ = writeln!(
        c,
        "  function [15:0] choice;\n{cfg_in}    input [SW-1:0] s;\n    input [CW-1:0] code;\n    begin\n      case ({{{cfg_key}s, code}})"
    );
    for g in 0..configs.unwrap_or(1) as usize {
        for s in 0..n_states {
            for code in 0..n_codes {
                let x = table[(g * n_states + s) * n_codes + code];
                let x = if x == ABSENT { 0xffff } else { x };
                let key = (((g << sw) | s) << cw) | code;
                let _ = writeln!(c, "        {}'h{key:x}: choice = 16'h{x:x};", cfw + sw + cw);
            }
        }
    }
    let _ = writeln!(c, "        default: choice = 16'hffff;\n      endcase\n    end\n  endfunction");
}

/// The hold stage's tables (per scenario its margin and dwell; per threshold rule whether
/// it is `immediate`) and the regions' (each scenario's first alternative, and what the
/// regions hold after an alternative ran from a configuration), as ROMs.
fn state_roms<const N: u32>(c: &mut String, sc: &Scenarios<'_, Q<N>>, placement: &Placement<'_>) {
    let n = sc.priority.len();
    let configs = placement.n_configs.max(1);
    let _ = writeln!(
        c,
        "  localparam CFW = {};\n  localparam [15:0] NSTATES16 = {n};\n  localparam [31:0] NSTATES32 = {n}, NCONFIGS32 = {configs};",
        bits(configs as usize)
    );
    let per_state = |xs: &[u32]| (0..n).map(|s| u64::from(xs.get(s).copied().unwrap_or(0))).collect::<Vec<_>>();
    let margins: Vec<u64> = (0..n).map(|s| sc.holds.margin.get(s).map_or(0, |q| q.0)).collect();
    case_rom(c, "marg", 64, &margins);
    case_rom(c, "dwl", 32, &per_state(sc.holds.dwell));
    let immediate: Vec<u64> = (0..sc.thresholds.state.len())
        .map(|k| u64::from(sc.thresholds.immediate.get(k).is_some_and(|&i| i != 0)))
        .collect();
    case_rom(c, "thr_imm", 1, &immediate);
    case_rom(c, "alt_base", 16, &placement.alt_base.iter().map(|&x| u64::from(x)).collect::<Vec<_>>());
    let n_alts = placement.alt_base.last().copied().unwrap_or(0) as usize;
    // The alternative is the function's whole 16-bit input, so the keys are too.
    let aw = 16;
    let _ = writeln!(
        c,
        "  function [CFW-1:0] next_cfg;\n    input [CFW-1:0] cfg;\n    input [15:0] alt;\n    begin\n      case ({{cfg, alt}})"
    );
    for g in 0..configs as usize {
        for a in 0..n_alts {
            let next = placement.next_config.get(g * n_alts + a).copied().unwrap_or(g as u32);
            let _ = writeln!(c, "        {}'h{:x}: next_cfg = {next};", bits(configs as usize) + aw, (g << aw) | a);
        }
    }
    let _ = writeln!(c, "        default: next_cfg = cfg;\n      endcase\n    end\n  endfunction");
}

/// The decision state's registers (region 5) and the hold stage's.
const STATE_REGS: &str = "  localparam S_HOLD = 13, S_HOLD2 = 14, S_HOLD3 = 15;
  reg [15:0] held, chall, thr_hit;   // the held scenario, its challenger, the threshold rule that fired
  reg [31:0] streak;
  reg [CFW-1:0] cfg;                 // what the regions hold
  reg [W-1:0] postp;                 // the proposal's posterior
";

/// The MCDM's external factors: their registers (written by the host like the evidence)
/// and the evidence code the placement table is indexed by (mixed radix over the factors,
/// last fastest; digit 0 unobserved, s + 1 state s; a state out of range is unobserved).
fn externals_rtl(externals: &[[u32; 2]], rb: u32, n_codes: usize) -> String {
    let cw = bits(n_codes);
    let n = externals.len();
    let mut c = String::from("  // The MCDM's external factors and their evidence code.\n");
    if n == 0 {
        let _ = writeln!(c, "  wire [15:0] ext_rd = NONE;\n  wire [CW-1:0] code = {cw}'d0;");
        return c;
    }
    let xw = bits(n);
    let _ = writeln!(c, "  reg [15:0] ext [0:{}];", n - 1);
    let _ = writeln!(
        c,
        "  wire [{}:0] ext_wa = {}, ext_ra = {};",
        xw - 1,
        fit("wr_index", rb, xw),
        fit("rd_index", rb, xw)
    );
    let _ = writeln!(c, "  wire [15:0] ext_rd = ext[ext_ra], ext_wr_old = ext[ext_wa];");
    if rb > xw {
        let _ = writeln!(
            c,
            "  wire unused_ext_bits = &{{1'b0, wr_index[{}:{xw}], rd_index[{}:{xw}], 1'b0}};",
            rb - 1,
            rb - 1
        );
    }
    let _ = writeln!(
        c,
        "  integer e;\n  always @(posedge clk) begin\n    if (rst) for (e = 0; e < {n}; e = e + 1) ext[e] <= NONE;\n    else if (wr_ok && wr_region == 3'd4)\n      ext[ext_wa] <= {{w_strb[1] ? w_data[15:8] : ext_wr_old[15:8], w_strb[0] ? w_data[7:0] : ext_wr_old[7:0]}};\n  end"
    );
    let mut stride = 1usize;
    let mut terms = Vec::new();
    for (k, &[_, card]) in externals.iter().enumerate().rev() {
        let _ = writeln!(
            c,
            "  wire [15:0] ext_{k} = ext[{k}];\n  wire [CW-1:0] digit_{k} = (ext_{k} == NONE || ext_{k} >= 16'd{card}) ? {cw}'d0 : {} + {cw}'d1;",
            fit(&format!("ext_{k}"), 16, cw)
        );
        terms.push(format!("digit_{k} * {cw}'d{stride}"));
        stride *= card as usize + 1;
    }
    let _ = writeln!(c, "  wire [CW-1:0] code = {};", terms.join(" + "));
    c
}

/// The host port's words resized to the datapath's, and the controller's addresses and
/// indices at the widths of what they address; `unused_bits` names what no logic reads
/// (verilator's convention), so the core lints clean.
fn glue(f: &Fields, (w, qw): (u32, u32), n_vars: usize, rb: u32, stateful: bool) -> String {
    let vw = bits(n_vars);
    let aw = f.aw;
    let mut unused: Vec<String> = [
        dropped("w_data", 32, w),
        dropped("wr_index", rb, aw),
        dropped("wr_index", rb, vw),
        dropped("rd_index", rb, aw),
        dropped("rd_index", rb, vw),
        Some("aw_addr[1:0]".to_string()),
        Some("ar_addr[1:0]".to_string()),
        dropped("rd0_0", w, 32),
        dropped("pe", w, 32),
        dropped("k_off", 16, vw),
        dropped("j", 16, aw),
        dropped("thr_k", 16, aw),
        Some("drem[W]".to_string()),
        Some("wsum[FRAC-1:0]".to_string()),
    ]
    .into_iter()
    .flatten()
    .collect();
    for l in 0..f.lanes {
        unused.push(format!("prod_{l}[2*W-1:FRAC+W]"));
        unused.push(format!("rsum_{l}[FRAC-1:0]"));
    }
    let mut c = String::new();
    if stateful {
        unused.extend([dropped("prop", 16, aw), dropped("held", 16, aw)].into_iter().flatten());
        let _ = writeln!(c, "  // The proposal the hold stage weighs against the held scenario.");
        let _ = writeln!(c, "  wire [15:0] prop = (fail_safe && rule != 2'd1) ? EMERG : chosen;");
        let _ =
            writeln!(c, "  wire [AW-1:0] prop_addr = {}, held_addr = {};", fit("prop", 16, aw), fit("held", 16, aw));
    }
    let _ = writeln!(c, "  // The host's words and the controller's indices at the widths they address.");
    let _ = writeln!(c, "  assign host_we = wr_ok && wr_region == 3'd2;");
    let _ = writeln!(c, "  assign host_addr = BEL + {};", fit("wr_index", rb, aw));
    let _ = writeln!(c, "  assign host_data = {};", fit("w_data", 32, w));
    let _ =
        writeln!(c, "  wire [31:0] rd_word = {};\n  wire [31:0] pe_word = {};", fit("rd0_0", w, 32), fit("pe", w, 32));
    let _ = writeln!(c, "  wire [AW-1:0] rd_word_index = {};", fit("rd_index", rb, aw));
    let _ = writeln!(c, "  wire [15:0] thr_k = thr_state(k);");
    let _ = writeln!(c, "  wire [AW-1:0] j_addr = {}, thr_addr = {};", fit("j", 16, aw), fit("thr_k", 16, aw));
    let _ = writeln!(c, "  wire [VW-1:0] ev_wa = {}, ev_ra = {};", fit("wr_index", rb, vw), fit("rd_index", rb, vw));
    let _ = writeln!(c, "  wire [15:0] ev_rd = ev[ev_ra], ev_wr_old = ev[ev_wa];");
    let _ = writeln!(c, "  wire [15:0] k_off = k - NFAIL16;\n  wire [VW-1:0] k_var = {};", fit("k_off", 16, vw));
    let _ = writeln!(c, "  wire [QW-1:0] pe_half = {} >> 1;", fit("rd0_0", w, qw));
    let _ = writeln!(c, "  wire unused_bits = &{{1'b0, {}, 1'b0}};", unused.join(", "));
    c
}

/// The lanes: operand selection from the banks, the stage-3 registers, the results; then
/// the banks (two block-RAM copies each: one write port and one read port a copy, so two
/// operands read from a bank a cycle).
fn lanes_rtl(c: &mut String, f: &Fields) {
    let k = f.lanes;
    let lw = f.lane_width();
    let (sb, ib, aw) = (f.sb, f.ib, f.aw);
    for b in 0..k {
        let _ = writeln!(c, "  reg [W-1:0] rd0_{b}, rd1_{b};");
    }
    for l in 0..k {
        let at = f.lane(l);
        let _ = writeln!(
            c,
            "  // Lane {l}.\n  reg [{}:0] f2_{l};\n  always @(posedge clk) f2_{l} <= ins1[{at} +: {lw}];",
            lw - 1
        );
        let _ = writeln!(
            c,
            "  wire [2:0] op2_{l} = v2 ? f2_{l}[2:0] : 3'd0;\n  wire [{}:0] sa2_{l} = f2_{l}[3 +: {sb}], sb2_{l} = f2_{l}[{} +: {sb}];\n  wire [{}:0] ind2_{l} = f2_{l}[{} +: {ib}];\n  wire [AW-1:0] dst2_{l} = f2_{l}[{} +: {aw}];",
            sb - 1,
            3 + sb,
            ib - 1,
            3 + 2 * sb,
            3 + 2 * sb + ib
        );
        let _ = writeln!(c, "  reg [W-1:0] a_{l}, b_{l};\n  always @(*) begin\n    case (sa2_{l})");
        for b in 0..k {
            let _ = writeln!(c, "      {b}: a_{l} = rd0_{b};");
        }
        let _ = writeln!(c, "      default: a_{l} = rd0_0;\n    endcase\n    case (sb2_{l})");
        for b in 0..k {
            let _ = writeln!(c, "      {b}: b_{l} = rd1_{b};");
        }
        let _ = writeln!(c, "      default: b_{l} = rd1_0;\n    endcase\n  end");
        let _ = writeln!(
            c,
            "  reg [2*W-1:0] prod_{l};\n  reg [W-1:0] sum_{l}, gate_{l};\n  reg [2:0] op3_{l};\n  reg [AW-1:0] dst3_{l};\n  always @(posedge clk) begin\n    prod_{l} <= a_{l} * b_{l};\n    sum_{l} <= a_{l} + b_{l};\n    gate_{l} <= ind_bits[ind2_{l}] ? a_{l} : {{W{{1'b0}}}};\n    op3_{l} <= op2_{l};\n    dst3_{l} <= dst2_{l};\n  end"
        );
        // Rounding keeps bits FRAC .. FRAC + W - 1 of product + half, which only the low
        // FRAC + W bits of the product decide.
        let _ = writeln!(
            c,
            "  wire [FRAC+W-1:0] rsum_{l} = prod_{l}[FRAC+W-1:0] + HALF;\n  wire [W-1:0] rnd_{l} = rsum_{l}[FRAC +: W];"
        );
        if l == 0 {
            c.push_str(
                "  // Lane 0 also scales by the reciprocal of P(e); a posterior is at most 1.\n  reg [W+QW-1:0] wprod;\n  always @(posedge clk) wprod <= a_0 * inv;\n  wire [W+QW-1:0] wsum = wprod + HALFW;\n  wire [W+QW-FRAC-1:0] wrnd = wsum[W+QW-1:FRAC];\n  wire [W+QW-FRAC-1:0] wrnd_one = {{(W+QW-FRAC-W){1'b0}}, ONE};\n  wire [W-1:0] res_0 = op3_0 == 1 ? sum_0 : op3_0 == 2 ? rnd_0 : op3_0 == 3 ? gate_0 :\n                       op3_0 == 4 || wrnd <= wrnd_one ? wrnd[W-1:0] : ONE;\n",
            );
        } else {
            let _ = writeln!(c, "  wire [W-1:0] res_{l} = op3_{l} == 1 ? sum_{l} : op3_{l} == 2 ? rnd_{l} : gate_{l};");
        }
    }
    for b in 0..k {
        let ra0 = if b == 0 {
            format!("running ? ins1[{} +: AW] : caddr", f.port(0, 0))
        } else {
            format!("ins1[{} +: AW]", f.port(b, 0))
        };
        let (we, wa, wdv) = if b == 0 {
            (
                "(v3 && op3_0 != 0) || host_we".to_string(),
                "host_we ? host_addr : dst3_0".to_string(),
                "host_we ? host_data : res_0".to_string(),
            )
        } else {
            (format!("v3 && op3_{b} != 0"), format!("dst3_{b}"), format!("res_{b}"))
        };
        let _ = writeln!(
            c,
            "  // Bank {b}.\n  reg [W-1:0] m0_{b} [0:DEPTH-1];\n  reg [W-1:0] m1_{b} [0:DEPTH-1];\n  initial begin\n    $readmemh(\"bank{b}.hex\", m0_{b});\n    $readmemh(\"bank{b}.hex\", m1_{b});\n  end\n  wire we_{b} = {we};\n  wire [AW-1:0] wa_{b} = {wa};\n  wire [W-1:0] wd_{b} = {wdv};\n  wire [AW-1:0] ra0_{b} = {ra0}, ra1_{b} = ins1[{} +: AW];\n  always @(posedge clk) begin\n    if (we_{b}) m0_{b}[wa_{b}] <= wd_{b};\n    rd0_{b} <= m0_{b}[ra0_{b}];\n  end\n  always @(posedge clk) begin\n    if (we_{b}) m1_{b}[wa_{b}] <= wd_{b};\n    rd1_{b} <= m1_{b}[ra1_{b}];\n  end",
            f.port(b, 1)
        );
    }
}

const CORE_HEAD: &str = r#"
  localparam [W-1:0] ONE = {{(W-1){1'b0}}, 1'b1} << FRAC;
  localparam [15:0] NONE = 16'hffff;
  localparam S_IDLE = 0, S_IND = 1, S_RUN = 2, S_DRAIN = 3, S_ROOT = 4, S_ROOT2 = 5, S_FS_NEXT = 6,
             S_WAITDIV = 7, S_ARG = 8, S_FAIL = 9, S_THR = 10, S_THR2 = 11, S_FLY = 12;
  localparam G_FWD = 0, G_BWD = 1, G_NORM = 2;
  localparam [15:0] NFAIL16 = NFAIL;

  reg [15:0] ev [0:NVARS-1];   // the slice's evidence, as written
  reg [15:0] cur [0:NVARS-1];  // the evidence the plans run on (the fail-safe's kept part)
  reg [NIND-1:0] ind_bits;
  reg        kind, busy, done, fail_safe, probing;
  reg        ap_start, ap_ready, auto_restart, gie;
  reg [1:0]  ier, isr;
  reg [3:0]  st;
  reg [1:0]  seg;
  reg [PCW-1:0] pc, seg_end;
  reg [15:0] j, k;
  reg [VW-1:0] probe;
  reg [W-1:0] pe, bestp;
  reg [15:0] best, chosen, decision, placement, fallback_from;
  reg [1:0]  rule;
  reg [31:0] bestprio, cycles;

  // The pipeline: fetch (program ROM), read (banks), multiply, write.
  reg [IW-1:0] prog [0:NPROG-1];
  initial $readmemh("program.hex", prog);
  reg [IW-1:0] ins1;
  always @(posedge clk) ins1 <= prog[pc];
  wire issuing = st == S_RUN && pc != seg_end;
  wire running = st == S_RUN || st == S_DRAIN;
  reg v1, v2, v3;

  // The reciprocal of P(e): ((1 << 2 FRAC) + b / 2) / b, one quotient bit a cycle.
  reg [QW-1:0] inv, dnum;
  reg [QW-2:0] dq;
  reg [W:0]    drem;
  reg [W-1:0]  dden;
  reg [7:0]    dcount;
  reg          div_busy;
  wire [W:0]   dshift = {drem[W-1:0], dnum[QW-1]};
  wire         dfits = dshift >= {1'b0, dden};

  // The controller's read port (bank 0, side 0) and the host's writes of the belief.
  reg  [AW-1:0] caddr;
  wire host_we;
  wire [AW-1:0] host_addr;
  wire [W-1:0]  host_data;

"#;

const CONTROLLER: &str = r#"
  always @(*) begin
    if (!busy)
      caddr = rd_region == 3'd2 ? BEL + rd_word_index : DEC + rd_word_index;
    else case (st)
      S_ROOT:  caddr = ROOT;
      S_ARG:   caddr = DEC + j_addr;
      S_THR:   caddr = DEC + thr_addr;
{HOLD_ADDR}      default: caddr = 0;
    endcase
  end

  integer x;

  always @(posedge clk) begin
    if (rst) begin
      busy <= 0; done <= 0; st <= S_IDLE; kind <= 0; cycles <= 0; pc <= 0; seg_end <= 0;
      v1 <= 0; v2 <= 0; v3 <= 0; div_busy <= 0;
      ap_start <= 0; ap_ready <= 0; auto_restart <= 0; gie <= 0; ier <= 0; isr <= 0;
      for (x = 0; x < NVARS; x = x + 1) ev[x] <= NONE;
{STATE_RESET}    end else begin
      // The host's writes the slave accepted, and the reads that clear.
      if (wr_ok && wr_region == 3'd0 && w_strb[0]) case (wr_index)
        0: begin
          if (w_data[0] && !busy) ap_start <= 1;
          auto_restart <= w_data[7];
        end
        1: gie <= w_data[0];
        2: ier <= w_data[1:0];
        3: isr <= isr ^ w_data[1:0];
        4: kind <= w_data[0];
        default: ;
      endcase
      if (wr_ok && wr_region == 3'd1)
        ev[ev_wa] <= {w_strb[1] ? w_data[15:8] : ev_wr_old[15:8], w_strb[0] ? w_data[7:0] : ev_wr_old[7:0]};
{STATE_WRITE}      if (rd_ctrl) begin done <= 0; ap_ready <= 0; end
      v1 <= issuing; v2 <= v1; v3 <= v2;
      if (issuing) pc <= pc + 1;
      if (busy) cycles <= cycles + 1;
      if (div_busy) begin
        dnum <= dnum << 1;
        drem <= dfits ? dshift - {1'b0, dden} : dshift;
        dq <= {dq[QW-3:0], dfits};
        if (dcount == QW - 1) begin inv <= {dq, dfits}; div_busy <= 0; end
        dcount <= dcount + 1;
      end
      case (st)
        S_IDLE: if (ap_start && can_start) begin
          busy <= 1; fail_safe <= 0; probing <= 0; cycles <= 0;
          for (x = 0; x < NVARS; x = x + 1) cur[x] <= ev[x];
          st <= S_IND;
        end
        S_IND: begin
          pc <= kind ? F1 : F0; seg_end <= kind ? B1 : B0; seg <= G_FWD; st <= S_RUN;
        end
        S_RUN: if (pc == seg_end) st <= S_DRAIN;
        S_DRAIN: if (!v1 && !v2 && !v3) begin
          j <= 0;
          st <= seg == G_FWD ? S_ROOT : seg == G_BWD ? S_WAITDIV : S_ARG;
        end
        S_ROOT: st <= S_ROOT2;
        S_ROOT2: begin
          pe <= rd0_0;
          if (probing) begin
            if (rd0_0 == 0) cur[probe] <= NONE;
            k <= k + 1; st <= S_FS_NEXT;
          end else if (rd0_0 == 0 && !fail_safe) begin
            // Impossible evidence: keep failures first, then the rest in variable order,
            // each while the kept evidence stays possible.
            fail_safe <= 1;
            for (x = 0; x < NVARS; x = x + 1) cur[x] <= NONE;
            k <= 0; st <= S_FS_NEXT;
          end else begin
            dnum <= DNUM0 + pe_half;
            dden <= rd0_0; drem <= 0; dq <= 0; dcount <= 0; div_busy <= 1;
            pc <= kind ? B1 : B0; seg_end <= kind ? N1 : N0; seg <= G_BWD; st <= S_RUN;
          end
        end
        S_FS_NEXT: begin
          if (k == NFAIL + NVARS) begin
            probing <= 0; st <= S_IND;
          end else begin : candidate
            reg [VW-1:0] cx;
            cx = k < NFAIL16 ? fail_var(k) : k_var;
            if (ev[cx] == NONE || cur[cx] != NONE || (k < NFAIL && ev[cx] != fail_state(k))) k <= k + 1;
            else begin
              cur[cx] <= ev[cx]; probe <= cx; probing <= 1; st <= S_IND;
            end
          end
        end
        S_WAITDIV: if (!div_busy) begin
          pc <= kind ? N1 : N0; seg_end <= kind ? END : F1; seg <= G_NORM; st <= S_RUN;
        end
        S_ARG: begin
          // Highest posterior; ties to the more urgent priority, then the lower index. The
          // word read for j - 1 arrives while j is addressed.
          if (j != 0 && (j == 1 || rd0_0 > bestp || (rd0_0 == bestp && prio(j - 1) < bestprio))) begin
            best <= j - 1; bestp <= rd0_0; bestprio <= prio(j - 1);
          end
          if (j == NSTATES) begin k <= 0; rule <= 0; st <= S_FAIL; end
          else j <= j + 1;
        end
        S_FAIL: begin
          if (k == 0) chosen <= best;
          if (k == NFAIL) begin k <= 0; st <= S_THR; end
          else begin
            if (EMERG != NONE && rule == 0 && ev[fail_var(k)] == fail_state(k)) begin chosen <= EMERG; rule <= 1; end
            k <= k + 1;
          end
        end
        S_THR: st <= (k == NTHR || rule != 0) ? {AFTER_THR} : S_THR2;
        S_THR2: begin
          if ({{(64-W){1'b0}}, rd0_0} >= thr_at(k)) begin chosen <= thr_state(k); rule <= 2;{THR_HIT} end
          k <= k + 1; st <= S_THR;
        end
{HOLD_STATES}{FLY}        default: st <= S_IDLE;
      endcase
    end
  end
endmodule
"#;

/// The controller, for a core that does or does not carry decision state.
fn controller(stateful: bool) -> String {
    let tokens: [(&str, &str, &str); 8] = [
        ("{HOLD_ADDR}", "", "      S_HOLD:  caddr = DEC + prop_addr;\n      S_HOLD2: caddr = DEC + held_addr;\n"),
        ("{STATE_RESET}", "", "      held <= NONE; chall <= NONE; streak <= 32'd0; cfg <= {CFW{1'b0}};\n"),
        ("{STATE_WRITE}", "", STATE_WRITE),
        ("{AFTER_THR}", "S_FLY", "S_HOLD"),
        ("{THR_HIT}", "", " thr_hit <= k;"),
        ("{HOLD_STATES}", "", HOLD_STATES),
        ("{FLY}", FLY, FLY_PLACED),
        ("{FINISH}", FINISH, FINISH),
    ];
    super::fill(CONTROLLER, stateful, &tokens)
}

/// The host's writes of the decision state (region 5; `fpga::axi::STATE`).
const STATE_WRITE: &str = "      if (wr_ok && wr_region == 3'd5) case (wr_index)
        0: held <= w_data[15:0];
        1: chall <= w_data[15:0];
        2: streak <= w_data;
        3: cfg <= w_data[CFW-1:0];
        default: ;
      endcase
";

/// Hysteresis and dwell (`decide::Holds::apply`) after the rules: the proposal passes at
/// once when nothing holds it (no held scenario, a bypassing rule or the fail-safe, the
/// held scenario itself, the emergency, no margin and no dwell); otherwise its posterior
/// and the held one's are read and compared with its margin, and its streak with its dwell.
const HOLD_STATES: &str = "        S_HOLD: begin : hold
          reg byp;
          byp = fail_safe || rule == 2'd1 || (rule == 2'd2 && thr_imm(thr_hit) != 1'b0);
          chosen <= prop;
          if (prop == NONE) st <= S_FLY;
          else if (held >= NSTATES16 || byp || held == prop || prop == EMERG ||
                   (marg(prop) == 64'd0 && dwl(prop) <= 32'd1)) begin
            held <= prop; chall <= NONE; streak <= 32'd0; st <= S_FLY;
          end else st <= S_HOLD2;
        end
        S_HOLD2: begin postp <= rd0_0; st <= S_HOLD3; end
        S_HOLD3: begin : lead
          reg [31:0] ns;
          ns = chall == chosen ? (streak == 32'hffffffff ? streak : streak + 32'd1) : 32'd1;
          if (marg(chosen) != 64'd0 && {{(64-W){1'b0}}, postp} < {{(64-W){1'b0}}, rd0_0} + marg(chosen)) begin
            chall <= NONE; streak <= 32'd0; chosen <= held; rule <= 2'd0;
          end else if (ns >= dwl(chosen)) begin
            held <= chosen; chall <= NONE; streak <= 32'd0;
          end else begin
            chall <= chosen; streak <= ns; chosen <= held; rule <= 2'd0;
          end
          st <= S_FLY;
        end
";

/// The placement lookup and the end of the slice.
const FLY: &str = "        S_FLY: begin : fly
          reg [15:0] c, pl;
          c = (fail_safe && rule != 1) ? EMERG : chosen;
          fallback_from <= NONE;
          decision <= c;
          placement <= NONE;
          if (c != NONE) begin
            pl = choice(c[SW-1:0], code);
            if (pl != NONE) placement <= pl;
            else begin
              fallback_from <= c;
              if (FALLB != NONE && FALLB != c) begin decision <= FALLB; placement <= choice(FALLB[SW-1:0], code); end
            end
          end
{FINISH}        end
";

/// The placement lookup in the configuration the regions hold, what they hold after it,
/// and the end of the slice.
const FLY_PLACED: &str = "        S_FLY: begin : fly
          reg [15:0] c, d, pl;
          c = (fail_safe && rule != 1) ? EMERG : chosen;
          d = c;
          pl = NONE;
          fallback_from <= NONE;
          if (c != NONE) begin
            pl = choice(cfg, c[SW-1:0], code);
            if (pl == NONE) begin
              fallback_from <= c;
              if (FALLB != NONE && FALLB != c) begin d = FALLB; pl = choice(cfg, FALLB[SW-1:0], code); end
            end
          end
          decision <= d;
          placement <= pl;
          if (d != NONE && pl != NONE) cfg <= next_cfg(cfg, alt_base(d) + pl);
{FINISH}        end
";

const FINISH: &str = "          busy <= 0; done <= 1; ap_ready <= 1; st <= S_IDLE;
          if (!auto_restart) ap_start <= 0;
          if (ier[0]) isr[0] <= 1;
          if (ier[1]) isr[1] <= 1;
";

/// The testbench; with `stateful` it writes the state words at `state` (region 5) before
/// each start and compares the state after the decision.
fn testbench(stateful: bool, state: u32) -> String {
    let put = format!(
        "      for (i = 0; i < 4; i = i + 1) put('h{state:x} + 4 * i, inw[n*IN_W + 1 + NVARS + NIF + NEXT + i]);\n"
    );
    let expect = format!("      for (i = 0; i < 4; i = i + 1) expect('h{state:x} + 4 * i, 4 + NIF + NSTATES + i);\n");
    super::fill(
        TESTBENCH,
        stateful,
        &[("{WORDS}", "", " + 4"), ("{PUT_STATE}", "", &put), ("{EXPECT_STATE}", "", &expect)],
    )
}

const TESTBENCH: &str = r#"  localparam IN_W = 1 + NVARS + NIF + NEXT{WORDS}, OUT_W = 1 + NIF + NSTATES + 3{WORDS}, MAXV = 4096;
  reg clk = 0, rst_n = 0;
  always #5 clk = ~clk;
  reg [A-1:0] awaddr = 0, araddr = 0;
  reg [31:0] wdata = 0;
  reg awvalid = 0, wvalid = 0, arvalid = 0;
  wire awready, wready, bvalid, arready, rvalid, irq;
  wire [1:0] bresp, rresp;
  wire [31:0] rdata;
  decision_core dut (.ap_clk(clk), .ap_rst_n(rst_n),
    .s_axi_control_AWADDR(awaddr), .s_axi_control_AWVALID(awvalid), .s_axi_control_AWREADY(awready),
    .s_axi_control_WDATA(wdata), .s_axi_control_WSTRB(4'hf), .s_axi_control_WVALID(wvalid), .s_axi_control_WREADY(wready),
    .s_axi_control_BRESP(bresp), .s_axi_control_BVALID(bvalid), .s_axi_control_BREADY(1'b1),
    .s_axi_control_ARADDR(araddr), .s_axi_control_ARVALID(arvalid), .s_axi_control_ARREADY(arready),
    .s_axi_control_RDATA(rdata), .s_axi_control_RRESP(rresp), .s_axi_control_RVALID(rvalid), .s_axi_control_RREADY(1'b1),
    .interrupt(irq));
  reg [31:0] inw [0:MAXV*IN_W-1];
  reg [31:0] outw [0:MAXV*OUT_W-1];
  integer n, i, worst;
  reg [31:0] got;
  reg hs_aw, hs_w;

  // One AXI4-Lite write: address and data offered together, each dropped once taken.
  task put(input [A-1:0] a, input [31:0] d);
    begin
      @(negedge clk); awaddr = a; awvalid = 1; wdata = d; wvalid = 1;
      while (awvalid || wvalid) begin
        hs_aw = awvalid && awready; hs_w = wvalid && wready;
        @(negedge clk);
        if (hs_aw) awvalid = 0;
        if (hs_w) wvalid = 0;
      end
      while (!bvalid) @(negedge clk);
      if (bresp !== 2'b00) begin $display("FAILED write of %h at %h: BRESP %b", d, a, bresp); $finish; end
      @(negedge clk);
    end
  endtask

  // One AXI4-Lite read into `got`.
  task get(input [A-1:0] a);
    begin
      @(negedge clk); araddr = a; arvalid = 1;
      while (!arready) @(negedge clk);
      @(negedge clk); arvalid = 0;
      while (!rvalid) @(negedge clk);
      got = rdata;
      if (rresp !== 2'b00) begin $display("FAILED read at %h: RRESP %b", a, rresp); $finish; end
      @(negedge clk);
    end
  endtask

  task expect(input [A-1:0] a, input integer word);
    begin
      get(a);
      if (got !== outw[n*OUT_W + word]) begin
        $display("FAILED vector %0d word %0d: got %h, expected %h", n, word, got, outw[n*OUT_W + word]);
        $finish;
      end
    end
  endtask

  initial begin
    $readmemh("inputs.hex", inw);
    $readmemh("outputs.hex", outw);
    worst = 0;
    repeat (3) @(negedge clk);
    rst_n = 1;
    n = 0;
    while (n < MAXV && inw[n*IN_W] !== 32'bx) begin
      put(KIND, inw[n*IN_W]);
      for (i = 0; i < NVARS; i = i + 1) put(EV + 4 * i, inw[n*IN_W + 1 + i]);
      for (i = 0; i < NIF; i = i + 1) put(BEL + 4 * i, inw[n*IN_W + 1 + NVARS + i]);
      for (i = 0; i < NEXT; i = i + 1) put(EXT + 4 * i, inw[n*IN_W + 1 + NVARS + NIF + i]);
{PUT_STATE}      put(CTRL, 1);
      // Poll ap_done (its read clears it).
      got = 0;
      i = 0;
      while (got[1] !== 1'b1) begin
        get(CTRL);
        i = i + 1;
        if (i > 200000) begin $display("FAILED vector %0d: no ap_done", n); $finish; end
      end
      expect(PE, 0);
      for (i = 0; i < NIF; i = i + 1) expect(BEL + 4 * i, 1 + i);
      for (i = 0; i < NSTATES; i = i + 1) expect(POST + 4 * i, 1 + NIF + i);
      expect(DECISION, 1 + NIF + NSTATES);
      expect(PLACEMENT, 2 + NIF + NSTATES);
      expect(FAIL_SAFE, 3 + NIF + NSTATES);
{EXPECT_STATE}      get(CYCLES);
      if (got > worst) worst = got;
      n = n + 1;
    end
    $display("TESTBENCH OK %0d vectors, at most %0d cycles a slice", n, worst);
    $finish;
  end
endmodule
"#;
