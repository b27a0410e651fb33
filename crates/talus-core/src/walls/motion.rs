//! Prescribed wall motion: translational velocity (constant or a sampled history, linearly
//! interpolated) and a constant angular velocity about a point that moves with the wall.

use crate::math::{Dim, Vector};

#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
#[serde(bound = "")]
pub enum Velocity<D: Dim> {
    Constant(D::Vector),
    /// Samples (time [s], velocity [m/s]); linear in between, held constant outside.
    History {
        times: Vec<f64>,
        values: Vec<D::Vector>,
    },
}

impl<D: Dim> Velocity<D> {
    /// Velocity at time t [m/s].
    pub fn at(&self, t: f64) -> D::Vector {
        match self {
            Velocity::Constant(v) => *v,
            Velocity::History { times, values } => {
                if times.is_empty() {
                    return D::Vector::ZERO;
                }
                if t <= times[0] {
                    return values[0];
                }
                let last = times.len() - 1;
                if t >= times[last] {
                    return values[last];
                }
                let k = times.partition_point(|&x| x <= t) - 1;
                let (t0, t1) = (times[k], times[k + 1]);
                let w = (t - t0) / (t1 - t0);
                values[k] * (1.0 - w) + values[k + 1] * w
            }
        }
    }

    /// Displacement over [t0, t1] [m]: the exact integral of the piecewise-linear history.
    pub fn displacement(&self, t0: f64, t1: f64) -> D::Vector {
        match self {
            Velocity::Constant(v) => *v * (t1 - t0),
            Velocity::History { times, .. } => {
                // Integrate piece by piece with the trapezoid rule, exact for linear pieces.
                let mut acc = D::Vector::ZERO;
                let mut a = t0;
                let k0 = times.partition_point(|&x| x <= t0);
                for &tk in times.iter().skip(k0) {
                    if tk >= t1 {
                        break;
                    }
                    acc += (self.at(a) + self.at(tk)) * (0.5 * (tk - a));
                    a = tk;
                }
                acc + (self.at(a) + self.at(t1)) * (0.5 * (t1 - a))
            }
        }
    }
}

/// The motion prescribed to a wall.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
#[serde(bound = "")]
pub struct WallMotion<D: Dim> {
    pub velocity: Velocity<D>,
    /// Angular velocity [rad/s] about `center` (which translates with the wall).
    pub spin: D::Ang,
    /// Centre of rotation at t = 0 [m].
    pub center: D::Vector,
}

impl<D: Dim> Default for WallMotion<D> {
    fn default() -> Self {
        WallMotion {
            velocity: Velocity::Constant(D::Vector::ZERO),
            spin: D::Ang::ZERO,
            center: D::Vector::ZERO,
        }
    }
}

impl<D: Dim> WallMotion<D> {
    pub fn is_static(&self) -> bool {
        matches!(self.velocity, Velocity::Constant(v) if v == D::Vector::ZERO)
            && self.spin == D::Ang::ZERO
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::D2;
    use glam::DVec2;

    #[test]
    fn history_interpolates_and_integrates_exactly() {
        let v: Velocity<D2> = Velocity::History {
            times: vec![0.0, 1.0, 2.0],
            values: vec![DVec2::ZERO, DVec2::new(2.0, 0.0), DVec2::ZERO],
        };
        assert_eq!(v.at(0.5), DVec2::new(1.0, 0.0));
        // Triangle of height 2 over [0, 2]: area 2.
        let d = v.displacement(0.0, 2.0);
        assert!((d.x - 2.0).abs() < 1e-14);
        let d1 = v.displacement(0.25, 1.5);
        // ∫ from 0.25 to 1 of 2t = 1 - 0.0625; from 1 to 1.5 of 2(2-t) = 0.75
        assert!((d1.x - (0.9375 + 0.75)).abs() < 1e-14);
    }
}
