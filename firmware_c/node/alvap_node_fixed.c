/* alvap_node_fixed.c - fixed-point bridge of the node (see the header). */
#include "alvap_node_fixed.h"

#include <stdio.h>
#include <string.h>

#if defined(ALVAP_NODE_HAVE_FIXED)
#error "fixed-point bridge not written yet"
#else
int32_t alvap_node_fixed_init(alvap_node_fixed_t *fx, const alvap_paramfile_t *pf,
                              char *why, size_t why_len)
{
    (void)pf;
    memset(fx, 0, sizeof *fx);
    (void)snprintf(why, why_len, "fixed-point arithmetic is not built into this node");
    return ALVAP_ERR_PARAM;
}

int32_t alvap_node_fixed_step(alvap_node_fixed_t *fx, const alvap_input_t *in,
                              alvap_output_t *out)
{
    (void)fx;
    (void)in;
    (void)out;
    return ALVAP_ERR_NOT_INIT;
}
#endif
