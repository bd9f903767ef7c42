//! The trajectory QP of the paper's section IV for one vehicle, built for
//! clarabel: the corrected control points x̃ minimise ∫ |S̃ − S|² (eq. 7–8)
//! subject to the acceleration limits at every knot (eq. 9–10 per
//! dimension, and a second-order cone on its norm), the speed limits at
//! samples of every segment (eq. 11, as second-order cones) and, for a
//! vehicle with `max_jerk`, a cone on every segment's jerk.
//!
//! Units are B-spline time (one segment per unit, eq. 6): a speed limit v
//! becomes v·Δt̃ and an acceleration limit a·Δt̃². The boundary conditions
//! are eliminated, not constrained: the spline starts at rest at its first
//! goal (the launch pad) and ends at rest at its last (the landing spot),
//! which fixes x̃₀ = x̃₂, x̃₁ = (3p − x̃₂)/2 and the same at the end, so the
//! unknowns are x̃₂ … x̃_{K−1}. The matrices P and A then depend only on the
//! number of knots and the samples, never on the vehicle: one structure
//! serves the whole fleet, and only q and b change from vehicle to vehicle.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SupportedConeT};

use super::basis;

/// The limits in B-spline units, already tightened by the solve margin.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    /// Speed (norm).
    pub speed: f64,
    /// Horizontal speed, if below `speed`.
    pub horizontal: Option<f64>,
    /// Climb rate, if below `speed`.
    pub climb: Option<f64>,
    /// Descent rate, if below `speed`.
    pub descent: Option<f64>,
    /// Acceleration (norm, and per horizontal axis).
    pub accel: f64,
    /// Vertical acceleration.
    pub vertical_accel: f64,
    /// Jerk (norm), if the vehicle has a limit: a uniform cubic
    /// B-spline's third derivative is constant on a segment, the third
    /// difference −x̃ᵢ + 3x̃ᵢ₊₁ − 3x̃ᵢ₊₂ + x̃ᵢ₊₃ of its control points (in
    /// B-spline time; a limit j becomes j·Δt̃³), so one cone a segment
    /// bounds it everywhere.
    pub jerk: Option<f64>,
}

/// The weights of a segment's jerk (its control points' third
/// difference, B-spline time).
pub const JERK_WEIGHTS: [f64; 4] = [-1.0, 3.0, -3.0, 1.0];

/// Where a control point comes from: `coef · z[var] + cp · p + cq · q`.
#[derive(Clone, Copy, Debug)]
struct Source {
    var: usize,
    coef: f64,
    cp: f64,
    cq: f64,
}

/// The control points of a K-knot spline as functions of the unknowns.
fn sources(knots: usize) -> Vec<Source> {
    let last = knots - 3;
    let mut s = Vec::with_capacity(knots + 2);
    s.push(Source { var: 0, coef: 1.0, cp: 0.0, cq: 0.0 });
    s.push(Source { var: 0, coef: -0.5, cp: 1.5, cq: 0.0 });
    for j in 2..knots {
        s.push(Source { var: j - 2, coef: 1.0, cp: 0.0, cq: 0.0 });
    }
    s.push(Source { var: last, coef: -0.5, cp: 0.0, cq: 1.5 });
    s.push(Source { var: last, coef: 1.0, cp: 0.0, cq: 0.0 });
    s
}

/// How a row's b follows from the vehicle's end points.
#[derive(Clone, Copy, Debug)]
struct RowB {
    limit: f64,
    sign: f64,
    d: usize,
    cp: f64,
    cq: f64,
    /// A row over all three axes (a half-space): the axes' weights.
    normal: Option<[f64; 3]>,
}

/// The sparse LDLᵀ factorisation of clarabel's KKT systems. Every solve of
/// the compiler uses QDLDL; faer-sparse (cargo feature `faer`) is there to
/// be measured against it (`benches/qp_backend.rs`, the figures in the
/// book's splines chapter).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Backend {
    /// QDLDL, clarabel's own (the default).
    Qdldl,
    /// faer's sparse LDLᵀ, on one thread.
    #[cfg(feature = "faer")]
    Faer,
}

impl Backend {
    /// clarabel's name for it (`direct_solve_method`).
    #[must_use]
    pub fn method(self) -> &'static str {
        match self {
            Backend::Qdldl => "qdldl",
            #[cfg(feature = "faer")]
            Backend::Faer => "faer",
        }
    }
}

/// A half-space a vehicle's trajectory must keep to at one instant:
/// `normal · S(t) ≥ offset`, S at local time `u` of segment `seg`. The
/// verification pass's repair writes these to keep two vehicles apart.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HalfSpace {
    /// The segment.
    pub seg: usize,
    /// Local time in the segment, 0 to 1.
    pub u: f64,
    /// The normal (any length).
    pub normal: [f64; 3],
    /// The offset, m·|normal|.
    pub offset: f64,
    /// Kept exactly (no slack): a pin, not a wish.
    pub hard: bool,
}

/// The problem's fixed part for K knots and the given speed samples.
pub struct Structure {
    knots: usize,
    src: Vec<Source>,
    p: CscMatrix<f64>,
    a: CscMatrix<f64>,
    cones: Vec<SupportedConeT<f64>>,
    rows: Vec<RowB>,
    /// Speed samples per segment (t in [0, 1]).
    pub samples: Vec<Vec<f64>>,
    /// Segments whose speed is bounded for every t (by the convex hull of
    /// their velocity's Bézier control points), not only at samples.
    pub hull: Vec<bool>,
    /// Unknowns that are control points (the rest are slacks).
    free: usize,
    /// In a relaxed problem, what each slack loosens.
    pub groups: Vec<Group>,
    /// The Cholesky factor of one dimension's block of P (every dimension
    /// has the same), for the unconstrained optimum ([`Structure::unconstrained`]).
    band: Band,
    /// A row by row: each row's (column, value), for the active-set solve.
    a_rows: Vec<Vec<(usize, f64)>>,
}

/// The Cholesky factor L (P = L Lᵀ) of a symmetric positive definite band
/// matrix of half-bandwidth 3, row by row: `l[i][j]` is L[i][i + j − 3]
/// (`l[i][3]` the diagonal). P's block of one dimension has this band: a
/// control point shares a segment with the three either side of it.
#[derive(Clone, Debug)]
struct Band {
    l: Vec<[f64; 4]>,
}

impl Band {
    /// Factors the band matrix whose entry (r, c), r ≤ c ≤ r + 3, is
    /// `entry(r, c)`; none if it is not positive definite.
    fn factor(n: usize, entry: impl Fn(usize, usize) -> f64) -> Option<Band> {
        let mut l = vec![[0.0; 4]; n];
        for i in 0..n {
            for j in i.saturating_sub(3)..=i {
                // L[i][j] = (P[j][i] − Σ_{k<j} L[i][k] L[j][k]) / L[j][j]
                let mut sum = entry(j, i);
                for k in i.saturating_sub(3)..j {
                    sum -= l[i][k + 3 - i] * l[j][k + 3 - j];
                }
                if j == i {
                    if sum <= 0.0 || !sum.is_finite() {
                        return None;
                    }
                    l[i][3] = sum.sqrt();
                } else {
                    l[i][j + 3 - i] = sum / l[j][3];
                }
            }
        }
        Some(Band { l })
    }

    /// Solves P y = r in place (forward, then backward substitution).
    #[allow(clippy::needless_range_loop)]
    fn solve(&self, r: &mut [f64]) {
        let n = self.l.len();
        for i in 0..n {
            let mut sum = r[i];
            for k in i.saturating_sub(3)..i {
                sum -= self.l[i][k + 3 - i] * r[k];
            }
            r[i] = sum / self.l[i][3];
        }
        for i in (0..n).rev() {
            let mut sum = r[i];
            for k in i + 1..(i + 4).min(n) {
                sum -= self.l[k][i + 3 - k] * r[k];
            }
            r[i] = sum / self.l[i][3];
        }
    }
}

/// What a slack of a relaxed problem loosens.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Group {
    /// The acceleration limits at a knot.
    Accel(usize),
    /// The speed limits on a segment.
    Speed(usize),
    /// The jerk limit on a segment.
    Jerk(usize),
    /// The half-spaces (the repair's separation constraints), all at once:
    /// where they cannot all hold, the smallest shortfall.
    Separation,
}

/// Interior-point iterations a solve may take.
pub const MAX_ITER: u32 = 200;

/// The cost of a unit of slack in a relaxed problem: far above what any
/// correction costs, so that slack is used only where no correction helps.
const SLACK_WEIGHT: f64 = 1e4;

/// A linear functional of the control points of one dimension.
struct Lin {
    coefs: Vec<(usize, f64)>,
    cp: f64,
    cq: f64,
}

impl Lin {
    fn of(src: &[Source], first: usize, w: &[f64]) -> Lin {
        let mut coefs: Vec<(usize, f64)> = Vec::with_capacity(4);
        let (mut cp, mut cq) = (0.0, 0.0);
        for (a, &wa) in w.iter().enumerate() {
            let s = src[first + a];
            match coefs.iter_mut().find(|(v, _)| *v == s.var) {
                Some(c) => c.1 += wa * s.coef,
                None => coefs.push((s.var, wa * s.coef)),
            }
            cp += wa * s.cp;
            cq += wa * s.cq;
        }
        coefs.retain(|c| c.1 != 0.0);
        coefs.sort_by_key(|c| c.0);
        Lin { coefs, cp, cq }
    }

    fn is_zero(&self) -> bool {
        self.coefs.is_empty() && self.cp == 0.0 && self.cq == 0.0
    }
}

/// Rows and cones as they are built.
struct Rows {
    trip: (Vec<usize>, Vec<usize>, Vec<f64>),
    rows: Vec<RowB>,
    cones: Vec<SupportedConeT<f64>>,
    /// In a relaxed problem: the slack column that loosens the limits of
    /// the rows being written.
    slack: Option<usize>,
}

impl Rows {
    fn push(&mut self, lin: Option<(&Lin, usize)>, limit: f64, sign: f64) {
        let r = self.rows.len();
        // A limit (a cone's head, or a limit row) grows by the slack.
        if let (Some(col), true) = (self.slack, sign <= 0.0 && limit > 0.0) {
            self.trip.0.push(r);
            self.trip.1.push(col);
            self.trip.2.push(-1.0);
        }
        let (d, cp, cq) = match lin {
            Some((l, d)) => {
                for &(v, c) in &l.coefs {
                    self.trip.0.push(r);
                    self.trip.1.push(3 * v + d);
                    // s = b − A z: a value row has A = −coef, a limit row +coef.
                    self.trip.2.push(-sign * c);
                }
                (d, l.cp, l.cq)
            }
            None => (0, 0.0, 0.0),
        };
        self.rows.push(RowB { limit, sign, d, cp, cq, normal: None });
    }

    fn nonneg(&mut self, count: usize) {
        if let Some(SupportedConeT::NonnegativeConeT(n)) = self.cones.last_mut() {
            *n += count;
        } else {
            self.cones.push(SupportedConeT::NonnegativeConeT(count));
        }
    }

    /// |value| ≤ limit as two rows.
    fn bound(&mut self, l: &Lin, d: usize, limit: f64) {
        self.push(Some((l, d)), limit, -1.0);
        let neg = Lin { coefs: l.coefs.iter().map(|&(v, c)| (v, -c)).collect(), cp: -l.cp, cq: -l.cq };
        self.push(Some((&neg, d)), limit, -1.0);
        self.nonneg(2);
    }

    /// value ≤ limit.
    fn upper(&mut self, l: &Lin, d: usize, limit: f64) {
        self.push(Some((l, d)), limit, -1.0);
        self.nonneg(1);
    }

    /// n · value ≥ offset (− the slack, if any).
    fn halfspace(&mut self, l: &Lin, n: [f64; 3], offset: f64) {
        let r = self.rows.len();
        if let Some(col) = self.slack {
            self.trip.0.push(r);
            self.trip.1.push(col);
            self.trip.2.push(-1.0);
        }
        for &(v, c) in &l.coefs {
            for (d, nd) in n.iter().enumerate() {
                if *nd != 0.0 {
                    self.trip.0.push(r);
                    self.trip.1.push(3 * v + d);
                    self.trip.2.push(-c * nd);
                }
            }
        }
        self.rows.push(RowB { limit: -offset, sign: 1.0, d: 0, cp: l.cp, cq: l.cq, normal: Some(n) });
        self.nonneg(1);
    }

    /// ‖(values)‖ ≤ limit over the dimensions `dims`.
    fn cone(&mut self, l: &Lin, dims: &[usize], limit: f64) {
        self.push(None, limit, 0.0);
        for &d in dims {
            self.push(Some((l, d)), 0.0, 1.0);
        }
        self.cones.push(SupportedConeT::SecondOrderConeT(dims.len() + 1));
    }
}

impl Structure {
    /// The structure for `knots` ≥ 3 knots with speed samples per segment.
    #[must_use]
    pub fn new(knots: usize, samples: Vec<Vec<f64>>, hull: Vec<bool>, lim: &Limits) -> Structure {
        Self::build(knots, samples, hull, lim, false, &[])
    }

    /// The same problem with half-spaces the trajectory must keep to.
    #[must_use]
    pub fn with_halfspaces(
        knots: usize,
        samples: Vec<Vec<f64>>,
        hull: Vec<bool>,
        lim: &Limits,
        extra: &[HalfSpace],
    ) -> Structure {
        Self::build(knots, samples, hull, lim, false, extra)
    }

    /// The same problem with a slack on every group of limits (each knot's
    /// acceleration, each segment's speed), at a high cost: always feasible,
    /// and the slacks it needs say where the limits cannot all hold.
    #[must_use]
    pub fn relaxed(knots: usize, samples: Vec<Vec<f64>>, hull: Vec<bool>, lim: &Limits) -> Structure {
        Self::build(knots, samples, hull, lim, true, &[])
    }

    #[allow(clippy::too_many_lines)]
    fn build(
        knots: usize,
        samples: Vec<Vec<f64>>,
        hull: Vec<bool>,
        lim: &Limits,
        relaxed: bool,
        extra: &[HalfSpace],
    ) -> Structure {
        let src = sources(knots);
        let nvar = 3 * (knots - 2);
        let mut groups: Vec<Group> = vec![];
        if relaxed {
            groups.extend((0..knots).map(Group::Accel));
            groups.extend((0..knots - 1).map(Group::Speed));
            if lim.jerk.is_some() {
                groups.extend((0..knots - 1).map(Group::Jerk));
            }
        }
        if !extra.is_empty() {
            groups.push(Group::Separation);
        }
        let ntot = nvar + groups.len();
        let segments = knots - 1;
        // P = 2 Eᵀ H E, per dimension, upper triangle.
        let mut p_map = std::collections::BTreeMap::<(usize, usize), f64>::new();
        for i in 0..segments {
            for a in 0..4 {
                for b in 0..4 {
                    let (sa, sb) = (src[i + a], src[i + b]);
                    let (r, c) = (sa.var.min(sb.var), sa.var.max(sb.var));
                    *p_map.entry((r, c)).or_insert(0.0) += 2.0 * sa.coef * sb.coef * basis::GRAM[a][b];
                }
            }
        }
        // Off the diagonal both P[r][c] and P[c][r] were summed into one
        // key; the upper triangle holds one of them.
        let (mut pi, mut pj, mut pv) = (vec![], vec![], vec![]);
        for (&(r, c), &v) in &p_map {
            let v = if r == c { v } else { v / 2.0 };
            for d in 0..3 {
                pi.push(3 * r + d);
                pj.push(3 * c + d);
                pv.push(v);
            }
        }
        let band =
            Band::factor(knots - 2, |r, c| p_map.get(&(r, c)).map_or(0.0, |&v| if r == c { v } else { v / 2.0 }))
                .unwrap_or(Band { l: vec![] });
        let p = CscMatrix::new_from_triplets(ntot, ntot, pi, pj, pv);
        let mut rows = Rows { trip: (vec![], vec![], vec![]), rows: vec![], cones: vec![], slack: None };
        let slack_of = |g: Group| groups.iter().position(|x| *x == g).map(|i| nvar + i);
        // Acceleration at every knot: its norm, and the vertical axis.
        for k in 0..knots {
            let (first, w) = if k + 1 < knots { (k, basis::dd_weights(0.0)) } else { (k - 1, basis::dd_weights(1.0)) };
            let l = Lin::of(&src, first, &w);
            if l.is_zero() {
                continue;
            }
            rows.slack = slack_of(Group::Accel(k));
            // Eq. 9–10 per axis are implied by the cone wherever the axis's
            // limit is the norm's; the vertical one is written when lower.
            if lim.vertical_accel < lim.accel {
                rows.bound(&l, 2, lim.vertical_accel);
            }
            rows.cone(&l, &[0, 1, 2], lim.accel);
        }
        // Jerk on every segment (its norm; constant on the segment).
        if let Some(j) = lim.jerk {
            for seg in 0..segments {
                let l = Lin::of(&src, seg, &JERK_WEIGHTS);
                if l.is_zero() {
                    continue;
                }
                rows.slack = slack_of(Group::Jerk(seg));
                rows.cone(&l, &[0, 1, 2], j);
            }
        }
        // Speed at the samples of every segment (eq. 11), and at the end.
        let add_speed = |rows: &mut Rows, seg: usize, w: [f64; 4]| {
            let l = Lin::of(&src, seg, &w);
            if l.is_zero() {
                return;
            }
            rows.cone(&l, &[0, 1, 2], lim.speed);
            if let Some(h) = lim.horizontal {
                rows.cone(&l, &[0, 1], h);
            }
            if let Some(c) = lim.climb {
                rows.upper(&l, 2, c);
            }
            if let Some(dn) = lim.descent {
                let neg = Lin { coefs: l.coefs.iter().map(|&(v, c)| (v, -c)).collect(), cp: -l.cp, cq: -l.cq };
                rows.upper(&neg, 2, dn);
            }
        };
        for (seg, ts) in samples.iter().enumerate() {
            rows.slack = slack_of(Group::Speed(seg));
            for &t in ts {
                add_speed(&mut rows, seg, basis::d_weights(t));
            }
            // A hull segment also bounds the middle Bézier control point of
            // its velocity, x̃_{i+2} − x̃_{i+1}: with the ends sampled, the
            // whole quadratic velocity curve lies in their convex hull, so
            // the limit holds for every t of the segment.
            if hull.get(seg).copied().unwrap_or(false) {
                add_speed(&mut rows, seg, [0.0, -1.0, 1.0, 0.0]);
                // Both ends too, whatever the samples of the next segment.
                add_speed(&mut rows, seg, basis::d_weights(0.0));
                add_speed(&mut rows, seg, basis::d_weights(1.0));
            }
        }
        rows.slack = slack_of(Group::Speed(segments - 1));
        add_speed(&mut rows, segments - 1, basis::d_weights(1.0));
        for h in extra {
            if h.seg + 1 >= knots {
                continue;
            }
            rows.slack = if h.hard { None } else { slack_of(Group::Separation) };
            let l = Lin::of(&src, h.seg, &basis::weights(h.u));
            rows.halfspace(&l, h.normal, h.offset);
        }
        rows.slack = None;
        // Slacks are ≥ 0.
        for g in 0..groups.len() {
            let r = rows.rows.len();
            rows.trip.0.push(r);
            rows.trip.1.push(nvar + g);
            rows.trip.2.push(-1.0);
            rows.rows.push(RowB { limit: 0.0, sign: 0.0, d: 0, cp: 0.0, cq: 0.0, normal: None });
        }
        if !groups.is_empty() {
            rows.nonneg(groups.len());
        }
        let m = rows.rows.len();
        let (ai, aj, av) = rows.trip;
        let a = CscMatrix::new_from_triplets(m, ntot, ai, aj, av);
        let mut a_rows = vec![vec![]; m];
        for j in 0..a.n {
            for k in a.colptr[j]..a.colptr[j + 1] {
                a_rows[a.rowval[k]].push((j, a.nzval[k]));
            }
        }
        Structure {
            knots,
            src,
            p,
            a,
            cones: rows.cones,
            rows: rows.rows,
            samples,
            hull,
            free: nvar,
            groups,
            band,
            a_rows,
        }
    }

    /// Unknowns.
    #[must_use]
    pub fn variables(&self) -> usize {
        self.p.n
    }

    /// The slacks of a relaxed problem's solution, by group (B-spline
    /// units: how far each group's limits had to be loosened).
    #[must_use]
    pub fn slacks(&self, z: &[f64]) -> Vec<(Group, f64)> {
        self.groups.iter().enumerate().map(|(i, g)| (*g, z.get(self.free + i).copied().unwrap_or(0.0))).collect()
    }

    /// Constraint rows.
    #[must_use]
    pub fn constraints(&self) -> usize {
        self.rows.len()
    }

    /// The settings every solve uses: clarabel's defaults except for the
    /// accuracy, which is what the limits' tolerance needs and no more
    /// (duality gap 1e-6 relative: the cost is the objective itself, see
    /// [`Structure::solve`]; feasibility 1e-8, well inside the 1e-6 margin of
    /// the limits, which a 1e-6 feasibility tolerance broke), and iterative refinement
    /// stopped at 1e-10 after at most three steps. The factorisation is
    /// QDLDL, named rather than left to clarabel's "auto" (which, built with
    /// its faer-sparse feature, picks faer by an estimate of the flops).
    /// Data updates need the problem as given: no presolve.
    fn settings() -> DefaultSettings<f64> {
        Self::settings_for(Backend::Qdldl)
    }

    /// [`Structure::settings`] with the given factorisation.
    fn settings_for(backend: Backend) -> DefaultSettings<f64> {
        let mut st: DefaultSettings<f64> = DefaultSettingsBuilder::default()
            .verbose(false)
            .presolve_enable(false)
            .max_iter(MAX_ITER)
            .build()
            .unwrap_or_default();
        st.tol_gap_abs = 1e-6;
        st.tol_gap_rel = 1e-6;
        st.tol_feas = 1e-8;
        st.tol_ktratio = 1e-5;
        st.iterative_refinement_reltol = 1e-10;
        st.iterative_refinement_abstol = 1e-10;
        st.iterative_refinement_max_iter = 3;
        st.direct_solve_method = backend.method().to_string();
        // One thread: the passes already run one solve per core.
        #[cfg(feature = "faer")]
        if backend == Backend::Faer {
            st.max_threads = 1;
        }
        st
    }

    /// [`Structure::solver`] with the given factorisation (the backend
    /// benchmark compares them on the same problem).
    #[must_use]
    pub fn solver_with(&self, backend: Backend) -> Option<DefaultSolver<f64>> {
        let q = vec![0.0; self.variables()];
        let b = self.b(&[0.0; 3], &[0.0; 3]);
        DefaultSolver::new(&self.p, &q, &self.a, &b, &self.cones, Self::settings_for(backend)).ok()
    }

    /// [`Structure::solver`] with an iteration limit: a solve that stops
    /// early, to exercise what the pass does with a status short of
    /// `Solved` (tests use it; a fit's later rounds keep the limit of the
    /// solver it was given).
    #[must_use]
    pub fn solver_limited(&self, max_iter: u32) -> Option<DefaultSolver<f64>> {
        let mut settings = Self::settings();
        settings.max_iter = max_iter;
        let q = vec![0.0; self.variables()];
        let b = self.b(&[0.0; 3], &[0.0; 3]);
        DefaultSolver::new(&self.p, &q, &self.a, &b, &self.cones, settings).ok()
    }

    /// A solver for this structure, set up with neutral data (q = 0, ends at
    /// the origin) so that its scaling depends on the structure only: every
    /// vehicle then gets the same arithmetic whichever solver it lands on.
    #[must_use]
    pub fn solver(&self) -> Option<DefaultSolver<f64>> {
        let q = vec![0.0; self.variables()];
        let b = self.b(&[0.0; 3], &[0.0; 3]);
        DefaultSolver::new(&self.p, &q, &self.a, &b, &self.cones, Self::settings()).ok()
    }

    fn b(&self, p: &[f64; 3], q: &[f64; 3]) -> Vec<f64> {
        self.rows
            .iter()
            .map(|r| match r.normal {
                None => r.limit + r.sign * (r.cp * p[r.d] + r.cq * q[r.d]),
                Some(n) => r.limit + r.sign * (0..3).map(|d| n[d] * (r.cp * p[d] + r.cq * q[d])).sum::<f64>(),
            })
            .collect()
    }

    /// The full control points from the unknowns `z` and the end points.
    #[must_use]
    pub fn control(&self, z: &[f64], p: &[f64; 3], q: &[f64; 3]) -> Vec<[f64; 3]> {
        self.src
            .iter()
            .map(|s| {
                std::array::from_fn(|d| {
                    s.coef * z.get(3 * s.var + d).copied().unwrap_or(0.0) + s.cp * p[d] + s.cq * q[d]
                })
            })
            .collect()
    }

    /// q for the reference control points `x` (the goals, padded): the
    /// gradient of Σ (x̃ − x)ᵀ H (x̃ − x) at z = 0 is 2 Eᵀ H (c − x).
    fn q(&self, x: &[[f64; 3]], p: &[f64; 3], q: &[f64; 3]) -> Vec<f64> {
        let c = self.control(&[], p, q);
        let diff: Vec<[f64; 3]> = c.iter().zip(x).map(|(c, x)| [c[0] - x[0], c[1] - x[1], c[2] - x[2]]).collect();
        let mut h = vec![[0.0; 3]; diff.len()];
        for i in 0..self.knots - 1 {
            for a in 0..4 {
                for b in 0..4 {
                    for d in 0..3 {
                        h[i + a][d] += basis::GRAM[a][b] * diff[i + b][d];
                    }
                }
            }
        }
        let mut out = vec![0.0; self.variables()];
        for (j, s) in self.src.iter().enumerate() {
            for d in 0..3 {
                out[3 * s.var + d] += 2.0 * s.coef * h[j][d];
            }
        }
        out
    }

    /// ∫ Σ_d (S̃ − S)² dt over the spline, in B-spline time.
    #[must_use]
    pub fn objective(&self, control: &[[f64; 3]], x: &[[f64; 3]]) -> f64 {
        let mut f = 0.0;
        for i in 0..self.knots - 1 {
            for a in 0..4 {
                for b in 0..4 {
                    for d in 0..3 {
                        f += basis::GRAM[a][b] * (control[i + a][d] - x[i + a][d]) * (control[i + b][d] - x[i + b][d]);
                    }
                }
            }
        }
        f
    }

    /// Solves for one vehicle: reference control points `x`, end points `p`
    /// and `q` (all centred). The status, iterations and the unknowns.
    ///
    /// The solver's unknowns are the corrections Δ = z − z₀ of the free
    /// control points from their reference z₀ (the goals), as in the paper
    /// (eq. 5): clarabel's cost is then the objective itself, not the
    /// objective minus the much larger xᵀHx, so its relative stopping test
    /// holds the objective to the tolerance (with z, the objective of a 1e-7
    /// stop was off by up to 4e-5).
    pub fn solve(
        &self,
        solver: &mut DefaultSolver<f64>,
        x: &[[f64; 3]],
        p: &[f64; 3],
        q: &[f64; 3],
    ) -> Option<(clarabel::solver::SolverStatus, u32, Vec<f64>)> {
        let (z0, qv, bv) = self.data(x, p, q);
        solver.update_q(&qv).ok()?;
        solver.update_b(&bv).ok()?;
        solver.solve();
        let s = &solver.solution;
        let z: Vec<f64> = s.x.iter().zip(&z0).map(|(d, z)| d + z).collect();
        Some((s.status, s.iterations, z))
    }

    /// A vehicle's data in the solver's unknowns (the corrections from
    /// z₀, the goals): z₀, the linear cost q + P z₀ and b − A z₀.
    fn data(&self, x: &[[f64; 3]], p: &[f64; 3], q: &[f64; 3]) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let (z0, qv) = self.cost(x, p, q);
        let mut bv = self.b(p, q);
        let az = csc_mul(&self.a, &z0);
        for (a, b) in bv.iter_mut().zip(&az) {
            *a -= b;
        }
        (z0, qv, bv)
    }

    /// z₀ and the linear cost q + P z₀ of [`Structure::data`].
    fn cost(&self, x: &[[f64; 3]], p: &[f64; 3], q: &[f64; 3]) -> (Vec<f64>, Vec<f64>) {
        // z₀: free variable v is control point v + 2.
        let z0: Vec<f64> =
            (0..self.variables()).map(|i| if i < self.free { x[i / 3 + 2][i % 3] } else { 0.0 }).collect();
        let mut qv = self.q(x, p, q);
        for w in &mut qv[self.free..] {
            *w = SLACK_WEIGHT;
        }
        let pz = sym_upper_mul(&self.p, &z0);
        for (a, b) in qv.iter_mut().zip(&pz) {
            *a += b;
        }
        (z0, qv)
    }

    /// The unconstrained optimum: the unknowns (slacks at zero) that
    /// minimise the objective with no limit at all, one banded solve a
    /// dimension (P's block of a dimension has half-bandwidth 3), O(K).
    /// The objective is strictly convex, so where this point keeps every
    /// constraint of a structure ([`Structure::admits`]) it is that QP's
    /// optimum, exactly, and no interior-point solve is needed. It does not
    /// depend on the samples, the hull or the half-spaces: one per vehicle
    /// serves every round. None for a structure too small to factor.
    #[must_use]
    pub fn unconstrained(&self, x: &[[f64; 3]], p: &[f64; 3], q: &[f64; 3]) -> Option<Vec<f64>> {
        let n = self.knots.checked_sub(2)?;
        if self.band.l.len() != n || n == 0 {
            return None;
        }
        let (mut z, qv) = self.cost(x, p, q);
        let mut r = vec![0.0; n];
        for d in 0..3 {
            for (i, ri) in r.iter_mut().enumerate() {
                *ri = -qv[3 * i + d];
            }
            self.band.solve(&mut r);
            for (i, ri) in r.iter().enumerate() {
                z[3 * i + d] += ri;
            }
        }
        z.iter().all(|v| v.is_finite()).then_some(z)
    }

    /// Whether the unknowns `z` (for the end points `p`, `q`) keep every
    /// constraint of this structure, exactly as written (the limits
    /// tightened by the solve margin; no tolerance): s = b − A z in every
    /// cone.
    #[must_use]
    pub fn admits(&self, z: &[f64], p: &[f64; 3], q: &[f64; 3]) -> bool {
        if z.len() != self.variables() {
            return false;
        }
        let mut s = self.b(p, q);
        let az = csc_mul(&self.a, z);
        for (a, b) in s.iter_mut().zip(&az) {
            *a -= b;
        }
        let mut at = 0;
        for cone in &self.cones {
            let (n, ok): (usize, fn(&[f64]) -> bool) = match cone {
                SupportedConeT::NonnegativeConeT(n) => (*n, |r| r.iter().all(|v| *v >= 0.0)),
                SupportedConeT::SecondOrderConeT(n) => {
                    (*n, |r| r[0] >= 0.0 && r[1..].iter().map(|v| v * v).sum::<f64>() <= r[0] * r[0])
                }
                _ => return false,
            };
            if !s.get(at..at + n).is_some_and(|r| !r.is_empty() && ok(r)) {
                return false;
            }
            at += n;
        }
        at == s.len()
    }

    /// s = b − A z.
    fn slack_of(&self, z: &[f64], b: &[f64]) -> Vec<f64> {
        let mut s = b.to_vec();
        let az = csc_mul(&self.a, z);
        for (a, b) in s.iter_mut().zip(&az) {
            *a -= b;
        }
        s
    }

    /// The cones as (first row, rows, second-order?).
    fn blocks(&self) -> Option<Vec<(usize, usize, bool)>> {
        let mut at = 0;
        let mut out = Vec::with_capacity(self.cones.len());
        for cone in &self.cones {
            let (n, soc) = match cone {
                SupportedConeT::NonnegativeConeT(n) => (*n, false),
                SupportedConeT::SecondOrderConeT(n) => (*n, true),
                _ => return None,
            };
            out.push((at, n, soc));
            at += n;
        }
        Some(out)
    }

    /// The QP's optimum by its active constraints, from the unconstrained
    /// optimum `free` ([`Structure::unconstrained`]): the constraints that
    /// point breaks are kept, the rest dropped, and that relaxation is
    /// solved in the space of its constraints' values alone, then the
    /// constraints the new point breaks join, until it breaks none. The
    /// point it ends at keeps every constraint and is the optimum of a
    /// relaxation, so it is this problem's optimum (to the solver's
    /// tolerance on the small problem).
    ///
    /// The relaxation with the constraint rows F (each a linear functional
    /// of the unknowns) has its optimum at z = z_u + P⁻¹ Fᵀ μ (its
    /// optimality conditions: P (z − z_u) + Fᵀ λ = 0), where the cost rises
    /// by ½ μᵀ M μ, M = F P⁻¹ Fᵀ, and the rows' values move by M μ: a QP
    /// in μ, a few unknowns a constraint, with P⁻¹ applied by the band
    /// factor. A constraint's rows are written once (a row and its
    /// negation, as a bound writes them, are one functional).
    ///
    /// None when the structure has slack unknowns (the repair's soft
    /// half-spaces, the relaxed problem), when the small problem does not
    /// end `Solved` within `max_iter` iterations, or when the active
    /// constraints grow past half the problem's cones or their functionals
    /// past an eighth of its unknowns: the whole problem is then for
    /// clarabel. The small problem is solved to a gap of 10⁻¹⁰
    /// (absolute and relative) and a feasibility of 10⁻¹⁰: it costs little,
    /// and its cost is the rise over the unconstrained optimum, which the
    /// whole problem's 10⁻⁶ would leave off by 10⁻⁵ of the objective. Else the status, iterations, the
    /// unknowns and how many cones were kept.
    #[must_use]
    #[allow(clippy::needless_range_loop, clippy::too_many_lines)]
    pub fn solve_active(
        &self,
        p: &[f64; 3],
        q: &[f64; 3],
        free: &[f64],
        max_iter: u32,
    ) -> Option<(clarabel::solver::SolverStatus, u32, Vec<f64>, usize)> {
        use clarabel::solver::SolverStatus;
        let n = self.knots.checked_sub(2)?;
        if self.free != self.variables() || free.len() != self.variables() || self.band.l.len() != n {
            return None;
        }
        let blocks = self.blocks()?;
        let b = self.b(p, q);
        let s_free = self.slack_of(free, &b);
        let inside = |s: &[f64], &(at, len, soc): &(usize, usize, bool)| {
            let r = &s[at..at + len];
            if soc {
                r[0] >= 0.0 && r[1..].iter().map(|v| v * v).sum::<f64>() <= r[0] * r[0]
            } else {
                r.iter().all(|v| *v >= 0.0)
            }
        };
        let mut kept = vec![false; blocks.len()];
        let mut count = 0;
        let mut z = free.to_vec();
        let mut s = s_free.clone();
        let mut iterations = 0;
        for _ in 0..8 {
            let fresh: Vec<usize> = (0..blocks.len()).filter(|&c| !kept[c] && !inside(&s, &blocks[c])).collect();
            if fresh.is_empty() {
                return Some((SolverStatus::Solved, iterations, z, count));
            }
            for c in fresh {
                kept[c] = true;
                count += 1;
            }
            if 2 * count > blocks.len() {
                return None;
            }
            // The kept rows' functionals, each once (up to sign).
            let mut index = std::collections::BTreeMap::<Vec<(usize, u64)>, usize>::new();
            let mut funcs: Vec<&[(usize, f64)]> = vec![];
            let mut row_of: Vec<(usize, Option<(usize, f64)>)> = vec![];
            for (c, &(at, len, _)) in blocks.iter().enumerate() {
                if !kept[c] {
                    continue;
                }
                for r in at..at + len {
                    let row = &self.a_rows[r];
                    let Some(&(_, first)) = row.first() else {
                        row_of.push((r, None));
                        continue;
                    };
                    let sign = if first < 0.0 { -1.0 } else { 1.0 };
                    let key: Vec<(usize, u64)> = row.iter().map(|&(j, v)| (j, (sign * v).to_bits())).collect();
                    let f = *index.entry(key).or_insert_with(|| {
                        funcs.push(row);
                        funcs.len() - 1
                    });
                    // The functional is sign · row.
                    row_of.push((r, Some((f, sign))));
                }
            }
            // The small problem is dense (P⁻¹ couples every pair): past
            // one functional per eight unknowns its factorisations cost
            // more than the whole banded problem's (measured on the paper's
            // shows, whose vehicles keep limits at a tenth of their knots).
            if 8 * funcs.len() > self.variables() {
                return None;
            }
            // Y = P⁻¹ Fᵀ (the sign of each functional is that of its first
            // row's first coefficient: F_f = sign · row).
            let signs: Vec<f64> = funcs.iter().map(|row| if row[0].1 < 0.0 { -1.0 } else { 1.0 }).collect();
            let ys: Vec<Vec<f64>> = funcs
                .iter()
                .zip(&signs)
                .map(|(row, sg)| {
                    let mut y = vec![0.0; 3 * n];
                    for &(j, v) in row.iter() {
                        y[j] += sg * v;
                    }
                    let mut r = vec![0.0; n];
                    for d in 0..3 {
                        if (0..n).all(|i| y[3 * i + d] == 0.0) {
                            continue;
                        }
                        for (i, ri) in r.iter_mut().enumerate() {
                            *ri = y[3 * i + d];
                        }
                        self.band.solve(&mut r);
                        for (i, ri) in r.iter().enumerate() {
                            y[3 * i + d] = *ri;
                        }
                    }
                    y
                })
                .collect();
            let nf = funcs.len();
            let mut m = vec![vec![0.0; nf]; nf];
            for f in 0..nf {
                for g in 0..nf {
                    m[f][g] = signs[g] * funcs[g].iter().map(|&(j, v)| v * ys[f][j]).sum::<f64>();
                }
            }
            // Symmetric in exact arithmetic; its upper triangle is the cost.
            let (mut pi, mut pj, mut pv) = (vec![], vec![], vec![]);
            for f in 0..nf {
                for g in f..nf {
                    if m[f][g] != 0.0 {
                        pi.push(f);
                        pj.push(g);
                        pv.push(0.5 * (m[f][g] + m[g][f]));
                    }
                }
            }
            let (mut ai, mut aj, mut av, mut bv) = (vec![], vec![], vec![], vec![]);
            let mut cones = vec![];
            for (c, &(_, len, soc)) in blocks.iter().enumerate() {
                if kept[c] {
                    cones.push(if soc {
                        SupportedConeT::SecondOrderConeT(len)
                    } else {
                        SupportedConeT::NonnegativeConeT(len)
                    });
                }
            }
            for (i, (r, f)) in row_of.iter().enumerate() {
                bv.push(s_free[*r]);
                if let Some((f, sign)) = f {
                    for g in 0..nf {
                        if m[*f][g] != 0.0 {
                            ai.push(i);
                            aj.push(g);
                            av.push(sign * m[*f][g]);
                        }
                    }
                }
            }
            let pm = CscMatrix::new_from_triplets(nf, nf, pi, pj, pv);
            let am = CscMatrix::new_from_triplets(row_of.len(), nf, ai, aj, av);
            let mut settings = Self::settings();
            settings.max_iter = max_iter;
            settings.tol_gap_abs = 1e-10;
            settings.tol_gap_rel = 1e-10;
            settings.tol_feas = 1e-10;
            let mut solver = DefaultSolver::new(&pm, &vec![0.0; nf], &am, &bv, &cones, settings).ok()?;
            solver.solve();
            let sol = &solver.solution;
            if sol.status != SolverStatus::Solved || !sol.x.iter().all(|v| v.is_finite()) {
                return None;
            }
            iterations += sol.iterations;
            z = free.to_vec();
            for (y, mu) in ys.iter().zip(&sol.x) {
                for (zj, yj) in z.iter_mut().zip(y) {
                    *zj += mu * yj;
                }
            }
            s = self.slack_of(&z, &b);
        }
        None
    }
}

/// y = M x for a CSC matrix.
fn csc_mul(m: &CscMatrix<f64>, x: &[f64]) -> Vec<f64> {
    let mut y = vec![0.0; m.m];
    for (j, xj) in x.iter().enumerate().take(m.n) {
        for k in m.colptr[j]..m.colptr[j + 1] {
            y[m.rowval[k]] += m.nzval[k] * xj;
        }
    }
    y
}

/// y = M x for a symmetric matrix stored as its upper triangle (CSC).
fn sym_upper_mul(m: &CscMatrix<f64>, x: &[f64]) -> Vec<f64> {
    let mut y = vec![0.0; m.n];
    for j in 0..m.n {
        for k in m.colptr[j]..m.colptr[j + 1] {
            let (i, v) = (m.rowval[k], m.nzval[k]);
            y[i] += v * x[j];
            if i != j {
                y[j] += v * x[i];
            }
        }
    }
    y
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits() -> Limits {
        Limits { speed: 1.5, horizontal: None, climb: None, descent: None, accel: 0.5, vertical_accel: 0.5, jerk: None }
    }

    /// A zig-zag too sharp for the limits: the solve must correct it.
    fn problem() -> (Structure, Vec<[f64; 3]>) {
        let knots = 30;
        let goals: Vec<[f64; 3]> = (0..knots)
            .map(|k| {
                let f = k as f64;
                [f, if k % 2 == 0 { 0.0 } else { 1.2 }, 0.1 * f]
            })
            .collect();
        let mut x = vec![goals[0]];
        x.extend_from_slice(&goals);
        x.push(goals[knots - 1]);
        let st = Structure::new(knots, vec![vec![0.0, 0.5]; knots - 1], vec![false; knots - 1], &limits());
        (st, x)
    }

    #[test]
    fn every_solve_factors_with_qdldl_by_name() {
        // Named, not "auto": with clarabel's faer-sparse feature on, "auto"
        // would pick faer for some sizes and the output would change.
        let (st, _) = problem();
        let s = st.solver().unwrap();
        assert_eq!(s.settings().direct_solve_method, "qdldl");
        assert_eq!(st.solver_limited(5).unwrap().settings().direct_solve_method, "qdldl");
        assert_eq!(st.solver_with(Backend::Qdldl).unwrap().settings().direct_solve_method, "qdldl");
        assert_eq!(Backend::Qdldl.method(), "qdldl");
    }

    #[cfg(feature = "faer")]
    #[test]
    fn faer_solves_the_same_problem_to_the_same_spline() {
        let (st, x) = problem();
        let (p, q) = (x[0], x[x.len() - 1]);
        let mut a = st.solver_with(Backend::Qdldl).unwrap();
        let mut b = st.solver_with(Backend::Faer).unwrap();
        assert_eq!(b.settings().direct_solve_method, "faer");
        let (sa, _, za) = st.solve(&mut a, &x, &p, &q).unwrap();
        let (sb, _, zb) = st.solve(&mut b, &x, &p, &q).unwrap();
        assert_eq!(sa, clarabel::solver::SolverStatus::Solved);
        assert_eq!(sb, clarabel::solver::SolverStatus::Solved);
        let (ca, cb) = (st.control(&za, &p, &q), st.control(&zb, &p, &q));
        let (oa, ob) = (st.objective(&ca, &x), st.objective(&cb, &x));
        assert!(oa > 1e-3, "the limits bind: {oa}");
        assert!((oa - ob).abs() <= 1e-6 * oa, "{oa} vs {ob}");
        for (u, v) in ca.iter().zip(&cb) {
            for d in 0..3 {
                assert!((u[d] - v[d]).abs() < 1e-5, "{u:?} vs {v:?}");
            }
        }
    }
}
