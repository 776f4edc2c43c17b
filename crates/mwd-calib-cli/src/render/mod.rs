//! Rendering the library's report data for people: the fit report as terminal text
//! and its before/after error plot as SVG.

pub mod fit_plot;
pub mod fit_text;
