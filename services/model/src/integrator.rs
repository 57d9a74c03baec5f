//! The plant integrator: the two-stage, second-order, L-stable Rosenbrock method ROS2
//! (Verwer, Spee, Blom, Hundsdorfer 1999), with the exact Jacobian of the model solved in
//! O(n) through its arrowhead structure.
//!
//! Why this method. The smoothed Coulomb terms make the model stiff (docs/design.md §3): near
//! zero relative velocity a damper at 2 A acts as a 1.5e7 N·s/m viscous element, and
//! explicit RK4 would need steps of ≈ 24 µs. ROS2 is linearly implicit (one linear solve
//! per stage, no Newton iteration), L-stable with γ = 1 + 1/√2, and a W-method: it keeps
//! second order with an approximate Jacobian, so the road's time dependence can be left
//! out of the Jacobian. Its damping of an undamped oscillation is only O((ωh)⁴) per step,
//! so the 10.9 Hz wheel hop keeps its physical damping at h = 1 ms. Sub-steps per tick are
//! configurable; the accuracy against a much finer solution is a test of this crate.
//!
//! Unilateral contact (`GroundContact::Unilateral`) clips each ground force at zero, a
//! kink of the right-hand side that depends on the state. The Jacobian takes each wheel's
//! contact slopes from the evaluation (k_t, c_t on the ground, 0 off it), so it is exact
//! on either side; a step that straddles a lift-off or touch-down is not cut there but is
//! held to the error control like any other (tests/it/unilateral_contact.rs measures it).
//!
//! One step, W = I − γhJ:
//! `W k1 = f(t, y)`, `W k2 = f(t + h, y + h k1) − 2 k1`, `y' = y + h(3/2 k1 + 1/2 k2)`.
//!
//! Solving W. With y = (q, v), J = [[0, I], [M⁻¹K, M⁻¹C]], a stage `W (a, b) = (r1, r2)` is
//! `S b = M r2 + γh K r1`, `a = r1 + γh b`, with `S = M − γhC − γ²h²K`. Every station
//! element couples its wheel only to the body's three coordinates through `(1, x, y)`, so S
//! is an arrowhead matrix: a 3×3 Schur complement and 14 scalar divisions.

use crate::vehicle::{Evaluation, RoadInput, VehicleModel};
use nalgebra::{Matrix3, Vector3};
use skyloop_shared_types::state::{DamperCurrents, VehicleState, WHEEL0};
use skyloop_shared_types::stations::{NUM_DOF, NUM_STATIONS};

const GAMMA: f64 = 1.0 + std::f64::consts::FRAC_1_SQRT_2;

/// Most extra splits of one sub-step at road breakpoints (bounds the work per tick).
pub const MAX_BREAKPOINT_SPLITS: u32 = 16;

/// A source of road inputs at any time (the scenario's road).
pub trait RoadSource {
    /// Road height and rate under every wheel at time `t_s`.
    fn road_at(&self, t_s: f64, out: &mut RoadInput);
    /// The first time strictly after `t_s` at which the road input is not smooth (a kink
    /// of the profile under some wheel), if any before `before_s`. The integrator ends a
    /// step there, so that every step sees a smooth input and keeps its order.
    fn next_breakpoint_s(&self, t_s: f64, before_s: f64) -> Option<f64>;
}

/// The road an integration runs on, with its input at the integration's start: a
/// [`RoadSource`] (by reference) is evaluated there; [`RoadStartKnown`] already holds it.
pub trait RoadFromStart {
    /// The road.
    type Road: RoadSource + ?Sized;
    /// The road.
    fn road(&self) -> &Self::Road;
    /// Writes the road input at `t0_s`, the start, into `out`.
    fn road_at_start(&self, t0_s: f64, out: &mut RoadInput);
}

impl<R: RoadSource + ?Sized> RoadFromStart for &R {
    type Road = R;

    fn road(&self) -> &R {
        self
    }

    fn road_at_start(&self, t0_s: f64, out: &mut RoadInput) {
        self.road_at(t0_s, out);
    }
}

/// A road whose input at the integration's start is already known: the plant samples it
/// for the tick anyway, so it is not evaluated twice.
#[derive(Debug, Clone, Copy)]
pub struct RoadStartKnown<'a, R: ?Sized> {
    /// The road.
    pub road: &'a R,
    /// Its input at the start (`road.road_at(t0_s)`).
    pub at_start: &'a RoadInput,
}

impl<R: RoadSource + ?Sized> RoadFromStart for RoadStartKnown<'_, R> {
    type Road = R;

    fn road(&self) -> &R {
        self.road
    }

    fn road_at_start(&self, _t0_s: f64, out: &mut RoadInput) {
        *out = *self.at_start;
    }
}

/// Step-size settings of the integrator (validated from the configuration).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepControl {
    /// Fewest steps per tick: the first trial step is `tick / min_substeps`.
    pub min_substeps: u32,
    /// Most steps per tick: the smallest step is `tick / max_substeps`, which bounds the
    /// work of one tick.
    pub max_substeps: u32,
    /// Local error allowed per step on positions, m (angles count as m at 1 m lever).
    pub position_tolerance_m: f64,
    /// Local error allowed per step on velocities, m/s (rad/s at 1 m lever).
    pub velocity_tolerance_m_s: f64,
    /// Local velocity error allowed per step relative to the size of each velocity: the
    /// allowed velocity error is `velocity_tolerance_m_s + relative·|v|`. (Positions are
    /// held to the absolute tolerance: wheel travel under a sine is large, and a relative
    /// position tolerance there would loosen the body far more than the wheels.)
    pub relative_tolerance: f64,
}

/// The ROS2 integrator with error-controlled sub-steps inside each tick.
///
/// Each tick starts afresh from `tick / min_substeps` (no step size is carried from tick
/// to tick, so a tick's result depends only on its state, time and currents). A step's
/// local error is estimated as the difference between ROS2 and the embedded first-order
/// solution `y + h·k1`; a step whose scaled error exceeds 1 is retried shorter, unless it
/// is already the shortest. Steps also end at the road's breakpoints. The smooth friction
/// terms switch between stick and slip within fractions of a millisecond; this puts short
/// steps exactly there and long ones elsewhere.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rosenbrock2 {
    control: StepControl,
}

impl Rosenbrock2 {
    /// An integrator with the given step control (bounds are sanitised to ≥ 1 and ordered).
    pub fn new(control: StepControl) -> Self {
        let min_substeps = control.min_substeps.max(1);
        Self {
            control: StepControl {
                min_substeps,
                max_substeps: control.max_substeps.max(min_substeps),
                ..control
            },
        }
    }

    /// The step control in use.
    pub fn control(&self) -> StepControl {
        self.control
    }

    /// Advances `state` from `t0_s` over `duration_s` with `currents` held constant
    /// (zero-order hold of the command, docs/design.md §2) on `road`, whose input at
    /// `t0_s` is evaluated there or already known ([`RoadFromStart`]). `first` receives
    /// the evaluation at the initial state, from which the tick's accelerations are
    /// sampled. Returns the number of accepted steps. Bounded: at most `max_substeps`
    /// accepted steps plus [`MAX_BREAKPOINT_SPLITS`] and a bounded number of rejections.
    #[allow(clippy::too_many_arguments)]
    pub fn advance(
        &self,
        model: &VehicleModel,
        road: impl RoadFromStart,
        currents: &DamperCurrents,
        t0_s: f64,
        duration_s: f64,
        state: &mut VehicleState,
        first: &mut Evaluation,
    ) -> u32 {
        let c = &self.control;
        let end = t0_s + duration_s;
        let h_min = duration_s / f64::from(c.max_substeps);
        let fixed = c.min_substeps == c.max_substeps;
        let max_attempts = 4 * c.max_substeps + MAX_BREAKPOINT_SPLITS;
        let mut h = duration_s / f64::from(c.min_substeps);
        let mut t = t0_s;
        let mut eval = Evaluation::default();
        let mut stage2 = Evaluation::default();
        // f(t, y) at the present state: a rejected step is retried from the same state, so
        // its first stage is kept and only W is factored anew.
        let mut start_evaluated = false;
        // The road at the start of the next step is the road at the end of the last.
        let mut road_start = RoadInput::default();
        road.road_at_start(t0_s, &mut road_start);
        let road = road.road();
        let mut road_end = RoadInput::default();
        let mut attempts = 0;
        let mut accepted = 0;
        let mut splits = 0;
        while end - t > 1e-12 * duration_s {
            attempts += 1;
            let mut stop = (t + h).min(end);
            // Do not leave a sliver shorter than half the minimum step.
            if end - stop < 0.5 * h_min {
                stop = end;
            }
            if splits < MAX_BREAKPOINT_SPLITS {
                if let Some(b) = road.next_breakpoint_s(t, stop) {
                    if b - t > 1e-9 && stop - b > 1e-9 {
                        stop = b;
                        splits += 1;
                    }
                }
            }
            let step = stop - t;
            let mut trial = *state;
            let at_start = if accepted == 0 {
                &mut *first
            } else {
                &mut eval
            };
            if !start_evaluated {
                model.evaluate(state, &road_start, currents, at_start);
                start_evaluated = true;
            }
            road.road_at(stop, &mut road_end);
            let error = ros2_step(
                model,
                &road_end,
                currents,
                step,
                &mut trial,
                at_start,
                &mut stage2,
                c,
            );
            let shortest = step <= h_min * (1.0 + 1e-9);
            if fixed || error <= 1.0 || shortest || attempts >= max_attempts {
                *state = trial;
                t = stop;
                accepted += 1;
                start_evaluated = false;
                std::mem::swap(&mut road_start, &mut road_end);
            }
            if !fixed {
                // First-order error estimate: error ∝ h², so scale by 1/√error.
                let grow = if error > 0.0 {
                    (0.9 / error.sqrt()).clamp(0.2, 2.0)
                } else {
                    2.0
                };
                h = (step * grow).max(h_min);
            }
        }
        accepted
    }
}

/// One ROS2 step of length `h`, in place, from the state whose equations of motion
/// f(t, y) are `at_start`, with the road at the step's end. Returns the scaled local error
/// estimate (≤ 1 is within tolerance).
#[allow(clippy::too_many_arguments)]
fn ros2_step(
    model: &VehicleModel,
    road_end: &RoadInput,
    currents: &DamperCurrents,
    h: f64,
    state: &mut VehicleState,
    at_start: &Evaluation,
    stage2: &mut Evaluation,
    control: &StepControl,
) -> f64 {
    let w = factor(model, at_start, h);

    // Stage 1: W k1 = f(t, y).
    let (k1_pos, k1_vel) = w.solve(model, &state.velocity, &at_start.acceleration);

    // Stage 2: W k2 = f(t + h, y + h k1) − 2 k1.
    let mut trial = *state;
    for i in 0..NUM_DOF {
        trial.position[i] += h * k1_pos[i];
        trial.velocity[i] += h * k1_vel[i];
    }
    model.evaluate_accelerations(&trial, road_end, currents, stage2);
    let mut r_pos = trial.velocity;
    let mut r_vel = stage2.acceleration;
    for i in 0..NUM_DOF {
        r_pos[i] -= 2.0 * k1_pos[i];
        r_vel[i] -= 2.0 * k1_vel[i];
    }
    let (k2_pos, k2_vel) = w.solve(model, &r_pos, &r_vel);

    let mut error: f64 = 0.0;
    let rel = control.relative_tolerance;
    for i in 0..NUM_DOF {
        let v0 = state.velocity[i];
        state.position[i] += h * (1.5 * k1_pos[i] + 0.5 * k2_pos[i]);
        state.velocity[i] += h * (1.5 * k1_vel[i] + 0.5 * k2_vel[i]);
        // ROS2 minus the embedded linearly implicit Euler solution y + h k1.
        let e_pos = 0.5 * h * (k1_pos[i] + k2_pos[i]);
        let e_vel = 0.5 * h * (k1_vel[i] + k2_vel[i]);
        let allowed_pos = control.position_tolerance_m;
        let allowed_vel =
            control.velocity_tolerance_m_s + rel * v0.abs().max(state.velocity[i].abs());
        error = error
            .max(e_pos.abs() / allowed_pos)
            .max(e_vel.abs() / allowed_vel);
    }
    if error.is_nan() {
        f64::INFINITY
    } else {
        error
    }
}

/// The factored W matrix of one step. The lever of station j is `(1, x_j, y_j)`; its
/// leading 1 is left out of every product (multiplying by 1 is exact, so the bits are
/// those of the full products).
struct Factored {
    gamma_h: f64,
    x_m: [f64; NUM_STATIONS],
    y_m: [f64; NUM_STATIONS],
    /// γh·k_j, the stiffness term of `rhs = M r_vel + γh K r_pos`.
    gamma_h_stiffness: [f64; NUM_STATIONS],
    /// γh·k_t of each wheel (0 off the ground).
    gamma_h_ground_stiffness: [f64; NUM_STATIONS],
    coupling: [f64; NUM_STATIONS],
    wheel_pivot_inv: [f64; NUM_STATIONS],
    /// coupling_j / pivot_j, the weight of a wheel's right-hand side in the body's.
    coupling_over_pivot: [f64; NUM_STATIONS],
    schur_inv: Matrix3<f64>,
}

/// Builds the arrowhead factorisation of `S = M − γhC − γ²h²K` at the evaluation `e`.
fn factor(model: &VehicleModel, e: &Evaluation, h: f64) -> Factored {
    let gh = GAMMA * h;
    let gh2 = gh * gh;
    let (x_m, y_m) = (model.geometry.x_m, model.geometry.y_m);
    let mut schur =
        Matrix3::from_diagonal(&Vector3::new(model.mass[0], model.mass[1], model.mass[2]));
    let mut coupling = [0.0; NUM_STATIONS];
    let mut wheel_pivot_inv = [0.0; NUM_STATIONS];
    let mut coupling_over_pivot = [0.0; NUM_STATIONS];
    let mut gamma_h_stiffness = [0.0; NUM_STATIONS];
    let mut gamma_h_ground_stiffness = [0.0; NUM_STATIONS];
    for j in 0..NUM_STATIONS {
        // The wheel's contact slopes: k_t, c_t on the ground, 0 off it (unilateral).
        let ground = gh * e.contact_damping_n_s_m[j] + gh2 * e.contact_stiffness_n_m[j];
        gamma_h_ground_stiffness[j] = gh * e.contact_stiffness_n_m[j];
        let (x, y) = (x_m[j], y_m[j]);
        let coupling_j = gh * e.station_damping_n_s_m[j] + gh2 * e.station_stiffness_n_m[j];
        let pivot = model.mass[WHEEL0 + j] + coupling_j + ground;
        let keep = coupling_j - coupling_j * coupling_j / pivot;
        // keep·g gᵀ with g = (1, x, y), each entry as (keep·g_r)·g_c.
        let (keep_x, keep_y) = (keep * x, keep * y);
        schur[(0, 0)] += keep;
        schur[(0, 1)] += keep * x;
        schur[(0, 2)] += keep * y;
        schur[(1, 0)] += keep_x;
        schur[(1, 1)] += keep_x * x;
        schur[(1, 2)] += keep_x * y;
        schur[(2, 0)] += keep_y;
        schur[(2, 1)] += keep_y * x;
        schur[(2, 2)] += keep_y * y;
        coupling[j] = coupling_j;
        let pivot_inv = 1.0 / pivot;
        wheel_pivot_inv[j] = pivot_inv;
        coupling_over_pivot[j] = coupling_j * pivot_inv;
        gamma_h_stiffness[j] = gh * e.station_stiffness_n_m[j];
    }
    let schur_inv = schur.try_inverse().unwrap_or_else(Matrix3::zeros);
    Factored {
        gamma_h: gh,
        x_m,
        y_m,
        gamma_h_stiffness,
        gamma_h_ground_stiffness,
        coupling,
        wheel_pivot_inv,
        coupling_over_pivot,
        schur_inv,
    }
}

impl Factored {
    /// Solves `W (a, b) = (r_pos, r_vel)`.
    fn solve(
        &self,
        model: &VehicleModel,
        r_pos: &[f64; NUM_DOF],
        r_vel: &[f64; NUM_DOF],
    ) -> ([f64; NUM_DOF], [f64; NUM_DOF]) {
        let gh = self.gamma_h;
        // rhs = M r_vel + γh K r_pos, with K r = −Σ k_j a_j (a_j·r) − k_t,j r_u.
        let mut rhs = [0.0; NUM_DOF];
        for i in 0..NUM_DOF {
            rhs[i] = model.mass[i] * r_vel[i];
        }
        for j in 0..NUM_STATIONS {
            let (x, y) = (self.x_m[j], self.y_m[j]);
            let u = WHEEL0 + j;
            let stretch = r_pos[0] + x * r_pos[1] + y * r_pos[2] - r_pos[u];
            let f = self.gamma_h_stiffness[j] * stretch;
            rhs[0] -= f;
            rhs[1] -= f * x;
            rhs[2] -= f * y;
            rhs[u] += f - self.gamma_h_ground_stiffness[j] * r_pos[u];
        }
        // Arrowhead solve: eliminate the wheels into the body's 3×3 Schur complement.
        let mut body_rhs = Vector3::new(rhs[0], rhs[1], rhs[2]);
        for j in 0..NUM_STATIONS {
            let w = self.coupling_over_pivot[j] * rhs[WHEEL0 + j];
            body_rhs[0] += w;
            body_rhs[1] += w * self.x_m[j];
            body_rhs[2] += w * self.y_m[j];
        }
        let body = self.schur_inv * body_rhs;
        let mut b = [0.0; NUM_DOF];
        b[0] = body[0];
        b[1] = body[1];
        b[2] = body[2];
        for j in 0..NUM_STATIONS {
            let point = body[0] + self.x_m[j] * body[1] + self.y_m[j] * body[2];
            b[WHEEL0 + j] = (rhs[WHEEL0 + j] + self.coupling[j] * point) * self.wheel_pivot_inv[j];
        }
        let mut a = [0.0; NUM_DOF];
        for i in 0..NUM_DOF {
            a[i] = r_pos[i] + gh * b[i];
        }
        (a, b)
    }
}
