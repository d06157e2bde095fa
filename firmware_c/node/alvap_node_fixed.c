/* alvap_node_fixed.c - fixed-point bridge of the node (see the header). */
#include "alvap_node_fixed.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#if defined(ALVAP_NODE_HAVE_FIXED)

/* SI -> Q: the sensor-driver conversion of harness/fixed.py input_to_q():
 * floor(x 2^frac + 0.5), saturated at the int32 range. The same double
 * operations as Python, so both paths give the same integers. */
static int32_t to_q(double x, uint32_t frac)
{
    const double scaled = x * ldexp(1.0, (int)frac);
    int32_t r = 0;
    if (scaled >= 2147483648.0) {
        r = INT32_MAX;
    } else if (scaled <= -2147483648.0) {
        r = INT32_MIN;
    } else {
        r = (int32_t)floor(scaled + 0.5);
    }
    return r;
}

int32_t alvap_node_fixed_init(alvap_node_fixed_t *fx, const alvap_paramfile_t *pf,
                              char *why, size_t why_len)
{
    int32_t rc = 0;
    memset(fx, 0, sizeof *fx);
    fx->controller = pf->controller;
    if (pf->controller == ALVAP_CTL_SMC) {
        rc = alvap_smc_q_init(&fx->smc, &pf->smc_q);
    } else {
        rc = alvap_gs_q_init(&fx->gs, &pf->gs_q);
    }
    if (rc != 0) {
        (void)snprintf(why, why_len, "fixed-point controller init refused the parameters "
                       "(error %d)", (int)rc);
    }
    return rc;
}

double alvap_node_fixed_period(const alvap_paramfile_t *pf)
{
    const int32_t q = (pf->controller == ALVAP_CTL_SMC) ? pf->smc_q.period : pf->gs_q.period;
    return ldexp((double)q, -(int)ALVAP_Q_PERIOD_FRAC);
}

int32_t alvap_node_fixed_step(alvap_node_fixed_t *fx, const alvap_input_d_t *in,
                              alvap_output_t *out)
{
    alvap_input_q_t qi;
    alvap_output_q_t qo;
    int32_t rc = 0;
    const double v[7] = {in->t_s, in->q_c, in->qdot_c, in->theta_c, in->q, in->theta, in->v_z};
    static const uint32_t frac[7] = {ALVAP_Q_TIME_FRAC,  ALVAP_Q_RATE_FRAC, ALVAP_Q_ACC_FRAC,
                                     ALVAP_Q_ANGLE_FRAC, ALVAP_Q_RATE_FRAC, ALVAP_Q_ANGLE_FRAC,
                                     ALVAP_Q_VZ_FRAC};
    static const uint32_t bit[7] = {ALVAP_QIN_T, ALVAP_QIN_Q_C,   ALVAP_QIN_QDOT_C,
                                    ALVAP_QIN_THETA_C, ALVAP_QIN_Q, ALVAP_QIN_THETA,
                                    ALVAP_QIN_V_Z};
    int32_t q[7];
    memset(&qi, 0, sizeof qi);
    memset(&qo, 0, sizeof qo);
    for (uint32_t k = 0u; k < 7u; k++) {
        if (isfinite(v[k])) {
            q[k] = to_q(v[k], frac[k]);
        } else {
            q[k] = 0;
            qi.invalid |= bit[k];
        }
    }
    qi.t_s = q[0];
    qi.q_c = q[1];
    qi.qdot_c = q[2];
    qi.theta_c = q[3];
    qi.q = q[4];
    qi.theta = q[5];
    qi.v_z = q[6];
    rc = (fx->controller == ALVAP_CTL_SMC) ? alvap_smc_q_step(&fx->smc, &qi, &qo)
                                           : alvap_gs_q_step(&fx->gs, &qi, &qo);
    if (rc == 0) {
        /* Q0.31 -> rad, exact in double; float only for the diagnostics. */
        out->delta_c = 0.0f; /* the node sends delta_d below */
        fx->delta_d = ldexp((double)qo.delta_c, -(int)ALVAP_Q_CMD_FRAC);
        out->delta_c = (float)fx->delta_d;
        out->status = qo.status;
        out->sat_count = qo.sat_count;
        out->reject_count = qo.reject_count;
    }
    return rc;
}

#else

int32_t alvap_node_fixed_init(alvap_node_fixed_t *fx, const alvap_paramfile_t *pf,
                              char *why, size_t why_len)
{
    (void)pf;
    memset(fx, 0, sizeof *fx);
    (void)snprintf(why, why_len, "fixed-point arithmetic is not built into this node");
    return ALVAP_ERR_PARAM;
}

double alvap_node_fixed_period(const alvap_paramfile_t *pf)
{
    (void)pf;
    return 0.0;
}

int32_t alvap_node_fixed_step(alvap_node_fixed_t *fx, const alvap_input_d_t *in,
                              alvap_output_t *out)
{
    (void)fx;
    (void)in;
    (void)out;
    return ALVAP_ERR_NOT_INIT;
}
#endif
