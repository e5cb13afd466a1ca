/* The floor of any host around a (law, plant) pair, for `nonholo-ctrl bench kernels`: the same two model units
 * as the kernel's host (host.c) in a bare loop over the batch, member by member -- measurement -> law outputs ->
 * law step -> command -> plant step -- with no noise, no recording, no status checks. */
#include "kernel.h"
#include "units.h"

/* n_steps steps of dt (the last of length `last`) from t0 of the batch set up by nh_init. */
NH_EXPORT void nh_bare(long long batch, long long n_steps, double t0, double dt, double last,
                       unsigned char *law_buf, unsigned char *plant_buf) {
    size_t ls = law_size(), ps = plant_size();
    long long j, i;
    int k;
    for (j = 0; j < batch; j++) {
        void *law = law_buf + (size_t)j * ls, *plant = plant_buf + (size_t)j * ps;
        double *lv = law_vars(law), *pv = plant_vars(plant);
        for (i = 0; i < n_steps; i++) {
            double t = t0 + (double)i * dt, h = i == n_steps - 1 ? last : dt;
            for (k = 0; k < N_MEAS; k++) lv[LAW_INPUT_VR[k]] = pv[PLANT_OUTPUT_VR[k]];
            law_outputs(law, t);
            law_step(law, t, h);
            for (k = 0; k < N_CMD; k++) pv[PLANT_INPUT_VR[k]] = lv[LAW_OUTPUT_VR[k]];
            plant_step(plant, t, h);
        }
    }
}

/* The plant states of the batch (batch, N_STATE) into q. */
NH_EXPORT void nh_states(long long batch, unsigned char *plant_buf, double *q) {
    size_t ps = plant_size();
    long long j;
    int k;
    for (j = 0; j < batch; j++) {
        const double *pv = plant_vars(plant_buf + (size_t)j * ps);
        for (k = 0; k < N_STATE; k++) q[j * N_STATE + k] = pv[PLANT_STATE_VR[k]];
    }
}
