//! Newmark rigid-block sliding analysis (downslope only, both polarities).
//!
//! The record `a(t)` is the ground acceleration driving the block downslope
//! (positive = downslope). While the block slides, its relative acceleration is
//! `a(t) − a_c`; sliding starts when `a` exceeds `a_c` and continues through
//! `a < a_c` until the relative velocity returns to zero; it never slides back.
//!
//! Integration is exact for the piecewise-linear interpolation of the samples:
//! within a step the relative acceleration is linear, so velocity is quadratic
//! and displacement cubic; the start and stop instants inside a step are found
//! in closed form. The only error is that of representing the record by its
//! linear interpolant.
//!
//! When the block is still sliding at the end of the record, the ground is taken
//! to be at rest afterwards (`a = 0`), so the block decelerates at `a_c` and
//! slides a further `v² / (2 a_c)`; that tail is included in the total.

use crate::error::{Result, SeismicError};
use crate::units::G0;

/// A block on an infinite slope, for the factor of safety and yield acceleration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlidingBlock {
    /// Slope (thrust) angle δ [degrees], in (0, 90).
    pub slope_deg: f64,
    /// Friction coefficient μ = tan φ [-].
    pub friction: f64,
    /// Cohesion c on the sliding surface [Pa].
    pub cohesion_pa: f64,
    /// Sliding-surface area A [m²] (needed when cohesion is non-zero).
    pub area_m2: f64,
    /// Block mass m [kg] (needed when cohesion is non-zero).
    pub mass_kg: f64,
}

impl SlidingBlock {
    /// A frictional block without cohesion.
    pub fn frictional(slope_deg: f64, friction: f64) -> Self {
        Self {
            slope_deg,
            friction,
            cohesion_pa: 0.0,
            area_m2: 0.0,
            mass_kg: 1.0,
        }
    }

    /// Static factor of safety `FS = (μ m g cos δ + c A) / (m g sin δ)` [-].
    pub fn factor_of_safety(&self) -> Result<f64> {
        let d = self.slope_deg;
        if !(d.is_finite() && d > 0.0 && d < 90.0) {
            return Err(SeismicError::Invalid(format!(
                "slope angle {d} deg must lie strictly between 0 and 90"
            )));
        }
        if !(self.friction.is_finite() && self.friction >= 0.0) {
            return Err(SeismicError::Invalid(format!(
                "friction {} must be >= 0",
                self.friction
            )));
        }
        let coh = if self.cohesion_pa == 0.0 {
            0.0
        } else {
            if !(self.cohesion_pa > 0.0 && self.area_m2 > 0.0 && self.mass_kg > 0.0) {
                return Err(SeismicError::Invalid(
                    "with cohesion, the cohesion, area and mass must all be positive".into(),
                ));
            }
            self.cohesion_pa * self.area_m2
        };
        let (s, c) = d.to_radians().sin_cos();
        let w = self.mass_kg.max(f64::MIN_POSITIVE) * G0;
        Ok((self.friction * w * c + coh) / (w * s))
    }

    /// Yield acceleration `a_c = (FS − 1) g sin δ` [m/s²].
    pub fn yield_acceleration(&self) -> Result<f64> {
        Ok(yield_acceleration(self.factor_of_safety()?, self.slope_deg))
    }
}

/// Yield acceleration `a_c = (FS − 1) g sin δ` [m/s²] from a factor of safety
/// and the slope (thrust) angle [degrees].
pub fn yield_acceleration(fs: f64, slope_deg: f64) -> f64 {
    (fs - 1.0) * G0 * slope_deg.to_radians().sin()
}

/// One polarity's sliding history.
#[derive(Debug, Clone, PartialEq)]
pub struct NewmarkRun {
    /// Relative (sliding) velocity at each sample [m/s], never negative.
    pub velocity: Vec<f64>,
    /// Cumulative sliding displacement at each sample [m].
    pub displacement: Vec<f64>,
    /// Total displacement [m], including the tail after the record.
    pub total: f64,
    /// Displacement after the end of the record [m] (0 unless still sliding).
    pub tail: f64,
    /// Peak relative velocity [m/s].
    pub max_velocity: f64,
    /// Time sliding first started [s], if it did.
    pub first_slip: Option<f64>,
    /// Total time spent sliding within the record [s].
    pub sliding_time: f64,
}

/// Both polarities of a Newmark analysis.
#[derive(Debug, Clone, PartialEq)]
pub struct NewmarkResult {
    /// Yield acceleration used [m/s²].
    pub yield_acceleration: f64,
    /// Interval [s].
    pub dt: f64,
    /// The record as given (positive = downslope).
    pub positive: NewmarkRun,
    /// The record reversed (`−a`).
    pub negative: NewmarkRun,
}

/// Runs both polarities of `acc` [m/s²] (interval `dt` [s]) against `a_c` [m/s²].
pub fn newmark(acc: &[f64], dt: f64, a_c: f64) -> Result<NewmarkResult> {
    if !(dt.is_finite() && dt > 0.0) {
        return Err(SeismicError::Invalid(format!(
            "time step {dt} s is not positive"
        )));
    }
    if !(a_c.is_finite() && a_c > 0.0) {
        return Err(SeismicError::Invalid(format!(
            "yield acceleration {a_c} m/s2 is not positive (FS <= 1): the block slides without shaking"
        )));
    }
    if acc.len() < 2 {
        return Err(SeismicError::Invalid(
            "record needs at least 2 samples".into(),
        ));
    }
    if acc.iter().any(|a| !a.is_finite()) {
        return Err(SeismicError::Invalid(
            "record has non-finite samples".into(),
        ));
    }
    let neg: Vec<f64> = acc.iter().map(|a| -a).collect();
    Ok(NewmarkResult {
        yield_acceleration: a_c,
        dt,
        positive: sliding_history(acc, dt, a_c),
        negative: sliding_history(&neg, dt, a_c),
    })
}

/// Block state during integration.
#[derive(Debug, Clone, Copy, Default)]
struct State {
    sliding: bool,
    v: f64,
    d: f64,
    slide_time: f64,
}

/// Downslope-only sliding history of one polarity.
pub fn sliding_history(acc: &[f64], dt: f64, a_c: f64) -> NewmarkRun {
    let n = acc.len();
    let mut st = State::default();
    let mut first_slip = None;
    let mut velocity = Vec::with_capacity(n);
    let mut displacement = Vec::with_capacity(n);
    velocity.push(0.0);
    displacement.push(0.0);
    let mut vmax = 0.0_f64;
    for i in 1..n {
        let was = st.sliding;
        let start = advance(&mut st, acc[i - 1] - a_c, acc[i] - a_c, dt);
        if first_slip.is_none() {
            if let Some(t) = start {
                first_slip = Some((i - 1) as f64 * dt + t);
            } else if was {
                first_slip = Some((i - 1) as f64 * dt);
            }
        }
        vmax = vmax.max(st.v);
        velocity.push(st.v);
        displacement.push(st.d);
    }
    let tail = if st.sliding {
        st.v * st.v / (2.0 * a_c)
    } else {
        0.0
    };
    NewmarkRun {
        total: st.d + tail,
        tail,
        velocity,
        displacement,
        max_velocity: vmax,
        first_slip,
        sliding_time: st.slide_time,
    }
}

/// Advances one step of length `h` with relative acceleration going linearly
/// from `r0` to `r1`. Returns the offset of the first start of sliding in the step.
fn advance(st: &mut State, r0: f64, r1: f64, h: f64) -> Option<f64> {
    let s = (r1 - r0) / h;
    let mut t = 0.0;
    let mut first_start = None;
    // Each pass handles one start or stop event; a linear r gives at most a few.
    for _ in 0..8 {
        let rem = h - t;
        if rem <= 0.0 {
            break;
        }
        let r = r0 + s * t;
        if !st.sliding {
            let start = if r > 0.0 {
                Some(t)
            } else if s > 0.0 {
                let t_on = -r0 / s;
                (t_on >= t && t_on < h).then_some(t_on)
            } else {
                None
            };
            match start {
                Some(ts) => {
                    t = ts;
                    st.sliding = true;
                    st.v = 0.0;
                    first_start.get_or_insert(ts);
                    continue;
                }
                None => break,
            }
        }
        if st.v <= 0.0 && (r < 0.0 || (r == 0.0 && s <= 0.0)) {
            st.sliding = false;
            st.v = 0.0;
            continue;
        }
        let rem = h - t;
        match first_stop(st.v, r, s, rem) {
            Some(tau) => {
                st.d += st.v * tau + r * tau * tau / 2.0 + s * tau * tau * tau / 6.0;
                st.v = 0.0;
                st.sliding = false;
                st.slide_time += tau;
                t += tau;
            }
            None => {
                st.d += st.v * rem + r * rem * rem / 2.0 + s * rem * rem * rem / 6.0;
                st.v = (st.v + r * rem + s * rem * rem / 2.0).max(0.0);
                st.slide_time += rem;
                break;
            }
        }
    }
    first_start
}

/// First `τ` in (0, `rem`] where `v + r τ + s τ²/2` falls to zero (decreasing).
fn first_stop(v: f64, r: f64, s: f64, rem: f64) -> Option<f64> {
    let falling = |tau: f64| r + s * tau < 0.0 || (r + s * tau == 0.0 && s < 0.0);
    let mut roots: Vec<f64> = Vec::with_capacity(2);
    if s == 0.0 {
        if r != 0.0 {
            roots.push(-v / r);
        }
    } else {
        let a = 0.5 * s;
        let disc = r * r - 4.0 * a * v;
        if disc >= 0.0 {
            let sq = disc.sqrt();
            let q = -0.5 * (r + if r >= 0.0 { sq } else { -sq });
            if q != 0.0 {
                roots.push(q / a);
                roots.push(v / q);
            } else {
                roots.push(0.0);
            }
        }
    }
    roots
        .into_iter()
        .filter(|&tau| tau > 0.0 && tau <= rem && falling(tau))
        .min_by(f64::total_cmp)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn factor_of_safety_formula() {
        // Frictional: FS = μ / tan δ, exact to round-off.
        let b = SlidingBlock::frictional(30.0, 0.7);
        let fs = b.factor_of_safety().unwrap();
        assert!((fs - 0.7 / 30f64.to_radians().tan()).abs() < 1e-12);
        let ac = b.yield_acceleration().unwrap();
        assert!((ac - (fs - 1.0) * G0 * 0.5).abs() < 1e-12);
        // With cohesion: c A / (m g sin δ) adds to FS.
        let c = SlidingBlock {
            cohesion_pa: 1000.0,
            area_m2: 2.0,
            mass_kg: 500.0,
            ..b
        };
        let extra = 2000.0 / (500.0 * G0 * 0.5);
        assert!((c.factor_of_safety().unwrap() - fs - extra).abs() < 1e-12);
        assert!(SlidingBlock::frictional(0.0, 0.5)
            .factor_of_safety()
            .is_err());
        assert!(SlidingBlock {
            cohesion_pa: 10.0,
            mass_kg: 0.0,
            ..b
        }
        .factor_of_safety()
        .is_err());
    }

    #[test]
    fn constant_excess_is_exact() {
        // a − a_c = 1 m/s² on [0, 1] s exactly (samples linear): v = t, d = t²/2,
        // then the ramp at the end is integrated exactly too.
        let acc = vec![2.0; 11];
        let r = sliding_history(&acc, 0.1, 1.0);
        assert!((r.displacement[10] - 0.5).abs() < 1e-12);
        assert!((r.velocity[10] - 1.0).abs() < 1e-12);
        // Ground at rest afterwards: tail v²/(2 a_c) = 0.5 m.
        assert!((r.tail - 0.5).abs() < 1e-12 && (r.total - 1.0).abs() < 1e-12);
    }

    #[test]
    fn no_slip_below_yield_and_errors() {
        let acc: Vec<f64> = (0..1000).map(|i| 0.9 * (i as f64 * 0.05).sin()).collect();
        let r = newmark(&acc, 0.01, 1.0).unwrap();
        assert_eq!(r.positive.total, 0.0);
        assert_eq!(r.negative.total, 0.0);
        assert!(r.positive.first_slip.is_none());
        assert!(newmark(&acc, 0.01, 0.0).is_err());
        assert!(newmark(&acc, 0.0, 1.0).is_err());
    }

    #[test]
    fn stop_inside_a_step_is_found() {
        // r = a − a_c rises 0→1 over the first second, falls to −1 over the second
        // and stays there: d = 1/6 + 2/3 + 1/8 m, exact in closed form.
        let dt = 1.0;
        let a_c = 1.0;
        let acc = vec![1.0, 2.0, 0.0, 0.0, 0.0];
        // In the second step v = 0.5 + τ − τ² stays positive (its root (1+√3)/2 > 1);
        // in the third r = −1, so v = 0.5 − τ stops at t = 2.5 s.
        let r = sliding_history(&acc, dt, a_c);
        let stop = 2.5;
        let d_expected = 1.0 / 6.0 + (0.5 + 0.5 - 1.0 / 3.0) + 0.5 * 0.5 / 2.0;
        assert!(
            (r.total - d_expected).abs() < 1e-12,
            "{} vs {d_expected}",
            r.total
        );
        assert!((r.sliding_time - stop).abs() < 1e-12);
        assert!(r.velocity.iter().all(|v| *v >= 0.0));
    }
}
