//! An upper bound on how far any ball has travelled from its reference position (where it
//! was at the last neighbour-list rebuild), kept from step to step without reading the
//! reference positions.
//!
//! The rebuild test needs the largest displacement |x − x_ref| over the balls. Measuring it
//! reads every reference position each cycle (24 bytes per ball, in a gather that is bound
//! by the bytes it moves). A drift moves no ball further than the fastest ball's |v| Δt, so
//! the bound B' = B + max|v| Δt (with a margin for rounding) holds until it reaches half the
//! skin; only then is the displacement measured exactly. The decision is the exact one
//! whenever it matters: where B + (wall travel) is within half the skin, so is the exact
//! displacement, so no rebuild is missed and none is added, and the run's bits are those of
//! measuring every cycle.
//!
//! Rounding: each step's computed displacement may exceed the true one, and the drift's
//! position update may move a ball by more than its |v| Δt, by a few units of the last place
//! of the position and of the step. [`Travel::after_drift`] adds 64 ε relative to the step
//! and 4 ε of the largest coordinate, well above the dozen ε the operations can lose.

/// The bound and what its next step needs.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Travel {
    /// An upper bound on the largest displacement from the reference positions (as the
    /// exact measure would compute it); infinite when unknown.
    pub bound: f64,
    /// The last step's increase of the bound, to predict the next.
    pub step: f64,
    /// The largest coordinate magnitude of the reference positions.
    pub reach: f64,
}

impl Default for Travel {
    /// Unknown: the next test measures exactly.
    fn default() -> Self {
        Travel {
            bound: f64::INFINITY,
            step: 0.0,
            reach: f64::INFINITY,
        }
    }
}

const EPS: f64 = f64::EPSILON;

impl Travel {
    /// Just rebuilt: every ball is at its reference position, the largest coordinate of
    /// which is `reach`.
    pub fn at_rebuild(reach: f64) -> Self {
        Travel {
            bound: 0.0,
            step: 0.0,
            reach,
        }
    }

    /// The displacement was measured exactly: the largest squared displacement is `d2`.
    pub fn measured(&mut self, d2: f64) {
        let d = d2.sqrt();
        self.bound = if d.is_nan() { f64::INFINITY } else { d };
    }

    /// The bound after a drift over `dt` whose largest squared velocity is `v2`. (A NaN or
    /// an infinity makes it infinite, so that the next test measures.)
    pub fn after_drift(&self, v2: f64, dt: f64) -> f64 {
        let s = v2.sqrt() * dt;
        let coord = self.reach + 2.0 * (self.bound + s);
        let b = (self.bound + s) * (1.0 + 64.0 * EPS) + 4.0 * EPS * coord;
        if b.is_nan() {
            f64::INFINITY
        } else {
            b
        }
    }

    /// Take the bound `b` of the drift just done.
    pub fn advance_to(&mut self, b: f64) {
        self.step = b - self.bound;
        self.bound = b;
    }

    /// A guess of the bound after the next drift (twice this step's increase), to ask for
    /// an exact measure in time: a wrong guess costs one pass, not a wrong decision.
    pub fn predicted(&self) -> f64 {
        self.bound + 2.0 * self.step
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A ball drifting at its speed along a diagonal, step by step, with the position
    /// updates and the exact measure in f64: the bound never falls below the measure, at
    /// large coordinates too (where rounding of the position dominates), and stays within
    /// 1e-9 of it relative to the travel.
    #[test]
    fn bound_covers_the_measured_displacement() {
        for origin in [0.0, 1.0, 3.7e3, 6.4e6] {
            for (v, dt) in [([0.3, -0.2, 0.1], 1e-5), ([1e-9, 5.0, -3.0], 7e-7)] {
                let r: [f64; 3] = [origin, -origin, 0.5 * origin];
                let reach = r.iter().fold(0.0f64, |m, c| m.max(c.abs()));
                let mut t = Travel::at_rebuild(reach);
                let mut x = r;
                let v2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
                for _ in 0..20_000 {
                    for k in 0..3 {
                        x[k] += v[k] * dt;
                    }
                    let d = [x[0] - r[0], x[1] - r[1], x[2] - r[2]];
                    let d2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
                    let b = t.after_drift(v2, dt);
                    t.advance_to(b);
                    assert!(
                        d2.sqrt() <= t.bound,
                        "origin {origin}: {} > {}",
                        d2.sqrt(),
                        t.bound
                    );
                }
                let travelled = 20_000.0 * v2.sqrt() * dt;
                let slack = (t.bound - travelled) / travelled;
                assert!(slack < 1e-9 + 1e-10 * reach / travelled, "slack {slack}");
            }
        }
    }

    #[test]
    fn non_finite_speeds_make_the_bound_unknown() {
        let t = Travel::at_rebuild(1.0);
        assert_eq!(t.after_drift(f64::INFINITY, 1e-5), f64::INFINITY);
        assert_eq!(t.after_drift(f64::NAN, 1e-5), f64::INFINITY);
        let mut m = t;
        m.measured(f64::NAN);
        assert_eq!(m.bound, f64::INFINITY);
        m.measured(4.0);
        assert_eq!(m.bound, 2.0);
        assert_eq!(Travel::default().bound, f64::INFINITY);
    }
}
