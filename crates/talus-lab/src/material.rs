//! The material file of a virtual lab test (TOML, SI units): particles, contact, bond, an
//! optional smooth joint, the specimen and the test settings.

use serde::{Deserialize, Serialize};
use talus_core::bonds::{BondModel, StrengthScatter};
use talus_core::contact::bond::{
    BondStiffness, ContactBondParams, ParallelBondParams, Pfc4ParallelBond,
};
use talus_core::contact::joint::SmoothJointParams;

use crate::LabError;

/// A bonded material and how to test it.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Material {
    /// A name for reports.
    pub name: String,
    pub particles: Particles,
    pub contact: Contact,
    pub bond: BondInput,
    /// A smooth joint for direct shear (installed along the shear plane).
    #[serde(default)]
    pub joint: Option<JointInput>,
    #[serde(default)]
    pub specimen: SpecimenInput,
    #[serde(default)]
    pub test: TestInput,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Particles {
    /// Ball density [kg/m³].
    pub density: f64,
    /// Smallest radius [m].
    pub radius_min: f64,
    /// R_max / R_min (radii uniform in between).
    #[serde(default = "default_radius_ratio")]
    pub radius_ratio: f64,
    /// Target porosity of a 2D specimen (ball area / box area = 1 − n).
    #[serde(default = "default_porosity_2d")]
    pub porosity_2d: f64,
    /// Target porosity of a 3D specimen.
    #[serde(default = "default_porosity_3d")]
    pub porosity_3d: f64,
    /// Local damping α during generation and loading.
    #[serde(default = "default_damping")]
    pub damping: f64,
}

fn default_radius_ratio() -> f64 {
    1.66
}
fn default_porosity_2d() -> f64 {
    0.16
}
fn default_porosity_3d() -> f64 {
    0.36
}
fn default_damping() -> f64 {
    0.7
}

/// The linear contact between balls (deformability method).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Contact {
    /// Effective modulus E* [Pa].
    pub emod: f64,
    /// Normal-to-shear stiffness ratio κ*.
    pub kratio: f64,
    /// Friction coefficient μ.
    pub friction: f64,
}

/// The bond, in one of three forms.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(tag = "model", rename_all = "kebab-case", deny_unknown_fields)]
pub enum BondInput {
    /// PFC 5+ linear parallel bond.
    Parallel {
        /// Radius multiplier λ̄.
        #[serde(default = "one")]
        rmul: f64,
        /// Bond effective modulus Ē* [Pa] (with `kratio`), or give `kn`, `ks` [Pa/m].
        #[serde(default)]
        emod: Option<f64>,
        #[serde(default)]
        kratio: Option<f64>,
        #[serde(default)]
        kn: Option<f64>,
        #[serde(default)]
        ks: Option<f64>,
        /// Tensile strength σ̄_c [Pa] and its standard deviation.
        ten: f64,
        #[serde(default)]
        ten_sd: f64,
        /// Cohesion c̄ [Pa] and its standard deviation.
        coh: f64,
        #[serde(default)]
        coh_sd: f64,
        /// Friction angle φ̄ [degrees].
        #[serde(default)]
        fa: f64,
        /// Moment contribution factor β̄.
        #[serde(default = "one")]
        mcf: f64,
        /// Bond pairs up to this gap, as a fraction of R_min.
        #[serde(default = "default_gap")]
        gap_ratio: f64,
    },
    /// The PFC 3/4 parallel bond as the papers give it.
    ParallelPfc4 {
        /// Bond radius factor.
        radius_factor: f64,
        /// Normal and shear bond stiffness [Pa/m].
        kn: f64,
        ks: f64,
        /// Normal and shear bond strength [Pa], and standard deviations.
        n_strength: f64,
        #[serde(default)]
        n_strength_sd: f64,
        s_strength: f64,
        #[serde(default)]
        s_strength_sd: f64,
        #[serde(default = "default_gap")]
        gap_ratio: f64,
    },
    /// Contact bond with force strengths [N].
    Contact {
        tensile_force: f64,
        #[serde(default)]
        tensile_force_sd: f64,
        shear_force: f64,
        #[serde(default)]
        shear_force_sd: f64,
        #[serde(default = "default_gap")]
        gap_ratio: f64,
    },
}

fn one() -> f64 {
    1.0
}
fn default_gap() -> f64 {
    0.05
}

impl BondInput {
    /// The core bond model, its strength scatter, and the bonding gap ratio.
    pub fn to_model(&self) -> Result<(BondModel, StrengthScatter, f64), LabError> {
        Ok(match *self {
            BondInput::Parallel {
                rmul,
                emod,
                kratio,
                kn,
                ks,
                ten,
                ten_sd,
                coh,
                coh_sd,
                fa,
                mcf,
                gap_ratio,
            } => {
                let stiffness = match (emod, kratio, kn, ks) {
                    (Some(e), Some(k), None, None) => {
                        BondStiffness::Deformability { emod: e, kratio: k }
                    }
                    (None, None, Some(kn), Some(ks)) => BondStiffness::PerArea { kn, ks },
                    _ => {
                        return Err(LabError::Material(
                            "bond: give either `emod` and `kratio`, or `kn` and `ks` [Pa/m]".into(),
                        ))
                    }
                };
                let p = ParallelBondParams {
                    rmul,
                    stiffness,
                    ten,
                    coh,
                    fa,
                    mcf,
                };
                p.validate()
                    .map_err(|e| LabError::Material(format!("bond: {e}")))?;
                (
                    BondModel::Parallel(p),
                    StrengthScatter { ten_sd, coh_sd },
                    gap_ratio,
                )
            }
            BondInput::ParallelPfc4 {
                radius_factor,
                kn,
                ks,
                n_strength,
                n_strength_sd,
                s_strength,
                s_strength_sd,
                gap_ratio,
            } => {
                let p: ParallelBondParams = Pfc4ParallelBond {
                    radius_factor,
                    kn,
                    ks,
                    n_strength,
                    s_strength,
                }
                .into();
                p.validate()
                    .map_err(|e| LabError::Material(format!("bond: {e}")))?;
                (
                    BondModel::Parallel(p),
                    StrengthScatter {
                        ten_sd: n_strength_sd,
                        coh_sd: s_strength_sd,
                    },
                    gap_ratio,
                )
            }
            BondInput::Contact {
                tensile_force,
                tensile_force_sd,
                shear_force,
                shear_force_sd,
                gap_ratio,
            } => {
                if !(tensile_force >= 0.0 && shear_force >= 0.0) {
                    return Err(LabError::Material(
                        "bond: contact-bond strengths must be ≥ 0 [N]".into(),
                    ));
                }
                (
                    BondModel::Contact(ContactBondParams {
                        tensile_force,
                        shear_force,
                    }),
                    StrengthScatter {
                        ten_sd: tensile_force_sd,
                        coh_sd: shear_force_sd,
                    },
                    gap_ratio,
                )
            }
        })
    }

    /// A strength scale [Pa] for choosing loading rates and seating stresses.
    pub fn strength_scale(&self, r_mean: f64, dim: usize) -> f64 {
        match *self {
            BondInput::Parallel { ten, coh, .. } => ten.min(coh.max(1.0)).max(1.0),
            BondInput::ParallelPfc4 {
                n_strength,
                s_strength,
                ..
            } => n_strength.min(s_strength).max(1.0),
            BondInput::Contact {
                tensile_force,
                shear_force,
                ..
            } => {
                let a = if dim == 2 {
                    2.0 * r_mean
                } else {
                    std::f64::consts::PI * r_mean * r_mean
                };
                (tensile_force.min(shear_force) / a).max(1.0)
            }
        }
    }

    /// A bond modulus scale [Pa] (Ē*, or k̄_n·2R).
    pub fn modulus_scale(&self, contact_emod: f64, r_mean: f64) -> f64 {
        match *self {
            BondInput::Parallel { emod: Some(e), .. } => e,
            BondInput::Parallel { kn: Some(kn), .. } | BondInput::ParallelPfc4 { kn, .. } => {
                kn * 2.0 * r_mean
            }
            _ => contact_emod,
        }
    }
}

/// A smooth joint (`sj_*`).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointInput {
    /// Normal and shear stiffness [Pa/m].
    pub kn: f64,
    pub ks: f64,
    pub friction: f64,
    /// Dilation angle [degrees].
    #[serde(default)]
    pub dilation: f64,
    #[serde(default)]
    pub bonded: bool,
    #[serde(default)]
    pub ten: f64,
    #[serde(default)]
    pub coh: f64,
    #[serde(default)]
    pub fa: f64,
    #[serde(default = "one")]
    pub rmul: f64,
}

impl JointInput {
    pub fn params(&self) -> SmoothJointParams {
        SmoothJointParams {
            kn: self.kn,
            ks: self.ks,
            friction: self.friction,
            dilation: self.dilation,
            bonded: self.bonded,
            ten: self.ten,
            coh: self.coh,
            fa: self.fa,
            rmul: self.rmul,
            large_strain: false,
        }
    }
}

/// Specimen size, as multiples of R_min when not given in metres.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpecimenInput {
    /// Width [m] (UCS, biaxial, shear box length; Brazilian disc diameter). Default: 80 R_min
    /// (2D) or 24 R_min (3D); Brazilian 100 R_min (2D) or 30 R_min (3D).
    pub width: Option<f64>,
    /// Height / width (UCS and biaxial 2, shear box 0.5).
    pub aspect: Option<f64>,
    /// Random seed of packing and strengths.
    #[serde(default)]
    pub seed: u64,
}

/// Test settings.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TestInput {
    /// Biaxial/triaxial confining stresses [Pa].
    pub confinement: Option<Vec<f64>>,
    /// Direct-shear normal stresses [Pa].
    pub normal_stress: Option<Vec<f64>>,
    /// Axial platen strain rate [1/s]; default: chosen so that the platen forces agree
    /// (a fraction of the wave speed).
    pub strain_rate: Option<f64>,
    /// Stop when the stress falls below this fraction of the peak (default 0.7; 0.8 for the
    /// biaxial test). The Brazilian test stops so only once the disc has failed: as many
    /// bonds broken as a third of the balls along its diameter (`brazilian_failure_cracks`).
    pub stop_fraction: Option<f64>,
    /// Largest axial strain (or shear displacement / box length) before stopping.
    pub max_strain: Option<f64>,
    /// Seating stress [Pa] applied by servo walls before bonding (default 1e-3 × strength).
    pub seat_stress: Option<f64>,
}

impl Material {
    pub fn from_toml(text: &str, name: &str) -> Result<Self, LabError> {
        let m: Material =
            toml::from_str(text).map_err(|e| LabError::Material(format!("{name}: {e}")))?;
        m.validate()?;
        Ok(m)
    }

    pub fn read(path: &std::path::Path) -> Result<Self, LabError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| LabError::Io(format!("{}: {e}", path.display())))?;
        Self::from_toml(&text, &path.display().to_string())
    }

    /// Negated comparisons reject NaN as well.
    #[allow(clippy::neg_cmp_op_on_partial_ord)]
    pub fn validate(&self) -> Result<(), LabError> {
        let p = &self.particles;
        let bad = |s: String| Err(LabError::Material(s));
        if !(p.density > 0.0) || !(p.radius_min > 0.0) || !(p.radius_ratio >= 1.0) {
            return bad(
                "particles: density and radius_min must be > 0 and radius_ratio ≥ 1".into(),
            );
        }
        for (n, v) in [
            ("porosity_2d", p.porosity_2d),
            ("porosity_3d", p.porosity_3d),
        ] {
            if !(0.05..0.9).contains(&v) {
                return bad(format!("particles.{n} must be in [0.05, 0.9), got {v}"));
            }
        }
        if !(0.0..1.0).contains(&p.damping) {
            return bad(format!(
                "particles.damping must be in [0, 1), got {}",
                p.damping
            ));
        }
        let c = &self.contact;
        if !(c.emod > 0.0 && c.kratio > 0.0 && c.friction >= 0.0) {
            return bad("contact: emod and kratio must be > 0, friction ≥ 0".into());
        }
        self.bond.to_model()?;
        if let Some(j) = &self.joint {
            j.params()
                .validate()
                .map_err(|e| LabError::Material(format!("joint: {e}")))?;
        }
        Ok(())
    }

    pub fn r_mean(&self) -> f64 {
        0.5 * self.particles.radius_min * (1.0 + self.particles.radius_ratio)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_all_bond_forms_and_rejects_unknown_fields() {
        let base = r#"
name = "x"
[particles]
density = 2650.0
radius_min = 1e-3
[contact]
emod = 1e9
kratio = 2.0
friction = 0.5
"#;
        let a = format!("{base}[bond]\nmodel = \"parallel\"\nemod = 1e9\nkratio = 2.0\nten = 1e6\ncoh = 2e6\nfa = 30.0\n");
        assert!(Material::from_toml(&a, "a").is_ok());
        let b = format!("{base}[bond]\nmodel = \"parallel-pfc4\"\nradius_factor = 0.4\nkn = 1.5e8\nks = 2e8\nn_strength = 3.1e5\ns_strength = 1.4e5\n");
        let m = Material::from_toml(&b, "b").unwrap();
        let (model, _, _) = m.bond.to_model().unwrap();
        match model {
            BondModel::Parallel(p) => assert_eq!((p.rmul, p.coh, p.fa), (0.4, 1.4e5, 0.0)),
            _ => panic!(),
        }
        let c = format!(
            "{base}[bond]\nmodel = \"contact\"\ntensile_force = 10.0\nshear_force = 20.0\n"
        );
        assert!(Material::from_toml(&c, "c").is_ok());
        let bad = format!("{base}[bond]\nmodel = \"parallel\"\nemod = 1e9\nkratio = 2.0\nten = 1e6\ncoh = 2e6\ncohesion = 1.0\n");
        let e = Material::from_toml(&bad, "bad").unwrap_err().to_string();
        assert!(e.contains("cohesion"), "{e}");
        let both = format!(
            "{base}[bond]\nmodel = \"parallel\"\nemod = 1e9\nkn = 1e9\nten = 1e6\ncoh = 2e6\n"
        );
        assert!(Material::from_toml(&both, "both").is_err());
    }
}
