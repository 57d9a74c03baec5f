//! The skyloop model library: the 17-DOF 2S1 vehicle with spiral-spring packages and MR
//! dampers, the road scenarios, the control laws of the paper, the plant integrator and
//! the paper's indicators. No IPC and no I/O: every service and the offline simulator
//! share this code, so the same inputs give the same bits everywhere.
//!
//! Layers, bottom up; a module imports only from the layers below it:
//! - leaves: [`deterministic_exp`] (an `exp` with the same bits on every CPU), then
//!   [`smooth`] (the smooth sign); [`width`] (the arithmetic's width, chosen at run
//!   time); [`random`] (the seeded generator), [`digest`]
//!   (the trajectory digest), [`command_policy`] (the plant's handling of missed commands);
//! - [`spring`], [`damper`] and [`kinematics`]: element models and the sign conventions of
//!   docs/design.md §3;
//! - [`vehicle`]: equations of motion, static equilibrium;
//! - [`integrator`] (ROS2, O(n) implicit solve), then [`road`] (the scenarios' road
//!   inputs, a source the integrator reads); [`sensors`] (what the instruments read of a
//!   vehicle state); [`laws`] (see only a state and parameters taken from the vehicle);
//! - [`plant`]: tick-wise stepping with held currents;
//! - [`tick_sample`] (what one tick records), then [`metrics`] (the indicators of a stream
//!   of samples) and [`modes`] (natural frequencies of the linearised vehicle);
//! - [`sim`] (plant, sensors, observer and law in one loop, feeding the metrics), then
//!   [`sweep`] (transmissibility, one simulation per frequency, and the band peaks of a
//!   sweep).
//!
//! [`checks`] refuses configurations that only mean nothing together (a road deeper than
//! the wheels' travel, a safe current above i_max): [`checks::check_loop_setup`].

pub mod checks;
pub mod command_policy;
pub mod damper;
pub mod deterministic_exp;
pub mod digest;
pub mod integrator;
pub mod kinematics;
pub mod laws;
pub mod metrics;
pub mod modes;
pub mod plant;
pub mod random;
pub mod road;
pub mod sensors;
pub mod sim;
pub mod smooth;
pub mod spring;
pub mod sweep;
pub mod tick_sample;
pub mod vehicle;
#[allow(unsafe_code)]
pub mod width;

pub use laws::{ControlLaw, LawKind, LawParams};
pub use plant::Plant;
pub use road::Road;
pub use sim::{simulate, RunOutput};
pub use tick_sample::TickSample;
pub use vehicle::{Evaluation, ModelError, RoadInput, VehicleModel};
