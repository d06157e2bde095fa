/* Unit tests of the schedule-table checks and interpolation. */
#include "alvap/alvap_table.h"
#include "alvap_test.h"

static void test_interpolation_is_linear_and_held_outside(void)
{
    const float t[3] = {0.0f, 10.0f, 30.0f};
    const float v[3] = {1.0f, 3.0f, -1.0f};
    alvap_table_pos_t pos = alvap_table_locate(t, 3u, 5.0f);
    CHECK_EQ_INT(pos.i, 0);
    CHECK_NEAR(alvap_table_value(v, pos), 2.0, 1e-6);
    pos = alvap_table_locate(t, 3u, 25.0f);
    CHECK_EQ_INT(pos.i, 1);
    CHECK_NEAR(alvap_table_value(v, pos), 0.0, 1e-6);
    pos = alvap_table_locate(t, 3u, 10.0f);
    CHECK_NEAR(alvap_table_value(v, pos), 3.0, 1e-6);
    CHECK_EQ_INT(pos.clamped, 0);
    pos = alvap_table_locate(t, 3u, -4.0f);
    CHECK_NEAR(alvap_table_value(v, pos), 1.0, 0.0);
    CHECK_EQ_INT(pos.clamped, 1);
    pos = alvap_table_locate(t, 3u, 99.0f);
    CHECK_NEAR(alvap_table_value(v, pos), -1.0, 0.0);
    CHECK_EQ_INT(pos.clamped, 1);
}

static void test_every_segment_of_a_full_table_is_found(void)
{
    float t[ALVAP_TABLE_MAX];
    for (uint32_t k = 0u; k < ALVAP_TABLE_MAX; k++) {
        t[k] = (float)k * 2.0f;
    }
    for (uint32_t k = 0u; k + 1u < ALVAP_TABLE_MAX; k++) {
        const alvap_table_pos_t pos =
            alvap_table_locate(t, ALVAP_TABLE_MAX, (float)k * 2.0f + 0.5f);
        CHECK_EQ_INT(pos.i, k);
        CHECK_NEAR(pos.frac, 0.25, 1e-6);
    }
}

static void test_bad_tables_are_rejected(void)
{
    const float unsorted[3] = {0.0f, 2.0f, 1.0f};
    const float repeated[3] = {0.0f, 1.0f, 1.0f};
    const float with_nan[3] = {0.0f, NAN, 2.0f};
    const float crossing[3] = {1.0f, 0.5f, -0.5f};
    const float zero[3] = {1.0f, 0.0f, 2.0f};
    const float negative[3] = {-1.0f, -2.0f, -0.5f};
    CHECK_EQ_INT(alvap_table_check_time(unsorted, 3u), ALVAP_ERR_TABLE_ORDER);
    CHECK_EQ_INT(alvap_table_check_time(repeated, 3u), ALVAP_ERR_TABLE_ORDER);
    CHECK_EQ_INT(alvap_table_check_time(with_nan, 3u), ALVAP_ERR_TABLE_VALUE);
    CHECK_EQ_INT(alvap_table_check_time(unsorted, 1u), ALVAP_ERR_TABLE_SIZE);
    CHECK_EQ_INT(alvap_table_check_time(unsorted, ALVAP_TABLE_MAX + 1u),
                 ALVAP_ERR_TABLE_SIZE);
    CHECK_EQ_INT(alvap_table_check_values(crossing, 3u, 1u),
                 ALVAP_ERR_CONTROL_SIGN);
    CHECK_EQ_INT(alvap_table_check_values(zero, 3u, 1u), ALVAP_ERR_CONTROL_SIGN);
    CHECK_EQ_INT(alvap_table_check_values(crossing, 3u, 0u), ALVAP_OK);
    CHECK_EQ_INT(alvap_table_check_values(negative, 3u, 1u), ALVAP_OK);
    CHECK_EQ_INT(alvap_table_check_values(with_nan, 3u, 0u),
                 ALVAP_ERR_TABLE_VALUE);
}

int main(void)
{
    test_interpolation_is_linear_and_held_outside();
    test_every_segment_of_a_full_table_is_found();
    test_bad_tables_are_rejected();
    return TEST_SUMMARY();
}
