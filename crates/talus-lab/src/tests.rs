//! The virtual tests: uniaxial compression (UCS), biaxial/triaxial compression with servo
//! confinement, direct shear at constant normal stress, Brazilian splitting.
//!
//! Loading is quasi-static: the platen speed is a small fraction of the elastic wave speed
//! c = √(E/ρ̄) times the expected failure strain (so the stress inhomogeneity, of order
//! ρ̄ c v / σ, stays near 1 %), and the report gives the measured platen mismatch.

use serde::Serialize;
use talus_core::{Dim, FacetMesh, Vector, Velocity, Wall};

use crate::material::Material;
use crate::specimen::{build_box, Specimen, BALL_MAT, WALL_MAT};
use crate::LabError;

/// Platen speed as a fraction of c·ε_est (see the module notes).
const QUASI_STATIC: f64 = 0.004;

/// One sample of a test curve.
#[derive(Clone, Copy, Debug, Default, Serialize, PartialEq)]
pub struct Sample {
    pub step: u64,
    pub time: f64,
    /// Axial strain, shortening positive (direct shear: shear displacement [m]).
    pub strain: f64,
    /// Mean axial stress of the two platens, compression positive (direct shear: shear
    /// stress) [Pa].
    pub stress: f64,
    /// Stress on the upper and lower platen (direct shear: upper and lower box) [Pa].
    pub stress_top: f64,
    pub stress_bottom: f64,
    /// Lateral strain, extension positive (direct shear: normal displacement of the top
    /// platen, dilation positive [m]).
    pub lateral: f64,
    /// Measured confining stress (direct shear: normal stress) [Pa].
    pub confinement: f64,
    pub intact: usize,
    pub cracks_tension: usize,
    pub cracks_shear: usize,
}

impl Sample {
    pub const HEADER: [&'static str; 11] = [
        "step",
        "time",
        "strain",
        "stress",
        "stress_top",
        "stress_bottom",
        "lateral",
        "confinement",
        "intact_bonds",
        "cracks_tension",
        "cracks_shear",
    ];
    pub fn row(&self) -> [f64; 11] {
        [
            self.step as f64,
            self.time,
            self.strain,
            self.stress,
            self.stress_top,
            self.stress_bottom,
            self.lateral,
            self.confinement,
            self.intact as f64,
            self.cracks_tension as f64,
            self.cracks_shear as f64,
        ]
    }
}

/// The result of one loading run.
#[derive(Clone, Debug, Serialize)]
pub struct Run {
    /// Target confinement or normal stress [Pa] (0 for UCS and Brazilian).
    pub target: f64,
    pub balls: usize,
    pub bonds: usize,
    /// Loading rate: platen strain rate [1/s] (direct shear: shear velocity [m/s]).
    pub rate: f64,
    pub peak: f64,
    pub peak_strain: f64,
    /// |σ_top − σ_bottom| / σ at the peak; its largest value on the loading branch between
    /// 25 % and 75 % of the peak before the first crack (the quasi-static check: crack bursts
    /// send stress waves that say nothing about the loading rate); its mean over the whole
    /// branch from 25 % to the peak.
    pub mismatch_at_peak: f64,
    pub mismatch_max: f64,
    pub mismatch_mean: f64,
    pub samples: Vec<Sample>,
    pub notes: Vec<String>,
    pub fragments: usize,
    pub largest_fragment: usize,
}

impl Run {
    fn finish(
        target: f64,
        balls: usize,
        bonds: usize,
        rate: f64,
        samples: Vec<Sample>,
        notes: Vec<String>,
    ) -> Run {
        let (mut peak, mut kp) = (f64::NEG_INFINITY, 0);
        for (k, s) in samples.iter().enumerate() {
            if s.stress > peak {
                peak = s.stress;
                kp = k;
            }
        }
        let mis = |s: &Sample| (s.stress_top - s.stress_bottom).abs() / s.stress.abs().max(1e-300);
        let mismatch_at_peak = samples.get(kp).map(mis).unwrap_or(0.0);
        let pre = &samples[..=kp.min(samples.len().saturating_sub(1))];
        let loading: Vec<&Sample> = pre.iter().filter(|s| s.stress >= 0.25 * peak).collect();
        let mismatch_max = loading
            .iter()
            .filter(|s| s.stress <= 0.75 * peak && s.cracks_tension + s.cracks_shear == 0)
            .map(|s| mis(s))
            .fold(0.0, f64::max);
        let mismatch_mean =
            loading.iter().map(|s| mis(s)).sum::<f64>() / loading.len().max(1) as f64;
        Run {
            target,
            balls,
            bonds,
            rate,
            peak,
            peak_strain: samples.get(kp).map(|s| s.strain).unwrap_or(0.0),
            mismatch_at_peak,
            mismatch_max,
            mismatch_mean,
            samples,
            notes,
            fragments: 0,
            largest_fragment: 0,
        }
    }

    /// Pre-peak samples with stress in [lo, hi] × peak (the elastic range).
    pub fn elastic_range(&self, lo: f64, hi: f64) -> Vec<Sample> {
        self.samples
            .iter()
            .take_while(|s| s.strain <= self.peak_strain)
            .filter(|s| s.stress >= lo * self.peak && s.stress <= hi * self.peak)
            .copied()
            .collect()
    }

    /// Mean stress over the last `frac` of the curve (residual strength).
    pub fn residual(&self, frac: f64) -> f64 {
        let Some(last) = self.samples.last() else {
            return 0.0;
        };
        let x0 = last.strain * (1.0 - frac);
        let v: Vec<f64> = self
            .samples
            .iter()
            .filter(|s| s.strain >= x0)
            .map(|s| s.stress)
            .collect();
        v.iter().sum::<f64>() / v.len().max(1) as f64
    }
}

/// Least-squares line y = a x + b: (a, b).
pub fn fit_line(pts: &[(f64, f64)]) -> (f64, f64) {
    let n = pts.len() as f64;
    if pts.len() < 2 {
        return (f64::NAN, f64::NAN);
    }
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / n;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / n;
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let a = sxy / sxx;
    (a, my - a * mx)
}

/// Mohr–Coulomb cohesion c [Pa] and friction angle φ [degrees] from peak principal stresses
/// (σ3, σ1): σ1 = N σ3 + 2c√N with N = tan²(45° + φ/2).
pub fn mohr_coulomb_principal(pts: &[(f64, f64)]) -> (f64, f64) {
    let (nphi, b) = fit_line(pts);
    let phi = 2.0 * nphi.sqrt().atan().to_degrees() - 90.0;
    (b / (2.0 * nphi.sqrt()), phi)
}

/// Mohr–Coulomb c [Pa] and φ [degrees] from (σ_n, τ) pairs: τ = c + σ_n tan φ.
pub fn mohr_coulomb_shear(pts: &[(f64, f64)]) -> (f64, f64) {
    let (t, c) = fit_line(pts);
    (c, t.atan().to_degrees())
}

fn wave_speed(m: &Material, dim: usize) -> f64 {
    let n = if dim == 2 {
        m.particles.porosity_2d
    } else {
        m.particles.porosity_3d
    };
    let e = m
        .contact
        .emod
        .max(m.bond.modulus_scale(m.contact.emod, m.r_mean()));
    (e / (m.particles.density * (1.0 - n))).sqrt()
}

fn default_size<D: Dim>(m: &Material, aspect: f64) -> [f64; 3] {
    let w = m
        .specimen
        .width
        .unwrap_or(m.particles.radius_min * if D::N == 2 { 80.0 } else { 24.0 });
    let mut s = [w, w, w];
    s[D::N - 1] = w * aspect;
    if D::N == 2 {
        s[2] = 1.0;
    }
    s
}

/// Balls within 1.5 R_max of the two lateral faces of each lateral axis (the extreme ball
/// surfaces): (axis, lower band, upper band).
fn lateral_bands<D: Dim>(s: &Specimen<D>) -> Vec<(usize, Vec<usize>, Vec<usize>)> {
    let b = &s.world.balls;
    (0..D::N - 1)
        .map(|a| {
            let x0 = (0..b.len())
                .map(|i| b.pos[i].comp(a) - b.radius[i])
                .fold(f64::INFINITY, f64::min);
            let x1 = (0..b.len())
                .map(|i| b.pos[i].comp(a) + b.radius[i])
                .fold(f64::NEG_INFINITY, f64::max);
            let lo = (0..b.len())
                .filter(|&i| b.pos[i].comp(a) - x0 < 1.5 * s.rmax)
                .collect();
            let hi = (0..b.len())
                .filter(|&i| x1 - b.pos[i].comp(a) < 1.5 * s.rmax)
                .collect();
            (a, lo, hi)
        })
        .collect()
}

fn band_width<D: Dim>(s: &Specimen<D>, a: usize, lo: &[usize], hi: &[usize]) -> f64 {
    let p = &s.world.balls.pos;
    let m = |v: &[usize]| v.iter().map(|&i| p[i].comp(a)).sum::<f64>() / v.len().max(1) as f64;
    m(hi) - m(lo)
}

/// Move a wall out of reach (a wall removed without renumbering the others).
fn park_wall<D: Dim>(s: &mut Specimen<D>, a: usize, upper: bool) {
    let w = if upper { s.hi[a] } else { s.lo[a] };
    let far = 1e3 * s.size[a].max(s.rmax);
    s.world.walls[w]
        .displacement
        .set_comp(a, if upper { far } else { -far });
    s.world.walls[w].motion.velocity = Velocity::Constant(D::Vector::ZERO);
    s.world.invalidate();
}

/// Place the wall bounding axis a at coordinate x.
fn place_wall<D: Dim>(s: &mut Specimen<D>, a: usize, upper: bool, x: f64) {
    let (w, x0) = if upper {
        (s.hi[a], s.bounds[a].1)
    } else {
        (s.lo[a], s.bounds[a].0)
    };
    s.world.walls[w].displacement.set_comp(a, x - x0);
    s.world.invalidate();
}

struct AxialLoad {
    /// Platen speed (each platen) [m/s].
    speed: f64,
    /// Lateral servo stress [Pa], if any.
    confinement: Option<f64>,
    /// Fixed loading area [m²] (None: the current face area of the box).
    area: Option<f64>,
    stop_fraction: f64,
    /// A fall of the stress below `stop_fraction` of the peak ends the test only once this
    /// many bonds have broken (0: at once). Below that count the fall is a local failure
    /// (a rim ball or wedge giving way under a platen), after which the platen meets the
    /// specimen again and the load climbs back.
    failure_cracks: u64,
    max_strain: f64,
    /// Expected failure strain (for the sampling interval).
    strain_est: f64,
    /// Measure lateral strain from ball bands.
    bands: bool,
}

fn load_axially<D: Dim>(
    s: &mut Specimen<D>,
    m: &Material,
    l: &AxialLoad,
) -> Result<Vec<Sample>, LabError> {
    let a = D::N - 1;
    let h0 = s.length(a);
    let bands = if l.bands { lateral_bands(s) } else { vec![] };
    let w0: Vec<f64> = bands
        .iter()
        .map(|(ax, lo, hi)| band_width(s, *ax, lo, hi))
        .collect();
    s.world.prime_now()?;
    let dt = s.world.dt;
    let steps_est = (l.strain_est * h0 / (2.0 * l.speed * dt)).max(1.0);
    let every = ((steps_est / 300.0) as u64).max(1);
    let kw = s.kn_wall(m);
    let mut samples = Vec::new();
    let mut peak = 0.0f64;
    let t0 = s.world.time;
    let max_steps = (50.0 * steps_est) as u64 + 10_000;
    for step in 0..max_steps {
        s.set_wall_speed(a, false, l.speed);
        s.set_wall_speed(a, true, l.speed);
        if let Some(sig3) = l.confinement {
            for ax in 0..D::N - 1 {
                let area = s.face_area(ax);
                for upper in [false, true] {
                    let v = s.servo_speed(ax, upper, sig3, area, kw);
                    s.set_wall_speed(ax, upper, v);
                }
            }
        }
        s.world.step()?;
        if step % every != 0 {
            continue;
        }
        let area = l.area.unwrap_or_else(|| s.face_area(a));
        let st = s.wall_stress(a, true, area);
        let sb = s.wall_stress(a, false, area);
        let stress = 0.5 * (st + sb);
        let strain = (h0 - s.length(a)) / h0;
        let lateral = if bands.is_empty() {
            if l.confinement.is_some() {
                (0..D::N - 1)
                    .map(|ax| (s.length(ax) - s.size[ax]) / s.size[ax])
                    .sum::<f64>()
                    / (D::N - 1) as f64
            } else {
                0.0
            }
        } else {
            bands
                .iter()
                .zip(&w0)
                .map(|((ax, lo, hi), w)| (band_width(s, *ax, lo, hi) - w) / w)
                .sum::<f64>()
                / bands.len() as f64
        };
        let confinement = if l.confinement.is_some() {
            let mut acc = 0.0;
            for ax in 0..D::N - 1 {
                let ar = s.face_area(ax);
                acc += 0.5 * (s.wall_stress(ax, false, ar) + s.wall_stress(ax, true, ar));
            }
            acc / (D::N - 1) as f64
        } else {
            0.0
        };
        let c = s.world.bond_counts();
        samples.push(Sample {
            step: s.world.steps,
            time: s.world.time - t0,
            strain,
            stress,
            stress_top: st,
            stress_bottom: sb,
            lateral,
            confinement,
            intact: c.intact,
            cracks_tension: c.broken_tension,
            cracks_shear: c.broken_shear,
        });
        let dev = stress - l.confinement.unwrap_or(0.0);
        peak = peak.max(dev);
        let failed = (c.broken_tension + c.broken_shear) as u64 >= l.failure_cracks;
        if (peak > 0.0 && dev < l.stop_fraction * peak && strain > 0.0 && failed)
            || strain > l.max_strain
        {
            break;
        }
    }
    s.stop_walls();
    Ok(samples)
}

fn fragment_stats<D: Dim>(s: &Specimen<D>, run: &mut Run) {
    let f = s.world.fragments();
    run.fragments = f.sorted(2).len();
    run.largest_fragment = f.balls.iter().copied().max().unwrap_or(0);
}

/// Uniaxial compression: seat, bond, remove the lateral walls, compress between frictionless
/// platens. Returns the run and the specimen (for output).
pub fn ucs<D: Dim>(m: &Material) -> Result<(Run, Specimen<D>), LabError> {
    let size = default_size::<D>(m, m.specimen.aspect.unwrap_or(2.0));
    let strength = m.bond.strength_scale(m.r_mean(), D::N);
    let modulus = m.bond.modulus_scale(m.contact.emod, m.r_mean());
    let seat = m.test.seat_stress.unwrap_or(1e-3 * strength);
    let mut s = build_box::<D>(m, size, m.specimen.seed, seat)?;
    let bonds = s.bond(m, m.specimen.seed)?;
    for a in 0..D::N - 1 {
        park_wall(&mut s, a, false);
        park_wall(&mut s, a, true);
    }
    let eps = strength / modulus;
    let a = D::N - 1;
    let speed = platen_speed::<D>(m, eps, s.length(a));
    let area: f64 = (0..D::N - 1).map(|b| s.size[b]).product();
    let load = AxialLoad {
        speed,
        confinement: None,
        area: Some(area),
        stop_fraction: m.test.stop_fraction.unwrap_or(0.7),
        failure_cracks: 0,
        max_strain: m.test.max_strain.unwrap_or(20.0 * eps),
        strain_est: eps,
        bands: true,
    };
    let h0 = s.length(a);
    let samples = load_axially(&mut s, m, &load)?;
    let mut run = Run::finish(
        0.0,
        s.world.balls.len(),
        bonds,
        2.0 * speed / h0,
        samples,
        s.log.clone(),
    );
    fragment_stats(&s, &mut run);
    Ok((run, s))
}

fn platen_speed<D: Dim>(m: &Material, eps: f64, h0: f64) -> f64 {
    match m.test.strain_rate {
        Some(r) => 0.5 * r * h0,
        None => QUASI_STATIC * wave_speed(m, D::N) * eps,
    }
}

/// Uniaxial results: UCS, Young's modulus and Poisson's ratio.
#[derive(Clone, Debug, Serialize)]
pub struct UcsSummary {
    pub test: &'static str,
    pub dimension: usize,
    pub material: String,
    /// Uniaxial compressive strength [Pa].
    pub ucs: f64,
    /// Young's modulus: slope of stress–strain between 10 % and 50 % of the peak [Pa].
    pub young: f64,
    /// Poisson's ratio over the same range.
    pub poisson: f64,
    pub run: RunSummary,
}

/// Scalars of a run (the samples go to the CSV).
#[derive(Clone, Debug, Serialize)]
pub struct RunSummary {
    pub target: f64,
    pub balls: usize,
    pub bonds: usize,
    pub rate: f64,
    pub peak: f64,
    pub peak_strain: f64,
    pub mismatch_at_peak: f64,
    pub mismatch_max: f64,
    pub mismatch_mean: f64,
    pub cracks_tension: usize,
    pub cracks_shear: usize,
    pub breakage_ratio: f64,
    pub fragments: usize,
    pub largest_fragment: usize,
    pub steps: u64,
    pub notes: Vec<String>,
}

impl RunSummary {
    pub fn of(r: &Run) -> Self {
        let last = r.samples.last().copied().unwrap_or_default();
        RunSummary {
            target: r.target,
            balls: r.balls,
            bonds: r.bonds,
            rate: r.rate,
            peak: r.peak,
            peak_strain: r.peak_strain,
            mismatch_at_peak: r.mismatch_at_peak,
            mismatch_max: r.mismatch_max,
            mismatch_mean: r.mismatch_mean,
            cracks_tension: last.cracks_tension,
            cracks_shear: last.cracks_shear,
            breakage_ratio: if r.bonds > 0 {
                (last.cracks_tension + last.cracks_shear) as f64 / r.bonds as f64
            } else {
                0.0
            },
            fragments: r.fragments,
            largest_fragment: r.largest_fragment,
            steps: last.step,
            notes: r.notes.clone(),
        }
    }
}

pub fn ucs_summary<D: Dim>(m: &Material, run: &Run) -> UcsSummary {
    let el = run.elastic_range(0.1, 0.5);
    let (young, _) = fit_line(&el.iter().map(|s| (s.strain, s.stress)).collect::<Vec<_>>());
    let (nu, _) = fit_line(&el.iter().map(|s| (s.strain, s.lateral)).collect::<Vec<_>>());
    UcsSummary {
        test: "ucs",
        dimension: D::N,
        material: m.name.clone(),
        ucs: run.peak,
        young,
        poisson: nu,
        run: RunSummary::of(run),
    }
}

/// Biaxial (2D) / triaxial (3D) compression at each confinement: seat at σ3 with servo
/// walls, bond, then compress axially while the lateral walls hold σ3.
pub fn biaxial<D: Dim>(m: &Material) -> Result<Vec<(Run, Specimen<D>)>, LabError> {
    let conf = m
        .test
        .confinement
        .clone()
        .unwrap_or_else(|| vec![100e3, 200e3, 300e3]);
    let strength = m.bond.strength_scale(m.r_mean(), D::N);
    let modulus = m
        .bond
        .modulus_scale(m.contact.emod, m.r_mean())
        .min(m.contact.emod);
    let size = default_size::<D>(m, m.specimen.aspect.unwrap_or(2.0));
    let mut out = Vec::new();
    for &s3 in &conf {
        let mut s = build_box::<D>(m, size, m.specimen.seed, s3)?;
        let bonds = s.bond(m, m.specimen.seed)?;
        let eps = (strength + 3.0 * s3) / modulus;
        let a = D::N - 1;
        let h0 = s.length(a);
        let speed = platen_speed::<D>(m, eps, h0);
        let load = AxialLoad {
            speed,
            confinement: Some(s3),
            area: None,
            stop_fraction: m.test.stop_fraction.unwrap_or(0.8),
            failure_cracks: 0,
            // Soil-like curves plateau: stop at 10 ε_est (at most 3 %) unless told otherwise.
            max_strain: m.test.max_strain.unwrap_or((10.0 * eps).min(0.03)),
            strain_est: eps,
            bands: false,
        };
        let samples = load_axially(&mut s, m, &load)?;
        let mut run = Run::finish(
            s3,
            s.world.balls.len(),
            bonds,
            2.0 * speed / h0,
            samples,
            s.log.clone(),
        );
        fragment_stats(&s, &mut run);
        out.push((run, s));
    }
    Ok(out)
}

#[derive(Clone, Debug, Serialize)]
pub struct BiaxialSummary {
    pub test: &'static str,
    pub dimension: usize,
    pub material: String,
    /// Per confinement: (σ3 [Pa], peak σ1 [Pa], peak deviator σ1 − σ3 [Pa]).
    pub peaks: Vec<(f64, f64, f64)>,
    /// Mohr–Coulomb fit of the peaks.
    pub cohesion: f64,
    pub friction_angle: f64,
    pub runs: Vec<RunSummary>,
}

pub fn biaxial_summary<D: Dim>(m: &Material, runs: &[Run]) -> BiaxialSummary {
    let pts: Vec<(f64, f64)> = runs.iter().map(|r| (r.target, r.peak)).collect();
    let (c, phi) = if pts.len() >= 2 {
        mohr_coulomb_principal(&pts)
    } else {
        (f64::NAN, f64::NAN)
    };
    BiaxialSummary {
        test: if D::N == 2 { "biaxial" } else { "triaxial" },
        dimension: D::N,
        material: m.name.clone(),
        peaks: runs
            .iter()
            .map(|r| (r.target, r.peak, r.peak - r.target))
            .collect(),
        cohesion: c,
        friction_angle: phi,
        runs: runs.iter().map(RunSummary::of).collect(),
    }
}

/// Half the loading angle of the flattened Brazilian disc [degrees]: two flats of width
/// D sin α carry the platens, so that the load enters through several balls instead of the
/// one or two rim balls of a round disc, which crush first (the failure then starts at the
/// platen, not at the centre). For 2α = 20° the standard formula σ_t = 2F/(πDt) holds within
/// a few per cent (Wang et al. 2004, flattened Brazilian disc).
pub const FLAT_HALF_ANGLE: f64 = 10.0;

/// Disc diameter of the Brazilian test: `specimen.width`, or 100 R_min (2D), 30 R_min (3D).
pub fn brazilian_diameter<D: Dim>(m: &Material) -> f64 {
    m.specimen
        .width
        .unwrap_or(m.particles.radius_min * if D::N == 2 { 100.0 } else { 30.0 })
}

/// The bonds that must have broken before a fall of the Brazilian load counts as the disc's
/// failure: a third of the balls along the loaded diameter. The splitting crack breaks about
/// one bond per ball it passes; a fall with fewer cracks is a ball or a wedge under a platen
/// giving way (on a disc of 40 R_min, a third of the packings lost their load after one
/// broken bond at 2–19 MPa, and split at 36–38 MPa when loaded on).
pub fn brazilian_failure_cracks(m: &Material, dia: f64) -> u64 {
    (dia / (2.0 * m.r_mean()) / 3.0).ceil() as u64
}

/// Brazilian test: a disc (2D) or a disc of thickness D/2 (3D, axis along y) with two small
/// flats ([`FLAT_HALF_ANGLE`]) cut from a seated block, bonded, split between two flat
/// platens with the ball friction. σ_t = 2F/(πDt).
pub fn brazilian<D: Dim>(m: &Material) -> Result<(Run, Specimen<D>), LabError> {
    let dia = brazilian_diameter::<D>(m);
    let mut size = [dia; 3];
    if D::N == 3 {
        size[1] = 0.5 * dia;
    } else {
        size[2] = 1.0;
    }
    let strength = m.bond.strength_scale(m.r_mean(), D::N);
    let modulus = m.bond.modulus_scale(m.contact.emod, m.r_mean());
    let seat = m.test.seat_stress.unwrap_or(1e-3 * strength);
    let mut s = build_box::<D>(m, size, m.specimen.seed, seat)?;
    let a = D::N - 1;
    let c = 0.5 * dia;
    let keep: Vec<bool> = s
        .world
        .balls
        .pos
        .iter()
        .zip(&s.world.balls.radius)
        .map(|(p, r)| {
            let inside = ((p.comp(0) - c).powi(2) + (p.comp(a) - c).powi(2)).sqrt() + r <= c;
            inside && (p.comp(a) - c).abs() + r <= c * FLAT_HALF_ANGLE.to_radians().cos()
        })
        .collect();
    s.world.retain_balls(&keep);
    s.bond(m, m.specimen.seed)?;
    // The disc is the largest bonded fragment: loose balls on its rim would otherwise take the
    // platen load by wedging (P&C 2004 remove such floaters).
    let f = s.world.fragments();
    let big = f.sorted(1).first().map(|x| x.0 as u32).unwrap_or(0);
    let keep: Vec<bool> = f.label.iter().map(|&l| l == big).collect();
    let removed = s.world.retain_balls(&keep);
    let bonds = s.world.bond_counts().intact;
    s.log.push(format!(
        "{removed} balls outside the largest bonded fragment removed"
    ));
    for ax in 0..D::N - 1 {
        park_wall(&mut s, ax, false);
        park_wall(&mut s, ax, true);
    }
    let b = &s.world.balls;
    let bottom = (0..b.len())
        .map(|i| b.pos[i].comp(a) - b.radius[i])
        .fold(f64::INFINITY, f64::min);
    let top = (0..b.len())
        .map(|i| b.pos[i].comp(a) + b.radius[i])
        .fold(f64::NEG_INFINITY, f64::max);
    place_wall(&mut s, a, false, bottom);
    place_wall(&mut s, a, true, top);
    // Frictional platens: with frictionless ones the few rim balls they touch are rarely
    // aligned and the disc turns instead of splitting.
    let mut wm = *s.world.models.get(BALL_MAT, WALL_MAT);
    wm.friction = m.contact.friction;
    s.world.models.set(BALL_MAT, WALL_MAT, wm);
    let thickness = if D::N == 3 { size[1] } else { 1.0 };
    // Report σ_t = 2F/(πDt) as the "stress": area = πDt/2.
    let area = 0.5 * std::f64::consts::PI * dia * thickness;
    let eps = 0.25 * strength / modulus;
    let speed = platen_speed::<D>(m, eps, dia);
    let load = AxialLoad {
        speed,
        confinement: None,
        area: Some(area),
        stop_fraction: m.test.stop_fraction.unwrap_or(0.7),
        failure_cracks: brazilian_failure_cracks(m, dia),
        max_strain: m.test.max_strain.unwrap_or(40.0 * eps),
        strain_est: eps,
        bands: false,
    };
    let h0 = s.length(a);
    let samples = load_axially(&mut s, m, &load)?;
    let mut run = Run::finish(
        0.0,
        s.world.balls.len(),
        bonds,
        2.0 * speed / h0,
        samples,
        s.log.clone(),
    );
    fragment_stats(&s, &mut run);
    Ok((run, s))
}

#[derive(Clone, Debug, Serialize)]
pub struct BrazilianSummary {
    pub test: &'static str,
    pub dimension: usize,
    pub material: String,
    /// Tensile strength 2F_peak/(πDt) [Pa].
    pub tensile_strength: f64,
    pub diameter: f64,
    pub run: RunSummary,
}

pub fn brazilian_summary<D: Dim>(m: &Material, run: &Run, dia: f64) -> BrazilianSummary {
    BrazilianSummary {
        test: "brazilian",
        dimension: D::N,
        material: m.name.clone(),
        tensile_strength: run.peak,
        diameter: dia,
        run: RunSummary::of(run),
    }
}

/// A finite wall normal to axis 0 at x, spanning [z0, z1] on the vertical axis (and the
/// whole depth in 3D): a segment in 2D, two triangles in 3D.
fn side_wall<D: Dim>(
    name: &str,
    x: f64,
    z0: f64,
    z1: f64,
    depth: (f64, f64),
) -> Result<Wall<D>, LabError> {
    let a = D::N - 1;
    let pt = |z: f64, y: f64| {
        let mut v = [0.0; 3];
        v[0] = x;
        v[a] = z;
        if D::N == 3 {
            v[1] = y;
        }
        D::Vector::from3(v)
    };
    let w = if D::N == 2 {
        let mesh = FacetMesh::new(vec![pt(z0, 0.0), pt(z1, 0.0)], vec![D::facet_from(&[0, 1])])
            .map_err(LabError::Material)?;
        Wall::mesh(name, mesh, WALL_MAT)
    } else {
        let v = vec![
            pt(z0, depth.0),
            pt(z0, depth.1),
            pt(z1, depth.1),
            pt(z1, depth.0),
        ];
        let f = vec![D::facet_from(&[0, 1, 2]), D::facet_from(&[0, 2, 3])];
        Wall::mesh(
            name,
            FacetMesh::new(v, f).map_err(LabError::Material)?,
            WALL_MAT,
        )
    };
    Ok(w)
}

/// Direct shear at constant normal stress: a box split at mid-height; the upper half (side
/// walls) moves along x while a servo-controlled top platen holds σ_n. With a `[joint]` in
/// the material, a smooth joint is installed along the shear plane.
pub fn direct_shear<D: Dim>(m: &Material) -> Result<Vec<(Run, Specimen<D>)>, LabError> {
    let normals = m
        .test
        .normal_stress
        .clone()
        .unwrap_or_else(|| vec![100e3, 200e3, 300e3]);
    let size = default_size::<D>(m, m.specimen.aspect.unwrap_or(0.5));
    let strength = m.bond.strength_scale(m.r_mean(), D::N);
    let modulus = m
        .bond
        .modulus_scale(m.contact.emod, m.r_mean())
        .min(m.contact.emod);
    let mut out = Vec::new();
    for &sn in &normals {
        let mut s = build_box::<D>(m, size, m.specimen.seed, sn)?;
        let bonds = s.bond(m, m.specimen.seed)?;
        let a = D::N - 1;
        let (z0, z1) = (s.wall_coord(a, false), s.wall_coord(a, true));
        let zm = 0.5 * (z0 + z1);
        let (x0, x1) = (s.wall_coord(0, false), s.wall_coord(0, true));
        let depth = if D::N == 3 {
            (
                s.wall_coord(1, false) - s.rmax,
                s.wall_coord(1, true) + s.rmax,
            )
        } else {
            (0.0, 0.0)
        };
        let mut notes = s.log.clone();
        if let Some(j) = &m.joint {
            let mut point = [0.0; 3];
            point[0] = 0.5 * (x0 + x1);
            point[a] = zm;
            let set =
                talus_core::contact::joint::JointSet::<D>::plane(0.0, 0.0, D::Vector::from3(point));
            let nj = s
                .world
                .install_joints(&set, &j.params(), 0.05 * s.rmin, None)
                .map_err(LabError::Material)?;
            notes.push(format!(
                "smooth joint on the shear plane: {} contacts ({} bonds replaced)",
                nj.joints, nj.replaced_bonds
            ));
        }
        if m.joint.is_some() {
            // Balls across a smooth joint may overlap and slide past each other (MODELS.md
            // §6); the overlap guard (which does not tell joint pairs apart) must allow it.
            s.world.max_overlap_ratio = s.world.max_overlap_ratio.max(2.5);
        }
        park_wall(&mut s, 0, false);
        park_wall(&mut s, 0, true);
        let margin = 2.0 * s.rmax;
        let base = s.world.walls.len();
        // A gap of 2 R_max between the halves, as in a real shear box: otherwise the wall ends
        // catch the balls straddling the shear plane and the box jams.
        let half_gap = s.rmax;
        s.world.walls.push(side_wall::<D>(
            "lower-left",
            x0,
            z0 - margin,
            zm - half_gap,
            depth,
        )?);
        s.world.walls.push(side_wall::<D>(
            "lower-right",
            x1,
            z0 - margin,
            zm - half_gap,
            depth,
        )?);
        s.world.walls.push(side_wall::<D>(
            "upper-left",
            x0,
            zm + half_gap,
            z1 + (z1 - z0),
            depth,
        )?);
        s.world.walls.push(side_wall::<D>(
            "upper-right",
            x1,
            zm + half_gap,
            z1 + (z1 - z0),
            depth,
        )?);
        s.world.invalidate();
        let length = x1 - x0;
        let area = length * if D::N == 3 { s.length(1) } else { 1.0 };
        let eps = (strength + sn) / modulus;
        let max_u = m.test.max_strain.unwrap_or(0.05) * length;
        s.world.prime_now()?;
        let dt = s.world.dt;
        // Shear speed: quasi-static up to the peak as for a platen, but the whole shear
        // displacement in no fewer than SHEAR_STEPS cycles (the residual branch is
        // insensitive to the rate, and a quasi-static speed would need millions of cycles).
        const SHEAR_STEPS: f64 = 150_000.0;
        let speed = match m.test.strain_rate {
            Some(r) => r * length,
            None => (QUASI_STATIC * wave_speed(m, D::N) * eps).max(max_u / (SHEAR_STEPS * dt)),
        };
        let mut ux = D::Vector::ZERO;
        ux.set_comp(0, speed);
        for k in 2..4 {
            s.world.walls[base + k].motion.velocity = Velocity::Constant(ux);
        }
        let steps_max = (max_u / (speed * dt)) as u64 + 1;
        let every = (steps_max / 400).max(1);
        let kw = s.kn_wall(m);
        let ztop0 = s.wall_coord(a, true);
        let t0 = s.world.time;
        let mut samples = Vec::new();
        for step in 0..steps_max {
            let v = s.servo_speed(a, true, sn, area, kw);
            s.set_wall_speed(a, true, v);
            s.world.step()?;
            if step % every != 0 {
                continue;
            }
            let w = &s.world.walls;
            let upper = -(w[base + 2].force.comp(0) + w[base + 3].force.comp(0)) / area;
            let lower = (w[base].force.comp(0) + w[base + 1].force.comp(0)) / area;
            let c = s.world.bond_counts();
            samples.push(Sample {
                step: s.world.steps,
                time: s.world.time - t0,
                strain: speed * (s.world.time - t0),
                stress: 0.5 * (upper + lower),
                stress_top: upper,
                stress_bottom: lower,
                lateral: s.wall_coord(a, true) - ztop0,
                confinement: s.wall_stress(a, true, area),
                intact: c.intact,
                cracks_tension: c.broken_tension,
                cracks_shear: c.broken_shear,
            });
        }
        s.stop_walls();
        let mut run = Run::finish(sn, s.world.balls.len(), bonds, speed, samples, notes);
        fragment_stats(&s, &mut run);
        out.push((run, s));
    }
    Ok(out)
}

#[derive(Clone, Debug, Serialize)]
pub struct ShearSummary {
    pub test: &'static str,
    pub dimension: usize,
    pub material: String,
    pub jointed: bool,
    /// Per normal stress: (σ_n [Pa], peak τ [Pa], residual τ [Pa], mean over the last 20 %).
    pub strengths: Vec<(f64, f64, f64)>,
    pub peak_cohesion: f64,
    pub peak_friction_angle: f64,
    pub residual_cohesion: f64,
    pub residual_friction_angle: f64,
    pub runs: Vec<RunSummary>,
}

pub fn shear_summary<D: Dim>(m: &Material, runs: &[Run]) -> ShearSummary {
    let strengths: Vec<(f64, f64, f64)> = runs
        .iter()
        .map(|r| (r.target, r.peak, r.residual(0.2)))
        .collect();
    let (pc, pf) = if runs.len() >= 2 {
        mohr_coulomb_shear(&strengths.iter().map(|s| (s.0, s.1)).collect::<Vec<_>>())
    } else {
        (f64::NAN, f64::NAN)
    };
    let (rc, rf) = if runs.len() >= 2 {
        mohr_coulomb_shear(&strengths.iter().map(|s| (s.0, s.2)).collect::<Vec<_>>())
    } else {
        (f64::NAN, f64::NAN)
    };
    ShearSummary {
        test: "shear",
        dimension: D::N,
        material: m.name.clone(),
        jointed: m.joint.is_some(),
        strengths,
        peak_cohesion: pc,
        peak_friction_angle: pf,
        residual_cohesion: rc,
        residual_friction_angle: rf,
        runs: runs.iter().map(RunSummary::of).collect(),
    }
}

#[cfg(test)]
mod unit {
    use super::*;

    #[test]
    fn mohr_coulomb_fits_recover_c_and_phi() {
        let (c, phi) = (26.3e3, 21.1f64);
        let np = (45.0 + 0.5 * phi).to_radians().tan().powi(2);
        let pts: Vec<(f64, f64)> = [100e3, 200e3, 300e3]
            .iter()
            .map(|&s3| (s3, np * s3 + 2.0 * c * np.sqrt()))
            .collect();
        let (c2, phi2) = mohr_coulomb_principal(&pts);
        assert!((c2 - c).abs() < 1e-9 * c && (phi2 - phi).abs() < 1e-9 * phi);
        let pts: Vec<(f64, f64)> = [1e5, 2e5]
            .iter()
            .map(|&s| (s, c + s * phi.to_radians().tan()))
            .collect();
        let (c3, phi3) = mohr_coulomb_shear(&pts);
        assert!((c3 - c).abs() < 1e-9 * c && (phi3 - phi).abs() < 1e-9 * phi);
    }
}
