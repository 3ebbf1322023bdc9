/*
 * so3.h: rotation error of symosc's closed loop, log3(R_d Rᵀ) (world axes), in plain C99.
 *
 * The same operations in the same order as the Python harness (numpy products, Pinocchio's
 * exp3 and log3), so references and errors agree bit for bit, also errors of 1e-11 rad.
 */
#ifndef SYMOSC_EXAMPLE_SO3_H
#define SYMOSC_EXAMPLE_SO3_H

/* w = log3(R): rotation vector (axis·angle, rad) of the rotation matrix R (row-major
 * R[3*i + j]), angle in [0, π], NaN-free across ±π (Pinocchio's log3: R renormalised,
 * Taylor expansion near 0, the largest-diagonal axis near π). */
void so3_log3(const double R[9], double w[3]);

/* R = exp3(v): the rotation of the rotation vector v (rad), row-major (Pinocchio's exp3). */
void so3_exp3(const double v[3], double R[9]);

/* C = A B for row-major 3×3 matrices; C(i, j) = Σ_k A(i, k) B(k, j) over k = 0, 1, 2 as one
 * fused multiply-add chain when fused (numpy's rounding with OpenBLAS on a CPU with FMA), else
 * with every product and sum rounded. */
void so3_compose(const double A[9], const double B[9], int fused, double C[9]);

/* w = log3(R_d Rᵀ) (rad, world axes) for the desired and actual rotations world <- frame
 * (row-major, e.g. MuJoCo's site_xmat); the product as so3_compose. */
void so3_rotation_error(const double R_d[9], const double R[9], int fused, double w[3]);

#endif
