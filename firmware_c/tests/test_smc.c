/* Unit tests of the float SMC: expected values computed by hand from the
 * paper's eqs. (17) and (21) in double precision. */
#include <string.h>

#include "alvap/alvap_smc.h"
#include "alvap_test.h"

static alvap_smc_params_t const_params(void)
{
    alvap_smc_params_t p;
    memset(&p, 0, sizeof p);
    p.period_s = 0.01f;
    p.k1 = 1.0f;
    p.k2 = 1.0f;
    p.rho = 0.5f;
    p.eps = 0.1f;
    p.delta_limit = 0.1f;
    p.n_points = 2u;
    p.t_s[0] = 0.0f;
    p.t_s[1] = 100.0f;
    p.m_vz[0] = 0.01f;
    p.m_vz[1] = 0.01f;
    p.m_q[0] = -0.1f;
    p.m_q[1] = -0.1f;
    p.m_delta[0] = 10.0f;
    p.m_delta[1] = 10.0f;
    return p;
}

static alvap_input_t input(float q_c, float qdot_c, float theta_c, float q,
                           float theta, float v_z)
{
    alvap_input_t in = {1.0f, q_c, qdot_c, theta_c, q, theta, v_z};
    return in;
}

static void test_smc_step_matches_eq21_inside_boundary_layer(void)
{
    alvap_smc_params_t p = const_params();
    alvap_smc_t c;
    alvap_output_t out;
    CHECK_EQ_INT(alvap_smc_init(&c, &p), ALVAP_OK);
    const alvap_input_t in = input(0.02f, 0.001f, 0.01f, 0.01f, 0.0f, 2.0f);
    CHECK_EQ_INT(alvap_smc_step(&c, &in, &out), ALVAP_OK);
    /* e = 0.01, de = 0.01, I = 0.0001, s = 0.01 + 0.01 + 0.0001 */
    const double s = 0.0201;
    const double delta =
        (0.001 + 0.01 + 0.01 - 0.01 * 2.0 + 0.1 * 0.01 + 0.5 * (s / 0.1)) / 10.0;
    CHECK_NEAR(out.s, s, 1e-7);
    CHECK_NEAR(out.bl_fraction, s / 0.1, 1e-6);
    CHECK_NEAR(out.delta_c, delta, 1e-7);
    CHECK_NEAR(out.integrator, 0.0001, 1e-9);
    CHECK((out.status & ALVAP_STATUS_IN_BOUNDARY_LAYER) != 0u);
    CHECK((out.status & ALVAP_STATUS_SATURATED) == 0u);
}

static void test_smc_switching_term_is_rho_outside_boundary_layer(void)
{
    alvap_smc_params_t p = const_params();
    alvap_smc_t c;
    alvap_output_t out;
    p.delta_limit = 1.0f;
    CHECK_EQ_INT(alvap_smc_init(&c, &p), ALVAP_OK);
    const alvap_input_t in = input(0.0f, 0.0f, -0.5f, 0.0f, 0.0f, 0.0f);
    CHECK_EQ_INT(alvap_smc_step(&c, &in, &out), ALVAP_OK);
    /* s = -0.5 - 0.005 < -eps: sat = -1 */
    CHECK_NEAR(out.bl_fraction, -1.0, 0.0);
    CHECK_NEAR(out.delta_c, (-0.5 - 0.5) / 10.0, 1e-7);
}

static void test_smc_saturates_and_holds_integrator(void)
{
    alvap_smc_params_t p = const_params();
    alvap_smc_t c;
    alvap_output_t out;
    CHECK_EQ_INT(alvap_smc_init(&c, &p), ALVAP_OK);
    const alvap_input_t in = input(0.0f, 5.0f, 1.0f, 0.0f, 0.0f, 0.0f);
    for (int k = 0; k < 10; k++) {
        CHECK_EQ_INT(alvap_smc_step(&c, &in, &out), ALVAP_OK);
        CHECK_NEAR(out.delta_c, 0.1f, 0.0);
        CHECK((out.status & ALVAP_STATUS_SATURATED) != 0u);
        CHECK((out.status & ALVAP_STATUS_INTEGRATOR_HELD) != 0u);
        CHECK_NEAR(out.integrator, 0.0, 0.0);
    }
    CHECK_EQ_INT(out.sat_count, 10);
}

static void test_smc_nan_input_holds_last_command(void)
{
    alvap_smc_params_t p = const_params();
    alvap_smc_t c;
    alvap_output_t out;
    CHECK_EQ_INT(alvap_smc_init(&c, &p), ALVAP_OK);
    alvap_input_t in = input(0.02f, 0.0f, 0.01f, 0.0f, 0.0f, 0.0f);
    CHECK_EQ_INT(alvap_smc_step(&c, &in, &out), ALVAP_OK);
    const float held = out.delta_c;
    const float integ = out.integrator;
    in.q = NAN;
    CHECK_EQ_INT(alvap_smc_step(&c, &in, &out), ALVAP_OK);
    CHECK_NEAR(out.delta_c, held, 0.0);
    CHECK_NEAR(out.integrator, integ, 0.0);
    CHECK((out.status & ALVAP_STATUS_INPUT_REJECTED) != 0u);
    in.q = 0.0f;
    in.v_z = INFINITY;
    CHECK_EQ_INT(alvap_smc_step(&c, &in, &out), ALVAP_OK);
    CHECK_NEAR(out.delta_c, held, 0.0);
    CHECK_EQ_INT(out.reject_count, 2);
}

static void test_smc_init_rejects_bad_parameters(void)
{
    alvap_smc_t c;
    alvap_smc_params_t p = const_params();
    p.eps = 0.0f;
    CHECK_EQ_INT(alvap_smc_init(&c, &p), ALVAP_ERR_PARAM);
    p = const_params();
    p.rho = -1.0f;
    CHECK_EQ_INT(alvap_smc_init(&c, &p), ALVAP_ERR_PARAM);
    p = const_params();
    p.period_s = 0.0f;
    CHECK_EQ_INT(alvap_smc_init(&c, &p), ALVAP_ERR_PERIOD);
    p = const_params();
    p.m_delta[1] = -1.0f;
    CHECK_EQ_INT(alvap_smc_init(&c, &p), ALVAP_ERR_CONTROL_SIGN);
    p = const_params();
    p.t_s[1] = 0.0f;
    CHECK_EQ_INT(alvap_smc_init(&c, &p), ALVAP_ERR_TABLE_ORDER);
    p = const_params();
    p.n_points = ALVAP_TABLE_MAX + 1u;
    CHECK_EQ_INT(alvap_smc_init(&c, &p), ALVAP_ERR_TABLE_SIZE);
    CHECK_EQ_INT(alvap_smc_init(NULL, &p), ALVAP_ERR_NULL);
    alvap_smc_t fresh;
    alvap_output_t out;
    alvap_input_t in = input(0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f);
    memset(&fresh, 0, sizeof fresh);
    CHECK_EQ_INT(alvap_smc_step(&fresh, &in, &out), ALVAP_ERR_NOT_INIT);
}

static void test_smc_two_instances_are_independent(void)
{
    alvap_smc_params_t p = const_params();
    alvap_smc_t a;
    alvap_smc_t b;
    alvap_output_t oa;
    alvap_output_t ob;
    CHECK_EQ_INT(alvap_smc_init(&a, &p), ALVAP_OK);
    CHECK_EQ_INT(alvap_smc_init(&b, &p), ALVAP_OK);
    const alvap_input_t in1 = input(0.02f, 0.0f, 0.01f, 0.0f, 0.0f, 0.0f);
    const alvap_input_t in0 = input(0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f);
    for (int k = 0; k < 5; k++) {
        CHECK_EQ_INT(alvap_smc_step(&a, &in1, &oa), ALVAP_OK);
    }
    CHECK_EQ_INT(alvap_smc_step(&b, &in0, &ob), ALVAP_OK);
    CHECK_NEAR(ob.delta_c, 0.0, 0.0);
    CHECK_NEAR(ob.integrator, 0.0, 0.0);
    CHECK(oa.integrator > 0.0f);
}

int main(void)
{
    test_smc_step_matches_eq21_inside_boundary_layer();
    test_smc_switching_term_is_rho_outside_boundary_layer();
    test_smc_saturates_and_holds_integrator();
    test_smc_nan_input_holds_last_command();
    test_smc_init_rejects_bad_parameters();
    test_smc_two_instances_are_independent();
    return TEST_SUMMARY();
}
