/* Monitoring stations of the native FMUs (gustrom_stations.h). */
#include "gustrom_stations.h"

#include <math.h>
#include <string.h>

#define AXES_TOLERANCE 1e-9      /* fmus/flight_dynamics.py AXES_TOLERANCE */

/* Parameter offsets in a station's block (gustrom.core.block_variables.STATION_PARAMETERS). */
enum { P_MASS = 0, P_FIRST = 1, P_INERTIA = 4, P_POINT = 13, P_AXES = 16, P_ADDED = 25 };

static const char COMPONENTS[2][GR_STATION_LOADS][10] = {
    {"F_x", "F_y", "F_z", "M_x", "M_y", "M_z"},
    {"F_chord", "F_span", "shear", "bending", "torque", "M_normal"}};

static int name_char(char c, int first)
{
    return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || c == '_' || (!first && c >= '0' && c <= '9');
}

int gr_stations_read(const unsigned char *p, uint32_t n, GrStation *out, GrMsg *msg)
{
    uint32_t k;
    for (k = 0; k < n; k++, p += GR_STATION_ENTRY) {
        const char *name = (const char *)p + 4;
        size_t len = 0, i;
        out[k].axes = gr_le_u32(p);
        while (len < GR_STATION_NAME - 4 && name[len] != '\0')
            len++;
        if (out[k].axes > 1) {
            gr_msg(msg, "monitoring station %lu: axes kind %u is neither 0 (body) nor 1 (local)", (unsigned long)k + 1,
                   out[k].axes);
            return 0;
        }
        for (i = len; i < GR_STATION_NAME; i++)
            if (name[i] != '\0')
                break;
        if (len == 0 || i < GR_STATION_NAME) {
            gr_msg(msg, "monitoring station %lu: the name is empty or longer than %u characters", (unsigned long)k + 1,
                   GR_STATION_NAME - 4);
            return 0;
        }
        for (i = 0; i < len; i++)
            if (!name_char(name[i], i == 0)) {
                gr_msg(msg, "monitoring station %lu: the name holds a character other than letters, digits and '_' "
                       "(or starts with a digit)", (unsigned long)k + 1);
                return 0;
            }
        memset(out[k].name, 0, GR_STATION_NAME);
        memcpy(out[k].name, name, len);
    }
    return 1;
}

/* n x n (n = 3 or 6) variables <s>.<what>[i,j], row by row; unit-free of the type. */
static GrVariable *matrix(GrVariable *var, const GrStation *s, const char *what, int n)
{
    int i;
    for (i = 0; i < n * n; i++)
        var = gr_define(var, GR_REAL, GR_PARAMETER, GR_FIXED, "%s.%s[%d,%d]", s->name, what, i / n + 1, i % n + 1);
    return var;
}

static GrVariable *vector3(GrVariable *var, const GrStation *s, const char *what)
{
    int i;
    for (i = 0; i < 3; i++)
        var = gr_define(var, GR_REAL, GR_PARAMETER, GR_FIXED, "%s.%s[%d]", s->name, what, i + 1);
    return var;
}

GrVariable *gr_station_define_starts(GrVariable *var, const GrStation *s)
{
    int k;
    var = gr_define(var, GR_REAL, GR_PARAMETER, GR_FIXED, "%s.mass", s->name);
    var = vector3(var, s, "first_moment");
    var = matrix(var, s, "inertia", 3);
    var = vector3(var, s, "point");
    var = matrix(var, s, "axes", 3);
    var = matrix(var, s, "added_mass", 6);
    for (k = 0; k < GR_STATION_LOADS; k++)
        var = gr_define(var, GR_REAL, GR_INPUT, GR_CONTINUOUS, "aero.%s.%s", s->name, COMPONENTS[s->axes][k]);
    return var;
}

GrVariable *gr_station_define_outputs(GrVariable *var, const GrStation *s, const char *prefix)
{
    int k;
    for (k = 0; k < GR_STATION_LOADS; k++)
        var = gr_define(var, GR_REAL, GR_OUTPUT, GR_CONTINUOUS, "%s%s.%s", prefix, s->name, COMPONENTS[s->axes][k]);
    return var;
}

int gr_station_check(const GrStation *s, const double *par, GrMsg *msg)
{
    const double *r = par + P_AXES;
    double det;
    int i, j, k;
    if (!(par[P_MASS] >= 0.0)) {
        gr_msg(msg, "'%s.mass' must be >= 0, got %.17g kg", s->name, par[P_MASS]);
        return 0;
    }
    for (i = 0; i < 3; i++)
        for (j = 0; j < 3; j++) {
            double d = i == j ? -1.0 : 0.0;
            for (k = 0; k < 3; k++)
                d += r[3 * i + k] * r[3 * j + k];
            if (!(fabs(d) <= AXES_TOLERANCE)) {
                gr_msg(msg, "'%s.axes' is not a rotation (orthonormal rows, determinant +1 within %g)", s->name,
                       AXES_TOLERANCE);
                return 0;
            }
        }
    det = r[0] * (r[4] * r[8] - r[5] * r[7]) - r[1] * (r[3] * r[8] - r[5] * r[6]) + r[2] * (r[3] * r[7] - r[4] * r[6]);
    if (!(det >= 0.0)) {
        gr_msg(msg, "'%s.axes' is not a rotation (orthonormal rows, determinant +1 within %g)", s->name,
               AXES_TOLERANCE);
        return 0;
    }
    return 1;
}

/* c = a x b */
static void cross(const double *a, const double *b, double *c)
{
    c[0] = a[1] * b[2] - a[2] * b[1];
    c[1] = a[2] * b[0] - a[0] * b[2];
    c[2] = a[0] * b[1] - a[1] * b[0];
}

/* out = j v (3 x 3 row-major) */
static void mat3(const double *j, const double *v, double *out)
{
    int i;
    for (i = 0; i < 3; i++)
        out[i] = j[3 * i] * v[0] + j[3 * i + 1] * v[1] + j[3 * i + 2] * v[2];
}

void gr_station_loads(const double *par, const double *aero, const double *nu_dot, const double *a_cg,
                      const double *omega, const double *d_gravity, double *out)
{
    const double m = par[P_MASS], *h = par + P_FIRST, *jo = par + P_INERTIA, *p = par + P_POINT;
    double net[3], wd_h[3], w_h[3], w_w_h[3], f[3], h_net[3], j_wd[3], j_w[3], w_j_w[3], m_cg[3], p_f[3], mo[3];
    int i, j;
    for (i = 0; i < 3; i++)
        net[i] = d_gravity[i] - a_cg[i];
    cross(nu_dot + 3, h, wd_h);
    cross(omega, h, w_h);
    cross(omega, w_h, w_w_h);
    for (i = 0; i < 3; i++)      /* F = m (g_b - a) - w_dot x h - w x (w x h) */
        f[i] = m * net[i] - wd_h[i] - w_w_h[i];
    cross(h, net, h_net);
    mat3(jo, nu_dot + 3, j_wd);
    mat3(jo, omega, j_w);
    cross(omega, j_w, w_j_w);
    for (i = 0; i < 3; i++)      /* M_O = h x (g_b - a) - J_O w_dot - w x (J_O w) */
        m_cg[i] = h_net[i] - j_wd[i] - w_j_w[i];
    cross(p, f, p_f);
    for (i = 0; i < 3; i++)      /* M = M_O - p x F */
        mo[i] = m_cg[i] - p_f[i];
    mat3(par + P_AXES, f, out);
    mat3(par + P_AXES, mo, out + 3);
    for (i = 0; i < GR_STATION_LOADS; i++) {   /* + aero - M_s nu_dot */
        double s = aero[i];
        for (j = 0; j < 6; j++)
            s -= par[P_ADDED + 6 * i + j] * nu_dot[j];
        out[i] += s;
    }
}
