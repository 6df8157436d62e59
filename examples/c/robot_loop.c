/*
 * robot_loop.c — a robot controller that learns with COILC through the
 * coilc C ABI, against a simulated arm reached over a loopback TCP socket.
 *
 *   robot_loop JOB_FILE STATE_FILE PORT MAX_TRIALS
 *
 * JOB_FILE    the job: dof, grid, accuracy mu, the box, the law's gains,
 *             torque limits, weighting model and the desired trajectory
 *             (format below).
 * STATE_FILE  the learning state: loaded at start if it exists (the
 *             controller resumes where it was stopped or killed), saved
 *             atomically after every trial.
 * PORT        the arm, at 127.0.0.1:PORT (the "plant" protocol below).
 * MAX_TRIALS  the session ends at this trial index, or at the first trial
 *             that completes with max ||e||_2 <= mu.
 *
 * One line per learned trial on stdout, printed after its state was saved:
 *   trial L stop_time S reason R joint J max_error E overshoot O
 * (O: how far, rad or rad/s, the sample that stopped the trial lay beyond
 * the box; 0 when it completed), then "accurate L" or "not accurate".
 *
 * Plant protocol, lock-step, one message per sample, native-endian
 * doubles: the controller sends 1 + 4*dof doubles
 *   [op, q_d(dof), qd_d(dof), qdd_d(dof), u(dof)]
 * op 0 = reset: the arm is put at rest state (q_d, qd_d) (start of a
 * trial); op 1 = step: the arm's own computed-torque controller tracks
 * (q_d, qd_d, qdd_d) with u added as feedforward torque (N*m) for one
 * sample. The arm answers 4*dof doubles [q, qd, qdd, tau]: the state at
 * the next sample, the acceleration just after the torque was applied and
 * the applied (saturated) torque (zeros for qdd, tau after a reset).
 *
 * Job file (whitespace-separated; arrays have dof values):
 *   dof D  intervals N  h H  mu MU
 *   q_min ...  q_max ...  qd_min ...  qd_max ...
 *   gd ...  torque_limit ...  model NAME
 *   trajectory  then N+1 rows of q_d(dof) qd_d(dof) qdd_d(dof)
 */
#include <arpa/inet.h>
#include <errno.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <unistd.h>

#include "coilc.h"

#define MAX_DOF 16

typedef struct job {
    size_t dof, intervals;
    double h, mu;
    double q_min[MAX_DOF], q_max[MAX_DOF], qd_min[MAX_DOF], qd_max[MAX_DOF];
    double gd[MAX_DOF], torque_limit[MAX_DOF];
    char model[64];
    double *q_d, *qd_d, *qdd_d; /* (N+1)*dof each, sample-major */
} job;

static void die(const char *what) {
    fprintf(stderr, "robot_loop: %s\n", what);
    exit(2);
}

/* Every coilc call returns a status; on failure print the library's message. */
static void check_rc(int rc, const char *call) {
    if (rc != COILC_OK) {
        fprintf(stderr, "robot_loop: %s failed (%d): %s\n", call, rc,
                coilc_last_error_message());
        exit(3);
    }
}
#define CHECK(call) check_rc((call), #call)

static void expect_word(FILE *f, const char *word) {
    char w[64];
    if (fscanf(f, "%63s", w) != 1 || strcmp(w, word) != 0) {
        fprintf(stderr, "robot_loop: job file: expected `%s`\n", word);
        exit(2);
    }
}

static void read_doubles(FILE *f, double *x, size_t n) {
    for (size_t i = 0; i < n; i++)
        if (fscanf(f, "%lf", &x[i]) != 1) die("job file: expected a number");
}

static void read_vec(FILE *f, const char *word, double *x, size_t dof) {
    expect_word(f, word);
    read_doubles(f, x, dof);
}

static job read_job(const char *path) {
    job j;
    memset(&j, 0, sizeof j);
    FILE *f = fopen(path, "r");
    if (!f) die("cannot open the job file");
    expect_word(f, "dof");
    if (fscanf(f, "%zu", &j.dof) != 1 || j.dof == 0 || j.dof > MAX_DOF) die("job file: dof");
    expect_word(f, "intervals");
    if (fscanf(f, "%zu", &j.intervals) != 1 || j.intervals == 0) die("job file: intervals");
    read_vec(f, "h", &j.h, 1);
    read_vec(f, "mu", &j.mu, 1);
    read_vec(f, "q_min", j.q_min, j.dof);
    read_vec(f, "q_max", j.q_max, j.dof);
    read_vec(f, "qd_min", j.qd_min, j.dof);
    read_vec(f, "qd_max", j.qd_max, j.dof);
    read_vec(f, "gd", j.gd, j.dof);
    read_vec(f, "torque_limit", j.torque_limit, j.dof);
    expect_word(f, "model");
    if (fscanf(f, "%63s", j.model) != 1) die("job file: model");
    expect_word(f, "trajectory");
    size_t len = (j.intervals + 1) * j.dof;
    j.q_d = malloc(len * sizeof(double));
    j.qd_d = malloc(len * sizeof(double));
    j.qdd_d = malloc(len * sizeof(double));
    if (!j.q_d || !j.qd_d || !j.qdd_d) die("out of memory");
    for (size_t k = 0; k <= j.intervals; k++) {
        read_doubles(f, &j.q_d[k * j.dof], j.dof);
        read_doubles(f, &j.qd_d[k * j.dof], j.dof);
        read_doubles(f, &j.qdd_d[k * j.dof], j.dof);
    }
    fclose(f);
    return j;
}

/* ---- the arm, over loopback TCP ---------------------------------------- */

static int plant_connect(int port) {
    int fd = socket(AF_INET, SOCK_STREAM, 0);
    if (fd < 0) die("socket");
    int one = 1; /* one small message per sample: no Nagle delay */
    setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
    struct sockaddr_in a;
    memset(&a, 0, sizeof a);
    a.sin_family = AF_INET;
    a.sin_port = htons((unsigned short)port);
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (connect(fd, (struct sockaddr *)&a, sizeof a) != 0) die("cannot connect to the arm");
    return fd;
}

static void io_all(int fd, void *buf, size_t n, int sending) {
    char *p = buf;
    while (n > 0) {
        ssize_t r = sending ? write(fd, p, n) : read(fd, p, n);
        if (r < 0 && errno == EINTR) continue;
        if (r <= 0) die("the arm's connection failed");
        p += r;
        n -= (size_t)r;
    }
}

/* One lock-step exchange: send [op, q_d, qd_d, qdd_d, u], receive
 * [q, qd, qdd, tau]. */
static void plant_exchange(int fd, size_t dof, double op, const double *q_d,
                           const double *qd_d, const double *qdd_d, const double *u,
                           double *reply) {
    double msg[1 + 4 * MAX_DOF];
    msg[0] = op;
    memcpy(&msg[1], q_d, dof * sizeof(double));
    memcpy(&msg[1 + dof], qd_d, dof * sizeof(double));
    memcpy(&msg[1 + 2 * dof], qdd_d, dof * sizeof(double));
    memcpy(&msg[1 + 3 * dof], u, dof * sizeof(double));
    io_all(fd, msg, (1 + 4 * dof) * sizeof(double), 1);
    io_all(fd, reply, 4 * dof * sizeof(double), 0);
}

/* How far (rad or rad/s) the state lies beyond the box; 0 inside. */
static double beyond_box(const job *j, const double *q, const double *qd) {
    double worst = 0.0;
    for (size_t i = 0; i < j->dof; i++) {
        double d[4] = {j->q_min[i] - q[i], q[i] - j->q_max[i], j->qd_min[i] - qd[i],
                       qd[i] - j->qd_max[i]};
        for (int m = 0; m < 4; m++)
            if (d[m] > worst) worst = d[m];
    }
    return worst;
}

int main(int argc, char **argv) {
    if (argc != 5) {
        fprintf(stderr, "usage: robot_loop JOB_FILE STATE_FILE PORT MAX_TRIALS\n");
        return 2;
    }
    const char *state_path = argv[2];
    int port = atoi(argv[3]);
    size_t max_trials = (size_t)strtoul(argv[4], NULL, 10);
    job j = read_job(argv[1]);
    size_t dof = j.dof, n = j.intervals;

    /* Setup: trajectory, COILC on the box (positions and velocities), and
     * the law u += M(q) * gd .* (qd_d - qd), one sample ahead, clamped. */
    coilc_session *s = NULL;
    CHECK(coilc_session_new(dof, n, j.h, j.q_d, j.qd_d, j.qdd_d, (n + 1) * dof, &s));
    CHECK(coilc_session_set_monitor(s, COILC_METHOD_COILC, j.q_min, j.q_max, j.qd_min,
                                    j.qd_max, dof, 0.0));
    CHECK(coilc_session_set_law(s, COILC_SIGNAL_D, NULL, j.gd, dof, 1, 0.0, j.model,
                                j.torque_limit));
    size_t trial = 0;
    if (access(state_path, F_OK) == 0) {
        CHECK(coilc_session_load(s, state_path));
        CHECK(coilc_session_trial(s, &trial));
        printf("resumed at trial %zu\n", trial);
    } else {
        printf("fresh start\n");
    }
    fflush(stdout);

    int fd = plant_connect(port);
    double q[MAX_DOF], qd[MAX_DOF], u[MAX_DOF] = {0}, reply[4 * MAX_DOF];
    int accurate = 0;
    for (; trial < max_trials && !accurate; trial++) {
        CHECK(coilc_session_begin_trial(s));
        /* Put the arm at the start state (an ILC trial starts at rest). */
        plant_exchange(fd, dof, 0.0, j.q_d, j.qd_d, j.qdd_d, u, reply);
        memcpy(q, reply, dof * sizeof(double));
        memcpy(qd, reply + dof, dof * sizeof(double));
        double overshoot = 0.0;
        for (size_t k = 0; k <= n; k++) {
            coilc_verdict v;
            CHECK(coilc_session_check(s, k, q, qd, dof, &v));
            if (v.stop) { /* stop at the constraint: the arm brakes here */
                overshoot = beyond_box(&j, q, qd);
                break;
            }
            CHECK(coilc_session_input_at(s, k, u, dof));
            plant_exchange(fd, dof, 1.0, &j.q_d[k * dof], &j.qd_d[k * dof],
                           &j.qdd_d[k * dof], u, reply);
            /* reply: q, qd at t_{k+1}; qdd and tau of sample k */
            CHECK(coilc_session_push(s, k, q, qd, reply + 2 * dof, reply + 3 * dof, dof));
            memcpy(q, reply, dof * sizeof(double));
            memcpy(qd, reply + dof, dof * sizeof(double));
        }
        /* Between trials: learn, then persist before reporting. */
        CHECK(coilc_session_update(s));
        CHECK(coilc_session_save(s, state_path));
        coilc_trial_info info;
        CHECK(coilc_session_trial_info(s, trial, &info));
        printf("trial %zu stop_time %.17g reason %s joint %d max_error %.17g overshoot %.3e\n",
               info.trial, info.stop_time_s, coilc_reason_name(info.reason), info.joint,
               info.max_error_rad, overshoot);
        fflush(stdout);
        accurate = info.reason == COILC_REASON_COMPLETED && info.max_error_rad <= j.mu;
        if (accurate) printf("accurate %zu\n", info.trial);
    }
    if (!accurate) printf("not accurate\n");
    close(fd);
    CHECK(coilc_session_free(&s));
    free(j.q_d);
    free(j.qd_d);
    free(j.qdd_d);
    return 0;
}
