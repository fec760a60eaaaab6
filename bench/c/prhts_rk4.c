/* Bench-only C transcription of the monolithic PRHTS derivative (prhts/system.py,
 * prhts/gear_train.py, prhts/torque_converter.py) and of the reference RK4 loop
 * (prhts/monolithic.py), operation for operation, for bench/kernel_speed.py.
 *
 * Parameter and state indices come from prhts_index.h, which the bench writes from the
 * Python modules' constants at run time; the bench checks this file's derivative and
 * end states against the Python source before timing it.  Compile with
 * -ffp-contract=off so that no multiply-add is fused (Python rounds every operation).
 */
#include <math.h>

#include "prhts_index.h"

static double dead_zone(double delta, double b)
{
    if (delta > b)
        return delta - b;
    if (delta < -b)
        return delta + b;
    return 0.0;
}

/* gt.mesh_damping: the packed fraction of the damping acts inside the clearance */
static double mesh_damping(double delta, double c, const double *pg)
{
    if (delta > pg[GT_BACKLASH] || delta < -pg[GT_BACKLASH])
        return c;
    return c * pg[GT_CLEARANCE_DAMPING];
}

/* gt.stiffness_wave without the derivative (the right-hand side needs k only):
 * k = k_mean + sum_h a_h cos(h theta), harmonics by the angle-addition recurrence */
static double stiffness(double c1, double s1, double k_mean, const double *pg, int first, int n_h)
{
    double k = k_mean + pg[first] * c1;
    double ch = c1, sh = s1;
    for (int h = 2; h <= n_h; h++) {
        const double ch_next = ch * c1 - sh * s1;
        sh = sh * c1 + ch * s1;
        ch = ch_next;
        k += pg[first + h - 1] * ch;
    }
    return k;
}

/* gt.mesh_angles: cos, sin of planet n's sun and ring mesh angles by angle addition */
static inline __attribute__((always_inline)) void mesh_angles(double c, double s, const double *pg, int n, double *cs, double *ss,
                        double *cr, double *sr)
{
    const int j = GT_PHASES + GT_PLANET_SLOTS * n;
    *cs = c * pg[j] - s * pg[j + 1];
    *ss = s * pg[j] + c * pg[j + 1];
    *cr = c * pg[j + 2] - s * pg[j + 3];
    *sr = s * pg[j + 2] + c * pg[j + 3];
}

/* gt.transmission_errors: e = e_a cos(theta) + the pin offset, and de/dt, of both meshes */
static inline __attribute__((always_inline)) void transmission_errors(double cs, double ss, double cr, double sr, const double *pg,
                                int n, double *e_s, double *e_r, double *de_s, double *de_r)
{
    const double w = pg[GT_OMEGA_M];
    const double offset = pg[GT_PHASES + GT_PLANET_SLOTS * n + 4];
    *e_s = pg[GT_E_S] * cs + offset;
    *e_r = pg[GT_E_R] * cr + offset;
    *de_s = -pg[GT_E_S] * w * ss;
    *de_r = -pg[GT_E_R] * w * sr;
}

/* system.rhs_clocked: the derivative given the mesh clock c, s = cos, sin(w_m t) */
static void rhs_clocked(double c, double s, const double *y, const double *pg, const double *pc,
                        double *dy)
{
    const int n_pl = (int)pg[GT_N_PLANETS];
    const int m = 3 + n_pl;
    const int n = 2 * m + 2; /* converter state offset */
    const double *yc = y + n;
    double *dc = dy + n;

    /* interface: shaft torques on the pump and the turbine (tc.shaft_torques) */
    const double w_c = y[m + GT_C] / pg[GT_R_C];
    const double w_s = y[m + GT_S] / pg[GT_R_BS];
    const double t_p = pc[TC_K_PS] * yc[TC_PHI_P] + pc[TC_C_PS] * (w_s - yc[TC_N_P]);
    const double t_t = pc[TC_K_TS] * yc[TC_PHI_T] + pc[TC_C_TS] * (w_c - yc[TC_N_T]);
    const double tau_sun = -t_p, tau_input = -t_t;

    /* gear train (gt.rhs_clocked): each planet's phased excitation from the mesh clock */
    const double ca = pg[GT_COS_A];
    const double b = pg[GT_BACKLASH];
    const int n_h = (int)pg[GT_HARMONICS];
    double sum_s = 0.0, sum_r = 0.0;
    for (int i = 0; i < n_pl; i++) {
        double cs, ss, cr, sr, e_s, e_r, de_s, de_r;
        mesh_angles(c, s, pg, i, &cs, &ss, &cr, &sr);
        transmission_errors(cs, ss, cr, sr, pg, i, &e_s, &e_r, &de_s, &de_r);
        double k_s = stiffness(cs, ss, pg[GT_K_SP], pg, GT_KH_S, n_h);
        double k_r = stiffness(cr, sr, pg[GT_K_RP], pg, GT_KH_R, n_h);
        const double d_s = y[GT_S] - y[GT_C] * ca + y[GT_P1 + i] + e_s;
        const double d_r = y[GT_R] - y[GT_C] * ca - y[GT_P1 + i] + e_r;
        const double v_s = y[m + GT_S] - y[m + GT_C] * ca + y[m + GT_P1 + i] + de_s;
        const double v_r = y[m + GT_R] - y[m + GT_C] * ca - y[m + GT_P1 + i] + de_r;
        const double f_s = k_s * dead_zone(d_s, b) + mesh_damping(d_s, pg[GT_C_S], pg) * v_s;
        const double f_r = k_r * dead_zone(d_r, b) + mesh_damping(d_r, pg[GT_C_R], pg) * v_r;
        sum_s += f_s;
        sum_r += f_r;
        dy[m + GT_P1 + i] = (f_r - f_s) / pg[GT_M_P];
    }
    const double w_e = y[2 * m];
    const double w_r = y[m + GT_R] / pg[GT_R_BR];
    const double t_gov = pg[GT_D_GOV] * (pg[GT_W_HI] - w_e);
    const double t_damper = pg[GT_K_D] * y[2 * m + 1] + pg[GT_C_D] * (w_e - w_c);
    const double t_load = pg[GT_T_L0] + pg[GT_C_L] * w_r;
    dy[m + GT_C] = ((sum_s + sum_r) * ca + (tau_input + t_damper) / pg[GT_R_C]) / pg[GT_M_C];
    dy[m + GT_R] = (-sum_r - t_load / pg[GT_R_BR]) / pg[GT_M_R];
    dy[m + GT_S] = (-sum_s + tau_sun / pg[GT_R_BS]) / pg[GT_M_S];
    dy[GT_C] = y[m + GT_C] - pg[GT_V_C];
    dy[GT_R] = y[m + GT_R] - pg[GT_V_R];
    dy[GT_S] = y[m + GT_S] - pg[GT_V_S];
    for (int i = 0; i < n_pl; i++)
        dy[GT_P1 + i] = y[m + GT_P1 + i] - pg[GT_V_P];
    dy[2 * m] = (t_gov - t_damper) / pg[GT_J_E];
    dy[2 * m + 1] = w_e - y[m + GT_C] / pg[GT_R_C];

    /* torque converter (tc.rhs): hydraulic terms, loss pressure, clutch */
    const double n_p = yc[TC_N_P], n_t = yc[TC_N_T], n_st = yc[TC_N_ST], q = yc[TC_Q];
    const double rho = pc[TC_RHO];
    const double v = q / pc[TC_AREA];
    const double sp = n_p * pc[TC_R_P] * pc[TC_R_P] + pc[TC_R_P] * v * pc[TC_TA_P];
    const double st = n_t * pc[TC_R_T] * pc[TC_R_T] + pc[TC_R_T] * v * pc[TC_TA_T];
    const double sst = n_st * pc[TC_R_ST] * pc[TC_R_ST] + pc[TC_R_ST] * v * pc[TC_TA_ST];
    const double h_p = -rho * (sp - sst) * q;
    const double h_t = -rho * (st - sp) * q;
    const double h_st = -rho * (sst - st) * q;
    const double rp2 = pc[TC_R_P] * pc[TC_R_P];
    const double rt2 = pc[TC_R_T] * pc[TC_R_T];
    const double rs2 = pc[TC_R_ST] * pc[TC_R_ST];
    double head = rho * (rp2 * n_p * n_p + rt2 * n_t * n_t + rs2 * n_st * n_st - rs2 * n_p * n_st
                         - rp2 * n_t * n_p - rt2 * n_st * n_t);
    head += rho * v
            * (n_p * (pc[TC_R_P] * pc[TC_TA_P] - pc[TC_R_ST] * pc[TC_TA_ST])
               + n_t * (pc[TC_R_T] * pc[TC_TA_T] - pc[TC_R_P] * pc[TC_TA_P])
               + n_st * (pc[TC_R_ST] * pc[TC_TA_ST] - pc[TC_R_T] * pc[TC_TA_T]));
    const double la = pc[TC_R_ST] * (n_st - n_p) + v * (pc[TC_TA_ST] - pc[TC_TB_P]);
    const double lb = pc[TC_R_P] * (n_p - n_t) + v * (pc[TC_TA_P] - pc[TC_TB_T]);
    const double lc = pc[TC_R_T] * (n_t - n_st) + v * (pc[TC_TA_T] - pc[TC_TB_ST]);
    const double shock = 0.5 * rho * pc[TC_C_SH] * (la * la + lb * lb + lc * lc);
    const double tan_sq = pc[TC_TA_P] * pc[TC_TA_P] + pc[TC_TA_T] * pc[TC_TA_T]
                          + pc[TC_TA_ST] * pc[TC_TA_ST];
    const double friction = 0.5 * rho * pc[TC_C_F] * v * v * (3.0 + tan_sq);
    const double h_q = head - copysign(1.0, q) * (shock + friction);
    const double m_p = rho * pc[TC_S_P], m_t = rho * pc[TC_S_T], m_s = rho * pc[TC_S_ST];
    const double m_q = rho * pc[TC_L_F] / pc[TC_AREA];
    const double r_p = h_p + t_p, r_t = h_t + t_t;
    double num = h_q - m_p * r_p / pc[TC_J_P] - m_t * r_t / pc[TC_J_T] - m_s * h_st / pc[TC_J_ST];
    double den = m_q - m_p * m_p / pc[TC_J_P] - m_t * m_t / pc[TC_J_T] - m_s * m_s / pc[TC_J_ST];
    double dq = num / den;
    double dn_st = (h_st - m_s * dq) / pc[TC_J_ST];
    if (n_st <= 0.0 && dn_st < 0.0) {
        num = h_q - m_p * r_p / pc[TC_J_P] - m_t * r_t / pc[TC_J_T];
        den = m_q - m_p * m_p / pc[TC_J_P] - m_t * m_t / pc[TC_J_T];
        dq = num / den;
        dn_st = 0.0;
    }
    dc[TC_N_P] = (r_p - m_p * dq) / pc[TC_J_P];
    dc[TC_N_T] = (r_t - m_t * dq) / pc[TC_J_T];
    dc[TC_N_ST] = dn_st;
    dc[TC_Q] = dq;
    dc[TC_PHI_P] = w_s - yc[TC_N_P];
    dc[TC_PHI_T] = w_c - yc[TC_N_T];
}

/* gt.mesh_clock */
static void mesh_clock(double t, const double *pg, double *c, double *s)
{
    const double a = pg[GT_OMEGA_M] * t;
    *c = cos(a);
    *s = sin(a);
}

/* system.rhs */
void prhts_rhs(double t, const double *y, const double *pg, const double *pc, double *dy)
{
    double c, s;
    mesh_clock(t, pg, &c, &s);
    rhs_clocked(c, s, y, pg, pc, dy);
}

/* monolithic.rk4_step: one classical RK4 step in place, the mesh clock once per distinct
 * stage time (t + dt/2 twice); the clock at t + dt into c4, s4 */
static void rk4_step(double *y, int size, double t, double dt, const double *pg, const double *pc,
                     double *work, double *c4, double *s4)
{
    double *k1 = work, *k2 = work + size, *k3 = work + 2 * size, *k4 = work + 3 * size;
    double *tmp = work + 4 * size;
    double c1, s1, c2, s2;
    mesh_clock(t, pg, &c1, &s1);
    mesh_clock(t + 0.5 * dt, pg, &c2, &s2);
    mesh_clock(t + dt, pg, c4, s4);
    rhs_clocked(c1, s1, y, pg, pc, k1);
    for (int j = 0; j < size; j++)
        tmp[j] = y[j] + 0.5 * dt * k1[j];
    rhs_clocked(c2, s2, tmp, pg, pc, k2);
    for (int j = 0; j < size; j++)
        tmp[j] = y[j] + 0.5 * dt * k2[j];
    rhs_clocked(c2, s2, tmp, pg, pc, k3);
    for (int j = 0; j < size; j++)
        tmp[j] = y[j] + dt * k3[j];
    rhs_clocked(*c4, *s4, tmp, pg, pc, k4);
    for (int j = 0; j < size; j++)
        y[j] += dt / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
}

/* contact.mesh_gaps: deflection and rate of every mesh (sun 2n, ring 2n + 1) */
static void mesh_gaps(double c, double s, const double *y, const double *pg, double *d, double *v)
{
    const int n_pl = (int)pg[GT_N_PLANETS];
    const int m = 3 + n_pl;
    const double ca = pg[GT_COS_A];
    for (int i = 0; i < n_pl; i++) {
        double cs, ss, cr, sr, e_s, e_r, de_s, de_r;
        mesh_angles(c, s, pg, i, &cs, &ss, &cr, &sr);
        transmission_errors(cs, ss, cr, sr, pg, i, &e_s, &e_r, &de_s, &de_r);
        d[2 * i] = y[GT_S] - y[GT_C] * ca + y[GT_P1 + i] + e_s;
        d[2 * i + 1] = y[GT_R] - y[GT_C] * ca - y[GT_P1 + i] + e_r;
        v[2 * i] = y[m + GT_S] - y[m + GT_C] * ca + y[m + GT_P1 + i] + de_s;
        v[2 * i + 1] = y[m + GT_R] - y[m + GT_C] * ca - y[m + GT_P1 + i] + de_r;
    }
}

/* contact._cubic, _root, _first_root, first_crossing */
static double cubic(double a0, double a1, double a2, double a3, double s)
{
    return a0 + s * (a1 + s * (a2 + s * a3));
}

static double cubic_root(double a0, double a1, double a2, double a3, double lo, double hi)
{
    double g_lo = cubic(a0, a1, a2, a3, lo);
    for (int i = 0; i < CT_ROOT_ITERATIONS; i++) {
        const double mid = 0.5 * (lo + hi);
        const double g_mid = cubic(a0, a1, a2, a3, mid);
        if ((g_mid < 0.0) == (g_lo < 0.0)) {
            lo = mid;
            g_lo = g_mid;
        } else {
            hi = mid;
        }
        if (hi - lo <= 1e-15)
            break;
    }
    return hi;
}

static double first_root(double g0, double m0, double g1, double m1, double s_min)
{
    const double b1 = g0 + m0 / 3.0;
    const double b2 = g1 - m1 / 3.0;
    if (g0 > 0.0 && b1 > 0.0 && b2 > 0.0 && g1 > 0.0)
        return CT_NO_CROSSING;
    if (g0 < 0.0 && b1 < 0.0 && b2 < 0.0 && g1 < 0.0)
        return CT_NO_CROSSING;
    const double a0 = g0, a1 = m0;
    const double a2 = 3.0 * (g1 - g0) - 2.0 * m0 - m1;
    const double a3 = 2.0 * (g0 - g1) + m0 + m1;
    double edges[3] = {2.0, 2.0, 1.0};
    if (a3 != 0.0) {
        const double q = a2 * a2 - 3.0 * a3 * a1;
        if (q >= 0.0) {
            const double r = sqrt(q);
            const double u = (-a2 - r) / (3.0 * a3);
            const double w = (-a2 + r) / (3.0 * a3);
            edges[0] = fmin(u, w);
            edges[1] = fmax(u, w);
        }
    } else if (a2 != 0.0) {
        edges[0] = -a1 / (2.0 * a2);
    }
    double lo = s_min;
    double g_lo = cubic(a0, a1, a2, a3, lo);
    for (int k = 0; k < 3; k++) {
        if (edges[k] <= lo)
            continue;
        const double hi = fmin(edges[k], 1.0);
        const double g_hi = cubic(a0, a1, a2, a3, hi);
        if ((g_lo < 0.0) != (g_hi < 0.0) || g_hi == 0.0)
            return cubic_root(a0, a1, a2, a3, lo, hi);
        lo = hi;
        g_lo = g_hi;
        if (lo >= 1.0)
            break;
    }
    return CT_NO_CROSSING;
}

static double first_crossing(const double *d0, const double *v0, const double *d1,
                             const double *v1, double h, const double *pg)
{
    const double b = pg[GT_BACKLASH];
    double first = CT_NO_CROSSING;
    for (int i = 0; i < 2 * (int)pg[GT_N_PLANETS]; i++) {
        const double m0 = h * v0[i], m1 = h * v1[i];
        double s = first_root(d0[i] - b, m0, d1[i] - b, m1, CT_MIN_FRACTION);
        if (s < first)
            first = s;
        s = first_root(d0[i] + b, m0, d1[i] + b, m1, CT_MIN_FRACTION);
        if (s < first)
            first = s;
    }
    return first;
}

/* monolithic.rk4_located: one step cut at every contact change inside it */
static void rk4_located(double *y, int size, double t, double dt, const double *pg,
                        const double *pc, double *work)
{
    double *saved = work + 5 * size, *d0 = work + 6 * size, *v0 = work + 7 * size;
    double *d1 = work + 8 * size, *v1 = work + 9 * size;
    double start = t, left = dt, c, s;
    for (int cut = 0; cut <= CT_MAX_CUTS; cut++) {
        for (int j = 0; j < size; j++)
            saved[j] = y[j];
        rk4_step(y, size, start, left, pg, pc, work, &c, &s);
        mesh_gaps(c, s, y, pg, d1, v1);
        if (cut == CT_MAX_CUTS)
            break;
        const double f = first_crossing(d0, v0, d1, v1, left, pg);
        if (f >= 1.0 - CT_MIN_FRACTION)
            break;
        for (int j = 0; j < size; j++)
            y[j] = saved[j];
        const double h = f * left;
        rk4_step(y, size, start, h, pg, pc, work, &c, &s);
        mesh_gaps(c, s, y, pg, d0, v0);
        start += h;
        left = dt - (start - t);
    }
    for (int i = 0; i < 2 * (int)pg[GT_N_PLANETS]; i++) {
        d0[i] = d1[i];
        v0[i] = v1[i];
    }
}

/* monolithic.advance without recording: n_steps reference steps from t0, in place;
 * work: 10 * size doubles (monolithic.WORK_ROWS rows) */
void prhts_rk4(double *y, int size, double t0, double dt, long n_steps, const double *pg,
               const double *pc, double *work)
{
    double c, s;
    mesh_clock(t0, pg, &c, &s);
    mesh_gaps(c, s, y, pg, work + 6 * size, work + 7 * size);
    for (long i = 0; i < n_steps; i++)
        rk4_located(y, size, t0 + i * dt, dt, pg, pc, work);
}
