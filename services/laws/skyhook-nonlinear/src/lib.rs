//! The paper's nonlinear skyhook law (Eqs. 20–25, the tangent stiffness of every package at its present deflection)
//! as a control-law plugin: [`skyloop_law_abi::skyhook_plugin::SkyhookPlugin`] with
//! [`StiffnessModel::Tangent`], the same code the in-process simulator runs, so both give
//! the same bits. Parameters: see [`SkyhookPlugin`].

use skyloop_law_abi::export_law;
use skyloop_law_abi::skyhook_plugin::{SkyhookPlugin, SkyhookVariant};
use skyloop_model::laws::StiffnessModel;

/// The `skyhook-nonlinear` variant: [`StiffnessModel::Tangent`].
pub struct SkyhookNonlinear;

impl SkyhookVariant for SkyhookNonlinear {
    const NAME: &'static str = "skyhook-nonlinear";
    const STIFFNESS: StiffnessModel = StiffnessModel::Tangent;
}

/// The plugin this crate exports.
pub type SkyhookNonlinearPlugin = SkyhookPlugin<SkyhookNonlinear>;

// The law has no memory: its currents depend on the tick's estimate alone.
export_law!(SkyhookNonlinearPlugin, stateless);
