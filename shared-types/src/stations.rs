//! The station layout of the 2S1: 7 road-wheel stations per side, numbered from the front
//! axle (axle 1) to the rear axle (axle 7), and the four MR dampers at right-1, right-7,
//! left-1 and left-7 (Fig. 1 of the paper).
//!
//! Station index `j` runs over `0..14`: `0..7` are right axles 1–7, `7..14` left axles 1–7.
//! Every array indexed by station in the project uses this order; damper arrays use the
//! order of [`DAMPER_STATIONS`].

/// Road-wheel stations per side.
pub const NUM_AXLES: usize = 7;
/// Suspension stations (spring packages, road wheels) in all.
pub const NUM_STATIONS: usize = 2 * NUM_AXLES;
/// MR dampers.
pub const NUM_DAMPERS: usize = 4;
/// Degrees of freedom: heave, pitch, roll and one vertical per road wheel.
pub const NUM_DOF: usize = 3 + NUM_STATIONS;
/// Station index of each damper, in the order right-1, right-7, left-1, left-7.
pub const DAMPER_STATIONS: [usize; NUM_DAMPERS] = [0, 6, 7, 13];
/// Human-readable damper names, same order as [`DAMPER_STATIONS`].
pub const DAMPER_NAMES: [&str; NUM_DAMPERS] = ["right-1", "right-7", "left-1", "left-7"];

/// A track side.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Side {
    /// Right track, lateral coordinate `y = +d_r`.
    Right,
    /// Left track, lateral coordinate `y = −d_l`.
    Left,
}

/// The side a station is on.
pub const fn station_side(station: usize) -> Side {
    if station < NUM_AXLES {
        Side::Right
    } else {
        Side::Left
    }
}

/// The axle index `0..7` (axle 1 is index 0) of a station.
pub const fn station_axle(station: usize) -> usize {
    station % NUM_AXLES
}

/// The station index of `axle` (`0..7`) on `side`.
pub const fn station_index(side: Side, axle: usize) -> usize {
    match side {
        Side::Right => axle,
        Side::Left => NUM_AXLES + axle,
    }
}

/// The damper slot (`0..4`) at each station, if that station carries a damper.
pub const DAMPER_SLOT_AT_STATION: [Option<usize>; NUM_STATIONS] = {
    let mut table = [None; NUM_STATIONS];
    let mut slot = 0;
    while slot < NUM_DAMPERS {
        table[DAMPER_STATIONS[slot]] = Some(slot);
        slot += 1;
    }
    table
};

/// The damper slot (`0..4`) at a station, if that station carries a damper.
pub const fn damper_at_station(station: usize) -> Option<usize> {
    if station < NUM_STATIONS {
        DAMPER_SLOT_AT_STATION[station]
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn station_index_round_trips_side_and_axle() {
        for j in 0..NUM_STATIONS {
            assert_eq!(station_index(station_side(j), station_axle(j)), j);
        }
    }

    #[test]
    fn dampers_sit_on_first_and_seventh_axles() {
        for (slot, &j) in DAMPER_STATIONS.iter().enumerate() {
            assert!(station_axle(j) == 0 || station_axle(j) == NUM_AXLES - 1);
            assert_eq!(damper_at_station(j), Some(slot));
        }
        assert_eq!(damper_at_station(3), None);
    }
}
