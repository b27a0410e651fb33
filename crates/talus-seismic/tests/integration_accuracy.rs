//! Trapezoidal integration against analytic sine and pulse histories.

use std::f64::consts::PI;

use talus_seismic::{cumulative_trapezoid, integrate_motion};

#[test]
fn sine_acceleration_integrates_to_analytic_velocity_and_displacement() {
    // a = A sin(ωt): v = A/ω (1 − cos ωt), d = A/ω (t − sin(ωt)/ω).
    // Composite trapezoid error on [0, T]: |e_v| ≤ T dt² max|a''| / 12 =
    // T dt² A ω² / 12. The displacement is a trapezoid of the (already
    // O(dt²)-accurate) velocity, so |e_d| ≤ T (e_v,max + T dt² max|v''| / 12)
    // = T (T dt² A ω² / 12 + T dt² A ω / 12).
    let (amp, f, dt, tmax): (f64, f64, f64, f64) = (3.0, 1.3, 1e-3, 10.0);
    let w = 2.0 * PI * f;
    let n = (tmax / dt).round() as usize + 1;
    let a: Vec<f64> = (0..n).map(|i| amp * (w * i as f64 * dt).sin()).collect();
    let (v, d) = integrate_motion(&a, dt);
    let ev_bound = tmax * dt * dt * amp * w * w / 12.0;
    let ed_bound = tmax * (ev_bound + tmax * dt * dt * amp * w / 12.0);
    let (mut ev, mut ed) = (0.0_f64, 0.0_f64);
    for i in 0..n {
        let t = i as f64 * dt;
        ev = ev.max((v[i] - amp / w * (1.0 - (w * t).cos())).abs());
        ed = ed.max((d[i] - amp / w * (t - (w * t).sin() / w)).abs());
    }
    assert!(ev <= ev_bound, "velocity error {ev} > bound {ev_bound}");
    assert!(ed <= ed_bound, "displacement error {ed} > bound {ed_bound}");
    // And the error is second order: halving dt quarters the largest velocity
    // error (leading term −dt²/12 (a'(t) − a'(0)), so the ratio is 4 within 5 %).
    let a2: Vec<f64> = (0..2 * n - 1)
        .map(|i| amp * (w * i as f64 * dt / 2.0).sin())
        .collect();
    let v2 = cumulative_trapezoid(&a2, dt / 2.0);
    let ev2 = (0..2 * n - 1)
        .map(|i| {
            let t = i as f64 * dt / 2.0;
            (v2[i] - amp / w * (1.0 - (w * t).cos())).abs()
        })
        .fold(0.0, f64::max);
    let ratio = ev / ev2;
    assert!((ratio - 4.0).abs() < 0.2, "convergence ratio {ratio}");
}

#[test]
fn triangular_pulse_is_exact() {
    // A piecewise-linear pulse with corners on samples: the trapezoid is exact
    // for velocity (round-off only, 1e-12); displacement integrates a piecewise
    // quadratic, whose trapezoid error is dt²/12 × the jump sum of v'' — here we
    // compare the end values, where the exact results are known in closed form.
    // a rises 0 → 1 m/s² over 0.5 s and falls back by 1 s: v(1) = 0.5 m/s,
    // then a = 0, so v stays 0.5 and d(t) = d(1) + 0.5 (t − 1) with d(1) = 0.25 m.
    let dt = 0.01;
    let n = 201; // 0 ..= 2 s
    let a: Vec<f64> = (0..n)
        .map(|i| {
            let t = i as f64 * dt;
            if t <= 0.5 {
                2.0 * t
            } else if t <= 1.0 {
                2.0 * (1.0 - t)
            } else {
                0.0
            }
        })
        .collect();
    let (v, d) = integrate_motion(&a, dt);
    assert!((v[n - 1] - 0.5).abs() < 1e-12);
    // d(2) = 0.25 + 0.5 = 0.75 m. The trapezoid on the quadratic velocity over
    // [0, 1] s errs by −∫ v'' dt dt²/12 = −(a(1)−a(0)) dt²/12 = 0 here plus the
    // kinks at 0.5 s; bound: |e| ≤ dt² × 2 × max|a'| / 12 = 3.4e-5 m.
    assert!(
        (d[n - 1] - 0.75).abs() <= dt * dt * 2.0 * 2.0 / 12.0,
        "d = {}",
        d[n - 1]
    );
}
