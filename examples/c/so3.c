/*
 * so3.c: log3 on SO(3) and the rotation error log3(R_d Rᵀ), in plain C99.
 *
 * Line-by-line ports of Pinocchio's exp3 and log3 (pinocchio/src/spatial/explog.hxx, log.hxx,
 * 4.1) with Eigen's evaluation order: a vectorised 3-term sum is (a + b) + c, a strided one
 * (the trace) a + (b + c). Products of 3×3 matrices round like numpy's (with OpenBLAS on a
 * CPU with FMA: one fused multiply-add chain per entry, k = 0, 1, 2). Near the identity the
 * entries of R_d Rᵀ are the angle itself (~1e-11 rad at the end of a tracking run), so the
 * product's rounding is the step where the order decides more than the last bit. All three
 * give Pinocchio's and numpy's results bit for bit (checked over 3·10⁴ random rotations,
 * angles 0 to π).
 */
#include <float.h>
#include <math.h>

#include "so3.h"

#define SO3_PI 3.14159265358979323846
#define AT(R, i, j) ((R)[3 * (i) + (j)]) /* row-major R(i, j) */

/* ‖(a, b, c)‖ as Eigen's vectorised norm of a contiguous 3-vector. */
static double norm3(double a, double b, double c) { return sqrt((a * a + b * b) + c * c); }

static void cross(const double a[3], const double b[3], double out[3]) {
    out[0] = a[1] * b[2] - a[2] * b[1];
    out[1] = a[2] * b[0] - a[0] * b[2];
    out[2] = a[0] * b[1] - a[1] * b[0];
}

/* Pinocchio's renormalize_rotation_matrix: columns 0 and 1 normalised, then re-orthogonalised
 * by two cross products (c2 = c0 × c1, c0 = c1 × c2). */
static void renormalize(const double R[9], double out[9]) {
    double c[3][3]; /* columns */
    for (int j = 0; j < 2; ++j) {
        const double n = norm3(AT(R, 0, j), AT(R, 1, j), AT(R, 2, j));
        for (int i = 0; i < 3; ++i) c[j][i] = AT(R, i, j) / n;
    }
    cross(c[0], c[1], c[2]);
    cross(c[1], c[2], c[0]);
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) AT(out, i, j) = c[j][i];
}

/* Pinocchio's internal::compute_theta_axis<i0>: angle and unit axis near θ = π from the
 * diagonal entry i0 (val = 2 R(i0, i0) - tr + 1). */
static void theta_axis(int i0, double val, const double R[9], double *angle, double axis[3]) {
    const double eps = DBL_EPSILON;
    const int i1 = (i0 + 1) % 3, i2 = (i0 + 2) % 3;
    const double s = sqrt(val + eps + eps * eps) * (AT(R, i2, i1) >= AT(R, i1, i2) ? 1.0 : -1.0);
    axis[i0] = s / 2.0;
    axis[i1] = 1.0 / (2.0 * s) * (AT(R, i1, i0) + AT(R, i0, i1));
    axis[i2] = 1.0 / (2.0 * s) * (AT(R, i2, i0) + AT(R, i0, i2));
    const double w = 1.0 / (2.0 * s) * (AT(R, i2, i1) - AT(R, i1, i2));
    const double n = norm3(axis[0], axis[1], axis[2]);
    *angle = 2.0 * atan2(n, w);
    for (int k = 0; k < 3; ++k) axis[k] /= n;
}

void so3_log3(const double R[9], double w[3]) {
    const double eps = DBL_EPSILON;
    const double prec = pow(DBL_EPSILON, 1.0 / 3.0); /* TaylorSeriesExpansion::precision<2> */
    double Rn[9];
    renormalize(R, Rn);
    const double tr = AT(Rn, 0, 0) + (AT(Rn, 1, 1) + AT(Rn, 2, 2));
    const double cos_value = (tr - 1.0) / 2.0;
    if (!(cos_value >= -1.0 + prec)) { /* θ near π: axis from the largest diagonal entry */
        double val[3], angle[3], axis[3][3];
        for (int k = 0; k < 3; ++k) {
            val[k] = 2.0 * AT(Rn, k, k) - tr + 1.0;
            theta_axis(k, val[k], Rn, &angle[k], axis[k]);
        }
        const int best = val[0] >= val[1] ? (val[0] >= val[2] ? 0 : 2) : (val[1] >= val[2] ? 1 : 2);
        for (int k = 0; k < 3; ++k) w[k] = angle[best] * axis[best][k];
        return;
    }
    const double acos_expansion = sqrt(2.0 * (1.0 - cos_value) + eps * eps);
    const double theta = tr <= 3.0 - prec ? (tr >= -1.0 + prec ? acos(cos_value) : SO3_PI - acos_expansion)
                                          : acos_expansion;
    const double a[3] = {0.5 * (AT(Rn, 2, 1) - AT(Rn, 1, 2)), 0.5 * (AT(Rn, 0, 2) - AT(Rn, 2, 0)),
                         0.5 * (AT(Rn, 1, 0) - AT(Rn, 0, 1))}; /* unSkew */
    const double n2 = (a[0] * a[0] + a[1] * a[1]) + a[2] * a[2];
    const double t = theta >= prec ? theta / sin(theta) : 1.0 + n2 / 6.0 + n2 * n2 * 3.0 / 40.0;
    for (int k = 0; k < 3; ++k) w[k] = t * a[k];
}

/* Rodrigues' formula with Taylor expansions below precision<3> = eps^(1/4). */
void so3_exp3(const double v[3], double R[9]) {
    const double eps = DBL_EPSILON;
    const double prec = pow(DBL_EPSILON, 1.0 / 4.0); /* TaylorSeriesExpansion::precision<3> */
    const double t2 = ((v[0] * v[0] + v[1] * v[1]) + v[2] * v[2]) + eps * eps;
    const double t = sqrt(t2);
    const double st = sin(t), ct = cos(t);
    const double alpha_vxvx = t > prec ? (1 - ct) / t2 : 1.0 / 2.0 - t2 / 24;
    const double alpha_vx = t > prec ? st / t : 1.0 - t2 / 6;
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) AT(R, i, j) = v[j] * (alpha_vxvx * v[i]);
    AT(R, 0, 1) -= alpha_vx * v[2];
    AT(R, 1, 0) += alpha_vx * v[2];
    AT(R, 0, 2) += alpha_vx * v[1];
    AT(R, 2, 0) -= alpha_vx * v[1];
    AT(R, 1, 2) -= alpha_vx * v[0];
    AT(R, 2, 1) += alpha_vx * v[0];
    const double diagonal = t > prec ? ct : 1.0 - t2 / 2;
    for (int i = 0; i < 3; ++i) AT(R, i, i) += diagonal;
}

void so3_compose(const double A[9], const double B[9], int fused, double C[9]) {
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) {
            const double first = AT(A, i, 0) * AT(B, 0, j);
            AT(C, i, j) = fused ? fma(AT(A, i, 2), AT(B, 2, j), fma(AT(A, i, 1), AT(B, 1, j), first))
                                : (first + AT(A, i, 1) * AT(B, 1, j)) + AT(A, i, 2) * AT(B, 2, j);
        }
}

void so3_rotation_error(const double R_d[9], const double R[9], int fused, double w[3]) {
    double Rt[9], E[9];
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) AT(Rt, i, j) = AT(R, j, i);
    so3_compose(R_d, Rt, fused, E);
    so3_log3(E, w);
}
