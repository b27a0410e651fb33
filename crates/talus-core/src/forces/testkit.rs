//! What the engine's unit tests share (force pass, contact detection).

use crate::contact::model::{Dashpot, DashpotCoefficients, Stiffness};
use glam::DVec3;

/// Both stiffness forms, with numbers of a stiff small-ball contact.
pub(crate) fn stiffnesses() -> [Stiffness; 2] {
    [
        Stiffness::Direct { kn: 2e6, ks: 7e5 },
        Stiffness::Deformability {
            emod: 1e8,
            kratio: 1.7,
        },
    ]
}

/// Every dashpot form: none, absolute coefficients, ratios with both PFC modes that clip.
pub(crate) fn dashpots() -> [Dashpot; 4] {
    [
        Dashpot::NONE,
        Dashpot {
            coefficients: DashpotCoefficients::Absolute {
                normal: 3.0,
                shear: 1.0,
            },
            normal_no_tension: false,
            shear_slip_limited: false,
        },
        Dashpot::pfc(0.3, 0.2, 3),
        Dashpot::pfc(0.7, 0.0, 1),
    ]
}

/// A small deterministic generator (64-bit LCG), so that random cases are the same on every
/// run.
pub(crate) struct Rng(pub u64);

impl Rng {
    /// Uniform in [0, 1).
    pub fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in [−1, 1).
    pub fn sym(&mut self) -> f64 {
        2.0 * self.next() - 1.0
    }
    /// Components uniform in [−1, 1).
    pub fn vec(&mut self) -> DVec3 {
        DVec3::new(self.sym(), self.sym(), self.sym())
    }
}
