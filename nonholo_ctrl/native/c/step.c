/* One measured sample of a law's FMU model C, the plant outside the process (the MAVLink bridge's vehicle): the
 * measurement y given, the outputs at t (the law applies the switch the sample triggers), then the controller
 * state's update over [t, t + h): ClosedLoop.step_measured of nonholo_ctrl/loop.py on one state, in C.
 *
 * kernel.h (written by nonholo_ctrl.native.step) gives N_MEAS, N_CMD, N_XC, LAW_NV and the value-reference tables
 * LAW_INPUT_VR (measurements), LAW_OUTPUT_VR (commands) and LAW_XC_VR (the law's locals: the controller state).
 * The law is unit.c compiled with NH_UNIT=law; nothing of a plant is linked. */
#include <stddef.h>

#include "kernel.h"
#include "units.h"

NH_EXPORT size_t nh_step_size(void) { return law_size(); }

/* A fresh law instance in inst (nh_step_size() bytes) from the variable vector v0 (LAW_NV values by value
 * reference) and the controller state xc0 (N_XC). Returns 0, or 1 when the model refuses its parameters. */
NH_EXPORT int nh_step_init(unsigned char *inst, const double *v0, const double *xc0) {
    double *lv;
    int k;
    if (law_init(inst, v0) != 0) return 1;
    lv = law_vars(inst);
    for (k = 0; k < N_XC; k++) lv[LAW_XC_VR[k]] = xc0[k];
    return 0;
}

/* The sample at t on the measurement y (N_MEAS): the commands into u (N_CMD), then the controller state advanced
 * over [t, t + h). Returns 0, 1 when the outputs failed (u untouched), 2 when the state update failed. */
NH_EXPORT int nh_step(unsigned char *inst, double t, double h, const double *y, double *u) {
    double *lv = law_vars(inst);
    int k;
    for (k = 0; k < N_MEAS; k++) lv[LAW_INPUT_VR[k]] = y[k];
    if (law_outputs(inst, t) >= 3) return 1;
    for (k = 0; k < N_CMD; k++) u[k] = lv[LAW_OUTPUT_VR[k]];
    return law_step(inst, t, h) >= 3 ? 2 : 0;
}

/* The controller state (N_XC) into xc. */
NH_EXPORT void nh_step_state(unsigned char *inst, double *xc) {
    const double *lv = law_vars(inst);
    int k;
    for (k = 0; k < N_XC; k++) xc[k] = lv[LAW_XC_VR[k]];
}
