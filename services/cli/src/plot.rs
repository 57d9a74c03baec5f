//! The SVG figures are `skyloop_plots`'s; these names stay reachable as `crate::plot::…`
//! for the commands that draw (new code: use `skyloop_plots` directly).

pub use skyloop_plots::{Panel, Scale, Series};
