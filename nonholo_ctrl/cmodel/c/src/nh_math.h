/* Numerics shared by the models, written to reproduce numpy's float64 results operation by operation
 * (nonholo_ctrl/geometry.py): np.mod, np.sinc, the bounded b1 and b2 a of Lemma 3.2. Header-only, static. */
#ifndef NH_MATH_H
#define NH_MATH_H

#include <math.h>

#define NH_PI 3.141592653589793
#define NH_TWO_PI (2.0 * NH_PI)

/* np.mod(a, b): the remainder with the sign of b (numpy's npy_divmod). */
static inline double nh_mod(double a, double b) {
    double r = fmod(a, b);
    if (r != 0.0) {
        if ((b < 0.0) != (r < 0.0)) r += b;
    } else {
        r = copysign(0.0, b);
    }
    return r;
}

/* wrap_angle: the alpha = e - 2 pi n(e) of (3.12), in [-pi, pi). */
static inline double nh_wrap(double angle) {
    double w = nh_mod(angle + NH_PI, NH_TWO_PI) - NH_PI;
    return w >= NH_PI ? w - NH_TWO_PI : w;
}

/* sinc(z) = sin(z)/z as np.sinc(z / pi) evaluates it (the unnormalised sinc of (3.11)). */
static inline double nh_sinc(double z) {
    double x = z / NH_PI;
    double y = NH_PI * (x == 0.0 ? 1.0e-20 : x);
    return sin(y) / y;
}

/* sgn(x, y) of (3.9): +1 for x > 0 or (x = 0, y < 0), -1 otherwise. */
static inline double nh_sgn(double x, double y) { return (x > 0.0 || (x == 0.0 && y < 0.0)) ? 1.0 : -1.0; }

/* B of (3.21) as a function of h = theta_d / 2, with the series near h = 0 (|B| <= pi/2, Lemma 3.2). */
static inline double nh_big_b(double h) {
    double h2 = h * h, hs, sh;
    if (fabs(h) < 0.1)
        return -h * (2.0 / 3.0 +
                     h2 * (4.0 / 45.0 + h2 * (4.0 / 315.0 + h2 * (8.0 / 4725.0 + h2 * (4.0 / 18711.0)))));
    hs = h;
    sh = sin(hs);
    return (sh * cos(hs) - hs) / (sh * sh);
}

/* The terms of (3.8)-(3.12) in the frame of a goal (4.2): q_e, h = theta_d/2, a, r, sinc h, theta_d, alpha. */
typedef struct {
    double xe, ye, the, h, a, r, sinc_h, theta_d, alpha;
} GoalTerms;

static inline GoalTerms nh_goal_terms(double x, double y, double theta, double gx, double gy, double gth) {
    GoalTerms g;
    double dx = x - gx, dy = y - gy, c = cos(gth), s = sin(gth), sg;
    g.xe = c * dx + s * dy;
    g.ye = -s * dx + c * dy;
    g.the = theta - gth;
    sg = nh_sgn(g.xe, g.ye);
    g.r = hypot(g.xe, g.ye);
    g.h = g.r == 0.0 ? 0.0 : atan2(g.ye * sg, fabs(g.xe));
    g.sinc_h = nh_sinc(g.h);
    g.a = sg * g.r / g.sinc_h;
    g.theta_d = nh_wrap(2.0 * g.h);
    g.alpha = nh_wrap(g.the - g.theta_d);
    return g;
}

/* b1 = cos(alpha) + B sin(alpha) of (3.18)/(3.20). */
static inline double nh_b1(double alpha, double h) { return cos(alpha) + nh_big_b(h) * sin(alpha); }

/* b2 a = 2 sin(h - theta) / sinc(h), the bounded form of (3.19) times (3.11) (Lemma 3.2, 4). */
static inline double nh_b2a(double the, double h, double sinc_h) { return 2.0 * sin(h - the) / sinc_h; }

/* b2 of (3.19) as 2 sgn sin(h - theta) / ||(x, y)||, 0 at the origin. */
static inline double nh_b2(const GoalTerms *g) {
    if (g->r == 0.0) return 0.0;
    return 2.0 * nh_sgn(g->xe, g->ye) * sin(g->h - g->the) / g->r;
}

/* min(1, bound / |value|) without dividing by small numbers (laws/bounds.py shrink). */
static inline double nh_shrink(double value, double bound) { return fabs(value) > bound ? bound / fabs(value) : 1.0; }

/* laws/bounds.py bound_commands: (v, omega) scaled by one factor <= 1 (the curvature kept) to meet the bounds, then
 * clipped to them; a bound may be INFINITY. */
static inline void nh_bound_commands(double *v, double *omega, double max_speed, double max_turn_rate) {
    double scale = fmin(nh_shrink(*v, max_speed), nh_shrink(*omega, max_turn_rate));
    *v = fmin(fmax(*v * scale, -max_speed), max_speed);
    *omega = fmin(fmax(*omega * scale, -max_turn_rate), max_turn_rate);
}

#endif
