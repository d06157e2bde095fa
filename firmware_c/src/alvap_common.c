/* alvap_common.c - ABI size queries and version. */
#include "alvap/alvap_common.h"
#include "alvap/alvap_fixed.h"
#include "alvap/alvap_gs.h"
#include "alvap/alvap_smc.h"

uint32_t alvap_sizeof(uint32_t id)
{
    uint32_t size = 0u;
    switch (id) {
    case ALVAP_ID_INPUT:
        size = (uint32_t)sizeof(alvap_input_t);
        break;
    case ALVAP_ID_OUTPUT:
        size = (uint32_t)sizeof(alvap_output_t);
        break;
    case ALVAP_ID_SMC_PARAMS:
        size = (uint32_t)sizeof(alvap_smc_params_t);
        break;
    case ALVAP_ID_SMC:
        size = (uint32_t)sizeof(alvap_smc_t);
        break;
    case ALVAP_ID_GS_PARAMS:
        size = (uint32_t)sizeof(alvap_gs_params_t);
        break;
    case ALVAP_ID_GS:
        size = (uint32_t)sizeof(alvap_gs_t);
        break;
    default:
        /* ids 16.. belong to the fixed-point module */
        size = (id >= 16u) ? alvap_fixed_sizeof(id) : 0u;
        break;
    }
    return size;
}

uint32_t alvap_version(void)
{
    return ALVAP_VERSION;
}
