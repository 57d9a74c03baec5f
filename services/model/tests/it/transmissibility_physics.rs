//! Transmissibility (Eq. 29) behaves as the physics says: at low frequency one axle of
//! seven lifts the body by a seventh of its input (−16.9 dB), and near the body resonance
//! the skyhook law cuts the passive peak.

use crate::common;

use skyloop_model::sweep::{transmissibility_point, Response, SineExcitation};
use skyloop_model::LawKind;
use skyloop_shared_types::config::{RoadConfig, SineCase, SineRoad};

fn sine() -> SineRoad {
    match common::scenario("sine").road {
        RoadConfig::Sine(s) => s,
        _ => unreachable!(),
    }
}

#[test]
fn one_axle_of_seven_gives_a_seventh_at_low_frequency() {
    let s = sine();
    let p = transmissibility_point(
        &common::reference_model(),
        LawKind::Passive,
        &SineExcitation::of(&s, SineCase::MiddleAxle, 0.25),
        &s.sweep,
        Response::BODY,
    );
    let expected = 20.0 * (1.0f64 / 7.0).log10();
    assert!(
        (p.db[0] - expected).abs() < 0.6,
        "T_z {} vs {expected}",
        p.db[0]
    );
    // A symmetric middle axle neither pitches nor rolls the body.
    assert!(p.db[1] < -100.0 && p.db[2] < -100.0, "{:?}", p.db);
}

#[test]
fn skyhook_cuts_the_heave_resonance() {
    let s = sine();
    let model = common::reference_model();
    let at = |law| {
        transmissibility_point(
            &model,
            law,
            &SineExcitation::of(&s, SineCase::MiddleAxle, 1.45),
            &s.sweep,
            Response::BODY,
        )
    };
    let passive = at(LawKind::Passive);
    let nonlinear = at(LawKind::SkyhookNonlinear);
    assert!(passive.converged && nonlinear.converged);
    assert!(
        nonlinear.db[0] < passive.db[0] - 3.0,
        "passive {} dB, nonlinear {} dB",
        passive.db[0],
        nonlinear.db[0]
    );
}
