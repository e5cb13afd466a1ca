/* The terminal mode of the circle law and the path follower (laws/circle.py terminal_mode). ENTER_FRACTION and
 * EXIT_SLACK are the Python constants, written into config.h from the laws' descriptions. Header-only. */
#ifndef NH_TERMINAL_H
#define NH_TERMINAL_H

#include "nh_math.h"

/* The terminal mode (laws/circle.py terminal_mode) after the sample (t, r): entered for r < ENTER_FRACTION tol,
 * left once r has stayed beyond tol for exit_time; t_inside is the last sample time with r <= tol. Writes the new (flag, t_inside). */
static inline void nh_terminal_mode(double flag, double t_inside, double t, double r, double tol, double exit_time,
                                    double *flag_out, double *t_inside_out) {
    int on = flag > 0.5, within = r <= tol;
    int entered = !on && r < ENTER_FRACTION * tol;
    int stays = on && (within || t - t_inside < exit_time - EXIT_SLACK);
    *flag_out = (entered || stays) ? 1.0 : 0.0;
    *t_inside_out = (within || entered) ? t : t_inside;
}

#endif
