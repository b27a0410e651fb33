//! `talus newmark`: Newmark rigid-block sliding displacement of a slope under an earthquake record.

use std::path::PathBuf;

use anyhow::{bail, Context};
use talus_seismic::{
    newmark, read_component, write_newmark_csv, write_newmark_png, ReadOptions, SlidingBlock, Unit,
    G0,
};

/// Arguments of `talus newmark`.
#[derive(clap::Args, Debug)]
#[command(group(clap::ArgGroup::new("strength").required(true).args(["friction", "yield_acceleration"])))]
pub struct NewmarkArgs {
    /// Acceleration record: PEER `.AT2`, USGS `.smc`, or text columns
    /// (`time a1 [a2 a3]`, or one column with --dt). Positive = downslope.
    #[arg(long, value_name = "FILE")]
    pub record: PathBuf,
    /// Unit of the record values: g, m/s2 or cm/s2 (gal). Columns default to g;
    /// for AT2 and SMC this overrides the unit in the header.
    #[arg(long, value_name = "UNIT", value_parser = parse_unit)]
    pub unit: Option<Unit>,
    /// Time step [s] of a single-column text record.
    #[arg(long, value_name = "S")]
    pub dt: Option<f64>,
    /// Which acceleration component of the file to use, from 1.
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub component: usize,
    /// Slope (thrust) angle [degrees].
    #[arg(long, value_name = "DEG", requires = "friction")]
    pub slope: Option<f64>,
    /// Friction coefficient μ = tan φ on the sliding surface [-]; needs --slope.
    #[arg(long, value_name = "MU", requires = "slope")]
    pub friction: Option<f64>,
    /// Cohesion on the sliding surface [Pa]; needs --area and --mass.
    #[arg(long, value_name = "PA", requires_all = ["friction", "area", "mass"])]
    pub cohesion: Option<f64>,
    /// Sliding-surface area [m²] (with --cohesion).
    #[arg(long, value_name = "M2", requires = "cohesion")]
    pub area: Option<f64>,
    /// Block mass [kg] (with --cohesion).
    #[arg(long, value_name = "KG", requires = "cohesion")]
    pub mass: Option<f64>,
    /// Yield acceleration a_c [g], instead of --slope/--friction.
    #[arg(long, value_name = "G", conflicts_with = "friction")]
    pub yield_acceleration: Option<f64>,
    /// Output folder for newmark.csv and newmark.png.
    #[arg(long, value_name = "DIR", default_value = "talus-out/newmark")]
    pub out: PathBuf,
}

fn parse_unit(s: &str) -> Result<Unit, String> {
    s.parse::<Unit>().map_err(|e| e.to_string())
}

/// Runs the analysis, prints the results and writes `newmark.csv` and `newmark.png`.
///
/// Printed lines: the record, `factor_of_safety`, `yield_acceleration_g`, the
/// files written, then last `displacement_m_positive` and `displacement_m_negative`.
pub fn run(args: &NewmarkArgs) -> anyhow::Result<()> {
    let opts = ReadOptions {
        unit: args.unit,
        dt: args.dt,
    };
    // Reader errors already name the file and line.
    let rec = read_component(&args.record, opts, args.component)?;
    rec.validate()?;

    let (fs, a_c) = match (args.friction, args.yield_acceleration) {
        (Some(mu), None) => {
            let slope = args.slope.context("--friction needs --slope")?;
            let block = SlidingBlock {
                slope_deg: slope,
                friction: mu,
                cohesion_pa: args.cohesion.unwrap_or(0.0),
                area_m2: args.area.unwrap_or(0.0),
                mass_kg: args.mass.unwrap_or(1.0),
            };
            (block.factor_of_safety()?, block.yield_acceleration()?)
        }
        (None, Some(ac_g)) => {
            let a_c = ac_g * G0;
            // With a slope given too, FS follows from a_c = (FS − 1) g sin δ.
            let fs = args
                .slope
                .map_or(f64::NAN, |d| 1.0 + a_c / (G0 * d.to_radians().sin()));
            (fs, a_c)
        }
        _ => bail!("give either --slope and --friction, or --yield-acceleration"),
    };

    println!(
        "record {} ({} samples, dt {} s, PGA {:.4} g)",
        rec.name,
        rec.len(),
        rec.dt,
        rec.pga() / G0
    );
    println!("factor_of_safety {fs:.6}");
    println!("yield_acceleration_g {:.6}", a_c / G0);
    if a_c <= 0.0 {
        bail!("factor of safety {fs:.4} <= 1: the slope fails without shaking, Newmark analysis does not apply");
    }
    let res = newmark(&rec.acc, rec.dt, a_c)?;

    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let csv = args.out.join("newmark.csv");
    let png = args.out.join("newmark.png");
    write_newmark_csv(&rec.acc, &res, &csv)?;
    write_newmark_png(&rec.acc, &res, &rec.name, &png)?;
    println!("wrote {}", csv.display());
    println!("wrote {}", png.display());
    println!("displacement_m_positive {:.6}", res.positive.total);
    println!("displacement_m_negative {:.6}", res.negative.total);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser, Debug)]
    struct Wrap {
        #[command(flatten)]
        args: NewmarkArgs,
    }

    fn parse(v: &[&str]) -> Result<NewmarkArgs, clap::Error> {
        Wrap::try_parse_from(std::iter::once("newmark").chain(v.iter().copied())).map(|w| w.args)
    }

    #[test]
    fn argument_rules() {
        assert!(parse(&["--record", "r.AT2", "--slope", "30", "--friction", "0.7"]).is_ok());
        assert!(parse(&["--record", "r.AT2", "--yield-acceleration", "0.1"]).is_ok());
        // Neither strength option, friction without slope, both kinds, cohesion alone.
        assert!(parse(&["--record", "r.AT2"]).is_err());
        assert!(parse(&["--record", "r.AT2", "--friction", "0.7"]).is_err());
        assert!(parse(&[
            "--record",
            "r.AT2",
            "--slope",
            "30",
            "--friction",
            "0.7",
            "--yield-acceleration",
            "0.1"
        ])
        .is_err());
        assert!(parse(&[
            "--record",
            "r.AT2",
            "--slope",
            "30",
            "--friction",
            "0.7",
            "--cohesion",
            "1e3"
        ])
        .is_err());
        let a = parse(&[
            "--record",
            "r.txt",
            "--unit",
            "cm/s2",
            "--dt",
            "0.01",
            "--yield-acceleration",
            "0.1",
        ])
        .unwrap();
        assert_eq!(a.unit, Some(Unit::CmPerS2));
        assert_eq!(a.out, PathBuf::from("talus-out/newmark"));
        assert!(parse(&[
            "--record",
            "r.txt",
            "--unit",
            "furlong",
            "--yield-acceleration",
            "0.1"
        ])
        .is_err());
    }

    #[test]
    fn runs_on_a_pulse_file() {
        // 0.5 g for 0.2 s, a_c = 0.1 g: D = 0.392 m (VALIDATION.md §3); at
        // dt = 1e-3 s the one-step ramp at the pulse end costs ≈ dt/t0 = 0.5 %.
        let dir = std::env::temp_dir().join(format!("talus-newmark-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let rec = dir.join("pulse.txt");
        let body: String = (0..1500)
            .map(|i| if i < 200 { "0.5\n" } else { "0\n" })
            .collect();
        std::fs::write(&rec, body).unwrap();
        let out = dir.join("out");
        let a = NewmarkArgs {
            record: rec,
            unit: Some(Unit::G),
            dt: Some(1e-3),
            component: 1,
            slope: None,
            friction: None,
            cohesion: None,
            area: None,
            mass: None,
            yield_acceleration: Some(0.1),
            out: out.clone(),
        };
        run(&a).unwrap();
        let csv = std::fs::read_to_string(out.join("newmark.csv")).unwrap();
        let last = csv.lines().last().unwrap();
        let d: f64 = last.split(',').nth(3).unwrap().parse().unwrap();
        assert!((d - 0.392).abs() / 0.392 < 0.01, "{d}");
        assert!(out.join("newmark.png").exists());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
