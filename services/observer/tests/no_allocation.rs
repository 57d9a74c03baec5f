//! The observer's steady-state body allocates nothing of its own: over real ports,
//! `ObserverLoop::serve_pending` makes exactly the one allocation iceoryx2 0.10 makes per
//! loaned sample (see skyloop-plant's test) per estimate it publishes.

use skyloop_observer::ObserverLoop;
use skyloop_runtime::alloc_count::{allocations_in, CountingAllocator};
use skyloop_runtime::clock::now_ns;
use skyloop_runtime::ports::{remove_instance_leftovers, Ipc};
use skyloop_shared_types::messages::{Estimate, EstimateStatus, Measurement, MessageHeader, Topic};
use skyloop_shared_types::VehicleState;

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

#[test]
fn observer_serves_measurements_with_only_the_iceoryx2_loans() {
    let instance = format!("obsalloc{}", std::process::id());
    {
        let ipc = Ipc::new(&instance, "test-observer").unwrap();
        let peer = Ipc::new(&instance, "test-peer").unwrap();
        let measurements = peer.sender::<Measurement>(Topic::Measurement).unwrap();
        let estimates = peer.receiver::<Estimate>(Topic::Estimate).unwrap();
        let mut lp = ObserverLoop::new(
            ipc.receiver(Topic::Measurement).unwrap(),
            ipc.sender(Topic::Estimate).unwrap(),
        );
        let mut total = 0;
        for k in 0..1100u64 {
            let mut state = VehicleState::AT_REST;
            state.velocity[0] = k as f64 * 1e-3;
            if k == 700 {
                state.velocity[1] = f64::NAN; // one bad measurement
            }
            let header = MessageHeader {
                tick: k,
                publish_ns: now_ns(),
                ..MessageHeader::default()
            };
            measurements
                .send(Measurement {
                    header,
                    state,
                    applied_current_a: [0.0; 4],
                })
                .unwrap();
            let (served, n) = allocations_in(|| lp.serve_pending());
            assert_eq!(served.unwrap(), 1);
            if k >= 100 {
                total += n; // after the warm-up that sets up the connections
            }
            let e = estimates
                .try_receive()
                .unwrap()
                .expect("an estimate per measurement");
            assert_eq!(e.header.tick, k);
            if k == 700 {
                assert_ne!(e.status.flags & EstimateStatus::BAD_INPUT, 0);
                assert_eq!(
                    e.state.velocity[0],
                    699.0 * 1e-3,
                    "the last good state is held"
                );
            } else {
                assert_eq!(e.state, state);
            }
        }
        assert_eq!(total, 1000, "one iceoryx2 loan per estimate, nothing else");
        assert_eq!(lp.bad_inputs, 1);
    }
    remove_instance_leftovers(&instance).unwrap();
}
