//! Determinism: the same configuration and scenario give bit-identical trajectories, and
//! the digest tells different runs apart.

use crate::common;

use skyloop_model::{simulate, LawKind};

#[test]
fn two_runs_give_identical_digests() {
    let model = common::reference_model();
    for name in ["bump", "iso8608"] {
        let scenario = common::scenario(name);
        let a = simulate(&model, &scenario, LawKind::SkyhookNonlinear);
        let b = simulate(&model, &scenario, LawKind::SkyhookNonlinear);
        assert_eq!(a.digest_hex, b.digest_hex, "{name}");
        assert_eq!(a.digest_hex.len(), 64);
        assert!(a.samples.iter().zip(&b.samples).all(|(x, y)| x == y));
    }
}

#[test]
fn digest_distinguishes_law_speed_and_seed() {
    let model = common::reference_model();
    let base = simulate(&model, &common::bump_at(12.0), LawKind::SkyhookNonlinear).digest_hex;
    let other_law = simulate(&model, &common::bump_at(12.0), LawKind::Passive).digest_hex;
    let other_speed =
        simulate(&model, &common::bump_at(13.0), LawKind::SkyhookNonlinear).digest_hex;
    assert_ne!(base, other_law);
    assert_ne!(base, other_speed);
    let mut road = common::scenario("iso8608");
    road.duration_s = 2.0;
    let seed1 = simulate(&model, &road, LawKind::Passive).digest_hex;
    if let skyloop_shared_types::config::RoadConfig::Iso8608(r) = &mut road.road {
        r.seed = 2;
    }
    let seed2 = simulate(&model, &road, LawKind::Passive).digest_hex;
    assert_ne!(seed1, seed2);
}
