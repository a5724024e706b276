//! A structure-exploiting primal-dual interior-point solver for the smoother's
//! problem, solving each Newton system by a Riccati recursion over the knots.
//!
//! # Formulation
//!
//! The decision variables are the jerks `u[k]` of the intervals `k = 0..N`; the
//! states `x[k] = (p[k] - p[0], v[k], a[k])` follow from them by the exact
//! triple-integrator rollout `x[k+1] = A x[k] + B u[k]`, so the dynamics hold to
//! round-off at every iterate. Every cone constraint of the problem touches the
//! state of one knot only, `G_k x[k] + s = h`, `s` in a nonnegative ray (half-spaces,
//! minimum speed along a direction, altitude bounds) or in a second-order cone of
//! dimension 4 (acceleration and speed cones). The objective is
//! `sum_k 1/2 x' Q_k x + q_k' x + 1/2 r |u[k]|^2` with a diagonal `Q_k`.
//!
//! # Method
//!
//! Infeasible-start Mehrotra predictor-corrector on the primal-dual conic KKT
//! conditions (as in CVXOPT's `coneqp`), with Nesterov-Todd scaling `W` of each cone.
//! The multipliers of the dynamics are never stored: the backward costate pass
//! `l[k] = Q_k x[k] + q_k + G_k' z_k + A' l[k+1]` makes the state part of the
//! stationarity residual zero, leaving the jerk part `r u[k] + B' l[k+1]`.
//!
//! Eliminating the slack and multiplier steps turns the Newton system into a
//! linear-quadratic regulator problem with stage Hessians `Q_k + G_k' W_k^-2 G_k`,
//! solved exactly by a Riccati recursion: one backward factorization per iteration
//! (9 x 9 value matrices, 3 x 3 Cholesky factors) and, for each right-hand side, one
//! backward and one forward pass. Its cost grows linearly in N with about a thousand
//! flops per knot, against a general sparse LDL factorization of the whole KKT
//! matrix. The jerk weight `r > 0` makes every 3 x 3 matrix to factor positive
//! definite, so no regularization is needed.
//!
//! The solver does not certify infeasibility and does not handle the hard terminal
//! equalities: [`super::Smoother`] hands such problems, and any problem this solver
//! fails to converge on, to Clarabel.

// Small dense kernels over fixed index ranges (state, axis, cone components) read
// best as index loops.
#![allow(clippy::needless_range_loop)]

mod cone;
mod newton;

use super::SmootherProblem;
use aeps_core::Vec3;
use aeps_core::predictor::Knot;
use cone::*;
use newton::add_gt;

/// State dimension: position (relative to the start), velocity, acceleration.
const NS: usize = 9;
const FP: usize = 0;
const FV: usize = 3;
const FA: usize = 6;
/// Most iterative-refinement steps per LQR solve.
const REFINE_STEPS: usize = 3;

type M9 = [[f64; NS]; NS];
type M39 = [[f64; NS]; 3];
type M4 = [[f64; 4]; 4];

/// A scalar constraint `g . x_field[k] + s = h`, `s >= 0`.
#[derive(Clone, Copy, Debug)]
struct Ray {
    knot: usize,
    field: usize,
    g: [f64; 3],
    h: f64,
}

/// A cone constraint `s = (t, x_field[k] - c)` in the second-order cone of R^4,
/// i.e. `G = (0; -I)`, `h = (t; -c)`.
#[derive(Clone, Copy, Debug)]
struct Soc {
    knot: usize,
    field: usize,
    t: f64,
    c: [f64; 3],
}

/// Nesterov-Todd scaling of one second-order cone: `W z = W^-1 s = lambda`.
#[derive(Clone, Copy, Debug, Default)]
struct SocScaling {
    w: M4,
    winv: M4,
    /// `W^-2`, the block `G' W^-2 G` takes its lower-right 3 x 3 part.
    phi: M4,
    lambda: [f64; 4],
}

/// Result of a structured solve.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct Outcome {
    /// Converged to the tolerances.
    pub converged: bool,
    /// Newton steps taken.
    pub iterations: u32,
    /// N + 1 knots of the last iterate (empty unless converged).
    pub knots: Vec<Knot>,
}

/// Tolerances and limits, from [`super::SmootherConfig`].
#[derive(Clone, Copy, Debug)]
pub(super) struct Settings {
    pub max_iter: u32,
    pub tol_gap: f64,
    pub tol_feas: f64,
    pub max_step_fraction: f64,
}

/// Whether the structured solver takes `pb` (it has no hard terminal equality).
pub(super) fn applies(pb: &SmootherProblem) -> bool {
    pb.terminal_position.is_none()
        && pb.terminal_velocity.is_none()
        && pb.terminal_acceleration.is_none()
}

/// Buffers reused between solves.
#[derive(Debug, Default)]
pub(super) struct Solver {
    n: usize,
    dt: f64,
    r: f64,
    x0: [f64; NS],
    qd: Vec<[f64; NS]>,
    ql: Vec<[f64; NS]>,
    rays: Vec<Ray>,
    socs: Vec<Soc>,
    // Iterate.
    u: Vec<[f64; 3]>,
    x: Vec<[f64; NS]>,
    rs: Vec<f64>,
    rz: Vec<f64>,
    ss: Vec<[f64; 4]>,
    sz: Vec<[f64; 4]>,
    // Scalings.
    rw: Vec<f64>,
    sw: Vec<SocScaling>,
    // Residuals.
    res_u: Vec<[f64; 3]>,
    res_r: Vec<f64>,
    res_s: Vec<[f64; 4]>,
    costate: Vec<[f64; NS]>,
    // Stage Hessians (knots 1..=N), then the Riccati factors of stages 0..N-1.
    hess: Vec<M9>,
    sk: Vec<M39>,
    chol: Vec<[[f64; 3]; 3]>,
    gain: Vec<M39>,
    ff: Vec<[f64; 3]>,
    // Right-hand sides and directions.
    gx: Vec<[f64; NS]>,
    gu: Vec<[f64; 3]>,
    dx: Vec<[f64; NS]>,
    du: Vec<[f64; 3]>,
    // Iterative refinement: the residual, and scratch for costates and corrections.
    rho: Vec<[f64; 3]>,
    ref_dx: Vec<[f64; NS]>,
    ref_du: Vec<[f64; 3]>,
    // Per-cone complementarity targets and steps (of the last direction).
    xi_r: Vec<f64>,
    xi_s: Vec<[f64; 4]>,
    dzr: Vec<f64>,
    dsr: Vec<f64>,
    dzs: Vec<[f64; 4]>,
    dss: Vec<[f64; 4]>,
}

impl Solver {
    /// Load the problem data.
    fn load(&mut self, pb: &SmootherProblem) {
        let n = pb.n;
        self.n = n;
        self.dt = pb.dt;
        self.r = 2.0 * pb.jerk_weight * pb.dt;
        let p0 = pb.start.position;
        let v0 = pb.start.velocity.to_array();
        let a0 = pb.start.acceleration.to_array();
        self.x0 = [0.0, 0.0, 0.0, v0[0], v0[1], v0[2], a0[0], a0[1], a0[2]];
        self.qd.clear();
        self.qd.resize(n + 1, [0.0; NS]);
        self.ql.clear();
        self.ql.resize(n + 1, [0.0; NS]);
        for w in &pb.waypoints {
            let t = (w.position - p0).to_array();
            for c in 0..3 {
                self.qd[w.knot][FP + c] += 2.0 * w.weight;
                self.ql[w.knot][FP + c] -= 2.0 * w.weight * t[c];
            }
        }
        if let Some((v, w)) = pb.terminal_velocity_target {
            let v = v.to_array();
            for c in 0..3 {
                self.qd[n][FV + c] += 2.0 * w;
                self.ql[n][FV + c] -= 2.0 * w * v[c];
            }
        }
        self.rays.clear();
        for hs in &pb.half_spaces {
            // n . (p0 + x_p) >= d  <=>  -n . x_p + s = n . p0 - d.
            self.rays.push(Ray {
                knot: hs.knot,
                field: FP,
                g: (-hs.normal).to_array(),
                h: hs.normal.dot(p0) - hs.offset_m,
            });
        }
        if let Some(ms) = &pb.min_speed {
            for k in ms.from_knot..=n {
                self.rays.push(Ray {
                    knot: k,
                    field: FV,
                    g: (-ms.direction).to_array(),
                    h: -ms.speed_mps,
                });
            }
        }
        if let Some(z) = pb.z_min {
            for k in 1..=n {
                self.rays.push(Ray {
                    knot: k,
                    field: FP,
                    g: [0.0, 0.0, -1.0],
                    h: p0.z - z,
                });
            }
        }
        if let Some(z) = pb.z_max {
            for k in 1..=n {
                self.rays.push(Ray {
                    knot: k,
                    field: FP,
                    g: [0.0, 0.0, 1.0],
                    h: z - p0.z,
                });
            }
        }
        self.socs.clear();
        if let Some(lim) = &pb.accel_limit {
            let c = pb.accel_center.to_array();
            for (k, &t) in lim.iter().enumerate().skip(1) {
                self.socs.push(Soc {
                    knot: k,
                    field: FA,
                    t,
                    c,
                });
            }
        }
        if let Some(v_max) = pb.max_speed {
            for k in 1..=n {
                self.socs.push(Soc {
                    knot: k,
                    field: FV,
                    t: v_max,
                    c: [0.0; 3],
                });
            }
        }
        let (nr, nq) = (self.rays.len(), self.socs.len());
        for v in [
            &mut self.rs,
            &mut self.rz,
            &mut self.rw,
            &mut self.res_r,
            &mut self.xi_r,
            &mut self.dzr,
            &mut self.dsr,
        ] {
            v.clear();
            v.resize(nr, 0.0);
        }
        for v in [
            &mut self.ss,
            &mut self.sz,
            &mut self.res_s,
            &mut self.xi_s,
            &mut self.dzs,
            &mut self.dss,
        ] {
            v.clear();
            v.resize(nq, [0.0; 4]);
        }
        self.sw.clear();
        self.sw.resize(nq, SocScaling::default());
        for v in [
            &mut self.u,
            &mut self.gu,
            &mut self.du,
            &mut self.res_u,
            &mut self.rho,
            &mut self.ref_du,
        ] {
            v.clear();
            v.resize(n, [0.0; 3]);
        }
        for v in [
            &mut self.x,
            &mut self.gx,
            &mut self.dx,
            &mut self.costate,
            &mut self.ref_dx,
        ] {
            v.clear();
            v.resize(n + 1, [0.0; NS]);
        }
        self.hess.clear();
        self.hess.resize(n + 1, [[0.0; NS]; NS]);
        self.sk.clear();
        self.sk.resize(n, [[0.0; NS]; 3]);
        self.gain.clear();
        self.gain.resize(n, [[0.0; NS]; 3]);
        self.chol.clear();
        self.chol.resize(n, [[0.0; 3]; 3]);
        self.ff.clear();
        self.ff.resize(n, [0.0; 3]);
    }

    /// `x_next = A x + B u` (exact triple integrator, per axis).
    fn advance(&self, x: &[f64; NS], u: &[f64; 3]) -> [f64; NS] {
        let dt = self.dt;
        let (h2, h3) = (dt * dt / 2.0, dt * dt * dt / 6.0);
        let mut o = [0.0; NS];
        for c in 0..3 {
            let (p, v, a) = (x[FP + c], x[FV + c], x[FA + c]);
            o[FP + c] = p + dt * v + h2 * a + h3 * u[c];
            o[FV + c] = v + dt * a + h2 * u[c];
            o[FA + c] = a + dt * u[c];
        }
        o
    }

    /// `A' y`.
    fn at(&self, y: &[f64; NS]) -> [f64; NS] {
        let dt = self.dt;
        let h2 = dt * dt / 2.0;
        let mut o = [0.0; NS];
        for c in 0..3 {
            o[FP + c] = y[FP + c];
            o[FV + c] = y[FV + c] + dt * y[FP + c];
            o[FA + c] = y[FA + c] + dt * y[FV + c] + h2 * y[FP + c];
        }
        o
    }

    /// `B' y`.
    fn bt(&self, y: &[f64; NS]) -> [f64; 3] {
        let dt = self.dt;
        let (h2, h3) = (dt * dt / 2.0, dt * dt * dt / 6.0);
        let mut o = [0.0; 3];
        for (c, oc) in o.iter_mut().enumerate() {
            *oc = h3 * y[FP + c] + h2 * y[FV + c] + dt * y[FA + c];
        }
        o
    }

    /// States from the jerks.
    fn rollout(&mut self) {
        self.x[0] = self.x0;
        for k in 0..self.n {
            self.x[k + 1] = self.advance(&self.x[k], &self.u[k]);
        }
    }

    /// Residuals at the current iterate; returns (primal, dual, gap, primal cost)
    /// with the primal and dual residuals relative to the data's scale.
    fn residuals(&mut self) -> (f64, f64, f64, f64) {
        let n = self.n;
        // Primal: G x + s - h.
        let mut pres: f64 = 0.0;
        let mut hscale: f64 = 1.0;
        for (i, ray) in self.rays.iter().enumerate() {
            let x = &self.x[ray.knot][ray.field..ray.field + 3];
            let r = dot3(&ray.g, x) + self.rs[i] - ray.h;
            self.res_r[i] = r;
            pres = pres.max(r.abs());
            hscale = hscale.max(ray.h.abs()).max(self.rs[i].abs());
        }
        for (i, soc) in self.socs.iter().enumerate() {
            let x = &self.x[soc.knot][soc.field..soc.field + 3];
            let s = &self.ss[i];
            let r = [
                s[0] - soc.t,
                s[1] - x[0] + soc.c[0],
                s[2] - x[1] + soc.c[1],
                s[3] - x[2] + soc.c[2],
            ];
            self.res_s[i] = r;
            pres = r.iter().fold(pres, |m, v| m.max(v.abs()));
            hscale = hscale.max(soc.t.abs()).max(s[0].abs());
        }
        // Costate pass: l[k] = Q x + q + G' z + A' l[k+1].
        for c in self.costate.iter_mut() {
            *c = [0.0; NS];
        }
        add_gt(
            &self.rays,
            &self.socs,
            &self.rz,
            &self.sz,
            &mut self.costate,
        );
        let mut pcost = 0.0;
        let mut qscale: f64 = 1.0;
        for k in 1..=n {
            for i in 0..NS {
                let x = self.x[k][i];
                pcost += 0.5 * self.qd[k][i] * x * x + self.ql[k][i] * x;
                qscale = qscale.max(self.ql[k][i].abs());
                self.costate[k][i] += self.qd[k][i] * x + self.ql[k][i];
            }
        }
        for k in (1..n).rev() {
            let next = self.at(&self.costate[k + 1]);
            for (c, v) in self.costate[k].iter_mut().zip(next) {
                *c += v;
            }
        }
        let mut dres: f64 = 0.0;
        for k in 0..n {
            let btl = self.bt(&self.costate[k + 1]);
            for c in 0..3 {
                let ru = self.r * self.u[k][c];
                pcost += 0.5 * ru * self.u[k][c];
                self.res_u[k][c] = ru + btl[c];
                dres = dres.max(self.res_u[k][c].abs());
                qscale = qscale.max(ru.abs()).max(btl[c].abs());
            }
        }
        let gap = self
            .rs
            .iter()
            .zip(&self.rz)
            .map(|(s, z)| s * z)
            .sum::<f64>()
            + self
                .ss
                .iter()
                .zip(&self.sz)
                .map(|(s, z)| dot4(s, z))
                .sum::<f64>();
        (pres / hscale, dres / qscale, gap, pcost)
    }

    /// Largest step in `[0, 1]` keeping `s` and `z` in their cones.
    fn max_step(&self) -> f64 {
        let mut a: f64 = 1.0;
        for i in 0..self.rays.len() {
            for (x, d) in [(self.rs[i], self.dsr[i]), (self.rz[i], self.dzr[i])] {
                if d < 0.0 {
                    a = a.min(-x / d);
                }
            }
        }
        for i in 0..self.socs.len() {
            a = soc_step(&self.ss[i], &self.dss[i], a);
            a = soc_step(&self.sz[i], &self.dzs[i], a);
        }
        a
    }

    /// Starting point: the solution with identity scaling, shifted into the cones.
    fn initialize(&mut self) {
        let n = self.n;
        for u in self.u.iter_mut() {
            *u = [0.0; 3];
        }
        self.rollout();
        self.factor(true);
        // Gradient at the free response of 1/2 x'Qx + q'x + 1/2 |G x - h|^2.
        for k in 0..=n {
            for i in 0..NS {
                self.gx[k][i] = self.qd[k][i] * self.x[k][i] + self.ql[k][i];
            }
        }
        self.gx[0] = [0.0; NS];
        for ray in &self.rays {
            let x = &self.x[ray.knot][ray.field..ray.field + 3];
            let e = dot3(&ray.g, x) - ray.h;
            for c in 0..3 {
                self.gx[ray.knot][ray.field + c] += ray.g[c] * e;
            }
        }
        for soc in &self.socs {
            let x = &self.x[soc.knot][soc.field..soc.field + 3];
            // G x - h = (-t, -x + c); G' e = -(e1, e2, e3).
            for c in 0..3 {
                let e = -x[c] + soc.c[c];
                self.gx[soc.knot][soc.field + c] -= e;
            }
        }
        for g in self.gu.iter_mut() {
            *g = [0.0; 3];
        }
        self.lqr_solve();
        for k in 0..n {
            self.u[k] = self.du[k];
        }
        self.rollout();
        // s = h - G x and z = G x - h, each shifted into its cones (CVXOPT's rule).
        let (mut s_lo, mut z_lo) = (f64::INFINITY, f64::INFINITY);
        let mut s_norm: f64 = 0.0;
        for (i, ray) in self.rays.iter().enumerate() {
            let x = &self.x[ray.knot][ray.field..ray.field + 3];
            let s = ray.h - dot3(&ray.g, x);
            self.rs[i] = s;
            self.rz[i] = -s;
            s_lo = s_lo.min(s);
            z_lo = z_lo.min(-s);
            s_norm = s_norm.max(s.abs());
        }
        for (i, soc) in self.socs.iter().enumerate() {
            let x = &self.x[soc.knot][soc.field..soc.field + 3];
            let s = [soc.t, x[0] - soc.c[0], x[1] - soc.c[1], x[2] - soc.c[2]];
            let z = s.map(|v| -v);
            s_lo = s_lo.min(soc_min_eig(&s));
            z_lo = z_lo.min(soc_min_eig(&z));
            s_norm = s.iter().fold(s_norm, |m, v| m.max(v.abs()));
            self.ss[i] = s;
            self.sz[i] = z;
        }
        let shift = |lo: f64, norm: f64| {
            if lo <= 1e-8 * norm.max(1.0) {
                1.0 - lo
            } else {
                0.0
            }
        };
        let (ds, dz) = (shift(s_lo, s_norm), shift(z_lo, s_norm));
        for i in 0..self.rays.len() {
            self.rs[i] += ds;
            self.rz[i] += dz;
        }
        for i in 0..self.socs.len() {
            self.ss[i][0] += ds;
            self.sz[i][0] += dz;
        }
    }

    /// Scalings at the current iterate; false if an iterate left its cone.
    fn scale(&mut self) -> bool {
        for i in 0..self.rays.len() {
            let (s, z) = (self.rs[i], self.rz[i]);
            if !(s > 0.0 && z > 0.0) {
                return false;
            }
            self.rw[i] = (s / z).sqrt();
        }
        for i in 0..self.socs.len() {
            match soc_scaling(&self.ss[i], &self.sz[i]) {
                Some(sc) => self.sw[i] = sc,
                None => return false,
            }
        }
        true
    }

    /// Solve `pb`. The caller checked [`applies`].
    pub(super) fn solve(&mut self, pb: &SmootherProblem, set: &Settings) -> Outcome {
        self.load(pb);
        let n = self.n;
        let degree = (self.rays.len() + self.socs.len()) as f64;
        self.initialize();
        let mut iterations = 0;
        loop {
            let (pres, dres, gap, pcost) = self.residuals();
            let all_finite = pres.is_finite() && dres.is_finite() && gap.is_finite();
            if !all_finite {
                return self.outcome(false, iterations, pb);
            }
            let gap_ok = gap <= set.tol_gap || gap <= set.tol_gap * pcost.abs();
            if pres <= set.tol_feas && dres <= set.tol_feas && gap_ok {
                return self.outcome(true, iterations, pb);
            }
            if iterations >= set.max_iter || !self.scale() {
                return self.outcome(false, iterations, pb);
            }
            iterations += 1;
            self.factor(false);
            if degree == 0.0 {
                // Unconstrained: one Newton step is exact.
                self.direction();
                for k in 0..n {
                    for c in 0..3 {
                        self.u[k][c] += self.du[k][c];
                    }
                }
                self.rollout();
                continue;
            }
            // Predictor: xi = -lambda.
            for i in 0..self.rays.len() {
                self.xi_r[i] = -(self.rs[i] * self.rz[i]).sqrt();
            }
            for i in 0..self.socs.len() {
                self.xi_s[i] = self.sw[i].lambda.map(|v| -v);
            }
            self.direction();
            let alpha_aff = self.max_step();
            let mu = gap / degree;
            let sigma = (1.0 - alpha_aff).powi(3).clamp(0.0, 1.0);
            // Corrector: xi = lambda \ (sigma mu e - lambda o lambda - (W^-1 ds) o (W dz)).
            for i in 0..self.rays.len() {
                let w = self.rw[i];
                let l = (self.rs[i] * self.rz[i]).sqrt();
                let aff = (self.dsr[i] / w) * (self.dzr[i] * w);
                self.xi_r[i] = (sigma * mu - l * l - aff) / l;
            }
            for i in 0..self.socs.len() {
                let sc = &self.sw[i];
                let a = soc_prod(&mul4(&sc.winv, &self.dss[i]), &mul4(&sc.w, &self.dzs[i]));
                let l = sc.lambda;
                let ll = soc_prod(&l, &l);
                let v = [
                    sigma * mu - ll[0] - a[0],
                    -ll[1] - a[1],
                    -ll[2] - a[2],
                    -ll[3] - a[3],
                ];
                self.xi_s[i] = soc_div(&l, &v);
            }
            self.direction();
            let alpha = (set.max_step_fraction * self.max_step()).min(1.0);
            if !(alpha > 1e-10) {
                return self.outcome(false, iterations, pb);
            }
            for k in 0..n {
                for c in 0..3 {
                    self.u[k][c] += alpha * self.du[k][c];
                }
            }
            self.rollout();
            for i in 0..self.rays.len() {
                self.rs[i] += alpha * self.dsr[i];
                self.rz[i] += alpha * self.dzr[i];
            }
            for i in 0..self.socs.len() {
                for c in 0..4 {
                    self.ss[i][c] += alpha * self.dss[i][c];
                    self.sz[i][c] += alpha * self.dzs[i][c];
                }
            }
        }
    }

    fn outcome(&self, converged: bool, iterations: u32, pb: &SmootherProblem) -> Outcome {
        let knots = if converged {
            let p0 = pb.start.position;
            self.x
                .iter()
                .enumerate()
                .map(|(k, x)| Knot {
                    t_s: pb.start.t_s + k as f64 * pb.dt,
                    position: p0 + Vec3::new(x[FP], x[FP + 1], x[FP + 2]),
                    velocity: Vec3::new(x[FV], x[FV + 1], x[FV + 2]),
                    acceleration: Vec3::new(x[FA], x[FA + 1], x[FA + 2]),
                })
                .collect()
        } else {
            Vec::new()
        };
        Outcome {
            converged,
            iterations,
            knots,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn interior(seed: u64) -> [f64; 4] {
        // A deterministic spread of interior points.
        let f = |i: u64| (((seed * 7919 + i * 104_729) % 1000) as f64 / 500.0) - 1.0;
        let x1 = [f(1), f(2), f(3)];
        let r = (x1[0] * x1[0] + x1[1] * x1[1] + x1[2] * x1[2]).sqrt();
        [r + 0.05 + (f(4) + 1.0), x1[0], x1[1], x1[2]]
    }

    #[test]
    fn nt_scaling_maps_z_and_s_to_the_same_point() {
        for seed in 0..50 {
            let s = interior(seed);
            let z = interior(seed + 1000);
            let sc = soc_scaling(&s, &z).unwrap();
            let wz = mul4(&sc.w, &z);
            let wis = mul4(&sc.winv, &s);
            for i in 0..4 {
                assert!((wz[i] - wis[i]).abs() < 1e-10, "{wz:?} vs {wis:?}");
                for j in 0..4 {
                    let id: f64 = (0..4).map(|k| sc.w[i][k] * sc.winv[k][j]).sum();
                    let want = if i == j { 1.0 } else { 0.0 };
                    assert!((id - want).abs() < 1e-10);
                    assert!((sc.w[i][j] - sc.w[j][i]).abs() < 1e-12);
                }
            }
            assert!(soc_min_eig(&sc.lambda) > 0.0);
        }
    }

    #[test]
    fn jordan_division_inverts_the_product() {
        let l = interior(3);
        let v = [0.3, -1.0, 0.5, 2.0];
        let u = soc_div(&l, &v);
        let back = soc_prod(&l, &u);
        for i in 0..4 {
            assert!((back[i] - v[i]).abs() < 1e-12);
        }
    }

    #[test]
    fn soc_step_stops_on_the_boundary() {
        for seed in 0..50 {
            let x = interior(seed);
            let d = interior(seed + 500).map(|v| -v * 3.0);
            let a = soc_step(&x, &d, 10.0);
            let y: [f64; 4] = std::array::from_fn(|i| x[i] + a * d[i]);
            if a < 10.0 {
                assert!(soc_min_eig(&y).abs() < 1e-9, "{y:?}");
            }
            for t in [0.25, 0.5, 0.99] {
                let y: [f64; 4] = std::array::from_fn(|i| x[i] + t * a * d[i]);
                assert!(soc_min_eig(&y) > -1e-12);
            }
        }
    }

    #[test]
    fn cholesky_solves() {
        let m = [[4.0, 1.0, 0.5], [1.0, 3.0, 0.2], [0.5, 0.2, 2.0]];
        let l = chol3(&m);
        let x = chol3_solve(&l, [1.0, 2.0, 3.0]);
        for (row, b) in m.iter().zip([1.0, 2.0, 3.0]) {
            assert!((row[0] * x[0] + row[1] * x[1] + row[2] * x[2] - b).abs() < 1e-12);
        }
    }
}
