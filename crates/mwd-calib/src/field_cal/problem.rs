//! The least-squares problem of a field calibration: what the parameter vector
//! holds and the residual of every reading.
//!
//! Each shot is the sensor model seen at an orientation nobody measured: its
//! corrected gravity and field must be the Earth's (gravity 1 g down, the field at
//! the local total and dip) turned into the tool frame by that orientation. The
//! orientations are unknowns beside the model: three angles per independent shot;
//! per roll run, the tool axis's direction (two angles, shared) and one roll per
//! shot, so the run's pointing direction is the same for all its shots by
//! construction. The residuals are the six corrected components minus the
//! Earth's, divided by the sensor noise: the maximum-likelihood fit for white
//! noise on the corrected readings, and the magnitude, dip and pointing
//! constancy follow from it without being written out.
//!
//! The toolface zero (a rotation of both triads about the tool axis) moves no
//! reading a shot set can see, so the accelerometer's α is held at 0: toolface
//! is read from the accelerometer's own x axis.

use crate::solve::layout::Layout;
use mwd_core::{TriadCorrection, TriadModel, Vec3};
use nalgebra::{Matrix3, Rotation3, Vector3};

/// A shot's orientation unknowns.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Slot {
    /// An independent shot: a small rotation (3 parameters at `at`) applied to
    /// its starting orientation `base`.
    Free { at: usize, base: Matrix3<f64> },
    /// A shot of roll run `run`: its roll about the tool axis (1 parameter at `at`).
    Rolled { run: usize, at: usize },
}

/// A roll run's unknowns: the tilt of its tool axis (2 parameters at `at`, about
/// the tool's x and y) from the starting orientation `base`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct RunSlot {
    pub(crate) at: usize,
    pub(crate) base: Matrix3<f64>,
}

/// The parameter vector's layout and what the residuals need.
#[derive(Debug, Clone)]
pub(crate) struct Problem {
    pub(crate) accel: Layout,
    pub(crate) mag: Layout,
    /// Raw readings, in the tool frame and nominal units.
    pub(crate) g_raw: Vec<Vec3<f64>>,
    pub(crate) b_raw: Vec<Vec3<f64>>,
    /// The total field the magnetometer is scaled to, nT.
    pub(crate) b_total: f64,
    /// Noise of a corrected reading, per component (g; nT).
    pub(crate) sigma_g: f64,
    pub(crate) sigma_b: f64,
    pub(crate) slots: Vec<Slot>,
    pub(crate) runs: Vec<RunSlot>,
    /// Number of parameters.
    pub(crate) len: usize,
}

/// Rotation about the tool axis by `a` radians.
pub(crate) fn rz(a: f64) -> Matrix3<f64> {
    *Rotation3::from_axis_angle(&Vector3::z_axis(), a).matrix()
}

/// The rotation whose rotation vector is `v` (radians).
pub(crate) fn exp(v: Vector3<f64>) -> Matrix3<f64> {
    *Rotation3::new(v).matrix()
}

pub(crate) fn vector(v: Vec3<f64>) -> Vector3<f64> {
    Vector3::new(v.x, v.y, v.z)
}

impl Problem {
    /// Free accelerometer parameters: its layout without α.
    pub(crate) fn accel_len(&self) -> usize {
        self.accel.len() - 1
    }

    /// Index of the first magnetometer parameter.
    pub(crate) fn mag_at(&self) -> usize {
        self.accel_len()
    }

    /// Index of the dip.
    pub(crate) fn dip_at(&self) -> usize {
        self.mag_at() + self.mag.len()
    }

    /// Number of model parameters (both triads and the dip) before the
    /// orientations.
    pub(crate) fn model_len(&self) -> usize {
        self.dip_at() + 1
    }

    /// The accelerometer's full layout vector: α = 0 put back.
    pub(crate) fn accel_params(&self, p: &[f64]) -> Vec<f64> {
        let alpha = self.accel.lin_len() + 3;
        let mut v: Vec<f64> = p.iter().take(alpha).copied().collect();
        v.push(0.0);
        v.extend(p.iter().take(self.accel_len()).skip(alpha));
        v
    }

    pub(crate) fn accel_model(&self, p: &[f64]) -> TriadModel<f64> {
        self.accel.model(&self.accel_params(p))
    }

    pub(crate) fn mag_model(&self, p: &[f64]) -> TriadModel<f64> {
        let m: Vec<f64> = p
            .iter()
            .skip(self.mag_at())
            .take(self.mag.len())
            .copied()
            .collect();
        self.mag.model(&m)
    }

    pub(crate) fn dip(&self, p: &[f64]) -> f64 {
        p.get(self.dip_at()).copied().unwrap_or(f64::NAN)
    }

    fn at(p: &[f64], i: usize) -> f64 {
        p.get(i).copied().unwrap_or(f64::NAN)
    }

    /// Shot `i`'s orientation: the matrix taking Earth-frame (north, east, down)
    /// vectors into the tool frame.
    pub(crate) fn orientation(&self, p: &[f64], i: usize) -> Matrix3<f64> {
        match self.slots.get(i) {
            Some(Slot::Free { at, base }) => {
                exp(Vector3::new(
                    Self::at(p, *at),
                    Self::at(p, at + 1),
                    Self::at(p, at + 2),
                )) * base
            }
            Some(Slot::Rolled { run, at }) => match self.runs.get(*run) {
                Some(r) => {
                    let tilt = exp(Vector3::new(Self::at(p, r.at), Self::at(p, r.at + 1), 0.0));
                    rz(Self::at(p, *at)) * tilt * r.base
                }
                None => Matrix3::from_element(f64::NAN),
            },
            None => Matrix3::from_element(f64::NAN),
        }
    }

    /// The Earth's gravity (g) and field (nT) in its own frame, at dip `dip`.
    pub(crate) fn earth(&self, dip: f64) -> (Vector3<f64>, Vector3<f64>) {
        let (s, c) = dip.to_radians().sin_cos();
        (
            Vector3::new(0.0, 0.0, 1.0),
            Vector3::new(self.b_total * c, 0.0, self.b_total * s),
        )
    }

    /// Every reading's six weighted residuals, shot by shot: corrected gravity
    /// minus the Earth's gravity turned into the tool frame (÷ σ_g), then the
    /// same for the field (÷ σ_B).
    pub(crate) fn residuals(&self, p: &[f64]) -> Vec<f64> {
        let a = TriadCorrection::new(&self.accel_model(p));
        let m = TriadCorrection::new(&self.mag_model(p));
        let (ge, be) = self.earth(self.dip(p));
        let mut r = Vec::with_capacity(6 * self.g_raw.len());
        for (i, (g, b)) in self.g_raw.iter().zip(&self.b_raw).enumerate() {
            let q = self.orientation(p, i);
            let gc = vector(a.correct(*g)) - q * ge;
            let bc = vector(m.correct(*b)) - q * be;
            r.extend(gc.iter().map(|x| x / self.sigma_g));
            r.extend(bc.iter().map(|x| x / self.sigma_b));
        }
        // A residual that cannot be computed is a large finite one, never NaN
        // (the optimizer compares costs).
        for x in &mut r {
            if !x.is_finite() {
                *x = 1e15;
            }
        }
        r
    }

    /// Typical size of each parameter's change (finite-difference steps are a
    /// thousandth of it).
    pub(crate) fn scales(&self, p: &[f64]) -> Vec<f64> {
        let mut s = self.accel.scales(&self.accel_params(p));
        // α of the accelerometer is not a parameter.
        let alpha = self.accel.lin_len() + 3;
        if alpha < s.len() {
            s.remove(alpha);
        }
        let m: Vec<f64> = p
            .iter()
            .skip(self.mag_at())
            .take(self.mag.len())
            .copied()
            .collect();
        s.extend(self.mag.scales(&m));
        s.push(0.05);
        s.resize(self.len, 1e-3);
        s
    }
}
