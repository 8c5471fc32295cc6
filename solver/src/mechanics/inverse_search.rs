//! The cold inverse search (physics.md, "The inverse search"): every start the search makes,
//! the distinct all-tension equilibria they reach, and what was tried.
//!
//! Starts, in order (each a Newton loop of at most 60 iterations, the whole search at most
//! [`ITERATION_BUDGET`] iterations):
//!
//! 1. the straight-chord estimate (massless cables, half each cable's weight at each end), when
//!    it has every `H > 0`;
//! 2. the slack-branch start: the chord estimate with every `H ≤ w·chord/10` raised to it;
//! 3. continuation in the cables' weight from the massless (straight-chord) solution: the
//!    weights scaled by `λ = 1/64 … 1` in 16 steps, a failed step halved down to `1/1024`;
//! 4. the multi-start over the end forces: for each of the `2^N` subsets of cables, those
//!    started slack at `H = 0.3·w·chord` and the others taut at `H = max(H_chord, 2·w·chord)`;
//!    when no start so far reached an equilibrium, a second pass with the slack ones at
//!    `0.03·w·chord` ([`InverseSolver::solve_all`]: always, and a third at `0.003·w·chord`,
//!    where the long loops of rigid cables start);
//! 5. when still none: continuation along a straight path from the system's home pose (8,
//!    then 32 steps).
//!
//! Newton never lets an `H` fall below a tenth of its value, so whatever a start converges to
//! has every cable in tension. Two equilibria are the same when every `L0` agrees to `1e-7`
//! relative plus `1e-6 m`. The answer of a cold solve is the taut one: the least total `L0`.

use nalgebra::Vector3;

use super::{CableState, InverseSolver, external_load};
use crate::error::{Result, SolverError};
use crate::mechanics::solution::{Solution, assemble};
use crate::system::{Motion, Pose};

/// Most Newton iterations one cold search spends, over all its starts.
pub const ITERATION_BUDGET: usize = 16_384;

/// Which search gave an answer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SearchKind {
    /// Newton from the previous sample's solution (a warm solve along a trajectory): the
    /// equilibrium continuous with it, no search.
    Warm,
    /// The whole cold search (every start of the module's list); the answer is the least total
    /// unstretched length of the equilibria found.
    Full,
}

/// What a solve searched and which start found its answer.
#[derive(Debug, Clone, PartialEq)]
pub struct SearchReport {
    /// Warm, or the full cold search.
    pub kind: SearchKind,
    /// The start that reached the answer (for a set: its taut solution), e.g. "the
    /// straight-chord estimate" or "multi-start: cables 1, 4 slack at 0.3·w·chord".
    pub found_by: String,
    /// Starts tried (each one Newton loop or continuation).
    pub starts: usize,
    /// Starts that reached an all-tension equilibrium.
    pub converged: usize,
    /// Distinct equilibria found.
    pub distinct: usize,
    /// Newton iterations spent.
    pub iterations: usize,
    /// The most the search may spend ([`ITERATION_BUDGET`]).
    pub iteration_budget: usize,
    /// True when the search stopped at its budget before its last start.
    pub budget_exhausted: bool,
}

impl SearchReport {
    pub(super) fn warm(iterations: usize) -> Self {
        Self {
            kind: SearchKind::Warm,
            found_by: "Newton from the previous solution".into(),
            starts: 1,
            converged: 1,
            distinct: 1,
            iterations,
            iteration_budget: super::MAX_ITER,
            budget_exhausted: false,
        }
    }

    /// One line: the starts, how many converged, the budget.
    pub fn summary(&self) -> String {
        format!(
            "{} starts ({} converged, {} distinct equilibria), {} of a budget of {} Newton \
             iterations{}",
            self.starts,
            self.converged,
            self.distinct,
            self.iterations,
            self.iteration_budget,
            if self.budget_exhausted {
                " (budget exhausted)"
            } else {
                ""
            }
        )
    }
}

/// Every all-tension equilibrium the cold search found for a pose, taut first.
#[derive(Debug, Clone, PartialEq)]
pub struct InverseSet {
    /// Each a full solution with its verdicts, sorted by total unstretched length (the taut
    /// one first).
    pub solutions: Vec<Solution>,
    /// For each solution, the first start that reached it.
    pub found_by: Vec<String>,
    /// The search.
    pub search: SearchReport,
}

/// One equilibrium found: its states, the start, Newton iterations of that start.
pub(super) struct Found {
    pub(super) state: Vec<CableState>,
    pub(super) by: String,
    pub(super) iterations: usize,
}

/// What the search did, for a refusal.
pub(super) struct Outcome {
    pub(super) found: Vec<Found>,
    pub(super) report: SearchReport,
    pub(super) evidence: Vec<String>,
    pub(super) blame: Vec<(usize, f64)>,
}

fn same(a: &[CableState], b: &[CableState]) -> bool {
    a.iter()
        .zip(b)
        .all(|(x, y)| (x.2 - y.2).abs() <= 1e-7 * x.2.abs().max(y.2.abs()) + 1e-6)
}

fn total(s: &[CableState]) -> f64 {
    s.iter().map(|c| c.2).sum()
}

fn cables_list(idx: &[usize]) -> String {
    idx.iter()
        .map(|k| (k + 1).to_string())
        .collect::<Vec<_>>()
        .join(", ")
}

fn iterations_of(e: &SolverError) -> usize {
    match e {
        SolverError::NoConvergence { iterations, .. } => *iterations,
        _ => 0,
    }
}

struct Tally {
    found: Vec<Found>,
    starts: usize,
    converged: usize,
    iterations: usize,
}

impl Tally {
    fn left(&self) -> usize {
        ITERATION_BUDGET.saturating_sub(self.iterations)
    }
    /// Records a converged state (every `H > 0`, finite).
    fn record(&mut self, state: &[CableState], by: String, iterations: usize) {
        self.converged += 1;
        if !state.iter().all(|s| {
            s.0 > 0.0 && s.0.is_finite() && s.1.is_finite() && s.2 > 0.0 && s.2.is_finite()
        }) {
            return;
        }
        if !self.found.iter().any(|f| same(&f.state, state)) {
            self.found.push(Found {
                state: state.to_vec(),
                by,
                iterations,
            });
        }
    }
}

impl InverseSolver {
    /// Newton from horizontal tensions `h` at the current geometry; the iterations spent.
    fn attempt(
        &mut self,
        h: &crate::mechanics::linalg::V6,
        load: (Vector3<f64>, Vector3<f64>),
    ) -> (Result<usize>, usize) {
        if let Err(e) = self.start_from(h) {
            return (Err(e), 0);
        }
        match self.newton(load) {
            Ok(it) => (Ok(it), it),
            Err(e) => {
                let it = iterations_of(&e);
                (Err(e), it)
            }
        }
    }

    /// The whole cold search at `pose` (its geometry already set). Leaves `self.geo` at the
    /// pose's geometry; `self.state` is unspecified. `exhaustive` (for [`Self::solve_all`])
    /// runs the multi-start at every slack level, not only until something is found.
    pub(super) fn full_search(
        &mut self,
        pose: &Pose,
        motion: &Motion,
        load: (Vector3<f64>, Vector3<f64>),
        exhaustive: bool,
    ) -> Result<Outcome> {
        let n = self.geo.len();
        let mut evidence: Vec<String> = Vec::new();
        let mut blame: Vec<(usize, f64)> = Vec::new();
        let mut t = Tally {
            found: Vec::new(),
            starts: 0,
            converged: 0,
            iterations: 0,
        };
        let Some(h_chord) = self.chord_estimate(load) else {
            // The massless equilibrium matrix is singular: some motion of the body is not
            // resisted by straight cables at all. Its condition number is the evidence.
            let cond = self.chord_condition();
            let cond = if cond.is_finite() {
                format!("condition number {cond:.1e}")
            } else {
                "its condition number overflows".into()
            };
            return Err(SolverError::NoConvergence {
                reason: format!(
                    "the equilibrium matrix is singular at this pose ({cond}): the cables \
                     cannot resist some motion of the body"
                ),
                residual: f64::NAN,
                iterations: 0,
            });
        };
        let wc: Vec<f64> = (0..n)
            .map(|k| {
                let g = &self.geo[k];
                self.system.cables[k].params.weight_n_per_m * g.span.hypot(g.rise)
            })
            .collect();

        // 1. The straight-chord estimate.
        let push: Vec<(usize, f64)> = (0..n)
            .filter(|k| h_chord[*k] <= 0.0)
            .map(|k| {
                let g = &self.geo[k];
                (k, h_chord[k] * g.span.hypot(g.rise) / g.span)
            })
            .collect();
        if push.is_empty() {
            t.starts += 1;
            let (r, it) = self.attempt(&h_chord, load);
            t.iterations += it;
            match r {
                Ok(it) => {
                    let s = self.state.clone();
                    t.record(&s, "the straight-chord estimate".into(), it);
                    evidence.push("Newton from the straight-chord estimate: converged".into());
                }
                Err(e) => evidence.push(format!("Newton from the straight-chord estimate: {e}")),
            }
        } else {
            evidence.push(format!(
                "the straight-chord (massless) estimate needs {} to push",
                push.iter()
                    .map(|(k, _)| format!("cable {}", k + 1))
                    .collect::<Vec<_>>()
                    .join(", ")
            ));
            blame = push.clone();
        }

        // 2. The slack-branch start.
        let mut h2 = h_chord;
        let mut slack = 0;
        for k in 0..n {
            if h2[k] <= 0.1 * wc[k] {
                h2[k] = 0.1 * wc[k];
                slack += 1;
            }
        }
        if slack > 0 {
            t.starts += 1;
            let (r, it) = self.attempt(&h2, load);
            t.iterations += it;
            match r {
                Ok(it) => {
                    let s = self.state.clone();
                    t.record(
                        &s,
                        format!("a slack-branch start ({slack} cables sagging)"),
                        it,
                    );
                    evidence.push(format!(
                        "Newton from a slack-branch start ({slack} cables sagging): converged"
                    ));
                }
                Err(e) => evidence.push(format!(
                    "Newton from a slack-branch start ({slack} cables sagging): {e}"
                )),
            }
        }

        // 3. Continuation in the cables' weight from the massless solution.
        evidence.push(self.weight_continuation(load, &mut t));

        // 4. The multi-start over the end forces.
        let taut: Vec<f64> = (0..n).map(|k| h_chord[k].max(2.0 * wc[k])).collect();
        let mut ms_starts = 0;
        let mut ms_conv = 0;
        let before = t.found.len();
        let levels: &[f64] = if exhaustive {
            &[0.3, 0.03, 0.003]
        } else {
            &[0.3, 0.03]
        };
        'levels: for &level in levels {
            // The deeper levels only when nothing at all was found so far (every level when
            // all equilibria are asked for: the long loops of a rigid cable start there).
            if level < 0.3 && !t.found.is_empty() && !exhaustive {
                break;
            }
            let first = if level == 0.3 { 0u32 } else { 1 };
            for pattern in first..(1u32 << n) {
                if t.left() == 0 {
                    break 'levels;
                }
                let mut h = h_chord;
                let mut slack_set = vec![];
                for k in 0..n {
                    if pattern & (1 << k) != 0 {
                        h[k] = level * wc[k];
                        slack_set.push(k);
                    } else {
                        h[k] = taut[k];
                    }
                }
                ms_starts += 1;
                t.starts += 1;
                let (r, it) = self.attempt(&h, load);
                t.iterations += it;
                if let Ok(it) = r {
                    ms_conv += 1;
                    let s = self.state.clone();
                    let by = if slack_set.is_empty() {
                        "multi-start: every cable taut at max(H_chord, 2·w·chord)".to_string()
                    } else {
                        format!(
                            "multi-start: cables {} slack at {level}·w·chord",
                            cables_list(&slack_set)
                        )
                    };
                    t.record(&s, by, it);
                }
            }
        }
        evidence.push(format!(
            "multi-start over the end forces ({ms_starts} starts: every subset of cables slack at \
             0.3 (if none found, or all asked for, also 0.03; all: 0.003)·w·chord, the \
             others taut at max(H_chord, 2·w·chord)): {ms_conv} converged, {} new equilibria",
            t.found.len() - before
        ));

        // 5. Continuation from the home pose, when nothing else found an equilibrium.
        if t.found.is_empty() {
            let target_geo = self.geo.clone();
            evidence.push(self.home_continuation(pose, motion, &mut t));
            self.geo = target_geo;
        }

        if blame.is_empty() {
            blame = self.weak_cables();
        }
        let budget_exhausted = t.left() == 0;
        t.found
            .sort_by(|a, b| total(&a.state).total_cmp(&total(&b.state)));
        let report = SearchReport {
            kind: SearchKind::Full,
            found_by: t.found.first().map(|f| f.by.clone()).unwrap_or_default(),
            starts: t.starts,
            converged: t.converged,
            distinct: t.found.len(),
            iterations: t.iterations,
            iteration_budget: ITERATION_BUDGET,
            budget_exhausted,
        };
        Ok(Outcome {
            found: t.found,
            report,
            evidence,
            blame,
        })
    }

    /// Start 3: the cables' weights scaled by `λ` from 1/64 to 1 (16 steps; a failed step
    /// halved down to 1/1024), from the chord estimate of the nearly massless system.
    fn weight_continuation(&mut self, load: (Vector3<f64>, Vector3<f64>), t: &mut Tally) -> String {
        let what = "weight continuation from the massless solution";
        let mut light = self.clone();
        let scale = |s: &mut InverseSolver, lam: f64| {
            for (c, orig) in s.system.cables.iter_mut().zip(&self.system.cables) {
                c.params.weight_n_per_m = orig.params.weight_n_per_m * lam;
            }
        };
        let mut lam = 1.0 / 64.0;
        scale(&mut light, lam);
        t.starts += 1;
        let Some(h) = light.chord_estimate(load) else {
            return format!("{what}: the chord matrix is singular");
        };
        if h.iter().take(self.geo.len()).any(|x| *x <= 0.0) {
            return format!("{what}: the massless solution needs a cable to push");
        }
        let (r, it) = light.attempt(&h, load);
        t.iterations += it;
        if let Err(e) = r {
            return format!("{what}: no start at λ = {lam}: {e}");
        }
        let mut step = (1.0 - lam) / 16.0;
        let mut total_it = it;
        while lam < 1.0 {
            if t.left() == 0 {
                return format!("{what}: stopped at λ = {lam:.4} (budget)");
            }
            let next = (lam + step).min(1.0);
            let saved = light.state.clone();
            scale(&mut light, next);
            match light.newton(load) {
                Ok(it) => {
                    t.iterations += it;
                    total_it += it;
                    lam = next;
                }
                Err(e) => {
                    t.iterations += iterations_of(&e);
                    light.state.copy_from_slice(&saved);
                    step *= 0.5;
                    if step < 1.0 / 1024.0 {
                        return format!("{what}: stopped at λ = {lam:.4} ({e})");
                    }
                }
            }
        }
        let s = light.state.clone();
        t.record(&s, what.into(), total_it);
        format!("{what}: converged")
    }

    /// Start 5: continuation along a straight path (position lerp, orientation slerp) from the
    /// home pose, solved from its chord estimate, in 8, then 32 steps.
    fn home_continuation(&mut self, pose: &Pose, motion: &Motion, t: &mut Tally) -> String {
        let home = self.system.default_pose();
        if home == *pose {
            return "no continuation from the home pose: the pose is the home pose".into();
        }
        let mut home_solver = self.clone();
        home_solver.reset();
        let home_load = external_load(&self.system, &home, motion);
        let home_state = if home_solver.set_geometry(&home).is_ok()
            && let Some(h) = home_solver.chord_estimate(home_load)
            && h.iter().take(self.geo.len()).all(|x| *x > 0.0)
        {
            let (r, it) = home_solver.attempt(&h, home_load);
            t.iterations += it;
            r.ok().map(|_| home_solver.state.clone())
        } else {
            None
        };
        let Some(start) = home_state else {
            return "no continuation from the home pose: the home pose itself did not solve".into();
        };
        let mut out = vec![];
        for steps in [8usize, 32] {
            t.starts += 1;
            self.state.copy_from_slice(&start);
            let mut reached = 0;
            let mut last = None;
            let mut total_it = 0;
            for j in 1..=steps {
                if t.left() == 0 {
                    last = Some(SolverError::Stopped {
                        reason: "iteration budget".into(),
                    });
                    break;
                }
                let s = j as f64 / steps as f64;
                let p = Pose {
                    position_m: home.position_m.lerp(&pose.position_m, s),
                    // `try_slerp`: `slerp` panics for opposite orientations.
                    orientation: home
                        .orientation
                        .try_slerp(&pose.orientation, s, 1e-9)
                        .unwrap_or(pose.orientation),
                };
                let step = self
                    .set_geometry(&p)
                    .and_then(|_| self.newton(external_load(&self.system, &p, motion)));
                match step {
                    Ok(it) => {
                        t.iterations += it;
                        total_it += it;
                        reached = j;
                    }
                    Err(e) => {
                        t.iterations += iterations_of(&e);
                        last = Some(e);
                        break;
                    }
                }
            }
            if reached == steps {
                let s = self.state.clone();
                t.record(
                    &s,
                    format!("continuation from the home pose in {steps} steps"),
                    total_it,
                );
                out.push(format!(
                    "continuation from the home pose in {steps} steps: converged"
                ));
                break;
            }
            out.push(format!(
                "continuation from the home pose in {steps} steps stopped at {:.0} % of the way \
                 ({})",
                100.0 * reached as f64 / steps as f64,
                last.map(|e| e.to_string()).unwrap_or_default()
            ));
        }
        out.join("; ")
    }

    /// Every all-tension equilibrium the cold search finds at `pose`, each a full [`Solution`]
    /// (with its verdicts), the taut one (least total unstretched length) first, and the search
    /// made (its starts and budget). Forgets the warm start; afterwards the solver is warm at
    /// the taut solution. Refused as [`SolverError::Infeasible`] (naming every search) when the
    /// search finds none.
    pub fn solve_all(&mut self, pose: &Pose, motion: &Motion) -> Result<InverseSet> {
        pose.validate("pose")?;
        motion.validate("motion")?;
        self.reset();
        self.set_geometry(pose)?;
        let load = external_load(&self.system, pose, motion);
        let out = self.full_search(pose, motion, load, true)?;
        if out.found.is_empty() {
            return Err(refusal(out));
        }
        let solutions = out
            .found
            .iter()
            .map(|f| assemble(&self.system, pose, motion, &f.state, f.iterations))
            .collect();
        let found_by = out.found.iter().map(|f| f.by.clone()).collect();
        self.state.copy_from_slice(&out.found[0].state);
        self.remember(pose);
        self.last_search = out.report.clone();
        Ok(InverseSet {
            solutions,
            found_by,
            search: out.report,
        })
    }
}

/// The refusal of a search that found nothing: every search and the budget.
pub(super) fn refusal(out: Outcome) -> SolverError {
    SolverError::Infeasible {
        cables: out.blame,
        evidence: format!(
            "searched: {}; in all {}",
            out.evidence.join("; "),
            out.report.summary()
        ),
    }
}
