// Co-simulation of the generated C driver (sortie_hw.c) against verilator's model of the
// generated Verilog: the driver's register reads and writes become AXI4-Lite transactions
// on the model, cycle by cycle. Replays every golden vector (inputs.hex, outputs.hex in
// the working directory, beside the core's .hex files) through sortie_hw_step/read and
// prints one `COSIM OK n vectors` or `FAILED ...` line.
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "Vdecision_core.h"
#include "verilated.h"

#include "sortie_hw.h"

static Vdecision_core *top;

static void tick() {
    top->ap_clk = 0;
    top->eval();
    top->ap_clk = 1;
    top->eval();
}

static void fail(const char *what, uint32_t offset, uint32_t resp) {
    std::printf("FAILED %s at 0x%x: response %u\n", what, offset, resp);
    std::exit(1);
}

static void bus_write(void *, uint32_t offset, uint32_t value) {
    top->s_axi_control_AWADDR = offset;
    top->s_axi_control_AWVALID = 1;
    top->s_axi_control_WDATA = value;
    top->s_axi_control_WSTRB = 0xf;
    top->s_axi_control_WVALID = 1;
    top->s_axi_control_BREADY = 1;
    // A handshake happens at the edge where VALID and READY are both high.
    while (top->s_axi_control_AWVALID || top->s_axi_control_WVALID) {
        top->eval();
        bool aw = top->s_axi_control_AWVALID && top->s_axi_control_AWREADY;
        bool w = top->s_axi_control_WVALID && top->s_axi_control_WREADY;
        tick();
        if (aw) top->s_axi_control_AWVALID = 0;
        if (w) top->s_axi_control_WVALID = 0;
    }
    for (;;) {
        top->eval();
        bool b = top->s_axi_control_BVALID;
        uint32_t resp = top->s_axi_control_BRESP;
        tick();
        if (b) {
            if (resp != 0) fail("write", offset, resp);
            return;
        }
    }
}

static uint32_t bus_read(void *, uint32_t offset) {
    top->s_axi_control_ARADDR = offset;
    top->s_axi_control_ARVALID = 1;
    top->s_axi_control_RREADY = 1;
    for (;;) {
        top->eval();
        bool ar = top->s_axi_control_ARREADY;
        tick();
        if (ar) break;
    }
    top->s_axi_control_ARVALID = 0;
    for (;;) {
        top->eval();
        bool r = top->s_axi_control_RVALID;
        uint32_t data = top->s_axi_control_RDATA, resp = top->s_axi_control_RRESP;
        tick();
        if (r) {
            if (resp != 0) fail("read", offset, resp);
            return data;
        }
    }
}

static bool words(FILE *f, std::vector<uint32_t> &out, size_t n) {
    out.resize(n);
    for (size_t k = 0; k < n; k++)
        if (std::fscanf(f, "%x", &out[k]) != 1) return false;
    return true;
}

int main(int argc, char **argv) {
    Verilated::commandArgs(argc, argv);
    top = new Vdecision_core;
    top->ap_rst_n = 0;
    for (int k = 0; k < 4; k++) tick();
    top->ap_rst_n = 1;
    tick();
    sortie_hw hw;
    sortie_hw_attach(&hw, bus_read, bus_write, nullptr);
    FILE *in = std::fopen("inputs.hex", "r"), *want = std::fopen("outputs.hex", "r");
    if (!in || !want) {
        std::printf("FAILED cannot open the vector files\n");
        return 1;
    }
#ifdef SORTIE_HW_STATEFUL
    // The decision state's four words follow the inputs and the outputs.
    const size_t n_state = 4;
#else
    const size_t n_state = 0;
#endif
    const size_t n_in = 1 + SORTIE_HW_VARS + SORTIE_HW_BELIEF + SORTIE_HW_EXTERNALS + n_state;
    const size_t n_out = 1 + SORTIE_HW_BELIEF + SORTIE_HW_STATES + 3 + n_state;
    std::vector<uint32_t> v, w;
    long n = 0;
    while (words(in, v, n_in)) {
        if (!words(want, w, n_out)) {
            std::printf("FAILED vector %ld: outputs.hex ends early\n", n);
            return 1;
        }
        int32_t ev[SORTIE_HW_VARS + 1], ext[SORTIE_HW_EXTERNALS + 1];
        for (int x = 0; x < SORTIE_HW_VARS; x++) ev[x] = (int32_t)v[1 + x];
        for (int e = 0; e < SORTIE_HW_EXTERNALS; e++) ext[e] = (int32_t)v[1 + SORTIE_HW_VARS + SORTIE_HW_BELIEF + e];
#ifdef SORTIE_HW_STATEFUL
        const uint32_t *sv = &v[1 + SORTIE_HW_VARS + SORTIE_HW_BELIEF + SORTIE_HW_EXTERNALS];
        sortie_hw_state from = {(int32_t)sv[0], (int32_t)sv[1], sv[2], sv[3]};
        if (sortie_hw_set_state(&hw, &from) != 0) {
            std::printf("FAILED vector %ld: the core did not take the state\n", n);
            return 1;
        }
#endif
        if (sortie_hw_step(&hw, (int)v[0], ev, ext, &v[1 + SORTIE_HW_VARS], 100000) != 0) {
            std::printf("FAILED vector %ld: no ap_done\n", n);
            return 1;
        }
        sortie_hw_result r;
        sortie_hw_read(&hw, &r);
        std::vector<uint32_t> got{r.p_evidence};
        for (int i = 0; i < SORTIE_HW_BELIEF; i++) got.push_back(r.belief[i]);
        for (int s = 0; s < SORTIE_HW_STATES; s++) got.push_back(r.posterior[s]);
        got.push_back((uint32_t)r.decision);
        got.push_back((uint32_t)r.placement);
        got.push_back((uint32_t)r.fail_safe);
#ifdef SORTIE_HW_STATEFUL
        sortie_hw_state after;
        sortie_hw_get_state(&hw, &after);
        for (uint32_t x : {(uint32_t)after.held, (uint32_t)after.challenger, after.streak, after.config}) got.push_back(x);
#endif
        for (size_t k = 0; k < n_out; k++)
            if (got[k] != w[k]) {
                std::printf("FAILED vector %ld word %zu: got %08x, expected %08x\n", n, k, got[k], w[k]);
                return 1;
            }
        n++;
    }
    top->final();
    delete top;
    std::printf("COSIM OK %ld vectors\n", n);
    return 0;
}
