//! Quantities derived before running (for `talus check` and the pre-run checks): a
//! critical-timestep estimate, the ball count and a memory estimate.

use crate::error::ScenarioError;
use crate::fill;
use crate::inputs::Inputs;
use crate::locate::{KeyPath, Source};
use crate::validate::Scenario;
use talus_core::contact::law::tangent_stiffness;
use talus_core::{DashpotCoefficients, D2, D3};

/// Estimates for a scenario.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Derived {
    /// Estimated critical timestep of the packed assembly [s] (before the safety factor).
    pub critical_timestep_s: f64,
    /// The timestep the run will use (fixed, or safety × the estimate) [s].
    pub timestep_s: f64,
    pub timestep_is_fixed: bool,
    /// Source-body volume [m³] (2D: m² per metre), if a body.
    pub body_volume: Option<f64>,
    pub ball_count: usize,
    /// Rough peak memory of the run [bytes].
    pub memory_bytes: u64,
    pub terrain_facets: usize,
}

/// Mean coordination number assumed for the estimate: 4 contacts for discs, 6 for spheres
/// (typical of settled random packings).
fn coordination(dim: u8) -> f64 {
    if dim == 2 {
        4.0
    } else {
        6.0
    }
}

/// Critical timestep of a ball of radius r and density ρ of material `m` touching z
/// identical balls (MODELS.md §3.3 with isotropic contact normals: per-axis stiffness
/// z(k_n + k_s)/2, rotational z k_s r²/(2D: 1, 3D: 2/3)).
fn ball_dt(sc: &Scenario, m: u16, r: f64, rho: f64) -> f64 {
    let dim = sc.dimension;
    let model = sc.table.get(m, m);
    let (kn, ks) = if dim == 2 {
        tangent_stiffness::<D2>(model, r, r, 0.01 * r)
    } else {
        tangent_stiffness::<D3>(model, r, r, 0.01 * r)
    };
    let mass = rho * fill::ball_volume(dim, r);
    let inertia = if dim == 2 { 0.5 } else { 0.4 } * mass * r * r;
    let beta = |c: DashpotCoefficients, normal: bool, k: f64| match c {
        DashpotCoefficients::None => 0.0,
        DashpotCoefficients::Ratio {
            normal: n,
            shear: s,
        } => {
            if normal {
                n
            } else {
                s
            }
        }
        DashpotCoefficients::Absolute {
            normal: n,
            shear: s,
        } => (if normal { n } else { s }) / (2.0 * (0.5 * mass * k).sqrt()).max(1e-300),
    };
    let eff = |k: f64, b: f64| k / ((1.0 + b * b).sqrt() - b).powi(2);
    let kne = eff(kn, beta(model.dashpot.coefficients, true, kn));
    let kse = if ks > 0.0 {
        eff(ks, beta(model.dashpot.coefficients, false, ks))
    } else {
        0.0
    };
    let z = coordination(dim);
    let kt = 0.5 * z * (kne + kse);
    let kr = z * kse * r * r * if dim == 2 { 1.0 } else { 2.0 / 3.0 };
    let mut dt = (mass / kt).sqrt();
    if kr > 0.0 {
        dt = dt.min((inertia / kr).sqrt());
    }
    dt
}

/// Computes the estimates; refuses a fixed timestep above the critical estimate.
pub fn derive(sc: &Scenario, inp: &Inputs) -> Result<Derived, ScenarioError> {
    let dim = sc.dimension;
    let rmin = match (&inp.balls, sc.build.radius) {
        (Some(b), _) => b.radius.iter().cloned().fold(f64::INFINITY, f64::min),
        (None, Some((lo, _))) => lo,
        _ => 1.0,
    };
    let mut mats = vec![sc.source_material];
    mats.extend(sc.layers.iter().filter_map(|l| l.material));
    let crit = mats
        .iter()
        .map(|&m| ball_dt(sc, m, rmin, sc.materials[m as usize].density.unwrap_or(1.0)))
        .fold(f64::INFINITY, f64::min);
    let body_volume = inp.body.as_ref().map(|b| b.volume());
    let ball_count = match (&inp.balls, body_volume) {
        (Some(b), _) => b.pos.len(),
        (None, Some(v)) => fill::estimate_count(&sc.build, dim, v),
        _ => 0,
    };
    let terrain_facets = match &inp.terrain {
        crate::inputs::Terrain::Lines(l) => l.iter().map(|x| x.len().saturating_sub(1)).sum(),
        crate::inputs::Terrain::Mesh(m) => m.mesh.triangles.len(),
    };
    // Per ball: the struct-of-arrays state (≈ 190 B in 2D, 300 B in 3D), Verlet pairs with
    // history (≈ 1.5 z/2 pairs × 100/150 B), wall contacts and output buffers (≈ 200 B);
    // per facet ≈ 120 B with its grid cells; doubled for the checkpoint copy in memory.
    let per_ball = if dim == 2 {
        190.0 + 3.0 * 100.0 + 200.0
    } else {
        300.0 + 4.5 * 150.0 + 200.0
    };
    let memory_bytes = (2.0 * (ball_count as f64 * per_ball + terrain_facets as f64 * 120.0))
        as u64
        + 16 * 1024 * 1024;
    let (timestep_s, fixed) = match sc.run.timestep {
        Some(dt) => (dt, true),
        None => (sc.run.safety * crit, false),
    };
    if fixed && timestep_s > crit {
        let src = Source::new(&sc.file, sc.text.clone());
        return Err(src
            .error(&KeyPath::root().key("run").key("timestep"), format!("the timestep {timestep_s:.4e} s exceeds the estimated critical timestep {crit:.4e} s (smallest ball r = {rmin} m with {} contacts); the run would be unstable", coordination(dim)))
            .hint(format!("use at most {:.3e} s, or remove `timestep` for the automatic one", 0.8 * crit)));
    }
    Ok(Derived {
        critical_timestep_s: crit,
        timestep_s,
        timestep_is_fixed: fixed,
        body_volume,
        ball_count,
        memory_bytes,
        terrain_facets,
    })
}
