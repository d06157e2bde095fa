/*
 * alvap_node.c - the flight-computer node: one alvap autopilot on a raw
 * SocketCAN socket.
 *
 *   alvap_node --params FILE [--if vcan0] [--mode lockstep|realtime]
 *              [--controller smc|gs] [--arith float|fixed]
 *              [--hold-ms 25] [--safe-ms 100] [--status-every 10]
 *              [--stats FILE]
 *
 * Frames (harness/canbus/alvap.dbc): receives SENS_RATE, SENS_ATT, GUID_A,
 * GUID_B (kernel receive filter on exactly these IDs, standard frames only);
 * sends CMD every control cycle and the three FC_STATUS frames once when
 * ready (bound to the interface), every --status-every cycles, and once more
 * (Final = 1) at shutdown.
 *
 * Receive checks, in order, each counted: DLC (ErrDlc), E2E CRC (ErrCrc),
 * value range (ErrRange), rolling counter repeated or stale (ErrCounter).
 * A rejected frame changes nothing else.
 *
 * Modes:
 *   lockstep  one control cycle per complete input set: the four frames with
 *             the same counter, each received since the last cycle. No clock
 *             is involved, so a run is deterministic.
 *   realtime  a fixed-rate loop at the parameter file's period on
 *             CLOCK_MONOTONIC with absolute-deadline sleeps
 *             (clock_nanosleep TIMER_ABSTIME). Each cycle drains the socket
 *             and uses the freshest valid value of every input. A wake-up
 *             later than one period after its deadline counts the missed
 *             deadlines as overruns and re-phases the loop.
 *
 * Missing data (realtime), by the age of the oldest of the four latest valid
 * input frames:
 *   age <= hold-ms          NORMAL: controller step
 *   hold-ms < age <= safe-ms HOLD:  last command held, controller frozen
 *   age > safe-ms            SAFE:  command 0 rad (nozzle centred), the
 *                                   documented safe command; controller frozen
 *   no data yet              WAIT:  command 0 rad
 * The state is in CMD.CmdState and FC_STATUS_A.CmdState; cycles in HOLD or
 * SAFE are counted in FC_STATUS_B.Timeouts. When data returns the controller
 * resumes from its frozen state.
 *
 * Shutdown: SIGINT/SIGTERM set a flag; the blocking calls (poll,
 * clock_nanosleep) return EINTR or time out within 100 ms, the node sends its
 * final status, writes --stats and exits 0. Exit 2: bad arguments or
 * parameter file (one-line reason on stderr); 1: socket/system error.
 *
 * No heap. All state lives in one struct on main's stack.
 */
#if !defined(_DEFAULT_SOURCE)
#define _DEFAULT_SOURCE 1
#endif
#if !defined(_POSIX_C_SOURCE)
#define _POSIX_C_SOURCE 200809L
#endif

#include <errno.h>
#include <math.h>
#include <net/if.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <linux/can.h>
#include <linux/can/raw.h>

#include "alvap/alvap_gs.h"
#include "alvap/alvap_smc.h"
#include "alvap_can.h"
#include "alvap_node_fixed.h"
#include "alvap_paramfile.h"

#define EXIT_USAGE 2
#define EXIT_SYSTEM 1

#define N_INPUTS 4u
#define RX_BURST_MAX 512u        /* frames drained per real-time cycle     */
#define HIST_BINS 20000u         /* 1 us bins: 0 .. 20 ms                  */
#define POLL_MS 100              /* shutdown latency bound in lockstep     */

#define CMD_NORMAL 0u
#define CMD_HOLD 1u
#define CMD_SAFE 2u
#define CMD_WAIT 3u

static const uint32_t input_msgs[N_INPUTS] = {
    ALVAP_CAN_MSG_SENS_RATE, ALVAP_CAN_MSG_SENS_ATT, ALVAP_CAN_MSG_GUID_A,
    ALVAP_CAN_MSG_GUID_B};

/* The only file-scope mutable object: written by the signal handler. */
static volatile sig_atomic_t g_stop = 0;

static void on_signal(int sig)
{
    (void)sig;
    g_stop = 1;
}

typedef struct {
    const char *ifname;
    const char *params;
    const char *stats;
    uint32_t realtime;
    int32_t controller;  /* -1: take the file's */
    int32_t arith;       /* -1: take the file's */
    double hold_s;
    double safe_s;
    uint32_t status_every;
} options_t;

typedef struct {
    uint8_t data[8];
    uint32_t counter;
    uint32_t fresh;      /* received since the last lockstep cycle */
    uint32_t seen;
    double rx_time;      /* CLOCK_MONOTONIC [s] */
    alvap_can_counter_t cnt;
} slot_t;

typedef struct {
    uint32_t bins[HIST_BINS];
    uint32_t over;       /* samples beyond the last bin */
    uint64_t n;
    double sum;
    double max;
} hist_t;

typedef struct {
    options_t opt;
    alvap_paramfile_t pf;
    alvap_smc_t smc;
    alvap_gs_t gs;
    alvap_node_fixed_t fx;
    int fd;
    double period_s;
    slot_t in[N_INPUTS];
    double last_cmd;     /* [rad]: float path widened exactly, fixed path exact Q0.31 */
    uint32_t cmd_state;
    uint32_t last_set;
    uint32_t ctl_status;
    uint32_t sat_count;
    uint64_t cycles;
    uint64_t overruns;
    uint64_t timeouts;
    uint64_t err_dlc, err_crc, err_counter, err_range;
    uint64_t rx_frames, rx_valid, tx_frames, tx_errors;
    uint32_t tx_counter[ALVAP_CAN_N_MSGS];
    hist_t exec;         /* cycle execution time */
    hist_t late;         /* real time: wake-up lateness after the deadline */
} node_t;

/* ---- small helpers ------------------------------------------------------ */

static double now_s(void)
{
    struct timespec ts;
    (void)clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + ((double)ts.tv_nsec * 1e-9);
}

static void hist_add(hist_t *h, double x_s)
{
    const double us = x_s * 1e6;
    if (us < 0.0) {
        h->bins[0]++;
    } else if (us >= (double)HIST_BINS) {
        h->over++;
    } else {
        h->bins[(uint32_t)us]++;
    }
    h->n++;
    h->sum += x_s;
    if (x_s > h->max) {
        h->max = x_s;
    }
}

/* Quantile q in [0, 1] in seconds (bin upper edge; max if beyond bins). */
static double hist_quantile(const hist_t *h, double q)
{
    double r = 0.0;
    if (h->n > 0u) {
        const double target = q * (double)h->n;
        uint64_t acc = 0u;
        r = h->max;
        for (uint32_t i = 0u; i < HIST_BINS; i++) {
            acc += h->bins[i];
            if ((double)acc >= target) {
                r = (double)(i + 1u) * 1e-6;
                break;
            }
        }
        if (r > h->max) {
            r = h->max;
        }
    }
    return r;
}

static uint64_t sat_u(uint64_t v, uint64_t max)
{
    return (v > max) ? max : v;
}

static int usage_error(const char *msg, const char *arg)
{
    (void)fprintf(stderr, "alvap_node: %s%s%s (see --help)\n", msg,
                  (arg != NULL) ? ": " : "", (arg != NULL) ? arg : "");
    return EXIT_USAGE;
}

static int parse_double(const char *s, double *out)
{
    char *end = NULL;
    errno = 0;
    *out = strtod(s, &end);
    return ((errno == 0) && (end != s) && (*end == '\0') && isfinite(*out)) ? 0 : -1;
}

static void print_help(void)
{
    (void)printf(
        "usage: alvap_node --params FILE [--if IFACE] [--mode lockstep|realtime]\n"
        "                  [--controller smc|gs] [--arith float|fixed]\n"
        "                  [--hold-ms MS] [--safe-ms MS] [--status-every N] [--stats FILE]\n"
        "Flight-computer node: runs one alvap autopilot on a SocketCAN interface.\n"
        "  --params FILE      parameter file written by the harness (required)\n"
        "  --if IFACE         CAN interface (default vcan0)\n"
        "  --mode M           lockstep (default) or realtime\n"
        "  --controller C     expected controller; refused if the file differs\n"
        "  --arith A          expected arithmetic; refused if the file differs\n"
        "  --hold-ms MS       realtime: data age before holding the command (25)\n"
        "  --safe-ms MS       realtime: data age before the safe command 0 rad (100)\n"
        "  --status-every N   cycles between status frames (10)\n"
        "  --stats FILE       write run statistics (JSON) at exit\n");
}

static int is_option(const char *a)
{
    static const char *const known[] = {"--if", "--params", "--stats", "--mode",
                                        "--controller", "--arith", "--hold-ms",
                                        "--safe-ms", "--status-every"};
    int found = 0;
    for (uint32_t i = 0u; i < (uint32_t)(sizeof known / sizeof known[0]); i++) {
        if (strcmp(a, known[i]) == 0) {
            found = 1;
        }
    }
    return found;
}

/* Returns -1 to continue, else an exit code. */
static int parse_args(int argc, char **argv, options_t *o)
{
    int rc = -1;
    o->ifname = "vcan0";
    o->params = NULL;
    o->stats = NULL;
    o->realtime = 0u;
    o->controller = -1;
    o->arith = -1;
    o->hold_s = 0.025;
    o->safe_s = 0.100;
    o->status_every = 10u;
    for (int i = 1; (i < argc) && (rc < 0); i++) {
        const char *a = argv[i];
        const char *v = (i + 1 < argc) ? argv[i + 1] : NULL;
        double d = 0.0;
        if ((strcmp(a, "--help") == 0) || (strcmp(a, "-h") == 0)) {
            print_help();
            rc = 0;
        } else if (!is_option(a)) {
            rc = usage_error("unknown option", a);
        } else if (v == NULL) {
            rc = usage_error("missing value after", a);
        } else {
            i++;
            if (strcmp(a, "--if") == 0) {
                if ((strlen(v) == 0u) || (strlen(v) >= (size_t)IFNAMSIZ)) {
                    rc = usage_error("bad interface name", v);
                }
                o->ifname = v;
            } else if (strcmp(a, "--params") == 0) {
                o->params = v;
            } else if (strcmp(a, "--stats") == 0) {
                o->stats = v;
            } else if (strcmp(a, "--mode") == 0) {
                if (strcmp(v, "lockstep") == 0) {
                    o->realtime = 0u;
                } else if (strcmp(v, "realtime") == 0) {
                    o->realtime = 1u;
                } else {
                    rc = usage_error("--mode must be lockstep or realtime, not", v);
                }
            } else if (strcmp(a, "--controller") == 0) {
                if (strcmp(v, "smc") == 0) {
                    o->controller = (int32_t)ALVAP_CTL_SMC;
                } else if (strcmp(v, "gs") == 0) {
                    o->controller = (int32_t)ALVAP_CTL_GS;
                } else {
                    rc = usage_error("--controller must be smc or gs, not", v);
                }
            } else if (strcmp(a, "--arith") == 0) {
                if (strcmp(v, "float") == 0) {
                    o->arith = (int32_t)ALVAP_ARITH_FLOAT;
                } else if (strcmp(v, "fixed") == 0) {
                    o->arith = (int32_t)ALVAP_ARITH_FIXED;
                } else {
                    rc = usage_error("--arith must be float or fixed, not", v);
                }
            } else if ((strcmp(a, "--hold-ms") == 0) || (strcmp(a, "--safe-ms") == 0)) {
                if ((parse_double(v, &d) != 0) || (d <= 0.0) || (d > 60000.0)) {
                    rc = usage_error("timeout must be a number of ms in (0, 60000]", v);
                } else if (a[2] == 'h') {
                    o->hold_s = d * 1e-3;
                } else {
                    o->safe_s = d * 1e-3;
                }
            } else if (strcmp(a, "--status-every") == 0) {
                if ((parse_double(v, &d) != 0) || (d < 1.0) || (d > 100000.0) ||
                    (d != floor(d))) {
                    rc = usage_error("--status-every must be an integer 1..100000", v);
                } else {
                    o->status_every = (uint32_t)d;
                }
            } else {
                rc = usage_error("unknown option", a);
            }
        }
    }
    if ((rc < 0) && (o->params == NULL)) {
        rc = usage_error("--params FILE is required", NULL);
    }
    if ((rc < 0) && (o->safe_s < o->hold_s)) {
        rc = usage_error("--safe-ms must be >= --hold-ms", NULL);
    }
    return rc;
}

/* ---- controller --------------------------------------------------------- */

static int32_t controller_init(node_t *n, char *why, size_t why_len)
{
    int32_t rc = 0;
    const alvap_paramfile_t *pf = &n->pf;
    if (pf->arith == ALVAP_ARITH_FIXED) {
        rc = alvap_node_fixed_init(&n->fx, pf, why, why_len);
        n->period_s = alvap_node_fixed_period(pf);
    } else if (pf->controller == ALVAP_CTL_SMC) {
        rc = alvap_smc_init(&n->smc, &pf->smc);
        n->period_s = (double)pf->smc.period_s;
    } else {
        rc = alvap_gs_init(&n->gs, &pf->gs);
        n->period_s = (double)pf->gs.period_s;
    }
    if ((rc != 0) && (why[0] == '\0')) {
        (void)snprintf(why, why_len, "controller init refused the parameters (error %d)",
                       (int)rc);
    }
    return rc;
}

/* One controller step on double inputs; returns the command [rad]. */
static double controller_step(node_t *n, const alvap_input_d_t *d, alvap_output_t *out)
{
    int32_t rc = 0;
    double cmd = n->last_cmd;
    if (n->pf.arith == ALVAP_ARITH_FIXED) {
        rc = alvap_node_fixed_step(&n->fx, d, out);
        cmd = n->fx.delta_d;
    } else {
        /* double -> float: the same rounding ctypes applies on the direct path. */
        alvap_input_t in;
        in.t_s = (float)d->t_s;
        in.q_c = (float)d->q_c;
        in.qdot_c = (float)d->qdot_c;
        in.theta_c = (float)d->theta_c;
        in.q = (float)d->q;
        in.theta = (float)d->theta;
        in.v_z = (float)d->v_z;
        rc = (n->pf.controller == ALVAP_CTL_SMC) ? alvap_smc_step(&n->smc, &in, out)
                                                 : alvap_gs_step(&n->gs, &in, out);
        cmd = (double)out->delta_c;
    }
    if (rc != 0) {
        /* Cannot happen after a successful init; never command garbage. */
        cmd = n->last_cmd;
        out->status = ALVAP_STATUS_INPUT_REJECTED;
    }
    return cmd;
}

/* ---- CAN I/O ------------------------------------------------------------ */

static int open_can(const char *ifname, char *why, size_t why_len)
{
    struct can_filter filt[N_INPUTS];
    struct sockaddr_can addr;
    struct ifreq ifr;
    int fd = socket(PF_CAN, SOCK_RAW, CAN_RAW);
    if (fd < 0) {
        (void)snprintf(why, why_len, "cannot open a CAN socket: %s (no CAN support in "
                       "this kernel? try 'alvap vcan vm -- ...')", strerror(errno));
    } else {
        memset(&ifr, 0, sizeof ifr);
        (void)snprintf(ifr.ifr_name, sizeof ifr.ifr_name, "%s", ifname);
        if (ioctl(fd, SIOCGIFINDEX, &ifr) < 0) {
            (void)snprintf(why, why_len, "no CAN interface %s: %s (try 'alvap vcan up')",
                           ifname, strerror(errno));
            (void)close(fd);
            fd = -1;
        }
    }
    if (fd >= 0) {
        for (uint32_t i = 0u; i < N_INPUTS; i++) {
            /* Standard data frames with exactly this ID. */
            filt[i].can_id = alvap_can_msgs[input_msgs[i]].id;
            filt[i].can_mask = CAN_SFF_MASK | CAN_EFF_FLAG | CAN_RTR_FLAG;
        }
        memset(&addr, 0, sizeof addr);
        addr.can_family = AF_CAN;
        addr.can_ifindex = ifr.ifr_ifindex;
        if ((setsockopt(fd, SOL_CAN_RAW, CAN_RAW_FILTER, filt, (socklen_t)sizeof filt) < 0) ||
            (bind(fd, (struct sockaddr *)&addr, (socklen_t)sizeof addr) < 0)) {
            (void)snprintf(why, why_len, "cannot bind to %s: %s", ifname, strerror(errno));
            (void)close(fd);
            fd = -1;
        }
    }
    return fd;
}

static void send_frame(node_t *n, uint32_t msg, uint8_t data[8])
{
    struct can_frame f;
    memset(&f, 0, sizeof f);
    alvap_can_seal(data, msg, n->tx_counter[msg]);
    n->tx_counter[msg] = (n->tx_counter[msg] + 1u) & 0x0Fu;
    f.can_id = alvap_can_msgs[msg].id;
    f.can_dlc = 8u;
    memcpy(f.data, data, 8u);
    if (write(n->fd, &f, sizeof f) != (ssize_t)sizeof f) {
        n->tx_errors++;
    } else {
        n->tx_frames++;
    }
}

static void send_cmd(node_t *n)
{
    uint8_t d[8] = {0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u};
    alvap_can_set_raw(d, ALVAP_SIG_CMD_SETCOUNTER, (int64_t)n->last_set);
    alvap_can_set(d, ALVAP_SIG_CMD_DELTAC, n->last_cmd);
    alvap_can_set_raw(d, ALVAP_SIG_CMD_CTLSTATUS, (int64_t)(n->ctl_status & 0xFFu));
    alvap_can_set_raw(d, ALVAP_SIG_CMD_CMDSTATE, (int64_t)n->cmd_state);
    alvap_can_set_raw(d, ALVAP_SIG_CMD_CYCLE, (int64_t)(n->cycles & 0xFFFu));
    send_frame(n, ALVAP_CAN_MSG_CMD, d);
}

static void send_status(node_t *n, uint32_t final)
{
    uint8_t a[8] = {0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u};
    uint8_t b[8] = {0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u};
    uint8_t c[8] = {0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u};
    alvap_can_set_raw(a, ALVAP_SIG_FC_STATUS_A_MODE, (int64_t)n->opt.realtime);
    alvap_can_set_raw(a, ALVAP_SIG_FC_STATUS_A_CONTROLLER, (int64_t)n->pf.controller);
    alvap_can_set_raw(a, ALVAP_SIG_FC_STATUS_A_ARITH, (int64_t)n->pf.arith);
    alvap_can_set_raw(a, ALVAP_SIG_FC_STATUS_A_CMDSTATE, (int64_t)n->cmd_state);
    alvap_can_set_raw(a, ALVAP_SIG_FC_STATUS_A_FINAL, (int64_t)final);
    alvap_can_set_raw(a, ALVAP_SIG_FC_STATUS_A_CYCLECOUNT, (int64_t)sat_u(n->cycles, 0xFFFFFFu));
    alvap_can_set_raw(a, ALVAP_SIG_FC_STATUS_A_SATCOUNT, (int64_t)sat_u(n->sat_count, 0xFFFFu));
    alvap_can_set_raw(b, ALVAP_SIG_FC_STATUS_B_OVERRUNS, (int64_t)sat_u(n->overruns, 0xFFFFu));
    alvap_can_set(b, ALVAP_SIG_FC_STATUS_B_WORSTCYCLE, n->exec.max);
    alvap_can_set_raw(b, ALVAP_SIG_FC_STATUS_B_TIMEOUTS, (int64_t)sat_u(n->timeouts, 0xFFFFu));
    alvap_can_set_raw(c, ALVAP_SIG_FC_STATUS_C_ERRDLC, (int64_t)sat_u(n->err_dlc, 8191u));
    alvap_can_set_raw(c, ALVAP_SIG_FC_STATUS_C_ERRCRC, (int64_t)sat_u(n->err_crc, 8191u));
    alvap_can_set_raw(c, ALVAP_SIG_FC_STATUS_C_ERRCOUNTER,
                      (int64_t)sat_u(n->err_counter, 8191u));
    alvap_can_set_raw(c, ALVAP_SIG_FC_STATUS_C_ERRRANGE, (int64_t)sat_u(n->err_range, 8191u));
    send_frame(n, ALVAP_CAN_MSG_FC_STATUS_A, a);
    send_frame(n, ALVAP_CAN_MSG_FC_STATUS_B, b);
    send_frame(n, ALVAP_CAN_MSG_FC_STATUS_C, c);
}

/* Check one received frame and store it. Returns the input slot index, or
 * -1 if rejected. */
static int32_t accept_frame(node_t *n, const struct can_frame *f, double t)
{
    int32_t slot = -1;
    uint32_t msg = 0u;
    const uint32_t id = f->can_id & CAN_SFF_MASK;
    int32_t rc = alvap_can_check_frame(id, (uint32_t)f->can_dlc, f->data, &msg);
    n->rx_frames++;
    if (rc == ALVAP_CAN_OK) {
        for (uint32_t i = 0u; i < N_INPUTS; i++) {
            if (input_msgs[i] == msg) {
                slot = (int32_t)i;
            }
        }
        if (slot < 0) {
            rc = ALVAP_CAN_ERR_ID; /* a valid frame that is not an input */
        }
    }
    if (rc == ALVAP_CAN_OK) {
        slot_t *s = &n->in[slot];
        const uint32_t counter =
            (uint32_t)alvap_can_get_raw(f->data, alvap_can_msgs[msg].first_sig + 1u);
        rc = alvap_can_counter_accept(&s->cnt, counter);
        if (rc == ALVAP_CAN_OK) {
            memcpy(s->data, f->data, 8u);
            s->counter = counter;
            s->fresh = 1u;
            s->seen = 1u;
            s->rx_time = t;
            n->rx_valid++;
        }
    }
    switch (rc) {
    case ALVAP_CAN_OK:
        break;
    case ALVAP_CAN_ERR_DLC:
        n->err_dlc++;
        break;
    case ALVAP_CAN_ERR_CRC:
        n->err_crc++;
        break;
    case ALVAP_CAN_ERR_RANGE:
        n->err_range++;
        break;
    case ALVAP_CAN_ERR_REPEAT:
    case ALVAP_CAN_ERR_STALE:
        n->err_counter++;
        break;
    default:
        break; /* not ours: the kernel filter makes this unreachable */
    }
    return (rc == ALVAP_CAN_OK) ? slot : -1;
}

static void gather_input(const node_t *n, alvap_input_d_t *in)
{
    in->q = alvap_can_get(n->in[0].data, ALVAP_SIG_SENS_RATE_Q);
    in->v_z = alvap_can_get(n->in[0].data, ALVAP_SIG_SENS_RATE_VZ);
    in->theta = alvap_can_get(n->in[1].data, ALVAP_SIG_SENS_ATT_THETA);
    in->q_c = alvap_can_get(n->in[2].data, ALVAP_SIG_GUID_A_QC);
    in->qdot_c = alvap_can_get(n->in[2].data, ALVAP_SIG_GUID_A_QDOTC);
    in->theta_c = alvap_can_get(n->in[3].data, ALVAP_SIG_GUID_B_THETAC);
    in->t_s = alvap_can_get(n->in[3].data, ALVAP_SIG_GUID_B_TIMES);
}

static void run_control(node_t *n)
{
    alvap_input_d_t in;
    alvap_output_t out;
    memset(&out, 0, sizeof out);
    gather_input(n, &in);
    n->last_cmd = controller_step(n, &in, &out);
    n->ctl_status = out.status;
    n->sat_count = out.sat_count;
}

static void finish_cycle(node_t *n, uint32_t status_due)
{
    send_cmd(n);
    n->cycles++;
    if ((status_due != 0u) && ((n->cycles % n->opt.status_every) == 0u)) {
        send_status(n, 0u);
    }
}

/* ---- the two loops ------------------------------------------------------ */

static int loop_lockstep(node_t *n)
{
    int rc = 0;
    struct pollfd pfd;
    pfd.fd = n->fd;
    pfd.events = POLLIN;
    while ((g_stop == 0) && (rc == 0)) {
        pfd.revents = 0;
        const int pr = poll(&pfd, 1u, POLL_MS);
        if (pr < 0) {
            if (errno != EINTR) {
                (void)fprintf(stderr, "alvap_node: poll: %s\n", strerror(errno));
                rc = EXIT_SYSTEM;
            }
        } else if (pr > 0) {
            struct can_frame f;
            const ssize_t got = read(n->fd, &f, sizeof f);
            if (got == (ssize_t)sizeof f) {
                const double t0 = now_s();
                const int32_t slot = accept_frame(n, &f, t0);
                if (slot >= 0) {
                    uint32_t complete = 1u;
                    for (uint32_t i = 0u; i < N_INPUTS; i++) {
                        if ((n->in[i].fresh == 0u) ||
                            (n->in[i].counter != n->in[slot].counter)) {
                            complete = 0u;
                        }
                    }
                    if (complete != 0u) {
                        n->last_set = n->in[slot].counter;
                        n->cmd_state = CMD_NORMAL;
                        run_control(n);
                        for (uint32_t i = 0u; i < N_INPUTS; i++) {
                            n->in[i].fresh = 0u;
                        }
                        finish_cycle(n, 1u);
                        hist_add(&n->exec, now_s() - t0);
                    }
                }
            } else if ((got < 0) && (errno != EINTR) && (errno != EAGAIN)) {
                (void)fprintf(stderr, "alvap_node: read: %s\n", strerror(errno));
                rc = EXIT_SYSTEM;
            } else {
                /* short read or interrupted: ignore */
            }
        } else {
            /* timeout: check the stop flag */
        }
    }
    return rc;
}

static void ts_add(struct timespec *ts, double dt)
{
    const long step_ns = (long)llround(dt * 1e9);
    ts->tv_nsec += step_ns % 1000000000L;
    ts->tv_sec += (time_t)(step_ns / 1000000000L);
    if (ts->tv_nsec >= 1000000000L) {
        ts->tv_nsec -= 1000000000L;
        ts->tv_sec += 1;
    }
}

static double ts_s(const struct timespec *ts)
{
    return (double)ts->tv_sec + ((double)ts->tv_nsec * 1e-9);
}

static int loop_realtime(node_t *n)
{
    int rc = 0;
    struct timespec deadline;
    (void)clock_gettime(CLOCK_MONOTONIC, &deadline);
    ts_add(&deadline, n->period_s);
    while ((g_stop == 0) && (rc == 0)) {
        const int sr = clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &deadline, NULL);
        if (sr == EINTR) {
            continue; /* signal: re-check the flag, then sleep to the same deadline */
        }
        const double t_wake = now_s();
        const double late = t_wake - ts_s(&deadline);
        hist_add(&n->late, late);
        if (late > n->period_s) {
            /* Missed whole periods: count them and re-phase to the next
             * future deadline (never run a burst of catch-up cycles). */
            const double missed = floor(late / n->period_s);
            n->overruns += (uint64_t)missed;
            ts_add(&deadline, missed * n->period_s);
        }
        /* Drain what arrived (bounded, so a frame storm cannot starve the
         * control cycle). */
        for (uint32_t k = 0u; k < RX_BURST_MAX; k++) {
            struct can_frame f;
            const ssize_t got = recv(n->fd, &f, sizeof f, MSG_DONTWAIT);
            if (got != (ssize_t)sizeof f) {
                if ((got < 0) && (errno != EAGAIN) && (errno != EWOULDBLOCK) &&
                    (errno != EINTR)) {
                    (void)fprintf(stderr, "alvap_node: recv: %s\n", strerror(errno));
                    rc = EXIT_SYSTEM;
                }
                break;
            }
            (void)accept_frame(n, &f, t_wake);
        }
        /* Age of the oldest of the four freshest inputs. */
        uint32_t all_seen = 1u;
        double oldest = t_wake;
        uint32_t newest_counter = n->last_set;
        double newest = -1.0;
        for (uint32_t i = 0u; i < N_INPUTS; i++) {
            if (n->in[i].seen == 0u) {
                all_seen = 0u;
            } else {
                if (n->in[i].rx_time < oldest) {
                    oldest = n->in[i].rx_time;
                }
                if (n->in[i].rx_time > newest) {
                    newest = n->in[i].rx_time;
                    newest_counter = n->in[i].counter;
                }
            }
        }
        const double age = t_wake - oldest;
        if (all_seen == 0u) {
            n->cmd_state = CMD_WAIT;
            n->last_cmd = 0.0;
            n->ctl_status = 0u;
        } else if (age > n->opt.safe_s) {
            n->cmd_state = CMD_SAFE;
            n->last_cmd = 0.0; /* documented safe command: nozzle centred */
            n->timeouts++;
            for (uint32_t i = 0u; i < N_INPUTS; i++) {
                n->in[i].cnt.valid = 0u; /* resynchronise counters */
            }
        } else if (age > n->opt.hold_s) {
            n->cmd_state = CMD_HOLD;   /* last command held */
            n->timeouts++;
        } else {
            n->cmd_state = CMD_NORMAL;
            n->last_set = newest_counter;
            run_control(n);
        }
        finish_cycle(n, 1u);
        hist_add(&n->exec, now_s() - t_wake);
        ts_add(&deadline, n->period_s);
    }
    return rc;
}

/* ---- statistics --------------------------------------------------------- */

static void write_stats(const node_t *n)
{
    FILE *fh = fopen(n->opt.stats, "w");
    if (fh == NULL) {
        (void)fprintf(stderr, "alvap_node: cannot write %s: %s\n", n->opt.stats,
                      strerror(errno));
    } else {
        const hist_t *e = &n->exec;
        const hist_t *l = &n->late;
        (void)fprintf(
            fh,
            "{\"mode\": \"%s\", \"controller\": \"%s\", \"arith\": \"%s\", "
            "\"period_s\": %.9g, \"cycles\": %llu, \"overruns\": %llu, "
            "\"timeouts\": %llu, \"rx_frames\": %llu, \"rx_valid\": %llu, "
            "\"tx_frames\": %llu, \"tx_errors\": %llu, \"err_dlc\": %llu, "
            "\"err_crc\": %llu, \"err_counter\": %llu, \"err_range\": %llu, "
            "\"exec_mean_s\": %.9g, \"exec_p50_s\": %.9g, \"exec_p99_s\": %.9g, "
            "\"exec_max_s\": %.9g, \"wake_late_p50_s\": %.9g, \"wake_late_p99_s\": %.9g, "
            "\"wake_late_max_s\": %.9g}\n",
            (n->opt.realtime != 0u) ? "realtime" : "lockstep",
            (n->pf.controller == ALVAP_CTL_SMC) ? "smc" : "gs",
            (n->pf.arith == ALVAP_ARITH_FIXED) ? "fixed" : "float", n->period_s,
            (unsigned long long)n->cycles, (unsigned long long)n->overruns,
            (unsigned long long)n->timeouts, (unsigned long long)n->rx_frames,
            (unsigned long long)n->rx_valid, (unsigned long long)n->tx_frames,
            (unsigned long long)n->tx_errors, (unsigned long long)n->err_dlc,
            (unsigned long long)n->err_crc, (unsigned long long)n->err_counter,
            (unsigned long long)n->err_range,
            (e->n > 0u) ? (e->sum / (double)e->n) : 0.0, hist_quantile(e, 0.5),
            hist_quantile(e, 0.99), e->max, hist_quantile(l, 0.5), hist_quantile(l, 0.99),
            l->max);
        (void)fclose(fh);
    }
}

int main(int argc, char **argv)
{
    static node_t node; /* zero-initialised; static only to keep ~170 kB of
                           histograms off the stack (main runs once) */
    node_t *n = &node;
    char why[256];
    int rc = parse_args(argc, argv, &n->opt);
    why[0] = '\0';
    if (rc >= 0) {
        return rc;
    }
    if (alvap_paramfile_load(n->opt.params, &n->pf, why, sizeof why) != 0) {
        (void)fprintf(stderr, "alvap_node: parameter file refused: %s\n", why);
        return EXIT_USAGE;
    }
    if ((n->opt.controller >= 0) && ((uint32_t)n->opt.controller != n->pf.controller)) {
        (void)fprintf(stderr, "alvap_node: parameter file refused: it is for %s, "
                      "--controller asks for %s\n",
                      (n->pf.controller == ALVAP_CTL_SMC) ? "smc" : "gs",
                      (n->opt.controller == (int32_t)ALVAP_CTL_SMC) ? "smc" : "gs");
        return EXIT_USAGE;
    }
    if ((n->opt.arith >= 0) && ((uint32_t)n->opt.arith != n->pf.arith)) {
        (void)fprintf(stderr, "alvap_node: parameter file refused: it is for %s "
                      "arithmetic, --arith asks for %s\n",
                      (n->pf.arith == ALVAP_ARITH_FIXED) ? "fixed" : "float",
                      (n->opt.arith == (int32_t)ALVAP_ARITH_FIXED) ? "fixed" : "float");
        return EXIT_USAGE;
    }
    if (controller_init(n, why, sizeof why) != 0) {
        (void)fprintf(stderr, "alvap_node: parameter file refused: %s\n", why);
        return EXIT_USAGE;
    }
    n->fd = open_can(n->opt.ifname, why, sizeof why);
    if (n->fd < 0) {
        (void)fprintf(stderr, "alvap_node: %s\n", why);
        return EXIT_SYSTEM;
    }
    {
        struct sigaction sa;
        memset(&sa, 0, sizeof sa);
        sa.sa_handler = on_signal;
        (void)sigemptyset(&sa.sa_mask);
        sa.sa_flags = 0; /* no SA_RESTART: blocking calls return EINTR */
        (void)sigaction(SIGINT, &sa, NULL);
        (void)sigaction(SIGTERM, &sa, NULL);
    }
    n->cmd_state = CMD_WAIT;
    send_status(n, 0u); /* "ready": the plant side waits for this */
    rc = (n->opt.realtime != 0u) ? loop_realtime(n) : loop_lockstep(n);
    send_status(n, 1u);
    (void)close(n->fd);
    if (n->opt.stats != NULL) {
        write_stats(n);
    }
    return rc;
}
