/* test_fixed_replay.c - host driver for the bit-exactness checks: reads a
 * controller's integer parameters and a sequence of integer inputs from a
 * text file, runs the fixed-point controller and prints every output field.
 * Built by tests/test_fixed_toolchain.py with several compilers and
 * optimisation levels; their outputs must be identical.
 *
 * Input (whitespace-separated integers):
 *   S period k1 k2 rho eps inv_eps delta_limit n  {t inv_dt m_vz m_q m_delta} x n
 *   G period tc delta_limit n                     {t inv_dt kc} x n
 *   then N and N lines: t q_c qdot_c theta_c q theta v_z invalid
 * Output: one line per step: delta_c s e bl_fraction integrator status
 *   sat_count reject_count arith_count clip_count
 * Usage: test_fixed_replay FILE. Exit 0, or 2 on a bad file, 3 on init error.
 */
#include <stdio.h>
#include <string.h>

#include "alvap/alvap_gs_q.h"
#include "alvap/alvap_smc_q.h"

static int rd(FILE *f, long *v)
{
    return (fscanf(f, "%ld", v) == 1) ? 1 : 0;
}

static int rd32(FILE *f, int32_t *v)
{
    long x = 0;
    int ok = rd(f, &x);
    *v = (int32_t)x;
    return ok;
}

int main(int argc, char **argv)
{
    FILE *f = NULL;
    char kind[4] = {0};
    static alvap_smc_q_t smc;
    static alvap_gs_q_t gs;
    long n = 0;
    long steps = 0;
    int ok = 1;
    int32_t rc = 0;
    if (argc != 2) {
        fprintf(stderr, "usage: %s FILE\n", argv[0]);
        return 2;
    }
    f = fopen(argv[1], "r");
    if ((f == NULL) || (fscanf(f, "%3s", kind) != 1)) {
        fprintf(stderr, "%s: cannot read\n", argv[1]);
        return 2;
    }
    if (strcmp(kind, "S") == 0) {
        alvap_smc_q_params_t p;
        memset(&p, 0, sizeof p);
        ok = rd32(f, &p.period) && rd32(f, &p.k1) && rd32(f, &p.k2) && rd32(f, &p.rho) &&
             rd32(f, &p.eps) && rd32(f, &p.inv_eps) && rd32(f, &p.delta_limit) && rd(f, &n);
        ok = ok && (n >= 2) && (n <= (long)ALVAP_TABLE_MAX);
        for (long k = 0; ok && (k < n); k++) {
            ok = rd32(f, &p.t_s[k]) && rd32(f, &p.inv_dt[k]) && rd32(f, &p.m_vz[k]) &&
                 rd32(f, &p.m_q[k]) && rd32(f, &p.m_delta[k]);
        }
        p.n_points = (uint32_t)n;
        rc = ok ? alvap_smc_q_init(&smc, &p) : 0;
    } else if (strcmp(kind, "G") == 0) {
        alvap_gs_q_params_t p;
        memset(&p, 0, sizeof p);
        ok = rd32(f, &p.period) && rd32(f, &p.tc) && rd32(f, &p.delta_limit) && rd(f, &n);
        ok = ok && (n >= 2) && (n <= (long)ALVAP_TABLE_MAX);
        for (long k = 0; ok && (k < n); k++) {
            ok = rd32(f, &p.t_s[k]) && rd32(f, &p.inv_dt[k]) && rd32(f, &p.kc[k]);
        }
        p.n_points = (uint32_t)n;
        rc = ok ? alvap_gs_q_init(&gs, &p) : 0;
    } else {
        ok = 0;
    }
    ok = ok && rd(f, &steps);
    if (!ok) {
        fprintf(stderr, "%s: malformed parameters\n", argv[1]);
        fclose(f);
        return 2;
    }
    if (rc != 0) {
        fprintf(stderr, "%s: init failed with %ld\n", argv[1], (long)rc);
        fclose(f);
        return 3;
    }
    for (long k = 0; k < steps; k++) {
        alvap_input_q_t in;
        alvap_output_q_t o;
        long inv = 0;
        if (!(rd32(f, &in.t_s) && rd32(f, &in.q_c) && rd32(f, &in.qdot_c) &&
              rd32(f, &in.theta_c) && rd32(f, &in.q) && rd32(f, &in.theta) &&
              rd32(f, &in.v_z) && rd(f, &inv))) {
            fprintf(stderr, "%s: malformed input line %ld\n", argv[1], k + 1);
            fclose(f);
            return 2;
        }
        in.invalid = (uint32_t)inv;
        rc = (kind[0] == 'S') ? alvap_smc_q_step(&smc, &in, &o) : alvap_gs_q_step(&gs, &in, &o);
        if (rc != 0) {
            fclose(f);
            return 3;
        }
        printf("%ld %ld %ld %ld %ld %lu %lu %lu %lu %lu\n", (long)o.delta_c, (long)o.s,
               (long)o.e, (long)o.bl_fraction, (long)o.integrator, (unsigned long)o.status,
               (unsigned long)o.sat_count, (unsigned long)o.reject_count,
               (unsigned long)o.arith_count, (unsigned long)o.clip_count);
    }
    fclose(f);
    return 0;
}
