//! The one calibration driver: what every method shares, from the start to
//! the uncertainty, around the problem each method brings
//! ([`Experiment`]).
//!
//! 1. The method's start: the unknowns `[xi | extras]` and their starting
//!    values, which of them the data may identify (not the gauge, not the
//!    length reference, not what the setup holds), where the others are held.
//! 2. Identifiability on the whitened regressor at the start; the weights
//!    settled on that linear model where the method provides one (classical),
//!    else a loose first pass.
//! 3. Levenberg-Marquardt on the identifiable unknowns, repeated while the
//!    weights estimated from its residuals move (`weights::weight_change`);
//!    identifiability judged again at the estimate (a start can hide an
//!    effect: a tool point on the last axis hides its gear) and the fit
//!    repeated once where that adds unknowns.
//! 4. Covariance, standard deviations, correlations, the predicted position
//!    uncertainty, and the plausibility check of the robot parameters.

use crate::calibrate::Sigmas;
use crate::calibrate::plausibility::{Implausible, implausible_parameters, wrap_angles};
use crate::calibrate::regressor::RegressorParts;
use crate::calibrate::result::Calibration;
use crate::calibrate::uncertainty::{chi_square_tail, predict};
use crate::calibrate::weights::{settle_weights, weight_change};
use crate::calibrate::{CalibrationError, Settings};
use crate::identify::{self, Identifiability};
use crate::model::Unit;
use crate::robot::Robot;
use crate::solve::{self, Arrow, Loss, Problem, Solution, Triangular};
use std::sync::Arc;

/// The significance level at which unknowns that only the estimate makes
/// identifiable are kept.
pub const SIGNIFICANCE: f64 = 0.01;

/// The unknowns of a calibration and where the fit starts.
#[derive(Clone, Debug)]
pub struct Unknowns {
    /// Names of `[xi | extras]`.
    pub names: Vec<String>,
    /// Their units (what a report converts to the file's units; `Ratio` for
    /// pixels and other values that stay as they are).
    pub units: Vec<Unit>,
    /// Number of robot parameters at the front.
    pub p: usize,
    /// Starting values.
    pub start: Vec<f64>,
    /// Where an unknown the data cannot identify is held (its offset moved
    /// onto the unknowns that absorb it).
    pub reference: Vec<f64>,
    /// The unknowns the identifiability analysis may keep, ascending.
    pub candidates: Vec<usize>,
    /// Observations behind the regressor (poses, configurations), for the
    /// observability index.
    pub observations: usize,
    /// What the method cannot see, its length reference, in words.
    pub notes: Vec<String>,
}

impl Unknowns {
    /// The typical errors of the candidates (`identify::typical_errors`):
    /// of a dependent group the analysis keeps those whose errors have the
    /// largest effects.
    pub fn candidates_typical_errors(&self) -> Vec<f64> {
        let all = crate::identify::typical_errors(&self.units, self.p);
        self.candidates.iter().map(|&c| all[c]).collect()
    }
}

/// What a calibration method brings to the driver.
pub trait Experiment: Sync {
    /// The robot's kinematics.
    type Robot: Robot;
    /// The least-squares problem over some of the unknowns.
    type Problem<'a>: Problem
    where
        Self: 'a;
    /// What the method reports besides the common result.
    type Extra;

    /// The robot.
    fn robot(&self) -> &Self::Robot;

    /// The unknowns and the start; an error where the inputs cannot make a
    /// calibration.
    fn unknowns(&self, settings: &Settings) -> Result<Unknowns, CalibrationError>;

    /// The problem over the unknowns `active` of `full` (the others held),
    /// rows whitened by `weights`.
    fn problem(&self, active: Vec<usize>, full: Vec<f64>, weights: Sigmas) -> Self::Problem<'_>;

    /// Whether the residuals have an orientation block with its own weight.
    fn has_orientation(&self) -> bool;

    /// The weights a fit would start with where the settings give none.
    fn default_weights(&self) -> Sigmas {
        crate::defaults::ANALYSIS_WEIGHTS
    }

    /// The robust loss of the fit.
    fn loss(&self) -> Loss {
        Loss::Squared
    }

    /// The problem linearised once at the start, split by weight, where the
    /// method has it cheaply: the identifiable set and the weights then
    /// settle on it, and the first fit starts from its factor.
    fn linear_model(&self, _unknowns: &Unknowns) -> Option<RegressorParts> {
        None
    }

    /// Where the solver starts, where not at the unknowns' start (which the
    /// identifiability analysis and the weights still see): an earlier fit
    /// of the same data, a few iterations from the end.
    fn solver_start(&self) -> Option<&[f64]> {
        None
    }

    /// Whether the linear model's factor is the problem's at the start, so
    /// that the first fit can start from it (not where the problem has rows
    /// besides the observations', such as a prior's).
    fn linear_model_is_the_problem(&self) -> bool {
        true
    }

    /// Robust standard deviations of the residual blocks at `full`.
    fn estimate_weights(&self, full: &[f64]) -> Sigmas;

    /// An error where `equations` rows are too few for `identifiable`
    /// unknowns.
    fn check_equations(&self, equations: usize, identifiable: usize) -> Result<(), CalibrationError>;

    /// What to check when robot parameters moved implausibly far.
    fn implausible_advice(&self) -> &'static str;

    /// The configurations over which the calibrated tool point's uncertainty
    /// is predicted (`None`: the method does not see the tool point).
    fn prediction_configs(&self) -> Option<&[Vec<f64>]>;

    /// The method's own part of the result, with a warning and notes of its
    /// own, from the finished fit.
    fn finish(&self, fit: &Finished<'_>) -> (Self::Extra, Option<String>, Vec<String>);
}

/// The fit as the driver leaves it, for [`Experiment::finish`].
pub struct Finished<'a> {
    /// The unknowns and the start.
    pub unknowns: &'a Unknowns,
    /// The estimate `[xi | extras]`.
    pub estimate: &'a [f64],
    /// The identifiability analysis (over the candidates).
    pub identifiability: &'a Identifiability,
    /// The weights the last fit used.
    pub weights: Sigmas,
    /// The last solve.
    pub solution: &'a Solution,
}

/// What the analysis at the estimate changed.
enum Reanalysis {
    /// Nothing (or a refit that did not converge, undone).
    Unchanged,
    /// These unknowns were added and fitted.
    Fitted(Vec<String>),
    /// These would be identifiable, but the score test's p-value is not
    /// below [`SIGNIFICANCE`]: held.
    Held(Vec<String>, f64),
}

/// The fit before the unknowns the estimate made identifiable were added.
struct Earlier {
    solution: Solution,
    active: Vec<usize>,
    full: Vec<f64>,
    id: Identifiability,
    weights: Sigmas,
}

/// Moves the offset of each dropped unknown from its reference onto the
/// kept unknowns that absorb it (exact where they act as a sum, first order
/// otherwise; the solve polishes), and holds it at the reference.
fn hold_dropped(id: &Identifiability, candidates: &[usize], full: &mut [f64], reference: &[f64]) {
    for d in &id.dropped {
        let at = candidates[d.index];
        let delta = full[at] - reference[at];
        if delta == 0.0 {
            continue;
        }
        if let identify::Absorbed::By(list) = &d.absorbed {
            for &(k, c) in list {
                full[candidates[k]] += c * delta;
            }
        }
        full[at] = reference[at];
    }
}

/// Calibrates by `exp`: identifiability, the weighted fit, uncertainty, in
/// the four stages of the [module docs](self).
pub fn calibrate<E: Experiment>(exp: &E, settings: &Settings) -> Result<Calibration<E::Extra>, CalibrationError> {
    let (stages, weights) = Stages::start(exp, settings)?;
    let (id, weights) = stages.identify(weights);
    // The number of residuals depends on the data alone, not on the values.
    let m = exp.problem(Vec::new(), stages.u.start.clone(), weights).n_residuals();
    exp.check_equations(m, id.rank())?;
    let fit = stages.fit(id, weights, m)?;
    Ok(stages.conclude(fit, m))
}

/// What the stages share: the method, the settings, the unknowns and what
/// the identifiability analysis needs of them.
struct Stages<'a, E: Experiment> {
    exp: &'a E,
    settings: &'a Settings,
    u: Unknowns,
    orientation: bool,
    /// Whether the weights are estimated from the residuals.
    estimate: bool,
    loss: Loss,
    /// The problem linearised once at the start, where the method has it.
    linear: Option<RegressorParts>,
    /// With the plain loss and a linear model the weights settle on it (no
    /// refit per estimate), and the identifiable set with them; otherwise a
    /// loose first pass estimates them.
    settled: bool,
    cand_names: Vec<String>,
    typical: Vec<f64>,
}

/// Where stage 3 is: the estimate, the identifiable set and the weights
/// as they move, and the work done.
struct Progress {
    full: Vec<f64>,
    id: Identifiability,
    weights: Sigmas,
    passes: usize,
    iterations: usize,
    evaluations: usize,
}

/// What stage 3 leaves: the last solve over the unknowns `active`.
struct Fit {
    solution: Solution,
    active: Vec<usize>,
    progress: Progress,
    reanalysed: Reanalysis,
}

impl<'a, E: Experiment> Stages<'a, E> {
    /// Stage 1: the method's unknowns and start, and the weights a fit
    /// starts with (the settings', else the method's defaults).
    fn start(exp: &'a E, settings: &'a Settings) -> Result<(Self, Sigmas), CalibrationError> {
        let u = exp.unknowns(settings)?;
        let orientation = exp.has_orientation();
        let defaults = exp.default_weights();
        let weights = Sigmas {
            pos: settings.sigma_pos.unwrap_or(defaults.pos),
            rot: settings.sigma_rot.unwrap_or(defaults.rot),
        };
        let estimate = settings.sigma_pos.is_none() || (orientation && settings.sigma_rot.is_none());
        let loss = exp.loss();
        let linear = exp.linear_model(&u);
        let stages = Stages {
            exp,
            settings,
            orientation,
            estimate,
            loss,
            // One weight alone does not move the estimate: nothing to settle.
            settled: estimate && loss == Loss::Squared && linear.is_some(),
            linear,
            cand_names: u.candidates.iter().map(|&c| u.names[c].clone()).collect(),
            typical: u.candidates_typical_errors(),
            u,
        };
        Ok((stages, weights))
    }

    /// The analysis of the problem linearised at `at` (whitened by `w`),
    /// keeping the set `keep` where it is still independent there.
    fn analyse_at(&self, at: &[f64], w: Sigmas, keep: &[usize]) -> Identifiability {
        let (u, tol) = (&self.u, self.settings.rank_tolerance);
        let pr = self.exp.problem(u.candidates.clone(), at.to_vec(), w);
        let x = unknowns_of(at, &u.candidates);
        // Groups of unknowns only their own rows see are eliminated first
        // (unless one of them is not determined by its rows).
        if let Some(st) = pr.structure() {
            let (arrow, ..) = Arrow::factor(&pr, &Arc::new(st), &x, Loss::Squared);
            if let Some(id) =
                identify::analyse_arrow(&arrow, &self.cand_names, &self.typical, u.observations, tol, keep)
            {
                return id;
            }
        }
        let mut t = Triangular::new(u.candidates.len());
        pr.linearize(&x, 0..pr.n_blocks(), &mut |_, r, j| t.add(j, r, 1.0));
        t.finish();
        identify::analyse_keeping(&t.r(), &self.cand_names, &self.typical, u.observations, tol, keep)
    }

    /// The analysis at the start under weights `w`: on the linear model
    /// where the method has one.
    fn analyse(&self, w: Sigmas) -> Identifiability {
        match &self.linear {
            Some(parts) => identify::analyse(
                &parts.weighted(w),
                &self.cand_names,
                &self.typical,
                self.u.observations,
                self.settings.rank_tolerance,
            ),
            None => self.analyse_at(&self.u.start, w, &[]),
        }
    }

    /// Stage 2: what the data can identify at the start, and the weights
    /// settled on the linear model where that applies.
    fn identify(&self, mut weights: Sigmas) -> (Identifiability, Sigmas) {
        let estimate_at = |full: &[f64]| self.exp.estimate_weights(full);
        let id = match &self.linear {
            Some(parts) if self.settled && self.orientation => {
                // The identifiable set under the starting weights only serves to
                // settle them.
                let first = identify::identifiable_columns(
                    &parts.weighted(weights),
                    &self.typical,
                    self.settings.rank_tolerance,
                );
                weights = settle_weights(parts, &first, weights, self.settings, self.orientation, estimate_at);
                let id = self.analyse(weights);
                if id.kept != first {
                    weights = settle_weights(parts, &id.kept, weights, self.settings, self.orientation, estimate_at);
                }
                id
            }
            _ => self.analyse(weights),
        };
        (id, weights)
    }

    /// Stage 3: the weighted fits, and the identifiability judged again at
    /// the estimate (`m` residuals).
    fn fit(&self, id: Identifiability, weights: Sigmas, m: usize) -> Result<Fit, CalibrationError> {
        let u = &self.u;
        let mut full = self.exp.solver_start().map_or_else(|| u.start.clone(), <[f64]>::to_vec);
        hold_dropped(&id, &u.candidates, &mut full, &u.reference);
        let mut at = Progress {
            full,
            id,
            weights,
            passes: 0,
            iterations: 0,
            evaluations: 0,
        };
        let mut reanalysed = Reanalysis::Unchanged;
        let mut earlier: Option<Earlier> = None;
        let (solution, active) = loop {
            let (sol, active) = self.fit_weighted(&mut at);
            // What the data can identify was judged at the start; a tool point
            // the nominal puts on the last axis hides that axis's gear until its
            // offset is fitted. Judged again at the estimate, once, keeping what
            // was fitted (trading it for an equivalent unknown would move the
            // fit along the dependency, far at first order), and refitted from
            // there when something became identifiable and the data show it.
            if let Some(before) = earlier.take() {
                // A refit that did not converge does not replace a fit that did.
                if sol.stop.converged() {
                    break (sol, active);
                }
                let Earlier {
                    solution,
                    active,
                    full: f,
                    id: i,
                    weights: w,
                } = before;
                (at.full, at.id, at.weights) = (f, i, w);
                reanalysed = Reanalysis::Unchanged;
                break (solution, active);
            }
            if !sol.stop.converged() {
                break (sol, active);
            }
            let again = self.analyse_at(&at.full, at.weights, &at.id.kept);
            let gained: Vec<usize> = again.kept.iter().copied().filter(|k| !at.id.kept.contains(k)).collect();
            // Only additions: where the earlier set no longer holds at the
            // estimate, the fit moved too far for a first-order judgement.
            // An effect the estimate itself creates can be a near-singularity
            // of the frame parameters (a tool's alpha fitted to 0.01 degree
            // separates its theta from the last joint's by a thread: the
            // condition number went from 7.6 to 5e5 on a PUMA pose fit): what is
            // gained may not worsen the conditioning by more than a factor 10,
            // unless it stays clear of the rank threshold (its square root).
            let clear = again.condition() < (1.0 / self.settings.rank_tolerance.sqrt()).max(10.0 * at.id.condition());
            if gained.is_empty() || at.id.kept.iter().any(|k| !again.kept.contains(k)) || !clear {
                break (sol, active);
            }
            let p_value = self.score_test(&at, &again, gained.len(), m);
            let names: Vec<String> = gained.iter().map(|&k| self.cand_names[k].clone()).collect();
            if p_value.is_nan() || p_value >= SIGNIFICANCE {
                reanalysed = Reanalysis::Held(names, p_value);
                break (sol, active);
            }
            reanalysed = Reanalysis::Fitted(names);
            self.exp.check_equations(m, again.rank())?;
            earlier = Some(Earlier {
                solution: sol,
                active,
                full: at.full.clone(),
                id: at.id.clone(),
                weights: at.weights,
            });
            at.id = again;
            // The weights are estimated already: no loose first pass again.
            at.passes = at.passes.max(1);
        };
        if at.full.iter().any(|v| !v.is_finite()) {
            return Err(CalibrationError::Diverged);
        }
        Ok(Fit {
            solution,
            active,
            progress: at,
            reanalysed,
        })
    }

    /// Levenberg-Marquardt on the identifiable unknowns, repeated while the
    /// weights estimated from its residuals move; the last solve and its
    /// unknowns.
    fn fit_weighted(&self, at: &mut Progress) -> (Solution, Vec<usize>) {
        let (u, settings, loss) = (&self.u, self.settings, self.loss);
        loop {
            at.passes += 1;
            let active: Vec<usize> = at.id.kept.iter().map(|&k| u.candidates[k]).collect();
            // Before the weights are known, a loose fit is enough to estimate them.
            let mut options = settings.solver;
            if self.estimate && !self.settled && at.passes == 1 {
                options.cost_tolerance = options.cost_tolerance.max(1e-2);
            }
            // The first fit starts where the regressor was linearised.
            let first = self
                .linear
                .as_ref()
                .filter(|parts| {
                    at.passes == 1
                        && loss == Loss::Squared
                        && at.full == parts.xi()
                        && self.exp.linear_model_is_the_problem()
                })
                .map(|parts| parts.first_factor(&active, at.weights));
            let pr = self.exp.problem(active.clone(), at.full.clone(), at.weights);
            let x0 = unknowns_of(&at.full, &active);
            let sol = solve::levenberg_marquardt_from(&pr, &x0, loss, &options, first);
            at.iterations += sol.iterations;
            at.evaluations += sol.evaluations;
            for (&k, &v) in active.iter().zip(&sol.x) {
                at.full[k] = v;
            }
            if !self.estimate || at.passes >= 5 || !sol.stop.converged() {
                return (sol, active);
            }
            let new = settings.weights_from(self.exp.estimate_weights(&at.full), self.orientation, at.weights);
            let change = weight_change(at.weights, new, self.orientation, loss == Loss::Squared);
            let first_unsettled = at.passes == 1 && !self.settled;
            if !first_unsettled && change < 0.05 {
                // The weights have settled: this fit used weights within 5 %
                // of their new estimate, and they are the ones reported (and
                // that the covariance is scaled with), so that the same
                // weights given reproduce this estimate.
                return (sol, active);
            }
            at.weights = new;
            // A new ratio of two weights may change what is identifiable;
            // one weight only scales the regressor.
            if first_unsettled && self.orientation {
                let again = self.analyse(at.weights);
                if again.kept != at.id.kept {
                    hold_dropped(&again, &u.candidates, &mut at.full, &u.reference);
                }
                at.id = again;
            }
        }
    }

    /// The score test of unknowns the estimate made identifiable (`again`
    /// keeps `gained` more): the decrease of the whitened sum of squares one
    /// Gauss-Newton step with them would give, against chi-square with one
    /// degree per unknown, from the linearisation at the estimate (no refit
    /// to reject them). They are fitted where the p-value is below
    /// [`SIGNIFICANCE`]: effects below the noise would only be fitted to it
    /// (a PUMA wrist seen through a 1 mm tool offset made the held-out error
    /// 34 % worse).
    fn score_test(&self, at: &Progress, again: &Identifiability, gained: usize, m: usize) -> f64 {
        let widened: Vec<usize> = again.kept.iter().map(|&k| self.u.candidates[k]).collect();
        let pr = self.exp.problem(widened.clone(), at.full.clone(), at.weights);
        let xw = unknowns_of(&at.full, &widened);
        let decrease = match pr.structure() {
            Some(st) => Arrow::factor(&pr, &Arc::new(st), &xw, Loss::Squared)
                .0
                .qtb_norm_squared(),
            None => {
                let mut t = Triangular::new(widened.len());
                pr.linearize(&xw, 0..pr.n_blocks(), &mut |_, r, j| t.add(j, r, 1.0));
                t.finish();
                t.qtb().norm_squared()
            }
        };
        let mut r = vec![0.0; pr.n_residuals()];
        pr.residuals(&xw, &mut r);
        let sum_sq: f64 = r.iter().map(|v| v * v).sum();
        let dof = m.saturating_sub(widened.len()).max(1);
        let statistic = decrease / (sum_sq / dof as f64);
        chi_square_tail(statistic, gained as f64)
    }

    /// Stage 4: angles wrapped, covariance, standard deviations,
    /// correlations, the predicted position uncertainty, the plausibility
    /// of the robot parameters, the method's own part, the notes.
    fn conclude(self, fit: Fit, m: usize) -> Calibration<E::Extra> {
        let Stages {
            exp,
            settings,
            u,
            orientation,
            estimate,
            loss,
            ..
        } = self;
        let Fit {
            solution,
            active,
            progress,
            reanalysed,
        } = fit;
        let Progress {
            mut full,
            id,
            mut weights,
            iterations,
            evaluations,
            ..
        } = progress;
        let robot = exp.robot();
        let model = robot.model();
        // Whole turns of an angle change nothing and should not be written.
        let nominal = model.xi();
        wrap_angles(model, &nominal, &mut full[..u.p]);
        // Uncertainties: s^2 (R^T R)^-1 over the identified unknowns.
        let r = active.len();
        let variance_factor = if m > r {
            2.0 * solution.cost / (m - r) as f64
        } else {
            f64::NAN
        };
        let covariance = solution.factor.covariance(variance_factor, &active);
        // One weight does not move the estimate (it scales every row alike), so
        // the loop keeps the one a loose first pass estimated, which can be far
        // from what the residuals at the optimum say (a plane fit that took 40
        // iterations reported 1.9e-4 m, a posteriori variance factor 0.0035,
        // against residuals of 1.1e-5 m), or, where the linear model settled
        // the identifiable set, the starting weight itself (a position fit
        // reported the default 1e-3 m as "estimated", variance factor 0.171).
        // With the plain loss the estimate of that weight at the optimum is the
        // a posteriori one, `sigma s`: it is reported, and the variance factor
        // is 1. The covariance and the estimate are the same, and the weight
        // given back reproduces them.
        let variance_factor = if estimate && !orientation && loss == Loss::Squared && variance_factor.is_finite() {
            weights.pos *= variance_factor.sqrt();
            1.0
        } else {
            variance_factor
        };
        let mut correlations = Vec::new();
        if let Some(cov) = &covariance {
            for a in 0..r {
                for b in a + 1..r {
                    let c = cov.correlation(a, b);
                    if c.abs() > settings.correlation_threshold {
                        correlations.push((active[a], active[b], c));
                    }
                }
            }
        }
        let std = solve::standard_deviations(covariance.as_ref(), u.names.len());
        let p = u.p;
        let predicted = exp.prediction_configs().and_then(|configs| {
            covariance
                .as_ref()
                .and_then(|c| c.restricted(|k| k < p))
                .map(|c| predict(robot, &full[..p], &c, configs))
        });
        let finished = Finished {
            unknowns: &u,
            estimate: &full,
            identifiability: &id,
            weights,
            solution: &solution,
        };
        let (extra, own_warning, own_notes) = exp.finish(&finished);
        let implausible = implausible_parameters(model, &nominal, &full[..p], Some((&id, &u.candidates)));
        let judged = if implausible.is_empty() {
            None
        } else {
            let units = if implausible.iter().any(Implausible::looks_like_units) {
                "; the change looks like a unit mistake: check the units of the data and the readings against the robot file (mm against m? degrees against radians?)"
            } else {
                ""
            };
            Some(format!(
                "parameters moved far from their nominal values, in the form the data can see ({}){units}{}",
                implausible
                    .iter()
                    .map(Implausible::describe)
                    .collect::<Vec<_>>()
                    .join("; "),
                exp.implausible_advice()
            ))
        };
        // The method's own finding (a unit mistake, a fit that missed the data)
        // first: it is the likelier cause of the parameters' excursion.
        let warning = match (own_warning, judged) {
            (Some(own), Some(judged)) => Some(format!("{own}; {judged}")),
            (own, judged) => own.or(judged),
        };
        let mut notes = u.notes.clone();
        match reanalysed {
            Reanalysis::Fitted(gained) => notes.push(format!(
                "identifiability judged again at the estimate (the start hid their effect): {} now identified and fitted",
                gained.join(", ")
            )),
            Reanalysis::Held(gained, p_value) => notes.push(format!(
                "judged again at the estimate, {} would be identifiable, but the data do not show their effect (score test p = {p_value:.2}, against {SIGNIFICANCE}): held",
                gained.join(", ")
            )),
            Reanalysis::Unchanged => {}
        }
        notes.extend(own_notes);
        Calibration {
            model: model.with_xi(&full[..p]),
            nominal,
            names: u.names,
            units: u.units,
            p,
            start: u.start,
            estimate: full,
            identifiability: id,
            identified: active,
            std,
            covariance,
            correlations,
            weights,
            weights_estimated: estimate,
            variance_factor,
            stop: solution.stop,
            iterations,
            evaluations,
            predicted,
            notes,
            warning,
            settings: settings.clone(),
            extra,
        }
    }
}

/// `full` with the unknowns `x` put in at the indices `active`: the whole
/// vector a problem over some of its entries evaluates.
pub fn with_unknowns(full: &[f64], active: &[usize], x: &[f64]) -> Vec<f64> {
    let mut f = full.to_vec();
    for (&k, &v) in active.iter().zip(x) {
        f[k] = v;
    }
    f
}

/// The entries `active` of `full`: a problem's unknowns.
pub fn unknowns_of(full: &[f64], active: &[usize]) -> Vec<f64> {
    active.iter().map(|&k| full[k]).collect()
}
