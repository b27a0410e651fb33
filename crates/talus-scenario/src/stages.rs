//! Stages of motion detected from the mean-speed and kinetic-energy curves.
//!
//! With v̄_p the peak mean speed and E_p the peak kinetic energy:
//! - initiation: from the start until v̄ first reaches 5 % of v̄_p (zero length when the mass
//!   moves off at once);
//! - acceleration: until v̄ first reaches 70 % of v̄_p;
//! - high speed: while v̄ ≥ 70 % of v̄_p (to the last time it is);
//! - deceleration: until the kinetic energy last exceeds `fraction` × E_p;
//! - deposition: from then to the end.
//!
//! The thresholds are conventions (the papers read stages off the same curves by eye);
//! they are reported with the stages.

use crate::observe::col;

/// Threshold of mean speed that marks the start of motion, relative to its peak.
pub const START: f64 = 0.05;
/// Threshold of mean speed that bounds the high-speed stage, relative to its peak.
pub const HIGH: f64 = 0.70;

#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Stage {
    pub name: String,
    pub start_s: f64,
    pub end_s: f64,
}

/// Time of the last row whose kinetic energy is at least `fraction` × its peak: the end of
/// motion [s].
pub fn motion_end(rows: &[[f64; 7]], fraction: f64) -> f64 {
    let peak = rows.iter().map(|r| r[col::KE]).fold(0.0, f64::max);
    rows.iter()
        .rev()
        .find(|r| r[col::KE] >= fraction * peak)
        .map_or(0.0, |r| r[col::T])
}

/// The five stages; empty when there is no motion.
pub fn detect(rows: &[[f64; 7]], fraction: f64) -> Vec<Stage> {
    let Some(last) = rows.last() else {
        return vec![];
    };
    let (ip, vp) = rows
        .iter()
        .enumerate()
        .map(|(k, r)| (k, r[col::MEAN_V]))
        .fold((0, 0.0), |a, b| if b.1 > a.1 { b } else { a });
    if vp <= 0.0 {
        return vec![];
    }
    let t = |k: usize| rows[k][col::T];
    let first = |th: f64| {
        rows.iter()
            .position(|r| r[col::MEAN_V] >= th * vp)
            .unwrap_or(ip)
    };
    let t0 = t(0);
    let t_start = t(first(START));
    let t_high = t(first(HIGH));
    let last_high = rows
        .iter()
        .rposition(|r| r[col::MEAN_V] >= HIGH * vp)
        .unwrap_or(ip);
    let t_dec = t(last_high);
    let t_dep = motion_end(rows, fraction).max(t_dec);
    let t_end = last[col::T];
    let mk = |n: &str, a: f64, b: f64| Stage {
        name: n.to_string(),
        start_s: a,
        end_s: b,
    };
    vec![
        mk("initiation", t0, t_start),
        mk("acceleration", t_start, t_high),
        mk("high_speed", t_high, t_dec),
        mk("deceleration", t_dec, t_dep),
        mk("deposition", t_dep, t_end),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stages_of_a_triangular_speed_pulse() {
        // v̄ rises linearly to 10 m/s at t = 10 s, falls to 0 at t = 20 s, then rests to 30 s;
        // E ∝ v̄². Expected: start at 0.5 s (5 %), high speed from 7 s to 13 s (70 %),
        // deceleration until E ≥ 1 % E_p, i.e. v̄ ≥ 1 m/s → t = 19 s.
        let rows: Vec<[f64; 7]> = (0..=300)
            .map(|k| {
                let t = k as f64 * 0.1;
                let v = if t <= 10.0 {
                    t
                } else if t <= 20.0 {
                    20.0 - t
                } else {
                    0.0
                };
                [t, v * v, v, v, 0.0, 0.0, 0.0]
            })
            .collect();
        let s = detect(&rows, 0.01);
        let names: Vec<&str> = s.iter().map(|x| x.name.as_str()).collect();
        assert_eq!(
            names,
            [
                "initiation",
                "acceleration",
                "high_speed",
                "deceleration",
                "deposition"
            ]
        );
        // Sampling at 0.1 s: boundaries within one sample.
        let near = |a: f64, b: f64| (a - b).abs() <= 0.1 + 1e-9;
        assert!(
            near(s[0].end_s, 0.5)
                && near(s[1].end_s, 7.0)
                && near(s[2].end_s, 13.0)
                && near(s[3].end_s, 19.0),
            "{s:?}"
        );
        assert_eq!(s[4].end_s, 30.0);
    }
}
