/*
 * ModalBeam: the clamped-free cantilever as M modal oscillators (eq. (6)) with
 * a delta-kick input, model code only (the FMI glue is native_glue.c under
 * fmi2_glue.c or fmi3_glue.c, the contract model.h). M, the roots Omega_i (bit-exact hex floats), the profile
 * points and the value references come from the generated config.h.
 *
 * Per doStep of size h (docs/design.md §3): the impulse J kicks every modal
 * velocity by psi_i(xi_a) J (energy gain exact), then the exact damped free
 * motion over h follows, as a 2x2 propagator per mode with the dissipated
 * energy as a quadratic form of the state at the start of the step
 * (pdo_fmu.core.oscillator.dissipation_form); both are cached for the last h.
 * Each mode has its own damping gamma_i. With pulse_duration d > 0 (docs/model.md §10.1) the
 * impulse starts a constant force J/d instead (modal force psi_i(xi_a) J/d) acting for
 * the time d: each step integrates its forced segment exactly (the free motion of
 * x - f/Omega_i^4 shifted back, pdo_fmu.core.oscillator.forced_response_coefficients;
 * work f dx, dissipation the quadratic form of the shifted state), then moves freely
 * over the rest; an impulse while a pulse still acts is refused.
 * Units: dimensionless time and deflection of eq. (3), docs/design.md §1.
 * The arithmetic is that of pdo_fmu.core.beam term by term, so results agree
 * with the pythonfmu build to rounding (tests/fmi/test_native.py); exp, expm1, sin and
 * cos are pdo_math.c's, not the platform's libm, and nothing is fused (pdo_math.h),
 * so every platform computes the same bits (docs/platforms.md).
 * Thermal noise (kT > 0, docs/model.md §11.2, §11.4): after the motion of step m (1-based, the
 * state's step count) each mode adds the exact increment of that step,
 * (dx, dxdot) = (l11 n1, l21 n1 + l22 n2), L the Cholesky factor of the step's covariance
 * (pdo_fmu.core.noise.thermal_covariance, the same formulas) and (n1, n2) the pair of counter
 * m of stream 256 + i under `seed` (noise.h): at steps of Ts the map's draws of sample m.
 */
#include <stdio.h>

#include "pdo_math.h" /* first: no fused multiply-add in this file */
#include "model.h"
#include "noise.h"

struct ModelData {
    double gamma[N_MODES];                            /* damping gamma_i per mode */
    double duration;                                  /* pulse_duration d (0: kick) */
    double pulse_force, pulse_left;                   /* J/d of the active pulse, time left */
    double impulse;                                   /* input J */
    double x[N_MODES], xdot[N_MODES];                 /* modal state */
    double e_inj, e_dis;
    double omega0[N_MODES], wd[N_MODES];              /* Omega_i^2, damped angular frequency */
    double psi_s[N_MODES], psi_a[N_MODES], psi_tip[N_MODES];
    double psi_u[N_PROFILE][N_MODES];
    double h_cached;                                  /* h of phi and q, -1 = none */
    double phi[N_MODES][4], q[N_MODES][3];
    double kT;                                        /* thermal energy (0: no noise) */
    int thermal;                                      /* kT > 0 and some gamma_i > 0 */
    uint64_t key[N_MODES];                            /* stream 256 + i under the seed */
    double steps;                                     /* successful steps (the counter) */
    double h_thermal;                                 /* h of lf, -1 = none */
    double lf[N_MODES][3];                            /* l11, l21, l22 per mode over h */
};

const size_t MODEL_DATA_SIZE = sizeof(ModelData);

/* psi_i(xi), the stable closed form of pdo_fmu.core.modes (eq. (4)-(5)) */
static void mode_shapes(double xi, double *psi) {
    for (int i = 0; i < N_MODES; i++) {
        double w = OMEGA[i], e1 = pdo_exp(-w);
        double d = 1.0 - e1 * e1 + 2.0 * e1 * pdo_sin(w);
        double nu = (1.0 + e1 * e1 + 2.0 * e1 * pdo_cos(w)) / d;
        double kappa = pdo_sin(w) - pdo_cos(w) - e1;
        double t = w * xi;
        psi[i] = pdo_exp(-t) - pdo_cos(t) + nu * pdo_sin(t)
                 + kappa * (pdo_exp(w * (xi - 1.0)) - pdo_exp(-w * (xi + 1.0))) / d;
    }
}

/* the 2x2 propagator phi and the dissipation form q over h, for every mode */
static void coefficients_at(const ModelData *m, double h, double phi[N_MODES][4],
                            double q[N_MODES][3]) {
    for (int i = 0; i < N_MODES; i++) {
        double a = 0.5 * m->gamma[i], decay = pdo_exp(-a * h);
        double w0 = m->omega0[i], wd = m->wd[i];
        double cs = decay * pdo_cos(wd * h), sn = decay * pdo_sin(wd * h) / wd;
        phi[i][0] = cs + a * sn;
        phi[i][1] = sn;
        phi[i][2] = -(w0 * w0) * sn;
        phi[i][3] = cs - a * sn;
        /* dissipation form (pdo_fmu.core.oscillator.dissipation_form) */
        double i0 = a > 0.0 ? -pdo_expm1(-2.0 * a * h) / (2.0 * a) : h;
        double em = pdo_expm1(-2.0 * a * h);
        /* growth = em*e^{2i wd h} + 2i sin(wd h) e^{i wd h}; ic_is = growth/(-2a + 2i wd) */
        double gr = em * pdo_cos(2.0 * wd * h) - 2.0 * pdo_sin(wd * h) * pdo_sin(wd * h);
        double gi = em * pdo_sin(2.0 * wd * h) + 2.0 * pdo_sin(wd * h) * pdo_cos(wd * h);
        double cr = -2.0 * a, ci = 2.0 * wd, den = cr * cr + ci * ci;
        double i_c = (gr * cr + gi * ci) / den, i_s = (gi * cr - gr * ci) / den;
        double bx = -w0 * w0 / wd, bv = -a / wd;
        double g = m->gamma[i]; /* the association of today's code (its bits) */
        q[i][0] = g * 0.5 * bx * bx * (i0 - i_c);
        q[i][1] = g * (bx * bv * (i0 - i_c) + bx * i_s);
        q[i][2] = g * (0.5 * (1.0 + bv * bv) * i0 + 0.5 * (1.0 - bv * bv) * i_c + bv * i_s);
    }
}

static void coefficients(ModelData *m, double h) {
    coefficients_at(m, h, m->phi, m->q);
    m->h_cached = h;
}

/* the response to a unit constant force over h from rest: dx = g[0] f, dxdot = g[1] f
 * (pdo_fmu.core.oscillator.forced_response_coefficients) */
static void forced_at(const ModelData *m, double h, double g[N_MODES][2]) {
    for (int i = 0; i < N_MODES; i++) {
        double a = 0.5 * m->gamma[i], decay = pdo_exp(-a * h);
        double w0 = m->omega0[i], wd = m->wd[i];
        double sn = decay * pdo_sin(wd * h) / wd, half = pdo_sin(0.5 * wd * h);
        double one_minus_p11 = -pdo_expm1(-a * h) * pdo_cos(wd * h) + 2.0 * half * half - a * sn;
        g[i][0] = one_minus_p11 / (w0 * w0);
        g[i][1] = sn;
    }
}

/* gamma * integral_0^h s(u)^2 du by the Taylor series of the impulse response s, for
 * omega0 h <= 1 (pdo_fmu.core.noise._integral_s2_series, term by term) */
static double integral_s2_series(double h, double w0, double g) {
    enum { NT = 32 };
    double sig[NT];
    sig[0] = 0.0;
    sig[1] = h;
    double gh = g * h, wh = w0 * h, wh2 = wh * wh;
    for (int k = 0; k < NT - 2; k++)
        sig[k + 2] = -(gh * (k + 1) * sig[k + 1] + wh2 * sig[k]) / ((k + 2) * (k + 1));
    double total = 0.0;
    for (int n = NT - 1; n > 1; n--) { /* smallest terms first */
        double q = 0.0;
        for (int j = 1; j < n; j++) q = q + sig[j] * sig[n - j];
        total = total + q / (n + 1);
    }
    return h * total;
}

/* the Cholesky factor of the thermal increment over h for every mode
 * (pdo_fmu.core.noise.thermal_covariance and thermal_factor, docs/model.md §11.2 (T4)) */
static void thermal_factors(ModelData *m, double h) {
    for (int i = 0; i < N_MODES; i++) {
        double g = m->gamma[i], w0 = m->omega0[i], kt = m->kT, a = 0.5 * g;
        double wd = sqrt((w0 - a) * (w0 + a)), decay = pdo_exp(-a * h);
        double sn = pdo_sin(wd * h), cs = pdo_cos(wd * h), s_h = decay * sn / wd;
        double g_int;
        if (w0 * h <= 1.0) g_int = g * integral_s2_series(h, w0, g);
        else {
            double e2 = decay * decay;
            double num = 4.0 * wd * wd * -pdo_expm1(-g * h) - 2.0 * g * g * e2 * sn * sn
                         - 4.0 * g * wd * e2 * sn * cs;
            g_int = num / (2.0 * wd * wd * (g * g + 4.0 * wd * wd));
        }
        double q_xx = 2.0 * kt * g_int, q_xv = g * kt * s_h * s_h;
        double q_vv = w0 * w0 * q_xx + 2.0 * g * kt * s_h * (decay * cs);
        if (!(q_vv > 0.0)) q_vv = 0.0;
        double l11 = sqrt(q_xx), l21 = l11 > 0.0 ? q_xv / l11 : 0.0;
        double r = q_vv - l21 * l21;
        m->lf[i][0] = l11;
        m->lf[i][1] = l21;
        m->lf[i][2] = sqrt(r > 0.0 ? r : 0.0);
    }
    m->h_thermal = h;
}

/* add the exact thermal increment of a step h with draw counter `counter` to x[], xdot[] */
static void add_thermal(ModelData *m, double h, double counter, double *x, double *xdot) {
    if (h != m->h_thermal) thermal_factors(m, h);
    for (int i = 0; i < N_MODES; i++) {
        double n1, n2;
        pdo_noise_pair(m->key[i], (uint64_t)counter, &n1, &n2);
        x[i] += m->lf[i][0] * n1;
        xdot[i] += m->lf[i][1] * n1 + m->lf[i][2] * n2;
    }
}

static double dot(const double *p, const double *x) {
    double u = 0.0;
    for (int i = 0; i < N_MODES; i++) u += p[i] * x[i];
    return u;
}

void model_build(ModelData *m, const double *par) {
    m->duration = par[P_PULSE_DURATION];
    m->pulse_force = m->pulse_left = 0.0;
    for (int i = 0; i < N_MODES; i++) {
        m->gamma[i] = par[P_GAMMA + i];
        double a = 0.5 * m->gamma[i];
        m->omega0[i] = OMEGA[i] * OMEGA[i];
        m->wd[i] = sqrt((m->omega0[i] - a) * (m->omega0[i] + a));
        m->x[i] = par[P_X0 + i];
        m->xdot[i] = par[P_XDOT0 + i];
    }
    mode_shapes(par[P_XI_S], m->psi_s);
    mode_shapes(par[P_XI_A], m->psi_a);
    mode_shapes(1.0, m->psi_tip);
    for (int k = 0; k < N_PROFILE; k++) mode_shapes(PROFILE_XI[k], m->psi_u[k]);
    m->e_inj = m->e_dis = 0.0;
    m->h_cached = -1.0;
    m->kT = par[P_KT];
    m->thermal = 0;
    for (int i = 0; i < N_MODES; i++) {
        m->key[i] = pdo_noise_key((uint64_t)par[P_SEED], PDO_NOISE_STREAM_THERMAL + i + 1);
        if (m->kT > 0.0 && m->gamma[i] > 0.0) m->thermal = 1;
    }
    m->steps = 0.0;
    m->h_thermal = -1.0;
}

/* E = sum_i (xdot_i^2 + (Omega_i^2 x_i)^2) / 2 of a modal state (the energy output) */
static double energy_of(const ModelData *m, const double *x, const double *xdot) {
    double e = 0.0;
    for (int i = 0; i < N_MODES; i++) {
        double wx = m->omega0[i] * x[i];
        e += 0.5 * (xdot[i] * xdot[i] + wx * wx);
    }
    return e;
}

int model_get_real(const ModelData *m, unsigned vr, double *v) {
    if (vr == VR_IMPULSE) *v = m->impulse;
    else if (vr == VR_Y) *v = dot(m->psi_s, m->x);
    else if (vr == VR_U_TIP) *v = dot(m->psi_tip, m->x);
    else if (vr >= VR_X && vr < VR_X + N_MODES) *v = m->x[vr - VR_X];
    else if (vr >= VR_XDOT && vr < VR_XDOT + N_MODES) *v = m->xdot[vr - VR_XDOT];
    else if (vr >= VR_V && vr < VR_V + N_MODES) {
        /* map velocity of eq. (13) */
        unsigned i = vr - VR_V;
        *v = -(0.5 * m->gamma[i] * m->x[i] + m->xdot[i]) / m->wd[i];
    } else if (vr == VR_ENERGY) *v = energy_of(m, m->x, m->xdot);
    else if (vr == VR_ENERGY_INJECTED) *v = m->e_inj;
    else if (vr == VR_ENERGY_DISSIPATED) *v = m->e_dis;
    else if (vr >= VR_U && vr < VR_U + N_PROFILE) *v = dot(m->psi_u[vr - VR_U], m->x);
    else return -1;
    return 0;
}

int model_get_integer(const ModelData *m, unsigned vr, int *v) {
    (void)m;
    if (vr != VR_N_MODES) return -1;
    *v = N_MODES;
    return 0;
}

int model_set_real(ModelData *m, unsigned vr, double v) {
    if (vr != VR_IMPULSE) return -1;
    m->impulse = v;
    return 0;
}

int model_set_integer(ModelData *m, unsigned vr, int v) {
    (void)m; (void)vr; (void)v;
    return -1;
}

/* Finite energy bounds every output: |xdot_i|, |Omega_i^2 x_i| <= sqrt(2E) < 1.9e154, so y,
 * u_tip, u[k] (|psi| <= 2, M <= 100 terms) and v stay finite. */
int model_check(const ModelData *m, char *why, size_t n) {
    if (m->thermal && pdo_noise_self_test() != 0) { /* noise.h: the map's draws, or refuse */
        snprintf(why, n, "the noise generator of this binary does not reproduce "
                 "pdo_fmu/core/noise.py (pdo_noise_self_test = %d): allowed only binaries "
                 "compiled without fused multiply-add (-ffp-contract=off) and with SSE2 or a "
                 "64-bit target", pdo_noise_self_test());
        return 1;
    }
    double e = energy_of(m, m->x, m->xdot);
    if (isfinite(e) && isfinite(m->e_inj) && isfinite(m->e_dis)) return 0;
    snprintf(why, n, "the modal state has no finite energy (energy = %s, energy_injected = %s, "
             "energy_dissipated = %s): allowed states whose energy is finite "
             "(|xdot_i|, |Omega_i^2 x_i| below 1e154)", PDO_REPR(e), PDO_REPR(m->e_inj),
             PDO_REPR(m->e_dis));
    return 1;
}

/* the kick xdot_i += psi_i(xi_a) J into xdot[], its energy gain (exact) added to *e_inj */
static void kick(const ModelData *m, double *xdot, double *e_inj) {
    if (m->impulse == 0.0) return;
    double gain = 0.0;
    for (int i = 0; i < N_MODES; i++) {
        double dv = m->psi_a[i] * m->impulse;
        gain += dv * xdot[i] + 0.5 * dv * dv;
        xdot[i] += dv;
    }
    *e_inj += gain;
}

static int not_finite(const ModelData *m, const char *what, double h, double e, double e_inj,
                      double e_dis, char *why, size_t n) {
    if (isfinite(e) && isfinite(e_inj) && isfinite(e_dis)) return 0;
    snprintf(why, n, "with impulse = %s%s%s the result would not be finite (energy = %s, "
             "energy_injected = %s, energy_dissipated = %s): allowed a %s whose state stays "
             "finite (|impulse| <= %g, 0 < h <= %g)", PDO_REPR(m->impulse), what,
             h > 0.0 ? PDO_REPR(h) : "", PDO_REPR(e), PDO_REPR(e_inj), PDO_REPR(e_dis),
             h > 0.0 ? "step" : "kick", IMPULSE_MAX, STEP_MAX);
    return 1;
}

/* why an impulse J cannot start a pulse now (d > 0 only): one still acts, or J/d is not
 * finite; 0 if it can (pdo_fmu.core.beam.BeamModel.pulse_problem, the same text) */
static int pulse_problem(const ModelData *m, char *why, size_t n) {
    if (m->impulse == 0.0 || m->duration == 0.0) return 0;
    if (m->pulse_left > 0.0) {
        snprintf(why, n, "impulse = %s is refused: the previous pulse (pulse_duration = %s) "
                 "still acts for %s; allowed impulse = 0 until it has ended (pulses must not "
                 "overlap: pulse_duration shorter than the time between impulses)",
                 PDO_REPR(m->impulse), PDO_REPR(m->duration), PDO_REPR(m->pulse_left));
        return 1;
    }
    if (!isfinite(m->impulse / m->duration)) {
        snprintf(why, n, "impulse = %s with pulse_duration = %s is refused: the force "
                 "impulse/pulse_duration = %s is not finite; allowed a finite force",
                 PDO_REPR(m->impulse), PDO_REPR(m->duration),
                 PDO_REPR(m->impulse / m->duration));
        return 1;
    }
    return 0;
}

/* the pulse the impulse starts (d > 0, J != 0): force J/d for the time d */
static void start_pulse(const ModelData *m, double *force, double *left) {
    *force = m->impulse / m->duration;
    *left = *force != 0.0 ? m->duration : 0.0;
}

/* Plain builds: the kick of the impulse input at the start of every step (d > 0: the start
 * of its pulse), then the exact motion over h. Clocked builds (FMI 3.0): the kick (or the
 * start of the pulse) is the tick's discrete change (model_tick), the step is the motion
 * only. Either way the same operations in the same order, so both give the same bits. */
int model_do_step(ModelData *m, double h, char *why, size_t n) {
    /* computed aside, taken over only when every result is finite */
    double x[N_MODES], xdot[N_MODES], e_inj = m->e_inj;
    double force = m->pulse_force, left = m->pulse_left;
    for (int i = 0; i < N_MODES; i++) xdot[i] = m->xdot[i];
#if !CLOCKED
    if (m->duration == 0.0) kick(m, xdot, &e_inj);
    else if (m->impulse != 0.0) {
        if (pulse_problem(m, why, n)) return 1;
        start_pulse(m, &force, &left);
    }
#endif
    double lost = 0.0;
    if (left == 0.0) {
        if (h != m->h_cached) coefficients(m, h); /* a cache of h only, finite for h <= STEP_MAX */
        for (int i = 0; i < N_MODES; i++) {
            double xi = m->x[i], vi = xdot[i];
            lost += (m->q[i][0] * xi + m->q[i][1] * vi) * xi + m->q[i][2] * vi * vi;
            x[i] = m->phi[i][0] * xi + m->phi[i][1] * vi;
            xdot[i] = m->phi[i][2] * xi + m->phi[i][3] * vi;
        }
    } else {
        /* the forced segment of the active pulse, then the free rest of the step */
        double seg = left < h ? left : h, rest = h - seg, gain = 0.0;
        double phi[N_MODES][4], q[N_MODES][3], g[N_MODES][2];
        coefficients_at(m, seg, phi, q);
        forced_at(m, seg, g);
        for (int i = 0; i < N_MODES; i++) {
            double fi = m->psi_a[i] * force, xi = m->x[i], vi = xdot[i];
            double shifted = xi - fi / (m->omega0[i] * m->omega0[i]); /* x - f/omega0^2 */
            lost += (q[i][0] * shifted + q[i][1] * vi) * shifted + q[i][2] * vi * vi;
            double xn = phi[i][0] * xi + phi[i][1] * vi + g[i][0] * fi;
            xdot[i] = phi[i][2] * xi + phi[i][3] * vi + g[i][1] * fi;
            gain += fi * (xn - xi); /* work of the constant force */
            x[i] = xn;
        }
        if (rest > 0.0) {
            if (rest != m->h_cached) coefficients(m, rest);
            for (int i = 0; i < N_MODES; i++) {
                double xi = x[i], vi = xdot[i];
                lost += (m->q[i][0] * xi + m->q[i][1] * vi) * xi + m->q[i][2] * vi * vi;
                x[i] = m->phi[i][0] * xi + m->phi[i][1] * vi;
                xdot[i] = m->phi[i][2] * xi + m->phi[i][3] * vi;
            }
        }
        e_inj += gain;
        left -= seg;
        if (!(left > 0.0)) force = left = 0.0;
    }
    if (m->thermal) add_thermal(m, h, m->steps + 1.0, x, xdot);
    double e_dis = m->e_dis + lost, e = energy_of(m, x, xdot);
    if (not_finite(m, " and h = ", h, e, e_inj, e_dis, why, n)) return 1;
    m->steps += 1.0;
    for (int i = 0; i < N_MODES; i++) { m->x[i] = x[i]; m->xdot[i] = xdot[i]; }
    m->e_inj = e_inj;
    m->e_dis = e_dis;
    m->pulse_force = force;
    m->pulse_left = left;
    return 0;
}

#if CLOCKED
/* the tick of the input clock `kick`: the velocity jump of the impulse input (d > 0: the
 * start of its pulse, integrated by the following steps) */
int model_tick(ModelData *m, char *why, size_t n) {
    if (m->duration > 0.0) {
        if (m->impulse == 0.0) return 0;
        if (pulse_problem(m, why, n)) return 1;
        start_pulse(m, &m->pulse_force, &m->pulse_left);
        return 0;
    }
    double xdot[N_MODES], e_inj = m->e_inj;
    for (int i = 0; i < N_MODES; i++) xdot[i] = m->xdot[i];
    kick(m, xdot, &e_inj);
    if (not_finite(m, "", 0.0, energy_of(m, m->x, xdot), e_inj, m->e_dis, why, n)) return 1;
    for (int i = 0; i < N_MODES; i++) m->xdot[i] = xdot[i];
    m->e_inj = e_inj;
    return 0;
}
#endif

/* the state: impulse, x[M], xdot[M], energy_injected, energy_dissipated, then the active
 * pulse: its force J/d and the time it has left (both 0: none), then the step count (the
 * counter of the thermal draws) */
const unsigned MODEL_N_VALUES = 6 + 2 * N_MODES;

void model_save(const ModelData *m, double *v) {
    v[0] = m->impulse;
    for (int i = 0; i < N_MODES; i++) { v[1 + i] = m->x[i]; v[1 + N_MODES + i] = m->xdot[i]; }
    v[1 + 2 * N_MODES] = m->e_inj;
    v[2 + 2 * N_MODES] = m->e_dis;
    v[3 + 2 * N_MODES] = m->pulse_force;
    v[4 + 2 * N_MODES] = m->pulse_left;
    v[5 + 2 * N_MODES] = m->steps;
}

int model_load(ModelData *m, const double *v, char *why, size_t n) {
    if (!(fabs(v[0]) <= IMPULSE_MAX)) {
        snprintf(why, n, "impulse = %s is invalid: allowed %g <= impulse <= %g (a finite real "
                 "number)", PDO_REPR(v[0]), -IMPULSE_MAX, IMPULSE_MAX);
        return 1;
    }
    for (unsigned k = 1; k < 3 + 2 * N_MODES; k++)
        if (!isfinite(v[k])) {
            const char *what = k <= N_MODES ? "x" : k <= 2 * N_MODES ? "xdot"
                               : k == 1 + 2 * N_MODES ? "energy_injected" : "energy_dissipated";
            unsigned i = k <= N_MODES ? k : k - N_MODES;
            if (k <= 2 * N_MODES)
                snprintf(why, n, "%s[%u] = %s is invalid: allowed a finite real number", what, i,
                         PDO_REPR(v[k]));
            else
                snprintf(why, n, "%s = %s is invalid: allowed a finite real number", what,
                         PDO_REPR(v[k]));
            return 1;
        }
    /* the active pulse (pdo_fmu.core.beam.BeamModel._check_pulse, the same text) */
    double force = v[3 + 2 * N_MODES], left = v[4 + 2 * N_MODES];
    if (!isfinite(force)) {
        snprintf(why, n, "pulse_force = %s is invalid: allowed a finite real number",
                 PDO_REPR(force));
        return 1;
    }
    if (!(left >= 0.0 && left <= m->duration)) {
        snprintf(why, n, "pulse_left = %s is invalid: allowed 0 <= pulse_left <= %s (a finite "
                 "real number)", PDO_REPR(left), PDO_REPR(m->duration));
        return 1;
    }
    if ((force == 0.0) != (left == 0.0)) {
        snprintf(why, n, "pulse_force = %s, pulse_left = %s is invalid: allowed both 0 (no "
                 "pulse) or neither", PDO_REPR(force), PDO_REPR(left));
        return 1;
    }
    if (!(fabs(force * m->duration) <= IMPULSE_MAX)) {
        snprintf(why, n, "pulse_force = %s is invalid: allowed |pulse_force * pulse_duration| "
                 "<= %s (pulse_duration = %s)", PDO_REPR(force), PDO_REPR(IMPULSE_MAX),
                 PDO_REPR(m->duration));
        return 1;
    }
    double steps = v[5 + 2 * N_MODES];
    if (!(steps >= 0.0 && steps <= 9007199254740992.0 && steps == floor(steps))) {
        snprintf(why, n, "steps = %s is invalid: allowed an integer 0 <= steps <= 2**53",
                 PDO_REPR(steps));
        return 1;
    }
    m->steps = steps;
    m->impulse = v[0];
    for (int i = 0; i < N_MODES; i++) { m->x[i] = v[1 + i]; m->xdot[i] = v[1 + N_MODES + i]; }
    m->e_inj = v[1 + 2 * N_MODES];
    m->e_dis = v[2 + 2 * N_MODES];
    m->pulse_force = force;
    m->pulse_left = left;
    return 0;
}
