//! Smooth joints (Mas Ivars et al. 2011; MODELS.md §6): planes and joint sets, which ball
//! pairs they cut, and the smooth-joint force law resolved on the joint plane.

use super::bond::{
    Bond, BondForce, BondGeometry, BondKind, BondKinematics, BreakInfo, BreakMode, BONDED,
    BROKE_SHEAR, BROKE_TENSION, NEVER,
};
use crate::math::{Dim, Vector};
use serde::{Deserialize, Serialize};

/// Smooth-joint properties (`sj_*`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SmoothJointParams {
    /// Normal and shear stiffness per unit area k_n, k_s [Pa/m].
    pub kn: f64,
    pub ks: f64,
    /// Friction coefficient μ of the unbonded joint.
    pub friction: f64,
    /// Dilation angle ψ [degrees].
    pub dilation: f64,
    /// Start bonded (state 3) with these strengths; unbonded otherwise.
    pub bonded: bool,
    /// Bond tensile strength σ_c [Pa].
    pub ten: f64,
    /// Bond cohesion c [Pa].
    pub coh: f64,
    /// Bond friction angle φ_b [degrees].
    pub fa: f64,
    /// Radius multiplier λ: R̄ = λ min(R1, R2).
    pub rmul: f64,
    /// Large-strain mode: active only while bonded or while the balls overlap.
    pub large_strain: bool,
}

impl SmoothJointParams {
    /// Negated comparisons reject NaN as well.
    #[allow(clippy::neg_cmp_op_on_partial_ord)]
    pub fn validate(&self) -> Result<(), String> {
        if !(self.kn > 0.0 && self.kn.is_finite() && self.ks >= 0.0 && self.ks.is_finite()) {
            return Err(format!(
                "joint stiffnesses must be kn > 0, ks ≥ 0 [Pa/m], got {}, {}",
                self.kn, self.ks
            ));
        }
        if !(self.friction >= 0.0 && self.friction.is_finite()) {
            return Err(format!("joint friction must be ≥ 0, got {}", self.friction));
        }
        if !(0.0..90.0).contains(&self.dilation) || !(0.0..90.0).contains(&self.fa) {
            return Err("joint dilation and friction angles must be in [0, 90) degrees".into());
        }
        if !(self.rmul > 0.0) || self.ten < 0.0 || self.coh < 0.0 {
            return Err("joint radius multiplier must be > 0 and strengths ≥ 0".into());
        }
        Ok(())
    }
}

/// Unit normal of a plane from its dip and dip direction [degrees] (MODELS.md §6):
/// 3D (sin θ_p sin θ_d, sin θ_p cos θ_d, cos θ_p); 2D (sin θ_p, cos θ_p), the dip direction
/// ignored.
pub fn dip_normal<D: Dim>(dip: f64, dip_direction: f64) -> D::Vector {
    let (p, d) = (dip.to_radians(), dip_direction.to_radians());
    if D::N == 2 {
        D::Vector::from3([p.sin(), p.cos(), 0.0])
    } else {
        D::Vector::from3([p.sin() * d.sin(), p.sin() * d.cos(), p.cos()])
    }
}

/// A family of parallel joint planes: through `origin` and offset by multiples of `spacing`
/// along the normal, within `span` of the origin; each plane limited in-plane to a disc
/// (3D) or segment (2D) of radius `extent` about its centre, or unbounded.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(bound = "")]
pub struct JointSet<D: Dim> {
    /// Unit normal (surface 2 is the side it points into).
    pub normal: D::Vector,
    pub origin: D::Vector,
    /// Distance between planes [m]; 0 (or `span` = 0) for a single plane.
    pub spacing: f64,
    /// Planes lie within ±span/2 of the origin along the normal [m].
    pub span: f64,
    /// In-plane radius of each plane about its centre [m]; `f64::INFINITY` for unbounded.
    pub extent: f64,
}

impl<D: Dim> JointSet<D> {
    /// One unbounded plane through `point` with the given dip and dip direction [degrees].
    pub fn plane(dip: f64, dip_direction: f64, point: D::Vector) -> Self {
        JointSet {
            normal: dip_normal::<D>(dip, dip_direction),
            origin: point,
            spacing: 0.0,
            span: 0.0,
            extent: f64::INFINITY,
        }
    }

    /// Offsets of the planes along the normal [m].
    pub fn offsets(&self) -> Vec<f64> {
        if self.spacing <= 0.0 || self.span <= 0.0 {
            return vec![0.0];
        }
        let k = (0.5 * self.span / self.spacing + 1e-9).floor() as i64;
        (-k..=k).map(|i| i as f64 * self.spacing).collect()
    }

    /// If the segment from `x1` to `x2` (ball centres) crosses one of the planes at a point
    /// within its extent, the joint normal oriented from ball 1's side to ball 2's side.
    pub fn cut(&self, x1: D::Vector, x2: D::Vector) -> Option<D::Vector> {
        let n = self.normal;
        let (s1, s2) = ((x1 - self.origin).dot(n), (x2 - self.origin).dot(n));
        for off in self.offsets() {
            let (a, b) = (s1 - off, s2 - off);
            let crosses = (a < 0.0 && b >= 0.0) || (b < 0.0 && a >= 0.0);
            if !crosses {
                continue;
            }
            if self.extent.is_finite() {
                // Crossing point of the centre line with the plane.
                let t = a / (a - b);
                let xc = x1 + (x2 - x1) * t;
                let centre = self.origin + n * off;
                let d = xc - centre;
                let inplane = d - n * d.dot(n);
                if inplane.norm() > self.extent {
                    continue;
                }
            }
            return Some(if b >= 0.0 { n } else { -n });
        }
        None
    }
}

impl<D: Dim> Bond<D> {
    /// A smooth joint between radii r1, r2 with joint normal `jn` (from ball 1's side to ball
    /// 2's side).
    pub fn joint(p: &SmoothJointParams, jn: D::Vector, r1: f64, r2: f64) -> Self {
        let mut b = Bond::parallel(
            &super::bond::ParallelBondParams {
                rmul: p.rmul,
                stiffness: super::bond::BondStiffness::PerArea { kn: p.kn, ks: p.ks },
                ten: p.ten,
                coh: p.coh,
                fa: p.fa,
                mcf: 0.0,
            },
            r1,
            r2,
        );
        b.kind = BondKind::Joint;
        b.geom = BondGeometry::new::<D>(p.rmul, r1, r2);
        b.state = if p.bonded { BONDED } else { NEVER };
        b.mu = p.friction;
        b.jn = jn / jn.norm();
        b.tan_psi = p.dilation.to_radians().tan();
        b.large_strain = p.large_strain;
        b
    }
}

/// One cycle of the smooth-joint law (MODELS.md §6). The relative displacement of the
/// contact is resolved on the fixed joint frame, so the stored forces need no rotation. The
/// joint carries no moment.
///
/// Dilation order: the trial shear force is limited with the normal force of this cycle
/// before the dilation increment, and the dilation then raises F_n
/// (ΔF_n = k_nĀ tan ψ · u_s^plastic), following Mas Ivars et al. (2011) as summarised in
/// MODELS.md §6 (flagged there as the uncertain point).
#[inline]
pub fn joint_update<D: Dim>(b: &mut Bond<D>, k: &BondKinematics<D>) -> BondForce<D> {
    let jn = b.jn;
    let a = b.geom.area;
    let inactive = |b: &mut Bond<D>| {
        b.fn_ = 0.0;
        b.fs = D::Vector::ZERO;
        BondForce {
            f: D::Vector::ZERO,
            m: D::Ang::ZERO,
            replaces_linear: true,
            handover: None,
            held: (0.0, D::Vector::ZERO),
            broke: None,
            stored: 0.0,
        }
    };
    if b.state != BONDED && b.large_strain && k.gap > 0.0 {
        return inactive(b);
    }
    let d_n = k.dd.dot(jn);
    let ddn = -d_n;
    let dds = k.dd - jn * d_n;
    b.fn_ += b.kn * a * ddn;
    let trial = b.fs - dds * (b.ks * a);
    let mut broke = None;
    if b.state == BONDED {
        if -b.fn_ >= b.ten * a {
            let info = BreakInfo {
                mode: BreakMode::Tension,
                sigma: -b.fn_ / a,
                tau: trial.norm() / a,
                strength: b.ten,
            };
            b.state = BROKE_TENSION;
            let mut out = inactive(b);
            out.broke = Some(info);
            return out;
        }
        let tau_c = b.coh + (b.fn_ / a) * b.tan_fa;
        if trial.norm() >= tau_c * a {
            broke = Some(BreakInfo {
                mode: BreakMode::Shear,
                sigma: -b.fn_ / a,
                tau: trial.norm() / a,
                strength: tau_c,
            });
            b.state = BROKE_SHEAR;
        } else {
            b.fs = trial;
            return BondForce {
                f: jn * b.fn_ + b.fs,
                m: D::Ang::ZERO,
                replaces_linear: true,
                handover: None,
                held: (0.0, D::Vector::ZERO),
                broke: None,
                stored: 0.0,
            };
        }
    }
    // Unbonded (or broken this cycle in shear).
    if b.fn_ <= 0.0 {
        let mut out = inactive(b);
        out.broke = broke;
        return out;
    }
    let fs_max = b.mu * b.fn_;
    let tn = trial.norm();
    if tn <= fs_max {
        b.fs = trial;
    } else {
        b.fs = if tn > 0.0 {
            trial * (fs_max / tn)
        } else {
            trial
        };
        if b.ks > 0.0 {
            let u_plastic = (tn - fs_max) / (b.ks * a);
            b.fn_ += u_plastic * b.kn * a * b.tan_psi;
        }
    }
    BondForce {
        f: jn * b.fn_ + b.fs,
        m: D::Ang::ZERO,
        replaces_linear: true,
        handover: None,
        held: (0.0, D::Vector::ZERO),
        broke,
        stored: 0.0,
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

    fn params() -> SmoothJointParams {
        SmoothJointParams {
            kn: 2e9,
            ks: 1e9,
            friction: 0.5,
            dilation: 0.0,
            bonded: true,
            ten: 1e5,
            coh: 3e5,
            fa: 30.0,
            rmul: 1.0,
            large_strain: false,
        }
    }

    fn kin<D: Dim>(dd: D::Vector) -> BondKinematics<D> {
        // The contact normal does not matter to the joint: use an arbitrary one.
        BondKinematics {
            n: D::Vector::from3([1.0, 0.0, 0.0]),
            gap: 0.0,
            dd,
            dtheta: D::Ang::ZERO,
            twist: 0.0,
        }
    }

    #[test]
    fn normals_from_dip_and_direction() {
        let n = dip_normal::<D3>(90.0, 90.0);
        assert!((n - DVec3::X).length() < 1e-15);
        let n = dip_normal::<D3>(0.0, 123.0);
        assert!((n - DVec3::Z).length() < 1e-15);
        let n = dip_normal::<D2>(30.0, 0.0);
        assert!((n - DVec2::new(0.5, 3f64.sqrt() / 2.0)).length() < 1e-15);
    }

    #[test]
    fn joint_set_cuts_pairs_on_opposite_sides() {
        let set = JointSet::<D2> {
            normal: DVec2::Y,
            origin: DVec2::ZERO,
            spacing: 1.0,
            span: 2.0,
            extent: 3.0,
        };
        assert_eq!(set.offsets(), vec![-1.0, 0.0, 1.0]);
        assert_eq!(
            set.cut(DVec2::new(0.0, 0.9), DVec2::new(0.0, 1.1)),
            Some(DVec2::Y)
        );
        assert_eq!(
            set.cut(DVec2::new(0.0, 0.1), DVec2::new(0.0, -0.1)),
            Some(-DVec2::Y)
        );
        assert_eq!(set.cut(DVec2::new(0.0, 0.1), DVec2::new(0.0, 0.4)), None);
        assert_eq!(
            set.cut(DVec2::new(3.5, 0.1), DVec2::new(3.5, -0.1)),
            None,
            "outside the extent"
        );
        assert_eq!(
            set.cut(DVec2::new(0.0, 2.1), DVec2::new(0.0, 1.9)),
            None,
            "beyond the span"
        );
    }

    /// A joint at 30° to the contact normal: compression, then sliding along the joint at the
    /// bonded strength c + σ tan φ_b, then Coulomb sliding with dilation.
    #[test]
    fn joint_law_bonded_then_sliding_with_dilation_3d() {
        let mut p = params();
        p.dilation = 10.0;
        let jn = DVec3::new(0.0, 0.5, 3f64.sqrt() / 2.0);
        let t = DVec3::X;
        let mut b = Bond::<D3>::joint(&p, jn, 1e-2, 1e-2);
        let a = b.geom.area;
        // Close by δ: F_n = k_n Ā δ, whatever the direction of the ball–ball normal.
        let sig = 2e5;
        let out = joint_update(&mut b, &kin::<D3>(jn * (-sig / p.kn)));
        assert!(rel(out.f.dot(jn), sig * a) < 1e-12);
        assert!(out.replaces_linear);
        let tau_c = p.coh + sig * p.fa.to_radians().tan();
        let mut below = b;
        let o = joint_update(&mut below, &kin::<D3>(t * ((1.0 - 1e-9) * tau_c / p.ks)));
        assert!(o.broke.is_none());
        let mut above = b;
        let o = joint_update(&mut above, &kin::<D3>(t * ((1.0 + 1e-9) * tau_c / p.ks)));
        assert_eq!(o.broke.map(|i| i.mode), Some(BreakMode::Shear));
        // Broken: the same cycle continues unbonded, limited at μF_n, plus dilation.
        let fs_max = p.friction * sig * a;
        let up = ((1.0 + 1e-9) * tau_c * a - fs_max) / (p.ks * a);
        let fn_expected = sig * a + up * p.kn * a * 10f64.to_radians().tan();
        assert!(rel(o.f.dot(t).abs(), fs_max) < 1e-12);
        assert!(rel(o.f.dot(jn), fn_expected) < 1e-12);
        // Opening the joint removes all force.
        let o = joint_update(
            &mut above,
            &kin::<D3>(jn * (2.0 * fn_expected / (p.kn * a))),
        );
        assert_eq!(o.f, DVec3::ZERO);
    }

    #[test]
    fn joint_tension_break_2d() {
        let p = params();
        let jn = DVec2::new(0.6, 0.8);
        let b0 = Bond::<D2>::joint(&p, jn, 1e-2, 2e-2);
        for (factor, brk) in [(1.0 - 1e-9, false), (1.0 + 1e-9, true)] {
            let mut b = b0;
            let o = joint_update(&mut b, &kin::<D2>(jn * (factor * p.ten / p.kn)));
            assert_eq!(o.broke.map(|i| i.mode), brk.then_some(BreakMode::Tension));
            if !brk {
                assert!(rel(o.f.dot(jn), -factor * p.ten * b.geom.area) < 1e-12);
            }
        }
    }
}
