//! Restitution ↔ damping-ratio relations for the linear and Hertz dashpots (MODELS.md §2).

/// Linear spring–dashpot: e = exp(−πβ/√(1−β²)) (valid for β < 1).
pub fn linear_restitution(beta: f64) -> f64 {
    (-std::f64::consts::PI * beta / (1.0 - beta * beta).sqrt()).exp()
}

/// Inverse of [`linear_restitution`]: β = −ln e / √(π² + ln² e).
pub fn linear_ratio_for_restitution(e: f64) -> f64 {
    let l = e.ln();
    -l / (std::f64::consts::PI.powi(2) + l * l).sqrt()
}

/// Linear contact duration π/(ω_n√(1−β²)), ω_n = √(k/m) [s].
pub fn linear_contact_duration(kn: f64, mass: f64, beta: f64) -> f64 {
    std::f64::consts::PI / ((kn / mass).sqrt() * (1.0 - beta * beta).sqrt())
}

/// Restitution of a Hertz contact with the dashpot c = 2β√(m k_t), k_t the tangent stiffness,
/// and the no-tension limit. For this dashpot e depends on β only (the equation of motion is
/// scale-free), so it is found once by integrating the dimensionless impact
/// x'' = −x^{3/2} − 2β√(3/2) x^{1/4} x' (force clipped at 0) from x = 0, x' = 1 with RK4.
pub fn hertz_restitution(beta: f64) -> f64 {
    let acc = |x: f64, v: f64| -> f64 {
        let x = x.max(0.0);
        let f = x.powf(1.5) + 2.0 * beta * 1.5f64.sqrt() * x.powf(0.25) * v;
        -(f.max(0.0))
    };
    let (mut x, mut v) = (0.0f64, 1.0f64);
    let h = 2e-4;
    for _ in 0..2_000_000 {
        let (k1x, k1v) = (v, acc(x, v));
        let (k2x, k2v) = (v + 0.5 * h * k1v, acc(x + 0.5 * h * k1x, v + 0.5 * h * k1v));
        let (k3x, k3v) = (v + 0.5 * h * k2v, acc(x + 0.5 * h * k2x, v + 0.5 * h * k2v));
        let (k4x, k4v) = (v + h * k3v, acc(x + h * k3x, v + h * k3v));
        x += h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
        v += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        if x <= 0.0 {
            return (-v).max(0.0);
        }
    }
    (-v).max(0.0)
}

/// Inverse of [`hertz_restitution`] by bisection (e in (0, 1]; e = 1 gives 0).
pub fn hertz_ratio_for_restitution(e: f64) -> f64 {
    if e >= 1.0 {
        return 0.0;
    }
    let (mut lo, mut hi) = (0.0f64, 10.0f64);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if hertz_restitution(mid) > e {
            lo = mid
        } else {
            hi = mid
        }
        if hi - lo < 1e-10 {
            break;
        }
    }
    0.5 * (lo + hi)
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn linear_inverse_roundtrip() {
        for e in [0.1, 0.5, 0.9, 0.99] {
            let b = linear_ratio_for_restitution(e);
            assert!((linear_restitution(b) - e).abs() < 1e-12);
        }
    }
    #[test]
    fn hertz_undamped_is_elastic_and_inverse_works() {
        assert!((hertz_restitution(0.0) - 1.0).abs() < 1e-6);
        for e in [0.2, 0.5, 0.8] {
            let b = hertz_ratio_for_restitution(e);
            assert!((hertz_restitution(b) - e).abs() < 1e-6, "e {e}");
        }
    }
}
