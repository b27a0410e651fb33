//! Acceleration records (one component, m/s²) and motions of up to three components.

use crate::error::{Result, SeismicError};
use crate::units::Unit;

/// One component of ground acceleration, uniformly sampled.
#[derive(Debug, Clone, PartialEq)]
pub struct Record {
    /// Sampling interval [s].
    pub dt: f64,
    /// Acceleration samples [m/s²]; sample `i` is at time `i * dt`.
    pub acc: Vec<f64>,
    /// Description taken from the file (event, station, component) or given.
    pub name: String,
    /// The unit the file was written in (the samples are already converted).
    pub unit_in: Unit,
}

impl Record {
    /// A record from samples already in m/s².
    pub fn new(name: impl Into<String>, dt: f64, acc: Vec<f64>, unit_in: Unit) -> Self {
        Self {
            dt,
            acc,
            name: name.into(),
            unit_in,
        }
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.acc.len()
    }

    /// Whether there are no samples.
    pub fn is_empty(&self) -> bool {
        self.acc.is_empty()
    }

    /// Time of the last sample [s].
    pub fn duration(&self) -> f64 {
        self.acc.len().saturating_sub(1) as f64 * self.dt
    }

    /// Peak absolute acceleration [m/s²].
    pub fn pga(&self) -> f64 {
        peak_abs(&self.acc)
    }

    /// Time of each sample [s].
    pub fn times(&self) -> Vec<f64> {
        (0..self.acc.len()).map(|i| i as f64 * self.dt).collect()
    }

    /// Checks that `dt` is positive and finite, that there are at least two
    /// samples and that every sample is finite.
    pub fn validate(&self) -> Result<()> {
        if !(self.dt.is_finite() && self.dt > 0.0) {
            return Err(SeismicError::Invalid(format!(
                "record '{}': time step {} s is not positive",
                self.name, self.dt
            )));
        }
        if self.acc.len() < 2 {
            return Err(SeismicError::Invalid(format!(
                "record '{}': {} samples, need at least 2",
                self.name,
                self.acc.len()
            )));
        }
        if let Some(i) = self.acc.iter().position(|a| !a.is_finite()) {
            return Err(SeismicError::Invalid(format!(
                "record '{}': sample {i} is not finite",
                self.name
            )));
        }
        Ok(())
    }
}

/// Largest absolute value (0 for an empty slice).
pub fn peak_abs(x: &[f64]) -> f64 {
    x.iter().fold(0.0_f64, |m, v| m.max(v.abs()))
}

/// Recorded direction of a component.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Component {
    /// East–west, positive towards east.
    Ew,
    /// North–south, positive towards north.
    Ns,
    /// Vertical, positive up.
    Ud,
}

impl Component {
    /// All three, in storage order.
    pub const ALL: [Component; 3] = [Component::Ew, Component::Ns, Component::Ud];

    /// Index in [`Motion::components`] (EW 0, NS 1, UD 2).
    pub fn index(self) -> usize {
        match self {
            Component::Ew => 0,
            Component::Ns => 1,
            Component::Ud => 2,
        }
    }

    /// Short label: `EW`, `NS` or `UD`.
    pub fn label(self) -> &'static str {
        match self {
            Component::Ew => "EW",
            Component::Ns => "NS",
            Component::Ud => "UD",
        }
    }
}

/// Ground motion of up to three recorded components; a missing one counts as zero.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Motion {
    /// Records indexed by [`Component::index`]: EW, NS, UD.
    pub components: [Option<Record>; 3],
}

impl Motion {
    /// A motion from up to three components.
    pub fn new(ew: Option<Record>, ns: Option<Record>, ud: Option<Record>) -> Self {
        Self {
            components: [ew, ns, ud],
        }
    }

    /// A motion with a single component.
    pub fn single(component: Component, record: Record) -> Self {
        let mut m = Self::default();
        m.components[component.index()] = Some(record);
        m
    }

    /// The record of one component, if present.
    pub fn get(&self, c: Component) -> Option<&Record> {
        self.components[c.index()].as_ref()
    }

    /// Present components with their direction.
    pub fn present(&self) -> impl Iterator<Item = (Component, &Record)> {
        Component::ALL
            .into_iter()
            .filter_map(|c| self.get(c).map(|r| (c, r)))
    }
}
