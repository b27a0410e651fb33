//! Packing a body with polydisperse balls: a seeded generator, radius sampling (uniform or
//! log-normal, by number or by volume) and random placement at reduced size without overlap
//! (the first half of radius expansion; `build` grows them).

use crate::inputs::Body;
use crate::schema::{Distribution, DistributionBy};
use crate::validate::Build;
use std::collections::HashMap;

/// SplitMix64: small, fast, seedable, and the same on every platform.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(seed ^ 0x9E37_79B9_7F4A_7C15)
    }
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
    /// Standard normal (Box–Muller).
    pub fn normal(&mut self) -> f64 {
        let u1 = 1.0 - self.uniform();
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

/// Volume of a ball (2D: area of a disc of unit thickness) [m³].
pub fn ball_volume(dim: u8, r: f64) -> f64 {
    if dim == 2 {
        std::f64::consts::PI * r * r
    } else {
        4.0 / 3.0 * std::f64::consts::PI * r * r * r
    }
}

/// Draws one radius from the distribution of ball *numbers*.
fn draw(b: &Build, dim: u8, rng: &mut Rng) -> f64 {
    let (lo, hi) = b.radius.expect("validated: radius given");
    loop {
        let r = match b.distribution {
            Distribution::Uniform => lo + (hi - lo) * rng.uniform(),
            Distribution::Lognormal => {
                let med = (lo * hi).sqrt();
                let r = med * (b.sigma * rng.normal()).exp();
                if r < lo || r > hi {
                    continue;
                }
                r
            }
        };
        match b.by {
            DistributionBy::Number => return r,
            // A volume density f_V(r) is a number density ∝ f_V(r)/r^dim: accept with
            // probability (r_min/r)^dim.
            DistributionBy::Volume => {
                if rng.uniform() < (lo / r).powi(dim as i32) {
                    return r;
                }
            }
        }
    }
}

/// Radii whose solid volume reaches (1 − porosity) × the body volume, largest first.
pub fn sample_radii(
    b: &Build,
    dim: u8,
    body_volume: f64,
    rng: &mut Rng,
) -> Result<Vec<f64>, String> {
    let target = (1.0 - b.porosity) * body_volume;
    let mut out = Vec::new();
    let mut acc = 0.0;
    while acc < target {
        let r = draw(b, dim, rng);
        acc += ball_volume(dim, r);
        out.push(r);
        if out.len() > 20_000_000 {
            return Err(format!(
                "the source body would need more than 20 million balls of radius {:?} m",
                b.radius.unwrap()
            ));
        }
    }
    out.sort_by(|a, b| b.total_cmp(a));
    Ok(out)
}

/// Expected number of balls and their solid volume, without drawing them all (for `check`).
pub fn estimate_count(b: &Build, dim: u8, body_volume: f64) -> usize {
    let mut rng = Rng::new(b.seed);
    let n = 20_000;
    let mean: f64 = (0..n)
        .map(|_| ball_volume(dim, draw(b, dim, &mut rng)))
        .sum::<f64>()
        / n as f64;
    ((1.0 - b.porosity) * body_volume / mean).ceil() as usize
}

/// Where placement put the balls.
pub struct Placed {
    /// Centres (2D: z = 0).
    pub pos: Vec<[f64; 3]>,
    /// Final radii of the placed balls (they are placed at `scale` × these).
    pub radius: Vec<f64>,
    /// Balls that found no free spot and were left out.
    pub skipped: usize,
}

/// Places each ball (largest first) at `scale` × its radius at a random free spot inside the
/// body, clear of the boundary and of every placed ball.
pub fn place(body: &Body, dim: u8, radii: &[f64], scale: f64, rng: &mut Rng) -> Placed {
    let (lo, hi) = body.bounds();
    let rmax = radii.first().copied().unwrap_or(1.0) * scale;
    let cell = 2.0 * rmax;
    let key = |p: [f64; 3]| -> (i64, i64, i64) {
        (
            ((p[0] - lo[0]) / cell).floor() as i64,
            ((p[1] - lo[1]) / cell).floor() as i64,
            ((p[2] - lo[2]) / cell).floor() as i64,
        )
    };
    let mut grid: HashMap<(i64, i64, i64), Vec<u32>> = HashMap::new();
    let mut pos: Vec<[f64; 3]> = Vec::with_capacity(radii.len());
    let mut rad: Vec<f64> = Vec::with_capacity(radii.len());
    let mut skipped = 0;
    let nz = if dim == 3 { 1 } else { 0 };
    for &r in radii {
        let rr = r * scale;
        let mut ok = None;
        for _ in 0..300 {
            let mut p = [0.0; 3];
            for k in 0..dim as usize {
                p[k] = lo[k] + rr + (hi[k] - lo[k] - 2.0 * rr).max(0.0) * rng.uniform();
            }
            if !body.contains(p) || body.boundary_distance(p, rr) < rr {
                continue;
            }
            let (i, j, kk) = key(p);
            let mut free = true;
            'n: for dk in -nz..=nz {
                for dj in -1..=1 {
                    for di in -1..=1 {
                        if let Some(v) = grid.get(&(i + di, j + dj, kk + dk)) {
                            for &q in v {
                                let o = pos[q as usize];
                                let d2 = (o[0] - p[0]).powi(2)
                                    + (o[1] - p[1]).powi(2)
                                    + (o[2] - p[2]).powi(2);
                                let s = rr + rad[q as usize] * scale;
                                if d2 < s * s {
                                    free = false;
                                    break 'n;
                                }
                            }
                        }
                    }
                }
            }
            if free {
                ok = Some(p);
                break;
            }
        }
        match ok {
            Some(p) => {
                grid.entry(key(p)).or_default().push(pos.len() as u32);
                pos.push(p);
                rad.push(r);
            }
            None => skipped += 1,
        }
    }
    Placed {
        pos,
        radius: rad,
        skipped,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn build(dist: Distribution, by: DistributionBy) -> Build {
        Build {
            seed: 7,
            radius: Some((1.0, 2.0)),
            distribution: dist,
            by,
            sigma: 0.25,
            porosity: 0.2,
            settle: true,
            settle_ratio: 1e-5,
            settle_damping: 0.7,
            settle_fix_rotation: true,
            settle_max_steps: 1000,
            cache: false,
        }
    }

    #[test]
    fn radii_reach_the_solid_volume_and_stay_in_range() {
        for (d, by) in [
            (Distribution::Uniform, DistributionBy::Number),
            (Distribution::Lognormal, DistributionBy::Volume),
        ] {
            let b = build(d, by);
            let r = sample_radii(&b, 2, 10_000.0, &mut Rng::new(1)).unwrap();
            let v: f64 = r.iter().map(|&x| ball_volume(2, x)).sum();
            // Stops at the first ball past the target: overshoot at most one ball (≤ 4π m²).
            assert!(
                (8000.0..8000.0 + 4.0 * std::f64::consts::PI).contains(&v),
                "{v}"
            );
            assert!(r.iter().all(|&x| (1.0..=2.0).contains(&x)));
            assert!(r.windows(2).all(|w| w[0] >= w[1]), "largest first");
        }
    }

    #[test]
    fn by_volume_has_more_small_balls_than_by_number() {
        let n = sample_radii(
            &build(Distribution::Uniform, DistributionBy::Number),
            2,
            1e5,
            &mut Rng::new(3),
        )
        .unwrap();
        let v = sample_radii(
            &build(Distribution::Uniform, DistributionBy::Volume),
            2,
            1e5,
            &mut Rng::new(3),
        )
        .unwrap();
        let mean = |x: &[f64]| x.iter().sum::<f64>() / x.len() as f64;
        // By number: mean 1.5. By volume (density ∝ 1/r² on [1, 2]): mean = ln 2 / (1/2) ≈ 1.386.
        assert!((mean(&n) - 1.5).abs() < 0.02, "{}", mean(&n));
        assert!((mean(&v) - 2.0f64.ln() * 2.0).abs() < 0.02, "{}", mean(&v));
    }

    #[test]
    fn placement_is_inside_and_overlap_free() {
        let body = Body::Polygon(vec![[0.0, 0.0], [40.0, 0.0], [40.0, 20.0], [0.0, 20.0]]);
        let b = build(Distribution::Uniform, DistributionBy::Number);
        let mut rng = Rng::new(5);
        let radii = sample_radii(&b, 2, 800.0, &mut rng).unwrap();
        let p = place(&body, 2, &radii, 0.6, &mut rng);
        assert_eq!(p.skipped, 0);
        for i in 0..p.pos.len() {
            let q = p.pos[i];
            assert!(q[0] >= 0.6 * p.radius[i] - 1e-12 && q[0] <= 40.0 - 0.6 * p.radius[i] + 1e-12);
            for j in 0..i {
                let d = ((q[0] - p.pos[j][0]).powi(2) + (q[1] - p.pos[j][1]).powi(2)).sqrt();
                assert!(d >= 0.6 * (p.radius[i] + p.radius[j]) - 1e-12);
            }
        }
    }
}
