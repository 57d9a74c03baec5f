//! The host's side of a plugin step allocates nothing: this test binary counts every heap
//! allocation of its threads (the runtime's counting allocator) around 1000 steps of the
//! nonlinear skyhook plugin, plain and observed (the probes and the allocation window),
//! including steps that fault (whose message is copied inline). The plugin's own
//! allocations are counted by the plugin and must stay unchanged too.

use crate::common;

use common::*;
use skyloop_law_abi::{LawInput, PluginLibrary, StepFault, StepSide};
use skyloop_test_support::alloc_count::allocations_in;

#[test]
fn the_step_path_allocates_nothing_in_the_host() {
    // The counter itself works in this binary.
    let ((), counted) = allocations_in(|| drop(std::hint::black_box(vec![1u8; 16])));
    assert!(counted >= 1);

    let dir = TempDir::with_plugins(&[SKYHOOK_NONLINEAR, FAULTY]);
    let library = PluginLibrary::open("skyhook-nonlinear", &dir.policy()).unwrap();
    let mut law = library.instantiate(&vehicle_ron(), "", "p").unwrap();
    let inputs: Vec<LawInput> = states(1000)
        .iter()
        .enumerate()
        .map(|(tick, s)| LawInput::new(tick as u64, tick as f64 * 1e-3, s))
        .collect();
    let mut outputs = Vec::with_capacity(inputs.len());
    let plugin_before = library.allocations();
    let ((), host_allocations) = allocations_in(|| {
        for input in &inputs {
            outputs.push(law.step(input));
        }
    });
    assert_eq!(host_allocations, 0);
    assert_eq!(library.allocations(), plugin_before);
    assert_eq!(outputs.len(), 1000);
    assert!(outputs.iter().all(|o| o.is_ok()));

    let mut observed = Vec::with_capacity(2 * inputs.len());
    let ((), host_allocations) = allocations_in(|| {
        for input in &inputs {
            observed.push(law.step_observed(input, StepSide::Loop));
            observed.push(law.step_observed(input, StepSide::Announced));
        }
    });
    assert_eq!(host_allocations, 0);
    assert_eq!(library.allocations(), plugin_before);
    assert!(observed
        .iter()
        .all(|o| o.result.is_ok() && o.allocations == Some(0)));

    let faulty = PluginLibrary::open("faulty", &dir.policy()).unwrap();
    let mut failing = faulty
        .instantiate(&vehicle_ron(), "(fault: Error)", "p")
        .unwrap();
    let (fault, host_allocations) = allocations_in(|| failing.step(&inputs[0]).err());
    assert_eq!(host_allocations, 0);
    assert!(matches!(fault, Some(StepFault::Error(_))), "{fault:?}");
}
