//! The observer's steady-state body allocates nothing of its own, with every estimator:
//! over real ports, `ObserverLoop::serve_pending` makes exactly the one allocation
//! iceoryx2 0.10 makes per loaned sample (see skyloop-plant's test) per estimate it
//! publishes — the EKF's prediction, covariance propagation, update and covariance checks
//! included — and per keyframe (every 100 ticks here), which is written in place into
//! its loaned sample. The measurements come from the real plant and sensors on the bump. The paced
//! turn ([`serve_once`] with an input pacer: sleep to the window, poll, discard the stale
//! wake, serve) allocates nothing more.

use skyloop_model::sensors::Sensors;
use skyloop_model::sim::measurement_at;
use skyloop_model::{Evaluation, Plant, Road, VehicleModel};
use skyloop_observer::keyframes::{KeyframeOutput, OBSERVER_KEYFRAMES};
use skyloop_observer::{Estimator, ObserverLoop};
use skyloop_runtime::clock::now_ns;
use skyloop_runtime::keyframes::{open_keyframe_publisher, open_keyframe_subscriber};
use skyloop_runtime::pacing::{InputPacer, PollSettings};
use skyloop_runtime::ports::{remove_instance_leftovers, Ipc};
use skyloop_runtime::skeleton::serve_once;
use skyloop_runtime::stats::stats_feed;
use skyloop_shared_types::config::{embedded, ObserverKind};
use skyloop_shared_types::messages::{
    Estimate, EstimateStatus, KeyframeEstimator, Measurement, ObserverKeyframe, Topic,
};
use skyloop_test_support::alloc_count::allocations_in;
use std::time::Duration;

/// A pacer of a 20 µs tick with a 1 s window: every input after the first is polled for.
fn pacer() -> Option<InputPacer> {
    InputPacer::new(PollSettings::from_us(0, 1_000_000), 20_000)
}

/// Keyframes here: every 100 ticks, so that the counted ticks hold ten.
const KEYFRAME_EVERY_TICKS: u64 = 100;

fn serve_with(kind: ObserverKind, mut paced: Option<InputPacer>) {
    let instance = format!(
        "obsalloc{}{}{}",
        kind.name(),
        u8::from(paced.is_some()),
        std::process::id()
    );
    {
        let model = VehicleModel::new(&embedded::vehicle()).unwrap();
        let sensor_config = embedded::sensors_or_file(None).unwrap();
        let mut config = embedded::observer_or_file(None).unwrap();
        config.kind = kind;
        let mut plant = Plant::new(
            model.clone(),
            Road::new(&embedded::scenario("bump").unwrap(), &model),
        );
        let mut sensors = Sensors::new(&sensor_config, &model).unwrap();
        let estimator = Estimator::new(&model, &sensor_config, &config).unwrap();

        let ipc = Ipc::new(&instance, "test-observer").unwrap();
        let peer = Ipc::new(&instance, "test-peer").unwrap();
        let measurements = peer.sender::<Measurement>(Topic::Measurement).unwrap();
        let estimates = peer.receiver::<Estimate>(Topic::Estimate).unwrap();
        let (feed, mut drain) = stats_feed(2048);
        let mut lp = ObserverLoop::new(
            ipc.receiver(Topic::Measurement).unwrap(),
            ipc.sender(Topic::Estimate).unwrap(),
            estimator,
        )
        // The stats path is part of the loop body: its pushes must not allocate either.
        .with_stats_feed(feed)
        .with_keyframes(KeyframeOutput::new(
            open_keyframe_publisher(&ipc, OBSERVER_KEYFRAMES).unwrap(),
            KEYFRAME_EVERY_TICKS,
        ));
        let keyframes =
            open_keyframe_subscriber::<ObserverKeyframe>(&peer, OBSERVER_KEYFRAMES).unwrap();
        let expected_kind = match kind {
            ObserverKind::Truth => KeyframeEstimator::PassThrough,
            ObserverKind::Ekf => KeyframeEstimator::Ekf,
            ObserverKind::Fixed => KeyframeEstimator::FixedGain,
        };
        let mut keyframe_ticks = Vec::new();
        let mut eval = Evaluation::default();
        let mut previous = *plant.applied();
        let mut total = 0;
        for k in 0..1100u64 {
            let mut m = measurement_at(&plant, Some(&mut sensors), &previous, &mut eval);
            if kind == ObserverKind::Truth && k == 700 {
                m.state.velocity[1] = f64::NAN; // one bad measurement
            }
            m.header.publish_ns = now_ns();
            if paced.is_some() {
                m.header.release_ns = m.header.publish_ns - 1_000;
            }
            measurements.send(m).unwrap();
            let (served, n) = match paced.as_mut() {
                Some(_) => {
                    allocations_in(|| serve_once(&mut lp, &mut paced, Duration::from_secs(1)))
                }
                None => allocations_in(|| lp.serve_pending()),
            };
            assert_eq!(served.unwrap(), 1);
            if k >= 100 {
                total += n; // after the warm-up that sets up the connections
            }
            let e = estimates
                .try_receive()
                .unwrap()
                .expect("an estimate per measurement");
            assert_eq!(e.header.tick, k);
            assert!(e.state.is_finite());
            if kind == ObserverKind::Truth && k == 700 {
                assert!(e.status.has(EstimateStatus::BAD_INPUT));
            }
            if let Some((tick, code)) = keyframes.take_with(|kf| (kf.tick, kf.kind)).unwrap() {
                assert_eq!((tick, code), (k, expected_kind.code()));
                keyframe_ticks.push(tick);
            }
            previous = *plant.applied();
            plant.advance(&mut eval);
        }
        assert_eq!(
            total,
            1000 + 10,
            "one iceoryx2 loan per estimate and per keyframe, nothing else"
        );
        let every_100: Vec<u64> = (0..1100).step_by(100).collect();
        assert_eq!(keyframe_ticks, every_100, "a keyframe at every 100th tick");
        let output = lp.keyframes().unwrap();
        assert_eq!((output.published, output.lost), (11, 0));
        assert_eq!(drain.drain(|_| {}), 1100, "a stats sample per estimate");
        if let Some(p) = &paced {
            assert_eq!(
                p.windows(),
                (1099, 0),
                "every input after the first polled for"
            );
        }
        let expected_bad = u64::from(kind == ObserverKind::Truth);
        assert_eq!(lp.bad_inputs, expected_bad);
    }
    remove_instance_leftovers(&instance).unwrap();
}

#[test]
fn pass_through_serves_with_only_the_iceoryx2_loans() {
    serve_with(ObserverKind::Truth, None);
}

#[test]
fn ekf_serves_with_only_the_iceoryx2_loans() {
    serve_with(ObserverKind::Ekf, None);
}

#[test]
fn fixed_gain_serves_with_only_the_iceoryx2_loans() {
    serve_with(ObserverKind::Fixed, None);
}

#[test]
fn paced_turns_poll_and_serve_with_only_the_iceoryx2_loans() {
    serve_with(ObserverKind::Truth, pacer());
    serve_with(ObserverKind::Ekf, pacer());
}
