/* Replays an evidence trace (the CSV `sortie run` reads) through the no_std core, from C,
   with the mission linked in as the const array of `sortie build --emit-c mission.h`.
   Prints the rows of `sortie run --format csv` (numbers with 17 significant digits), with
   the placement as the bundle names it (`task=site ...`) in one column where `run` has one
   column per task:
   t,decision,log_likelihood,p_<scenario>...,next_<scenario>...,placement,fallback_from,fail_safe,waiting
   (and load_ms for a mission with reconfigurable regions)
   Usage: replay TRACE.csv   (exit 0 on success, 1 on any error, with a message on stderr) */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "mission.h"

/* The engine and its buffers live here: no heap. */
static _Alignas(8) unsigned char ram[1 << 20];

static sortie_engine *engine;

static int name_is(size_t k, const char *s, size_t n) {
    size_t len = 0;
    const uint8_t *p = sortie_name(engine, k, &len);
    return p != NULL && len == n && memcmp(p, s, n) == 0;
}

static void print_name(int64_t k) {
    size_t len = 0;
    const uint8_t *p = k < 0 ? NULL : sortie_name(engine, (size_t)k, &len);
    if (p != NULL) fwrite(p, 1, len, stdout);
}

static void print_scenario(int32_t s) {
    if (s >= 0) print_name(sortie_state_name_index(engine, SORTIE_DECISION_VAR, (size_t)s));
}

int main(int argc, char **argv) {
    if (argc != 2) {
        fprintf(stderr, "usage: replay TRACE.csv\n");
        return 1;
    }
    size_t need = sortie_ram_size(sortie_mission, sizeof sortie_mission);
    if (need == 0 || need > sizeof ram) {
        fprintf(stderr, "bundle invalid or RAM too small (%zu bytes needed)\n", need);
        return 1;
    }
    fprintf(stderr, "sortie_ram_size: %zu bytes; bundle %zu bytes\n", need, sizeof sortie_mission);
    size_t offset = 0;
    int32_t rc = sortie_open(sortie_mission, sizeof sortie_mission, ram, sizeof ram, &engine, &offset);
    if (rc != SORTIE_OK) {
        fprintf(stderr, "sortie_open: %d at byte %zu\n", (int)rc, offset);
        return 1;
    }
    FILE *f = fopen(argv[1], "r");
    if (f == NULL) {
        perror(argv[1]);
        return 1;
    }
    static char line[1 << 16];
    int columns[256]; /* DBN variable of each trace column after `t` */
    int n_columns = 0;
    size_t n_vars = (size_t)sortie_count(engine, 0);
    size_t n_states = (size_t)sortie_count(engine, 1);
    if (fgets(line, sizeof line, f) == NULL) {
        fprintf(stderr, "empty trace\n");
        return 1;
    }
    line[strcspn(line, "\r\n")] = 0;
    char *save = NULL;
    char *cell = strtok_r(line, ",", &save); /* "t" */
    for (cell = strtok_r(NULL, ",", &save); cell != NULL; cell = strtok_r(NULL, ",", &save)) {
        int found = -1;
        for (size_t v = 0; v < n_vars; v++)
            if (name_is(v, cell, strlen(cell))) found = (int)v;
        if (found < 0 || n_columns == 256) {
            fprintf(stderr, "unknown trace column `%s`\n", cell);
            return 1;
        }
        columns[n_columns++] = found;
    }
    printf("t,decision,log_likelihood");
    for (int pass = 0; pass < 2; pass++)
        for (size_t s = 0; s < n_states; s++) {
            printf(",%s", pass == 0 ? "p_" : "next_");
            print_scenario((int32_t)s);
        }
    printf(",placement,fallback_from,fail_safe,waiting%s\n", SORTIE_N_CONFIGS > 1 ? ",load_ms" : "");
    int32_t evidence[SORTIE_N_VARS];
    while (fgets(line, sizeof line, f) != NULL) {
        line[strcspn(line, "\r\n")] = 0;
        for (size_t v = 0; v < n_vars; v++) evidence[v] = -1;
        /* Cells may be empty, so split by hand rather than with strtok. */
        char *p = strchr(line, ',');
        for (int c = 0; c < n_columns && p != NULL; c++) {
            char *start = p + 1;
            char *end = strchr(start, ',');
            size_t n = end ? (size_t)(end - start) : strlen(start);
            if (n > 0) {
                int v = columns[c];
                int64_t k;
                for (size_t s = 0; (k = sortie_state_name_index(engine, (size_t)v, s)) >= 0; s++)
                    if (name_is((size_t)k, start, n)) evidence[v] = (int32_t)s;
                if (evidence[v] < 0) {
                    fprintf(stderr, "unknown state `%.*s`\n", (int)n, start);
                    return 1;
                }
            }
            p = end;
        }
        sortie_decision d;
        rc = sortie_step(engine, evidence, n_vars, NULL, 0, &d);
        if (rc != SORTIE_OK) {
            fprintf(stderr, "sortie_step: %d\n", (int)rc);
            return 1;
        }
        size_t n = 0;
        const double *post = sortie_posterior(engine, &n);
        size_t m = 0;
        const double *next = sortie_prediction(engine, &m);
        printf("%llu,", (unsigned long long)d.t);
        print_scenario(d.scenario);
        printf(",%.17g", d.log_likelihood);
        for (size_t s = 0; s < n; s++) printf(",%.17g", post[s]);
        for (size_t s = 0; s < m; s++) printf(",%.17g", next[s]);
        printf(",");
        if (d.scenario >= 0 && d.placement >= 0)
            print_name(sortie_alternative_name_index(engine, (size_t)d.scenario, (size_t)d.placement));
        printf(",");
        print_scenario(d.fallback_from);
        printf(",%s,", d.fail_safe ? "ImpossibleEvidence" : "");
        print_scenario(d.waiting);
        if (SORTIE_N_CONFIGS > 1) printf(",%.17g", d.load_ms);
        printf("\n");
    }
    fclose(f);
    return 0;
}
