//! The public names of skyloop's signals, with their units: the column names of `skyloop
//! sim`'s `timeseries.csv`, the variable names an FMU law is bound by, and the variable
//! names of the 2S1 model exported as an FMU. One table, so that a name seen in a CSV is
//! the name an engineer gives a variable in Simulink or Modelica, and the two cannot drift.
//!
//! Every name ends in its unit (`_m`, `_rad`, `_m_s`, `_rad_s`, `_m_s2`, `_rad_s2`, `_a`,
//! `_n`, `_s`); [`unit_of`] reads it back. Stations are named `right-1` … `right-7`,
//! `left-1` … `left-7` (axle 1 at the front), dampers `right-1`, `right-7`, `left-1`,
//! `left-7` ([`crate::stations`]).

use crate::state::{HEAVE, PITCH, ROLL, WHEEL0};
use crate::stations::{
    station_axle, station_side, Side, DAMPER_NAMES, NUM_DAMPERS, NUM_DOF, NUM_STATIONS,
};

/// The law's time input and the time column, s.
pub const TIME: &str = "time_s";

/// The exported 2S1 FMU's parameter naming its built-in road scenario (`skyloop sim
/// --scenario`).
pub const SCENARIO_PARAMETER: &str = "scenario";

/// The exported 2S1 FMU's parameter for the speed of the bump and iso8608 roads, m/s
/// (`skyloop sim --speed`).
pub const SPEED_PARAMETER: &str = "speed_m_s";

/// The exported 2S1 FMU's parameter for the seed of the iso8608 road (`skyloop sim
/// --seed`).
pub const SEED_PARAMETER: &str = "seed";

/// The station names in station-index order: right 1–7, then left 1–7.
pub const STATION_NAMES: [&str; NUM_STATIONS] = [
    "right-1", "right-2", "right-3", "right-4", "right-5", "right-6", "right-7", "left-1",
    "left-2", "left-3", "left-4", "left-5", "left-6", "left-7",
];

/// The body accelerations from the equations of motion: heave m/s², pitch rad/s², roll
/// rad/s².
pub const BODY_ACCELERATION: [&str; 3] = ["heave_acc_m_s2", "pitch_acc_rad_s2", "roll_acc_rad_s2"];

/// The IMU's three channels (sensor channels 0–2 of a Measurement).
pub const IMU_CHANNELS: [&str; 3] = [
    "imu_heave_acc_m_s2",
    "imu_pitch_rate_rad_s",
    "imu_roll_rate_rad_s",
];

/// Name of generalised position `dof` (0 heave, 1 pitch, 2 roll, 3 + j the wheel of
/// station j): `heave_m`, `pitch_rad`, `roll_rad`, `wheel_heave_right-3_m`.
pub fn position(dof: usize) -> String {
    match dof {
        HEAVE => "heave_m".to_string(),
        PITCH => "pitch_rad".to_string(),
        ROLL => "roll_rad".to_string(),
        _ => format!("wheel_heave_{}_m", STATION_NAMES[dof - WHEEL0]),
    }
}

/// Name of the rate of generalised position `dof`: `heave_rate_m_s`, `pitch_rate_rad_s`,
/// `roll_rate_rad_s`, `wheel_heave_rate_right-3_m_s`.
pub fn rate(dof: usize) -> String {
    match dof {
        HEAVE => "heave_rate_m_s".to_string(),
        PITCH => "pitch_rate_rad_s".to_string(),
        ROLL => "roll_rate_rad_s".to_string(),
        _ => format!("wheel_heave_rate_{}_m_s", STATION_NAMES[dof - WHEEL0]),
    }
}

/// The 17 position names in state order.
pub fn positions() -> [String; NUM_DOF] {
    std::array::from_fn(position)
}

/// The 17 rate names in state order.
pub fn rates() -> [String; NUM_DOF] {
    std::array::from_fn(rate)
}

/// `commanded_current_right-1_a`: the current a law commands for damper `d`, A.
pub fn commanded_current(d: usize) -> String {
    format!("commanded_current_{}_a", DAMPER_NAMES[d])
}

/// `applied_current_right-1_a`: the current applied to damper `d` over a tick, A.
pub fn applied_current(d: usize) -> String {
    format!("applied_current_{}_a", DAMPER_NAMES[d])
}

/// `desired_force_right-1_n`: the damper force a law asks for, N (turned into a current
/// by the inverse Bingham model).
pub fn desired_force(d: usize) -> String {
    format!("desired_force_{}_n", DAMPER_NAMES[d])
}

/// `damper_force_right-1_n`: the force damper `d` exerts, N.
pub fn damper_force(d: usize) -> String {
    format!("damper_force_{}_n", DAMPER_NAMES[d])
}

/// `damper_velocity_right-1_m_s`: the relative velocity of damper `d` (extension
/// positive), m/s.
pub fn damper_velocity(d: usize) -> String {
    format!("damper_velocity_{}_m_s", DAMPER_NAMES[d])
}

/// `road_right-1_m`: the road height under the wheel of station `j`, m.
pub fn road_height(j: usize) -> String {
    format!("road_{}_m", STATION_NAMES[j])
}

/// `ground_force_right-1_n`: the wheel-to-ground force of station `j` (static preload
/// included, compression positive), N.
pub fn ground_force(j: usize) -> String {
    format!("ground_force_{}_n", STATION_NAMES[j])
}

/// `spring_deflection_right-1_m`: the deflection of the spring package of station `j`
/// (compression positive, static part included), m.
pub fn spring_deflection(j: usize) -> String {
    format!("spring_deflection_{}_m", STATION_NAMES[j])
}

/// Name of sensor channel `c` of a Measurement: the IMU's three ([`IMU_CHANNELS`]), then
/// `deflection_sensor_right-1_m` … for the 14 deflection sensors.
pub fn sensor(c: usize) -> String {
    match c {
        0..=2 => IMU_CHANNELS[c].to_string(),
        _ => format!("deflection_sensor_{}_m", STATION_NAMES[c - 3]),
    }
}

/// The four names `name(d)` gives, in damper order.
pub fn per_damper(name: fn(usize) -> String) -> [String; NUM_DAMPERS] {
    std::array::from_fn(name)
}

/// The unit a signal name ends in, as FMI's unit names write it (`m`, `rad`, `m/s`,
/// `rad/s`, `m/s2`, `rad/s2`, `A`, `N`, `s`); `None` for a name without one.
pub fn unit_of(name: &str) -> Option<&'static str> {
    // Longest suffixes first: `_m_s2` also ends in `_s2` and `_m_s` in `_s`.
    const SUFFIXES: [(&str, &str); 9] = [
        ("_rad_s2", "rad/s2"),
        ("_m_s2", "m/s2"),
        ("_rad_s", "rad/s"),
        ("_m_s", "m/s"),
        ("_rad", "rad"),
        ("_m", "m"),
        ("_a", "A"),
        ("_n", "N"),
        ("_s", "s"),
    ];
    SUFFIXES
        .iter()
        .find(|(suffix, _)| name.ends_with(suffix))
        .map(|&(_, unit)| unit)
}

/// A short description of the station `j`'s place: `right track, axle 3`.
pub fn station_description(j: usize) -> String {
    let side = match station_side(j) {
        Side::Right => "right",
        Side::Left => "left",
    };
    format!("{side} track, axle {}", station_axle(j) + 1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_follow_the_state_layout_and_end_in_their_units() {
        let p = positions();
        let r = rates();
        assert_eq!(p[0], "heave_m");
        assert_eq!(p[2], "roll_rad");
        assert_eq!(p[WHEEL0 + 2], "wheel_heave_right-3_m");
        assert_eq!(p[WHEEL0 + 7], "wheel_heave_left-1_m");
        assert_eq!(r[1], "pitch_rate_rad_s");
        assert_eq!(r[NUM_DOF - 1], "wheel_heave_rate_left-7_m_s");
        assert_eq!(commanded_current(3), "commanded_current_left-7_a");
        assert_eq!(sensor(0), "imu_heave_acc_m_s2");
        assert_eq!(sensor(3 + 13), "deflection_sensor_left-7_m");
        assert_eq!(unit_of("heave_acc_m_s2"), Some("m/s2"));
        assert_eq!(unit_of("pitch_acc_rad_s2"), Some("rad/s2"));
        assert_eq!(unit_of("pitch_rate_rad_s"), Some("rad/s"));
        assert_eq!(unit_of("wheel_heave_rate_left-7_m_s"), Some("m/s"));
        assert_eq!(unit_of("roll_rad"), Some("rad"));
        assert_eq!(unit_of("road_right-1_m"), Some("m"));
        assert_eq!(unit_of("commanded_current_right-1_a"), Some("A"));
        assert_eq!(unit_of("ground_force_left-2_n"), Some("N"));
        assert_eq!(unit_of(TIME), Some("s"));
        assert_eq!(unit_of(SCENARIO_PARAMETER), None);
        assert_eq!(unit_of(SPEED_PARAMETER), Some("m/s"));
        assert_eq!(unit_of(SEED_PARAMETER), None);
        assert_eq!(station_description(9), "left track, axle 3");
    }

    #[test]
    fn every_name_is_unique() {
        let mut all: Vec<String> = positions().into_iter().chain(rates()).collect();
        for name in [
            commanded_current,
            applied_current,
            desired_force,
            damper_force,
            damper_velocity,
        ] {
            all.extend(per_damper(name));
        }
        all.extend((0..NUM_STATIONS).map(road_height));
        all.extend((0..NUM_STATIONS).map(ground_force));
        all.extend((0..NUM_STATIONS).map(spring_deflection));
        all.extend((0..3 + NUM_STATIONS).map(sensor));
        all.extend(BODY_ACCELERATION.iter().map(|s| s.to_string()));
        all.push(TIME.to_string());
        all.extend([SCENARIO_PARAMETER, SPEED_PARAMETER, SEED_PARAMETER].map(String::from));
        let n = all.len();
        all.sort();
        all.dedup();
        assert_eq!(all.len(), n);
    }
}
