//! Reading ball files `x y z r [vx vy vz wx wy wz]`.

use anyhow::{bail, Context, Result};
use std::path::Path;

pub struct BallRecord {
    pub pos: [f64; 3],
    pub radius: f64,
    pub vel: [f64; 3],
    pub spin: [f64; 3],
}

pub fn read_balls_3d(path: &Path) -> Result<Vec<BallRecord>> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read ball file {}", path.display()))?;
    let mut out = Vec::new();
    for (ln, line) in text.lines().enumerate() {
        let line = line.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let v: Vec<f64> = line
            .split_whitespace()
            .map(|t| t.parse::<f64>())
            .collect::<Result<_, _>>()
            .with_context(|| {
                format!(
                    "{}:{}: expected numbers `x y z r [vx vy vz wx wy wz]`",
                    path.display(),
                    ln + 1
                )
            })?;
        if v.len() != 4 && v.len() != 10 {
            bail!(
                "{}:{}: expected 4 or 10 columns (x y z r [vx vy vz wx wy wz]), found {}",
                path.display(),
                ln + 1,
                v.len()
            );
        }
        if !(v[3] > 0.0) {
            bail!(
                "{}:{}: radius must be positive, found {}",
                path.display(),
                ln + 1,
                v[3]
            );
        }
        let (vel, spin) = if v.len() == 10 {
            ([v[4], v[5], v[6]], [v[7], v[8], v[9]])
        } else {
            ([0.0; 3], [0.0; 3])
        };
        out.push(BallRecord {
            pos: [v[0], v[1], v[2]],
            radius: v[3],
            vel,
            spin,
        });
    }
    if out.is_empty() {
        bail!("{}: no balls found", path.display());
    }
    Ok(out)
}
