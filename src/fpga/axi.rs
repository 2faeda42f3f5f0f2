//! The decision core's host interface: an AXI4-Lite slave with the Vitis HLS control
//! layout (`s_axi_control_*`, `ap_clk`, `ap_rst_n`, `interrupt`), so the core drops into a
//! Vivado block design like an HLS kernel, and its register map written for software
//! (`regmap.json`, `decision_core_regs.h`) from the same table the Verilog decodes.
//!
//! Byte addresses. Region 0 (from 0x00): control (bit 0 ap_start, 1 ap_done clear-on-read,
//! 2 ap_idle, 3 ap_ready clear-on-read, 7 auto_restart), GIE, IER, ISR (toggle on write),
//! then the slice kind and the results. Regions 1 to 4: the evidence per DBN variable, the
//! belief words, the posterior per scenario and the MCDM's external factors, one word each,
//! `4 << index_bits` bytes apart. Region 5, only in a core whose decision carries state:
//! the held scenario, the challenger, its streak and the configuration of the regions
//! (`STATE`), written before a start and replaced by the state after the decision.
//! An address outside the map answers DECERR; a write to a read-only register, a write of
//! an input while the core runs, a belief write without all four byte strobes, and a read
//! of the belief or the posterior while the core runs answer SLVERR and change nothing.

use std::fmt::Write;

/// One register as software sees it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Register {
    /// Its name (`evidence.<variable>`, `belief[i]`, `posterior.<scenario>`, ...).
    pub name: String,
    /// Byte offset from the slave's base address.
    pub offset: u32,
    /// Bits that carry data.
    pub width: u32,
    /// `r`, `w` or `rw`.
    pub access: &'static str,
    /// What it holds.
    pub meaning: String,
}

/// The register map of one core.
#[derive(Clone, Debug)]
pub struct RegisterMap {
    /// Bits of a word index within a region (a region is `1 << index_bits` words).
    pub index_bits: u32,
    /// Bits of a byte address (three region bits, the index, two byte bits).
    pub addr_bits: u32,
    /// Every register, by offset.
    pub registers: Vec<Register>,
    /// Region 5 holds the decision state (`STATE`).
    pub stateful: bool,
}

/// Region 0's registers: word index, name, width, access, meaning.
const CONTROL: [(u32, &str, u32, &str, &str); 11] = [
    (
        0,
        "ctrl",
        8,
        "rw",
        "bit 0 ap_start (write 1 to start; reads 1 until the decision is done), bit 1 ap_done (clear on read), bit 2 ap_idle, bit 3 ap_ready (clear on read), bit 7 auto_restart",
    ),
    (1, "gie", 1, "rw", "global interrupt enable"),
    (2, "ier", 2, "rw", "interrupt enable: bit 0 ap_done, bit 1 ap_ready"),
    (3, "isr", 2, "rw", "interrupt status: bit 0 ap_done, bit 1 ap_ready (a 1 written toggles the bit)"),
    (4, "kind", 1, "rw", "slice kind: 0 slice 0 (initial plan), 1 a later slice"),
    (5, "cycles", 32, "r", "cycles the last decision took"),
    (6, "p_evidence", 32, "r", "P(e_t given the past) in Q1.N (0 when the slice failed safe)"),
    (7, "decision", 32, "r", "the scenario flown next (0xffffffff: none)"),
    (8, "placement", 32, "r", "its placement: index among the scenario's alternatives (0xffffffff: none)"),
    (9, "fail_safe", 1, "r", "1 when the evidence was impossible and the slice failed safe"),
    (
        10,
        "fallback_from",
        32,
        "r",
        "the scenario that had no eligible placement, when the decision is its fallback (0xffffffff: none)",
    ),
];

/// Region 5's registers (a core that carries decision state): word index, name, width,
/// meaning. Each is rw, full-word writes only; a held scenario or challenger beyond the
/// scenarios (but 0xffffffff, none) or a configuration beyond the regions' answers SLVERR.
pub const STATE: [(u32, &str, u32, &str); 4] = [
    (0, "held", 16, "the held scenario (0xffffffff: none): written before the start, the one decided once done"),
    (1, "challenger", 16, "the scenario waiting to replace the held one (0xffffffff: none)"),
    (2, "streak", 32, "slices in a row the challenger has led the held scenario by its margin"),
    (3, "config", 16, "what the reconfigurable regions hold (configuration number; 0: take-off)"),
];

/// Bits of an index below `n` (at least 1).
pub(super) fn bits(n: usize) -> u32 {
    (usize::BITS - n.saturating_sub(1).leading_zeros()).max(1)
}

/// Region `r`'s first byte when a region holds `1 << index_bits` words.
fn region_base(index_bits: u32, r: u32) -> u32 {
    r << (index_bits + 2)
}

/// The index of the first of region 0's registers that `pick` accepts.
fn control_index(pick: impl Fn(&(u32, &str, u32, &str, &str)) -> bool) -> usize {
    CONTROL.iter().position(pick).expect("the control table has it")
}

/// Number of region-0 registers (the first index past them is outside the map).
pub const N_CONTROL: u32 = CONTROL.len() as u32;

impl RegisterMap {
    /// The map of a core over `vars` (DBN variable names), `n_belief` belief words,
    /// `scenarios` and the MCDM's `externals` (names) in Q1.`frac_bits`.
    /// With `stateful`, region 5 holds the decision state.
    pub fn new(
        vars: &[&str],
        n_belief: usize,
        (scenarios, externals): (&[&str], &[&str]),
        frac_bits: u32,
        stateful: bool,
    ) -> RegisterMap {
        let most = vars.len().max(n_belief).max(scenarios.len()).max(externals.len()).max(N_CONTROL as usize);
        // One more than the largest count fits the index, so a region's size is a sized literal.
        let index_bits = bits(most + 1);
        let at = |region: u32, i: usize| region_base(index_bits, region) + 4 * i as u32;
        let mut registers: Vec<Register> = CONTROL
            .iter()
            .map(|&(i, name, width, access, meaning)| Register {
                name: name.to_string(),
                offset: at(0, i as usize),
                width,
                access,
                meaning: meaning.to_string(),
            })
            .collect();
        for (x, v) in vars.iter().enumerate() {
            registers.push(Register {
                name: format!("evidence.{v}"),
                offset: at(1, x),
                width: 16,
                access: "rw",
                meaning: format!("the observed state of `{v}` (its index), 0xffffffff unobserved"),
            });
        }
        for i in 0..n_belief {
            registers.push(Register {
                name: format!("belief[{i}]"),
                offset: at(2, i),
                width: 32,
                access: "rw",
                meaning: format!(
                    "belief word {i} in Q1.{frac_bits}: written before the start, the next belief once done (full-word writes)"
                ),
            });
        }
        for (s, name) in scenarios.iter().enumerate() {
            registers.push(Register {
                name: format!("posterior.{name}"),
                offset: at(3, s),
                width: 32,
                access: "r",
                meaning: format!("posterior of scenario `{name}` in Q1.{frac_bits}"),
            });
        }
        for (e, name) in externals.iter().enumerate() {
            registers.push(Register {
                name: format!("external.{name}"),
                offset: at(4, e),
                width: 16,
                access: "rw",
                meaning: format!(
                    "the observed state of the MCDM's external factor `{name}` (its index), 0xffffffff unobserved: the placement is looked up under it"
                ),
            });
        }
        for (i, name, width, meaning) in STATE.iter().filter(|_| stateful) {
            registers.push(Register {
                name: format!("state.{name}"),
                offset: at(5, *i as usize),
                width: *width,
                access: "rw",
                meaning: meaning.to_string(),
            });
        }
        RegisterMap { index_bits, addr_bits: index_bits + 5, registers, stateful }
    }

    /// The byte offset of region `r` (0 control, 1 evidence, 2 belief, 3 posterior, 4
    /// externals, 5 the decision state).
    pub fn region(&self, r: u32) -> u32 {
        region_base(self.index_bits, r)
    }

    /// `verilog/regmap.json`: `{"top", "max_cycles", "addr_bits", "registers": [...]}`.
    pub fn json(&self, top: &str, max_cycles: usize) -> String {
        let registers: Vec<serde_json::Value> = self
            .registers
            .iter()
            .map(|r| {
                serde_json::json!({
                    "name": r.name, "offset": r.offset, "width": r.width, "access": r.access, "meaning": r.meaning,
                })
            })
            .collect();
        let doc = serde_json::json!({
            "top": top, "max_cycles": max_cycles, "addr_bits": self.addr_bits, "registers": registers,
        });
        serde_json::to_string_pretty(&doc).unwrap_or_default() + "\n"
    }

    /// `verilog/decision_core_regs.h`: the offsets as C macros (arrays by index; each
    /// element's name in a comment, since spec names need not be C identifiers).
    pub fn c_header(&self, head: &str) -> String {
        let region = |r: u32| self.region(r);
        let mut h = format!("{head}#ifndef DECISION_CORE_REGS_H\n#define DECISION_CORE_REGS_H\n\n");
        for (i, name, _, access, meaning) in CONTROL {
            let _ = writeln!(
                h,
                "/* {access}: {} */\n#define SORTIE_REG_{} 0x{:03x}u",
                crate::escape::c_comment(meaning),
                name.to_uppercase(),
                4 * i
            );
        }
        let _ = writeln!(
            h,
            "\n#define SORTIE_CTRL_AP_START 0x01u\n#define SORTIE_CTRL_AP_DONE 0x02u\n#define SORTIE_CTRL_AP_IDLE 0x04u\n#define SORTIE_CTRL_AP_READY 0x08u\n#define SORTIE_CTRL_AUTO_RESTART 0x80u\n"
        );
        let _ = writeln!(h, "/* rw: evidence of DBN variable x (its state's index, 0xffffffff unobserved). */");
        let _ = writeln!(h, "#define SORTIE_REG_EVIDENCE(x) (0x{:03x}u + 4u * (x))", region(1));
        let _ = writeln!(h, "/* rw: belief word i (written before the start, the next belief once done). */");
        let _ = writeln!(h, "#define SORTIE_REG_BELIEF(i) (0x{:03x}u + 4u * (i))", region(2));
        let _ = writeln!(h, "/* r: posterior of scenario s. */");
        let _ = writeln!(h, "#define SORTIE_REG_POSTERIOR(s) (0x{:03x}u + 4u * (s))", region(3));
        let _ = writeln!(h, "/* rw: the MCDM's external factor e (its state's index, 0xffffffff unobserved). */");
        let _ = writeln!(h, "#define SORTIE_REG_EXTERNAL(e) (0x{:03x}u + 4u * (e))\n", region(4));
        for (i, name, _, meaning) in STATE.iter().filter(|_| self.stateful) {
            let _ = writeln!(
                h,
                "/* rw: {} */\n#define SORTIE_REG_STATE_{} 0x{:03x}u",
                crate::escape::c_comment(meaning),
                name.to_uppercase(),
                region(5) + 4 * i
            );
        }
        for r in self.registers.iter().filter(|r| r.name.contains(['.', '['])) {
            let _ = writeln!(h, "/* 0x{:03x}: {} */", r.offset, crate::escape::c_comment(&r.name));
        }
        h + "\n#endif\n"
    }
}

/// The module header: the HLS kernel's ports, the AXI address `addr_bits` wide.
pub fn ports(addr_bits: u32) -> String {
    let a = addr_bits - 1;
    format!(
        "module decision_core (
  input  wire        ap_clk,
  input  wire        ap_rst_n,
  input  wire [{a}:0] s_axi_control_AWADDR,
  input  wire        s_axi_control_AWVALID,
  output wire        s_axi_control_AWREADY,
  input  wire [31:0] s_axi_control_WDATA,
  input  wire [3:0]  s_axi_control_WSTRB,
  input  wire        s_axi_control_WVALID,
  output wire        s_axi_control_WREADY,
  output wire [1:0]  s_axi_control_BRESP,
  output wire        s_axi_control_BVALID,
  input  wire        s_axi_control_BREADY,
  input  wire [{a}:0] s_axi_control_ARADDR,
  input  wire        s_axi_control_ARVALID,
  output wire        s_axi_control_ARREADY,
  output wire [31:0] s_axi_control_RDATA,
  output wire [1:0]  s_axi_control_RRESP,
  output wire        s_axi_control_RVALID,
  input  wire        s_axi_control_RREADY,
  // The HLS kernel's name for the port, which is also a C++ word verilator warns about.
  /* verilator lint_off SYMRSVDWORD */
  output wire        interrupt
  /* verilator lint_on SYMRSVDWORD */
);
"
    )
}

/// The slave's channels and decode, for a core over `n_vars` variables, `n_if` belief
/// words and `n_states` scenarios: one write and one read in flight; a write is done in
/// the cycle its address and data have both arrived (`wr_ok` when it is accepted), a read
/// answers two cycles after its address (the belief and the posterior come from block
/// RAM). The controller performs the writes' effects (`wr_ok`, `wr_region`, `wr_index`,
/// `w_data`, `w_strb`) and the clear-on-read (`rd_ctrl`).
pub fn slave_rtl(map: &RegisterMap, n_vars: usize, n_if: usize, n_states: usize, n_ext: usize) -> String {
    let (rb, ax) = (map.index_bits, map.addr_bits);
    let lit = |n: usize| format!("{rb}'d{n}");
    let limit = |region: &str, idx: &str| {
        let mut ext = if n_ext > 0 { format!("{region} == 3'd4 ? {idx} < {} : ", lit(n_ext)) } else { String::new() };
        if map.stateful {
            let _ = write!(ext, "{region} == 3'd5 ? {idx} < {} : ", lit(STATE.len()));
        }
        format!(
            "{region} == 3'd0 ? {idx} < {} : {region} == 3'd1 ? {idx} < {} : {region} == 3'd2 ? {idx} < {} : {region} == 3'd3 ? {idx} < {} : {ext}1'b0",
            lit(N_CONTROL as usize),
            lit(n_vars),
            lit(n_if),
            lit(n_states)
        )
    };
    let mut c = String::new();
    let _ = writeln!(
        c,
        "  // AXI4-Lite: regions of {} words, region = address[{}:{}], word = address[{}:2].",
        1u32 << rb,
        ax - 1,
        rb + 2,
        rb + 1
    );
    let _ = writeln!(c, "  localparam [1:0] OKAY = 2'b00, SLVERR = 2'b10, DECERR = 2'b11;");
    let _ = writeln!(
        c,
        "  reg aw_have, w_have, bvalid;\n  reg [{}:0] aw_addr;\n  reg [31:0] w_data;\n  reg [3:0] w_strb;\n  reg [1:0] bresp;",
        ax - 1
    );
    c.push_str("  assign s_axi_control_AWREADY = !aw_have && !bvalid;\n  assign s_axi_control_WREADY = !w_have && !bvalid;\n  assign s_axi_control_BVALID = bvalid;\n  assign s_axi_control_BRESP = bresp;\n");
    let _ = writeln!(
        c,
        "  wire wr_go = aw_have && w_have && !bvalid;\n  wire [2:0] wr_region = aw_addr[{}:{}];\n  wire [{}:0] wr_index = aw_addr[{}:2];",
        ax - 1,
        rb + 2,
        rb - 1,
        rb + 1
    );
    let _ = writeln!(c, "  wire wr_in_map = {};", limit("wr_region", "wr_index"));
    c.push_str(&write_refusals(map.stateful, &lit));
    c.push_str("  wire wr_ok = wr_go && wr_in_map && !wr_refused;\n");
    c.push_str(WRITE_CHANNEL);
    let _ = writeln!(
        c,
        "  localparam [1:0] R_IDLE = 0, R_ADDR = 1, R_DATA = 2, R_RESP = 3;\n  reg [1:0] rs;\n  reg [{}:0] ar_addr;\n  reg [31:0] rdata;\n  reg [1:0] rresp;",
        ax - 1
    );
    c.push_str("  assign s_axi_control_ARREADY = rs == R_IDLE;\n  assign s_axi_control_RVALID = rs == R_RESP;\n  assign s_axi_control_RDATA = rdata;\n  assign s_axi_control_RRESP = rresp;\n");
    let _ = writeln!(
        c,
        "  wire [2:0] rd_region = ar_addr[{}:{}];\n  wire [{}:0] rd_index = ar_addr[{}:2];",
        ax - 1,
        rb + 2,
        rb - 1,
        rb + 1
    );
    let _ = writeln!(c, "  wire rd_in_map = {};", limit("rd_region", "rd_index"));
    c.push_str("  wire rd_ram = rd_region == 3'd2 || rd_region == 3'd3;\n");
    c.push_str("  wire rd_ctrl = rs == R_DATA && rd_in_map && rd_region == 3'd0 && rd_index == 0;\n");
    c.push_str(
        "  // No start while a read waits on bank 0's port.\n  wire can_start = rs != R_ADDR && rs != R_DATA;\n",
    );
    c.push_str("  reg [31:0] rd_value;\n");
    c
}

/// Which accepted writes are refused (SLVERR): a read-only register, an input while the
/// core runs, a partial belief write and, with `stateful`, a state word out of range.
fn write_refusals(stateful: bool, lit: &dyn Fn(usize) -> String) -> String {
    let mut c = String::new();
    let _ = writeln!(
        c,
        "  wire wr_read_only = wr_region == 3'd3 || (wr_region == 3'd0 && wr_index >= {});",
        lit(control_index(|r| r.3 == "r"))
    );
    let state = if stateful { " || wr_region == 3'd5" } else { "" };
    let _ = writeln!(
        c,
        "  wire wr_input = wr_region == 3'd1 || wr_region == 3'd2 || wr_region == 3'd4{state} || (wr_region == 3'd0 && wr_index == {});",
        lit(control_index(|r| r.1 == "kind"))
    );
    if stateful {
        // A state word the core could not hold is refused, not truncated.
        let _ = writeln!(
            c,
            "  wire wr_state_bad = wr_region == 3'd5 && (w_strb != 4'hf ||\n    ((wr_index == {} || wr_index == {}) && w_data != 32'hffffffff && w_data >= NSTATES32) ||\n    (wr_index == {} && w_data >= NCONFIGS32));",
            lit(0),
            lit(1),
            lit(3)
        );
        c.push_str("  wire wr_refused = wr_read_only || (busy && wr_input) || (wr_region == 3'd2 && w_strb != 4'hf) || wr_state_bad;\n");
    } else {
        c.push_str(
            "  wire wr_refused = wr_read_only || (busy && wr_input) || (wr_region == 3'd2 && w_strb != 4'hf);\n",
        );
    }
    c
}

/// The write channel's handshakes: an address and a data beat are each taken once, the
/// write is done when both are held, and its response waits for BREADY.
const WRITE_CHANNEL: &str = "  always @(posedge clk) begin
    if (rst) begin
      aw_have <= 0; w_have <= 0; bvalid <= 0; bresp <= OKAY;
    end else begin
      if (s_axi_control_AWVALID && !aw_have && !bvalid) begin aw_have <= 1; aw_addr <= s_axi_control_AWADDR; end
      if (s_axi_control_WVALID && !w_have && !bvalid) begin
        w_have <= 1; w_data <= s_axi_control_WDATA; w_strb <= s_axi_control_WSTRB;
      end
      if (wr_go) begin
        aw_have <= 0; w_have <= 0; bvalid <= 1;
        bresp <= !wr_in_map ? DECERR : wr_refused ? SLVERR : OKAY;
      end
      if (bvalid && s_axi_control_BREADY) bvalid <= 0;
    end
  end
";

/// The slave's read channel: the value mux and the handshakes (after the controller's
/// registers are declared); with `stateful`, region 5 reads the decision state.
pub fn read_rtl(stateful: bool) -> String {
    super::fill(READ_RTL, stateful, &[("{STATE_READ}", "", STATE_READ)])
}

/// Region 5's read values.
const STATE_READ: &str = "      3'd5: case (rd_index)
        0: rd_value = {{16{held == NONE}}, held};
        1: rd_value = {{16{chall == NONE}}, chall};
        2: rd_value = streak;
        3: rd_value = {{(32-CFW){1'b0}}, cfg};
        default: rd_value = 32'd0;
      endcase
";

const READ_RTL: &str = r#"
  always @(*) begin
    rd_value = 32'd0;
    case (rd_region)
      3'd0: case (rd_index)
        0: rd_value = {24'd0, auto_restart, 3'd0, ap_ready, !busy, done, ap_start};
        1: rd_value = {31'd0, gie};
        2: rd_value = {30'd0, ier};
        3: rd_value = {30'd0, isr};
        4: rd_value = {31'd0, kind};
        5: rd_value = cycles;
        6: rd_value = fail_safe ? 32'd0 : pe_word;
        7: rd_value = {{16{decision == NONE}}, decision};
        8: rd_value = {{16{placement == NONE}}, placement};
        9: rd_value = {31'd0, fail_safe};
        10: rd_value = {{16{fallback_from == NONE}}, fallback_from};
        default: rd_value = 32'd0;
      endcase
      3'd1: rd_value = {{16{ev_rd == NONE}}, ev_rd};
      3'd2, 3'd3: rd_value = rd_word;
      3'd4: rd_value = {{16{ext_rd == NONE}}, ext_rd};
{STATE_READ}      default: rd_value = 32'd0;
    endcase
  end
  always @(posedge clk) begin
    if (rst) begin
      rs <= R_IDLE; rresp <= OKAY; rdata <= 32'd0;
    end else case (rs)
      R_IDLE: if (s_axi_control_ARVALID) begin ar_addr <= s_axi_control_ARADDR; rs <= R_ADDR; end
      R_ADDR: rs <= R_DATA;
      R_DATA: begin
        rresp <= !rd_in_map ? DECERR : (busy && rd_ram) ? SLVERR : OKAY;
        rdata <= (rd_in_map && !(busy && rd_ram)) ? rd_value : 32'd0;
        rs <= R_RESP;
      end
      default: if (s_axi_control_RREADY) rs <= R_IDLE;
    endcase
  end
  assign interrupt = gie && (isr != 2'b00);
"#;
