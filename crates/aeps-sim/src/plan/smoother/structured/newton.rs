//! The Newton system of each iteration as a linear-quadratic regulator problem:
//! stage Hessians with the current scalings, the Riccati factorization and solve,
//! the search direction and its iterative refinement.

// Small dense kernels over fixed index ranges read best as index loops.
#![allow(clippy::needless_range_loop)]

use super::cone::{chol3, chol3_solve};
use super::*;

impl Solver {
    /// Stage Hessians `Q_k + G_k' Phi G_k` with the current scalings (identity
    /// scalings when `identity`), then the Riccati factorization.
    pub(super) fn factor(&mut self, identity: bool) {
        let n = self.n;
        for k in 1..=n {
            let h = &mut self.hess[k];
            *h = [[0.0; NS]; NS];
            for (i, row) in h.iter_mut().enumerate() {
                row[i] = self.qd[k][i];
            }
        }
        for (i, ray) in self.rays.iter().enumerate() {
            let phi = if identity {
                1.0
            } else {
                1.0 / (self.rw[i] * self.rw[i])
            };
            let h = &mut self.hess[ray.knot];
            for a in 0..3 {
                for b in 0..3 {
                    h[ray.field + a][ray.field + b] += phi * ray.g[a] * ray.g[b];
                }
            }
        }
        for (i, soc) in self.socs.iter().enumerate() {
            let h = &mut self.hess[soc.knot];
            for a in 0..3 {
                for b in 0..3 {
                    let phi = if identity {
                        f64::from(u8::from(a == b))
                    } else {
                        self.sw[i].phi[a + 1][b + 1]
                    };
                    h[soc.field + a][soc.field + b] += phi;
                }
            }
        }
        let dt = self.dt;
        let (h2, h3) = (dt * dt / 2.0, dt * dt * dt / 6.0);
        let mut p = self.hess[n];
        for k in (0..n).rev() {
            // P B (9 x 3), then S = B' P A = (A' P B)', M = r I + B' P B.
            let mut pb = [[0.0; 3]; NS];
            for (i, row) in pb.iter_mut().enumerate() {
                for (c, e) in row.iter_mut().enumerate() {
                    *e = h3 * p[i][FP + c] + h2 * p[i][FV + c] + dt * p[i][FA + c];
                }
            }
            let mut s = [[0.0; NS]; 3];
            for c in 0..3 {
                let col: [f64; NS] = std::array::from_fn(|i| pb[i][c]);
                s[c] = self.at(&col);
            }
            let mut m = [[0.0; 3]; 3];
            for c in 0..3 {
                for d in 0..3 {
                    m[c][d] = h3 * pb[FP + c][d] + h2 * pb[FV + c][d] + dt * pb[FA + c][d];
                }
                m[c][c] += self.r;
            }
            let l = chol3(&m);
            // K = -M^-1 S.
            let mut gain = [[0.0; NS]; 3];
            for j in 0..NS {
                let col = chol3_solve(&l, [s[0][j], s[1][j], s[2][j]]);
                for c in 0..3 {
                    gain[c][j] = -col[c];
                }
            }
            self.sk[k] = s;
            self.chol[k] = l;
            self.gain[k] = gain;
            if k == 0 {
                break;
            }
            // P_k = H_k + A' P A + S' K.
            let mut pa = [[0.0; NS]; NS];
            for (i, row) in pa.iter_mut().enumerate() {
                for c in 0..3 {
                    row[FP + c] = p[i][FP + c];
                    row[FV + c] = p[i][FV + c] + dt * p[i][FP + c];
                    row[FA + c] = p[i][FA + c] + dt * p[i][FV + c] + h2 * p[i][FP + c];
                }
            }
            let mut next = self.hess[k];
            for j in 0..NS {
                let col: [f64; NS] = std::array::from_fn(|i| pa[i][j]);
                let atpa = self.at(&col);
                for i in 0..NS {
                    next[i][j] += atpa[i]
                        + s[0][i] * gain[0][j]
                        + s[1][i] * gain[1][j]
                        + s[2][i] * gain[2][j];
                }
            }
            for i in 0..NS {
                for j in 0..i {
                    let v = 0.5 * (next[i][j] + next[j][i]);
                    next[i][j] = v;
                    next[j][i] = v;
                }
            }
            p = next;
        }
    }

    /// Solve the LQR `min sum 1/2 dx' H dx + gx' dx + 1/2 r |du|^2 + gu' du` with
    /// `dx[0] = 0` on the last factorization (one backward and one forward Riccati
    /// pass); the result goes to `dx`, `du`.
    pub(super) fn lqr_solve(&mut self) {
        let n = self.n;
        let mut p = self.gx[n];
        for k in (0..n).rev() {
            let btp = self.bt(&p);
            let rhs = [
                self.gu[k][0] + btp[0],
                self.gu[k][1] + btp[1],
                self.gu[k][2] + btp[2],
            ];
            let sol = chol3_solve(&self.chol[k], rhs);
            let ff = [-sol[0], -sol[1], -sol[2]];
            self.ff[k] = ff;
            if k == 0 {
                break;
            }
            let atp = self.at(&p);
            let s = &self.sk[k];
            let mut next = self.gx[k];
            for i in 0..NS {
                next[i] += atp[i] + s[0][i] * ff[0] + s[1][i] * ff[1] + s[2][i] * ff[2];
            }
            p = next;
        }
        self.dx[0] = [0.0; NS];
        for k in 0..n {
            let g = &self.gain[k];
            let x = &self.dx[k];
            let du: [f64; 3] = std::array::from_fn(|c| {
                self.ff[k][c] + (0..NS).map(|j| g[c][j] * x[j]).sum::<f64>()
            });
            self.du[k] = du;
            self.dx[k + 1] = self.advance(&self.dx[k], &du);
        }
    }

    /// Build the LQR right-hand side for the complementarity targets `xi` and solve;
    /// then the slack and multiplier steps.
    pub(super) fn direction(&mut self) {
        // bz = -r_p - W xi; gx = -G' Phi bz; gu = r_u.
        for v in self.gx.iter_mut() {
            *v = [0.0; NS];
        }
        for (i, ray) in self.rays.iter().enumerate() {
            let w = self.rw[i];
            let bz = -self.res_r[i] - w * self.xi_r[i];
            let pbz = bz / (w * w);
            for c in 0..3 {
                self.gx[ray.knot][ray.field + c] -= ray.g[c] * pbz;
            }
        }
        for (i, soc) in self.socs.iter().enumerate() {
            let sc = &self.sw[i];
            let wxi = mul4(&sc.w, &self.xi_s[i]);
            let r = &self.res_s[i];
            let bz = [
                -r[0] - wxi[0],
                -r[1] - wxi[1],
                -r[2] - wxi[2],
                -r[3] - wxi[3],
            ];
            let pbz = mul4(&sc.phi, &bz);
            // G' y = -(y1, y2, y3) on the field.
            for c in 0..3 {
                self.gx[soc.knot][soc.field + c] += pbz[c + 1];
            }
        }
        self.gu.copy_from_slice(&self.res_u);
        self.lqr_solve();
        // ds = -r_p - G dx, then dz = W^-1 (xi - W^-1 ds), which equals the
        // `Phi (G dx - bz)` the stage Hessians assumed but does not subtract large
        // numbers when a cone is nearly active (Phi of 1e10 and more).
        for (i, ray) in self.rays.iter().enumerate() {
            let gdx = dot3(&ray.g, &self.dx[ray.knot][ray.field..ray.field + 3]);
            let w = self.rw[i];
            let ds = -self.res_r[i] - gdx;
            self.dsr[i] = ds;
            self.dzr[i] = (self.xi_r[i] - ds / w) / w;
        }
        for (i, soc) in self.socs.iter().enumerate() {
            let d = &self.dx[soc.knot][soc.field..soc.field + 3];
            let r = &self.res_s[i];
            let ds = [-r[0], -r[1] + d[0], -r[2] + d[1], -r[3] + d[2]];
            let sc = &self.sw[i];
            let wids = mul4(&sc.winv, &ds);
            let t: [f64; 4] = std::array::from_fn(|c| self.xi_s[i][c] - wids[c]);
            self.dss[i] = ds;
            self.dzs[i] = mul4(&sc.winv, &t);
        }
        self.refine();
    }

    /// Iterative refinement of a direction. The slack and multiplier steps satisfy
    /// their equations exactly; what round-off leaves is the jerk part of the
    /// linearized stationarity, `rho = r du + B' dl + r_u`, with `dl` the costates
    /// of `Q dx + G' dz`. Late iterations scale some cones by 1e10 and more, and
    /// without this the dual residual stalls there. Each step solves the system for
    /// `rho` on the same factorization (then `ds = -G dx`, `dz = Phi G dx`).
    pub(super) fn refine(&mut self) {
        let n = self.n;
        for _ in 0..REFINE_STEPS {
            // Costates of Q dx + G' dz.
            for k in 0..=n {
                self.ref_dx[k] = std::array::from_fn(|i| self.qd[k][i] * self.dx[k][i]);
            }
            add_gt(
                &self.rays,
                &self.socs,
                &self.dzr,
                &self.dzs,
                &mut self.ref_dx,
            );
            let mut m = self.ref_dx[n];
            let (mut worst, mut scale): (f64, f64) = (0.0, f64::MIN_POSITIVE);
            for k in (0..n).rev() {
                let btm = self.bt(&m);
                for c in 0..3 {
                    let rdu = self.r * self.du[k][c];
                    let rho = rdu + btm[c] + self.res_u[k][c];
                    self.rho[k][c] = rho;
                    worst = worst.max(rho.abs());
                    scale = scale
                        .max(rdu.abs())
                        .max(btm[c].abs())
                        .max(self.res_u[k][c].abs());
                }
                if k > 0 {
                    let atm = self.at(&m);
                    m = std::array::from_fn(|i| self.ref_dx[k][i] + atm[i]);
                }
            }
            if worst <= 1e-14 * scale {
                return;
            }
            // Correction: the LQR with gx = 0, gu = rho.
            std::mem::swap(&mut self.dx, &mut self.ref_dx);
            std::mem::swap(&mut self.du, &mut self.ref_du);
            for g in self.gx.iter_mut() {
                *g = [0.0; NS];
            }
            self.gu.copy_from_slice(&self.rho);
            self.lqr_solve();
            std::mem::swap(&mut self.dx, &mut self.ref_dx);
            std::mem::swap(&mut self.du, &mut self.ref_du);
            for k in 0..n {
                for c in 0..3 {
                    self.du[k][c] += self.ref_du[k][c];
                }
            }
            for k in 0..=n {
                for i in 0..NS {
                    self.dx[k][i] += self.ref_dx[k][i];
                }
            }
            for (i, ray) in self.rays.iter().enumerate() {
                let gdx = dot3(&ray.g, &self.ref_dx[ray.knot][ray.field..ray.field + 3]);
                let w = self.rw[i];
                self.dsr[i] -= gdx;
                self.dzr[i] += gdx / (w * w);
            }
            for (i, soc) in self.socs.iter().enumerate() {
                let d = &self.ref_dx[soc.knot][soc.field..soc.field + 3];
                let gdx = [0.0, -d[0], -d[1], -d[2]];
                let dz = mul4(&self.sw[i].phi, &gdx);
                for c in 0..4 {
                    self.dss[i][c] -= gdx[c];
                    self.dzs[i][c] += dz[c];
                }
            }
        }
    }
}

/// Add `G' z` to the per-knot state vectors `out`: `zr` holds the rays'
/// multipliers, `zs` the cones'.
pub(super) fn add_gt(
    rays: &[Ray],
    socs: &[Soc],
    zr: &[f64],
    zs: &[[f64; 4]],
    out: &mut [[f64; NS]],
) {
    for (ray, z) in rays.iter().zip(zr) {
        for c in 0..3 {
            out[ray.knot][ray.field + c] += ray.g[c] * z;
        }
    }
    // G' y = -(y1, y2, y3) on the cone's field.
    for (soc, z) in socs.iter().zip(zs) {
        for c in 0..3 {
            out[soc.knot][soc.field + c] -= z[c + 1];
        }
    }
}
