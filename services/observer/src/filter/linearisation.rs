//! The model linearised at one state, discretised over one tick by implicit Euler:
//! `F = A⁻¹` with `A = I − T·J`, and the covariance propagation `P⁻ = A⁻¹ P A⁻ᵀ + Q`.
//!
//! Why implicit Euler. The smoothed Coulomb terms make J stiff (docs/design.md §3: up to
//! 1.5e7 N·s/m at a damper near zero velocity); `I + T·J` would blow the covariance up,
//! while `(I − T·J)⁻¹` is L-stable. Each spring package enters J with its tangent stiffness
//! `∂F_s/∂z_w` at its present deflection (the same tangent the modified skyhook law uses,
//! Eqs. 21–24) and its tangent damping.
//!
//! Why it is cheap. Every station couples its wheel block (wheel position, wheel velocity,
//! road height, road rate) only to the body block (heave, pitch, roll, their rates and disturbance
//! accelerations), and the IMU biases are constants, so A is block arrowhead: one 9×9
//! Schur complement and fourteen 4×4 blocks. A solve costs O(n), and `A⁻¹ P A⁻ᵀ` costs
//! O(n²) instead of the O(n³) of dense products.

use super::layout::{wheel_block, Covariance, StateVector, BIAS0, BODY, DISTURBANCE0, N, NB};
use super::update::mirror_upper;
use nalgebra::{Matrix4, SMatrix, SVector, Vector4, LU, U9};
use skyloop_model::{Evaluation, VehicleModel};
use skyloop_shared_types::stations::NUM_STATIONS;

/// The continuous-time Jacobian's ingredients at one state.
#[derive(Debug, Clone, Copy)]
pub struct Tangents {
    /// ∂(element force)/∂(deflection) per station, N/m (spring tangent stiffness).
    pub stiffness_n_m: [f64; NUM_STATIONS],
    /// ∂(element force)/∂(deflection rate) per station, N·s/m (spring friction and damper).
    pub damping_n_s_m: [f64; NUM_STATIONS],
    /// Wheel–ground contact stiffness per wheel, N/m: k_t on the ground, 0 while a
    /// unilateral contact is open (the plant's contact rule, `GroundContact`).
    pub contact_stiffness_n_m: [f64; NUM_STATIONS],
    /// Wheel–ground contact damping per wheel, N·s/m: c_t on the ground, 0 off it.
    pub contact_damping_n_s_m: [f64; NUM_STATIONS],
}

impl Tangents {
    /// From an evaluation of the equations of motion.
    pub fn of(eval: &Evaluation) -> Self {
        Self {
            stiffness_n_m: eval.station_stiffness_n_m,
            damping_n_s_m: eval.station_damping_n_s_m,
            contact_stiffness_n_m: eval.contact_stiffness_n_m,
            contact_damping_n_s_m: eval.contact_damping_n_s_m,
        }
    }
}

/// Constant parts of the Jacobian.
#[derive(Debug, Clone, Copy)]
pub struct Structure {
    /// `(1, x_j, y_j)` of each station.
    pub lever: [[f64; 3]; NUM_STATIONS],
    /// 1/m_h, 1/J_x, 1/J_y.
    pub inv_body_mass: [f64; 3],
    /// 1/m_u of each wheel.
    pub inv_wheel_mass: [f64; NUM_STATIONS],
    /// Wheel–ground stiffness k_t in contact, N/m (the Jacobian takes each wheel's
    /// present contact slope from [`Tangents`]).
    pub ground_stiffness_n_m: f64,
    /// Wheel–ground damping c_t in contact, N·s/m.
    pub ground_damping_n_s_m: f64,
    /// 1/τ of the road height's Gauss–Markov model, 1/s.
    pub road_decay_per_s: f64,
    /// 1/τ of the road rate's Gauss–Markov model, 1/s.
    pub road_rate_decay_per_s: f64,
    /// 1/τ of the body disturbances' Gauss–Markov model, 1/s.
    pub disturbance_decay_per_s: f64,
    /// Tick T, s.
    pub tick_s: f64,
}

impl Structure {
    /// Of `model`, with the correlation times of the road height, the road rate and the
    /// disturbances.
    pub fn new(
        model: &VehicleModel,
        road_correlation_time_s: f64,
        road_rate_correlation_time_s: f64,
        disturbance_correlation_time_s: f64,
    ) -> Self {
        let mut lever = [[0.0; 3]; NUM_STATIONS];
        let mut inv_wheel_mass = [0.0; NUM_STATIONS];
        for j in 0..NUM_STATIONS {
            lever[j] = model.geometry.lever(j);
            inv_wheel_mass[j] = 1.0 / model.mass[3 + j];
        }
        Self {
            lever,
            inv_body_mass: [
                1.0 / model.mass[0],
                1.0 / model.mass[1],
                1.0 / model.mass[2],
            ],
            inv_wheel_mass,
            ground_stiffness_n_m: model.ground_stiffness_n_m,
            ground_damping_n_s_m: model.ground_damping_n_s_m,
            road_decay_per_s: 1.0 / road_correlation_time_s,
            road_rate_decay_per_s: 1.0 / road_rate_correlation_time_s,
            disturbance_decay_per_s: 1.0 / disturbance_correlation_time_s,
            tick_s: model.config.tick_period_s,
        }
    }

    /// The IMU's heave-acceleration row: the heave row of J, `∂z̈/∂x`, plus the heave
    /// disturbance and the accelerometer bias, as (index, coefficient) pairs.
    pub fn heave_acceleration_row(&self, t: &Tangents, row: &mut SparseRow) {
        row.clear();
        let inv_m = self.inv_body_mass[0];
        let mut dq = [0.0; 3];
        let mut dv = [0.0; 3];
        for j in 0..NUM_STATIONS {
            let (k, c) = (t.stiffness_n_m[j], t.damping_n_s_m[j]);
            for l in 0..3 {
                dq[l] -= inv_m * k * self.lever[j][l];
                dv[l] -= inv_m * c * self.lever[j][l];
            }
            let [z, v, _, _] = wheel_block(j);
            row.push(z, inv_m * k);
            row.push(v, inv_m * c);
        }
        for l in 0..3 {
            row.push(BODY[l], dq[l]);
            row.push(BODY[3 + l], dv[l]);
        }
        row.push(DISTURBANCE0, 1.0);
        row.push(BIAS0, 1.0);
    }
}

/// A sparse row vector.
#[derive(Debug, Clone, Copy)]
pub struct SparseRow {
    index: [usize; N],
    value: [f64; N],
    len: usize,
}

impl Default for SparseRow {
    fn default() -> Self {
        Self {
            index: [0; N],
            value: [0.0; N],
            len: 0,
        }
    }
}

impl SparseRow {
    /// Empties the row.
    pub fn clear(&mut self) {
        self.len = 0;
    }
    /// Appends an entry (indices may repeat; entries add).
    pub fn push(&mut self, index: usize, value: f64) {
        self.index[self.len] = index;
        self.value[self.len] = value;
        self.len += 1;
    }
    /// The entries.
    pub fn entries(&self) -> impl Iterator<Item = (usize, f64)> + '_ {
        self.index[..self.len]
            .iter()
            .copied()
            .zip(self.value[..self.len].iter().copied())
    }
    /// `row · x`.
    #[inline(always)]
    pub fn dot(&self, x: &StateVector) -> f64 {
        self.entries().map(|(i, v)| v * x[i]).sum()
    }
}

/// `A = I − T·J` at one state, factored for block-arrowhead solves.
///
/// A station's coupling blocks have rank one: the body's three velocity rows see the
/// wheel through `(k_j, c_j)·(z_u, v_u)` scaled by `−T·L_j/M`, and the wheel's velocity
/// row sees the body through `−T·(k_j L_j, c_j L_j)/m_u`. The solve uses them as such.
#[derive(Debug, Clone)]
pub struct Discretisation {
    wheel_inverse: [Matrix4<f64>; NUM_STATIONS],
    /// Column `v_u` of `A_jj⁻¹` (the wheel's response to the body, times the row below).
    wheel_column: [Vector4<f64>; NUM_STATIONS],
    /// Row `v_u` of `A_jB` on the body's positions and rates.
    wheel_row: [[f64; 6]; NUM_STATIONS],
    /// `(k_j, c_j)`.
    tangent: [[f64; 2]; NUM_STATIONS],
    /// `−T·L_j[i]/M_i`: how the station's element force enters the body's rate rows.
    body_gain: [[f64; 3]; NUM_STATIONS],
    schur: LU<f64, U9, U9>,
    /// The Schur complement's inverse, for the column-batched solve.
    schur_inverse: SMatrix<f64, NB, NB>,
}

/// Columns solved together by [`Discretisation::propagate`] (the lanes the compiler
/// vectorises over).
const LANES: usize = 4;

/// A is singular at this state (cannot happen for positive masses and T > 0 unless the
/// tangents are not finite).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SingularDiscretisation;

/// The inverse of a wheel block `A_jj = [[W, X], [0, R]]` (rows z_u, v_u, r, ṙ):
/// `W = [[1, −T], wheel]`, `X = [[0, 0], ground]`, `R = [[road₀, −T], [0, road₁]]`, so
/// `A_jj⁻¹ = [[W⁻¹, −W⁻¹ X R⁻¹], [0, R⁻¹]]` with the 2×2 inverses written out (a few
/// dozen operations, where a general 4×4 inverse takes hundreds). `None` if W or R is
/// singular.
fn wheel_block_inverse(
    h: f64,
    wheel: [f64; 2],
    ground: [f64; 2],
    road: [f64; 2],
) -> Option<Matrix4<f64>> {
    let [p, q] = wheel;
    let det = q + h * p;
    if det == 0.0 || road[0] == 0.0 || road[1] == 0.0 {
        return None;
    }
    let (inv_e, inv_f) = (1.0 / road[0], 1.0 / road[1]);
    let r01 = h * inv_e * inv_f;
    // Row [a, b] of W⁻¹X, times −R⁻¹.
    let upper = |a: f64, b: f64| [-(a * inv_e), -(a * r01 + b * inv_f)];
    let [x2, x3] = ground;
    let [u00, u01] = upper(h * x2 / det, h * x3 / det);
    let [u10, u11] = upper(x2 / det, x3 / det);
    #[rustfmt::skip]
    let inverse = Matrix4::new(
        q / det, h / det, u00, u01,
        -p / det, 1.0 / det, u10, u11,
        0.0, 0.0, inv_e, r01,
        0.0, 0.0, 0.0, inv_f,
    );
    Some(inverse)
}

impl Discretisation {
    /// Factors A at the tangents `t`.
    pub fn new(s: &Structure, t: &Tangents) -> Result<Self, SingularDiscretisation> {
        let h = s.tick_s;
        // Body block: A_BB = I − T·[[0, I, 0], [Kq, Kv, I], [0, 0, −I/τ_d]].
        let mut body = SMatrix::<f64, NB, NB>::identity();
        for i in 0..3 {
            body[(i, 3 + i)] = -h;
            body[(3 + i, 6 + i)] = -h;
            body[(6 + i, 6 + i)] = 1.0 + h * s.disturbance_decay_per_s;
        }
        let mut wheel_inverse = [Matrix4::zeros(); NUM_STATIONS];
        let mut wheel_column = [Vector4::zeros(); NUM_STATIONS];
        let mut wheel_row = [[0.0; 6]; NUM_STATIONS];
        let mut tangent = [[0.0; 2]; NUM_STATIONS];
        let mut body_gain = [[0.0; 3]; NUM_STATIONS];
        // Σ_j A_Bj A_jj⁻¹ A_jB, subtracted from A_BB for the Schur complement.
        let mut coupling = SMatrix::<f64, NB, NB>::zeros();
        // The road rows of every wheel block: height and rate decay.
        let road = [
            1.0 + h * s.road_decay_per_s,
            1.0 + h * s.road_rate_decay_per_s,
        ];
        for j in 0..NUM_STATIONS {
            let (k, c) = (t.stiffness_n_m[j], t.damping_n_s_m[j]);
            // k_t, c_t while the wheel is on the ground; 0 off it (unilateral contact).
            let (kt, ct) = (t.contact_stiffness_n_m[j], t.contact_damping_n_s_m[j]);
            let lever = &s.lever[j];
            let inv_mu = s.inv_wheel_mass[j];
            for i in 0..3 {
                for l in 0..3 {
                    let w = s.inv_body_mass[i] * lever[i] * lever[l];
                    body[(3 + i, l)] += h * k * w;
                    body[(3 + i, 3 + l)] += h * c * w;
                }
            }
            // Wheel block: rows z_u, v_u, r, ṙ.
            let inv = wheel_block_inverse(
                h,
                [h * (kt + k) * inv_mu, 1.0 + h * (ct + c) * inv_mu],
                [-h * kt * inv_mu, -h * ct * inv_mu],
                road,
            )
            .ok_or(SingularDiscretisation)?;
            for l in 0..3 {
                wheel_row[j][l] = -h * k * lever[l] * inv_mu;
                wheel_row[j][3 + l] = -h * c * lever[l] * inv_mu;
            }
            wheel_inverse[j] = inv;
            wheel_column[j] = inv.column(1).into();
            tangent[j] = [k, c];
            // A_Bj A_jj⁻¹ A_jB has rank one: A_Bj's rows are g_i·(k, c) on (z_u, v_u)
            // and A_jB's one row is row v_u, so it is g_i·(k, c)·A_jj⁻¹[z_u..=v_u, v_u]
            // times that row (the dense product's nonzero terms).
            let response = k * inv[(0, 1)] + c * inv[(1, 1)];
            for i in 0..3 {
                let g = -h * s.inv_body_mass[i] * lever[i];
                body_gain[j][i] = g;
                for l in 0..6 {
                    coupling[(3 + i, l)] += g * response * wheel_row[j][l];
                }
            }
        }
        let schur = LU::new(body - coupling);
        let Some(schur_inverse) = schur.try_inverse() else {
            return Err(SingularDiscretisation);
        };
        Ok(Self {
            wheel_inverse,
            wheel_column,
            wheel_row,
            tangent,
            body_gain,
            schur,
            schur_inverse,
        })
    }

    /// Overwrites `y` with `A⁻¹ y`.
    pub fn solve_in_place(&self, y: &mut [f64]) {
        let mut wheel = [Vector4::zeros(); NUM_STATIONS];
        let mut rhs = SVector::<f64, NB>::from_fn(|i, _| y[BODY[i]]);
        for (j, w) in wheel.iter_mut().enumerate() {
            let [a, b, c, d] = wheel_block(j);
            *w = self.wheel_inverse[j] * Vector4::new(y[a], y[b], y[c], y[d]);
            let [k, damping] = self.tangent[j];
            let force = k * w[0] + damping * w[1];
            for i in 0..3 {
                rhs[3 + i] -= self.body_gain[j][i] * force;
            }
        }
        let body = self.schur.solve(&rhs).unwrap_or(rhs);
        for (i, &bi) in BODY.iter().enumerate() {
            y[bi] = body[i];
        }
        for (j, w) in wheel.iter().enumerate() {
            let row = &self.wheel_row[j];
            let mut pull = 0.0;
            for l in 0..6 {
                pull += row[l] * body[l];
            }
            let x = w - self.wheel_column[j] * pull;
            let [a, b, c, d] = wheel_block(j);
            y[a] = x[0];
            y[b] = x[1];
            y[c] = x[2];
            y[d] = x[3];
        }
    }

    /// [`Self::solve_in_place`] on `LANES` vectors of `m` at once: vector `l`'s state `i`
    /// is `m[base + i·STATE + l·LANE]` (`STATE = 1, LANE = N`: columns of a column-major
    /// matrix; `STATE = N, LANE = 1`: its rows).
    #[inline(always)]
    fn solve_lanes<const STATE: usize, const LANE: usize>(&self, m: &mut [f64], base: usize) {
        let cols = &mut m[base..base + (N - 1) * STATE + (LANES - 1) * LANE + 1];
        let at = |i: usize, l: usize| i * STATE + l * LANE;
        let mut wheel = [[[0.0; LANES]; 4]; NUM_STATIONS];
        let mut rhs = [[0.0; LANES]; NB];
        for (i, &bi) in BODY.iter().enumerate() {
            for l in 0..LANES {
                rhs[i][l] = cols[at(bi, l)];
            }
        }
        for (j, w) in wheel.iter_mut().enumerate() {
            let idx = wheel_block(j);
            let inv = &self.wheel_inverse[j];
            for (r, wr) in w.iter_mut().enumerate() {
                for (c, &ic) in idx.iter().enumerate() {
                    let m = inv[(r, c)];
                    for l in 0..LANES {
                        wr[l] += m * cols[at(ic, l)];
                    }
                }
            }
            let [k, damping] = self.tangent[j];
            for i in 0..3 {
                let g = self.body_gain[j][i];
                for l in 0..LANES {
                    rhs[3 + i][l] -= g * (k * w[0][l] + damping * w[1][l]);
                }
            }
        }
        let mut body = [[0.0; LANES]; NB];
        for (r, br) in body.iter_mut().enumerate() {
            for (c, rc) in rhs.iter().enumerate() {
                let m = self.schur_inverse[(r, c)];
                for l in 0..LANES {
                    br[l] += m * rc[l];
                }
            }
        }
        for (i, &bi) in BODY.iter().enumerate() {
            for l in 0..LANES {
                cols[at(bi, l)] = body[i][l];
            }
        }
        for (j, w) in wheel.iter().enumerate() {
            let row = &self.wheel_row[j];
            let mut pull = [0.0; LANES];
            for (m, &rm) in row.iter().enumerate() {
                for l in 0..LANES {
                    pull[l] += rm * body[m][l];
                }
            }
            let column = &self.wheel_column[j];
            for (r, &ir) in wheel_block(j).iter().enumerate() {
                for l in 0..LANES {
                    cols[at(ir, l)] = w[r][l] - column[r] * pull[l];
                }
            }
        }
    }

    /// `P ← A⁻¹ P`, column by column, `LANES` columns at a time.
    #[inline(always)]
    fn solve_columns(&self, p: &mut Covariance) {
        let slice = p.as_mut_slice();
        let mut c = 0;
        while c + LANES <= N {
            self.solve_lanes::<1, N>(slice, c * N);
            c += LANES;
        }
        while c < N {
            self.solve_in_place(&mut slice[c * N..(c + 1) * N]);
            c += 1;
        }
    }

    /// `P ← P A⁻ᵀ`, row by row (`A⁻¹` times each row), `LANES` rows at a time (the
    /// lanes contiguous in memory).
    #[inline(always)]
    fn solve_rows(&self, p: &mut Covariance) {
        const _: () = assert!(N.is_multiple_of(LANES), "solve_rows has no remainder loop");
        let slice = p.as_mut_slice();
        for r in (0..N).step_by(LANES) {
            self.solve_lanes::<N, 1>(slice, r);
        }
    }

    /// `P ← A⁻¹ P A⁻ᵀ`: the columns solved, then the rows (no transpose), then the upper
    /// triangle mirrored into the lower one, so that P is symmetric to the last bit.
    #[inline(always)]
    pub fn propagate(&self, p: &mut Covariance) {
        self.solve_columns(p);
        self.solve_rows(p);
        mirror_upper(p);
    }
}

#[cfg(test)]
mod tests {
    use super::super::layout::{set_vehicle_state, ROAD0, ROAD_RATE0, V0};
    use super::*;
    use skyloop_model::RoadInput;
    use skyloop_shared_types::config::embedded;
    use skyloop_shared_types::state::DamperCurrents;
    use skyloop_shared_types::VehicleState;

    const TAU_S: f64 = 2.0;
    const TAU_D_S: f64 = 0.1;
    const TAU_U_S: f64 = 0.004;

    /// f(x) of the filter's model: (v, a(q, v, road), −road/τ).
    fn rhs(model: &VehicleModel, x: &StateVector, eval: &mut Evaluation) -> StateVector {
        let s = super::super::layout::vehicle_state(x);
        let mut road = RoadInput::default();
        road.height_m
            .copy_from_slice(&x.as_slice()[ROAD0..ROAD_RATE0]);
        road.rate_m_s
            .copy_from_slice(&x.as_slice()[ROAD_RATE0..DISTURBANCE0]);
        model.evaluate(&s, &road, &DamperCurrents::uniform(1.2), eval);
        let mut f = StateVector::zeros();
        for i in 0..V0 {
            f[i] = x[V0 + i];
            f[V0 + i] = eval.acceleration[i];
        }
        for i in 0..3 {
            f[V0 + i] += x[DISTURBANCE0 + i];
            f[DISTURBANCE0 + i] = -x[DISTURBANCE0 + i] / TAU_D_S;
        }
        for j in 0..NUM_STATIONS {
            f[ROAD0 + j] = -x[ROAD0 + j] / TAU_S + x[ROAD_RATE0 + j];
            f[ROAD_RATE0 + j] = -x[ROAD_RATE0 + j] / TAU_U_S;
        }
        f
    }

    fn moving_state() -> StateVector {
        let mut s = VehicleState::AT_REST;
        s.position[0] = 0.004;
        s.position[1] = -0.002;
        s.position[2] = 0.003;
        s.velocity[0] = 0.02;
        s.velocity[1] = -0.01;
        s.velocity[2] = 0.015;
        for j in 0..NUM_STATIONS {
            s.position[3 + j] = 0.001 * (j as f64 - 6.0);
            s.velocity[3 + j] = 0.08 + 0.01 * j as f64;
        }
        let mut x = StateVector::zeros();
        set_vehicle_state(&mut x, &s);
        for j in 0..NUM_STATIONS {
            x[ROAD0 + j] = 0.002 * (j % 3) as f64;
            x[ROAD_RATE0 + j] = 0.01 * (j % 4) as f64;
        }
        for i in 0..6 {
            x[DISTURBANCE0 + i] = 0.01 * (i as f64 - 2.0);
        }
        x
    }

    /// The Jacobian by central differences.
    fn jacobian_fd(model: &VehicleModel, x: &StateVector) -> Covariance {
        let mut eval = Evaluation::default();
        let mut jac = Covariance::zeros();
        for c in 0..N {
            let h = 1e-7;
            let mut xp = *x;
            xp[c] += h;
            let mut xm = *x;
            xm[c] -= h;
            let d = (rhs(model, &xp, &mut eval) - rhs(model, &xm, &mut eval)) / (2.0 * h);
            jac.set_column(c, &d);
        }
        jac
    }

    /// The model at [`moving_state`]: its tangents, the factored A, and A = I − T·J with
    /// J by central differences.
    struct Linearised {
        s: Structure,
        eval: Evaluation,
        d: Discretisation,
        a: Covariance,
    }

    fn linearised() -> Linearised {
        let model = VehicleModel::new(&embedded::vehicle()).unwrap();
        let x = moving_state();
        let mut eval = Evaluation::default();
        rhs(&model, &x, &mut eval);
        let s = Structure::new(&model, TAU_S, TAU_U_S, TAU_D_S);
        let d = Discretisation::new(&s, &Tangents::of(&eval)).unwrap();
        let a = Covariance::identity() - jacobian_fd(&model, &x) * s.tick_s;
        Linearised { s, eval, d, a }
    }

    #[test]
    fn block_solve_inverts_i_minus_t_j_of_the_model() {
        let Linearised { d, a, .. } = linearised();
        let y = StateVector::from_fn(|i, _| ((i * 37 % 11) as f64 - 5.0) * 1e-3);
        let mut sol = y;
        d.solve_in_place(sol.as_mut_slice());
        let residual = (a * sol - y).amax();
        assert!(residual < 1e-6 * y.amax(), "residual {residual:e}");
    }

    #[test]
    fn heave_acceleration_row_is_the_model_derivative() {
        let Linearised { s, eval, a, .. } = linearised();
        let mut row = SparseRow::default();
        s.heave_acceleration_row(&Tangents::of(&eval), &mut row);
        let jac = (Covariance::identity() - a) / s.tick_s;
        let mut dense = StateVector::zeros();
        for (i, v) in row.entries() {
            dense[i] += v;
        }
        let mut expected = jac.row(V0).transpose();
        expected[BIAS0] = 1.0; // the accelerometer's bias adds to what it reads
        let err = (dense - expected).amax();
        assert!(err < 1e-5 * expected.amax(), "error {err:e}");
    }

    #[test]
    fn propagation_equals_the_dense_product_and_stays_symmetric() {
        let Linearised { d, a, .. } = linearised();
        let f = a.try_inverse().unwrap();
        let b = Covariance::from_fn(|r, c| ((r * 7 + c * 3) % 5) as f64 * 1e-4);
        let p0 = b * b.transpose() + Covariance::identity() * 1e-6;
        let mut p = p0;
        d.propagate(&mut p);
        let expected = f * p0 * f.transpose();
        let err = (p - expected).amax();
        assert!(err < 1e-6 * expected.amax(), "error {err:e}");
        assert_eq!(p, p.transpose());
    }

    /// The written-out inverse of a wheel block is the general 4×4 inverse's, for a
    /// wheel on the ground and one off it (no ground coupling).
    #[test]
    fn the_wheel_block_inverse_equals_the_general_inverse() {
        let h = 1e-3;
        let road = [1.0 + h / TAU_S, 1.0 + h / TAU_U_S];
        for (wheel, ground) in [([40.0, 3.5], [-30.0, -0.4]), ([2.0, 1.2], [0.0, 0.0])] {
            let [p, q] = wheel;
            let [x2, x3] = ground;
            #[rustfmt::skip]
            let a = Matrix4::new(
                1.0, -h, 0.0, 0.0,
                p, q, x2, x3,
                0.0, 0.0, road[0], -h,
                0.0, 0.0, 0.0, road[1],
            );
            let inverse = wheel_block_inverse(h, wheel, ground, road).unwrap();
            let general = a.try_inverse().unwrap();
            let error = (inverse - general).amax();
            assert!(error <= 1e-13 * general.amax(), "error {error:e}");
            assert!((a * inverse - Matrix4::identity()).amax() < 1e-13);
        }
        assert_eq!(wheel_block_inverse(h, [1.0, -h], [0.0, 0.0], road), None);
    }
}
