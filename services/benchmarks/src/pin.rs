//! Pinning a benchmark's thread to one CPU, so that its numbers do not include the
//! scheduler moving it between cores.

/// Pins the calling thread to CPU `cpu`; false if there is no such CPU or the system
/// refused.
pub fn pin_to_cpu(cpu: usize) -> bool {
    let ids = core_affinity::get_core_ids().unwrap_or_default();
    match ids.into_iter().find(|c| c.id == cpu) {
        Some(id) => core_affinity::set_for_current(id),
        None => false,
    }
}
