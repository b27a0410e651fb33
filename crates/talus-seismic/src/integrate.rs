//! Trapezoidal integration of uniformly sampled series (acceleration → velocity → displacement).

/// Cumulative trapezoidal integral with zero initial value:
/// `y[0] = 0`, `y[i] = y[i-1] + dt (x[i-1] + x[i]) / 2`.
///
/// For a smooth integrand the error at time T is bounded by
/// `T dt² max|x''| / 12` (the composite trapezoidal rule).
pub fn cumulative_trapezoid(x: &[f64], dt: f64) -> Vec<f64> {
    let mut y = Vec::with_capacity(x.len());
    let mut acc = 0.0;
    for (i, &v) in x.iter().enumerate() {
        if i > 0 {
            acc += 0.5 * dt * (x[i - 1] + v);
        }
        y.push(acc);
    }
    y
}

/// Velocity [m/s] and displacement [m] from acceleration [m/s²], both starting at rest at 0.
pub fn integrate_motion(acc: &[f64], dt: f64) -> (Vec<f64>, Vec<f64>) {
    let vel = cumulative_trapezoid(acc, dt);
    let disp = cumulative_trapezoid(&vel, dt);
    (vel, disp)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn linear_is_exact() {
        // Trapezoid integrates a linear function exactly.
        let x: Vec<f64> = (0..11).map(|i| 2.0 * i as f64 * 0.1 + 1.0).collect();
        let y = cumulative_trapezoid(&x, 0.1);
        assert!((y[10] - (1.0 + 1.0)).abs() < 1e-14); // ∫0^1 (2t+1) dt = 2
        assert_eq!(y[0], 0.0);
        assert!(cumulative_trapezoid(&[], 0.1).is_empty());
    }
}
