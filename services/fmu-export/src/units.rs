//! The SI units the FMUs' variables carry, as FMI writes them in `<UnitDefinitions>`: a
//! unit name (the one [`skyloop_shared_types::signal_names::unit_of`] reads off a signal
//! name) and its exponents of the SI base units. Every unit a variable uses must be
//! defined here; the variable table's tests hold that.

/// Exponents of the SI base units (and the radian, which FMI lists as a base unit) of one
/// unit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BaseUnit {
    /// kg exponent.
    pub kg: i32,
    /// m exponent.
    pub m: i32,
    /// s exponent.
    pub s: i32,
    /// A exponent.
    pub a: i32,
    /// rad exponent.
    pub rad: i32,
}

impl BaseUnit {
    const NONE: Self = Self {
        kg: 0,
        m: 0,
        s: 0,
        a: 0,
        rad: 0,
    };

    /// The non-zero exponents as FMI's `<BaseUnit>` attributes, in the schema's order
    /// (kg, m, s, A, …, rad).
    pub fn attributes(&self) -> Vec<(&'static str, i32)> {
        [
            ("kg", self.kg),
            ("m", self.m),
            ("s", self.s),
            ("A", self.a),
            ("rad", self.rad),
        ]
        .into_iter()
        .filter(|&(_, e)| e != 0)
        .collect()
    }
}

/// Every unit the FMUs use, by FMI name.
pub const UNITS: [(&str, BaseUnit); 9] = [
    (
        "m",
        BaseUnit {
            m: 1,
            ..BaseUnit::NONE
        },
    ),
    (
        "m/s",
        BaseUnit {
            m: 1,
            s: -1,
            ..BaseUnit::NONE
        },
    ),
    (
        "m/s2",
        BaseUnit {
            m: 1,
            s: -2,
            ..BaseUnit::NONE
        },
    ),
    (
        "rad",
        BaseUnit {
            rad: 1,
            ..BaseUnit::NONE
        },
    ),
    (
        "rad/s",
        BaseUnit {
            rad: 1,
            s: -1,
            ..BaseUnit::NONE
        },
    ),
    (
        "rad/s2",
        BaseUnit {
            rad: 1,
            s: -2,
            ..BaseUnit::NONE
        },
    ),
    (
        "A",
        BaseUnit {
            a: 1,
            ..BaseUnit::NONE
        },
    ),
    (
        "N",
        BaseUnit {
            kg: 1,
            m: 1,
            s: -2,
            ..BaseUnit::NONE
        },
    ),
    (
        "s",
        BaseUnit {
            s: 1,
            ..BaseUnit::NONE
        },
    ),
];

/// The base-unit exponents of unit `name`, or `None` for a unit not defined here.
pub fn base_unit(name: &str) -> Option<BaseUnit> {
    UNITS.iter().find(|(n, _)| *n == name).map(|&(_, b)| b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn newton_is_kg_m_per_s2() {
        assert_eq!(
            base_unit("N").unwrap().attributes(),
            vec![("kg", 1), ("m", 1), ("s", -2)]
        );
        assert_eq!(base_unit("furlong"), None);
    }
}
