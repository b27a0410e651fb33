//! Zero-phase Butterworth filtering: steady-state gains and phase of sines.

use std::f64::consts::PI;

use talus_seismic::{filtfilt, Band, Butterworth};

/// Analog forward–backward response `|H|² = 1 / (1 + (f/fc)^(2n))` (low-pass).
fn analog_lp2(f: f64, fc: f64, n: usize) -> f64 {
    1.0 / (1.0 + (f / fc).powi(2 * n as i32))
}

/// Digital (bilinear, prewarped) forward–backward response of a low-pass.
fn digital_lp2(f: f64, fc: f64, n: usize, dt: f64) -> f64 {
    let r = (PI * f * dt).tan() / (PI * fc * dt).tan();
    1.0 / (1.0 + r.powi(2 * n as i32))
}

fn sine(f: f64, dt: f64, n: usize, phase: f64) -> Vec<f64> {
    (0..n)
        .map(|i| (2.0 * PI * f * i as f64 * dt + phase).sin())
        .collect()
}

/// Amplitude of the steady part: RMS × √2 over the middle half of the record.
fn amplitude(x: &[f64]) -> f64 {
    let m = &x[x.len() / 4..3 * x.len() / 4];
    (2.0 * m.iter().map(|v| v * v).sum::<f64>() / m.len() as f64).sqrt()
}

/// Filters a sine of frequency `f` and returns the measured gain.
fn measured_gain(spec: &Butterworth, f: f64, dt: f64) -> f64 {
    let n = 40_000; // 400 s at 100 Hz: many periods even at 0.1 Hz
    let x = sine(f, dt, n, 0.3);
    let sos = spec.design(dt).unwrap();
    let y = filtfilt(&sos, &x, 2000);
    amplitude(&y) / amplitude(&x)
}

#[test]
fn lowpass_gains_match_butterworth_squared() {
    // Forward–backward gives |H|² of one pass. Measured on 400 s sines, the
    // gain must match the exact digital formula within 1 % of the pass-band
    // gain (an integer number of half-periods is not guaranteed over the middle
    // half, which costs up to ~0.3 % at the lowest frequency), and the analog
    // formula within 1 % where f ≪ 1/dt (f ≤ 2 fc ≤ 10 Hz at 100 Hz sampling,
    // where frequency warping moves |H|² by under 1 %).
    let dt = 0.01;
    for &(order, fc) in &[(2usize, 5.0), (4, 5.0), (5, 2.0)] {
        let spec = Butterworth {
            band: Band::LowPass { fc },
            order,
        };
        for &ratio in &[0.2, 0.5, 1.0, 1.5, 2.0] {
            let f = fc * ratio;
            let g = measured_gain(&spec, f, dt);
            let want = digital_lp2(f, fc, order, dt);
            assert!(
                (g - want).abs() < 0.01,
                "n={order} fc={fc} f={f}: {g} vs digital {want}"
            );
            let analog = analog_lp2(f, fc, order);
            assert!(
                (g - analog).abs() < 0.01,
                "n={order} fc={fc} f={f}: {g} vs analog {analog}"
            );
        }
        // At the corner the zero-phase gain is exactly 1/2 (prewarping).
        assert!((measured_gain(&spec, fc, dt) - 0.5).abs() < 0.005);
    }
}

#[test]
fn highpass_and_bandpass_gains() {
    // High-pass: |H|² = 1 − low-pass |H|² for Butterworth. Band-pass: the
    // product of a high-pass at the low corner and a low-pass at the high one.
    let dt = 0.01;
    let hp = Butterworth {
        band: Band::HighPass { fc: 0.5 },
        order: 4,
    };
    for &f in &[0.25, 0.5, 1.0, 3.0] {
        let want = 1.0 - analog_lp2(f, 0.5, 4);
        let g = measured_gain(&hp, f, dt);
        assert!((g - want).abs() < 0.01, "hp f={f}: {g} vs {want}");
    }
    let bp = Butterworth {
        band: Band::BandPass {
            low: 0.2,
            high: 10.0,
        },
        order: 4,
    };
    for &f in &[0.1, 0.2, 1.0, 5.0, 10.0, 15.0] {
        let want = (1.0 - digital_lp2(f, 0.2, 4, dt)) * digital_lp2(f, 10.0, 4, dt);
        let g = measured_gain(&bp, f, dt);
        assert!((g - want).abs() < 0.01, "bp f={f}: {g} vs {want}");
    }
}

#[test]
fn zero_phase_sine_comes_back_aligned() {
    // A pass-band sine through a band-pass: the cross-correlation between input
    // and output peaks at lag 0 (searched over ± half a period), and the
    // pointwise difference after removing the gain is small (< 1 % of amplitude)
    // away from the edges.
    let dt = 0.01;
    let f = 1.7;
    let x = sine(f, dt, 20_000, 0.0);
    let spec = Butterworth {
        band: Band::BandPass {
            low: 0.1,
            high: 8.0,
        },
        order: 4,
    };
    let y = filtfilt(&spec.design(dt).unwrap(), &x, 3000);
    let half_period = (0.5 / f / dt) as i64;
    let core = 5000..15000;
    let xc = |lag: i64| -> f64 {
        core.clone()
            .map(|i| x[i] * y[(i as i64 + lag) as usize])
            .sum()
    };
    let best = (-half_period..=half_period)
        .max_by(|&a, &b| xc(a).total_cmp(&xc(b)))
        .unwrap();
    assert_eq!(best, 0, "lag {best} samples");
    let g = amplitude(&y);
    let worst = core.map(|i| (y[i] / g - x[i]).abs()).fold(0.0, f64::max);
    assert!(worst < 0.01, "pointwise misfit {worst}");
}

#[test]
fn filtering_a_real_record_edges() {
    use talus_seismic::{integrate_motion, peak_abs, Padding};
    let path = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data/kobe-1995-nishi-akashi-090.AT2");
    let r = talus_seismic::read_at2(path).unwrap();
    let spec = Butterworth {
        band: Band::BandPass {
            low: 0.1,
            high: 25.0,
        },
        order: 4,
    };

    // Reflect: same length; odd reflection with steady-state starts leaves no
    // jump at the ends (end values within 5 % of the record PGA).
    let mut a = r.acc.clone();
    let rep = talus_seismic::apply_zero_phase(&mut a, r.dt, &spec, Padding::Reflect, "x").unwrap();
    assert_eq!(a.len(), r.len());
    assert!(a[0].abs() < 0.05 * r.pga() && a[a.len() - 1].abs() < 0.05 * r.pga());
    // Most of the strong motion is in 0.1–25 Hz: PGA changes by < 10 %.
    assert!((rep.pga.1 / rep.pga.0 - 1.0).abs() < 0.1, "{rep}");

    // ZeroKeep: pads of 1.5 n / f_low = 60 s (6000 samples) kept at each end.
    // The high-pass removes the zero-frequency content of the padded series,
    // so the velocity at its end is ≈ 0 and the displacement returns to 0; what
    // remains is the impulse-response tail cut off at the pad ends (measured
    // ~1e-9 of the peak; bound 1e-4 of the peak for both): no wall drift.
    let mut a = r.acc.clone();
    let rep = talus_seismic::apply_zero_phase(&mut a, r.dt, &spec, Padding::ZeroKeep, "x").unwrap();
    assert_eq!(rep.pad, 6000);
    assert_eq!(a.len(), r.len() + 12000);
    let (v, d) = integrate_motion(&a, r.dt);
    let (ve, de) = (v[v.len() - 1], d[d.len() - 1]);
    println!(
        "zero-keep end v {ve:.3e} (peak {:.3e}), end d {de:.3e} (peak {:.3e})",
        peak_abs(&v),
        peak_abs(&d)
    );
    assert!(ve.abs() < 1e-4 * peak_abs(&v));
    assert!(de.abs() < 1e-4 * peak_abs(&d));
}
