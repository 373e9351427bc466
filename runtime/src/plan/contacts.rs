//! Planning for the constrained methods: which contacts to make with a
//! ball-tipped tool in sockets (ball joints) or with a stylus on plane
//! patches, at sites the user gives (`docs/methods.md`, "Planning").
//!
//! Candidates are configurations that reach each site (inverse kinematics
//! from random starts within the limits and the margin, distinct from each
//! other). A site's own unknowns (a centre, a plane) are eliminated from the
//! information: with `G_b` the information on site b's unknowns and `C_b`
//! its coupling with the robot's, the robot's information is the Schur
//! complement `S = P + sum_b (sum_i A_i^T A_i - C_b^T G_b^-1 C_b)`, and a
//! contact `[A | G]` added to site b raises it by the rank-k term
//! `V^T (I + G G_b^-1 G^T)^-1 V`, `V = A - G G_b^-1 C_b`. The greedy and
//! exchange steps of the classical plan then run on that term.

use nalgebra::{DMatrix, Vector3};
use rand::Rng;

use super::{Criterion, Plan, PlanError, PlanOptions, draw_within, margin_limits, near};
use crate::methods::constrained::{self, Constraint};
use crate::robot::Robot;

/// Where the contacts of a constrained method are made, in the robot's
/// world frame (m).
#[derive(Clone, Debug, PartialEq)]
pub enum Site {
    /// A ball joint: the socket's centre, where the tool point is held.
    Ball(Vector3<f64>),
    /// A plane the tool point touches within `half_size` of `point` (a
    /// square patch across the unit `normal`).
    Plane {
        /// A point of the plane, the patch's centre.
        point: Vector3<f64>,
        /// The plane's unit normal.
        normal: Vector3<f64>,
        /// Half the side of the patch (m).
        half_size: f64,
    },
}

impl Site {
    fn constraint(&self) -> Constraint {
        match self {
            Site::Ball(_) => Constraint::Ball,
            Site::Plane { .. } => Constraint::Plane,
        }
    }

    /// Rows of one contact.
    fn rows(&self) -> usize {
        self.constraint().rows()
    }

    /// Where a contact is sought: the ball's centre, or a point of the
    /// plane's patch drawn uniformly.
    pub fn goal(&self, rng: &mut impl Rng) -> Vector3<f64> {
        match self {
            Site::Ball(c) => *c,
            Site::Plane {
                point,
                normal,
                half_size,
            } => {
                let (u, v) = crate::pose::perpendiculars(normal);
                point + u * rng.random_range(-half_size..=*half_size) + v * rng.random_range(-half_size..=*half_size)
            }
        }
    }

    fn describe(&self, label: &str) -> String {
        match self {
            Site::Ball(c) => format!("ball {label} at ({:.4}, {:.4}, {:.4}) m", c.x, c.y, c.z),
            Site::Plane { point: c, .. } => {
                format!("plane {label} at ({:.4}, {:.4}, {:.4}) m", c.x, c.y, c.z)
            }
        }
    }
}

/// A candidate contact: its site, readings and whitened rows on the kept
/// robot parameters (`a`) and on its site's own unknowns (`g`).
struct Contact {
    site: usize,
    q: Vec<f64>,
    a: DMatrix<f64>,
    g: DMatrix<f64>,
}

/// The gain of adding the whitened block `b` (`bt` its transpose) to the
/// information M whose inverse is `minv` (`g = M^-1 A M^-1`, `diag` M's
/// diagonal): the decrease of `tr(M^-1 A)` (accuracy), of `-log det M` (D),
/// or of O1's objective. `c`, `bg`, `s`, `t` are buffers of the block's
/// shape.
#[allow(clippy::too_many_arguments)]
fn gain(
    criterion: Criterion,
    b: &DMatrix<f64>,
    bt: &DMatrix<f64>,
    minv: &DMatrix<f64>,
    g: &DMatrix<f64>,
    diag: &[f64],
    c: &mut DMatrix<f64>,
    bg: &mut DMatrix<f64>,
    s: &mut DMatrix<f64>,
    t: &mut DMatrix<f64>,
) -> f64 {
    // S = I + B M^-1 B^T.
    c.gemm(1.0, b, minv, 0.0);
    s.fill_with_identity();
    s.gemm(1.0, c, bt, 1.0);
    match criterion {
        Criterion::Accuracy => {
            // T = B G B^T; the gain is tr(S^-1 T).
            bg.gemm(1.0, b, g, 0.0);
            t.gemm(1.0, bg, bt, 0.0);
            s.clone().cholesky().map_or(0.0, |ch| ch.solve(t).trace())
        }
        Criterion::D => s.determinant().ln(),
        Criterion::O1 => super::o1_gain(
            s.determinant().ln(),
            b.column_iter().map(|c| c.norm_squared()),
            diag.iter().copied(),
        ),
    }
}

/// Inverse-kinematics starts tried per candidate wanted.
const TRIES: usize = 4;

/// Plans `n` contacts at `sites` (labelled) for the ball or plane method
/// (all sites of one kind), from `opts.candidates` candidates shared among
/// the sites; the accuracy is predicted over configurations within the
/// limits, as for the classical plan. An error names a site no configuration
/// within the limits and the margin reaches.
pub fn plan_contacts<R: Robot>(
    robot: &R,
    n: usize,
    sites: &[(String, Site)],
    opts: &PlanOptions,
) -> Result<Plan, PlanError> {
    use rand::SeedableRng;
    use rand::seq::SliceRandom;
    let model = robot.model();
    let Some((_, first)) = sites.first() else {
        return Err(PlanError("no site (ball or plane) to plan contacts at".into()));
    };
    let constraint = first.constraint();
    if sites.iter().any(|(_, s)| s.constraint() != constraint) {
        return Err(PlanError("the sites are either all balls or all planes".into()));
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(opts.seed);
    let limits = margin_limits(model, opts.margin)?;
    let within = |q: &[f64]| q.iter().zip(&limits).all(|(v, (lo, hi))| lo <= v && v <= hi);
    let xi = model.xi();
    let prep = robot.prepare(&xi);
    let ik = crate::ik::Options::default();
    // Candidates: distinct configurations reaching each site.
    let per_site = (opts.candidates / sites.len()).max(2);
    let mut reached: Vec<Vec<Vec<f64>>> = Vec::with_capacity(sites.len());
    for (label, site) in sites {
        let mut found: Vec<Vec<f64>> = Vec::new();
        for _ in 0..TRIES * per_site {
            if found.len() == per_site {
                break;
            }
            let goal = site.goal(&mut rng);
            let q0 = draw_within(&limits, &mut rng);
            let goal = crate::Pose::from_parts(nalgebra::Matrix3::identity(), goal);
            if let Ok(q) = crate::ik::solve(robot, &prep, &goal, &q0, crate::ik::Target::Position, &ik)
                && within(&q)
                && !found.iter().any(|f| near(f, &q))
            {
                found.push(q);
            }
        }
        if found.len() < 2 {
            return Err(PlanError(format!(
                "{}: {} configurations within the joint limits (less the margin) reach it, of {} tries; contacts need at least 2",
                site.describe(label),
                found.len(),
                TRIES * per_site
            )));
        }
        reached.push(found);
    }
    // What the candidates can identify, as the calibration judges it (the
    // gauge and the length reference held).
    let mut groups = crate::data::Groups::default();
    for ((label, _), found) in sites.iter().zip(&reached) {
        groups.push_group(label.clone(), found.clone());
    }
    let (id, notes) = constrained::identifiability(robot, &groups, constraint, 1e-8);
    let p = xi.len();
    let names = model.free_names();
    // The analysis covers the robot's parameters less the gauge, and the
    // sites' unknowns: the kept robot parameters, by name.
    let kept: Vec<usize> = id
        .kept
        .iter()
        .filter_map(|&k| names.iter().position(|n| *n == id.names[k]))
        .collect();
    if kept.is_empty() {
        return Err(PlanError(
            notes
                .first()
                .cloned()
                .unwrap_or_else(|| "the candidates identify no parameter".into()),
        ));
    }
    let pk = kept.len();
    let k = first.rows();
    let sp = 1.0 / opts.noise.pos;
    let mut cols = vec![[0.0; 6]; p];
    let mut contacts: Vec<Contact> = Vec::new();
    for (si, found) in reached.iter().enumerate() {
        for q in found {
            let pose = robot.pose_param_jacobian(&prep, q, &mut cols);
            let (a, g) = match &sites[si].1 {
                Site::Ball(_) => (
                    DMatrix::from_fn(3, pk, |r, c| cols[kept[c]][r] * sp),
                    DMatrix::from_diagonal_element(3, 3, -sp),
                ),
                Site::Plane { normal, .. } => {
                    // n = R0 (cos a cos b, sin a cos b, sin b) at a = b = 0:
                    // the normal turns along two perpendiculars.
                    let (u, v) = crate::pose::perpendiculars(normal);
                    let a = DMatrix::from_fn(1, pk, |_, c| {
                        let col = &cols[kept[c]];
                        normal.dot(&Vector3::new(col[0], col[1], col[2])) * sp
                    });
                    let g = DMatrix::from_row_slice(1, 3, &[u.dot(&pose.pos) * sp, v.dot(&pose.pos) * sp, sp]);
                    (a, g)
                }
            };
            contacts.push(Contact {
                site: si,
                q: q.clone(),
                a,
                g,
            });
        }
    }
    // The mean position information over configurations within the limits,
    // so that tr(S^-1 A) is their mean predicted position variance.
    let mut a_held = DMatrix::zeros(pk, pk);
    let held = 200;
    for _ in 0..held {
        let q = draw_within(&limits, &mut rng);
        robot.pose_param_jacobian(&prep, &q, &mut cols);
        let j = DMatrix::from_fn(3, pk, |r, c| cols[kept[c]][r]);
        a_held += j.transpose() * &j;
    }
    a_held /= held as f64;
    // Weak priors: a millionth of one average contact's information, on the
    // robot's parameters and on the sites' unknowns.
    let m = contacts[0].g.ncols();
    let mean = |f: &dyn Fn(&Contact) -> f64, width: usize| {
        contacts.iter().map(f).sum::<f64>() / (contacts.len() * width) as f64
    };
    let prior_robot = 1e-6 * mean(&|c| c.a.norm_squared(), pk);
    let prior_site = 1e-6 * mean(&|c| c.g.norm_squared(), m);
    let design = Design {
        contacts: &contacts,
        sites: sites.len(),
        pk,
        m,
        k,
        prior_robot,
        prior_site,
        a_held: &a_held,
        criterion: opts.criterion,
    };
    let chosen = design.choose(n);
    let planned: Vec<f64> = (1..=chosen.len())
        .map(|i| design.variance(&chosen[..i]).sqrt())
        .collect();
    let mut order: Vec<usize> = (0..contacts.len()).collect();
    order.shuffle(&mut rng);
    order.truncate(3 * n);
    let random = (1..=order.len()).map(|i| design.variance(&order[..i]).sqrt()).collect();
    Ok(Plan {
        configs: chosen.iter().map(|&i| contacts[i].q.clone()).collect(),
        identifiable: kept.iter().map(|&c| names[c].clone()).collect(),
        planned,
        random,
        labels: chosen.iter().map(|&i| sites[contacts[i].site].0.clone()).collect(),
        determined: None,
        bound: None,
        candidates: contacts.len(),
    })
}

/// The greedy-exchange design over candidate contacts.
struct Design<'a> {
    contacts: &'a [Contact],
    sites: usize,
    /// Kept robot parameters, unknowns per site, rows per contact.
    pk: usize,
    m: usize,
    k: usize,
    prior_robot: f64,
    prior_site: f64,
    a_held: &'a DMatrix<f64>,
    criterion: Criterion,
}

/// One site's sums over its chosen contacts: `G_b` (with the prior), `C_b`
/// and `sum A^T A`, and once they are summed, `G_b`'s Cholesky factor and
/// `H_b = G_b^-1 C_b` (shared by every candidate of the site).
struct SiteInfo {
    g: DMatrix<f64>,
    c: DMatrix<f64>,
    aa: DMatrix<f64>,
    solved: Option<(nalgebra::Cholesky<f64, nalgebra::Dyn>, DMatrix<f64>)>,
}

impl Design<'_> {
    /// Each site's sums and the robot's information S over `chosen`.
    fn information(&self, chosen: &[usize]) -> (Vec<SiteInfo>, DMatrix<f64>) {
        let (pk, m) = (self.pk, self.m);
        let mut info: Vec<SiteInfo> = (0..self.sites)
            .map(|_| SiteInfo {
                g: DMatrix::identity(m, m) * self.prior_site,
                c: DMatrix::zeros(m, pk),
                aa: DMatrix::zeros(pk, pk),
                solved: None,
            })
            .collect();
        for &i in chosen {
            let ct = &self.contacts[i];
            let s = &mut info[ct.site];
            s.g += ct.g.transpose() * &ct.g;
            s.c += ct.g.transpose() * &ct.a;
            s.aa += ct.a.transpose() * &ct.a;
        }
        let mut total = DMatrix::identity(pk, pk) * self.prior_robot;
        for s in info.iter_mut() {
            s.solved = s.g.clone().cholesky().map(|ch| {
                let h = ch.solve(&s.c);
                (ch, h)
            });
            if let Some((_, h)) = &s.solved {
                total += &s.aa - s.c.transpose() * h;
            }
        }
        (info, total)
    }

    /// `tr(S^-1 A)` over `chosen`: the mean predicted position variance.
    fn variance(&self, chosen: &[usize]) -> f64 {
        let (_, s) = self.information(chosen);
        s.cholesky()
            .map_or(f64::INFINITY, |c| (c.inverse() * self.a_held).trace())
    }

    fn objective(&self, chosen: &[usize]) -> f64 {
        match self.criterion {
            Criterion::Accuracy => self.variance(chosen),
            Criterion::D => {
                let (_, s) = self.information(chosen);
                -s.cholesky().map_or(f64::NEG_INFINITY, |c| c.ln_determinant())
            }
            Criterion::O1 => super::o1_objective(&self.information(chosen).1),
        }
    }

    /// The whitened block contact `i` adds to the robot's information,
    /// given its site's sums: `L^-1 V` with `L L^T = I + G G_b^-1 G^T`.
    fn block(&self, i: usize, info: &[SiteInfo]) -> Option<DMatrix<f64>> {
        let ct = &self.contacts[i];
        let (ch, h) = info[ct.site].solved.as_ref()?;
        let v = &ct.a - &ct.g * h;
        let w = DMatrix::identity(self.k, self.k) + &ct.g * ch.solve(&ct.g.transpose());
        w.cholesky()?.l().solve_lower_triangular(&v)
    }

    /// The candidate whose contact most improves the criterion on top of
    /// `chosen` (never one of them nor a near-duplicate), at site `at` where
    /// given.
    fn best_added(&self, chosen: &[usize], at: Option<usize>) -> Option<usize> {
        let (info, s) = self.information(chosen);
        let diag: Vec<f64> = s.diagonal().iter().copied().collect();
        let minv = s.cholesky()?.inverse();
        let g = &minv * self.a_held * &minv;
        let (k, pk) = (self.k, self.pk);
        let (mut c, mut bg) = (DMatrix::zeros(k, pk), DMatrix::zeros(k, pk));
        let (mut sk, mut t) = (DMatrix::zeros(k, k), DMatrix::zeros(k, k));
        let mut best: Option<(usize, f64)> = None;
        for i in (0..self.contacts.len()).filter(|&i| at.is_none_or(|s| self.contacts[i].site == s)) {
            if chosen
                .iter()
                .any(|&c| c == i || near(&self.contacts[c].q, &self.contacts[i].q))
            {
                continue;
            }
            let Some(b) = self.block(i, &info) else { continue };
            let v = gain(
                self.criterion,
                &b,
                &b.transpose(),
                &minv,
                &g,
                &diag,
                &mut c,
                &mut bg,
                &mut sk,
                &mut t,
            );
            if best.is_none_or(|(_, w)| v > w) {
                best = Some((i, v));
            }
        }
        best.map(|(i, _)| i)
    }

    /// Two contacts per site to start (a site's first contact alone only
    /// places its centre, so a greedy step would never open a new site:
    /// its first candidate, then the best second one), then greedy, then
    /// exchange passes (as the classical plan).
    fn choose(&self, n: usize) -> Vec<usize> {
        let mut chosen: Vec<usize> = Vec::with_capacity(n);
        for site in 0..self.sites {
            if chosen.len() + 2 > n {
                break;
            }
            let Some(first) = (0..self.contacts.len()).find(|&i| self.contacts[i].site == site) else {
                continue;
            };
            chosen.push(first);
            if let Some(second) = self.best_added(&chosen, Some(site)) {
                chosen.push(second);
            }
        }
        while chosen.len() < n {
            let Some(i) = self.best_added(&chosen, None) else { break };
            chosen.push(i);
        }
        for _pass in 0..super::exchange::EXCHANGE_PASSES {
            let mut improved = false;
            for slot in 0..chosen.len() {
                let others: Vec<usize> = chosen
                    .iter()
                    .enumerate()
                    .filter(|&(k, _)| k != slot)
                    .map(|(_, &c)| c)
                    .collect();
                let Some(j) = self.best_added(&others, None) else {
                    continue;
                };
                if j == chosen[slot] {
                    continue;
                }
                let mut swapped = chosen.clone();
                swapped[slot] = j;
                if self.objective(&swapped) < self.objective(&chosen) * (1.0 - 1e-9) {
                    chosen = swapped;
                    improved = true;
                }
            }
            if !improved {
                break;
            }
        }
        chosen
    }
}
