//! Baseline correction: least-squares polynomial detrend of acceleration.

use std::fmt;

use crate::error::{Result, SeismicError};
use crate::integrate::integrate_motion;
use crate::record::peak_abs;

/// Highest polynomial order accepted.
pub const MAX_ORDER: usize = 10;

/// What a baseline correction did to one component.
#[derive(Debug, Clone, PartialEq)]
pub struct BaselineReport {
    /// Component or axis label.
    pub label: String,
    /// Polynomial order removed (0 = mean, 1 = linear, ...).
    pub order: usize,
    /// Peak absolute value of the removed polynomial [m/s²].
    pub trend_peak: f64,
    /// Velocity at the end of the record before / after [m/s].
    pub end_velocity: (f64, f64),
    /// Displacement at the end of the record before / after [m].
    pub end_displacement: (f64, f64),
    /// Peak acceleration before / after [m/s²].
    pub pga: (f64, f64),
}

impl fmt::Display for BaselineReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "baseline {}: removed order-{} polynomial (peak {:.4e} m/s2); end velocity {:.4e} -> {:.4e} m/s; end displacement {:.4e} -> {:.4e} m; PGA {:.4} -> {:.4} m/s2",
            self.label,
            self.order,
            self.trend_peak,
            self.end_velocity.0,
            self.end_velocity.1,
            self.end_displacement.0,
            self.end_displacement.1,
            self.pga.0,
            self.pga.1
        )
    }
}

/// Removes the least-squares polynomial of `order` (in time) from `acc` in place.
///
/// The fit uses Legendre polynomials of the time scaled to [-1, 1], which keeps
/// the normal equations well conditioned up to [`MAX_ORDER`].
pub fn detrend(acc: &mut [f64], dt: f64, order: usize, label: &str) -> Result<BaselineReport> {
    if order > MAX_ORDER {
        return Err(SeismicError::Invalid(format!(
            "baseline order {order} is above the maximum {MAX_ORDER}"
        )));
    }
    let n = acc.len();
    if n <= order {
        return Err(SeismicError::Invalid(format!(
            "baseline order {order} needs more than {order} samples, {label} has {n}"
        )));
    }
    let (v0, d0) = integrate_motion(acc, dt);
    let pga0 = peak_abs(acc);
    let m = order + 1;
    let u = |i: usize| {
        if n == 1 {
            0.0
        } else {
            2.0 * i as f64 / (n - 1) as f64 - 1.0
        }
    };
    // Normal equations  (PᵀP) c = Pᵀ a.
    let mut ata = vec![0.0; m * m];
    let mut atb = vec![0.0; m];
    let mut p = vec![0.0; m];
    for (i, &a) in acc.iter().enumerate() {
        legendre(u(i), &mut p);
        for r in 0..m {
            atb[r] += p[r] * a;
            for c in 0..m {
                ata[r * m + c] += p[r] * p[c];
            }
        }
    }
    let coef = solve(&mut ata, &mut atb, m).ok_or_else(|| {
        SeismicError::Invalid(format!(
            "baseline fit of order {order} is singular for {label}"
        ))
    })?;
    let mut trend_peak = 0.0_f64;
    for (i, a) in acc.iter_mut().enumerate() {
        legendre(u(i), &mut p);
        let t: f64 = p.iter().zip(&coef).map(|(x, c)| x * c).sum();
        trend_peak = trend_peak.max(t.abs());
        *a -= t;
    }
    let (v1, d1) = integrate_motion(acc, dt);
    Ok(BaselineReport {
        label: label.to_string(),
        order,
        trend_peak,
        end_velocity: (*v0.last().unwrap_or(&0.0), *v1.last().unwrap_or(&0.0)),
        end_displacement: (*d0.last().unwrap_or(&0.0), *d1.last().unwrap_or(&0.0)),
        pga: (pga0, peak_abs(acc)),
    })
}

/// Legendre polynomials P_0..P_{len-1} at `x`.
fn legendre(x: f64, p: &mut [f64]) {
    for k in 0..p.len() {
        p[k] = match k {
            0 => 1.0,
            1 => x,
            _ => ((2 * k - 1) as f64 * x * p[k - 1] - (k - 1) as f64 * p[k - 2]) / k as f64,
        };
    }
}

/// Gaussian elimination with partial pivoting on an m×m row-major system.
fn solve(a: &mut [f64], b: &mut [f64], m: usize) -> Option<Vec<f64>> {
    for col in 0..m {
        let piv =
            (col..m).max_by(|&i, &j| a[i * m + col].abs().total_cmp(&a[j * m + col].abs()))?;
        if a[piv * m + col].abs() < 1e-300 {
            return None;
        }
        if piv != col {
            for k in 0..m {
                a.swap(piv * m + k, col * m + k);
            }
            b.swap(piv, col);
        }
        for r in col + 1..m {
            let f = a[r * m + col] / a[col * m + col];
            for k in col..m {
                a[r * m + k] -= f * a[col * m + k];
            }
            b[r] -= f * b[col];
        }
    }
    let mut x = vec![0.0; m];
    for r in (0..m).rev() {
        let s: f64 = (r + 1..m).map(|k| a[r * m + k] * x[k]).sum();
        x[r] = (b[r] - s) / a[r * m + r];
    }
    Some(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn removes_polynomial_exactly() {
        // a = sin + cubic trend; an order-3 detrend removes the cubic to
        // round-off plus the cubic's projection of the sine (small for many cycles).
        let dt = 0.01;
        let n = 2001;
        let trend = |t: f64| 0.3 - 0.2 * t + 0.05 * t * t - 0.004 * t * t * t;
        let mut a: Vec<f64> = (0..n).map(|i| trend(i as f64 * dt)).collect();
        let rep = detrend(&mut a, dt, 3, "x").unwrap();
        assert!(peak_abs(&a) < 1e-10, "residual {}", peak_abs(&a));
        assert!(rep.end_velocity.1.abs() < 1e-9);
        assert!(rep.end_velocity.0.abs() > 0.1);
    }

    #[test]
    fn mean_removal_and_limits() {
        let mut a = vec![1.0, 2.0, 3.0];
        detrend(&mut a, 1.0, 0, "x").unwrap();
        assert!((a[0] + 1.0).abs() < 1e-14 && a[1].abs() < 1e-14);
        assert!(detrend(&mut [1.0, 2.0], 1.0, 2, "x").is_err());
        assert!(detrend(&mut [0.0; 100], 1.0, 11, "x").is_err());
    }
}
