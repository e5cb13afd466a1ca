/* The closed-loop entry point of a native kernel: measure -> (noise) -> law -> hold -> plant step, recorded every
 * record_every samples, over a batch of starts (the schedule of nonholo_ctrl/loop.py, sample for sample).
 *
 * kernel.h (written per kernel by nonholo_ctrl.native) gives the sizes and the value-reference tables that connect
 * the two units: plant state -> plant variables, plant outputs -> law inputs (the measurements), law outputs ->
 * plant inputs (the commands), law locals = the controller state xc. */
#include <stddef.h>
#include <string.h>

#include "kernel.h"
#include "units.h"

NH_EXPORT size_t nh_law_size(void) { return law_size(); }
NH_EXPORT size_t nh_plant_size(void) { return plant_size(); }
NH_EXPORT int nh_layout(int *out) {
    out[0] = N_STATE, out[1] = N_MEAS, out[2] = N_CMD, out[3] = N_XC, out[4] = LAW_NV, out[5] = PLANT_NV;
    return 6;
}

/* Set up member j's instances from the variable vectors, its start q0 (N_STATE) and controller state xc0 (N_XC).
 * Returns 0, or 1 (law) / 2 (plant) when the model refuses its parameters. */
NH_EXPORT int nh_init(long long batch, const double *law_v0, const double *plant_v0, const double *q0,
                      const double *xc0, unsigned char *law_buf, unsigned char *plant_buf) {
    size_t ls = law_size(), ps = plant_size();
    long long j;
    int k;
    for (j = 0; j < batch; j++) {
        void *law = law_buf + (size_t)j * ls, *plant = plant_buf + (size_t)j * ps;
        double *lv, *pv;
        if (law_init(law, law_v0) != 0) return 1;
        if (plant_init(plant, plant_v0) != 0) return 2;
        lv = law_vars(law), pv = plant_vars(plant);
        for (k = 0; k < N_STATE; k++) pv[PLANT_STATE_VR[k]] = q0[j * N_STATE + k];
        for (k = 0; k < N_XC; k++) lv[LAW_XC_VR[k]] = xc0[j * N_XC + k];
    }
    return 0;
}

/* Samples i0 <= i < i1 of n_steps + 1 (steps of dt, the last of length `last`), member by member.
 * noise: NULL, or (i1 - i0, batch, N_MEAS) standard normal draws scaled by sigma (N_MEAS).
 * Records sample i at row i / record_every when record_every divides i, and the last sample at row n_rec - 1:
 * states (n_rec, batch, N_STATE), inputs (n_rec, batch, N_CMD), meas (n_rec, batch, N_MEAS), cstates
 * (n_rec, batch, N_XC). Returns 0, or -(1 + member) * 4 - code on a model error (code 1: law outputs,
 * 2: law step, 3: plant step) with *failed_sample set. */
NH_EXPORT long long nh_run(long long batch, long long i0, long long i1, long long n_steps, double t0, double dt,
                           double last, long long record_every, long long n_rec, const double *sigma,
                           const double *noise, unsigned char *law_buf, unsigned char *plant_buf, double *states,
                           double *inputs, double *meas, double *cstates, long long *failed_sample) {
    size_t ls = law_size(), ps = plant_size();
    double offset_last = 0.0 + (last - dt); /* loop.py: the shortfall of the shortened last step */
    long long j, i;
    int k;
    for (j = 0; j < batch; j++) {
        void *law = law_buf + (size_t)j * ls, *plant = plant_buf + (size_t)j * ps;
        double *lv = law_vars(law), *pv = plant_vars(plant);
        long long next = (i0 + record_every - 1) / record_every * record_every; /* the next recorded sample */
        for (i = i0; i < i1; i++) {
            double t = t0 + (double)i * dt + (i == n_steps ? offset_last : 0.0);
            double h = i == n_steps - 1 ? last : dt;
            long long row = i == next ? (next += record_every) / record_every - 1 : (i == n_steps ? n_rec - 1 : -1);
            for (k = 0; k < N_MEAS; k++) {
                double y = pv[PLANT_OUTPUT_VR[k]];
                if (noise != NULL) y = y + sigma[k] * noise[((i - i0) * batch + j) * N_MEAS + k];
                lv[LAW_INPUT_VR[k]] = y;
            }
            if (law_outputs(law, t) >= 3) {
                *failed_sample = i;
                return -(1 + j) * 4 - 1;
            }
            if (row >= 0) {
                size_t r = (size_t)(row * batch + j);
                for (k = 0; k < N_STATE; k++) states[r * N_STATE + k] = pv[PLANT_STATE_VR[k]];
                for (k = 0; k < N_CMD; k++) inputs[r * N_CMD + k] = lv[LAW_OUTPUT_VR[k]];
                for (k = 0; k < N_MEAS; k++) meas[r * N_MEAS + k] = lv[LAW_INPUT_VR[k]];
                for (k = 0; k < N_XC; k++) cstates[r * N_XC + k] = lv[LAW_XC_VR[k]];
            }
            if (i >= n_steps) break;
            if (law_step(law, t, h) >= 3) {
                *failed_sample = i;
                return -(1 + j) * 4 - 2;
            }
            for (k = 0; k < N_CMD; k++) pv[PLANT_INPUT_VR[k]] = lv[LAW_OUTPUT_VR[k]];
            if (plant_step(plant, t, h) >= 3) {
                *failed_sample = i;
                return -(1 + j) * 4 - 3;
            }
        }
    }
    return 0;
}
