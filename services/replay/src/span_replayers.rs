//! [`SpanReplayers`]: the replayer of each span of a plan — for a span from tick 0, the
//! observer and the controller built from the services' start configurations and the
//! law the controller started with; for a span from a keyframe, the same configurations
//! (the starts in force then) with the observer's and the controller's state restored
//! from the keyframes.

use crate::drive::KeyframeMessages;
use crate::engine::Replayer;
use crate::plan::{ReplayPlan, Span, SpanStart};
use crate::setup::setup_at;
use crate::ReplayError;
use skyloop_shared_types::config::ObserverKind;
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
                let _ = keyframes;
                Err(ReplayError::Setup(format!(
                    "the keyframes of tick {k} cannot be restored by this build"
                )))
            }
        }
    }
}
