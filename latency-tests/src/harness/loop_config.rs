//! The loop configuration of a harness run: the given one (or the embedded one) with the
//! harness's cores, real-time settings and paced-input overrides.

use super::{HarnessError, HarnessOptions};
use skyloop_shared_types::config::{embedded, LoopConfig};

/// The loop configuration the harness's services run with.
pub(crate) fn loop_config(options: &HarnessOptions) -> Result<LoopConfig, HarnessError> {
    let mut c = embedded::loop_or_file(options.loop_config.as_deref())?;
    c.instance = options.instance.clone();
    c.plant.cpu = Some(options.plant_cpu);
    c.observer.cpu = Some(options.observer_cpu);
    c.controller.cpu = Some(options.controller_cpu);
    for s in [&mut c.plant, &mut c.observer, &mut c.controller] {
        s.fifo_priority = (options.fifo > 0).then_some(options.fifo);
        s.lock_memory = !options.no_mlock;
    }
    if let Some(v) = options.release_spin_us {
        c.release_spin_us = v;
    }
    if let Some(v) = options.poll_window_us {
        c.poll_window_us = v;
    }
    if let Some(v) = options.poll_lead_us {
        c.poll_lead_us = v;
    }
    if c.poll_lead_us > c.poll_window_us {
        return Err(HarnessError::PollLead {
            lead_us: c.poll_lead_us,
            window_us: c.poll_window_us,
        });
    }
    Ok(c)
}
