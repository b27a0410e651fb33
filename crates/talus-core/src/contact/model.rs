//! Contact-model parameters (per material pair), composed from parts: a normal law with its
//! stiffness, Coulomb friction, dashpots and rolling resistance (MODELS.md §1, §2, §7, §8).

use serde::{Deserialize, Serialize};

/// How linear stiffnesses are given (MODELS.md §1.1–1.2).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Stiffness {
    /// Contact normal and shear stiffness [N/m], already combined for the pair
    /// (see [`Stiffness::series`] for per-ball stiffnesses in series).
    Direct { kn: f64, ks: f64 },
    /// Deformability method: k_n = A E*/L, k_s = k_n/κ*, with r = min radius, L = sum of the
    /// curved radii (a facet adds 0), A = πr² (3D) or 2r·1 m (2D).
    Deformability { emod: f64, kratio: f64 },
}

impl Stiffness {
    /// Springs in series: per-ball (or per-facet) stiffnesses k1, k2 → k1k2/(k1+k2); a zero
    /// value means "not given" and the other one is used (PFC inheritance rule).
    pub fn series(kn1: f64, ks1: f64, kn2: f64, ks2: f64) -> Self {
        fn s(a: f64, b: f64) -> f64 {
            if a > 0.0 && b > 0.0 {
                a * b / (a + b)
            } else {
                a.max(b)
            }
        }
        Stiffness::Direct {
            kn: s(kn1, kn2),
            ks: s(ks1, ks2),
        }
    }
}

/// The normal (and matching shear) force law.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum NormalLaw {
    /// PFC `linear`: F_n = k_n δ (absolute) or incremental, shear spring k_s.
    Linear(Stiffness),
    /// Hertz–Mindlin no-slip (MODELS.md §8, general-material form):
    /// F_n = 4/3 E* √R* δ^{3/2}; k_s = 8 G* √(R* δ).
    /// `e_star` = [(1−ν1²)/E1 + (1−ν2²)/E2]⁻¹, `g_star` = [(2−ν1)/G1 + (2−ν2)/G2]⁻¹ [Pa].
    Hertz { e_star: f64, g_star: f64 },
}

impl NormalLaw {
    /// Hertz from the two materials' Young's moduli and Poisson ratios; a rigid wall has
    /// E = ∞.
    pub fn hertz_from_materials(e1: f64, nu1: f64, e2: f64, nu2: f64) -> Self {
        let g = |e: f64, nu: f64| e / (2.0 * (1.0 + nu));
        let inv_e = (1.0 - nu1 * nu1) / e1 + (1.0 - nu2 * nu2) / e2;
        let inv_g = (2.0 - nu1) / g(e1, nu1) + (2.0 - nu2) / g(e2, nu2);
        NormalLaw::Hertz {
            e_star: 1.0 / inv_e,
            g_star: 1.0 / inv_g,
        }
    }
    /// Hertz from PFC's contact properties `hz_shear` G and `hz_poiss` ν (identical materials).
    pub fn hertz_pfc(shear: f64, poisson: f64) -> Self {
        NormalLaw::Hertz {
            e_star: shear / (1.0 - poisson),
            g_star: shear / (2.0 * (2.0 - poisson)),
        }
    }
}

/// How the viscous dashpot coefficients are given (MODELS.md §2).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum DashpotCoefficients {
    None,
    /// Critical damping ratios β_n, β_s: c = 2β√(m_c k), k the (tangent) stiffness.
    Ratio {
        normal: f64,
        shear: f64,
    },
    /// Absolute coefficients c_n, c_s [N·s/m].
    Absolute {
        normal: f64,
        shear: f64,
    },
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Dashpot {
    pub coefficients: DashpotCoefficients,
    /// Limit the normal dashpot so that the total normal force is never attractive
    /// (PFC dp_mode 1 and 3).
    pub normal_no_tension: bool,
    /// Switch the shear dashpot off while the contact slides (PFC dp_mode 2 and 3).
    pub shear_slip_limited: bool,
}

impl Dashpot {
    pub const NONE: Dashpot = Dashpot {
        coefficients: DashpotCoefficients::None,
        normal_no_tension: false,
        shear_slip_limited: false,
    };
    /// PFC's `dp_mode` 0..3 with ratios.
    pub fn pfc(nratio: f64, sratio: f64, mode: u8) -> Self {
        Dashpot {
            coefficients: DashpotCoefficients::Ratio {
                normal: nratio,
                shear: sratio,
            },
            normal_no_tension: mode == 1 || mode == 3,
            shear_slip_limited: mode == 2 || mode == 3,
        }
    }
}

/// Which normal force the Coulomb limit μF_n uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum FrictionBasis {
    /// The elastic (spring) normal force only: PFC's rule.
    Elastic,
    /// Spring + dashpot normal force: the rule of LAMMPS and LIGGGHTS granular styles.
    Total,
}

/// Normal-force update mode of the linear law (PFC `lin_mode`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum LinMode {
    /// F_n = k_n δ: a unique function of the overlap.
    Absolute,
    /// F_n ← F_n + k_n Δδ_n: locked-in overlaps after bonding carry no force.
    Incremental,
}

/// A full contact model for one material pair.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ContactModel {
    pub normal: NormalLaw,
    /// Coulomb friction coefficient μ.
    pub friction: f64,
    pub friction_basis: FrictionBasis,
    pub dashpot: Dashpot,
    /// Rolling-resistance coefficient μ_r of `rrlinear` (0: off). k_r = k_s R̄².
    pub rolling_friction: f64,
    pub lin_mode: LinMode,
    /// PFC's activation correction: on the first active cycle, count only the part of the
    /// step spent in contact.
    pub activation_correction: bool,
}

impl ContactModel {
    /// Linear model with direct stiffnesses, friction μ, no damping.
    pub fn linear(kn: f64, ks: f64, friction: f64) -> Self {
        ContactModel {
            normal: NormalLaw::Linear(Stiffness::Direct { kn, ks }),
            friction,
            friction_basis: FrictionBasis::Elastic,
            dashpot: Dashpot::NONE,
            rolling_friction: 0.0,
            lin_mode: LinMode::Absolute,
            activation_correction: true,
        }
    }
    /// Linear model by the deformability method (effective modulus E*, stiffness ratio κ*).
    pub fn linear_deformability(emod: f64, kratio: f64, friction: f64) -> Self {
        ContactModel {
            normal: NormalLaw::Linear(Stiffness::Deformability { emod, kratio }),
            ..Self::linear(0.0, 0.0, friction)
        }
    }
    pub fn hertz(law: NormalLaw, friction: f64) -> Self {
        ContactModel {
            normal: law,
            ..Self::linear(0.0, 0.0, friction)
        }
    }
    pub fn with_dashpot(mut self, d: Dashpot) -> Self {
        self.dashpot = d;
        self
    }
    pub fn with_rolling(mut self, mu_r: f64) -> Self {
        self.rolling_friction = mu_r;
        self
    }

    /// Check parameters; the message names the bad field.
    pub fn validate(&self) -> Result<(), String> {
        let pos = |v: f64, name: &str| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(format!("{name} must be a positive finite number, got {v}"))
            }
        };
        let nonneg = |v: f64, name: &str| {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(format!("{name} must be ≥ 0, got {v}"))
            }
        };
        match self.normal {
            NormalLaw::Linear(Stiffness::Direct { kn, ks }) => {
                pos(kn, "kn")?;
                nonneg(ks, "ks")?;
            }
            NormalLaw::Linear(Stiffness::Deformability { emod, kratio }) => {
                pos(emod, "emod")?;
                pos(kratio, "kratio")?;
            }
            NormalLaw::Hertz { e_star, g_star } => {
                pos(e_star, "effective modulus E*")?;
                pos(g_star, "effective shear modulus G*")?;
            }
        }
        nonneg(self.friction, "friction")?;
        nonneg(self.rolling_friction, "rolling_friction")?;
        match self.dashpot.coefficients {
            DashpotCoefficients::None => {}
            DashpotCoefficients::Ratio { normal, shear } => {
                nonneg(normal, "normal damping ratio")?;
                nonneg(shear, "shear damping ratio")?;
            }
            DashpotCoefficients::Absolute { normal, shear } => {
                nonneg(normal, "normal damping coefficient")?;
                nonneg(shear, "shear damping coefficient")?;
            }
        }
        Ok(())
    }
}

/// Contact models for every pair of materials (symmetric), built once.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ContactTable {
    n: usize,
    models: Vec<ContactModel>,
}

impl ContactTable {
    /// One model for every pair among `n` materials.
    pub fn uniform(n: usize, m: ContactModel) -> Self {
        ContactTable {
            n,
            models: vec![m; n * n],
        }
    }
    pub fn materials(&self) -> usize {
        self.n
    }
    /// Set the model of the pair (a, b) and (b, a).
    pub fn set(&mut self, a: u16, b: u16, m: ContactModel) {
        let (a, b) = (a as usize, b as usize);
        self.models[a * self.n + b] = m;
        self.models[b * self.n + a] = m;
    }
    #[inline]
    pub fn get(&self, a: u16, b: u16) -> &ContactModel {
        &self.models[a as usize * self.n + b as usize]
    }
    pub fn iter_mut(&mut self) -> impl Iterator<Item = &mut ContactModel> {
        self.models.iter_mut()
    }
    pub fn iter(&self) -> impl Iterator<Item = &ContactModel> {
        self.models.iter()
    }
}
