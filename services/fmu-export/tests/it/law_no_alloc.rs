//! The law FMU's real-time path — set the inputs, doStep, read the outputs — allocates
//! nothing, for every built-in law and for multi-tick steps (skyloop imports a law FMU
//! onto its real-time thread). The counting allocator counts this thread only. The path
//! takes no lock and does no I/O or logging either: it is plain arithmetic on the slave's
//! arrays (`law_slave.rs`), which this count would also catch the moment it formatted a
//! message.

use skyloop_fmu_export::law_slave::LawSlave;
use skyloop_fmu_export::layout::{LawVar, LAW};
use skyloop_fmu_export::{CoSimulationSlave, FmiVersion};
use skyloop_model::LawKind;
use skyloop_shared_types::config::embedded;
use skyloop_test_support::alloc_count::allocations_in;

#[test]
fn set_step_get_allocates_nothing_for_every_law() {
    for kind in LawKind::ALL {
        for fmi in [FmiVersion::V2, FmiVersion::V3] {
            let mut s: Box<dyn CoSimulationSlave> =
                Box::new(LawSlave::new(fmi, kind, &embedded::vehicle()).unwrap());
            s.setup_experiment(0.0, None).unwrap();
            s.enter_initialization_mode().unwrap();
            s.exit_initialization_mode().unwrap();
            let inputs: [u32; 35] = std::array::from_fn(|i| i as u32 + 1);
            let outputs: [u32; 4] =
                std::array::from_fn(|d| LAW.value_reference(LawVar::Current, d));
            assert_eq!(inputs[34], LAW.value_reference(LawVar::TimeInput, 0));
            let mut values = [0.0; 35];
            let mut currents = [0.0; 4];
            let mut nonzero = 0;
            let ((), allocations) = allocations_in(|| {
                let mut t_ms = 0u64;
                for k in 0..2000u64 {
                    let t = t_ms as f64 * 1e-3;
                    for (i, v) in values.iter_mut().enumerate() {
                        *v = 0.02 * ((k as f64) * 0.013 * (i as f64 + 1.0)).sin();
                    }
                    values[34] = t;
                    s.set_real(&inputs, &values).unwrap();
                    let n = 1 + k % 3; // 1, 2 and 3 ms steps
                    s.do_step(t, n as f64 * 1e-3).unwrap();
                    t_ms += n;
                    s.get_real(&outputs, &mut currents).unwrap();
                    if currents.iter().any(|&c| c != 0.0) {
                        nonzero += 1;
                    }
                }
            });
            assert_eq!(allocations, 0, "{kind} ({fmi})");
            if kind != LawKind::Passive {
                assert!(nonzero > 0, "{kind}: the law did work");
            }
        }
    }
}

/// The count would see an allocation there: the test is not vacuous.
#[test]
fn the_counter_counts() {
    let (_, n) = allocations_in(|| std::hint::black_box(vec![1u8; 16]));
    assert_eq!(n, 1);
}
