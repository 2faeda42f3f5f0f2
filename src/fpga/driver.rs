//! The C driver of the generated core: `sortie_hw.h` and `sortie_hw.c` beside the Verilog,
//! over the register map of `fpga::axi` (its `decision_core_regs.h`). Firmware opens the
//! core's register window (`/dev/uioN` or `/dev/mem` at the slave's base address, mapped
//! with `mmap`) or attaches any other bus (a simulator's: `tests/cosim.rs` runs the same
//! driver against verilator's model of the Verilog), then steps it: write the slice's
//! inputs, start, poll ap_done, read the results. C99 plus POSIX `open`/`mmap` for the
//! window, no allocation.

use std::fmt::Write;

/// `(sortie_hw.h, sortie_hw.c)` for a core over `n_vars` DBN variables, `n_belief` belief
/// words, `n_states` scenarios and `n_ext` external factors, `window` bytes of registers,
/// at most `max_cycles` a nominal decision; `head` is the generated-file comment. With
/// `stateful` (the core carries decision state in region 5), `sortie_hw_set_state` and
/// `sortie_hw_get_state` too.
pub fn generate(
    head: &str,
    (n_vars, n_belief, n_states, n_ext): (usize, usize, usize, usize),
    window: u32,
    max_cycles: usize,
    stateful: bool,
) -> (String, String) {
    let mut h = format!(
        "{head}#ifndef SORTIE_HW_H\n#define SORTIE_HW_H\n\n#include <stdint.h>\n#include \"decision_core_regs.h\"\n\n#ifdef __cplusplus\nextern \"C\" {{\n#endif\n\n"
    );
    let _ = writeln!(
        h,
        "#define SORTIE_HW_VARS {n_vars}\n#define SORTIE_HW_BELIEF {n_belief}\n#define SORTIE_HW_STATES {n_states}\n#define SORTIE_HW_EXTERNALS {n_ext}"
    );
    let _ = writeln!(
        h,
        "/* Bytes of the register window, and the cycles of a nominal decision (a fail-safe slice\n   takes more: one forward pass per candidate observation). */\n#define SORTIE_HW_WINDOW 0x{window:x}u\n#define SORTIE_HW_MAX_CYCLES {max_cycles}u\n"
    );
    if stateful {
        h.push_str("#define SORTIE_HW_STATEFUL 1\n\n");
    }
    h.push_str(&super::fill(HEADER, stateful, &[("{STATE_API}", "", STATE_API)]));
    let mut c = format!("{head}{SOURCE}");
    if stateful {
        c.push_str(STATE_SOURCE);
    }
    (h, c)
}

const HEADER: &str = r#"/* A core: its bus (register reads and writes at byte offsets) and, when opened on a
   device, its mapping. */
typedef struct sortie_hw {
    uint32_t (*read32)(void *ctx, uint32_t offset);
    void (*write32)(void *ctx, uint32_t offset, uint32_t value);
    void *ctx;
    volatile uint32_t *base; /* the mapped window (sortie_hw_open), else 0 */
    int fd;
} sortie_hw;

/* One decision, as the core's registers hold it (Q1.N words; -1 for none). */
typedef struct {
    uint32_t p_evidence;
    uint32_t belief[SORTIE_HW_BELIEF];
    uint32_t posterior[SORTIE_HW_STATES];
    int32_t decision, placement, fail_safe, fallback_from;
    uint32_t cycles;
} sortie_hw_result;

/* Maps the register window of `device` (a UIO device, or /dev/mem) at byte `offset` (a
   page multiple: 0 for UIO, the slave's base address for /dev/mem). 0, or -1 (errno set). */
int sortie_hw_open(sortie_hw *hw, const char *device, uint64_t offset);
/* Unmaps and closes what sortie_hw_open opened. */
void sortie_hw_close(sortie_hw *hw);
/* Drives the core over another bus: read32/write32 at byte offsets (a simulator's). */
void sortie_hw_attach(sortie_hw *hw, uint32_t (*read32)(void *, uint32_t),
                      void (*write32)(void *, uint32_t, uint32_t), void *ctx);

/* One slice: `kind` 0 for slice 0 (belief ignored) or 1, ev[x] the observed state of DBN
   variable x or -1, ext[e] the state of external factor e or -1 (SORTIE_HW_EXTERNALS of
   them; may be 0 when there are none), belief the words the slice starts from. Writes the
   inputs, starts the core and polls ap_done at most `polls` times. 0 when done, -1 when
   the core did not finish. */
int sortie_hw_step(sortie_hw *hw, int kind, const int32_t *ev, const int32_t *ext, const uint32_t *belief,
                   long polls);
/* The results of the last decision. */
void sortie_hw_read(sortie_hw *hw, sortie_hw_result *out);
{STATE_API}
#ifdef __cplusplus
}
#endif

#endif
"#;

/// The decision state's part of the header.
const STATE_API: &str = r#"
/* What the decision carries between slices: the held scenario and its challenger (-1:
   none), the challenger's streak, the configuration of the reconfigurable regions. The
   core keeps it in its registers from one decision to the next (reset: none, 0, take-off);
   write it only to start elsewhere (a replay, a restart from a log). */
typedef struct {
    int32_t held, challenger;
    uint32_t streak, config;
} sortie_hw_state;

/* Writes the state the next decision starts from. 0, or -1 when the core refused a word
   (out of range; the read back differs). */
int sortie_hw_set_state(sortie_hw *hw, const sortie_hw_state *state);
/* The state after the last decision. */
void sortie_hw_get_state(sortie_hw *hw, sortie_hw_state *state);
"#;

/// The decision state's functions.
const STATE_SOURCE: &str = r#"
int sortie_hw_set_state(sortie_hw *hw, const sortie_hw_state *state) {
    sortie_hw_state back;
    hw->write32(hw->ctx, SORTIE_REG_STATE_HELD, (uint32_t)state->held);
    hw->write32(hw->ctx, SORTIE_REG_STATE_CHALLENGER, (uint32_t)state->challenger);
    hw->write32(hw->ctx, SORTIE_REG_STATE_STREAK, state->streak);
    hw->write32(hw->ctx, SORTIE_REG_STATE_CONFIG, state->config);
    sortie_hw_get_state(hw, &back);
    return back.held == state->held && back.challenger == state->challenger && back.streak == state->streak
                   && back.config == state->config
               ? 0
               : -1;
}

void sortie_hw_get_state(sortie_hw *hw, sortie_hw_state *state) {
    state->held = (int32_t)hw->read32(hw->ctx, SORTIE_REG_STATE_HELD);
    state->challenger = (int32_t)hw->read32(hw->ctx, SORTIE_REG_STATE_CHALLENGER);
    state->streak = hw->read32(hw->ctx, SORTIE_REG_STATE_STREAK);
    state->config = hw->read32(hw->ctx, SORTIE_REG_STATE_CONFIG);
}
"#;

const SOURCE: &str = r#"#define _POSIX_C_SOURCE 200809L
#include "sortie_hw.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <unistd.h>

static uint32_t mmio_read(void *ctx, uint32_t offset) {
    volatile uint32_t *base = (volatile uint32_t *)ctx;
    return base[offset / 4];
}

static void mmio_write(void *ctx, uint32_t offset, uint32_t value) {
    volatile uint32_t *base = (volatile uint32_t *)ctx;
    base[offset / 4] = value;
}

int sortie_hw_open(sortie_hw *hw, const char *device, uint64_t offset) {
    int fd = open(device, O_RDWR | O_SYNC);
    if (fd < 0) return -1;
    void *p = mmap(0, SORTIE_HW_WINDOW, PROT_READ | PROT_WRITE, MAP_SHARED, fd, (off_t)offset);
    if (p == MAP_FAILED) {
        close(fd);
        return -1;
    }
    sortie_hw_attach(hw, mmio_read, mmio_write, p);
    hw->base = (volatile uint32_t *)p;
    hw->fd = fd;
    return 0;
}

void sortie_hw_close(sortie_hw *hw) {
    if (hw->base) munmap((void *)hw->base, SORTIE_HW_WINDOW);
    if (hw->fd >= 0) close(hw->fd);
    hw->base = 0;
    hw->fd = -1;
}

void sortie_hw_attach(sortie_hw *hw, uint32_t (*read32)(void *, uint32_t),
                      void (*write32)(void *, uint32_t, uint32_t), void *ctx) {
    hw->read32 = read32;
    hw->write32 = write32;
    hw->ctx = ctx;
    hw->base = 0;
    hw->fd = -1;
}

int sortie_hw_step(sortie_hw *hw, int kind, const int32_t *ev, const int32_t *ext, const uint32_t *belief,
                   long polls) {
    hw->write32(hw->ctx, SORTIE_REG_KIND, kind ? 1u : 0u);
    for (int x = 0; x < SORTIE_HW_VARS; x++)
        hw->write32(hw->ctx, SORTIE_REG_EVIDENCE(x), ev[x] < 0 ? 0xffffffffu : (uint32_t)ev[x]);
    for (int i = 0; i < SORTIE_HW_BELIEF; i++) hw->write32(hw->ctx, SORTIE_REG_BELIEF(i), belief[i]);
    for (int e = 0; e < SORTIE_HW_EXTERNALS; e++)
        hw->write32(hw->ctx, SORTIE_REG_EXTERNAL(e), ext[e] < 0 ? 0xffffffffu : (uint32_t)ext[e]);
    hw->write32(hw->ctx, SORTIE_REG_CTRL, SORTIE_CTRL_AP_START);
    /* ap_done clears on read: one read that sees it ends the wait. */
    for (long k = 0; k < polls; k++)
        if (hw->read32(hw->ctx, SORTIE_REG_CTRL) & SORTIE_CTRL_AP_DONE) return 0;
    return -1;
}

void sortie_hw_read(sortie_hw *hw, sortie_hw_result *out) {
    out->p_evidence = hw->read32(hw->ctx, SORTIE_REG_P_EVIDENCE);
    for (int i = 0; i < SORTIE_HW_BELIEF; i++) out->belief[i] = hw->read32(hw->ctx, SORTIE_REG_BELIEF(i));
    for (int s = 0; s < SORTIE_HW_STATES; s++) out->posterior[s] = hw->read32(hw->ctx, SORTIE_REG_POSTERIOR(s));
    out->decision = (int32_t)hw->read32(hw->ctx, SORTIE_REG_DECISION);
    out->placement = (int32_t)hw->read32(hw->ctx, SORTIE_REG_PLACEMENT);
    out->fail_safe = (int32_t)hw->read32(hw->ctx, SORTIE_REG_FAIL_SAFE);
    out->fallback_from = (int32_t)hw->read32(hw->ctx, SORTIE_REG_FALLBACK_FROM);
    out->cycles = hw->read32(hw->ctx, SORTIE_REG_CYCLES);
}
"#;
