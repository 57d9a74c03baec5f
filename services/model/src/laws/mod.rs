//! Control laws behind one trait. A law sees only a state (estimate) and its parameters and
//! returns four damper currents; it owns no I/O and does not allocate in [`ControlLaw::step`].
//! That is the contract a later plugin ABI exports.
//!
//! - `passive`: a constant current (0 A in the paper).
//! - `skyhook-linear`: Eq. (19), (A1)–(A3), stiffness constant at the static deflection.
//! - `skyhook-nonlinear`: Eqs. (20)–(25), (A4)–(A6), the tangent stiffness of every package
//!   at its present deflection — the paper's contribution.
//! - `hybrid` (beyond the paper): the nonlinear skyhook force blended with a groundhook on
//!   the damped road wheels, `F = α·F_sky + (1 − α)·F_gnd` (Koo, Goncalves & Ahmadian 2004).
//!
//! The skyhook and hybrid laws end in the corrected inverse Bingham model and the
//! semi-active clipping of docs/design.md §4
//! ([`crate::damper::BinghamDamper::current_for_force_a`]).
//!
//! [`LawKind::PAPER`] lists the paper's three laws (its tables and figures);
//! [`LawKind::ALL`] adds the laws beyond the paper.

mod hybrid;
mod params;
mod passive;
mod skyhook;

pub use hybrid::{
    groundhook_damping_n_s_m, groundhook_forces_n, HybridGains, HybridSkyhookGroundhook,
};
pub use params::LawParams;
pub use passive::Passive;
pub use skyhook::{
    semi_active_currents, skyhook_forces_n, Skyhook, SkyhookGains, StiffnessModel, StiffnessSums,
};

use skyloop_shared_types::state::{DamperCurrents, VehicleState};

/// A semi-active control law.
pub trait ControlLaw: Send {
    /// Stable name, e.g. `skyhook-nonlinear`.
    fn name(&self) -> &str;
    /// Currents for the next control period from the state (estimate) at this tick.
    fn step(&mut self, state: &VehicleState) -> DamperCurrents;
    /// [`ControlLaw::step`] for the estimate of tick `tick` at `time_s` (the time the
    /// controller gives a law: the estimate's stamp, ns, × 1e-9). The simulator calls
    /// this; laws that do not read the clock keep the default.
    fn step_at(&mut self, tick: u64, time_s: f64, state: &VehicleState) -> DamperCurrents {
        let _ = (tick, time_s);
        self.step(state)
    }
}

/// The laws this crate provides.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum LawKind {
    /// Constant current.
    Passive,
    /// Continuous skyhook with constant stiffness (Eq. 19).
    SkyhookLinear,
    /// Continuous skyhook with tangent stiffness (Eq. 25).
    SkyhookNonlinear,
    /// Beyond the paper: nonlinear skyhook blended with a wheel groundhook, default gains.
    HybridSkyhookGroundhook,
}

impl LawKind {
    /// The paper's three laws, in the order of its comparisons.
    pub const PAPER: [LawKind; 3] = [
        LawKind::Passive,
        LawKind::SkyhookLinear,
        LawKind::SkyhookNonlinear,
    ];

    /// All laws: the paper's, then those beyond it.
    pub const ALL: [LawKind; 4] = [
        LawKind::Passive,
        LawKind::SkyhookLinear,
        LawKind::SkyhookNonlinear,
        LawKind::HybridSkyhookGroundhook,
    ];

    /// True for the laws of the paper ([`LawKind::PAPER`]).
    pub fn is_paper(self) -> bool {
        Self::PAPER.contains(&self)
    }

    /// The law's stable name.
    pub fn name(self) -> &'static str {
        match self {
            LawKind::Passive => "passive",
            LawKind::SkyhookLinear => "skyhook-linear",
            LawKind::SkyhookNonlinear => "skyhook-nonlinear",
            LawKind::HybridSkyhookGroundhook => "hybrid",
        }
    }

    /// Parses a law name.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|k| k.name() == name)
    }

    /// Creates an instance of the law (the hybrid law with [`HybridGains::default`]).
    pub fn instantiate(self, params: &LawParams) -> Box<dyn ControlLaw> {
        match self {
            LawKind::Passive => Box::new(Passive::new(params)),
            LawKind::SkyhookLinear => {
                Box::new(Skyhook::new(params, StiffnessModel::ConstantAtStatic))
            }
            LawKind::SkyhookNonlinear => Box::new(Skyhook::new(params, StiffnessModel::Tangent)),
            LawKind::HybridSkyhookGroundhook => {
                Box::new(HybridSkyhookGroundhook::new(params, HybridGains::default()))
            }
        }
    }
}

impl std::str::FromStr for LawKind {
    type Err = String;

    /// Parses a law name; the error lists the known laws.
    fn from_str(name: &str) -> Result<Self, String> {
        Self::from_name(name).ok_or_else(|| {
            let names: Vec<&str> = Self::ALL.iter().map(|k| k.name()).collect();
            format!("unknown law `{name}`; known laws: {}", names.join(", "))
        })
    }
}

impl std::fmt::Display for LawKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}
