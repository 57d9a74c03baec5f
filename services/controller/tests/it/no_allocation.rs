//! The controller's steady-state body allocates nothing of its own: over real ports,
//! `ControllerLoop::serve_pending` with the nonlinear skyhook plugin makes exactly the one
//! allocation iceoryx2 0.10 makes per loaned sample per command it publishes, and the
//! plugin itself (its own allocator, counted by the export macro) makes none. The paced
//! turn ([`serve_once`] with an input pacer: sleep to the window, poll, discard the stale
//! wake, serve) allocates nothing more. A keyframe's capture allocates nothing, and its
//! publication only iceoryx2's loan.

use crate::common;

use common::{config_for, limits, loader, PluginDir};
use skyloop_controller::swap_channels;
use skyloop_controller::{ControllerLoop, LawRunner};
use skyloop_model::{LawKind, LawParams, VehicleModel};
use skyloop_runtime::clock::now_ns;
use skyloop_runtime::pacing::{InputPacer, PollSettings};
use skyloop_runtime::ports::{remove_instance_leftovers, Ipc};
use skyloop_runtime::skeleton::serve_once;
use skyloop_runtime::stats::stats_feed;
use skyloop_shared_types::config::embedded;
use skyloop_shared_types::messages::{Command, Estimate, EstimateStatus, MessageHeader, Topic};
use skyloop_shared_types::VehicleState;
use skyloop_test_support::alloc_count::allocations_in;
use std::time::Duration;

#[test]
fn controller_serves_estimates_with_only_the_iceoryx2_loans() {
    serve(None);
}

#[test]
fn paced_turns_poll_and_serve_with_only_the_iceoryx2_loans() {
    // A 20 µs tick with a 1 s window: every estimate after the first is polled for.
    serve(InputPacer::new(PollSettings::from_us(0, 1_000_000), 20_000));
}

fn serve(mut paced: Option<InputPacer>) {
    let instance = format!(
        "ctlalloc{}{}",
        u8::from(paced.is_some()),
        std::process::id()
    );
    {
        let model = VehicleModel::new(&embedded::vehicle()).unwrap();
        let ipc = Ipc::new(&instance, "test-controller").unwrap();
        let peer = Ipc::new(&instance, "test-peer").unwrap();
        let estimates = peer.sender::<Estimate>(Topic::Estimate).unwrap();
        let commands = peer.receiver::<Command>(Topic::Command).unwrap();
        let dir = PluginDir::with(&["skyhook-nonlinear"]);
        let config = config_for(&dir.path);
        let law = loader(&config)
            .prepare("skyhook-nonlinear", "", "", 1, &[])
            .unwrap()
            .law;
        let library = std::sync::Arc::clone(law.as_plugin().unwrap().library());
        let (_manager, realtime) = swap_channels::open(2048);
        let runner = LawRunner::new(
            realtime,
            law,
            1.0,
            config.fallback,
            limits(&config),
            &config.swap,
        );
        let (feed, mut drain) = stats_feed(2048);
        let mut lp = ControllerLoop::new(
            ipc.receiver(Topic::Estimate).unwrap(),
            ipc.sender(Topic::Command).unwrap(),
            runner,
            None,
        )
        // The stats path is part of the loop body: its pushes must not allocate either.
        .with_stats_feed(feed);
        let plugin_allocations_before = library.allocations();
        let mut reference = LawKind::SkyhookNonlinear.instantiate(&LawParams::from_model(&model));
        let mut total = 0;
        for k in 0..1100u64 {
            let mut state = VehicleState::AT_REST;
            state.velocity[0] = 0.05 * ((k as f64) * 0.01).sin();
            let publish_ns = now_ns();
            let header = MessageHeader {
                tick: k,
                publish_ns,
                release_ns: if paced.is_some() {
                    publish_ns - 1_000
                } else {
                    0
                },
                ..MessageHeader::default()
            };
            estimates
                .send(Estimate {
                    header,
                    state,
                    variance: VehicleState::AT_REST,
                    nis: 0.0,
                    nis_dof: 0,
                    status: EstimateStatus {
                        flags: EstimateStatus::PASS_THROUGH,
                        rejected_channels: 0,
                    },
                    stamps: Default::default(),
                })
                .unwrap();
            let (served, n) = match paced.as_mut() {
                Some(_) => {
                    allocations_in(|| serve_once(&mut lp, &mut paced, Duration::from_secs(1)))
                }
                None => allocations_in(|| lp.serve_pending()),
            };
            assert_eq!(served.unwrap(), 1);
            if k >= 100 {
                total += n;
            }
            let c = commands
                .try_receive()
                .unwrap()
                .expect("a command per estimate");
            assert_eq!(c.header.tick, k);
            assert_eq!(c.law_name_str(), "skyhook-nonlinear");
            assert_eq!(
                c.current_a,
                reference.step(&state).current_a,
                "the law's own output"
            );
        }
        assert_eq!(total, 1000, "one iceoryx2 loan per command, nothing else");
        if let Some(p) = &paced {
            assert_eq!(
                p.windows(),
                (1099, 0),
                "every input after the first polled for"
            );
        }
        let mut laws = 0;
        let samples =
            drain.drain(|s| laws += usize::from(&s.law_name[..17] == b"skyhook-nonlinear"));
        assert_eq!(
            (samples, laws),
            (1100, 1100),
            "a stats sample per command, with its law"
        );
        assert_eq!(
            library.allocations(),
            plugin_allocations_before,
            "the plugin allocated in its step"
        );
    }
    remove_instance_leftovers(&instance).unwrap();
}

/// A keyframe allocates nothing of its own: [`keyframe::capture`] of a stateful plugin
/// law running with a stateless one warm makes no allocation, and publishing it through
/// the keyframe service (loan, zero, capture in place, send) makes only iceoryx2's one
/// allocation per loaned sample; the subscriber receives what was captured.
#[test]
fn a_keyframe_is_captured_and_published_with_only_the_iceoryx2_loan() {
    use skyloop_controller::keyframe;
    use skyloop_runtime::controller_keyframes::{
        ControllerKeyframePublisher, ControllerKeyframeSubscriber,
    };
    use skyloop_shared_types::messages::{ControllerKeyframe, LawStateStatus};

    let instance = format!("ctlkfalloc{}", std::process::id());
    {
        let ipc = Ipc::new(&instance, "test-controller").unwrap();
        let peer = Ipc::new(&instance, "test-recorder").unwrap();
        let publisher = ControllerKeyframePublisher::open(&ipc).unwrap();
        let subscriber = ControllerKeyframeSubscriber::open(&peer).unwrap();
        let dir = PluginDir::with(&["skyhook-nonlinear", "faulty"]);
        let config = config_for(&dir.path);
        let loader = loader(&config);
        let first = loader.prepare("skyhook-nonlinear", "", "", 1, &[]).unwrap();
        let (manager, realtime) = swap_channels::open(64);
        let mut runner = LawRunner::new(
            realtime,
            first.law,
            1.0,
            config.fallback,
            limits(&config),
            &config.swap,
        );
        let input =
            |k: u64| skyloop_law_abi::LawInput::new(k, k as f64 * 1e-3, &VehicleState::AT_REST);
        for k in 0..5 {
            runner.step(&input(k));
        }
        // The stateful law takes over; skyhook-nonlinear stays warm.
        let faulty = loader
            .prepare("faulty", "", "", 2, &[input(4)])
            .unwrap()
            .law;
        assert!(manager.offer(faulty).is_none());
        for k in 5..20 {
            runner.step(&input(k));
        }
        let mut kf = Box::new(ControllerKeyframe::EMPTY);
        let ((), n) = allocations_in(|| keyframe::capture(&mut runner, 19, &mut kf));
        assert_eq!(n, 0, "capture allocated");
        assert_eq!(kf.current.state_status, LawStateStatus::Saved);
        assert_eq!(kf.previous.state_status, LawStateStatus::Stateless);
        // The first loan of a publisher may set up what later ones reuse.
        publisher
            .publish_with(|k| keyframe::capture(&mut runner, 19, k))
            .unwrap();
        let mut received = Box::new(ControllerKeyframe::EMPTY);
        assert!(subscriber.try_receive_into(&mut received).unwrap());
        runner.step(&input(20));
        let (sent, n) =
            allocations_in(|| publisher.publish_with(|k| keyframe::capture(&mut runner, 20, k)));
        sent.unwrap();
        assert_eq!(n, 1, "one iceoryx2 loan, nothing else");
        assert!(subscriber.try_receive_into(&mut received).unwrap());
        assert_eq!(received.tick, 20);
        assert_eq!(received.current.generation, 2);
        // One shadow step, then the loop's ticks 5..=20.
        assert_eq!(received.current.state_bytes(), 17u64.to_le_bytes());
        assert_eq!(received.previous.spec.as_str(), Ok("skyhook-nonlinear"));
    }
    remove_instance_leftovers(&instance).unwrap();
}
