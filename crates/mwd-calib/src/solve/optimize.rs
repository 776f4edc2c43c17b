//! The optimizers: argmin's Nelder–Mead for the paper's two stages, and a
//! Levenberg–Marquardt least squares (with a central-difference Jacobian) for the
//! refinement.
//!
//! Nelder–Mead pitfalls in argmin: it stops only on the spread of vertex costs, so a
//! tight `sd_tolerance` and an iteration limit are both set; and it cannot cope with
//! NaN, so every cost goes through [`finite_or_penalty`].
//!
//! The Jacobian and normal matrices are indexed directly: every index is bounded by
//! the dimensions the same function gave the matrix, never by input data.
#![allow(clippy::indexing_slicing)]

use argmin::core::{CostFunction, Executor, State, TerminationReason, TerminationStatus};
use argmin::solver::neldermead::NelderMead;
use nalgebra::{DMatrix, DVector};

/// A cost that cannot be computed counts as this (finite, so Nelder–Mead stays sane).
pub(crate) const PENALTY: f64 = 1e30;

/// `v`, or [`PENALTY`] where it is not finite or larger.
pub(crate) fn finite_or_penalty(v: f64) -> f64 {
    if v.is_finite() {
        v.min(PENALTY)
    } else {
        PENALTY
    }
}

/// What an optimizer run did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Run {
    pub(crate) cost_start: f64,
    pub(crate) cost_end: f64,
    pub(crate) iterations: u64,
    pub(crate) hit_iteration_limit: bool,
}

struct Objective<F: Fn(&[f64]) -> f64>(F);

impl<F: Fn(&[f64]) -> f64> CostFunction for Objective<F> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, p: &Self::Param) -> Result<f64, argmin::core::Error> {
        Ok(finite_or_penalty((self.0)(p)))
    }
}

/// Minimizes `cost` over `x0 + steps ⊙ u` with Nelder–Mead from a simplex of unit
/// steps; returns the best point and what the run did, or argmin's complaint.
pub(crate) fn nelder_mead(
    cost: impl Fn(&[f64]) -> f64,
    x0: &[f64],
    steps: &[f64],
    max_iters: u64,
) -> Result<(Vec<f64>, Run), String> {
    let to_x = |u: &[f64]| -> Vec<f64> {
        x0.iter()
            .zip(steps)
            .zip(u)
            .map(|((x, s), u)| x + s * u)
            .collect()
    };
    let objective = Objective(|u: &[f64]| cost(&to_x(u)));
    let start = finite_or_penalty(objective.0(&vec![0.0; x0.len()]));
    let mut simplex = vec![vec![0.0; x0.len()]];
    for i in 0..x0.len() {
        let mut v = vec![0.0; x0.len()];
        if let Some(e) = v.get_mut(i) {
            *e = 1.0;
        }
        simplex.push(v);
    }
    let err = |e: argmin::core::Error| e.to_string();
    let solver = NelderMead::new(simplex)
        .with_sd_tolerance(1e-14)
        .map_err(err)?;
    let res = Executor::new(objective, solver)
        .configure(|s| s.max_iters(max_iters))
        .run()
        .map_err(err)?;
    let state = res.state();
    let best = state
        .get_best_param()
        .cloned()
        .unwrap_or_else(|| vec![0.0; x0.len()]);
    let hit = matches!(
        state.get_termination_status(),
        TerminationStatus::Terminated(TerminationReason::MaxItersReached)
    );
    let x = to_x(&best);
    let run = Run {
        cost_start: start,
        cost_end: finite_or_penalty(cost(&x)),
        iterations: state.get_iter(),
        hit_iteration_limit: hit,
    };
    Ok((x, run))
}

fn sum_of_squares(r: &[f64]) -> f64 {
    r.iter().map(|x| x * x).sum::<f64>()
}

/// The residuals at `p` and their central-difference Jacobian (steps `scales·1e-3`).
fn jacobian(
    residuals: &impl Fn(&[f64]) -> Vec<f64>,
    p: &[f64],
    scales: &[f64],
) -> (Vec<f64>, DMatrix<f64>) {
    let r0 = residuals(p);
    let mut j = DMatrix::<f64>::zeros(r0.len(), p.len());
    for k in 0..p.len() {
        let h = scales.get(k).copied().unwrap_or(1e-6) * 1e-3;
        let mut a = p.to_vec();
        let mut b = p.to_vec();
        if let (Some(x), Some(y)) = (a.get_mut(k), b.get_mut(k)) {
            *x += h;
            *y -= h;
        }
        let (ra, rb) = (residuals(&a), residuals(&b));
        for (i, (x, y)) in ra.iter().zip(&rb).enumerate() {
            j[(i, k)] = (x - y) / (2.0 * h);
        }
    }
    (r0, j)
}

/// The state of a Levenberg–Marquardt run between iterations.
struct Lm {
    p: Vec<f64>,
    current: f64,
    lambda: f64,
    converged: bool,
}

impl Lm {
    /// One iteration: raises the damping until a step lowers the cost (at most 20
    /// tries); false when none did.
    fn step(
        &mut self,
        residuals: &impl Fn(&[f64]) -> Vec<f64>,
        r: &[f64],
        j: &DMatrix<f64>,
    ) -> bool {
        let jt = j.transpose();
        let jtj = &jt * j;
        let g = &jt * DVector::from_column_slice(r);
        for _ in 0..20 {
            let mut a = jtj.clone();
            for k in 0..a.nrows() {
                a[(k, k)] += self.lambda * jtj[(k, k)].max(1e-300);
            }
            let Some(step) = a.cholesky().map(|c| c.solve(&(-&g))) else {
                self.lambda *= 10.0;
                continue;
            };
            let trial: Vec<f64> = self.p.iter().zip(step.iter()).map(|(x, d)| x + d).collect();
            let ct = sum_of_squares(&residuals(&trial));
            if ct.is_finite() && ct < self.current {
                let gain = (self.current - ct) / self.current.max(1e-300);
                self.p = trial;
                self.current = ct;
                self.lambda = (self.lambda / 3.0).max(1e-12);
                if gain < 1e-13 {
                    self.converged = true;
                }
                return true;
            }
            self.lambda *= 4.0;
        }
        false
    }
}

/// Levenberg–Marquardt on `residuals(p)`; returns the optimum, the Jacobian there,
/// and what the run did.
pub(crate) fn levenberg_marquardt(
    residuals: impl Fn(&[f64]) -> Vec<f64>,
    p0: &[f64],
    scales: &[f64],
    max_iters: u64,
) -> (Vec<f64>, DMatrix<f64>, Run) {
    let (mut r, mut j) = jacobian(&residuals, p0, scales);
    let start = sum_of_squares(&r);
    let mut lm = Lm {
        p: p0.to_vec(),
        current: start,
        lambda: 1e-3,
        converged: false,
    };
    let mut iterations = 0;
    while iterations < max_iters {
        iterations += 1;
        let improved = lm.step(&residuals, &r, &j);
        if !improved || lm.converged {
            break;
        }
        (r, j) = jacobian(&residuals, &lm.p, scales);
    }
    let (r_end, j_end) = jacobian(&residuals, &lm.p, scales);
    let run = Run {
        cost_start: start,
        cost_end: sum_of_squares(&r_end),
        iterations,
        hit_iteration_limit: iterations >= max_iters && !lm.converged,
    };
    (lm.p, j_end, run)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A cost that is NaN or infinite over part of the space: Nelder–Mead sees a
    /// finite penalty there, does not panic, and still finds the minimum.
    #[test]
    fn nelder_mead_survives_nan_and_infinite_costs() {
        let cost = |x: &[f64]| {
            let (a, b) = (x[0], x[1]);
            if a < -0.5 {
                f64::NAN
            } else if b > 3.0 {
                f64::INFINITY
            } else {
                (a - 1.0).powi(2) + (b - 2.0).powi(2)
            }
        };
        // Start inside the NaN region: the first vertex costs NaN.
        let (x, rep) = nelder_mead(cost, &[-0.6, 0.0], &[1.0, 1.0], 5_000).unwrap();
        assert!(
            (x[0] - 1.0).abs() < 1e-5 && (x[1] - 2.0).abs() < 1e-5,
            "{x:?}"
        );
        assert_eq!(rep.cost_start, PENALTY);
        assert!(!rep.hit_iteration_limit);
    }

    #[test]
    fn nelder_mead_reports_the_iteration_limit() {
        let rosenbrock = |x: &[f64]| (1.0 - x[0]).powi(2) + 100.0 * (x[1] - x[0] * x[0]).powi(2);
        let (_, rep) = nelder_mead(rosenbrock, &[-1.2, 1.0], &[0.1, 0.1], 10).unwrap();
        assert!(rep.hit_iteration_limit);
        assert_eq!(rep.iterations, 10);
    }

    #[test]
    fn levenberg_marquardt_fits_a_known_curve() {
        // y = a·exp(b·t) with a = 2, b = −0.5, sampled without noise.
        let t: Vec<f64> = (0..20).map(|k| f64::from(k) * 0.25).collect();
        let res = |p: &[f64]| {
            t.iter()
                .map(|t| p[0] * (p[1] * t).exp() - 2.0 * (-0.5 * t).exp())
                .collect::<Vec<_>>()
        };
        let (p, j, rep) = levenberg_marquardt(res, &[1.0, 0.0], &[1.0, 1.0], 100);
        assert!(
            (p[0] - 2.0).abs() < 1e-9 && (p[1] + 0.5).abs() < 1e-9,
            "{p:?}"
        );
        assert_eq!(j.shape(), (20, 2));
        assert!(rep.cost_end < 1e-20);
    }
}
