/*
 * coilc.h — the robot side of coilc (iterative learning control for
 * constrained robot arms: standard ILC, BEA, COILC) behind a C ABI.
 *
 * Install: `scripts/install-capi.sh PREFIX` builds the library and installs
 * PREFIX/include/coilc.h, PREFIX/lib/libcoilc.so (soname libcoilc.so.0) and
 * libcoilc.a, PREFIX/lib/pkgconfig/coilc.pc (`pkg-config --cflags --libs
 * coilc`) and PREFIX/lib/cmake/coilc (`find_package(coilc)`, targets
 * coilc::coilc and coilc::coilc_static). The static library needs
 * -lpthread -ldl -lm. The header compiles as C99 and as C++17.
 *
 * Units: SI and radians throughout — positions rad, velocities rad/s,
 * accelerations rad/s^2, torques N*m, times s. Arrays of samples are
 * sample-major: x[k*dof + j] is joint j (0-based) at sample k. Joints in
 * messages and in `joint` fields are numbered from 1; trials and samples
 * from 0. The trial grid is t_k = k*h, k = 0..N (N = `intervals`, N + 1
 * samples); the learned input u[k] is held on [t_k, t_{k+1}), k = 0..N-1.
 *
 * Return codes: every function that can fail returns COILC_OK (0) or a
 * negative COILC_ERR_* code; coilc_last_error_message() then describes the
 * failure (naming the argument, sample and joint). No function panics,
 * unwinds into C, aborts or prints; the per-sample calls never block (the
 * others may wait briefly on the library's handle registry lock).
 *
 * Ownership: a session is created by coilc_session_new and freed by
 * coilc_session_free, which sets the caller's pointer to NULL. Every array
 * argument is borrowed for the duration of the call only (the library
 * copies what it keeps). Strings returned by the library are static or
 * thread-local and must not be freed.
 *
 * Threads: a session may be used by one thread at a time (any thread; hand
 * it over with the usual synchronisation). Every call holds its session
 * for its duration: a call on a session another thread's call holds is
 * refused with COILC_ERR_STATE (it never waits, never races), and
 * coilc_session_free waits until a call in flight on another thread has
 * returned before it frees. Different sessions may be used on different
 * threads at the same time. coilc_version, coilc_reason_name
 * and coilc_last_error_message are thread-safe; the last error message is
 * per thread.
 *
 * Real time: the per-sample calls coilc_session_check, coilc_session_push
 * and coilc_session_input_at allocate no memory, never wait (one atomic
 * compare-and-swap holds the session) and do no I/O, also when they fail. The between-trial calls (update, save, load)
 * may allocate; save and load do file I/O.
 *
 * Handles: a coilc_session * is an opaque handle (a registry slot and its
 * generation), never dereferenced. Every call, the per-sample ones too,
 * checks it: a handle that was freed — even if its slot now holds a newer
 * session — or never created is refused with COILC_ERR_INVALID; a double
 * coilc_session_free is refused this way.
 *
 * The trial: begin_trial; per sample k = 0, 1, ...: check (the first stop
 * is latched), input_at, push (refused unless check(k) said go on and no
 * stop is latched); then update (which finishes the trial first if
 * coilc_session_finish was not called) — once per trial.
 */
#ifndef COILC_H
#define COILC_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

/* ---- ABI version ----------------------------------------------------- */

/** The C ABI's version: the major number of the shared library's soname
 *  (libcoilc.so.0). It is raised when a change breaks programs compiled
 *  against an older header (a removed or retyped function, a changed
 *  struct or code), so such a program never loads an incompatible
 *  library. */
#define COILC_ABI_VERSION 0

/* ---- status codes ---------------------------------------------------- */

/** Success. */
#define COILC_OK 0
/** A required pointer argument is NULL (or misaligned). */
#define COILC_ERR_NULL -1
/** An array length or count is wrong, or too large. */
#define COILC_ERR_LENGTH -2
/** An input value is NaN or infinite; the message names sample and joint. */
#define COILC_ERR_NON_FINITE -3
/** A parameter is out of range (gain, step, code, model name, handle). */
#define COILC_ERR_INVALID -4
/** The call is not allowed now (wrong order: no trial running, trial
 *  stopped, stop rule or law not set, ...). */
#define COILC_ERR_STATE -5
/** Reading or writing a file failed; the message names the file. */
#define COILC_ERR_IO -6
/** A learning-state file is invalid or belongs to another arm, grid or
 *  law; the message names the difference. */
#define COILC_ERR_INCOMPATIBLE -7
/** Internal error (caught); the session may be inconsistent: free it. */
#define COILC_ERR_PANIC -8

/* ---- methods (stop rules) --------------------------------------------- */

/** Standard ILC: a trial never stops early (simulation only). */
#define COILC_METHOD_STANDARD 0
/** BEA: stop when ||q_d - q||_2 >= eps (paper eq. 7). */
#define COILC_METHOD_BEA 1
/** COILC: stop when a joint reaches its position (or velocity) bound
 *  (paper eqs. 10, 14). The braking-safe form has its own call,
 *  coilc_session_set_braking. */
#define COILC_METHOD_COILC 2

/* ---- learning signals ------------------------------------------------- */

/** D-type: s = gd .* (qd_d - qd). */
#define COILC_SIGNAL_D 0
/** PD-type: s = gp .* (q_d - q) + gd .* (qd_d - qd). */
#define COILC_SIGNAL_PD 1

/* ---- stop reasons ------------------------------------------------------ */

/** No stop: the trial goes on. */
#define COILC_REASON_NONE 0
/** The trial ran to T. */
#define COILC_REASON_COMPLETED 1
/** BEA: ||e||_2 reached eps. */
#define COILC_REASON_ERROR_BOUND 2
/** COILC: joint `joint` reached its lower position bound. */
#define COILC_REASON_POSITION_MIN 3
/** COILC: joint `joint` reached its upper position bound. */
#define COILC_REASON_POSITION_MAX 4
/** COILC: joint `joint` reached its lower velocity bound. */
#define COILC_REASON_VELOCITY_MIN 5
/** COILC: joint `joint` reached its upper velocity bound. */
#define COILC_REASON_VELOCITY_MAX 6
/** Braking-safe COILC: joint `joint` came within braking distance. */
#define COILC_REASON_BRAKING 7
/** Joint `joint`'s measured position or velocity was NaN or infinite (any
 *  rule). */
#define COILC_REASON_NON_FINITE 8
/** The driver ended the trial before T without a stop (never accurate). */
#define COILC_REASON_ENDED_BY_DRIVER 9
/** A constrained point of the arm reached its workspace region's boundary
 *  (COILC, or within its mapped braking distance under the braking rule);
 *  the "joint" field is the constraint's 1-based index in the rule. */
#define COILC_REASON_WORKSPACE 10

/* ---- types -------------------------------------------------------------- */

/** One learning session for one arm and one desired trajectory (opaque). */
typedef struct coilc_session coilc_session;

/** The answer of coilc_session_check. */
typedef struct coilc_verdict {
    int stop;   /**< 1: stop the trial now; 0: go on. */
    int reason; /**< a COILC_REASON_* code (COILC_REASON_NONE when stop is 0,
                     and when the check itself failed). */
    int joint;  /**< the joint of the stop, 1-based; 0 when none. */
} coilc_verdict;

/** What one learned trial did (coilc_session_trial_info). */
typedef struct coilc_trial_info {
    size_t trial;         /**< trial index, 0-based. */
    double stop_time_s;   /**< S_l: when the trial ended, s (T if completed). */
    int reason;           /**< a COILC_REASON_* code. */
    int joint;            /**< joint of the stop, 1-based; 0 when none. */
    double max_error_rad; /**< max_k ||q_d[k] - q[k]||_2 over the pushed samples, rad. */
} coilc_trial_info;

/* ---- library ------------------------------------------------------------ */

/** The library version ("0.1.0"), a static string. Thread-safe. */
const char *coilc_version(void);

/** This thread's last error message, NUL-terminated UTF-8 ("" if no call
 *  has failed on this thread; at most 511 bytes). Owned by the library: do
 *  not free; the text stays until the next failing coilc call on this
 *  thread, the pointer until the thread exits. */
const char *coilc_last_error_message(void);

/** The name of a COILC_REASON_* code ("position_max", "workspace", ...;
 *  "unknown" for other values), a static string. Thread-safe. */
const char *coilc_reason_name(int reason);

/* ---- session: setup ----------------------------------------------------- */

/** Creates a session for the desired trajectory on the grid t_k = k*h.
 *
 *  dof        number of joints, >= 1.
 *  intervals  N >= 1; the trajectory has N + 1 samples.
 *  h          sample step, s, > 0 and finite.
 *  q_d, qd_d, qdd_d  desired positions (rad), velocities (rad/s) and
 *             accelerations (rad/s^2): len values each, sample-major,
 *             finite.
 *  len        must be (intervals + 1) * dof, at most 10 000 000.
 *  out        receives the new session (NULL on failure).
 *
 *  The learned input starts at zero (u_0 = 0), for trial 0. Then set the
 *  stop rule and the law. Returns COILC_OK, COILC_ERR_NULL,
 *  COILC_ERR_LENGTH, COILC_ERR_NON_FINITE or COILC_ERR_INVALID. */
int coilc_session_new(size_t dof, size_t intervals, double h,
                      const double *q_d, const double *qd_d, const double *qdd_d,
                      size_t len, coilc_session **out);

/** Frees *session and sets *session to NULL. NULL or *session == NULL is a
 *  no-op (COILC_OK); a session already freed through another copy of the
 *  pointer is refused (COILC_ERR_INVALID). */
int coilc_session_free(coilc_session **session);

/** Sets the stop rule (not while a trial runs).
 *
 *  method  COILC_METHOD_STANDARD, COILC_METHOD_BEA or COILC_METHOD_COILC.
 *  q_min, q_max    position box, rad, dof values each, q_min < q_max:
 *                  required by COILC (else may be NULL, ignored).
 *  qd_min, qd_max  optional velocity bounds, rad/s, dof values each, both
 *                  or neither (NULL), qd_min < qd_max: COILC also stops on
 *                  them.
 *  dof     the session's joint count (the length of every array).
 *  eps     BEA's tube radius, rad, > 0 (ignored by the others).
 *
 *  Workspace constraints set before (coilc_session_set_workspace) are
 *  cleared: set them again after the rule.
 *
 *  Returns COILC_OK, COILC_ERR_NULL, COILC_ERR_LENGTH,
 *  COILC_ERR_NON_FINITE, COILC_ERR_INVALID or COILC_ERR_STATE. */
int coilc_session_set_monitor(coilc_session *s, int method,
                              const double *q_min, const double *q_max,
                              const double *qd_min, const double *qd_max,
                              size_t dof, double eps);

/** Sets the braking-safe COILC stop rule (not while a trial runs): a real
 *  arm cannot stop *at* a limit, it stops when commanded and then brakes.
 *  The trial stops at the first sample where, for some joint j, the
 *  distance d to a position bound satisfies
 *
 *      d <= v^2 / (2 a_max[j]) + margin,
 *
 *  v the joint's speed toward that bound (0 when moving away), so braking
 *  at a_max from the stop ends inside the box (up to one sample's motion).
 *  Velocity bounds, if given, also stop (reason COILC_REASON_VELOCITY_*);
 *  a braking stop has reason COILC_REASON_BRAKING.
 *
 *  q_min, q_max    position box, rad, dof values each, q_min < q_max.
 *  qd_min, qd_max  optional velocity bounds, rad/s (both or neither NULL).
 *  a_max   deceleration each joint can produce, rad/s^2, > 0, dof values.
 *  dof     the session's joint count.
 *  margin  distance kept from every bound, rad, >= 0.
 *
 *  Clears workspace constraints set before, as coilc_session_set_monitor.
 *
 *  Returns COILC_OK, COILC_ERR_NULL, COILC_ERR_LENGTH,
 *  COILC_ERR_NON_FINITE, COILC_ERR_INVALID or COILC_ERR_STATE. */
int coilc_session_set_braking(coilc_session *s,
                              const double *q_min, const double *q_max,
                              const double *qd_min, const double *qd_max,
                              const double *a_max, size_t dof, double margin);

/** Sets the learning law (not while a trial runs); the input learned so far
 *  is kept. Between trials, for k = 0..N-1 (paper eqs. 2, 8, 14):
 *
 *      u_{l+1}[k] = (1 - gamma) u_l[k] + W(q_l[k+lead]) s[k+lead]
 *                   if k + lead <= K, else (1 - gamma) u_l[k],
 *
 *  K the last pushed sample, s the signal, W = I (model NULL) or the mass
 *  matrix M(q) of the controller's model (u is then a torque, N*m); then
 *  u is clamped to +-torque_limit. An update whose new input is not finite
 *  or exceeds the clamp is refused and the old input kept.
 *
 *  signal  COILC_SIGNAL_D or COILC_SIGNAL_PD.
 *  gp      PD only: dof gains, 1/s^2 (NULL for D).
 *  gd      dof gains, 1/s.
 *  dof     the session's joint count.
 *  lead    samples, 0..1000 (1 is the usual one-step lead).
 *  gamma   forgetting factor toward u_0 = 0, in [0, 1).
 *  model   NULL (constant weighting), or the model for model-based
 *          weighting, with dof joints: a built-in model name ("puma560",
 *          "puma560-akb", "puma560-akb-mapped", "planar2r"), a URDF file
 *          path ending in .urdf, or an arm table file (the experiment
 *          file's [arm.table] format) ending in .toml or .json.
 *  torque_limit  NULL or dof limits, N*m, > 0.
 *
 *  Returns COILC_OK, COILC_ERR_NULL, COILC_ERR_LENGTH,
 *  COILC_ERR_NON_FINITE, COILC_ERR_INVALID or COILC_ERR_STATE. */
int coilc_session_set_law(coilc_session *s, int signal,
                          const double *gp, const double *gd, size_t dof,
                          size_t lead, double gamma, const char *model,
                          const double *torque_limit);

/** Makes the session's COILC or braking rule also stop when a point of the
 *  arm reaches the boundary of its workspace region (not while a trial is
 *  open). `toml` is the text of one or more [[workspace]] tables, in the
 *  experiment file's format (base frame, m):
 *
 *      [[workspace]]
 *      name = "table"            # letters, digits, _ - . (stop reasons)
 *      frame = "tool0"           # "tip", a link or URDF frame, or "linkN"
 *      point_m = [0, 0, 0.05]    # offset in that frame (default 0)
 *      halfspace = [{ normal = [0, 0, -1], offset_m = -0.1 }]
 *                                # allowed where normal . p <= offset_m
 *      # or: box_min_m = [..], box_max_m = [..], keep = "inside" | "outside"
 *
 *  The frames are resolved on the model named by coilc_session_set_law
 *  (model-based weighting): without one the call is refused
 *  (COILC_ERR_STATE) — give the model there. A stop on a constraint has
 *  reason COILC_REASON_WORKSPACE with the constraint's 1-based index (in
 *  the rule's order: along the chain, tables on the same frame in their
 *  given order) in the verdict's "joint" field; under the braking rule a
 *  constraint stops within its mapped braking distance. The call replaces
 *  the rule's workspace constraints and keeps its joint box; setting the
 *  rule again (coilc_session_set_monitor / _set_braking) clears them. The
 *  state file's key covers them. Refused for standard ILC and BEA
 *  (COILC_ERR_INVALID), before a rule is set and during a trial
 *  (COILC_ERR_STATE). A frame the model does not have is COILC_ERR_INVALID
 *  with a message naming it and listing the model's frames; a TOML error
 *  names its line. At most 1 MiB of text. On failure the session is
 *  unchanged. Returns COILC_OK, COILC_ERR_NULL, COILC_ERR_INVALID or
 *  COILC_ERR_STATE. */
int coilc_session_set_workspace(coilc_session *s, const char *toml);

/* ---- session: learning state ------------------------------------------ */

/** Writes the learning state (trial index, grid, law, learned input, stop
 *  history, under a key of dof, grid, law, stop rule (with its workspace
 *  constraints), predictive option,
 *  trajectory hash and weighting model; versioned JSON) to `path`
 *  atomically: a temporary file
 *  `.NAME.tmp-<pid>-<n>` in the same directory, fsync, rename, fsync of the
 *  directory. After a crash the file holds the old state or the new one.
 *  Needs the law. Returns COILC_OK, COILC_ERR_NULL, COILC_ERR_INVALID,
 *  COILC_ERR_STATE or COILC_ERR_IO. */
int coilc_session_save(coilc_session *s, const char *path);

/** Reads a state written by coilc_session_save and continues from it
 *  (learned input, trial index, history). Needs the law (not while a trial
 *  runs). A file of another version, arm size, grid, law, stop rule,
 *  trajectory or weighting model, or whose trial index does not match its
 *  history, is refused with COILC_ERR_INCOMPATIBLE naming the difference; a missing file is
 *  COILC_ERR_IO. On failure the session is unchanged. */
int coilc_session_load(coilc_session *s, const char *path);

/** *out = the trial (0-based) the current learned input is for: the number
 *  of trials learned from so far. Returns COILC_OK, COILC_ERR_NULL or
 *  COILC_ERR_INVALID. */
int coilc_session_trial(coilc_session *s, size_t *out);

/* ---- session: one trial ------------------------------------------------- */

/** Starts the next trial (needs the stop rule and the law; not while a
 *  trial runs). Returns COILC_OK, COILC_ERR_NULL, COILC_ERR_INVALID or
 *  COILC_ERR_STATE. */
int coilc_session_begin_trial(coilc_session *s);

/** Per sample, first: go on or stop at sample k, given the measured q
 *  (rad) and qd (rad/s), dof values each. k must be the next sample to
 *  push (0, 1, ..., N). The first stop ends the trial at t_k (the sample
 *  is not pushed); later checks repeat it, pushes are refused. A NaN or
 *  infinite value in q or qd stops under every rule (reason
 *  COILC_REASON_NON_FINITE). With the predictive stop (on by default,
 *  coilc_session_set_predictive) COILC and braking also stop when the
 *  state predicted one sample ahead would cross. On any failure *out says stop (stop = 1, reason
 *  COILC_REASON_NONE): a failed check never lets the arm go on.
 *  Allocation-free. Returns COILC_OK, COILC_ERR_NULL, COILC_ERR_LENGTH
 *  (dof, or k > N), COILC_ERR_INVALID or COILC_ERR_STATE (no trial, k out
 *  of order). */
int coilc_session_check(coilc_session *s, size_t k, const double *q,
                        const double *qd, size_t dof, coilc_verdict *out);

/** Per sample: the learned feedforward in force on [t_k, t_{k+1}) into
 *  u_out (dof values, N*m with model-based weighting); k = N gives
 *  u[N-1]. Add it to the torque command. Allocation-free. Returns
 *  COILC_OK, COILC_ERR_NULL, COILC_ERR_LENGTH or COILC_ERR_INVALID. */
int coilc_session_input_at(coilc_session *s, size_t k, double *u_out,
                           size_t dof);

/** Per sample, after the torque was applied: appends sample k (the next
 *  one, k <= N) to the trial record: measured q (rad) and qd (rad/s) at
 *  t_k, the acceleration qdd just after t_k (rad/s^2; NULL if not
 *  measured: recorded as 0, which the D and PD signals do not use) and
 *  the applied torque tau (N*m); dof finite values each. Refused
 *  (COILC_ERR_STATE) unless coilc_session_check(k) said go on. The error
 *  q_d[k] - q and the input u[k] in force are filled in. Allocation-free.
 *  Returns COILC_OK, COILC_ERR_NULL, COILC_ERR_LENGTH,
 *  COILC_ERR_NON_FINITE (naming sample and joint), COILC_ERR_INVALID or
 *  COILC_ERR_STATE (no trial, trial stopped, k out of order). */
int coilc_session_push(coilc_session *s, size_t k, const double *q,
                       const double *qd, const double *qdd, const double *tau,
                       size_t dof);

/** Between trials: the predictive stop of COILC and the braking rule. A
 *  sampled loop sees a crossing one sample late; with `on` != 0 (the
 *  default) check(k) also stops when q + h*qd + h^2/2*qdd (qdd the last
 *  pushed acceleration, else the backward difference of qd) would cross,
 *  so no measured sample lies outside the box. 0 reproduces the
 *  simulator's sample-level decisions. Not while a trial is open. Returns
 *  COILC_OK, COILC_ERR_NULL, COILC_ERR_INVALID or COILC_ERR_STATE. */
int coilc_session_set_predictive(coilc_session *s, int on);

/** Ends the running trial: at the latched stop's time, at T when all
 *  N + 1 samples were pushed, or else at the last pushed sample (reason
 *  COILC_REASON_ENDED_BY_DRIVER). *out (if not NULL) receives what it did
 *  (trial, stop time, reason, joint, max error). Refused with
 *  COILC_ERR_STATE when no sample was pushed (abort the trial). Returns
 *  COILC_OK, COILC_ERR_NULL, COILC_ERR_INVALID or COILC_ERR_STATE. */
int coilc_session_finish(coilc_session *s, coilc_trial_info *out);

/** Between trials: learns from the trial, finishing it first if it is
 *  still running (see coilc_session_finish). Once per trial: a second
 *  update is COILC_ERR_STATE.
 *  On success the learned input is the next trial's, the trial index
 *  advances and the trial joins the history (coilc_session_trial_info);
 *  then save. On failure nothing changes and the trial stays open.
 *  Allocation-free apart from the history entry. Returns COILC_OK,
 *  COILC_ERR_NULL, COILC_ERR_INVALID, COILC_ERR_NON_FINITE or
 *  COILC_ERR_STATE. */
int coilc_session_update(coilc_session *s);

/** Drops the running trial without learning from it (an operator stop, a
 *  fault); the learned input and trial index are unchanged. Returns
 *  COILC_OK, COILC_ERR_NULL, COILC_ERR_INVALID or COILC_ERR_STATE. */
int coilc_session_abort_trial(coilc_session *s);

/** *out = what learned trial `trial` (< coilc_session_trial) did: stop
 *  time, reason, joint, max error. Returns COILC_OK, COILC_ERR_NULL,
 *  COILC_ERR_INVALID or COILC_ERR_LENGTH (no such trial). */
int coilc_session_trial_info(coilc_session *s, size_t trial,
                             coilc_trial_info *out);

/** Copies the whole learned input (intervals * dof values, sample-major,
 *  N*m with model-based weighting) into u_out; len must be
 *  intervals * dof. Returns COILC_OK, COILC_ERR_NULL, COILC_ERR_LENGTH or
 *  COILC_ERR_INVALID. */
int coilc_session_get_input(coilc_session *s, double *u_out, size_t len);

#ifdef __cplusplus
}
#endif

#endif /* COILC_H */
