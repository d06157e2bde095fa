/*
 * alvap_node_fixed.h - the node's bridge to the fixed-point autopilots.
 *
 * The node reads float inputs from the bus and the float parameter file; the
 * fixed-point controllers (alvap_smc_q.h, alvap_gs_q.h) are driven through
 * this one interface so that the node's loops do not depend on which
 * arithmetic runs. Built with ALVAP_NODE_HAVE_FIXED when the fixed-point
 * headers exist; otherwise init refuses with a one-line reason.
 */
#ifndef ALVAP_NODE_FIXED_H
#define ALVAP_NODE_FIXED_H

#include <stddef.h>
#include <stdint.h>

#include "alvap/alvap_common.h"
#include "alvap_paramfile.h"

#if defined(ALVAP_NODE_HAVE_FIXED)
#include "alvap/alvap_gs_q.h"
#include "alvap/alvap_smc_q.h"
#endif

/** Inputs as decoded from the bus, double precision (the fixed path
 *  converts these to Q formats exactly as harness/fixed.py does). */
typedef struct {
    double t_s, q_c, qdot_c, theta_c, q, theta, v_z;
} alvap_input_d_t;

/** One fixed-point controller instance (SMC or GS), caller-owned. */
typedef struct {
    uint32_t controller; /**< ALVAP_CTL_* */
    double delta_d;      /**< last command, rad, exact Q0.31 value */
#if defined(ALVAP_NODE_HAVE_FIXED)
    alvap_smc_q_t smc;
    alvap_gs_q_t gs;
#else
    uint32_t unused;
#endif
} alvap_node_fixed_t;

/** Initialise from the float parameters of pf; 0 or negative with why. */
int32_t alvap_node_fixed_init(alvap_node_fixed_t *fx, const alvap_paramfile_t *pf,
                              char *why, size_t why_len);

/** Sample period [s] of the fixed parameters (Q0.31 -> s). */
double alvap_node_fixed_period(const alvap_paramfile_t *pf);

/** One cycle: double inputs in; command (exact value in fx->delta_d, float
 *  copy in out->delta_c), status and counters out. */
int32_t alvap_node_fixed_step(alvap_node_fixed_t *fx, const alvap_input_d_t *in,
                              alvap_output_t *out);

#endif /* ALVAP_NODE_FIXED_H */
