/* Unit tests of the float GS autopilot against eq. (A.1) by hand. */
#include <string.h>

#include "alvap/alvap_gs.h"
#include "alvap_test.h"

static alvap_gs_params_t gs_params(void)
{
    alvap_gs_params_t p;
    memset(&p, 0, sizeof p);
    p.period_s = 0.01f;
    p.tc = 0.5f;
    p.delta_limit = 0.1f;
    p.n_points = 3u;
    p.t_s[0] = 0.0f;
    p.t_s[1] = 10.0f;
    p.t_s[2] = 20.0f;
    p.kc[0] = 1.0f;
    p.kc[1] = 2.0f;
    p.kc[2] = 2.0f;
    return p;
}

static void test_gs_pi_law_with_scheduled_gain(void)
{
    alvap_gs_params_t p = gs_params();
    alvap_gs_t c;
    alvap_output_t out;
    CHECK_EQ_INT(alvap_gs_init(&c, &p), ALVAP_OK);
    alvap_input_t in = {5.0f, 0.01f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f};
    CHECK_EQ_INT(alvap_gs_step(&c, &in, &out), ALVAP_OK);
    /* Kc(5) = 1.5; I = 1e-4; delta = 1.5 (0.5 * 0.01 + 1e-4) */
    CHECK_NEAR(out.delta_c, 1.5 * (0.005 + 0.0001), 1e-8);
    CHECK_NEAR(out.e, 0.01, 1e-9);
    CHECK_NEAR(out.integrator, 0.0001, 1e-9);
    /* unused inputs may be NaN: GS does not read them */
    in.theta = NAN;
    in.v_z = NAN;
    CHECK_EQ_INT(alvap_gs_step(&c, &in, &out), ALVAP_OK);
    CHECK((out.status & ALVAP_STATUS_INPUT_REJECTED) == 0u);
}

static void test_gs_saturation_and_nan(void)
{
    alvap_gs_params_t p = gs_params();
    alvap_gs_t c;
    alvap_output_t out;
    CHECK_EQ_INT(alvap_gs_init(&c, &p), ALVAP_OK);
    alvap_input_t in = {15.0f, 1.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f};
    CHECK_EQ_INT(alvap_gs_step(&c, &in, &out), ALVAP_OK);
    CHECK_NEAR(out.delta_c, 0.1f, 0.0);
    CHECK((out.status & ALVAP_STATUS_SATURATED) != 0u);
    CHECK_NEAR(out.integrator, 0.0, 0.0);
    in.q = NAN;
    CHECK_EQ_INT(alvap_gs_step(&c, &in, &out), ALVAP_OK);
    CHECK_NEAR(out.delta_c, 0.1f, 0.0);
    CHECK((out.status & ALVAP_STATUS_INPUT_REJECTED) != 0u);
    p.kc[2] = -1.0f;
    CHECK_EQ_INT(alvap_gs_init(&c, &p), ALVAP_ERR_CONTROL_SIGN);
    p = gs_params();
    p.tc = -0.1f;
    CHECK_EQ_INT(alvap_gs_init(&c, &p), ALVAP_ERR_PARAM);
}

int main(void)
{
    test_gs_pi_law_with_scheduled_gain();
    test_gs_saturation_and_nan();
    return TEST_SUMMARY();
}
