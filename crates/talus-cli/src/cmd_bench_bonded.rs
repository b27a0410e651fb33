//! `talus bench bonded`: a 3D block of parallel-bonded balls crushed between two platens;
//! times the cycle (ns per ball-step) while bonds break.

use anyhow::{bail, Context, Result};
use std::time::Instant;
use talus_core::bonds::{BondModel, BondRule, BondSpec, Pcg32, StrengthScatter};
use talus_core::contact::bond::{BondStiffness, ParallelBondParams};
use talus_core::*;

#[derive(clap::Args, Debug)]
pub struct BondedArgs {
    /// Approximate number of balls (a jittered cubic lattice of n³ balls).
    #[arg(long, default_value_t = 50_000)]
    pub balls: usize,
    /// Number of cycles to time.
    #[arg(long, default_value_t = 1000)]
    pub steps: u64,
    /// Worker threads.
    #[arg(long, default_value_t = 1)]
    pub threads: usize,
}

pub fn run(a: &BondedArgs) -> Result<()> {
    if a.threads == 0 || a.balls < 8 || a.steps == 0 {
        bail!("--threads, --steps must be ≥ 1 and --balls ≥ 8");
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(a.threads)
        .build()?;
    let n = (a.balls as f64).cbrt().round().max(2.0) as usize;
    let r = 1e-3;
    let h = 2.0 * r;
    let (emod, ten) = (10e9, 10e6);
    let mut w = World::<D3>::new(ContactTable::uniform(
        2,
        ContactModel::linear_deformability(emod, 2.0, 0.5),
    ));
    w.models
        .set(0, 1, ContactModel::linear_deformability(emod, 2.0, 0.0));
    w.skin = 0.2 * r;
    w.reorder_interval = 20;
    let mut g = Pcg32::new(7, 1);
    for i in 0..n {
        for j in 0..n {
            for k in 0..n {
                let jit = |g: &mut Pcg32| (g.uniform() - 0.5) * 0.02 * r;
                let p = DVec3::new(
                    (i as f64 + 0.5) * h + jit(&mut g),
                    (j as f64 + 0.5) * h + jit(&mut g),
                    (k as f64 + 0.5) * h + jit(&mut g),
                );
                w.balls.add(p, r * (0.97 + 0.03 * g.uniform()), 2650.0, 0);
            }
        }
    }
    w.set_local_damping(0.7);
    let height = n as f64 * h;
    w.walls
        .push(Wall::plane("bottom", DVec3::ZERO, DVec3::Z, 1));
    w.walls.push(Wall::plane(
        "top",
        DVec3::new(0.0, 0.0, height),
        -DVec3::Z,
        1,
    ));
    let p = ParallelBondParams {
        rmul: 1.0,
        stiffness: BondStiffness::Deformability { emod, kratio: 2.0 },
        ten,
        coh: ten,
        fa: 30.0,
        mcf: 1.0,
    };
    let spec = BondSpec {
        rules: vec![BondRule {
            materials: Some((0, 0)),
            groups: None,
            model: BondModel::Parallel(p),
            scatter: StrengthScatter {
                ten_sd: 0.2 * ten,
                coh_sd: 0.2 * ten,
            },
        }],
        gap: 0.12 * r,
        seed: 1,
    };
    let nb = pool
        .install(|| w.install_bonds(&spec))
        .map_err(anyhow::Error::msg)?;
    pool.install(|| w.prime_now())?;
    // Crush: the top platen moves by 0.5 × the bond failure strain σ̄_c/Ē* of the block height
    // over the run: fast enough to break bonds near the platen as the stress wave runs in.
    let v = 0.5 * (ten / emod) * height / (a.steps as f64 * w.dt);
    w.walls[1].motion.velocity = Velocity::Constant(DVec3::new(0.0, 0.0, -v));
    let nballs = w.balls.len();
    let secs = pool.install(|| -> Result<f64> {
        let t0 = Instant::now();
        w.cycle(a.steps).context("benchmark run stopped")?;
        Ok(t0.elapsed().as_secs_f64())
    })?;
    let c = w.bond_counts();
    let t = &w.timers;
    println!("balls {nballs}");
    println!("bonds {nb}");
    println!("steps {}", a.steps);
    println!("threads {}", a.threads);
    println!("bonds_intact {}", c.intact);
    println!("cracks_tension {}", c.broken_tension);
    println!("cracks_shear {}", c.broken_shear);
    println!(
        "stage_seconds integrate {:.3} detect {:.3} pair_forces {:.3} gather {:.3}",
        t.integrate, t.detect, t.pair_forces, t.gather
    );
    println!("loop_seconds {secs:.4}");
    if let Some(m) = crate::cmd_bench::peak_rss_mib() {
        println!("peak_rss_mib {m:.0}");
    }
    println!(
        "ns_per_ball_step {:.2}",
        secs / (nballs as f64 * a.steps as f64) * 1e9
    );
    Ok(())
}
