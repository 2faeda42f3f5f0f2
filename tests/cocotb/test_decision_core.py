"""The generated decision core through an independent AXI4-Lite master (cocotbext-axi's
AxiLiteMaster over iverilog): every golden vector replayed over the bus and compared bit
for bit, and the protocol cases a driver of an HLS kernel relies on.

Runs in the core's verilog/ folder beside `inputs.hex` and `outputs.hex` (tests/cocotb.rs
writes them); the addresses come from `regmap.json`, so this also checks the map software
reads against the slave that decodes it.
"""

import json

import cocotb
from cocotb.clock import Clock
from cocotb.triggers import ClockCycles, RisingEdge, with_timeout
from cocotbext.axi import AxiLiteBus, AxiLiteMaster, AxiResp

REGMAP = json.load(open("regmap.json"))
REG = {r["name"]: r["offset"] for r in REGMAP["registers"]}
N_VARS = sum(r["name"].startswith("evidence.") for r in REGMAP["registers"])
N_BELIEF = sum(r["name"].startswith("belief[") for r in REGMAP["registers"])
N_STATES = sum(r["name"].startswith("posterior.") for r in REGMAP["registers"])
EVIDENCE = [r["offset"] for r in REGMAP["registers"] if r["name"].startswith("evidence.")]
BELIEF = [r["offset"] for r in REGMAP["registers"] if r["name"].startswith("belief[")]
POSTERIOR = [r["offset"] for r in REGMAP["registers"] if r["name"].startswith("posterior.")]
EXTERNAL = [r["offset"] for r in REGMAP["registers"] if r["name"].startswith("external.")]
# The decision state (region 5, only in a core that carries it): held, challenger, streak, config.
STATE = [r["offset"] for r in REGMAP["registers"] if r["name"].startswith("state.")]
AP_START, AP_DONE, AP_IDLE, AP_READY = 1, 2, 4, 8


def words(path):
    """The words of a `$readmemh` file, one list per line."""
    rows = []
    for line in open(path):
        line = line.split("//")[0].split()
        if line:
            rows.append([int(w, 16) for w in line])
    return rows


INPUTS = words("inputs.hex")
OUTPUTS = words("outputs.hex")
# Past the map: regions 0 to 4 are control, evidence, belief, posterior, externals, and 5
# the decision state when the core carries it.
OUTSIDE = (6 if STATE else 5) << (REGMAP["addr_bits"] - 3)
STATE_AT = 1 + N_VARS + N_BELIEF + len(EXTERNAL)


async def setup(dut):
    cocotb.start_soon(Clock(dut.ap_clk, 10, unit="ns").start())
    bus = AxiLiteMaster(AxiLiteBus.from_prefix(dut, "s_axi_control"), dut.ap_clk, dut.ap_rst_n, reset_active_level=False)
    dut.ap_rst_n.value = 0
    await ClockCycles(dut.ap_clk, 3)
    dut.ap_rst_n.value = 1
    await ClockCycles(dut.ap_clk, 2)
    return bus


async def write(bus, addr, value, expect=AxiResp.OKAY):
    resp = await bus.write(addr, value.to_bytes(4, "little"))
    assert resp.resp == expect, f"write of {value:#x} at {addr:#x}: {resp.resp}, expected {expect}"


async def read(bus, addr, expect=AxiResp.OKAY):
    resp = await bus.read(addr, 4)
    assert resp.resp == expect, f"read at {addr:#x}: {resp.resp}, expected {expect}"
    return int.from_bytes(resp.data, "little")


async def load(bus, vector):
    await write(bus, REG["kind"], vector[0])
    for x in range(N_VARS):
        await write(bus, EVIDENCE[x], vector[1 + x])
    for i in range(N_BELIEF):
        await write(bus, BELIEF[i], vector[1 + N_VARS + i])
    for e, addr in enumerate(EXTERNAL):
        await write(bus, addr, vector[1 + N_VARS + N_BELIEF + e])
    for k, addr in enumerate(STATE):
        await write(bus, addr, vector[STATE_AT + k])


async def wait_done(bus, limit=100000):
    for _ in range(limit):
        ctrl = await read(bus, REG["ctrl"])
        if ctrl & AP_DONE:
            return ctrl
    raise AssertionError("no ap_done")


async def results(bus):
    out = [await read(bus, REG["p_evidence"])]
    out += [await read(bus, a) for a in BELIEF]
    out += [await read(bus, a) for a in POSTERIOR]
    out += [await read(bus, REG[k]) for k in ("decision", "placement", "fail_safe")]
    out += [await read(bus, a) for a in STATE]
    return out


async def decide(bus, vector):
    await load(bus, vector)
    await write(bus, REG["ctrl"], AP_START)
    await wait_done(bus)
    return await results(bus)


@cocotb.test()
async def every_golden_vector_over_the_bus(dut):
    bus = await setup(dut)
    for n, (vector, want) in enumerate(zip(INPUTS, OUTPUTS)):
        got = await decide(bus, vector)
        assert got == want, f"vector {n}: got {[hex(x) for x in got]}, expected {[hex(x) for x in want]}"


@cocotb.test()
async def ap_done_and_ap_ready_clear_on_read_and_idle_follows_the_run(dut):
    bus = await setup(dut)
    assert await read(bus, REG["ctrl"]) & AP_IDLE, "idle after reset"
    await load(bus, INPUTS[0])
    await write(bus, REG["ctrl"], AP_START)
    busy = await read(bus, REG["ctrl"])
    assert busy & AP_START and not busy & AP_IDLE, f"running: ctrl {busy:#x}"
    first = await wait_done(bus)
    assert first & AP_IDLE and first & AP_READY and not first & AP_START, f"done: ctrl {first:#x}"
    second = await read(bus, REG["ctrl"])
    assert not second & AP_DONE and not second & AP_READY, f"ap_done/ap_ready did not clear on read: {second:#x}"


@cocotb.test()
async def the_interrupt_follows_gie_ier_and_isr_toggles_on_write(dut):
    bus = await setup(dut)
    await write(bus, REG["gie"], 1)
    await write(bus, REG["ier"], 1)
    await load(bus, INPUTS[1])
    await write(bus, REG["ctrl"], AP_START)
    await with_timeout(RisingEdge(dut.interrupt), 200, "us")
    assert await read(bus, REG["isr"]) == 1
    await write(bus, REG["isr"], 1)
    await ClockCycles(dut.ap_clk, 2)
    assert dut.interrupt.value == 0, "ISR toggled to 0 but the interrupt stays high"
    assert await read(bus, REG["isr"]) == 0


@cocotb.test()
async def addresses_outside_the_map_answer_decerr(dut):
    bus = await setup(dut)
    beyond = [EXTERNAL[-1] + 4] if EXTERNAL else []
    beyond += [STATE[-1] + 4] if STATE else []
    for addr in (OUTSIDE, REG["fallback_from"] + 4, EVIDENCE[-1] + 4, BELIEF[-1] + 4, POSTERIOR[-1] + 4, *beyond):
        await read(bus, addr, AxiResp.DECERR)
        await write(bus, addr, 0, AxiResp.DECERR)


@cocotb.test()
async def read_only_registers_refuse_writes_and_keep_their_values(dut):
    bus = await setup(dut)
    got = await decide(bus, INPUTS[2])
    for name in ("cycles", "p_evidence", "decision", "placement", "fail_safe", "fallback_from"):
        before = await read(bus, REG[name])
        await write(bus, REG[name], 0x1234, AxiResp.SLVERR)
        assert await read(bus, REG[name]) == before, f"{name} changed by a refused write"
    await write(bus, POSTERIOR[0], 0, AxiResp.SLVERR)
    assert await results(bus) == got


@cocotb.test()
async def while_busy_inputs_refuse_writes_and_ram_reads_answer_slverr(dut):
    bus = await setup(dut)
    await load(bus, INPUTS[3])
    await write(bus, REG["ctrl"], AP_START)
    await read(bus, POSTERIOR[0], AxiResp.SLVERR)
    await read(bus, BELIEF[0], AxiResp.SLVERR)
    await write(bus, EVIDENCE[0], 0, AxiResp.SLVERR)
    await write(bus, BELIEF[0], 0, AxiResp.SLVERR)
    await write(bus, REG["kind"], 1 - INPUTS[3][0], AxiResp.SLVERR)
    for addr in STATE:
        await write(bus, addr, 0, AxiResp.SLVERR)
    await wait_done(bus)
    assert await results(bus) == OUTPUTS[3], "a refused write while busy changed the decision"


@cocotb.test()
async def byte_strobes_write_evidence_bytes_and_a_partial_belief_write_is_refused(dut):
    bus = await setup(dut)
    await write(bus, EVIDENCE[0], 0xFFFFFFFF)
    resp = await bus.write(EVIDENCE[0], bytes([0x01]))
    assert resp.resp == AxiResp.OKAY
    assert await read(bus, EVIDENCE[0]) == 0xFF01, "a one-byte write did not merge into the low byte"
    resp = await bus.write(BELIEF[0] + 1, bytes([0x7F]))
    assert resp.resp == AxiResp.SLVERR, f"a partial belief write answered {resp.resp}"


@cocotb.test()
async def back_to_back_and_interleaved_transactions(dut):
    bus = await setup(dut)
    vector = INPUTS[4]
    # Every input written at once (the master pipelines them), reads interleaved with writes.
    writes = [cocotb.start_soon(write(bus, REG["kind"], vector[0]))]
    writes += [cocotb.start_soon(write(bus, EVIDENCE[x], vector[1 + x])) for x in range(N_VARS)]
    reads = [cocotb.start_soon(read(bus, REG["ctrl"])) for _ in range(4)]
    writes += [cocotb.start_soon(write(bus, BELIEF[i], vector[1 + N_VARS + i])) for i in range(N_BELIEF)]
    writes += [cocotb.start_soon(write(bus, a, vector[1 + N_VARS + N_BELIEF + e])) for e, a in enumerate(EXTERNAL)]
    writes += [cocotb.start_soon(write(bus, a, vector[STATE_AT + k])) for k, a in enumerate(STATE)]
    for t in writes + reads:
        await t
    await write(bus, REG["ctrl"], AP_START)
    await wait_done(bus)
    assert await results(bus) == OUTPUTS[4]


@cocotb.test()
async def a_reset_mid_decision_leaves_a_core_that_decides_correctly(dut):
    bus = await setup(dut)
    await load(bus, INPUTS[5])
    await write(bus, REG["ctrl"], AP_START)
    await ClockCycles(dut.ap_clk, 40)
    dut.ap_rst_n.value = 0
    await ClockCycles(dut.ap_clk, 3)
    dut.ap_rst_n.value = 1
    await ClockCycles(dut.ap_clk, 2)
    ctrl = await read(bus, REG["ctrl"])
    assert ctrl & AP_IDLE and not ctrl & AP_START, f"after reset: ctrl {ctrl:#x}"
    assert await decide(bus, INPUTS[5]) == OUTPUTS[5]


@cocotb.test()
async def auto_restart_decides_again_on_the_belief_it_wrote(dut):
    bus = await setup(dut)
    await load(bus, INPUTS[6])
    await write(bus, REG["ctrl"], AP_START | 0x80)
    await wait_done(bus)
    ctrl = await read(bus, REG["ctrl"])
    assert ctrl & AP_START, f"auto_restart: ap_start cleared ({ctrl:#x})"
    await write(bus, REG["ctrl"], 0)
    await wait_done(bus)


@cocotb.test()
async def state_words_out_of_range_are_refused_and_the_core_carries_its_state(dut):
    """Without state registers there is nothing to refuse; with them, a held scenario or a
    challenger beyond the scenarios, a configuration beyond the regions' and a partial
    write answer SLVERR and change nothing, and a core left alone starts each decision from
    the state the last one left (what a driver that never writes the state relies on)."""
    bus = await setup(dut)
    if not STATE:
        return
    held, challenger, streak, config = STATE
    for addr, bad in ((held, N_STATES), (challenger, N_STATES), (held, 0x1_0000), (config, 0xFFFF)):
        before = await read(bus, addr)
        await write(bus, addr, bad, AxiResp.SLVERR)
        assert await read(bus, addr) == before, f"a refused write of {bad:#x} at {addr:#x} changed it"
    resp = await bus.write(streak, bytes([0x01]))
    assert resp.resp == AxiResp.SLVERR, f"a partial state write answered {resp.resp}"
    await write(bus, held, 0xFFFFFFFF)
    assert await read(bus, held) == 0xFFFFFFFF
    # The trace vectors follow each other: each starts from the state the previous one left.
    for n in range(1, len(INPUTS)):
        if INPUTS[n][0] == 1 and INPUTS[n][STATE_AT:] == OUTPUTS[n - 1][-4:] and INPUTS[n][STATE_AT:] != [0xFFFFFFFF, 0xFFFFFFFF, 0, 0]:
            await decide(bus, INPUTS[n - 1])
            await write(bus, REG["kind"], INPUTS[n][0])
            for x in range(N_VARS):
                await write(bus, EVIDENCE[x], INPUTS[n][1 + x])
            for i in range(N_BELIEF):
                await write(bus, BELIEF[i], INPUTS[n][1 + N_VARS + i])
            for e, addr in enumerate(EXTERNAL):
                await write(bus, addr, INPUTS[n][1 + N_VARS + N_BELIEF + e])
            await write(bus, REG["ctrl"], AP_START)
            await wait_done(bus)
            assert await results(bus) == OUTPUTS[n], f"vector {n} from the state the core kept"
            return
    raise AssertionError("no trace vector starts from a state another left")
