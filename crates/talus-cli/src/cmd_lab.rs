//! `talus lab ucs|biaxial|shear|brazilian MATERIAL.toml`: virtual laboratory tests of a bonded
//! material; writes a stress–strain CSV, a PNG curve, a JSON summary, the crack log, the
//! fragment sizes and VTK files of balls, bonds and cracks.

use anyhow::{bail, Context, Result};
use std::path::{Path, PathBuf};
use talus_core::{Dim, D2, D3};
use talus_lab::output::{write_crack_log, write_fragments, write_results, write_vtk};
use talus_lab::tests::{
    biaxial, biaxial_summary, brazilian, brazilian_summary, direct_shear, shear_summary, ucs,
    ucs_summary,
};
use talus_lab::Material;

#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum LabTest {
    /// Uniaxial compression: UCS, Young's modulus, Poisson's ratio.
    Ucs,
    /// Biaxial (2D) or triaxial (3D) compression at each `test.confinement`: peaks and the
    /// Mohr–Coulomb c, φ.
    Biaxial,
    /// Direct shear at each `test.normal_stress` (a `[joint]` goes on the shear plane).
    Shear,
    /// Brazilian splitting: tensile strength.
    Brazilian,
}

/// Arguments of `talus lab`.
#[derive(clap::Args, Debug)]
pub struct LabArgs {
    /// The test to run.
    #[arg(value_enum)]
    pub test: LabTest,
    /// Material file (TOML; see examples/materials).
    pub material: PathBuf,
    /// 2 (discs) or 3 (spheres).
    #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u8).range(2..=3))]
    pub dimension: u8,
    /// Output folder.
    #[arg(long, default_value = "talus-out/lab")]
    pub out: PathBuf,
    /// Override the material's seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Skip the VTK files.
    #[arg(long)]
    pub no_vtk: bool,
}

pub fn run(a: &LabArgs) -> Result<()> {
    let mut m = Material::read(&a.material)?;
    if let Some(s) = a.seed {
        m.specimen.seed = s;
    }
    let mut pool = rayon::ThreadPoolBuilder::new();
    if let Some(t) = a.threads {
        if t == 0 {
            bail!("--threads must be at least 1");
        }
        pool = pool.num_threads(t);
    }
    let pool = pool.build()?;
    pool.install(|| match a.dimension {
        2 => run_dim::<D2>(a, &m),
        _ => run_dim::<D3>(a, &m),
    })
}

fn stem_of(a: &LabArgs, m: &Material, name: &str) -> String {
    let base = a
        .material
        .file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_else(|| m.name.clone());
    format!("{base}_{name}_{}d", a.dimension)
}

fn extras<D: Dim>(
    dir: &Path,
    stem: &str,
    s: &talus_lab::specimen::Specimen<D>,
    vtk: bool,
) -> Result<Vec<PathBuf>> {
    let mut files = vec![
        write_crack_log(dir, stem, s)?,
        write_fragments(dir, stem, s)?,
    ];
    if vtk {
        files.extend(write_vtk(dir, stem, s)?.files);
    }
    Ok(files)
}

fn run_dim<D: Dim>(a: &LabArgs, m: &Material) -> Result<()> {
    let dir = &a.out;
    let t0 = std::time::Instant::now();
    let mut files = Vec::new();
    match a.test {
        LabTest::Ucs => {
            let (run, s) = ucs::<D>(m).context("UCS test")?;
            let sum = ucs_summary::<D>(m, &run);
            let stem = stem_of(a, m, "ucs");
            files.extend(
                write_results(
                    dir,
                    &stem,
                    "ucs",
                    &[&run],
                    &serde_json::to_string_pretty(&sum)?,
                )?
                .files,
            );
            files.extend(extras(dir, &stem, &s, !a.no_vtk)?);
            println!(
                "UCS ({}D, {} balls, {} bonds): {:.4} MPa",
                D::N,
                run.balls,
                run.bonds,
                sum.ucs / 1e6
            );
            println!(
                "Young's modulus: {:.4} GPa   Poisson's ratio: {:.3}",
                sum.young / 1e9,
                sum.poisson
            );
            print_run(&sum.run);
        }
        LabTest::Biaxial => {
            let out = biaxial::<D>(m).context("biaxial test")?;
            let runs: Vec<_> = out.iter().map(|x| x.0.clone()).collect();
            let sum = biaxial_summary::<D>(m, &runs);
            let stem = stem_of(a, m, sum.test);
            files.extend(
                write_results(
                    dir,
                    &stem,
                    sum.test,
                    &runs.iter().collect::<Vec<_>>(),
                    &serde_json::to_string_pretty(&sum)?,
                )?
                .files,
            );
            if let Some((_, s)) = out.last() {
                files.extend(extras(dir, &stem, s, !a.no_vtk)?);
            }
            println!("{} ({}D):", sum.test, D::N);
            for (s3, s1, q) in &sum.peaks {
                println!(
                    "  σ3 = {:>9.2} kPa   peak σ1 = {:>10.2} kPa   (σ1−σ3) = {:>10.2} kPa",
                    s3 / 1e3,
                    s1 / 1e3,
                    q / 1e3
                );
            }
            println!(
                "Mohr–Coulomb fit: c = {:.2} kPa, φ = {:.2}°",
                sum.cohesion / 1e3,
                sum.friction_angle
            );
            for r in &sum.runs {
                print_run(r);
            }
        }
        LabTest::Shear => {
            let out = direct_shear::<D>(m).context("direct shear test")?;
            let runs: Vec<_> = out.iter().map(|x| x.0.clone()).collect();
            let sum = shear_summary::<D>(m, &runs);
            let stem = stem_of(a, m, "shear");
            files.extend(
                write_results(
                    dir,
                    &stem,
                    "shear",
                    &runs.iter().collect::<Vec<_>>(),
                    &serde_json::to_string_pretty(&sum)?,
                )?
                .files,
            );
            if let Some((_, s)) = out.last() {
                files.extend(extras(dir, &stem, s, !a.no_vtk)?);
            }
            println!(
                "direct shear ({}D{}):",
                D::N,
                if sum.jointed {
                    ", smooth joint on the shear plane"
                } else {
                    ""
                }
            );
            for (sn, p, r) in &sum.strengths {
                println!(
                    "  σn = {:>9.2} kPa   peak τ = {:>9.2} kPa   residual τ = {:>9.2} kPa",
                    sn / 1e3,
                    p / 1e3,
                    r / 1e3
                );
            }
            println!(
                "peak: c = {:.2} kPa, φ = {:.2}°   residual: c = {:.2} kPa, φ = {:.2}°",
                sum.peak_cohesion / 1e3,
                sum.peak_friction_angle,
                sum.residual_cohesion / 1e3,
                sum.residual_friction_angle
            );
            for r in &sum.runs {
                print_run(r);
            }
        }
        LabTest::Brazilian => {
            let (run, s) = brazilian::<D>(m).context("Brazilian test")?;
            let dia = talus_lab::tests::brazilian_diameter::<D>(m);
            let sum = brazilian_summary::<D>(m, &run, dia);
            let stem = stem_of(a, m, "brazilian");
            files.extend(
                write_results(
                    dir,
                    &stem,
                    "brazilian",
                    &[&run],
                    &serde_json::to_string_pretty(&sum)?,
                )?
                .files,
            );
            files.extend(extras(dir, &stem, &s, !a.no_vtk)?);
            println!(
                "Brazilian tensile strength ({}D, {} balls): {:.4} MPa",
                D::N,
                run.balls,
                sum.tensile_strength / 1e6
            );
            print_run(&sum.run);
        }
    }
    println!("wall time {:.1} s; wrote:", t0.elapsed().as_secs_f64());
    for f in files {
        println!("  {}", f.display());
    }
    Ok(())
}

fn print_run(r: &talus_lab::tests::RunSummary) {
    println!(
        "  [{:.0} kPa] cracks: {} tension, {} shear (breakage ratio {:.3}); fragments ≥ 2 balls: {}; platen mismatch at peak {:.2} %; strain rate {:.3e}; {} cycles",
        r.target / 1e3,
        r.cracks_tension,
        r.cracks_shear,
        r.breakage_ratio,
        r.fragments,
        100.0 * r.mismatch_at_peak,
        r.rate,
        r.steps
    );
}
