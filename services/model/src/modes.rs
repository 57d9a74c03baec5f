//! Natural frequencies of the model linearised at static equilibrium, computed from the
//! model itself: the undamped generalised eigenproblem `K φ = ω² M φ` with K the stiffness
//! matrix assembled from each package's tangent stiffness at its static deflection and the
//! ground stiffness. Friction, damping and dampers do not enter (they are zero-stiffness at
//! rest).

use crate::vehicle::VehicleModel;
use nalgebra::{SMatrix, SymmetricEigen};
use skyloop_shared_types::state::WHEEL0;
use skyloop_shared_types::stations::{NUM_DOF, NUM_STATIONS};

/// Which coordinate dominates a mode's kinetic energy.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ModeShape {
    /// Body heave.
    Heave,
    /// Body pitch.
    Pitch,
    /// Body roll.
    Roll,
    /// Road-wheel hop.
    WheelHop,
}

/// One natural mode.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Mode {
    /// Natural frequency, Hz.
    pub frequency_hz: f64,
    /// Dominant coordinate.
    pub shape: ModeShape,
    /// Share of the mode's kinetic energy in the dominant coordinate (0–1).
    #[serde(rename = "energy_share_ratio")]
    pub share: f64,
}

/// The 17 natural modes, by ascending frequency.
pub fn natural_modes(model: &VehicleModel) -> Vec<Mode> {
    type M17 = SMatrix<f64, NUM_DOF, NUM_DOF>;
    let mut k = M17::zeros();
    for j in 0..NUM_STATIONS {
        let ks = model
            .spring
            .elastic_stiffness_n_m(model.static_deflection_m[j]);
        // Element between body point (lever g) and wheel: a = [g; −e_j].
        let mut a = [0.0; NUM_DOF];
        let g = model.geometry.lever(j);
        a[..3].copy_from_slice(&g);
        a[WHEEL0 + j] = -1.0;
        for r in 0..NUM_DOF {
            for c in 0..NUM_DOF {
                k[(r, c)] += ks * a[r] * a[c];
            }
        }
        k[(WHEEL0 + j, WHEEL0 + j)] += model.ground_stiffness_n_m;
    }
    // Symmetric form M^{-1/2} K M^{-1/2}.
    let inv_sqrt_m: Vec<f64> = model.mass.iter().map(|m| 1.0 / m.sqrt()).collect();
    let a = M17::from_fn(|r, c| k[(r, c)] * inv_sqrt_m[r] * inv_sqrt_m[c]);
    let eig = SymmetricEigen::new(a);
    let mut modes: Vec<Mode> = (0..NUM_DOF)
        .map(|i| {
            let omega2 = eig.eigenvalues[i].max(0.0);
            let v = eig.eigenvectors.column(i);
            // In mass-normalised coordinates the squared components are the energy shares.
            let total: f64 = v.iter().map(|x| x * x).sum();
            let body = [v[0] * v[0], v[1] * v[1], v[2] * v[2]];
            let wheels: f64 = total - body.iter().sum::<f64>();
            let (shape, share) = [
                (ModeShape::Heave, body[0]),
                (ModeShape::Pitch, body[1]),
                (ModeShape::Roll, body[2]),
                (ModeShape::WheelHop, wheels),
            ]
            .into_iter()
            .fold((ModeShape::WheelHop, -1.0), |best, c| {
                if c.1 > best.1 {
                    c
                } else {
                    best
                }
            });
            Mode {
                frequency_hz: omega2.sqrt() / (2.0 * std::f64::consts::PI),
                shape,
                share: share / total,
            }
        })
        .collect();
    modes.sort_by(|a, b| a.frequency_hz.total_cmp(&b.frequency_hz));
    modes
}
