//! `talus bench collapse`: the peers' 3D granular column collapse (shared/peers/README.md) with
//! exactly their physics, timing the main loop only; with `--dim 2`, the 2D column of
//! `bench/peers2d/` (discs of unit thickness, the same contact physics scaled to their mass).

use anyhow::{bail, Context, Result};
use std::path::PathBuf;
use std::time::Instant;
use talus_core::*;

#[derive(clap::Subcommand, Debug)]
pub enum BenchCase {
    /// Column collapse of monodisperse spheres on a floor (LAMMPS/LIGGGHTS side-by-side case).
    Collapse(CollapseArgs),
    /// A 3D parallel-bonded block crushed between platens while bonds break.
    Bonded(crate::cmd_bench_bonded::BondedArgs),
}

#[derive(clap::Args, Debug)]
pub struct CollapseArgs {
    /// Ball file: `x y z r [vx vy vz wx wy wz]` per line (SI units); with `--dim 2`,
    /// `x y r [vx vy w]`.
    #[arg(long)]
    pub input: PathBuf,
    /// 3: spheres (the peers' case); 2: discs of unit thickness (`bench/peers2d/`), with the
    /// contact stiffnesses and dashpot scaled by the disc-to-sphere mass ratio 3 / (4 r)
    /// (150 per metre for the states' r = 0.005 m), so that each contact has the 3D case's
    /// frequency and restitution. The floor is y = 0 and gravity is along −y.
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u8).range(2..=3))]
    pub dim: u8,
    /// Number of cycles to time.
    #[arg(long, default_value_t = 2000)]
    pub steps: u64,
    /// Worker threads.
    #[arg(long, default_value_t = 1)]
    pub threads: usize,
    /// Add four side walls at x, y = ±HW [m] (the peers' `box` cases); in 2D, two at x = ±HW.
    #[arg(long, value_name = "HW")]
    pub side_walls: Option<f64>,
    /// Add rolling resistance (`rrlinear`, k_r = k_s R̄²) with this coefficient μ_r: not the
    /// peers' physics (they have none to compare with), but the contact law that scenarios
    /// with rolling resistance run, timed on the same case.
    #[arg(long, value_name = "MU_R")]
    pub rolling_friction: Option<f64>,
}

pub fn run(case: &BenchCase) -> Result<()> {
    match case {
        BenchCase::Collapse(a) => collapse(a),
        BenchCase::Bonded(a) => crate::cmd_bench_bonded::run(a),
    }
}

/// The peers' contact physics: Hooke with tangential history, kt = 2/7 kn, absolute normal
/// damping, no tangential damping, friction on the total normal force, no attraction.
pub fn collapse_model() -> ContactModel {
    let kn = 1.0e5;
    ContactModel {
        normal: NormalLaw::Linear(Stiffness::Direct {
            kn,
            ks: kn * 2.0 / 7.0,
        }),
        friction: 0.5,
        friction_basis: FrictionBasis::Total,
        dashpot: Dashpot {
            coefficients: DashpotCoefficients::Absolute {
                normal: 3.48609,
                shear: 0.0,
            },
            normal_no_tension: true,
            shear_slip_limited: false,
        },
        rolling_friction: 0.0,
        lin_mode: LinMode::Absolute,
        activation_correction: false,
    }
}

/// The 2D column's contact physics: [`collapse_model`]'s stiffnesses and dashpot times the
/// mass of a disc of unit thickness over that of a sphere of the same radius and density,
/// πr²ρ / (4/3 πr³ρ) = 3 / (4r) with r = 0.005 m: every contact's natural frequency
/// √(k/m*) and damping ratio c / (2√(k m*)) are then the 3D case's (e = 0.5 between discs).
pub fn collapse_model_2d() -> ContactModel {
    const MASS_RATIO: f64 = 150.0;
    let mut m = collapse_model();
    if let NormalLaw::Linear(Stiffness::Direct { kn, ks }) = &mut m.normal {
        *kn *= MASS_RATIO;
        *ks *= MASS_RATIO;
    }
    if let DashpotCoefficients::Absolute { normal, .. } = &mut m.dashpot.coefficients {
        *normal *= MASS_RATIO;
    }
    m
}

fn collapse(a: &CollapseArgs) -> Result<()> {
    if a.threads == 0 {
        bail!("--threads must be at least 1");
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(a.threads)
        .build()?;
    let base = if a.dim == 2 {
        collapse_model_2d()
    } else {
        collapse_model()
    };
    let model = match a.rolling_friction {
        None => base,
        Some(mu_r) if mu_r.is_finite() && mu_r > 0.0 => base.with_rolling(mu_r),
        Some(mu_r) => bail!("--rolling-friction must be a positive coefficient, got {mu_r}"),
    };
    if let Some(hw) = a.side_walls {
        if hw.is_nan() || hw <= 0.0 {
            bail!("--side-walls must be a positive half width in metres, got {hw}");
        }
    }
    if a.dim == 2 {
        let w = column_2d(a, model)?;
        return time_column(w, a, &pool);
    }
    let records = talus_io::balls::read_balls_3d(&a.input)?;
    let mut w = column_world::<D3>(model, DVec3::new(0.0, 0.0, -9.81));
    for k in 0..records.pos.len() {
        w.balls.add(
            DVec3::from_array(records.pos[k]),
            records.radius[k],
            2500.0,
            0,
        );
        if let Some(v) = &records.vel {
            w.balls.vel[k] = DVec3::from_array(v[k]);
        }
        if let Some(s) = &records.spin {
            w.balls.spin[k] = DVec3::from_array(s[k]);
        }
    }
    // The balls hold the state now: the parsed columns (7 MiB for 100k balls with
    // velocities) are not kept through the run.
    drop(records);
    w.walls.push(Wall::plane("floor", DVec3::ZERO, DVec3::Z, 0));
    if let Some(hw) = a.side_walls {
        w.walls
            .push(Wall::plane("x-", DVec3::new(-hw, 0.0, 0.0), DVec3::X, 0));
        w.walls
            .push(Wall::plane("x+", DVec3::new(hw, 0.0, 0.0), -DVec3::X, 0));
        w.walls
            .push(Wall::plane("y-", DVec3::new(0.0, -hw, 0.0), DVec3::Y, 0));
        w.walls
            .push(Wall::plane("y+", DVec3::new(0.0, hw, 0.0), -DVec3::Y, 0));
    }
    time_column(w, a, &pool)
}

/// The world of either column: the peers' timestep, skin and settings, gravity `g`.
fn column_world<D: Dim>(model: ContactModel, g: D::Vector) -> World<D> {
    let mut w = World::<D>::new(ContactTable::uniform(1, model));
    w.timestep = Timestep::Fixed(1.0e-5);
    w.skin = 0.002;
    w.gravity = g;
    w.max_overlap_ratio = 0.5;
    w.reorder_interval = 20;
    // The peers do not measure unbalanced forces; neither does the timed loop.
    w.track_ratios = false;
    w
}

/// The 2D column: discs of unit thickness from `x y r [vx vy w]`, the floor y = 0 and, with
/// `--side-walls`, walls at x = ±HW.
fn column_2d(a: &CollapseArgs, model: ContactModel) -> Result<World<D2>> {
    let records = talus_io::balls::read_balls_2d(&a.input)?;
    let mut w = column_world::<D2>(model, DVec2::new(0.0, -9.81));
    for k in 0..records.pos.len() {
        w.balls.add(
            DVec2::from_array(records.pos[k]),
            records.radius[k],
            2500.0,
            0,
        );
        if let Some(v) = &records.vel {
            w.balls.vel[k] = DVec2::from_array(v[k]);
        }
        if let Some(s) = &records.spin {
            w.balls.spin[k] = s[k];
        }
    }
    drop(records);
    w.walls.push(Wall::plane("floor", DVec2::ZERO, DVec2::Y, 0));
    if let Some(hw) = a.side_walls {
        w.walls
            .push(Wall::plane("x-", DVec2::new(-hw, 0.0), DVec2::X, 0));
        w.walls
            .push(Wall::plane("x+", DVec2::new(hw, 0.0), -DVec2::X, 0));
    }
    Ok(w)
}

/// Times the column's main loop after its set-up and prints the benchmark's lines.
fn time_column<D: Dim>(mut w: World<D>, a: &CollapseArgs, pool: &rayon::ThreadPool) -> Result<()> {
    // The benchmark has the pool to itself: its force passes are served by a spinning team.
    w.set_spinning_team(true);
    let n = w.balls.len();
    let (secs, rebuilds) = pool.install(|| -> Result<(f64, u64)> {
        // Set-up (lists, first forces) outside the timed loop, as the peers' `run 0`.
        w.cycle(0)?;
        w.prime_now()?;
        // Stage times, like the loop's, without the set-up.
        w.timers = Default::default();
        let r0 = w.rebuilds;
        let t0 = Instant::now();
        w.cycle(a.steps).context("benchmark run stopped")?;
        Ok((t0.elapsed().as_secs_f64(), w.rebuilds - r0))
    })?;
    let ke = w.balls.kinetic_energy_translational();
    let t = &w.timers;
    println!("balls {n}");
    println!("steps {}", a.steps);
    println!("threads {}", a.threads);
    println!("rebuilds {rebuilds}");
    println!("pairs {}", w.ball_contacts().len());
    println!(
        "cross_block_pairs {}",
        w.ball_contacts().cross_block_pairs()
    );
    println!(
        "contacts_active {}",
        w.ball_contacts()
            .hist
            .iter()
            .filter(|h| h.is_active())
            .count()
    );
    println!(
        "stage_seconds integrate {:.3} detect {:.3} pair_forces {:.3} gather {:.3}",
        t.integrate, t.detect, t.pair_forces, t.gather
    );
    let r = &t.rebuild;
    println!(
        "rebuild_seconds reorder {:.3} search {:.3} merge {:.3} walls {:.3} rest {:.3}",
        r.reorder, r.search, r.merge, r.walls, r.rest
    );
    println!("loop_seconds {secs:.4}");
    if let Some(m) = peak_rss_mib() {
        println!("peak_rss_mib {m:.0}");
    }
    println!(
        "ns_per_ball_step {:.2}",
        secs / (n as f64 * a.steps as f64) * 1e9
    );
    println!("kinetic_energy_j {ke:.10e}");
    Ok(())
}

/// Peak resident set size of this process [MiB], from the kernel's accounting.
pub fn peak_rss_mib() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}
