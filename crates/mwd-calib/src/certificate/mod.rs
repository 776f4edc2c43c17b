//! The calibration certificate's data: what leaves the shop with a probe. One
//! serde structure ([`Certificate`], `version` [`CERTIFICATE_VERSION`]) holds every
//! number a certificate shows, so the JSON certificate and the HTML one (rendered
//! from this data only, by the CLI) can never disagree.
//!
//! It is built from a fit's [`FitReport`](crate::report::FitReport) and what only the caller knows
//! ([`Context`]: stand id, operator, fit time, input files' SHA-256, the blob's
//! SHA-256 and where the reference field came from).
//!
//! # ISCWSA error terms
//!
//! The fit's parameter σ (the refinement's cluster-robust covariance, with the
//! accelerometer's carried into the magnetometer's: docs/DESIGN.md "Parameter
//! uncertainty", checked by a Monte Carlo) is what remains uncertain in the probe's correction:
//! the probe's predicted 1σ *residual* sensor errors. They are given under the
//! ISCWSA MWD model's names (Williamson, SPE-67616), beside that model's standard
//! magnitudes. The model's correction per triad is `true = R·N·p(raw/full_scale)`
//! with `p = c0 + c1·r + c2·r² + c3·r³` on the normalized reading `r`, so:
//!
//! | term | unit | from the fit | standard |
//! |---|---|---|---|
//! | `ABXY` | m/s² | mean of σ(`x.c0`), σ(`y.c0`) of the accelerometer (g) × 9.80665 | 0.004 |
//! | `ABZ` | m/s² | σ(`z.c0`) of the accelerometer (g) × 9.80665 | 0.004 |
//! | `ASXY` | – | mean of σ(`c1`)/\|`c1`\| over x, y of the accelerometer | 5e-4 |
//! | `ASZ` | – | σ(`z.c1`)/\|`z.c1`\| of the accelerometer | 5e-4 |
//! | `MBXY` | nT | mean of σ(`x.c0`), σ(`y.c0`) of the magnetometer | 70 |
//! | `MBZ` | nT | σ(`z.c0`) of the magnetometer | 70 |
//! | `MSXY` | – | mean of σ(`c1`)/\|`c1`\| over x, y of the magnetometer | 1.6e-3 |
//! | `MSZ` | – | σ(`z.c1`)/\|`z.c1`\| of the magnetometer | 1.6e-3 |
//! | `MX` | ° | mean of σ(γ) (about x) of both triads | 0.1 |
//! | `MY` | ° | mean of σ(β) (about y) of both triads | 0.1 |
//!
//! `c0` is the bias in the triad's output unit (g, nT), added before the
//! non-orthogonality `N` and the rotation `R`, both within 1e-3 of the identity for
//! a usable probe, so its σ is the bias σ of the corrected axis. `c1` is the output
//! per full scale of the normalized reading, so σ(`c1`)/`c1` is the relative scale
//! σ. β and γ tilt the triad's z axis off the tool axis (the misalignment the
//! ISCWSA terms describe); α, about the tool axis, is a toolface offset with no
//! effect on inclination or azimuth and has no term. A fit without σ
//! (`--method paper`) has no predicted terms (`predicted` is `null`).

mod build;
mod check;
mod thermal;
mod types;

pub use build::{build, error_terms};
pub use check::{check, check_against_model, check_against_thermal_model, CheckError};
pub use thermal::build_thermal;
pub use types::*;

pub use crate::digest::sha256_hex;

#[cfg(test)]
mod tests {
    use super::build::mean;
    use super::*;

    #[test]
    fn sha256_of_abc_is_the_fips_180_example() {
        // FIPS 180-2, appendix B.1.
        assert_eq!(
            sha256_hex(b"abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
    }

    #[test]
    fn a_mean_with_a_missing_value_is_missing() {
        assert_eq!(mean(&[Some(1.0), Some(3.0)]), Some(2.0));
        assert_eq!(mean(&[Some(1.0), None]), None);
    }
}
