/* What a native kernel's C (host.c, bare.c, step.c) calls of its model units (unit.c compiled with NH_UNIT=law
 * and NH_UNIT=plant; step.c links the law only), on instances it owns as opaque memory. */
#ifndef NH_UNITS_H
#define NH_UNITS_H

#include <stddef.h>

size_t law_size(void);
int law_init(void *inst, const double *v0);
double *law_vars(void *inst);
int law_outputs(void *inst, double t);
int law_step(void *inst, double t, double h);
size_t plant_size(void);
int plant_init(void *inst, const double *v0);
double *plant_vars(void *inst);
int plant_outputs(void *inst, double t);
int plant_step(void *inst, double t, double h);

#define NH_EXPORT __attribute__((visibility("default")))

#endif
