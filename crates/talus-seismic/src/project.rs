//! Projection of recorded components onto model axes (2D sliding direction, 3D rotation).
//!
//! Conventions: azimuths are in degrees clockwise from north, seen from above.
//! Recorded components are EW (positive east), NS (positive north), UD (positive
//! up). Model axes (3D): x points along the given azimuth, y is 90° anticlockwise
//! of x seen from above, z is up (a right-handed frame). In 2D the horizontal
//! model axis is x, along the sliding azimuth, and the vertical is z (up).

use std::fmt;

use crate::record::peak_abs;

/// A model axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Axis {
    /// Model x (horizontal, along the chosen azimuth).
    X,
    /// Model y (horizontal, 90° anticlockwise of x; unused in 2D).
    Y,
    /// Model z (vertical, up).
    Z,
}

impl Axis {
    /// Index in `[f64; 3]` model vectors: x 0, y 1, z 2.
    pub fn index(self) -> usize {
        match self {
            Axis::X => 0,
            Axis::Y => 1,
            Axis::Z => 2,
        }
    }

    /// `x`, `y` or `z`.
    pub fn label(self) -> &'static str {
        match self {
            Axis::X => "x",
            Axis::Y => "y",
            Axis::Z => "z",
        }
    }
}

/// How recorded components become model components.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Orientation {
    /// 3D with model x east, y north, z up (same as `Rotate3d { x_azimuth_deg: 90 }`).
    AsRecorded,
    /// 2D: horizontals projected on the sliding azimuth,
    /// `a_x = a_EW sin(az) + a_NS cos(az)`; vertical `a_z = a_UD`.
    Project2d {
        /// Sliding direction [degrees clockwise from north].
        azimuth_deg: f64,
    },
    /// 3D: rotation onto model axes whose x axis has the given azimuth.
    Rotate3d {
        /// Azimuth of model x [degrees clockwise from north].
        x_azimuth_deg: f64,
    },
}

/// What the orientation step produced.
#[derive(Debug, Clone, PartialEq)]
pub struct OrientationReport {
    /// The orientation applied.
    pub orientation: Orientation,
    /// Components that were missing and taken as zero (labels).
    pub missing: Vec<&'static str>,
    /// Peak acceleration of each output axis [m/s²].
    pub pga: Vec<(Axis, f64)>,
}

impl fmt::Display for OrientationReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.orientation {
            Orientation::AsRecorded => write!(f, "orientation: as recorded (x = EW, y = NS, z = UD)")?,
            Orientation::Project2d { azimuth_deg } => write!(
                f,
                "orientation: 2D projection on azimuth {azimuth_deg} deg (x = EW sin az + NS cos az, z = UD)"
            )?,
            Orientation::Rotate3d { x_azimuth_deg } => {
                write!(f, "orientation: 3D rotation, model x at azimuth {x_azimuth_deg} deg, y 90 deg anticlockwise, z up")?
            }
        }
        if !self.missing.is_empty() {
            write!(
                f,
                "; missing components taken as zero: {}",
                self.missing.join(", ")
            )?;
        }
        for (a, p) in &self.pga {
            write!(f, "; PGA {} {:.4} m/s2", a.label(), p)?;
        }
        Ok(())
    }
}

/// Horizontal component along azimuth `az_deg`: `ew sin(az) + ns cos(az)`.
pub fn project_horizontal(ew: f64, ns: f64, az_deg: f64) -> f64 {
    let (s, c) = az_deg.to_radians().sin_cos();
    ew * s + ns * c
}

/// `[EW, NS, UD]` → model `[x, y, z]` for a model x axis at azimuth `x_az_deg`:
/// `x = EW sin β + NS cos β`, `y = −EW cos β + NS sin β`, `z = UD`.
pub fn rotate_to_model(enu: [f64; 3], x_az_deg: f64) -> [f64; 3] {
    let (s, c) = x_az_deg.to_radians().sin_cos();
    [enu[0] * s + enu[1] * c, -enu[0] * c + enu[1] * s, enu[2]]
}

/// Model `[x, y, z]` → `[EW, NS, UD]`, the inverse of [`rotate_to_model`].
pub fn model_to_enu(xyz: [f64; 3], x_az_deg: f64) -> [f64; 3] {
    let (s, c) = x_az_deg.to_radians().sin_cos();
    [xyz[0] * s - xyz[1] * c, xyz[0] * c + xyz[1] * s, xyz[2]]
}

/// Orients equal-length series; `None` components count as zero. Output holds
/// the horizontal axes when any horizontal is present and z when UD is.
pub fn orient(
    ew: Option<&[f64]>,
    ns: Option<&[f64]>,
    ud: Option<&[f64]>,
    n: usize,
    orientation: Orientation,
) -> (Vec<(Axis, Vec<f64>)>, OrientationReport) {
    let zero = vec![0.0; n];
    let e = ew.unwrap_or(&zero);
    let nn = ns.unwrap_or(&zero);
    let mut out = Vec::new();
    let has_h = ew.is_some() || ns.is_some();
    let beta = match orientation {
        Orientation::AsRecorded => 90.0,
        Orientation::Project2d { azimuth_deg } => azimuth_deg,
        Orientation::Rotate3d { x_azimuth_deg } => x_azimuth_deg,
    };
    if has_h {
        let x: Vec<f64> = (0..n)
            .map(|i| project_horizontal(e[i], nn[i], beta))
            .collect();
        out.push((Axis::X, x));
        if !matches!(orientation, Orientation::Project2d { .. }) {
            let y: Vec<f64> = (0..n)
                .map(|i| rotate_to_model([e[i], nn[i], 0.0], beta)[1])
                .collect();
            out.push((Axis::Y, y));
        }
    }
    if let Some(u) = ud {
        out.push((Axis::Z, u[..n].to_vec()));
    }
    let mut missing = Vec::new();
    for (c, lab) in [
        (ew.is_some(), "EW"),
        (ns.is_some(), "NS"),
        (ud.is_some(), "UD"),
    ] {
        if !c {
            missing.push(lab);
        }
    }
    let report = OrientationReport {
        orientation,
        missing,
        pga: out.iter().map(|(a, v)| (*a, peak_abs(v))).collect(),
    };
    (out, report)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: [f64; 3], b: [f64; 3]) -> bool {
        a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-12)
    }

    #[test]
    fn projection_on_cardinal_and_paper_azimuths() {
        assert!((project_horizontal(1.0, 0.0, 90.0) - 1.0).abs() < 1e-12); // east motion, east slide
        assert!((project_horizontal(0.0, 1.0, 0.0) - 1.0).abs() < 1e-12);
        assert!((project_horizontal(0.0, 1.0, 180.0) + 1.0).abs() < 1e-12);
        // Taihongcun: azimuth 110°, a_H = a_EW sin 110° + a_NS cos 110°.
        let h = project_horizontal(2.0, 3.0, 110.0);
        assert!(
            (h - (2.0 * 0.939_692_620_785_908_4 + 3.0 * -0.342_020_143_325_668_7)).abs() < 1e-12
        );
    }

    #[test]
    fn rotation_conventions() {
        // x along north: y is west (90° anticlockwise of north seen from above).
        assert!(close(
            rotate_to_model([1.0, 0.0, 0.0], 0.0),
            [0.0, -1.0, 0.0]
        ));
        assert!(close(
            rotate_to_model([0.0, 1.0, 0.0], 0.0),
            [1.0, 0.0, 0.0]
        ));
        // x along east: the frame is east, north, up.
        assert!(close(
            rotate_to_model([1.0, 2.0, 3.0], 90.0),
            [1.0, 2.0, 3.0]
        ));
        // x along north-east (45°): east motion has equal +x and −y parts.
        let h = std::f64::consts::FRAC_1_SQRT_2;
        assert!(close(rotate_to_model([1.0, 0.0, 0.0], 45.0), [h, -h, 0.0]));
        // Rotation preserves length and inverts.
        let v = [0.3, -1.2, 0.7];
        let m = rotate_to_model(v, 213.0);
        let len = |a: [f64; 3]| a.iter().map(|x| x * x).sum::<f64>().sqrt();
        assert!((len(m) - len(v)).abs() < 1e-12);
        assert!(close(model_to_enu(m, 213.0), v));
        // Right-handed: x × y = z for the model unit vectors expressed in ENU.
        let ex = model_to_enu([1.0, 0.0, 0.0], 30.0);
        let ey = model_to_enu([0.0, 1.0, 0.0], 30.0);
        let z = ex[0] * ey[1] - ex[1] * ey[0];
        assert!((z - 1.0).abs() < 1e-12);
    }

    #[test]
    fn orient_2d_and_3d_outputs() {
        let ew = [1.0, 0.0];
        let ud = [0.5, 0.25];
        let (o, rep) = orient(
            Some(&ew),
            None,
            Some(&ud),
            2,
            Orientation::Project2d { azimuth_deg: 90.0 },
        );
        assert_eq!(
            o.iter().map(|c| c.0).collect::<Vec<_>>(),
            vec![Axis::X, Axis::Z]
        );
        assert!((o[0].1[0] - 1.0).abs() < 1e-12);
        assert_eq!(rep.missing, vec!["NS"]);
        let (o, _) = orient(Some(&ew), Some(&ew), None, 2, Orientation::AsRecorded);
        assert_eq!(o.len(), 2);
        assert_eq!(o[1].0, Axis::Y);
    }
}
