/* Host-only allocation helpers so ctypes never needs to know sizeof(bc_core_t). */
#include <stdlib.h>

#include "board_core.h"

bc_core_t *bc_create(void)
{
    bc_core_t *c = (bc_core_t *)malloc(sizeof *c);
    if (c) bc_init(c);
    return c;
}

void bc_destroy(bc_core_t *c)
{
    free(c);
}

size_t bc_sizeof(void)
{
    return sizeof(bc_core_t);
}

size_t bc_inputs_sizeof(void)
{
    return sizeof(bc_inputs_t);
}
