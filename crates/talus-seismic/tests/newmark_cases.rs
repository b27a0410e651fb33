//! Newmark rigid-block analysis: the rectangular pulse, a sine, and the Kobe record.

use std::f64::consts::PI;
use std::path::PathBuf;

use talus_seismic::{newmark, read_at2, sliding_history, SlidingBlock, G0};

#[test]
fn rectangular_pulse_matches_newmark_1965() {
    // VALIDATION.md §3: A = 0.5 g for t0 = 0.2 s, a_c = 0.1 g:
    // D = A (A − a_c) t0² / (2 a_c) = 0.392 m, sliding ends at A t0 / a_c = 1.0 s.
    // Samples: A for t < t0, 0 from t0 on, dt = 1e-4 s. The integration is
    // exact for the linear interpolant, whose only difference from the ideal
    // pulse is the one-step ramp at t0 (area short by A dt/2): relative error
    // ≈ dt / t0 = 5e-4, inside the required 0.1 %.
    let (a, ac, t0, dt) = (0.5 * G0, 0.1 * G0, 0.2, 1e-4);
    let n = (1.5 / dt) as usize + 1;
    let acc: Vec<f64> = (0..n)
        .map(|i| {
            if (i as f64) * dt < t0 - dt / 2.0 {
                a
            } else {
                0.0
            }
        })
        .collect();
    let res = newmark(&acc, dt, ac).unwrap();
    let exact = a * (a - ac) * t0 * t0 / (2.0 * ac);
    assert!((exact - 0.392).abs() < 0.001);
    let rel = (res.positive.total - exact).abs() / exact;
    assert!(
        rel < 1e-3,
        "D = {} m vs {exact} m ({:.3e})",
        res.positive.total,
        rel
    );
    assert_eq!(res.positive.tail, 0.0, "stopped within the record");
    // Sliding stops at A t0 / a_c = 1.0 s (to a couple of steps).
    assert!(
        (res.positive.sliding_time - 1.0).abs() < 3.0 * dt,
        "{}",
        res.positive.sliding_time
    );
    assert_eq!(res.positive.first_slip, Some(0.0));
    // Reversed polarity: the block is never driven downslope.
    assert_eq!(res.negative.total, 0.0);
}

/// Independent reference: fine explicit stepping of the analytic a(t), with the
/// stop test applied at each small step (first-order in the stop instant).
fn reference(a: impl Fn(f64) -> f64, ac: f64, tmax: f64, h: f64) -> f64 {
    let (mut v, mut d, mut t) = (0.0_f64, 0.0_f64, 0.0);
    while t < tmax {
        let am = a(t + 0.5 * h); // midpoint
        if v > 0.0 || am > ac {
            let v_new = v + (am - ac) * h;
            if v_new <= 0.0 {
                d += v * v / (2.0 * (ac - am)); // stop inside the step
                v = 0.0;
            } else {
                d += 0.5 * (v + v_new) * h;
                v = v_new;
            }
        }
        t += h;
    }
    d + if v > 0.0 { v * v / (2.0 * ac) } else { 0.0 }
}

#[test]
fn sine_case_is_consistent() {
    // a = 0.4 g sin(2π 1.5 t) for 4 s, a_c = 0.15 g.
    let (amp, f, ac, tmax) = (0.4 * G0, 1.5, 0.15 * G0, 4.0);
    let a = |t: f64| amp * (2.0 * PI * f * t).sin();
    let run = |dt: f64| {
        let n = (tmax / dt).round() as usize + 1;
        let acc: Vec<f64> = (0..n).map(|i| a(i as f64 * dt)).collect();
        newmark(&acc, dt, ac).unwrap()
    };
    let coarse = run(0.01);
    let fine = run(0.0005);
    // Both polarities slide, velocities stay ≥ 0, displacements never decrease.
    for r in [&fine.positive, &fine.negative] {
        assert!(r.total > 0.0);
        assert!(r.velocity.iter().all(|v| *v >= 0.0));
        assert!(r.displacement.windows(2).all(|w| w[1] >= w[0] - 1e-15));
    }
    // Against an independent fine reference (h = 1e-6 s; its error is
    // O(h) ≈ 1e-6 relative): the exact piecewise-linear rule at dt = 5e-4 s
    // differs only by the interpolation error O(dt² a'') ≈ 1e-5 relative: 0.1 %.
    let reference_d = reference(a, ac, tmax, 1e-6);
    let rel = (fine.positive.total - reference_d).abs() / reference_d;
    assert!(
        rel < 1e-3,
        "{} vs reference {reference_d}",
        fine.positive.total
    );
    // Reversed polarity against the reference of −a. Its last slip runs past
    // the record end (a sine of whole cycles ends rising through 0) and is
    // completed by the tail with the ground at rest, as in the reference.
    let reference_neg = reference(|t| -a(t), ac, tmax, 1e-6);
    assert!(fine.negative.tail > 0.0);
    let rel = (fine.negative.total - reference_neg).abs() / reference_neg;
    assert!(
        rel < 1e-3,
        "{} vs reference {reference_neg}",
        fine.negative.total
    );
    // At 100 samples/s (≈ 67 per period) the interpolation error is still
    // below 1 % of the displacement.
    let rel = (coarse.positive.total - reference_d).abs() / reference_d;
    assert!(
        rel < 1e-2,
        "{} vs reference {reference_d}",
        coarse.positive.total
    );
    // Above the peak, nothing moves.
    let quiet = sliding_history(
        &(0..400).map(|i| a(i as f64 * 0.01)).collect::<Vec<_>>(),
        0.01,
        0.41 * G0,
    );
    assert_eq!(quiet.total, 0.0);
}

#[test]
fn kobe_on_a_30_degree_slope() {
    // Slope 30°, μ = 0.7: FS = 0.7 / tan 30° = 1.2124, a_c = (FS − 1) g sin 30°
    // = 0.1062 g. The record peaks at 0.50 g, so both polarities slide.
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data/kobe-1995-nishi-akashi-090.AT2");
    let r = read_at2(path).unwrap();
    let block = SlidingBlock::frictional(30.0, 0.7);
    let fs = block.factor_of_safety().unwrap();
    let ac = block.yield_acceleration().unwrap();
    assert!((fs - 1.212_435_565_298_214).abs() < 1e-12);
    assert!((ac / G0 - 0.106_217_782_649_107).abs() < 1e-12);
    let res = newmark(&r.acc, r.dt, ac).unwrap();
    println!(
        "kobe slope 30 friction 0.7: FS {fs:.4}, a_c {:.4} g, D+ {:.4} m, D- {:.4} m",
        ac / G0,
        res.positive.total,
        res.negative.total
    );
    assert!(res.positive.total > 0.0 && res.negative.total > 0.0);
    // Sanity band from Jibson (2007) model (a) (VALIDATION.md §3, coefficients
    // flagged there as recalled): log D[cm] = 0.215 + log[(1 − k)^2.341 k^−1.438],
    // k = a_c/a_max; σ = 0.51 log units. The larger polarity must lie within
    // ±3σ of it (a loose check of order of magnitude, not of the coefficients).
    let k = ac / r.pga();
    let log_d = 0.215 + ((1.0 - k).powf(2.341) * k.powf(-1.438)).log10();
    let d_max_cm = res.positive.total.max(res.negative.total) * 100.0;
    assert!(
        (d_max_cm.log10() - log_d).abs() < 3.0 * 0.51,
        "D {d_max_cm} cm vs regression 10^{log_d}"
    );
}
