//! `talus check SCENARIO`: validate a scenario and the files it names without running, and
//! report the derived critical timestep, ball count and memory estimates.

use anyhow::Result;
use std::path::PathBuf;

/// Arguments of `talus check`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Scenario file (TOML).
    pub scenario: PathBuf,
    /// Print the estimates as JSON.
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: &Args) -> Result<i32> {
    let sc = talus_scenario::load(&a.scenario)?;
    let inp = talus_scenario::inputs::load_inputs(&sc)?;
    let d = talus_scenario::derived::derive(&sc, &inp)?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&d)?);
        return Ok(0);
    }
    println!(
        "{}: OK ({}D scenario `{}`)",
        a.scenario.display(),
        sc.dimension,
        sc.name
    );
    println!(
        "materials           {}",
        sc.materials
            .iter()
            .map(|m| m.name.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    );
    println!("terrain facets      {}", d.terrain_facets);
    if let Some(v) = d.body_volume {
        println!(
            "source body volume  {v:.4e} {}",
            if sc.dimension == 2 {
                "m² (per m width)"
            } else {
                "m³"
            }
        );
    }
    println!("balls (estimate)    {}", d.ball_count);
    println!(
        "critical timestep   {:.3e} s (estimate for the smallest ball, packed)",
        d.critical_timestep_s
    );
    println!(
        "timestep            {:.3e} s ({})",
        d.timestep_s,
        if d.timestep_is_fixed {
            "fixed"
        } else {
            "automatic: safety × critical, recomputed as contacts change"
        }
    );
    println!(
        "cycles (estimate)   {:.0} for {} s",
        sc.run.end_time / d.timestep_s,
        sc.run.end_time
    );
    println!(
        "memory (estimate)   {:.0} MiB",
        d.memory_bytes as f64 / (1024.0 * 1024.0)
    );
    Ok(0)
}
