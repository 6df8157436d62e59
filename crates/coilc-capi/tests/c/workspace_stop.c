/* A C controller with a workspace constraint (tests/workspace.rs):
 * a COILC session on the PUMA 560 (model "puma560") along
 * q_j(t) = q0_j + v_j t + a_j t^2 / 2, a ceiling on link 3 (constraint 1)
 * and a table z >= HEIGHT under the tip (constraint 2, HEIGHT = argv[1]),
 * the measured state = the desired one. Prints
 *   stop K REASON_NAME JOINT
 *   badframe RC MESSAGE
 * and exits 0, or prints the failing call and exits 1. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "coilc.h"

#define DOF 6
#define N 300
#define H 0.002

static int ok(int rc, const char *what) {
    if (rc != COILC_OK) {
        printf("%s failed: %d %s\n", what, rc, coilc_last_error_message());
        exit(1);
    }
    return rc;
}

int main(int argc, char **argv) {
    static const double q0[DOF] = {0.0, -0.6, 0.4, 0.0, 0.3, 0.0};
    static const double v[DOF] = {-0.2, -0.4, 0.3, -0.1, -0.2, 0.0};
    static const double a[DOF] = {0.0, -0.5, -0.4, 0.0, 0.2, 0.0};
    static double q[(N + 1) * DOF], qd[(N + 1) * DOF], qdd[(N + 1) * DOF];
    double lo[DOF], hi[DOF], gd[DOF], tau[DOF] = {0};
    char text[512], bad[512];
    coilc_session *s = NULL;
    coilc_verdict verdict;
    size_t k;
    int j, rc;
    if (argc != 2) {
        printf("usage: workspace_stop HEIGHT\n");
        return 1;
    }
    for (k = 0; k <= N; k++) {
        double t = (double)k * H;
        for (j = 0; j < DOF; j++) {
            q[k * DOF + j] = q0[j] + v[j] * t + 0.5 * a[j] * t * t;
            qd[k * DOF + j] = v[j] + a[j] * t;
            qdd[k * DOF + j] = a[j];
        }
    }
    for (j = 0; j < DOF; j++) {
        lo[j] = -10.0;
        hi[j] = 10.0;
        gd[j] = 1.0;
    }
    ok(coilc_session_new(DOF, N, H, q, qd, qdd, (N + 1) * DOF, &s), "new");
    ok(coilc_session_set_monitor(s, COILC_METHOD_COILC, lo, hi, NULL, NULL, DOF, 0.0),
       "set_monitor");
    ok(coilc_session_set_law(s, COILC_SIGNAL_D, NULL, gd, DOF, 1, 0.0, "puma560", NULL),
       "set_law");
    snprintf(text, sizeof text,
             "[[workspace]]\nname = \"ceiling\"\nframe = \"link3\"\n"
             "halfspace = [{ normal = [0, 0, 1], offset_m = 50.0 }]\n\n"
             "[[workspace]]\nname = \"table\"\nframe = \"%s\"\n"
             "halfspace = [{ normal = [0, 0, -1], offset_m = -%s }]\n",
             "tip", argv[1]);
    snprintf(bad, sizeof bad, "%s", text);
    memcpy(strstr(bad, "\"tip\""), "\"tap\"", 5);
    rc = coilc_session_set_workspace(s, bad);
    printf("badframe %d %s\n", rc, coilc_last_error_message());
    ok(coilc_session_set_workspace(s, text), "set_workspace");
    ok(coilc_session_begin_trial(s), "begin_trial");
    for (k = 0; k <= N; k++) {
        ok(coilc_session_check(s, k, &q[k * DOF], &qd[k * DOF], DOF, &verdict), "check");
        if (verdict.stop) {
            printf("stop %zu %s %d\n", k, coilc_reason_name(verdict.reason), verdict.joint);
            break;
        }
        ok(coilc_session_push(s, k, &q[k * DOF], &qd[k * DOF], NULL, tau, DOF), "push");
    }
    ok(coilc_session_update(s), "update");
    ok(coilc_session_free(&s), "free");
    return 0;
}
