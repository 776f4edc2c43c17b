//! The layout of a triad's parameter vector: per axis `c0…c_order`, then `w_xy,
//! w_xz, w_yz`, then `alpha, beta, gamma` (degrees).

use crate::fit::result::Parameter;
use mwd_core::{Axis, AxisPolynomial, Misalignment, NonOrthogonality, TriadModel, Vec3};

/// How a triad's model maps to and from a flat parameter vector.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Layout {
    pub(crate) order: usize,
    pub(crate) full_scale: f64,
}

impl Layout {
    pub(crate) fn per_axis(&self) -> usize {
        self.order + 1
    }

    /// Linearization coefficients of the three axes.
    pub(crate) fn lin_len(&self) -> usize {
        3 * self.per_axis()
    }

    pub(crate) fn len(&self) -> usize {
        self.lin_len() + 6
    }

    pub(crate) fn names(&self) -> Vec<Parameter> {
        let mut v = Vec::new();
        for axis in [Axis::X, Axis::Y, Axis::Z] {
            for power in 0..self.per_axis() {
                v.push(Parameter::Coefficient {
                    axis,
                    power: u8::try_from(power).unwrap_or(u8::MAX),
                });
            }
        }
        v.extend([
            Parameter::WXy,
            Parameter::WXz,
            Parameter::WYz,
            Parameter::Alpha,
            Parameter::Beta,
            Parameter::Gamma,
        ]);
        v
    }

    pub(crate) fn model(&self, p: &[f64]) -> TriadModel<f64> {
        let g = |i: usize| p.get(i).copied().unwrap_or(f64::NAN);
        let n = self.per_axis();
        let axis = |a: usize| {
            let mut c = [0.0; 4];
            for (k, ck) in c.iter_mut().enumerate().take(n) {
                *ck = g(a * n + k);
            }
            AxisPolynomial {
                full_scale: self.full_scale,
                coefficients: c,
            }
        };
        let l = self.lin_len();
        TriadModel {
            axes: [axis(0), axis(1), axis(2)],
            non_orthogonality: NonOrthogonality {
                w_xy: g(l),
                w_xz: g(l + 1),
                w_yz: g(l + 2),
            },
            misalignment: Misalignment {
                alpha: g(l + 3),
                beta: g(l + 4),
                gamma: g(l + 5),
            },
        }
    }

    pub(crate) fn params(&self, m: &TriadModel<f64>) -> Vec<f64> {
        let mut v = Vec::with_capacity(self.len());
        for a in &m.axes {
            v.extend(a.coefficients.iter().take(self.per_axis()));
        }
        let (n, r) = (m.non_orthogonality, m.misalignment);
        v.extend([n.w_xy, n.w_xz, n.w_yz, r.alpha, r.beta, r.gamma]);
        v
    }

    /// Typical size of a change in each parameter (for simplex steps and
    /// finite-difference Jacobians).
    pub(crate) fn scales(&self, p: &[f64]) -> Vec<f64> {
        let n = self.per_axis();
        let mut s = Vec::with_capacity(self.len());
        for a in 0..3 {
            let c1 = p.get(a * n + 1).copied().unwrap_or(1.0).abs().max(1e-12);
            s.extend(std::iter::repeat_n(c1 * 1e-3, n));
        }
        s.extend([1e-3, 1e-3, 1e-3, 0.05, 0.05, 0.05]);
        s
    }
}

/// The largest |raw| of a triad: its readings divided by this are within ±1, so
/// the polynomial's higher powers stay well scaled.
pub(crate) fn normalizing_scale(raw: &[Vec3<f64>]) -> f64 {
    raw.iter()
        .flat_map(|v| v.to_array())
        .fold(0.0_f64, |m, x| m.max(x.abs()))
}
