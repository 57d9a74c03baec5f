//! The harness run (`skyloop bench latency`): does the loop meet its timing on this
//! machine? In one invocation it measures the baselines — cyclictest on the plant's core
//! at the same priority and duration, and an iceoryx2 ping-pong floor between two pinned
//! processes — then runs the real three services pinned (an instance of
//! `skyloop_instance`), with SCHED_FIFO and mlockall where permitted, records every
//! control step's stamps, and reports each stage's percentiles, the budgets (pass or
//! fail) and the ratios to the baselines; a second cyclictest beside the loop (the stall
//! witness, [`witness`]) says which misses fell in a stall of the machine. Optional CPU
//! hogs and an injected controller delay show what happens under stress, and the law can
//! be hot-swapped during the run (`skyloop_instance::swapper`).
//!
//! [`measure`] writes the loop configuration, one `.hgrm` per stage and the run's
//! directory, and says what it does on the writer it is given; the caller writes the
//! report ([`Measurement::report`]) as latency.json, draws [`Measurement::figure`] and
//! says [`Measurement::write_summary`].

mod error;
pub mod figure;
mod helpers;
mod loop_config;
mod measure;
mod options;
mod report;
pub mod witness;

pub use error::HarnessError;
pub use figure::{PercentileCurve, PercentilePanel};
pub use helpers::{hog, ipc_pong};
pub use measure::{measure, Measurement};
pub use options::HarnessOptions;
