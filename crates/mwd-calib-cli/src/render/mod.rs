//! Rendering the library's report data for people: the fit report as terminal text
//! and its before/after error plot as SVG; the calibration certificate as HTML and PDF; a probe's
//! calibration trend.

pub mod certificate_html;
pub mod certificate_pdf;
pub mod certificate_thermal;
pub mod fit_one_text;
pub mod fit_plot;
pub mod fit_text;
pub mod trend;
