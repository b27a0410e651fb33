//! Zero-phase Butterworth filtering: analog prototype, bilinear transform with
//! prewarping into second-order sections, forward–backward application.
//!
//! A band-pass is a high-pass at the low corner cascaded with a low-pass at the
//! high corner, each of the given order. Applied forward and backward, the
//! response is real and equal to the squared magnitude of one pass:
//! `|H(f)|² = 1 / (1 + (tan(π f dt) / tan(π fc dt))^(2n))` for a low-pass
//! (the exponent sign flips for a high-pass), which tends to the analog
//! `1 / (1 + (f/fc)^(2n))` for `f ≪ 1/dt`.

use std::f64::consts::PI;
use std::fmt;

use crate::error::{Result, SeismicError};
use crate::record::peak_abs;

/// Highest Butterworth order accepted (per pass, per band edge).
pub const MAX_ORDER: usize = 12;

/// Which frequencies pass.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Band {
    /// Pass below `fc` [Hz].
    LowPass {
        /// Corner frequency [Hz].
        fc: f64,
    },
    /// Pass above `fc` [Hz].
    HighPass {
        /// Corner frequency [Hz].
        fc: f64,
    },
    /// Pass between `low` and `high` [Hz].
    BandPass {
        /// Low corner [Hz].
        low: f64,
        /// High corner [Hz].
        high: f64,
    },
}

/// A Butterworth filter specification.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Butterworth {
    /// Pass band.
    pub band: Band,
    /// Order of each edge (poles per pass).
    pub order: usize,
}

/// One second-order section `(b0 + b1 z⁻¹ + b2 z⁻²) / (1 + a1 z⁻¹ + a2 z⁻²)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sos {
    /// Numerator `[b0, b1, b2]`.
    pub b: [f64; 3],
    /// Denominator `[1, a1, a2]`.
    pub a: [f64; 3],
}

impl Sos {
    /// Gain at zero frequency, `B(1) / A(1)`.
    fn dc_gain(&self) -> f64 {
        let den = self.a.iter().sum::<f64>();
        if den.abs() < 1e-300 {
            0.0
        } else {
            self.b.iter().sum::<f64>() / den
        }
    }
}

/// Analog section `(b2 s² + b1 s + b0) / (a2 s² + a1 s + a0)`; a first-order
/// section has `b2 = a2 = 0`.
struct Analog {
    b: [f64; 3],
    a: [f64; 3],
}

/// How the ends of a record are extended for forward–backward filtering.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Padding {
    /// Zeros added at both ends and kept in the output, which grows by
    /// `2 × pad` samples (the record then starts `pad × dt` later). With the
    /// pads kept, a high-passed record's velocity and displacement return to
    /// about zero at the end (Boore & Bommer 2005): the choice for wall motion.
    #[default]
    ZeroKeep,
    /// Odd reflection about the end samples (`2 x[0] − x[k]`), with steady-state
    /// starts, removed after filtering: the output keeps the input length, but
    /// a high-pass can leave velocity and displacement offsets at the ends.
    Reflect,
}

/// What filtering did to one component.
#[derive(Debug, Clone, PartialEq)]
pub struct FilterReport {
    /// Component or axis label.
    pub label: String,
    /// The filter applied.
    pub spec: Butterworth,
    /// Number of second-order sections per pass.
    pub sections: usize,
    /// Padding used.
    pub padding: Padding,
    /// Samples of padding at each end.
    pub pad: usize,
    /// Peak acceleration before / after [m/s²].
    pub pga: (f64, f64),
}

impl fmt::Display for FilterReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let band = match self.spec.band {
            Band::LowPass { fc } => format!("low-pass {fc} Hz"),
            Band::HighPass { fc } => format!("high-pass {fc} Hz"),
            Band::BandPass { low, high } => format!("band-pass {low}-{high} Hz"),
        };
        write!(
            f,
            "filter {}: zero-phase Butterworth order {} {band} ({} sections, {} samples {} at each end); PGA {:.4} -> {:.4} m/s2",
            self.label,
            self.spec.order,
            self.sections,
            self.pad,
            match self.padding {
                Padding::ZeroKeep => "of zeros kept",
                Padding::Reflect => "of odd reflection removed",
            },
            self.pga.0,
            self.pga.1
        )
    }
}

impl Butterworth {
    /// Designs the digital sections for sampling interval `dt` [s].
    pub fn design(&self, dt: f64) -> Result<Vec<Sos>> {
        if self.order == 0 || self.order > MAX_ORDER {
            return Err(SeismicError::Invalid(format!(
                "Butterworth order {} is outside 1..={MAX_ORDER}",
                self.order
            )));
        }
        let nyq = 0.5 / dt;
        let check = |f: f64| {
            if f.is_finite() && f > 0.0 && f < nyq {
                Ok(())
            } else {
                Err(SeismicError::Invalid(format!(
                    "corner frequency {f} Hz must lie between 0 and the Nyquist frequency {nyq} Hz"
                )))
            }
        };
        let mut out = Vec::new();
        match self.band {
            Band::LowPass { fc } => {
                check(fc)?;
                out.extend(edge(self.order, fc, dt, false));
            }
            Band::HighPass { fc } => {
                check(fc)?;
                out.extend(edge(self.order, fc, dt, true));
            }
            Band::BandPass { low, high } => {
                check(low)?;
                check(high)?;
                if low >= high {
                    return Err(SeismicError::Invalid(format!(
                        "band-pass low corner {low} Hz must be below the high corner {high} Hz"
                    )));
                }
                out.extend(edge(self.order, low, dt, true));
                out.extend(edge(self.order, high, dt, false));
            }
        }
        Ok(out)
    }

    /// Lowest corner [Hz]: sets the padding length.
    fn lowest_corner(&self) -> f64 {
        match self.band {
            Band::LowPass { fc } | Band::HighPass { fc } => fc,
            Band::BandPass { low, .. } => low,
        }
    }
}

/// Sections of one Butterworth edge (low- or high-pass) of order `n` at `fc`.
fn edge(n: usize, fc: f64, dt: f64, high: bool) -> Vec<Sos> {
    let k = 2.0 / dt;
    let wc = k * (PI * fc * dt).tan(); // prewarped analog corner [rad/s]
    let mut sections = Vec::new();
    for i in 0..n / 2 {
        // Left-half-plane pole pair of the normalised prototype.
        let theta = PI / 2.0 + PI * (2 * i + 1) as f64 / (2 * n) as f64;
        let two_zeta = -2.0 * theta.cos();
        let a = [wc * wc, two_zeta * wc, 1.0];
        let b = if high {
            [0.0, 0.0, 1.0]
        } else {
            [wc * wc, 0.0, 0.0]
        };
        sections.push(bilinear(&Analog { b, a }, k));
    }
    if n % 2 == 1 {
        let a = [wc, 1.0, 0.0];
        let b = if high {
            [0.0, 1.0, 0.0]
        } else {
            [wc, 0.0, 0.0]
        };
        sections.push(bilinear(&Analog { b, a }, k));
    }
    sections
}

/// Bilinear transform `s = k (1 − z⁻¹) / (1 + z⁻¹)` of one analog section.
fn bilinear(s: &Analog, k: f64) -> Sos {
    let [b0, b1, b2] = s.b;
    let [a0, a1, a2] = s.a;
    let (num, den) = if a2 == 0.0 && b2 == 0.0 {
        (
            [b1 * k + b0, b0 - b1 * k, 0.0],
            [a1 * k + a0, a0 - a1 * k, 0.0],
        )
    } else {
        let k2 = k * k;
        (
            [
                b2 * k2 + b1 * k + b0,
                2.0 * (b0 - b2 * k2),
                b2 * k2 - b1 * k + b0,
            ],
            [
                a2 * k2 + a1 * k + a0,
                2.0 * (a0 - a2 * k2),
                a2 * k2 - a1 * k + a0,
            ],
        )
    };
    let d = den[0];
    Sos {
        b: [num[0] / d, num[1] / d, num[2] / d],
        a: [1.0, den[1] / d, den[2] / d],
    }
}

/// Magnitude of one pass of the cascade at frequency `f` [Hz].
pub fn gain(sos: &[Sos], f: f64, dt: f64) -> f64 {
    let w = 2.0 * PI * f * dt;
    let (c1, s1, c2, s2) = (w.cos(), -w.sin(), (2.0 * w).cos(), -(2.0 * w).sin());
    sos.iter()
        .map(|q| {
            let nr = q.b[0] + q.b[1] * c1 + q.b[2] * c2;
            let ni = q.b[1] * s1 + q.b[2] * s2;
            let dr = q.a[0] + q.a[1] * c1 + q.a[2] * c2;
            let di = q.a[1] * s1 + q.a[2] * s2;
            ((nr * nr + ni * ni) / (dr * dr + di * di)).sqrt()
        })
        .product()
}

/// Causal filtering through the cascade (transposed direct form II), starting
/// from the steady state of a constant input equal to `x[0]`
/// (zero state if `steady_start` is false).
pub fn sosfilt(sos: &[Sos], x: &[f64], steady_start: bool) -> Vec<f64> {
    let mut y = x.to_vec();
    let mut u0 = x.first().copied().unwrap_or(0.0);
    for q in sos {
        let [b0, b1, b2] = q.b;
        let [_, a1, a2] = q.a;
        let g = q.dc_gain();
        let (mut z1, mut z2) = if steady_start {
            ((g - b0) * u0, (b2 - a2 * g) * u0)
        } else {
            (0.0, 0.0)
        };
        for v in y.iter_mut() {
            let xin = *v;
            let out = b0 * xin + z1;
            z1 = b1 * xin - a1 * out + z2;
            z2 = b2 * xin - a2 * out;
            *v = out;
        }
        u0 *= g;
    }
    y
}

/// Forward–backward (zero-phase) filtering with `pad` samples of odd-reflection
/// padding at each end (`2 x[0] − x[k]`), steady-state starts, padding removed.
pub fn filtfilt(sos: &[Sos], x: &[f64], pad: usize) -> Vec<f64> {
    let n = x.len();
    if n == 0 {
        return Vec::new();
    }
    let pad = pad.min(n - 1);
    let mut ext = Vec::with_capacity(n + 2 * pad);
    ext.extend((1..=pad).rev().map(|k| 2.0 * x[0] - x[k]));
    ext.extend_from_slice(x);
    ext.extend((1..=pad).map(|k| 2.0 * x[n - 1] - x[n - 1 - k]));
    let mut y = sosfilt(sos, &ext, true);
    y.reverse();
    let mut y = sosfilt(sos, &y, true);
    y.reverse();
    y[pad..pad + n].to_vec()
}

/// Padding length for a filter: at least 1.5 × order / lowest corner seconds
/// (the transient length of a Butterworth edge) and 3 × (2 × sections + 1) samples.
pub fn pad_length(spec: &Butterworth, sections: usize, dt: f64) -> usize {
    let by_time = (1.5 * spec.order as f64 / spec.lowest_corner() / dt).ceil() as usize;
    by_time.max(3 * (2 * sections + 1))
}

/// Forward–backward filtering with `pad` zeros at each end, kept in the output
/// (length `x.len() + 2 pad`).
pub fn filtfilt_zero_padded(sos: &[Sos], x: &[f64], pad: usize) -> Vec<f64> {
    let mut ext = vec![0.0; x.len() + 2 * pad];
    ext[pad..pad + x.len()].copy_from_slice(x);
    let mut y = sosfilt(sos, &ext, false);
    y.reverse();
    let mut y = sosfilt(sos, &y, false);
    y.reverse();
    y
}

/// Zero-phase Butterworth filtering of `x` (sampled at `dt`) in place. With
/// [`Padding::ZeroKeep`] `x` grows by the reported `pad` samples at each end.
pub fn apply_zero_phase(
    x: &mut Vec<f64>,
    dt: f64,
    spec: &Butterworth,
    padding: Padding,
    label: &str,
) -> Result<FilterReport> {
    let sos = spec.design(dt)?;
    let before = peak_abs(x);
    let pad = match padding {
        Padding::ZeroKeep => {
            let pad = pad_length(spec, sos.len(), dt);
            *x = filtfilt_zero_padded(&sos, x, pad);
            pad
        }
        Padding::Reflect => {
            let pad = pad_length(spec, sos.len(), dt).min(x.len().saturating_sub(1));
            *x = filtfilt(&sos, x, pad);
            pad
        }
    };
    Ok(FilterReport {
        label: label.to_string(),
        spec: *spec,
        sections: sos.len(),
        padding,
        pad,
        pga: (before, peak_abs(x)),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Exact digital Butterworth magnitude squared (bilinear, prewarped).
    fn digital_lp2(f: f64, fc: f64, n: usize, dt: f64) -> f64 {
        let r = (PI * f * dt).tan() / (PI * fc * dt).tan();
        1.0 / (1.0 + r.powi(2 * n as i32))
    }

    #[test]
    fn design_matches_butterworth_magnitude() {
        // One pass's |H|² equals the closed form to round-off (1e-9 relative) at
        // every frequency, for odd and even orders, low- and high-pass.
        let dt = 0.01;
        for n in 1..=8 {
            for &fc in &[0.1, 1.0, 5.0, 20.0] {
                let lp = Butterworth {
                    band: Band::LowPass { fc },
                    order: n,
                }
                .design(dt)
                .unwrap();
                let hp = Butterworth {
                    band: Band::HighPass { fc },
                    order: n,
                }
                .design(dt)
                .unwrap();
                assert_eq!(lp.len(), n.div_ceil(2));
                for &f in &[0.01, 0.05, 0.3, 1.0, 3.0, 7.0, 15.0, 30.0, 45.0] {
                    let want = digital_lp2(f, fc, n, dt);
                    let got = gain(&lp, f, dt).powi(2);
                    assert!(
                        (got - want).abs() <= 1e-9 * want.max(1e-12) + 1e-15,
                        "lp n={n} fc={fc} f={f}: {got} vs {want}"
                    );
                    let want_h = 1.0 - want; // HP² = 1 − LP² for Butterworth
                    let got_h = gain(&hp, f, dt).powi(2);
                    assert!(
                        (got_h - want_h).abs() <= 1e-9,
                        "hp n={n} fc={fc} f={f}: {got_h} vs {want_h}"
                    );
                }
                assert!((gain(&lp, fc, dt).powi(2) - 0.5).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn rejects_bad_specs() {
        let dt = 0.01;
        assert!(Butterworth {
            band: Band::LowPass { fc: 60.0 },
            order: 4
        }
        .design(dt)
        .is_err());
        assert!(Butterworth {
            band: Band::LowPass { fc: 1.0 },
            order: 0
        }
        .design(dt)
        .is_err());
        assert!(Butterworth {
            band: Band::BandPass {
                low: 5.0,
                high: 1.0
            },
            order: 2
        }
        .design(dt)
        .is_err());
    }

    #[test]
    fn steady_start_has_no_transient_for_constant_input() {
        let sos = Butterworth {
            band: Band::LowPass { fc: 2.0 },
            order: 4,
        }
        .design(0.01)
        .unwrap();
        let y = sosfilt(&sos, &[3.0; 200], true);
        assert!(y.iter().all(|v| (v - 3.0).abs() < 1e-9));
    }
}
