//! The linear continuous skyhook law (Eq. 19, the stiffness of every package constant at its static deflection)
//! as a control-law plugin: [`skyloop_law_abi::skyhook_plugin::SkyhookPlugin`] with
//! [`StiffnessModel::ConstantAtStatic`], the same code the in-process simulator runs, so both give
//! the same bits. Parameters: see [`SkyhookPlugin`].

use skyloop_law_abi::export_law;
use skyloop_law_abi::skyhook_plugin::{SkyhookPlugin, SkyhookVariant};
use skyloop_model::laws::StiffnessModel;

/// The `skyhook-linear` variant: [`StiffnessModel::ConstantAtStatic`].
pub struct SkyhookLinear;

impl SkyhookVariant for SkyhookLinear {
    const NAME: &'static str = "skyhook-linear";
    const STIFFNESS: StiffnessModel = StiffnessModel::ConstantAtStatic;
}

/// The plugin this crate exports.
pub type SkyhookLinearPlugin = SkyhookPlugin<SkyhookLinear>;

// The law has no memory: its currents depend on the tick's estimate alone.
export_law!(SkyhookLinearPlugin, stateless);
