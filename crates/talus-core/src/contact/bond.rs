//! Bonds between two balls: the linear parallel bond (MODELS.md §4) and the contact bond
//! (§5), as pure per-cycle updates. The smooth joint (§6) shares the same record and lives in
//! [`super::joint`].
//!
//! Conventions are those of [`super::law`]: piece 1 is the first ball, n̂ points from 1 to 2,
//! the returned force acts on piece 2 and is `F̄_n n̂ + F̄_s` with F̄_n positive in
//! compression; the returned moment acts on piece 2; piece 1 receives the opposites. Stored
//! shear force and bend moment are global vectors kept in the contact plane with
//! [`Dim::follow_plane`]; the twist moment is a scalar about n̂ (3D only).

use crate::math::{Dim, Vector};
use serde::{Deserialize, Serialize};

/// `state`: never bonded (or unbonded by hand).
pub const NEVER: u8 = 0;
/// `state`: broke in tension.
pub const BROKE_TENSION: u8 = 1;
/// `state`: broke in shear.
pub const BROKE_SHEAR: u8 = 2;
/// `state`: bonded.
pub const BONDED: u8 = 3;

/// How a bond failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum BreakMode {
    Tension,
    Shear,
}

impl BreakMode {
    pub fn name(self) -> &'static str {
        match self {
            BreakMode::Tension => "tension",
            BreakMode::Shear => "shear",
        }
    }
    fn state(self) -> u8 {
        match self {
            BreakMode::Tension => BROKE_TENSION,
            BreakMode::Shear => BROKE_SHEAR,
        }
    }
}

/// Which law a bond record follows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum BondKind {
    /// Linear parallel bond, acting beside the linear contact (`linearpbond`).
    Parallel,
    /// Contact (point) bond, replacing the linear springs while bonded (`linearcbond`).
    Contact,
    /// Smooth joint, replacing the linear model for the pair (`smoothjoint`).
    Joint,
}

/// Parallel-bond stiffness: per unit bond area [Pa/m], or by the deformability method.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum BondStiffness {
    /// k̄_n = Ē*/L, k̄_s = k̄_n/κ̄*, L = R1 + R2 (`pb_deformability emod Ē* kratio κ̄*`).
    Deformability { emod: f64, kratio: f64 },
    /// k̄_n, k̄_s given directly [Pa/m] (`pb_kn`, `pb_ks`).
    PerArea { kn: f64, ks: f64 },
}

impl BondStiffness {
    /// (k̄_n, k̄_s) [Pa/m] for a bond between radii r1 and r2. Independent of λ̄.
    pub fn per_area(&self, r1: f64, r2: f64) -> (f64, f64) {
        match *self {
            BondStiffness::PerArea { kn, ks } => (kn, ks),
            BondStiffness::Deformability { emod, kratio } => {
                let kn = emod / (r1 + r2);
                (kn, kn / kratio)
            }
        }
    }
}

/// Linear parallel bond parameters in the PFC 5+ form (MODELS.md §4.1).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ParallelBondParams {
    /// Radius multiplier λ̄ (`pb_rmul`), > 0.
    pub rmul: f64,
    pub stiffness: BondStiffness,
    /// Tensile strength σ̄_c [Pa] (`pb_ten`).
    pub ten: f64,
    /// Cohesion c̄ [Pa] (`pb_coh`).
    pub coh: f64,
    /// Friction angle φ̄ [degrees] (`pb_fa`), 0 ≤ φ̄ < 90.
    pub fa: f64,
    /// Moment contribution factor β̄ (`pb_mcf`), 0 ≤ β̄ ≤ 1.
    pub mcf: f64,
}

/// The older (PFC 3/4, Potyondy & Cundall 2004) parallel-bond parameters, as the case-study
/// papers give them (MODELS.md §4.7).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Pfc4ParallelBond {
    /// Bond radius factor λ̄ (`pb_radius`).
    pub radius_factor: f64,
    /// Normal bond stiffness per unit area [Pa/m] (`pb_kn`).
    pub kn: f64,
    /// Shear bond stiffness per unit area [Pa/m] (`pb_ks`).
    pub ks: f64,
    /// Normal bond strength σ̄_c [Pa] (`pb_nstrength`).
    pub n_strength: f64,
    /// Shear bond strength τ̄_c [Pa] (`pb_sstrength`).
    pub s_strength: f64,
}

impl From<Pfc4ParallelBond> for ParallelBondParams {
    /// The same model: constant shear strength is c̄ = τ̄_c with φ̄ = 0, and β̄ = 1.
    fn from(p: Pfc4ParallelBond) -> Self {
        ParallelBondParams {
            rmul: p.radius_factor,
            stiffness: BondStiffness::PerArea { kn: p.kn, ks: p.ks },
            ten: p.n_strength,
            coh: p.s_strength,
            fa: 0.0,
            mcf: 1.0,
        }
    }
}

impl ParallelBondParams {
    pub fn validate(&self) -> Result<(), String> {
        let fin = |v: f64, n: &str| {
            if v.is_finite() {
                Ok(())
            } else {
                Err(format!("{n} must be finite, got {v}"))
            }
        };
        if !(self.rmul > 0.0 && self.rmul.is_finite()) {
            return Err(format!("radius multiplier must be > 0, got {}", self.rmul));
        }
        match self.stiffness {
            BondStiffness::Deformability { emod, kratio } => {
                if !(emod > 0.0 && emod.is_finite()) {
                    return Err(format!("bond effective modulus must be > 0, got {emod}"));
                }
                if !(kratio > 0.0 && kratio.is_finite()) {
                    return Err(format!("bond stiffness ratio must be > 0, got {kratio}"));
                }
            }
            BondStiffness::PerArea { kn, ks } => {
                if !(kn > 0.0 && kn.is_finite() && ks >= 0.0 && ks.is_finite()) {
                    return Err(format!(
                        "bond stiffnesses must be kn > 0, ks ≥ 0 [Pa/m], got {kn}, {ks}"
                    ));
                }
            }
        }
        fin(self.ten, "tensile strength")?;
        fin(self.coh, "cohesion")?;
        if self.ten < 0.0 || self.coh < 0.0 {
            return Err("bond strengths must be ≥ 0".into());
        }
        if !(0.0..90.0).contains(&self.fa) {
            return Err(format!(
                "bond friction angle must be in [0, 90) degrees, got {}",
                self.fa
            ));
        }
        if !(0.0..=1.0).contains(&self.mcf) {
            return Err(format!(
                "moment contribution factor must be in [0, 1], got {}",
                self.mcf
            ));
        }
        Ok(())
    }
}

/// Contact-bond strengths, as forces (MODELS.md §5).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ContactBondParams {
    /// Tensile strength T_F [N] (`cb_tenf`).
    pub tensile_force: f64,
    /// Shear strength S_F [N] (`cb_shearf`).
    pub shear_force: f64,
}

/// Bond cross-section (MODELS.md §4.2).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct BondGeometry {
    /// R̄ = λ̄ min(R1, R2) [m].
    pub radius: f64,
    /// Ā: 2R̄·1 m (2D) or πR̄² (3D) [m²].
    pub area: f64,
    /// Ī: (2/3)R̄³ (2D) or πR̄⁴/4 (3D) [m⁴]; both are ĀR̄²/(N+1).
    pub inertia: f64,
    /// J̄ = 2Ī (3D; unused in 2D) [m⁴].
    pub polar: f64,
}

impl BondGeometry {
    pub fn new<D: Dim>(rmul: f64, r1: f64, r2: f64) -> Self {
        let radius = rmul * r1.min(r2);
        let area = D::contact_area(radius);
        let inertia = area * radius * radius / (D::N as f64 + 1.0);
        BondGeometry {
            radius,
            area,
            inertia,
            polar: 2.0 * inertia,
        }
    }
}

/// The energy ½F²/k of a linear spring carrying a force (or moment) of square `f2` with
/// stiffness k [J]; zero where the spring has no stiffness.
pub(crate) fn spring_energy(f2: f64, k: f64) -> f64 {
    if k > 0.0 {
        0.5 * f2 / k
    } else {
        0.0
    }
}

/// One bond (parallel, contact or smooth joint) between two balls: its parameters and its
/// state. Strengths are per bond, so that they can be drawn from a distribution.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(bound = "")]
pub struct Bond<D: Dim> {
    pub kind: BondKind,
    /// [`NEVER`], [`BROKE_TENSION`], [`BROKE_SHEAR`] or [`BONDED`].
    pub state: u8,
    /// Permanent ids of the two balls (id1 is piece 1 when bonded).
    pub id1: u32,
    pub id2: u32,
    /// Materials of the two balls.
    pub mat1: u16,
    pub mat2: u16,
    /// Normal force F̄_n [N], compression positive.
    pub fn_: f64,
    /// Shear force F̄_s on piece 2 [N], global, in the contact (or joint) plane.
    pub fs: D::Vector,
    /// Twist moment M̄_t about n̂ [N·m] (3D only).
    pub mt: f64,
    /// Bend moment M̄_b on piece 2 [N·m] (3D: in the contact plane; 2D: the out-of-plane scalar).
    pub mb: D::Ang,
    pub geom: BondGeometry,
    /// Parallel bond and smooth joint: k̄_n, k̄_s [Pa/m]. Contact bond: k_n, k_s [N/m].
    pub kn: f64,
    pub ks: f64,
    /// Parallel bond, smooth joint: σ̄_c [Pa]. Contact bond: T_F [N].
    pub ten: f64,
    /// Parallel bond, smooth joint: cohesion [Pa]. Contact bond: S_F [N].
    pub coh: f64,
    /// tan of the bond friction angle (parallel bond, bonded smooth joint).
    pub tan_fa: f64,
    /// Moment contribution factor β̄ (parallel bond).
    pub mcf: f64,
    /// Friction coefficient of the unbonded law (contact bond: the linear model's μ;
    /// smooth joint: `sj_fric`).
    pub mu: f64,
    /// Smooth joint: unit joint normal pointing from ball 1's side to ball 2's side.
    pub jn: D::Vector,
    /// Smooth joint: tan of the dilation angle ψ.
    pub tan_psi: f64,
    /// Smooth joint: large-strain mode (active only while bonded or overlapping).
    pub large_strain: bool,
}

impl<D: Dim> Bond<D> {
    fn blank(kind: BondKind, geom: BondGeometry) -> Self {
        Bond {
            kind,
            state: BONDED,
            id1: 0,
            id2: 0,
            mat1: 0,
            mat2: 0,
            fn_: 0.0,
            fs: D::Vector::ZERO,
            mt: 0.0,
            mb: D::Ang::ZERO,
            geom,
            kn: 0.0,
            ks: 0.0,
            ten: 0.0,
            coh: 0.0,
            tan_fa: 0.0,
            mcf: 1.0,
            mu: 0.0,
            jn: D::Vector::ZERO,
            tan_psi: 0.0,
            large_strain: false,
        }
    }

    /// A new parallel bond between radii r1, r2, with zero force and moment.
    pub fn parallel(p: &ParallelBondParams, r1: f64, r2: f64) -> Self {
        let (kn, ks) = p.stiffness.per_area(r1, r2);
        Bond {
            kn,
            ks,
            ten: p.ten,
            coh: p.coh,
            tan_fa: p.fa.to_radians().tan(),
            mcf: p.mcf,
            ..Self::blank(BondKind::Parallel, BondGeometry::new::<D>(p.rmul, r1, r2))
        }
    }

    /// A new contact bond with the linear springs (k_n, k_s) [N/m] and friction μ of the
    /// pair's contact model.
    pub fn contact(p: &ContactBondParams, kn: f64, ks: f64, mu: f64, r1: f64, r2: f64) -> Self {
        Bond {
            kn,
            ks,
            ten: p.tensile_force,
            coh: p.shear_force,
            mu,
            ..Self::blank(BondKind::Contact, BondGeometry::new::<D>(1.0, r1, r2))
        }
    }

    #[inline]
    pub fn is_bonded(&self) -> bool {
        self.state == BONDED
    }

    /// Bond normal stiffness K̄_n = k̄_n Ā and shear stiffness K̄_s [N/m] (contact bond: k_n, k_s),
    /// and angular stiffnesses (twist k̄_s J̄, bend k̄_n Ī) [N·m/rad], for the timestep.
    /// Zero once a parallel or contact bond has broken; a smooth joint keeps its stiffness
    /// (it replaces the linear contact whether bonded or not).
    pub fn stiffness(&self) -> (f64, f64, f64, f64) {
        let g = &self.geom;
        if self.kind == BondKind::Joint {
            return (self.kn * g.area, self.ks * g.area, 0.0, 0.0);
        }
        if !self.is_bonded() {
            return (0.0, 0.0, 0.0, 0.0);
        }
        match self.kind {
            BondKind::Parallel => (
                self.kn * g.area,
                self.ks * g.area,
                self.ks * g.polar,
                self.kn * g.inertia,
            ),
            BondKind::Contact => (self.kn, self.ks, 0.0, 0.0),
            BondKind::Joint => unreachable!("handled above"),
        }
    }

    /// Elastic energy stored in the bond [J]: ½F̄_n²/K̄_n + ½|F̄_s|²/K̄_s + ½M̄_t²/(k̄_sJ̄) +
    /// ½|M̄_b|²/(k̄_nĪ) with the stiffnesses of [`Bond::stiffness`], each term where its
    /// stiffness is not zero (PFC's bond strain energy). Zero once a parallel or contact bond
    /// has broken.
    pub fn strain_energy(&self) -> f64 {
        let (kn, ks, kt, kb) = self.stiffness();
        spring_energy(self.fn_ * self.fn_, kn)
            + spring_energy(self.fs.norm2(), ks)
            + spring_energy(self.mt * self.mt, kt)
            + spring_energy(self.mb.norm2(), kb)
    }

    /// Peripheral stresses (σ̄, τ̄) of a parallel bond [Pa], tension positive (§4.4).
    pub fn peripheral_stresses(&self) -> (f64, f64) {
        let g = &self.geom;
        let sigma = -self.fn_ / g.area + self.mcf * self.mb.norm() * g.radius / g.inertia;
        let tau = self.fs.norm() / g.area + self.mcf * self.mt.abs() * g.radius / g.polar;
        (sigma, tau)
    }

    /// Shear strength τ̄_c [Pa] of a parallel bond at its current average normal stress (§4.5).
    pub fn shear_strength(&self) -> f64 {
        let sigma = -self.fn_ / self.geom.area;
        let ten = if self.is_bonded() { self.ten } else { 0.0 };
        self.coh - sigma.min(ten) * self.tan_fa
    }

    fn clear(&mut self, mode: BreakMode) {
        self.state = mode.state();
        self.fn_ = 0.0;
        self.fs = D::Vector::ZERO;
        self.mt = 0.0;
        self.mb = D::Ang::ZERO;
    }
}

/// The kinematics of a bonded pair over one cycle.
#[derive(Clone, Copy, Debug)]
pub struct BondKinematics<D: Dim> {
    /// Unit normal from piece 1 to piece 2.
    pub n: D::Vector,
    /// Contact gap g_c [m] (negative when overlapping).
    pub gap: f64,
    /// Relative displacement increment of 2 w.r.t. 1 at the contact point, V_c Δt [m].
    pub dd: D::Vector,
    /// Relative rotation increment (ω2 − ω1)Δt [rad].
    pub dtheta: D::Ang,
    /// Turn of the contact frame about n̂ this cycle, ½(ω1+ω2)·n̂ Δt [rad].
    pub twist: f64,
}

impl<D: Dim> BondKinematics<D> {
    /// From the contact velocities of [`super::PairState`]: V_c, ω2 − ω1 and the mean spin
    /// about n̂.
    #[inline]
    pub fn from_velocities(
        n: D::Vector,
        gap: f64,
        vc: D::Vector,
        dw: D::Ang,
        spin_n: f64,
        dt: f64,
    ) -> Self {
        BondKinematics {
            n,
            gap,
            dd: vc * dt,
            dtheta: dw * dt,
            twist: spin_n * dt,
        }
    }
    /// Normal displacement increment Δδ_n, positive when approaching [m].
    #[inline]
    pub fn ddn(&self) -> f64 {
        -self.dd.dot(self.n)
    }
    /// Shear displacement increment Δδ_s [m].
    #[inline]
    pub fn dds(&self) -> D::Vector {
        self.dd - self.n * self.dd.dot(self.n)
    }
}

/// What a failed bond reports.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct BreakInfo {
    pub mode: BreakMode,
    /// Normal stress at failure (peripheral σ̄ for a parallel bond; average for a contact bond
    /// or a joint), tension positive [Pa].
    pub sigma: f64,
    /// Shear stress at failure [Pa].
    pub tau: f64,
    /// The strength that was exceeded [Pa] (contact bond: [N]).
    pub strength: f64,
}

/// Force and moment of a bond on piece 2 this cycle.
#[derive(Clone, Copy, Debug)]
pub struct BondForce<D: Dim> {
    pub f: D::Vector,
    pub m: D::Ang,
    /// The bond replaces the linear contact for this pair this cycle (contact bond while
    /// bonded and on its breaking cycle, every smooth joint).
    pub replaces_linear: bool,
    /// Contact bond broken in shear: the normal and shear force the linear contact carries on
    /// with (PFC leaves the forces unaltered).
    pub handover: Option<(f64, D::Vector)>,
    /// On a contact bond's breaking cycle: its normal and shear force with this cycle's
    /// increments, before it let go (for the energy ledger).
    pub held: (f64, D::Vector),
    pub broke: Option<BreakInfo>,
    /// On a parallel or contact bond's breaking cycle: the elastic energy it held with this
    /// cycle's increments, before it let go [J] (for the energy ledger).
    pub stored: f64,
}

impl<D: Dim> BondForce<D> {
    const NONE: Self = BondForce {
        f: <D::Vector as Vector>::ZERO,
        m: <D::Ang as Vector>::ZERO,
        replaces_linear: false,
        handover: None,
        held: (0.0, <D::Vector as Vector>::ZERO),
        broke: None,
        stored: 0.0,
    };
}

/// One cycle of any bond kind. Does nothing (zero force) for a broken parallel or contact
/// bond.
#[inline(always)]
pub fn update<D: Dim>(b: &mut Bond<D>, k: &BondKinematics<D>) -> BondForce<D> {
    match b.kind {
        BondKind::Parallel => parallel_update(b, k),
        BondKind::Contact => contact_update(b, k),
        BondKind::Joint => super::joint::joint_update(b, k),
    }
}

/// One cycle of a linear parallel bond (MODELS.md §4.3–4.5): rotate the stored shear force
/// and bend moment with the contact plane, add the increments, then check tension (peripheral
/// σ̄ ≥ σ̄_c) and shear (τ̄ ≥ τ̄_c). On failure the bond carries nothing from this cycle on.
#[inline(always)]
pub fn parallel_update<D: Dim>(b: &mut Bond<D>, k: &BondKinematics<D>) -> BondForce<D> {
    if b.state != BONDED {
        return BondForce::NONE;
    }
    let n = k.n;
    let g = b.geom;
    b.fs = D::follow_plane(b.fs, n, k.twist);
    b.mb = D::follow_plane_ang(b.mb, n, k.twist);
    b.fn_ += b.kn * g.area * k.ddn();
    b.fs -= k.dds() * (b.ks * g.area);
    b.mt -= b.ks * g.polar * D::twist(k.dtheta, n);
    b.mb -= D::bend(k.dtheta, n) * (b.kn * g.inertia);
    let (sigma, tau) = b.peripheral_stresses();
    let tau_c = b.shear_strength();
    let broke = if sigma >= b.ten {
        Some(BreakInfo {
            mode: BreakMode::Tension,
            sigma,
            tau,
            strength: b.ten,
        })
    } else if tau >= tau_c {
        Some(BreakInfo {
            mode: BreakMode::Shear,
            sigma,
            tau,
            strength: tau_c,
        })
    } else {
        None
    };
    if let Some(info) = broke {
        let stored = b.strain_energy();
        b.clear(info.mode);
        return BondForce {
            broke: Some(info),
            stored,
            ..BondForce::NONE
        };
    }
    let twist_axis = <D::Ang as Vector>::from3(n.to3());
    BondForce {
        f: n * b.fn_ + b.fs,
        m: b.mb + twist_axis * b.mt,
        ..BondForce::NONE
    }
}

/// One cycle of a contact bond (MODELS.md §5): incremental normal and shear springs with the
/// contact stiffnesses, from zero at bonding, tension allowed, no Coulomb limit; breaks when
/// the tension reaches T_F (all force removed) or |F_s| reaches S_F (forces handed to the
/// linear contact when they are admissible there, otherwise reduced to the Coulomb limit).
#[inline(always)]
pub fn contact_update<D: Dim>(b: &mut Bond<D>, k: &BondKinematics<D>) -> BondForce<D> {
    if b.state != BONDED {
        return BondForce::NONE;
    }
    let n = k.n;
    b.fs = D::follow_plane(b.fs, n, k.twist);
    b.fn_ += b.kn * k.ddn();
    b.fs -= k.dds() * b.ks;
    let area = b.geom.area;
    if -b.fn_ >= b.ten {
        let info = BreakInfo {
            mode: BreakMode::Tension,
            sigma: -b.fn_ / area,
            tau: b.fs.norm() / area,
            strength: b.ten,
        };
        let stored = b.strain_energy();
        let held = (b.fn_, b.fs);
        b.clear(BreakMode::Tension);
        return BondForce {
            replaces_linear: true,
            broke: Some(info),
            held,
            stored,
            ..BondForce::NONE
        };
    }
    let fsm = b.fs.norm();
    if fsm >= b.coh {
        let info = BreakInfo {
            mode: BreakMode::Shear,
            sigma: -b.fn_ / area,
            tau: fsm / area,
            strength: b.coh,
        };
        // Unaltered when admissible for the linear contact (compressive, within μF_n);
        // otherwise no tension and the Coulomb limit.
        let fnv = b.fn_.max(0.0);
        let lim = b.mu * fnv;
        let fs = if fsm > lim { b.fs * (lim / fsm) } else { b.fs };
        let stored = b.strain_energy();
        let held = (b.fn_, b.fs);
        b.clear(BreakMode::Shear);
        return BondForce {
            f: n * fnv + fs,
            replaces_linear: true,
            handover: Some((fnv, fs)),
            held,
            broke: Some(info),
            stored,
            ..BondForce::NONE
        };
    }
    BondForce {
        f: n * b.fn_ + b.fs,
        replaces_linear: true,
        ..BondForce::NONE
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::{D2, D3};
    use glam::{DVec2, DVec3};

    fn rel(a: f64, b: f64) -> f64 {
        (a - b).abs() / b.abs().max(1e-300)
    }

    fn pb() -> ParallelBondParams {
        ParallelBondParams {
            rmul: 0.8,
            stiffness: BondStiffness::Deformability {
                emod: 40e9,
                kratio: 2.5,
            },
            ten: 20e6,
            coh: 30e6,
            fa: 35.0,
            mcf: 1.0,
        }
    }

    fn kin<D: Dim>(n: D::Vector, dd: D::Vector, dth: D::Ang) -> BondKinematics<D> {
        BondKinematics {
            n,
            gap: 0.0,
            dd,
            dtheta: dth,
            twist: 0.0,
        }
    }

    #[test]
    fn geometry_and_stiffness_formulas() {
        let (r1, r2) = (1.0e-3, 1.5e-3);
        let g2 = BondGeometry::new::<D2>(0.8, r1, r2);
        let rb = 0.8e-3;
        assert!(rel(g2.area, 2.0 * rb) < 1e-15);
        assert!(rel(g2.inertia, 2.0 / 3.0 * rb.powi(3)) < 1e-14);
        let g3 = BondGeometry::new::<D3>(0.8, r1, r2);
        let pi = std::f64::consts::PI;
        assert!(rel(g3.area, pi * rb * rb) < 1e-15);
        assert!(rel(g3.inertia, 0.25 * pi * rb.powi(4)) < 1e-14);
        assert!(rel(g3.polar, 0.5 * pi * rb.powi(4)) < 1e-14);
        // Deformability: k̄_n = Ē*/(R1+R2), independent of λ̄.
        let b = Bond::<D3>::parallel(&pb(), r1, r2);
        assert!(rel(b.kn, 40e9 / 2.5e-3) < 1e-15);
        assert!(rel(b.ks, 40e9 / 2.5e-3 / 2.5) < 1e-15);
        // The PFC 4 form is the same model with φ̄ = 0, β̄ = 1.
        let old = Pfc4ParallelBond {
            radius_factor: 0.4,
            kn: 150e6,
            ks: 200e6,
            n_strength: 310e3,
            s_strength: 140e3,
        };
        let p: ParallelBondParams = old.into();
        assert_eq!(
            (p.rmul, p.ten, p.coh, p.fa, p.mcf),
            (0.4, 310e3, 140e3, 0.0, 1.0)
        );
        let b = Bond::<D2>::parallel(&p, 2.0, 2.5);
        assert_eq!((b.kn, b.ks), (150e6, 200e6));
        assert!(rel(b.shear_strength(), 140e3) < 1e-15);
    }

    /// Pull apart along n̂ in one increment to a force a fraction 1e-9 below, then above,
    /// σ̄_c Ā: intact, then broken in tension. The force is k̄_n Ā Δδ exactly (one product).
    fn tension_case<D: Dim>(n: D::Vector) {
        let p = pb();
        let b0 = Bond::<D>::parallel(&p, 1e-3, 1e-3);
        let ka = b0.kn * b0.geom.area;
        let f_break = p.ten * b0.geom.area;
        for (factor, should_break) in [(1.0 - 1e-9, false), (1.0 + 1e-9, true)] {
            let mut b = b0;
            let open = factor * f_break / ka; // opening displacement
            let out = parallel_update(&mut b, &kin::<D>(n, n * open, D::Ang::ZERO));
            if should_break {
                let info = out.broke.expect("breaks");
                assert_eq!(info.mode, BreakMode::Tension);
                assert!(rel(info.sigma, factor * p.ten) < 1e-12);
                assert_eq!(b.state, BROKE_TENSION);
                assert_eq!(out.f, D::Vector::ZERO);
                assert_eq!(b.stiffness(), (0.0, 0.0, 0.0, 0.0));
            } else {
                assert!(out.broke.is_none());
                // Force on 2 pulls it back towards 1: −k̄_nĀ·opening along n̂.
                assert!(rel(out.f.dot(n), -factor * f_break) < 1e-12);
                assert!(rel(b.peripheral_stresses().0, factor * p.ten) < 1e-12);
            }
        }
    }

    #[test]
    fn pure_tension_breaks_at_tensile_strength_times_area() {
        tension_case::<D2>(DVec2::new(0.6, 0.8));
        tension_case::<D3>(DVec3::new(2.0, -1.0, 2.0) / 3.0);
    }

    /// Compress to average normal stress σ_c (compression), then shear in one increment to just
    /// below and just above τ̄_c = c̄ + σ_c tan φ̄.
    fn shear_case<D: Dim>(n: D::Vector, t: D::Vector) {
        let p = pb();
        let mut b0 = Bond::<D>::parallel(&p, 1e-3, 2e-3);
        let a = b0.geom.area;
        let sig_c = 10e6;
        let k0 = kin::<D>(n, n * (-sig_c / b0.kn), D::Ang::ZERO);
        parallel_update(&mut b0, &k0);
        assert!(rel(b0.fn_, sig_c * a) < 1e-12);
        let tau_c = p.coh + sig_c * p.fa.to_radians().tan();
        assert!(rel(b0.shear_strength(), tau_c) < 1e-12);
        for (factor, should_break) in [(1.0 - 1e-9, false), (1.0 + 1e-9, true)] {
            let mut b = b0;
            let slide = factor * tau_c / b.ks; // τ = k̄_s·slide
            let out = parallel_update(&mut b, &kin::<D>(n, t * slide, D::Ang::ZERO));
            if should_break {
                let info = out.broke.expect("breaks");
                assert_eq!(info.mode, BreakMode::Shear);
                assert!(rel(info.tau, factor * tau_c) < 1e-12);
                assert!(rel(info.strength, tau_c) < 1e-12);
                assert_eq!(b.state, BROKE_SHEAR);
            } else {
                assert!(out.broke.is_none());
                // Shear force on 2 opposes its displacement: −k̄_sĀ·slide along t̂.
                assert!(rel(out.f.dot(t), -factor * tau_c * a) < 1e-12);
                assert!(rel(out.f.dot(n), sig_c * a) < 1e-12);
            }
        }
        // In tension beyond σ̄_c the strength stops falling: τ̄_c = c̄ − σ̄_c tan φ̄.
        let mut b = b0;
        b.fn_ = -2.0 * p.ten * a;
        assert!(rel(b.shear_strength(), p.coh - p.ten * p.fa.to_radians().tan()) < 1e-12);
    }

    #[test]
    fn pure_shear_breaks_at_mohr_coulomb_strength() {
        shear_case::<D2>(DVec2::new(0.6, 0.8), DVec2::new(-0.8, 0.6));
        shear_case::<D3>(
            DVec3::new(2.0, -1.0, 2.0) / 3.0,
            DVec3::new(1.0, 2.0, 0.0) / 5f64.sqrt(),
        );
    }

    /// Bend in one increment: M̄_b = −k̄_n Ī Δθ_b, σ̄ = β̄|M̄_b|R̄/Ī = β̄ k̄_n R̄ |Δθ_b|; breaks when σ̄
    /// reaches σ̄_c. Twist (3D) gives M̄_t = −k̄_s J̄ Δθ_t and τ̄ = β̄ k̄_s R̄ |Δθ_t|.
    fn bending_case<D: Dim>(n: D::Vector, bend_axis: D::Ang) {
        let mut p = pb();
        p.mcf = 0.7;
        let b0 = Bond::<D>::parallel(&p, 1e-3, 1e-3);
        let g = b0.geom;
        let th_c = p.ten / (p.mcf * b0.kn * g.radius);
        for (factor, should_break) in [(1.0 - 1e-9, false), (1.0 + 1e-9, true)] {
            let mut b = b0;
            let out = parallel_update(
                &mut b,
                &kin::<D>(n, D::Vector::ZERO, bend_axis * (factor * th_c)),
            );
            if should_break {
                let info = out.broke.expect("breaks");
                assert_eq!(info.mode, BreakMode::Tension);
                assert!(rel(info.sigma, factor * p.ten) < 1e-12);
            } else {
                assert!(out.broke.is_none());
                assert!(rel(out.m.norm(), b0.kn * g.inertia * factor * th_c) < 1e-12);
                assert!(out.m.dot(bend_axis) < 0.0);
                assert_eq!(out.f, D::Vector::ZERO);
            }
        }
    }

    #[test]
    fn bending_breaks_at_peripheral_stress() {
        bending_case::<D2>(DVec2::new(0.6, 0.8), 1.0);
        let n = DVec3::new(2.0, -1.0, 2.0) / 3.0;
        bending_case::<D3>(n, DVec3::new(1.0, 2.0, 0.0) / 5f64.sqrt());
    }

    #[test]
    fn twist_stiffness_and_shear_stress_3d() {
        let p = pb();
        let mut b = Bond::<D3>::parallel(&p, 1e-3, 1e-3);
        let n = DVec3::Z;
        let dth = 1e-5;
        let out = parallel_update(&mut b, &kin::<D3>(n, DVec3::ZERO, n * dth));
        assert!(out.broke.is_none());
        assert!(rel(out.m.z, -b.ks * b.geom.polar * dth) < 1e-12);
        assert!(rel(b.peripheral_stresses().1, b.ks * b.geom.radius * dth) < 1e-12);
        // Break in shear by twist alone, at τ̄ = τ̄_c = c̄ (σ = 0).
        let th_c = p.coh / (b.ks * b.geom.radius);
        let mut b2 = Bond::<D3>::parallel(&p, 1e-3, 1e-3);
        let o2 = parallel_update(
            &mut b2,
            &kin::<D3>(n, DVec3::ZERO, n * (th_c * (1.0 + 1e-9))),
        );
        assert_eq!(o2.broke.map(|i| i.mode), Some(BreakMode::Shear));
    }

    #[test]
    fn stored_shear_follows_the_rotating_plane() {
        // Shear, then turn the normal a little: the stored force stays ⊥ n̂ with its length.
        let p = pb();
        let mut b = Bond::<D3>::parallel(&p, 1e-3, 1e-3);
        parallel_update(&mut b, &kin::<D3>(DVec3::Z, DVec3::X * 1e-8, DVec3::ZERO));
        let l0 = b.fs.length();
        let n1 = DVec3::new(1e-4, 0.0, 1.0).normalize();
        parallel_update(&mut b, &kin::<D3>(n1, DVec3::ZERO, DVec3::ZERO));
        assert!(b.fs.dot(n1).abs() < 1e-12 * l0);
        assert!(rel(b.fs.length(), l0) < 1e-12);
    }

    fn contact_bond_case<D: Dim>(n: D::Vector, t: D::Vector) {
        let p = ContactBondParams {
            tensile_force: 50.0,
            shear_force: 80.0,
        };
        let (kn, ks) = (1e7, 4e6);
        let b0 = Bond::<D>::contact(&p, kn, ks, 0.5, 1e-3, 1e-3);
        for (factor, should_break) in [(1.0 - 1e-9, false), (1.0 + 1e-9, true)] {
            let mut b = b0;
            let out = contact_update(&mut b, &kin::<D>(n, n * (factor * 50.0 / kn), D::Ang::ZERO));
            assert!(out.replaces_linear);
            assert_eq!(
                out.broke.map(|i| i.mode),
                should_break.then_some(BreakMode::Tension)
            );
            if !should_break {
                assert!(rel(out.f.dot(n), -factor * 50.0) < 1e-12);
            } else {
                assert_eq!(out.f, D::Vector::ZERO);
            }
        }
        // Shear under compression 200 N: breaks at S_F; μF_n = 100 ≥ 80, so the force stays.
        let mut c = b0;
        contact_update(&mut c, &kin::<D>(n, n * (-200.0 / kn), D::Ang::ZERO));
        for (factor, should_break) in [(1.0 - 1e-9, false), (1.0 + 1e-9, true)] {
            let mut b = c;
            let out = contact_update(&mut b, &kin::<D>(n, t * (factor * 80.0 / ks), D::Ang::ZERO));
            assert_eq!(
                out.broke.map(|i| i.mode),
                should_break.then_some(BreakMode::Shear)
            );
            assert!(rel(out.f.dot(t), -factor * 80.0) < 1e-12);
            if should_break {
                let (fnv, fs) = out.handover.unwrap();
                assert!(rel(fnv, 200.0) < 1e-12);
                assert!(rel(fs.dot(t), -factor * 80.0) < 1e-12);
            }
        }
    }

    #[test]
    fn contact_bond_breaks_at_force_strengths() {
        contact_bond_case::<D2>(DVec2::new(0.6, 0.8), DVec2::new(-0.8, 0.6));
        contact_bond_case::<D3>(
            DVec3::new(2.0, -1.0, 2.0) / 3.0,
            DVec3::new(1.0, 2.0, 0.0) / 5f64.sqrt(),
        );
    }
}
