//! [`SpanReplayers`]: the replayer of each span of a plan — for a span from tick 0, the
//! observer and the controller built from the services' start configurations and the
//! law the controller started with; for a span from a keyframe, the same configurations
//! (the starts in force then) with the observer's and the controller's state restored
//! from the keyframes.

use crate::drive::KeyframeMessages;
use crate::engine::Replayer;
use crate::plan::{ReplayPlan, Span, SpanStart};
use crate::setup::setup_at;
use crate::LawSpec;
use crate::ReplayError;
use skyloop_shared_types::config::ObserverKind;
use skyloop_shared_types::messages::{
    ControllerKeyframe, LawSlotKind, LawSnapshot, ObserverKeyframe,
};
use std::path::PathBuf;

/// Builds the replayers of a plan's spans.
pub struct SpanReplayers<'a> {
    plan: &'a ReplayPlan,
    /// The directory of the running executable (`@exe` in plugin look-ups).
    exe_dir: PathBuf,
    /// A what-if observer instead of the recorded one.
    pub observer: Option<ObserverKind>,
    /// A what-if law instead of the recorded ones.
    pub law: Option<crate::LawSpec>,
}

impl<'a> SpanReplayers<'a> {
    /// The replayers of `plan`'s spans, plugins looked up with `@exe` = `exe_dir`.
    pub fn new(plan: &'a ReplayPlan, exe_dir: PathBuf) -> Self {
        Self {
            plan,
            exe_dir,
            observer: None,
            law: None,
        }
    }

    /// The replayer of `span`.
    pub fn make(
        &mut self,
        span: &Span,
        keyframes: &KeyframeMessages,
    ) -> Result<Replayer, ReplayError> {
        match span.start {
            SpanStart::Fresh => {
                let law = self.plan.initial_law.clone().ok_or_else(|| {
                    ReplayError::Missing(
                        "the law the controller started with is not recorded".into(),
                    )
                })?;
                let setup = setup_at(self.plan, 0, law)?;
                Replayer::new(&setup, &self.exe_dir, self.observer, self.law.as_ref())
            }
            SpanStart::Keyframe(k) => {
                let missing = |who: &str| {
                    ReplayError::Missing(format!(
                        "the {who}'s keyframe of tick {k} is not in the recording"
                    ))
                };
                let observer: ObserverKeyframe = keyframes
                    .observer
                    .as_ref()
                    .ok_or_else(|| missing("observer"))?
                    .decode()?;
                let controller: ControllerKeyframe = keyframes
                    .controller
                    .as_ref()
                    .ok_or_else(|| missing("controller"))?
                    .decode()?;
                // The replayer is built with the law the keyframe's running slot names
                // (or the recorded start's), then both are put in the keyframe's state.
                let law = law_of(&controller.current)
                    .or_else(|| self.plan.initial_law.clone())
                    .unwrap_or_else(|| LawSpec {
                        name: "passive".into(),
                        sha256: None,
                        params_ron: String::new(),
                        params_origin: String::new(),
                    });
                let setup = setup_at(self.plan, k + 1, law)?;
                let mut r = Replayer::new(&setup, &self.exe_dir, self.observer, self.law.as_ref())?;
                r.restore_observer(&observer)?;
                if self.law.is_none() {
                    r.restore_controller(&controller)?;
                }
                Ok(r)
            }
        }
    }
}

/// The law a keyframe's slot names, as a take-over event would.
fn law_of(slot: &LawSnapshot) -> Option<LawSpec> {
    if !matches!(slot.kind, LawSlotKind::Plugin | LawSlotKind::Fmu) {
        return None;
    }
    let text = |t: &dyn Fn() -> Result<String, String>| t().ok();
    let name = text(&|| {
        slot.spec
            .as_str()
            .map(str::to_string)
            .map_err(|e| e.to_string())
    })?;
    let sha256 = text(&|| {
        slot.sha256
            .as_str()
            .map(str::to_string)
            .map_err(|e| e.to_string())
    })
    .filter(|s| !s.is_empty());
    Some(LawSpec {
        name,
        sha256,
        params_ron: slot.params.as_str().unwrap_or("").to_string(),
        params_origin: slot.params_origin.as_str().unwrap_or("").to_string(),
    })
}
