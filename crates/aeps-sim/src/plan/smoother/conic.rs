//! The Clarabel formulation of the smoothing problem (positions and accelerations
//! as the decision vector; see the module documentation) and the solver kept
//! between solves.

use crate::plan::smoother::{
    SmootherMethod, SmootherProblem, SmootherSolution, SmootherStatus, failed,
};
use aeps_core::Vec3;
use aeps_core::predictor::Knot;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SecondOrderConeT, SolverStatus,
    SupportedConeT, ZeroConeT,
};

/// Decision-vector index of field `f` (`FP` position, `FA` acceleration), component
/// `c`, knot `k >= 1`.
#[inline]
fn col(k: usize, f: usize, c: usize) -> usize {
    6 * (k - 1) + f + c
}
const FP: usize = 0;
const FA: usize = 3;
/// Variables per knot.
const NX: usize = 6;

/// A term `coef * field_c[knot]` of a linear expression; knot 0 is a constant.
#[derive(Clone, Copy, Debug)]
struct Term {
    knot: usize,
    field: usize,
    c: usize,
    coef: f64,
}

const fn term(knot: usize, field: usize, c: usize, coef: f64) -> Term {
    Term {
        knot,
        field,
        c,
        coef,
    }
}

/// `dt * v[k]` (component `c`, `k >= 1`) in the position/acceleration variables:
/// `p[k+1] - p[k] - dt^2 (a[k]/3 + a[k+1]/6)` for `k < N` and
/// `p[N] - p[N-1] + dt^2 (a[N-1]/6 + a[N]/3)` at the last knot.
fn velocity_terms(k: usize, n: usize, c: usize, dt: f64) -> [Term; 4] {
    let h = dt * dt;
    if k < n {
        [
            term(k + 1, FP, c, 1.0),
            term(k, FP, c, -1.0),
            term(k, FA, c, -h / 3.0),
            term(k + 1, FA, c, -h / 6.0),
        ]
    } else {
        [
            term(k, FP, c, 1.0),
            term(k - 1, FP, c, -1.0),
            term(k - 1, FA, c, h / 6.0),
            term(k, FA, c, h / 3.0),
        ]
    }
}

/// Counts of constraint rows by cone, in the order given to Clarabel.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
struct ConeLayout {
    zero: usize,
    nonneg: usize,
    soc4: usize,
}

/// Reusable buffers for the problem data.
#[derive(Debug, Default)]
struct Workspace {
    /// Start position and acceleration (the knot-0 constants).
    start: [[f64; 3]; 2],
    // A row by row (CSR), then transposed to CSC.
    row_ptr: Vec<usize>,
    row_col: Vec<usize>,
    row_val: Vec<f64>,
    row_const: f64,
    b: Vec<f64>,
    a_colptr: Vec<usize>,
    a_rowval: Vec<usize>,
    a_nzval: Vec<f64>,
    next: Vec<usize>,
    // P as (col, row, value) triplets of the upper triangle, then CSC.
    p_trip: Vec<(usize, usize, f64)>,
    p_colptr: Vec<usize>,
    p_rowval: Vec<usize>,
    p_nzval: Vec<f64>,
    q: Vec<f64>,
    layout: ConeLayout,
    cones: Vec<SupportedConeT<f64>>,
}

impl Workspace {
    /// Value of a knot-0 term.
    fn constant(&self, t: &Term) -> f64 {
        let field = if t.field == FP { 0 } else { 1 };
        t.coef * self.start[field][t.c]
    }

    /// Add terms of the expression `e(x)` whose slack is `s = e(x)`: Clarabel's
    /// `A x + s = b` takes `-coef` in A and the constant part in b.
    fn add(&mut self, terms: &[Term]) {
        for t in terms {
            if t.knot == 0 {
                self.row_const += self.constant(t);
            } else {
                self.row_col.push(col(t.knot, t.field, t.c));
                self.row_val.push(-t.coef);
            }
        }
    }

    /// Close the current row, adding `constant` to its expression.
    fn end_row(&mut self, constant: f64) {
        self.b.push(self.row_const + constant);
        self.row_const = 0.0;
        self.row_ptr.push(self.row_col.len());
    }

    /// Add `w * (sum terms + constant)^2` to the objective `1/2 x'Px + q'x`.
    fn add_square(&mut self, terms: &[Term], constant: f64, w: f64) {
        let mut e0 = constant;
        for t in terms.iter().filter(|t| t.knot == 0) {
            e0 += self.constant(t);
        }
        for (i, ti) in terms.iter().enumerate().filter(|(_, t)| t.knot > 0) {
            let ci = col(ti.knot, ti.field, ti.c);
            self.q[ci] += 2.0 * w * ti.coef * e0;
            for tj in terms[i..].iter().filter(|t| t.knot > 0) {
                let cj = col(tj.knot, tj.field, tj.c);
                let v = 2.0 * w * ti.coef * tj.coef;
                self.p_trip.push((ci.max(cj), ci.min(cj), v));
            }
        }
    }

    /// Fill P, q, A, b and the cones for `pb`.
    fn assemble(&mut self, pb: &SmootherProblem) {
        let nv = NX * pb.n;
        // Positions are solved relative to the start, so the data (and Clarabel's
        // stopping tests) do not depend on where the world origin is.
        self.start = [[0.0; 3], pb.start.acceleration.to_array()];
        self.row_ptr.clear();
        self.row_ptr.push(0);
        self.row_col.clear();
        self.row_val.clear();
        self.row_const = 0.0;
        self.b.clear();
        let zero = self.zero_cone_rows(pb);
        let nonneg = self.nonneg_cone_rows(pb);
        let soc4 = self.second_order_cone_rows(pb);
        self.layout = ConeLayout { zero, nonneg, soc4 };
        self.cones.clear();
        self.cones.push(ZeroConeT(zero));
        if nonneg > 0 {
            self.cones.push(NonnegativeConeT(nonneg));
        }
        self.cones.extend((0..soc4).map(|_| SecondOrderConeT(4)));
        self.transpose_a(nv);
        self.objective(pb);
    }

    /// The zero-cone rows (dynamics, hard terminal states); returns their count.
    fn zero_cone_rows(&mut self, pb: &SmootherProblem) -> usize {
        let (n, dt) = (pb.n, pb.dt);
        let h = dt * dt;
        let p0 = pb.start.position;
        let v0 = pb.start.velocity.to_array();
        // Zero cone. The dynamics with the velocity eliminated: the first interval
        // `p[1] - dt^2 a[1]/6 = p[0] + dt v[0] + dt^2 a[0]/3`, then the cubic-spline
        // relations `p[k+1] - 2 p[k] + p[k-1] = dt^2 (a[k-1] + 4 a[k] + a[k+1]) / 6`.
        for (c, v0c) in v0.into_iter().enumerate() {
            self.add(&[
                term(1, FP, c, 1.0),
                term(1, FA, c, -h / 6.0),
                term(0, FP, c, -1.0),
                term(0, FA, c, -h / 3.0),
            ]);
            self.end_row(-dt * v0c);
        }
        for k in 1..n {
            for c in 0..3 {
                self.add(&[
                    term(k + 1, FP, c, 1.0),
                    term(k, FP, c, -2.0),
                    term(k - 1, FP, c, 1.0),
                    term(k - 1, FA, c, -h / 6.0),
                    term(k, FA, c, -4.0 * h / 6.0),
                    term(k + 1, FA, c, -h / 6.0),
                ]);
                self.end_row(0.0);
            }
        }
        if let Some(p) = pb.terminal_position {
            for (c, pc) in (p - p0).to_array().into_iter().enumerate() {
                self.add(&[term(n, FP, c, 1.0)]);
                self.end_row(-pc);
            }
        }
        if let Some(v) = pb.terminal_velocity {
            for (c, vc) in v.to_array().into_iter().enumerate() {
                self.add(&velocity_terms(n, n, c, dt));
                self.end_row(-dt * vc);
            }
        }
        if let Some(a) = pb.terminal_acceleration {
            for (c, ac) in a.to_array().into_iter().enumerate() {
                self.add(&[term(n, FA, c, 1.0)]);
                self.end_row(-ac);
            }
        }
        self.b.len()
    }

    /// The nonnegative-cone rows (half-spaces, minimum speed, altitude bounds);
    /// returns their count.
    fn nonneg_cone_rows(&mut self, pb: &SmootherProblem) -> usize {
        let (n, dt) = (pb.n, pb.dt);
        let p0 = pb.start.position;
        let zero = self.b.len();
        // Nonnegative cone.
        for hs in &pb.half_spaces {
            let nn = hs.normal.to_array();
            self.add(&[
                term(hs.knot, FP, 0, nn[0]),
                term(hs.knot, FP, 1, nn[1]),
                term(hs.knot, FP, 2, nn[2]),
            ]);
            self.end_row(hs.normal.dot(p0) - hs.offset_m);
        }
        if let Some(ms) = &pb.min_speed {
            let d = ms.direction.to_array();
            for k in ms.from_knot..=n {
                for (c, dc) in d.into_iter().enumerate() {
                    let mut t = velocity_terms(k, n, c, dt);
                    t.iter_mut().for_each(|t| t.coef *= dc);
                    self.add(&t);
                }
                self.end_row(-dt * ms.speed_mps);
            }
        }
        if let Some(z) = pb.z_min {
            for k in 1..=n {
                self.add(&[term(k, FP, 2, 1.0)]);
                self.end_row(p0.z - z);
            }
        }
        if let Some(z) = pb.z_max {
            for k in 1..=n {
                self.add(&[term(k, FP, 2, -1.0)]);
                self.end_row(z - p0.z);
            }
        }
        self.b.len() - zero
    }

    /// The second-order-cone rows (acceleration and speed cones); returns the
    /// number of cones.
    fn second_order_cone_rows(&mut self, pb: &SmootherProblem) -> usize {
        let (n, dt) = (pb.n, pb.dt);
        // Second-order cones: s = (a_max, a - c) and dt (v_max, v).
        let mut soc4 = 0;
        if let Some(lim) = &pb.accel_limit {
            let center = pb.accel_center.to_array();
            for (k, &a_max) in lim.iter().enumerate().skip(1) {
                self.end_row(a_max);
                for (c, cc) in center.into_iter().enumerate() {
                    self.add(&[term(k, FA, c, 1.0)]);
                    self.end_row(-cc);
                }
                soc4 += 1;
            }
        }
        if let Some(v_max) = pb.max_speed {
            for k in 1..=n {
                self.end_row(dt * v_max);
                for c in 0..3 {
                    self.add(&velocity_terms(k, n, c, dt));
                    self.end_row(0.0);
                }
                soc4 += 1;
            }
        }
        soc4
    }

    /// A in compressed columns from its rows.
    fn transpose_a(&mut self, nv: usize) {
        // Transpose A (CSR -> CSC) by counting sort; rows stay sorted per column.
        let m = self.b.len();
        self.a_colptr.clear();
        self.a_colptr.resize(nv + 1, 0);
        for &c in &self.row_col {
            self.a_colptr[c + 1] += 1;
        }
        for j in 0..nv {
            self.a_colptr[j + 1] += self.a_colptr[j];
        }
        let nnz = self.row_col.len();
        self.a_rowval.clear();
        self.a_rowval.resize(nnz, 0);
        self.a_nzval.clear();
        self.a_nzval.resize(nnz, 0.0);
        self.next.clear();
        self.next.extend_from_slice(&self.a_colptr[..nv]);
        for r in 0..m {
            for i in self.row_ptr[r]..self.row_ptr[r + 1] {
                let c = self.row_col[i];
                let dst = self.next[c];
                self.a_rowval[dst] = r;
                self.a_nzval[dst] = self.row_val[i];
                self.next[c] += 1;
            }
        }
    }

    /// The objective: P (upper triangle, compressed columns) and q.
    fn objective(&mut self, pb: &SmootherProblem) {
        let (n, dt) = (pb.n, pb.dt);
        let h = dt * dt;
        let nv = NX * n;
        let p0 = pb.start.position;
        // P = 2 x Hessian of J (upper triangle) and q. Every diagonal entry and the
        // terminal-velocity block are kept, zero or not, so the pattern of P depends
        // on N alone.
        self.q.clear();
        self.q.resize(nv, 0.0);
        self.p_trip.clear();
        self.p_trip.extend((0..nv).map(|j| (j, j, 0.0)));
        let wj = pb.jerk_weight / dt;
        for k in 0..n {
            for c in 0..3 {
                self.add_square(&[term(k + 1, FA, c, 1.0), term(k, FA, c, -1.0)], 0.0, wj);
            }
        }
        for w in &pb.waypoints {
            for (c, tc) in (w.position - p0).to_array().into_iter().enumerate() {
                self.add_square(&[term(w.knot, FP, c, 1.0)], -tc, w.weight);
            }
        }
        let (v_target, w_v) = pb.terminal_velocity_target.unwrap_or((Vec3::ZERO, 0.0));
        for (c, vc) in v_target.to_array().into_iter().enumerate() {
            self.add_square(&velocity_terms(n, n, c, dt), -dt * vc, w_v / h);
        }
        self.p_trip.sort_unstable_by_key(|&(c, r, _)| (c, r));
        self.p_colptr.clear();
        self.p_colptr.resize(nv + 1, 0);
        self.p_rowval.clear();
        self.p_nzval.clear();
        let mut last = None;
        for &(c, r, v) in &self.p_trip {
            if last == Some((c, r)) {
                if let Some(x) = self.p_nzval.last_mut() {
                    *x += v;
                }
            } else {
                self.p_rowval.push(r);
                self.p_nzval.push(v);
                self.p_colptr[c + 1] += 1;
                last = Some((c, r));
            }
        }
        for j in 0..nv {
            self.p_colptr[j + 1] += self.p_colptr[j];
        }
    }
    fn p_matrix(&self) -> CscMatrix<f64> {
        let nv = self.q.len();
        CscMatrix::new(
            nv,
            nv,
            self.p_colptr.clone(),
            self.p_rowval.clone(),
            self.p_nzval.clone(),
        )
    }

    fn a_matrix(&self) -> CscMatrix<f64> {
        CscMatrix::new(
            self.b.len(),
            self.q.len(),
            self.a_colptr.clone(),
            self.a_rowval.clone(),
            self.a_nzval.clone(),
        )
    }
}

/// A Clarabel solver kept between solves with the pattern it was built for.
struct Cached {
    solver: DefaultSolver<f64>,
    layout: ConeLayout,
    p_colptr: Vec<usize>,
    p_rowval: Vec<usize>,
    a_colptr: Vec<usize>,
    a_rowval: Vec<usize>,
}

impl Cached {
    fn matches(&self, ws: &Workspace) -> bool {
        self.layout == ws.layout
            && self.p_colptr == ws.p_colptr
            && self.p_rowval == ws.p_rowval
            && self.a_colptr == ws.a_colptr
            && self.a_rowval == ws.a_rowval
    }
}

/// Clarabel with the buffers and the solver it reuses between solves of problems
/// with the same structure.
pub(super) struct Clarabel {
    settings: DefaultSettings<f64>,
    ws: Workspace,
    cached: Option<Cached>,
}

impl Clarabel {
    /// Clarabel with `settings`.
    pub(super) fn new(settings: DefaultSettings<f64>) -> Self {
        Clarabel {
            settings,
            ws: Workspace::default(),
            cached: None,
        }
    }
    /// Whether a solver is kept for reuse.
    pub(super) fn has_cached_solver(&self) -> bool {
        self.cached.is_some()
    }
    /// Solve `problem` on Clarabel, reusing the solver when the problem has the
    /// structure of the previous one; a reduced-accuracy solution counts only when
    /// its violation is within `accept_violation`.
    pub(super) fn solve(
        &mut self,
        problem: &SmootherProblem,
        accept_violation: f64,
    ) -> SmootherSolution {
        self.ws.assemble(problem);
        let ws = &self.ws;
        let reused = match &mut self.cached {
            Some(c) if c.matches(ws) => c
                .solver
                .update_data(&ws.p_nzval, &ws.q, &ws.a_nzval, &ws.b)
                .is_ok(),
            _ => false,
        };
        if !reused {
            self.cached = None;
            let p = ws.p_matrix();
            let a = ws.a_matrix();
            match DefaultSolver::new(&p, &ws.q, &a, &ws.b, &ws.cones, self.settings.clone()) {
                Ok(solver) => {
                    self.cached = Some(Cached {
                        solver,
                        layout: ws.layout,
                        p_colptr: p.colptr,
                        p_rowval: p.rowval,
                        a_colptr: a.colptr,
                        a_rowval: a.rowval,
                    });
                }
                Err(_) => return failed(SmootherStatus::NumericalError, 0),
            }
        }
        let Some(cached) = self.cached.as_mut() else {
            return failed(SmootherStatus::NumericalError, 0);
        };
        let solver = &mut cached.solver;
        solver.solve();
        let sol = &solver.solution;
        let iterations = sol.iterations;
        let status = match sol.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => SmootherStatus::Solved,
            SolverStatus::MaxIterations | SolverStatus::MaxTime => SmootherStatus::MaxIterations,
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                SmootherStatus::Infeasible
            }
            _ => SmootherStatus::NumericalError,
        };
        if !matches!(
            status,
            SmootherStatus::Solved | SmootherStatus::MaxIterations
        ) {
            return failed(status, iterations);
        }
        if sol.x.iter().any(|x| !x.is_finite()) {
            return failed(SmootherStatus::NumericalError, iterations);
        }
        let knots = extract(problem, &sol.x);
        let max_violation = problem.max_violation(&knots);
        if sol.status == SolverStatus::AlmostSolved && max_violation > accept_violation {
            return failed(SmootherStatus::NumericalError, iterations);
        }
        SmootherSolution {
            status,
            objective: problem.objective(&knots),
            knots,
            iterations,
            max_violation,
            method: SmootherMethod::Clarabel,
        }
    }
}

/// Knots from the solver's positions and accelerations; the velocities come from
/// the same expressions the constraints use ([`velocity_terms`]), so every
/// constraint holds on the knots to the solver's tolerance.
fn extract(pb: &SmootherProblem, x: &[f64]) -> Vec<Knot> {
    let (n, dt) = (pb.n, pb.dt);
    let p0 = pb.start.position;
    let a0 = pb.start.acceleration.to_array();
    // Field value (position relative to the start) at any knot, knot 0 included.
    let value = |k: usize, f: usize, c: usize| {
        if k > 0 {
            x[col(k, f, c)]
        } else if f == FP {
            0.0
        } else {
            a0[c]
        }
    };
    let mut knots = Vec::with_capacity(n + 1);
    knots.push(pb.start);
    for k in 1..=n {
        let mut p = [0.0; 3];
        let mut v = [0.0; 3];
        let mut a = [0.0; 3];
        for c in 0..3 {
            p[c] = value(k, FP, c);
            a[c] = value(k, FA, c);
            v[c] = velocity_terms(k, n, c, dt)
                .iter()
                .map(|t| t.coef * value(t.knot, t.field, t.c))
                .sum::<f64>()
                / dt;
        }
        knots.push(Knot {
            t_s: pb.start.t_s + k as f64 * dt,
            position: p0 + Vec3::from_array(p),
            velocity: Vec3::from_array(v),
            acceleration: Vec3::from_array(a),
        });
    }
    knots
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::smoother::SmootherConfig;
    use clarabel::algebra::TriangularMatrixChecks;

    fn start() -> Knot {
        Knot {
            t_s: 1.5,
            position: Vec3::new(0.0, 0.0, 10.0),
            velocity: Vec3::new(4.0, 1.0, 0.0),
            acceleration: Vec3::ZERO,
        }
    }

    #[test]
    fn matrices_are_well_formed() {
        let cfg = SmootherConfig {
            knots: 5,
            ..SmootherConfig::default()
        };
        let pb = SmootherProblem::builder(&cfg, start())
            .accel_limit(5.0)
            .max_speed(8.0)
            .half_space(3, Vec3::X, 1.0)
            .min_altitude(2.0)
            .waypoint(5, Vec3::new(2.0, 0.0, 10.0))
            .terminal_velocity(Vec3::ZERO)
            .build()
            .unwrap();
        let mut ws = Workspace::default();
        ws.assemble(&pb);
        ws.p_matrix().check_format().unwrap();
        ws.a_matrix().check_format().unwrap();
        assert!(ws.p_matrix().is_triu());
        let l = ws.layout;
        assert_eq!(l.zero + l.nonneg + 4 * l.soc4, ws.b.len());
        assert_eq!(l.zero, 3 * 5 + 3);
        assert_eq!(l.nonneg, 1 + 5);
        assert_eq!(l.soc4, 10);
    }
}
