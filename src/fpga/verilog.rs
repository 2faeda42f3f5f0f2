//! Verilog-2005 of the fixed-point decision core, generated from a bundle in Q1.N: a
//! sequential datapath (one adder, one 64 x 64 multiplier with rounding, a restoring
//! divider) that runs a microprogram, the plans scheduled level by level as the bundle
//! orders them (products before sums), and a controller for what is not straight-line: the
//! indicators from the evidence, the fail-safe's search for the consistent part of the
//! evidence, the argmax, the rules and the placement lookup. Bit-exact with
//! `Mission::<Q<N>>::step` (the words are the u64 of `compiled::fixed::Q`).
//!
//! Files: `decision_core.v` (the core, its tables as `case` ROMs), `program.hex` (the
//! microprogram, `$readmemh`), `consts.hex` (the data memory's initial contents: constants,
//! CPT parameters, the prediction map), `tb.v` (reads the golden vectors and prints one
//! `TESTBENCH OK ...` or `FAILED ...` line).
//!
//! Register map (32-bit words at word addresses; a plain address/data/write-enable port in
//! the style of AXI4-Lite, without its handshake):
//! `0x000` control (write 1: start; read: bit 0 busy, bit 1 done), `0x001` slice kind (0:
//! slice 0, 1: later), `0x100 + x` evidence of DBN variable x (`0xffffffff` unobserved),
//! `0x200 + i` belief word i (written before start, the next belief after done),
//! `0x300 + s` posterior of scenario s, `0x380` P(e_t | past), `0x381` decision, `0x382`
//! placement, `0x383` fail-safe, `0x384` fallback-from, `0x385` cycles of the last slice
//! (`0xffffffff` = none in the index registers).

use crate::compiled::bundle::Bundle;
use crate::compiled::filter::PlanRef;
use crate::compiled::fixed::Q;
use crate::compiled::{ABSENT, Node};
use std::fmt::Write;

/// The generated files.
pub struct Verilog {
    /// `decision_core.v`.
    pub core: String,
    /// `program.hex`.
    pub program: String,
    /// `consts.hex`.
    pub consts: String,
    /// `tb.v`.
    pub testbench: String,
    /// Microprogram length (instructions).
    pub instructions: usize,
    /// Cycles of a later slice whose evidence is possible, when no threshold rule fires
    /// early: the longest slice but the fail-safe's (each candidate observation there adds
    /// one indicator load and forward pass).
    pub cycles: usize,
}

const ADD: u64 = 0;
const MUL: u64 = 1;
const DIV: u64 = 2;
const DIVNZ: u64 = 3;

/// The data memory's layout and the microprogram being assembled.
struct Asm {
    prog: Vec<(u64, usize, usize, usize)>,
}

impl Asm {
    fn op(&mut self, op: u64, dst: usize, a: usize, b: usize) {
        self.prog.push((op, dst, a, b));
    }
}

struct Layout {
    ind: usize,
    bel: usize,
    v: usize,
    d: usize,
    marg: usize,
    pred: usize,
    tmp: usize,
    inv: usize,
    mass: usize,
    size: usize,
}

/// Where node `k` of a plan lives: leaves in their input's place, inner nodes in `v`.
fn addr<const N: u32>(p: &PlanRef<'_, Q<N>>, params: usize, l: &Layout, k: usize) -> usize {
    match p.nodes[k] {
        Node::Zero => 0,
        Node::One => 1,
        Node::Param(i) => params + i as usize,
        Node::Indicator(i) => l.ind + i as usize,
        Node::Belief(i) => l.bel + i as usize,
        Node::Add(..) | Node::Mul(..) => l.v + k,
    }
}

/// The forward segment of a plan.
fn forward<const N: u32>(asm: &mut Asm, p: &PlanRef<'_, Q<N>>, params: usize, l: &Layout) {
    for (k, node) in p.nodes.iter().enumerate() {
        match *node {
            Node::Add(a, b) => asm.op(ADD, l.v + k, addr(p, params, l, a as usize), addr(p, params, l, b as usize)),
            Node::Mul(a, b) => asm.op(MUL, l.v + k, addr(p, params, l, a as usize), addr(p, params, l, b as usize)),
            _ => {}
        }
    }
}

/// The adjoint pass, then the normalisation: `Filter::step` after its forward pass.
fn backward<const N: u32>(
    asm: &mut Asm,
    p: &PlanRef<'_, Q<N>>,
    params: usize,
    l: &Layout,
    pred: usize,
    n_states: usize,
) {
    for k in 0..p.nodes.len() {
        asm.op(ADD, l.d + k, 0, 0);
    }
    asm.op(ADD, l.d + p.root as usize, 1, 0);
    for k in (0..=p.root as usize).rev() {
        match p.nodes[k] {
            Node::Add(a, b) => {
                asm.op(ADD, l.d + a as usize, l.d + a as usize, l.d + k);
                asm.op(ADD, l.d + b as usize, l.d + b as usize, l.d + k);
            }
            Node::Mul(a, b) => {
                let (a, b) = (a as usize, b as usize);
                asm.op(MUL, l.tmp, l.d + k, addr(p, params, l, b));
                asm.op(ADD, l.d + a, l.d + a, l.tmp);
                asm.op(MUL, l.tmp, l.d + k, addr(p, params, l, a));
                asm.op(ADD, l.d + b, l.d + b, l.tmp);
            }
            _ => {}
        }
    }
    asm.op(DIV, l.inv, 1, addr(p, params, l, p.root as usize));
    for (k, &node) in p.indicator_node.iter().enumerate() {
        let adj = if node == ABSENT { 0 } else { l.d + node as usize };
        asm.op(MUL, l.tmp, adj, l.ind + k);
        asm.op(MUL, l.marg + k, l.tmp, l.inv);
    }
    for (i, &o) in p.outputs.iter().enumerate() {
        asm.op(MUL, l.bel + i, addr(p, params, l, o as usize), l.inv);
    }
    let n_if = p.outputs.len();
    asm.op(ADD, l.mass, 0, 0);
    for s in 0..n_states {
        asm.op(ADD, l.pred + s, 0, 0);
        for i in 0..n_if {
            asm.op(MUL, l.tmp, pred + s * n_if + i, l.bel + i);
            asm.op(ADD, l.pred + s, l.pred + s, l.tmp);
        }
        asm.op(ADD, l.mass, l.mass, l.pred + s);
    }
    for s in 0..n_states {
        asm.op(DIVNZ, l.pred + s, l.pred + s, l.mass);
    }
}

fn case_rom(out: &mut String, name: &str, width: u32, aw: u32, xs: &[u64]) {
    let _ =
        writeln!(out, "  function [{}:0] {name};\n    input [{}:0] k;\n    begin\n      case (k)", width - 1, aw - 1);
    for (k, x) in xs.iter().enumerate() {
        let _ = writeln!(out, "        {k}: {name} = {width}'h{x:x};");
    }
    let _ = writeln!(out, "        default: {name} = {{{width}{{1'b1}}}};\n      endcase\n    end\n  endfunction");
}

/// The Verilog of `bundle` (a mission in Q1.N); `command` regenerates it.
pub fn generate<const N: u32>(bundle: &Bundle<'_, Q<N>>, command: &str) -> Verilog {
    let m = bundle.mission();
    let ram = m.ram();
    let sc = m.scenarios.expect("the generator runs on missions with scenarios");
    let placement = sc.placement.expect("missions have placement tables");
    let (n_ind, n_if, n_states, n_vars) = (ram.indicators, ram.belief, ram.states, ram.vars);
    // Constants: 0, 1, both plans' parameters, the prediction map.
    let mut consts: Vec<u64> = vec![0, 1 << N];
    let p0 = consts.len();
    consts.extend(m.initial.params.iter().map(|q| q.0));
    let p1 = consts.len();
    consts.extend(m.transition.params.iter().map(|q| q.0));
    let pred = consts.len();
    consts.extend(m.prediction.map_or(&[][..], |p| p.matrix).iter().map(|q| q.0));
    let ind = consts.len();
    let bel = ind + n_ind;
    let v = bel + n_if;
    let d = v + ram.nodes;
    let marg = d + ram.nodes;
    let predo = marg + n_ind;
    let tmp = predo + n_states;
    let l = Layout { ind, bel, v, d, marg, pred: predo, tmp, inv: tmp + 1, mass: tmp + 2, size: tmp + 3 };
    let aw = (usize::BITS - (l.size - 1).leading_zeros()).max(4);
    let mut asm = Asm { prog: Vec::new() };
    let seg = |asm: &Asm| asm.prog.len();
    let f0 = seg(&asm);
    forward(&mut asm, &m.initial, p0, &l);
    let f1 = seg(&asm);
    forward(&mut asm, &m.transition, p1, &l);
    let b0 = seg(&asm);
    backward(&mut asm, &m.initial, p0, &l, pred, n_states);
    let b1 = seg(&asm);
    backward(&mut asm, &m.transition, p1, &l, pred, n_states);
    let end = seg(&asm);
    let iw = 4 + 3 * aw;
    let mut program = String::new();
    for &(op, dst, a, b) in &asm.prog {
        let word = (op << (3 * aw)) | ((dst as u64) << (2 * aw)) | ((a as u64) << aw) | b as u64;
        let _ = writeln!(program, "{word:0w$x}", w = iw.div_ceil(4) as usize);
    }
    let mut memhex = String::new();
    for k in 0..l.size {
        let _ = writeln!(memhex, "{:016x}", consts.get(k).copied().unwrap_or(0));
    }
    let head = format!("// Generated by `{command}`; do not edit.\n");
    let off = &m.transition.indicator_offset;
    let ind_var: Vec<u64> = (0..n_ind).map(|j| (off.partition_point(|&o| o as usize <= j) - 1) as u64).collect();
    let ind_state: Vec<u64> = (0..n_ind).map(|j| (j - off[ind_var[j] as usize] as usize) as u64).collect();
    let dec_off = off[sc.var as usize] as usize;
    let none16 = |x: u32| if x == ABSENT { 0xffff } else { u64::from(x) };
    let mut c = head.clone();
    let _ = writeln!(
        c,
        "module sortie_decision_core (\n  input  wire        clk,\n  input  wire        rst,\n  input  wire [11:0] reg_addr,\n  input  wire [31:0] reg_wdata,\n  input  wire        reg_we,\n  output reg  [31:0] reg_rdata\n);"
    );
    let _ = writeln!(c, "  localparam AW = {aw}, IW = {iw}, FRAC = {N}, MEM = {}, NPROG = {};", l.size, asm.prog.len());
    let _ = writeln!(c, "  localparam NVARS = {n_vars}, NIND = {n_ind}, NIF = {n_if}, NSTATES = {n_states};");
    let _ = writeln!(c, "  localparam NFAIL = {}, NTHR = {};", sc.failures.len(), sc.thresholds.state.len());
    let _ = writeln!(
        c,
        "  localparam [15:0] EMERG = 16'h{:x}, FALLB = 16'h{:x};",
        none16(sc.emergency),
        none16(sc.fallback)
    );
    let _ = writeln!(
        c,
        "  localparam [AW-1:0] IND = {}, BEL = {}, MARG = {}, DEC = {};",
        l.ind,
        l.bel,
        l.marg,
        l.marg + dec_off
    );
    let _ = writeln!(
        c,
        "  localparam [AW-1:0] ROOT0 = {}, ROOT1 = {};",
        addr(&m.initial, p0, &l, m.initial.root as usize),
        addr(&m.transition, p1, &l, m.transition.root as usize)
    );
    let _ = writeln!(c, "  localparam [15:0] F0 = {f0}, F1 = {f1}, B0 = {b0}, B1 = {b1}, END = {end};");
    case_rom(&mut c, "ind_var", 16, 16, &ind_var);
    case_rom(&mut c, "ind_state", 16, 16, &ind_state);
    case_rom(&mut c, "prio", 32, 16, &sc.priority.iter().map(|&x| u64::from(x)).collect::<Vec<_>>());
    case_rom(&mut c, "fail_var", 16, 16, &sc.failures.iter().map(|f| u64::from(f[0])).collect::<Vec<_>>());
    case_rom(&mut c, "fail_state", 16, 16, &sc.failures.iter().map(|f| u64::from(f[1])).collect::<Vec<_>>());
    case_rom(&mut c, "thr_state", 16, 16, &sc.thresholds.state.iter().map(|&x| u64::from(x)).collect::<Vec<_>>());
    case_rom(&mut c, "thr_at", 64, 16, &sc.thresholds.at_least.iter().map(|q| q.0).collect::<Vec<_>>());
    let choice0: Vec<u64> = (0..n_states).map(|s| none16(placement.choice[s * placement.n_codes as usize])).collect();
    case_rom(&mut c, "choice0", 16, 16, &choice0);
    c.push_str(CORE);
    let mut tb = head.clone();
    let _ = writeln!(
        tb,
        "`timescale 1ns/1ps\nmodule tb;\n  localparam NVARS = {n_vars}, NIF = {n_if}, NSTATES = {n_states};"
    );
    tb.push_str(TESTBENCH);
    // The controller's states, one cycle each (see `CORE`): indicators, the forward segment
    // and its end, the root check, the adjoint segment (a division is 1 + 128 cycles) and
    // its end, the argmax, the failure rules (+1), the threshold rules (+1), the choice.
    let divisions = asm.prog[b1..end].iter().filter(|i| i.0 == DIV || i.0 == DIVNZ).count();
    let cycles = n_ind
        + (b0 - f1)
        + 1
        + 1
        + (end - b1)
        + 128 * divisions
        + 1
        + n_states
        + sc.failures.len()
        + 1
        + sc.thresholds.state.len()
        + 1
        + 1;
    Verilog { core: c, program, consts: memhex, testbench: tb, instructions: asm.prog.len(), cycles }
}

const CORE: &str = r#"
  localparam [63:0] ONE = 64'd1 << FRAC;
  localparam [127:0] HALF = 128'd1 << (FRAC - 1);
  localparam [15:0] NONE = 16'hffff;

  reg [63:0] mem [0:MEM-1];
  reg [IW-1:0] prog [0:NPROG-1];
  initial begin
    $readmemh("consts.hex", mem);
    $readmemh("program.hex", prog);
  end

  reg [15:0] ev [0:NVARS-1];   // the slice's evidence, as written
  reg [15:0] cur [0:NVARS-1];  // the evidence the plans run on (the fail-safe's kept part)
  reg        kind, busy, done, fail_safe, probing;
  reg [4:0]  st, ret;
  reg [15:0] pc, seg_end, j, k, probe;
  reg [63:0] pe, bestp;
  reg [15:0] best, chosen, decision, placement, fallback_from;
  reg [1:0]  rule;
  reg [31:0] bestprio, cycles;

  // The datapath: one instruction a cycle (divisions take 129).
  wire [IW-1:0] ins = prog[pc];
  wire [3:0]    op  = ins[IW-1:3*AW];
  wire [AW-1:0] dst = ins[3*AW-1:2*AW], ra = ins[2*AW-1:AW], rb = ins[AW-1:0];
  wire [63:0]   va = mem[ra], vb = mem[rb];
  wire [64:0]   sum = {1'b0, va} + {1'b0, vb};
  wire [127:0]  prod = va * vb + HALF;
  wire [127:0]  prod_q = prod >> FRAC;
  wire [63:0]   addq = sum[64] ? {64{1'b1}} : sum[63:0];
  wire [63:0]   mulq = |prod_q[127:64] ? {64{1'b1}} : prod_q[63:0];

  // The restoring divider: ((a << FRAC) + b / 2) / b.
  reg [127:0] dnum, dquo;
  reg [64:0]  drem;
  reg [63:0]  dden;
  reg [7:0]   dcount;
  wire [64:0] dshift = {drem[63:0], dnum[127]};
  wire        dfits = dshift >= {1'b0, dden};

  // A read port for the controller and the registers.
  reg  [AW-1:0] raddr;
  wire [63:0]   rdata = mem[raddr];

  localparam S_IDLE = 0, S_IND = 1, S_RUN = 2, S_DIV = 3, S_FWD_DONE = 4, S_FS_NEXT = 5,
             S_ARGMAX = 6, S_FAIL = 7, S_THR = 8, S_FLY = 9;
  localparam R_FWD = 0, R_BWD = 1;

  integer x;

  always @(*) begin
    case (reg_addr[11:8])
      4'h0: reg_rdata = reg_addr[7:0] == 0 ? {30'b0, done, busy} : {31'b0, kind};
      4'h1: reg_rdata = {{16{ev[reg_addr[7:0]] == NONE}}, ev[reg_addr[7:0]]};
      4'h2, 4'h3: reg_rdata = rdata[31:0];
      default: reg_rdata = 0;
    endcase
    if (reg_addr[11:8] == 4'h3 && reg_addr[7])
      case (reg_addr[6:0])
        0: reg_rdata = fail_safe ? 32'd0 : pe[31:0];
        1: reg_rdata = {{16{decision == NONE}}, decision};
        2: reg_rdata = {{16{placement == NONE}}, placement};
        3: reg_rdata = {31'b0, fail_safe};
        4: reg_rdata = {{16{fallback_from == NONE}}, fallback_from};
        5: reg_rdata = cycles;
        default: reg_rdata = 0;
      endcase
  end

  // The indicator j of the evidence `cur`.
  wire [15:0] jv = ind_var(j), js = ind_state(j);
  wire [63:0] ind_word = (cur[jv] == NONE || cur[jv] == js) ? ONE : 64'd0;

  always @(*) begin
    if (!busy)
      raddr = reg_addr[11:8] == 4'h2 ? BEL + reg_addr[7:0] : DEC + reg_addr[7:0];
    else case (st)
      S_FWD_DONE: raddr = kind ? ROOT1 : ROOT0;
      S_ARGMAX:   raddr = DEC + j;
      S_THR:      raddr = DEC + thr_state(k);
      default:    raddr = 0;
    endcase
  end

  always @(posedge clk) begin
    if (rst) begin
      busy <= 0; done <= 0; st <= S_IDLE; kind <= 0; cycles <= 0;
      for (x = 0; x < NVARS; x = x + 1) ev[x] <= NONE;
    end else begin
      if (busy) cycles <= cycles + 1;
      case (st)
        S_IDLE: if (reg_we) begin
          case (reg_addr[11:8])
            4'h0: if (reg_addr[7:0] == 0 && reg_wdata[0]) begin
              busy <= 1; done <= 0; fail_safe <= 0; probing <= 0; cycles <= 0;
              for (x = 0; x < NVARS; x = x + 1) cur[x] <= ev[x];
              j <= 0; st <= S_IND;
            end else if (reg_addr[7:0] == 1) kind <= reg_wdata[0];
            4'h1: ev[reg_addr[7:0]] <= reg_wdata[15:0];
            4'h2: mem[BEL + reg_addr[7:0]] <= {32'b0, reg_wdata};
            default: ;
          endcase
        end
        S_IND: begin
          mem[IND + j] <= ind_word;
          if (j == NIND - 1) begin
            pc <= kind ? F1 : F0; seg_end <= kind ? B0 : F1; ret <= R_FWD; st <= S_RUN;
          end else j <= j + 1;
        end
        S_RUN: begin
          if (pc == seg_end) begin
            st <= ret == R_FWD ? S_FWD_DONE : S_ARGMAX;
            j <= 0;
          end
          else if (op == 2 || op == 3) begin
            if (op == 3 && vb == 0) pc <= pc + 1;
            else if (vb == 0) begin mem[dst] <= {64{1'b1}}; pc <= pc + 1; end
            else begin
              dnum <= ({64'b0, va} << FRAC) + {65'b0, vb[63:1]};
              dden <= vb; drem <= 0; dquo <= 0; dcount <= 0; st <= S_DIV;
            end
          end else begin
            mem[dst] <= op == 0 ? addq : mulq;
            pc <= pc + 1;
          end
        end
        S_DIV: begin
          dnum <= dnum << 1;
          drem <= dfits ? dshift - {1'b0, dden} : dshift;
          dquo <= {dquo[126:0], dfits};
          if (dcount == 127) begin
            mem[dst] <= |dquo[126:63] ? {64{1'b1}} : {dquo[62:0], dfits};
            pc <= pc + 1; st <= S_RUN;
          end
          dcount <= dcount + 1;
        end
        S_FWD_DONE: begin
          pe <= rdata;
          if (probing) begin
            if (rdata == 0) cur[probe] <= NONE;
            k <= k + 1; st <= S_FS_NEXT;
          end else if (rdata == 0 && !fail_safe) begin
            // Impossible evidence: keep failures first, then the rest in variable order,
            // each while the kept evidence stays possible.
            fail_safe <= 1;
            for (x = 0; x < NVARS; x = x + 1) cur[x] <= NONE;
            k <= 0; st <= S_FS_NEXT;
          end else begin
            pc <= kind ? B1 : B0; seg_end <= kind ? END : B1; ret <= R_BWD; st <= S_RUN;
          end
        end
        S_FS_NEXT: begin
          if (k == NFAIL + NVARS) begin
            probing <= 0; j <= 0; st <= S_IND;
          end else begin : candidate
            reg [15:0] cx;
            cx = k < NFAIL ? fail_var(k) : k - NFAIL;
            if (ev[cx] == NONE || cur[cx] != NONE || (k < NFAIL && ev[cx] != fail_state(k))) k <= k + 1;
            else begin
              cur[cx] <= ev[cx]; probe <= cx; probing <= 1; j <= 0; st <= S_IND;
            end
          end
        end
        S_ARGMAX: begin
          // Highest posterior; ties to the more urgent priority, then the lower index.
          if (j == 0 || rdata > bestp || (rdata == bestp && prio(j) < bestprio)) begin
            best <= j; bestp <= rdata; bestprio <= prio(j);
          end
          if (j == NSTATES - 1) begin k <= 0; rule <= 0; st <= S_FAIL; end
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
        S_THR: begin
          if (k == NTHR || rule != 0) st <= S_FLY;
          else begin
            if (rdata >= thr_at(k)) begin chosen <= thr_state(k); rule <= 2; end
            k <= k + 1;
          end
        end
        S_FLY: begin : fly
          reg [15:0] c, pl;
          c = (fail_safe && rule != 1) ? EMERG : chosen;
          fallback_from <= NONE;
          decision <= c;
          placement <= NONE;
          if (c != NONE) begin
            pl = choice0(c);
            if (pl != NONE) placement <= pl;
            else begin
              fallback_from <= c;
              if (FALLB != NONE && FALLB != c) begin decision <= FALLB; placement <= choice0(FALLB); end
            end
          end
          busy <= 0; done <= 1; st <= S_IDLE;
        end
        default: st <= S_IDLE;
      endcase
    end
  end
endmodule
"#;

const TESTBENCH: &str = r#"  localparam IN_W = 1 + NVARS + NIF, OUT_W = 1 + NIF + NSTATES + 3, MAXV = 4096;
  reg clk = 0, rst = 1;
  always #5 clk = ~clk;
  reg [11:0] addr = 0;
  reg [31:0] wdata = 0;
  reg we = 0;
  wire [31:0] rdata;
  sortie_decision_core dut (.clk(clk), .rst(rst), .reg_addr(addr), .reg_wdata(wdata), .reg_we(we), .reg_rdata(rdata));
  reg [31:0] inw [0:MAXV*IN_W-1];
  reg [31:0] outw [0:MAXV*OUT_W-1];
  integer n, i, w, t, worst;
  reg [31:0] got;

  task put(input [11:0] a, input [31:0] d);
    begin
      @(negedge clk); addr = a; wdata = d; we = 1;
      @(negedge clk); we = 0;
    end
  endtask

  task expect(input [11:0] a, input integer word);
    begin
      addr = a; #1;
      got = rdata;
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
    rst = 0;
    n = 0;
    while (n < MAXV && inw[n*IN_W] !== 32'bx) begin
      put(12'h001, inw[n*IN_W]);
      for (i = 0; i < NVARS; i = i + 1) put(12'h100 + i, inw[n*IN_W + 1 + i]);
      for (i = 0; i < NIF; i = i + 1) put(12'h200 + i, inw[n*IN_W + 1 + NVARS + i]);
      put(12'h000, 1);
      t = 0;
      addr = 12'h000;
      #1;
      while (rdata[1] !== 1'b1) begin
        @(negedge clk); t = t + 1;
        if (t > 2000000) begin $display("FAILED vector %0d: no done after %0d cycles", n, t); $finish; end
      end
      expect(12'h380, 0);
      for (i = 0; i < NIF; i = i + 1) expect(12'h200 + i, 1 + i);
      for (i = 0; i < NSTATES; i = i + 1) expect(12'h300 + i, 1 + NIF + i);
      expect(12'h381, 1 + NIF + NSTATES);
      expect(12'h382, 2 + NIF + NSTATES);
      expect(12'h383, 3 + NIF + NSTATES);
      addr = 12'h385; #1;
      if (rdata > worst) worst = rdata;
      n = n + 1;
    end
    $display("TESTBENCH OK %0d vectors, at most %0d cycles a slice", n, worst);
    $finish;
  end
endmodule
"#;
