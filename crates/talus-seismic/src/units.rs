//! Acceleration units of input records and their conversion to m/s².

use std::fmt;
use std::str::FromStr;

use crate::error::SeismicError;

/// Standard gravity used to convert records given in g [m/s²].
pub const G0: f64 = 9.80665;

/// The unit of an acceleration record as written in its file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Unit {
    /// Multiples of standard gravity (1 g = 9.80665 m/s²).
    G,
    /// Metres per second squared.
    MPerS2,
    /// Centimetres per second squared (1 gal).
    CmPerS2,
}

impl Unit {
    /// Factor that converts a value in this unit to m/s².
    pub fn to_si(self) -> f64 {
        match self {
            Unit::G => G0,
            Unit::MPerS2 => 1.0,
            Unit::CmPerS2 => 0.01,
        }
    }

    /// Short name, also accepted by [`Unit::from_str`].
    pub fn as_str(self) -> &'static str {
        match self {
            Unit::G => "g",
            Unit::MPerS2 => "m/s2",
            Unit::CmPerS2 => "cm/s2",
        }
    }
}

impl fmt::Display for Unit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for Unit {
    type Err = SeismicError;

    /// Accepts (case-insensitive) `g`; `m/s2`, `m/s^2`, `m/s²`, `m/s/s`, `mps2`;
    /// `cm/s2`, `cm/s^2`, `cm/s²`, `cm/s/s`, `cm/sec2`, `gal`.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let k: String = s
            .trim()
            .to_ascii_lowercase()
            .replace("sec", "s")
            .replace('²', "2")
            .replace('^', "")
            .chars()
            .filter(|c| !c.is_whitespace())
            .collect();
        match k.as_str() {
            "g" => Ok(Unit::G),
            "m/s2" | "m/s/s" | "mps2" | "m/ss" => Ok(Unit::MPerS2),
            "cm/s2" | "cm/s/s" | "cmps2" | "cm/ss" | "gal" | "gals" => Ok(Unit::CmPerS2),
            _ => Err(SeismicError::Invalid(format!(
                "unknown acceleration unit '{s}': expected g, m/s2 or cm/s2 (gal)"
            ))),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse_and_convert() {
        for (s, u) in [
            ("g", Unit::G),
            ("G", Unit::G),
            ("m/s2", Unit::MPerS2),
            ("m/s^2", Unit::MPerS2),
            ("m/s²", Unit::MPerS2),
            ("CM/S/S", Unit::CmPerS2),
            ("cm/sec2", Unit::CmPerS2),
            ("gal", Unit::CmPerS2),
        ] {
            assert_eq!(s.parse::<Unit>().unwrap(), u, "{s}");
        }
        assert!("furlong".parse::<Unit>().is_err());
        assert_eq!(Unit::G.to_si(), 9.80665);
        assert_eq!(Unit::CmPerS2.to_si(), 0.01);
        for u in [Unit::G, Unit::MPerS2, Unit::CmPerS2] {
            assert_eq!(u.as_str().parse::<Unit>().unwrap(), u);
        }
    }
}
