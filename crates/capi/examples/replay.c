/* Drives a supertwist controller through a logged run's measurements and checks that it
 * computes the run's torque bit for bit.
 *
 *   cc -O2 -I crates/capi/include crates/capi/examples/replay.c \
 *      target/debug/libsupertwist.a -lm -lpthread -ldl -o replay
 *   ./replay crates/capi/examples/paper-joint2-rbf-sta.toml out/paper/joint2_rbf-sta.csv
 *
 * The first file describes the controller as a scenario file would (a one-joint scenario whose
 * first controller it is); the second is the CSV `supertwist run` wrote for that controller.
 * Exit status 0 if every sample's torque is the logged one, 1 if not, 2 on bad input. */

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "supertwist.h"

static char *read_file(const char *path) {
    FILE *f = fopen(path, "rb");
    if (!f) return NULL;
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    char *text = malloc((size_t)n + 1);
    if (!text || fread(text, 1, (size_t)n, f) != (size_t)n) {
        fclose(f);
        free(text);
        return NULL;
    }
    text[n] = '\0';
    fclose(f);
    return text;
}

/* The index of `name` in the CSV header line `header`, or -1. */
static int column(const char *header, const char *name) {
    char copy[4096];
    strncpy(copy, header, sizeof copy - 1);
    copy[sizeof copy - 1] = '\0';
    int i = 0;
    for (char *tok = strtok(copy, ",\r\n"); tok; tok = strtok(NULL, ",\r\n"), i++) {
        if (strcmp(tok, name) == 0) return i;
    }
    return -1;
}

int main(int argc, char **argv) {
    if (argc != 3) {
        fprintf(stderr, "usage: %s CONTROLLER.toml RUN.csv\n", argv[0]);
        return 2;
    }
    char *scenario = read_file(argv[1]);
    if (!scenario) {
        fprintf(stderr, "%s: cannot read\n", argv[1]);
        return 2;
    }
    char error[512];
    StController *c = NULL;
    if (st_controller_new(scenario, &c, error, sizeof error) != ST_STATUS_OK) {
        fprintf(stderr, "%s\n", error);
        return 2;
    }
    free(scenario);
    FILE *csv = fopen(argv[2], "r");
    if (!csv) {
        fprintf(stderr, "%s: cannot read\n", argv[2]);
        return 2;
    }
    static char line[8192];
    if (!fgets(line, sizeof line, csv)) return 2;
    const char *names[] = {"reference", "theta_measured", "theta_dot_measured", "phi_measured", "u"};
    int at[5];
    for (int i = 0; i < 5; i++) {
        at[i] = column(line, names[i]);
        if (at[i] < 0) {
            fprintf(stderr, "%s: no column %s\n", argv[2], names[i]);
            return 2;
        }
    }
    long samples = 0, mismatches = 0;
    while (fgets(line, sizeof line, csv)) {
        double v[5];
        int col = 0;
        char *p = line;
        for (;;) {
            char *end;
            double x = strtod(p, &end);
            for (int i = 0; i < 5; i++)
                if (at[i] == col) v[i] = x;
            if (*end != ',') break;
            p = end + 1;
            col++;
        }
        double u;
        if (st_controller_step(c, v[0], 0.0, 0.0, v[1], v[2], v[3], &u) != ST_STATUS_OK) return 2;
        if (memcmp(&u, &v[4], sizeof u) != 0) {
            if (mismatches < 5) fprintf(stderr, "sample %ld: u = %.17g, logged %.17g\n", samples, u, v[4]);
            mismatches++;
        }
        samples++;
    }
    fclose(csv);
    StState state;
    st_controller_state(c, &state);
    printf("%ld samples, %ld torques differ from the log; v = %.6g, %zu neurons (supertwist %s)\n",
           samples, mismatches, state.v, state.neurons, st_version());
    st_controller_free(c);
    return mismatches == 0 && samples > 0 ? 0 : 1;
}
