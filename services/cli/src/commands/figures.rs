//! The figure sets are `skyloop_plots::figures`'s; these names stay reachable as
//! `super::figures::…` for the commands that draw them (new code: use
//! `skyloop_plots::figures` directly).

pub use skyloop_plots::figures::{recording, time_response};
