//! Second-order cone algebra of the solver: Jordan products and divisions,
//! Nesterov-Todd scalings, step lengths to the boundary, and the 3 x 3 Cholesky
//! kernels of the Riccati recursion.

// Small dense kernels over fixed index ranges read best as index loops.
#![allow(clippy::needless_range_loop)]

use super::{M4, SocScaling};

#[inline]
pub(super) fn dot3(a: &[f64], b: &[f64]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[inline]
pub(super) fn dot4(a: &[f64; 4], b: &[f64; 4]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3]
}

#[inline]
pub(super) fn mul4(m: &M4, v: &[f64; 4]) -> [f64; 4] {
    let mut o = [0.0; 4];
    for (oi, row) in o.iter_mut().zip(m) {
        *oi = dot4(row, v);
    }
    o
}

/// `x0^2 - |x1|^2`, the cone's quadratic form.
#[inline]
pub(super) fn soc_det(x: &[f64; 4]) -> f64 {
    x[0] * x[0] - (x[1] * x[1] + x[2] * x[2] + x[3] * x[3])
}

/// Smallest eigenvalue `x0 - |x1|` of an element of the cone's Jordan algebra.
#[inline]
pub(super) fn soc_min_eig(x: &[f64; 4]) -> f64 {
    x[0] - (x[1] * x[1] + x[2] * x[2] + x[3] * x[3]).sqrt()
}

/// Jordan product `x o y = (x . y, x0 y1 + y0 x1)`.
#[inline]
pub(super) fn soc_prod(x: &[f64; 4], y: &[f64; 4]) -> [f64; 4] {
    [
        dot4(x, y),
        x[0] * y[1] + y[0] * x[1],
        x[0] * y[2] + y[0] * x[2],
        x[0] * y[3] + y[0] * x[3],
    ]
}

/// `u` with `l o u = v` (`l` in the interior of the cone).
#[inline]
pub(super) fn soc_div(l: &[f64; 4], v: &[f64; 4]) -> [f64; 4] {
    let det = soc_det(l);
    let u0 = (l[0] * v[0] - (l[1] * v[1] + l[2] * v[2] + l[3] * v[3])) / det;
    [
        u0,
        (v[1] - u0 * l[1]) / l[0],
        (v[2] - u0 * l[2]) / l[0],
        (v[3] - u0 * l[3]) / l[0],
    ]
}

/// Nesterov-Todd scaling of `s`, `z` in the interior of the second-order cone.
pub(super) fn soc_scaling(s: &[f64; 4], z: &[f64; 4]) -> Option<SocScaling> {
    let (ds, dz) = (soc_det(s), soc_det(z));
    if !(ds > 0.0 && dz > 0.0 && s[0] > 0.0 && z[0] > 0.0) {
        return None;
    }
    let (ns, nz) = (ds.sqrt(), dz.sqrt());
    let sb = s.map(|v| v / ns);
    let zb = z.map(|v| v / nz);
    let gamma = ((1.0 + dot4(&sb, &zb)) / 2.0).sqrt();
    let wb = [
        (sb[0] + zb[0]) / (2.0 * gamma),
        (sb[1] - zb[1]) / (2.0 * gamma),
        (sb[2] - zb[2]) / (2.0 * gamma),
        (sb[3] - zb[3]) / (2.0 * gamma),
    ];
    let eta = (ns / nz).sqrt();
    let mut w = [[0.0; 4]; 4];
    let mut winv = [[0.0; 4]; 4];
    let c = 1.0 / (1.0 + wb[0]);
    w[0][0] = eta * wb[0];
    winv[0][0] = wb[0] / eta;
    for i in 1..4 {
        w[0][i] = eta * wb[i];
        w[i][0] = eta * wb[i];
        winv[0][i] = -wb[i] / eta;
        winv[i][0] = -wb[i] / eta;
        for j in 1..4 {
            let m = f64::from(u8::from(i == j)) + c * wb[i] * wb[j];
            w[i][j] = eta * m;
            winv[i][j] = m / eta;
        }
    }
    let mut phi = [[0.0; 4]; 4];
    for i in 0..4 {
        for j in 0..4 {
            phi[i][j] = (0..4).map(|k| winv[i][k] * winv[k][j]).sum();
        }
    }
    let lambda = mul4(&w, z);
    Some(SocScaling {
        w,
        winv,
        phi,
        lambda,
    })
}

/// Largest `alpha` in `[0, cap]` with `x + alpha d` in the second-order cone (`x`
/// in its interior): the least positive root of `det(x + alpha d) = 0`.
pub(super) fn soc_step(x: &[f64; 4], d: &[f64; 4], cap: f64) -> f64 {
    let a = soc_det(d);
    let b = 2.0 * (x[0] * d[0] - (x[1] * d[1] + x[2] * d[2] + x[3] * d[3]));
    let c = soc_det(x).max(0.0);
    let mut out = cap;
    // A path from the interior leaves the cone only where det = 0, so the least
    // positive root bounds the step (the x0 guard below covers round-off).
    let disc = b * b - 4.0 * a * c;
    if !(a > 0.0 && b > 0.0) && disc >= 0.0 {
        if a == 0.0 {
            if b < 0.0 {
                out = out.min(-c / b);
            }
        } else if c == 0.0 {
            out = if a >= 0.0 && b >= 0.0 { out } else { 0.0 };
        } else {
            let t = -(b + b.signum() * disc.sqrt()) / 2.0;
            for r in [c / t, t / a] {
                if r > 0.0 {
                    out = out.min(r);
                }
            }
        }
    }
    // Guard the first component directly as well.
    if d[0] < 0.0 {
        out = out.min(-x[0] / d[0]);
    }
    out.max(0.0)
}

/// Cholesky factor `L` (lower) of a symmetric positive definite 3 x 3 matrix.
pub(super) fn chol3(m: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let mut l = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..=i {
            let mut s = m[i][j];
            for k in 0..j {
                s -= l[i][k] * l[j][k];
            }
            if i == j {
                l[i][i] = s.max(f64::MIN_POSITIVE).sqrt();
            } else {
                l[i][j] = s / l[j][j];
            }
        }
    }
    l
}

/// Solve `L L' x = b`.
pub(super) fn chol3_solve(l: &[[f64; 3]; 3], b: [f64; 3]) -> [f64; 3] {
    let y0 = b[0] / l[0][0];
    let y1 = (b[1] - l[1][0] * y0) / l[1][1];
    let y2 = (b[2] - l[2][0] * y0 - l[2][1] * y1) / l[2][2];
    let x2 = y2 / l[2][2];
    let x1 = (y1 - l[2][1] * x2) / l[1][1];
    let x0 = (y0 - l[1][0] * x1 - l[2][0] * x2) / l[0][0];
    [x0, x1, x2]
}
