//! The force–displacement law: one contact, one cycle (MODELS.md §0–2, §7–8).
//!
//! Conventions: piece 1 is the first ball (or the ball of a ball–facet contact), piece 2 the
//! other ball or the facet; n̂ points from 1 to 2. The returned force acts on piece 2 and is
//! `F_n n̂ + F_s` with F_n positive in compression (it pushes 2 away from 1); piece 1 receives
//! the opposite. Shear forces are stored in global coordinates and rotated into the new contact
//! plane each cycle (MODELS.md §0.1).

use super::model::{
    ContactModel, DashpotCoefficients, FrictionBasis, LinMode, NormalLaw, Stiffness,
};
use crate::math::{Dim, Vector};

/// Contact is active (touching) this cycle.
pub const ACTIVE: u8 = 1;
/// The shear spring slid this cycle.
pub const SLIDING: u8 = 2;
/// The rolling spring slid this cycle.
pub const ROLL_SLIP: u8 = 4;

/// Bond slot value meaning "no bond".
pub const NO_BOND: u32 = u32::MAX;

/// The pair carries a bond (parallel bond, contact bond or smooth joint): it is evaluated
/// every cycle whatever its gap, and kept across neighbour-list rebuilds.
pub const BONDED: u8 = 8;

/// What a contact remembers between cycles, hot part: read and written every cycle of every
/// touching contact, so it is kept small (32 bytes in 3D).
/// (`repr(C)`: the linear kernel loads the shear force from the start of the record.)
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(bound = "")]
#[repr(C)]
pub struct ContactHistory<D: Dim> {
    /// Shear spring force [N], global coordinates, in the contact plane.
    pub fs: D::Vector,
    /// [`ACTIVE`], [`SLIDING`], [`ROLL_SLIP`], [`BONDED`].
    pub flags: u8,
}

impl<D: Dim> Default for ContactHistory<D> {
    fn default() -> Self {
        ContactHistory {
            fs: D::Vector::ZERO,
            flags: 0,
        }
    }
}

impl<D: Dim> ContactHistory<D> {
    #[inline]
    pub fn is_active(&self) -> bool {
        self.flags & ACTIVE != 0
    }
    #[inline]
    pub fn is_sliding(&self) -> bool {
        self.flags & SLIDING != 0
    }
    #[inline]
    pub fn is_bonded(&self) -> bool {
        self.flags & BONDED != 0
    }
    /// Whether the history carries anything worth keeping across a rebuild.
    #[inline]
    pub fn is_fresh(&self) -> bool {
        self.flags == 0
    }
    /// Whether this is the default history bit for bit (no flag, shear force +0).
    pub fn is_untouched(&self) -> bool {
        self.flags == 0 && (0..D::N).all(|k| self.fs.comp(k).to_bits() == 0)
    }
}

/// What a contact remembers, cold part: only touched by the models and options that need it
/// (rolling resistance, incremental normal force, energy tracking, bonds).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(bound = "")]
pub struct ContactExtra<D: Dim> {
    /// Rolling-resistance moment [N·m] (rrlinear).
    pub mr: D::Ang,
    /// Elastic normal force of the last cycle [N] (compression positive), kept for the
    /// incremental normal law (`LinMode::Incremental`).
    pub fn_el: f64,
    /// Dashpot force on piece 2 of the last cycle [N], kept when energy is tracked: the
    /// ledger books dashpot work with the trapezoid rule over the step,
    /// ½(F_old + F_new)·V_c Δt, which is what the velocity-Verlet kicks actually do.
    pub fd: D::Vector,
    /// Index of a bond in the world's bond store, or [`NO_BOND`].
    pub bond: u32,
}

impl<D: Dim> Default for ContactExtra<D> {
    fn default() -> Self {
        ContactExtra {
            mr: D::Ang::ZERO,
            fn_el: 0.0,
            fd: D::Vector::ZERO,
            bond: NO_BOND,
        }
    }
}

/// The geometry and kinematics of one contact this cycle.
#[derive(Clone, Copy, Debug)]
pub struct PairState<D: Dim> {
    /// Unit normal from piece 1 to piece 2.
    pub n: D::Vector,
    /// Contact gap g_c [m]: negative when overlapping.
    pub gap: f64,
    /// Radius of piece 1 [m].
    pub r1: f64,
    /// Radius of piece 2 [m]; `f64::INFINITY` for a facet (zero curvature).
    pub r2: f64,
    /// Inertial mass of the contact m1m2/(m1+m2), or the ball mass against a wall [kg].
    pub mass: f64,
    /// Relative velocity of 2 with respect to 1 at the contact point [m/s].
    pub vc: D::Vector,
    /// Relative angular velocity ω2 − ω1 [rad/s].
    pub dw: D::Ang,
    /// Mean spin about the normal, ½(ω1+ω2)·n̂, turning the contact frame [rad/s].
    pub spin_n: f64,
}

/// The result of one cycle of one contact.
#[derive(Clone, Copy, Debug, Default)]
pub struct ContactOutput<D: Dim> {
    /// Force on piece 2 [N] (piece 1 receives −f).
    pub f: D::Vector,
    /// Internal moment on piece 2 [N·m] (piece 1 receives −m).
    pub m: D::Ang,
    /// Energy dissipated this cycle by slip (shear and rolling) [J].
    pub e_slip: f64,
    /// Energy dissipated this cycle by dashpots [J].
    pub e_dash: f64,
    /// Elastic energy stored in the contact after the cycle [J].
    pub e_strain: f64,
}

/// Effective radius for the Hertz law and rolling resistance: R1R2/(R1+R2), or R1 for a facet.
#[inline]
pub fn effective_radius(r1: f64, r2: f64) -> f64 {
    if r2.is_finite() {
        r1 * r2 / (r1 + r2)
    } else {
        r1
    }
}

/// Linear stiffnesses (k_n, k_s) [N/m] of a contact between radii r1, r2 (r2 = ∞ for a facet).
#[inline]
pub fn linear_stiffness<D: Dim>(s: &Stiffness, r1: f64, r2: f64) -> (f64, f64) {
    match *s {
        Stiffness::Direct { kn, ks } => (kn, ks),
        Stiffness::Deformability { emod, kratio } => {
            let (r, l) = if r2.is_finite() {
                (r1.min(r2), r1 + r2)
            } else {
                (r1, r1)
            };
            let kn = D::contact_area(r) * emod / l;
            (kn, kn / kratio)
        }
    }
}

/// Normal and shear (tangent) stiffness of an active contact at overlap δ > 0, for the
/// timestep estimate.
#[inline]
pub fn tangent_stiffness<D: Dim>(m: &ContactModel, r1: f64, r2: f64, overlap: f64) -> (f64, f64) {
    match m.normal {
        NormalLaw::Linear(ref s) => linear_stiffness::<D>(s, r1, r2),
        NormalLaw::Hertz { e_star, g_star } => {
            let sq = (effective_radius(r1, r2) * overlap.max(0.0)).sqrt();
            (2.0 * e_star * sq, 8.0 * g_star * sq)
        }
    }
}

/// Coulomb slip: the trial shear force scaled back onto the limit |F_s| ≤ `fs_max` when it
/// exceeds it. Returns (shear force, sliding).
#[inline(always)]
pub fn coulomb_cap<V: Vector>(fs_trial: V, fs_max: f64) -> (V, bool) {
    let t2 = fs_trial.norm2();
    if t2 > fs_max * fs_max {
        let fs = if t2 > 0.0 {
            fs_trial * (fs_max / t2.sqrt())
        } else {
            fs_trial
        };
        (fs, true)
    } else {
        (fs_trial, false)
    }
}

/// One cycle of the contact law. Updates `h` and returns the forces. `dt` [s].
/// With `energy`, also returns the dissipated and stored energies.
#[inline(always)]
pub fn evaluate<D: Dim>(
    m: &ContactModel,
    p: &PairState<D>,
    h: &mut ContactHistory<D>,
    x: &mut ContactExtra<D>,
    dt: f64,
    energy: bool,
) -> ContactOutput<D> {
    if energy {
        evaluate_impl::<D, true>(m, p, h, x, dt)
    } else {
        evaluate_impl::<D, false>(m, p, h, x, dt)
    }
}

#[inline(always)]
fn evaluate_impl<D: Dim, const ENERGY: bool>(
    m: &ContactModel,
    p: &PairState<D>,
    h: &mut ContactHistory<D>,
    x: &mut ContactExtra<D>,
    dt: f64,
) -> ContactOutput<D> {
    let energy = ENERGY;
    let overlap = -p.gap;
    if overlap < 0.0 {
        // Not touching: the linear and Hertz parts carry nothing and forget their history.
        // The dashpot force of the last active cycle still acts in this step's first half
        // kick: book the second half of its trapezoid (a non-zero dashpot force at
        // separation is common: the full normal dashpot is tensile there).
        let mut out = ContactOutput::default();
        if h.is_active() {
            if energy {
                out.e_dash = -0.5 * x.fd.dot(p.vc) * dt;
            }
            x.mr = D::Ang::ZERO;
            x.fn_el = 0.0;
            x.fd = D::Vector::ZERO;
        }
        *h = ContactHistory {
            fs: D::Vector::ZERO,
            flags: h.flags & BONDED,
        };
        return out;
    }
    let n = p.n;
    let was_active = h.is_active();
    if was_active {
        let twist = p.spin_n * dt;
        h.fs = D::follow_plane(h.fs, n, twist);
        if m.rolling_friction > 0.0 {
            x.mr = D::follow_plane_ang(x.mr, n, twist);
        }
    } else {
        h.fs = D::Vector::ZERO;
        if m.rolling_friction > 0.0 || m.lin_mode == LinMode::Incremental || ENERGY {
            x.mr = D::Ang::ZERO;
            x.fn_el = 0.0;
            x.fd = D::Vector::ZERO;
        }
    }
    let vn = p.vc.dot(n);
    let ddn = -vn * dt; // normal displacement increment, positive when approaching
    let dds = (p.vc - n * vn) * dt; // shear displacement increment of 2 w.r.t. 1
                                    // PFC activation correction: only the part of the step spent in contact counts.
    let c = if !was_active && m.activation_correction && ddn > 0.0 {
        (overlap / ddn).min(1.0)
    } else {
        1.0
    };

    let (fn_el, kn, ks) = match m.normal {
        NormalLaw::Linear(ref s) => {
            let (kn, ks) = linear_stiffness::<D>(s, p.r1, p.r2);
            let f = match m.lin_mode {
                LinMode::Absolute => kn * overlap,
                LinMode::Incremental => x.fn_el + kn * c * ddn,
            };
            (f.max(0.0), kn, ks)
        }
        NormalLaw::Hertz { e_star, g_star } => {
            let sq = (effective_radius(p.r1, p.r2) * overlap).sqrt();
            (
                4.0 / 3.0 * e_star * sq * overlap,
                2.0 * e_star * sq,
                8.0 * g_star * sq,
            )
        }
    };

    let fs_old = h.fs;
    let fs_trial = fs_old - dds * (ks * c);

    // Dashpots: recomputed from scratch each cycle.
    let (cn, cs) = match m.dashpot.coefficients {
        DashpotCoefficients::None => (0.0, 0.0),
        DashpotCoefficients::Absolute { normal, shear } => (normal, shear),
        DashpotCoefficients::Ratio { normal, shear } => (
            2.0 * normal * (p.mass * kn).sqrt(),
            2.0 * shear * (p.mass * ks).sqrt(),
        ),
    };
    let mut fdn = -cn * vn;
    if m.dashpot.normal_no_tension && fn_el + fdn < 0.0 {
        fdn = -fn_el;
    }
    let mut fds = if cs > 0.0 {
        (p.vc - n * vn) * (-cs)
    } else {
        D::Vector::ZERO
    };

    // Coulomb slip.
    let fn_lim = match m.friction_basis {
        FrictionBasis::Elastic => fn_el,
        FrictionBasis::Total => fn_el + fdn,
    };
    let fs_max = m.friction * fn_lim.max(0.0);
    let (fs, sliding) = coulomb_cap(fs_trial, fs_max);
    let mut flags = ACTIVE;
    if sliding {
        flags |= SLIDING;
        if m.dashpot.shear_slip_limited {
            fds = D::Vector::ZERO;
        }
    }

    // Rolling resistance (rrlinear): bend part only, limited by μ_r R̄ F_n.
    let mut mr = D::Ang::ZERO;
    let mut e_roll = 0.0;
    let mut e_roll_strain = 0.0;
    if m.rolling_friction > 0.0 && ks > 0.0 {
        let rbar = effective_radius(p.r1, p.r2);
        let kr = ks * rbar * rbar;
        let dth = D::bend(p.dw, n) * (dt * c);
        let mr_old = x.mr;
        let trial = mr_old - dth * kr;
        let lim = m.rolling_friction * rbar * fn_el;
        let tn = trial.norm();
        mr = if tn > lim {
            flags |= ROLL_SLIP;
            trial * (lim / tn)
        } else {
            trial
        };
        if energy {
            // Work of the rolling moment on the bodies, minus what the spring stores.
            let w = (mr_old + mr).dot(dth) * 0.5;
            e_roll_strain = 0.5 * mr.norm2() / kr;
            e_roll = -w - (e_roll_strain - 0.5 * mr_old.norm2() / kr);
        }
    }

    let fd = if ENERGY {
        n * fdn + fds
    } else {
        D::Vector::ZERO
    };
    let mut out = ContactOutput {
        f: n * (fn_el + fdn) + fs + fds,
        m: mr,
        ..Default::default()
    };
    if energy {
        let es_new = if ks > 0.0 { 0.5 * fs.norm2() / ks } else { 0.0 };
        let es_old = if ks > 0.0 {
            0.5 * fs_old.norm2() / ks
        } else {
            0.0
        };
        let w_shear = (fs_old + fs).dot(dds) * 0.5;
        out.e_slip = -w_shear - (es_new - es_old) + e_roll;
        // Velocity Verlet applies a force evaluated at step k in the second half kick of
        // step k and the first of step k+1, so its work is exactly F_k·V_c(t_k)Δt with the
        // full-step velocity; summed over steps that equals the trapezoid rule
        // ½(F_{k−1} + F_k)·V_c(t_{k−½})Δt used here (V_c is the half-step velocity, as for
        // the shear spring above). Booking F_k·V_c(t_{k−½})Δt instead is wrong by
        // O(ω_n Δt) of each impact's dissipation.
        out.e_dash = -0.5 * (x.fd + fd).dot(p.vc) * dt;
        let e_normal = match m.normal {
            NormalLaw::Linear(_) => 0.5 * fn_el * fn_el / kn,
            NormalLaw::Hertz { .. } => 0.4 * fn_el * overlap,
        };
        out.e_strain = e_normal + es_new + e_roll_strain;
    }
    h.fs = fs;
    h.flags = flags | (h.flags & BONDED);
    if m.rolling_friction > 0.0 {
        x.mr = mr;
    }
    if m.lin_mode == LinMode::Incremental {
        x.fn_el = fn_el;
    }
    if ENERGY {
        x.fd = fd;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::{D2, D3};

    /// Deformability method (MODELS.md §1.1), exact: 3D k_n = πr²E*/(R1+R2) with r the smaller
    /// radius, ball–facet L = R; 2D A = 2r·1 m; k_s = k_n/κ*.
    #[test]
    fn deformability_stiffness_formulas() {
        let s = Stiffness::Deformability {
            emod: 1.0e9,
            kratio: 2.5,
        };
        let (kn, ks) = linear_stiffness::<D3>(&s, 0.01, 0.02);
        let want = std::f64::consts::PI * 1e-4 * 1e9 / 0.03;
        assert!((kn - want).abs() < 1e-12 * want);
        assert!((ks - want / 2.5).abs() < 1e-12 * want);
        let (kw, _) = linear_stiffness::<D3>(&s, 0.01, f64::INFINITY);
        assert!((kw - std::f64::consts::PI * 1e-4 * 1e9 / 0.01).abs() < 1e-12 * kw);
        let (k2, _) = linear_stiffness::<D2>(&s, 0.01, 0.02);
        assert!((k2 - 2.0 * 0.01 * 1e9 / 0.03).abs() < 1e-12 * k2);
    }

    /// Springs in series (MODELS.md §1.2): k1k2/(k1+k2), or the non-zero one.
    #[test]
    fn series_stiffness() {
        assert_eq!(
            Stiffness::series(2e6, 1e6, 2e6, 1e6),
            Stiffness::Direct { kn: 1e6, ks: 5e5 }
        );
        assert_eq!(
            Stiffness::series(3e6, 1e6, 0.0, 0.0),
            Stiffness::Direct { kn: 3e6, ks: 1e6 }
        );
    }

    /// One contact, closed form: linear absolute F = k_n δ; Hertz F = 4/3 E*√R* δ^1.5; the
    /// Coulomb limit caps a large shear trial at μF_n and flags sliding.
    #[test]
    fn force_at_known_overlap_and_coulomb_cap() {
        let n = glam::DVec3::Z;
        let p = PairState::<D3> {
            n,
            gap: -1e-4,
            r1: 0.01,
            r2: 0.01,
            mass: 1e-3,
            vc: glam::DVec3::new(10.0, 0.0, 0.0),
            dw: glam::DVec3::ZERO,
            spin_n: 0.0,
        };
        let m = ContactModel::linear(1e6, 1e6, 0.3);
        let (mut h, mut x) = (ContactHistory::default(), ContactExtra::default());
        h.flags = ACTIVE; // pretend the contact existed: no activation correction
        let o = evaluate(&m, &p, &mut h, &mut x, 1e-4, false);
        assert!((o.f.z - 100.0).abs() < 1e-9);
        assert!(
            (o.f.x + 30.0).abs() < 1e-9,
            "shear capped at μF_n, opposing the sliding: {:?}",
            o.f
        );
        assert!(h.is_sliding());
        let law = NormalLaw::hertz_from_materials(7e10, 0.3, 7e10, 0.3);
        let mh = ContactModel::hertz(law, 0.0);
        let (mut h2, mut x2) = (ContactHistory::default(), ContactExtra::default());
        let p2 = PairState {
            vc: glam::DVec3::ZERO,
            ..p
        };
        let o2 = evaluate(&mh, &p2, &mut h2, &mut x2, 1e-4, false);
        let e_star = 7e10 / (2.0 * (1.0 - 0.09));
        let want = 4.0 / 3.0 * e_star * (0.005f64).sqrt() * 1e-4f64.powf(1.5);
        assert!((o2.f.z - want).abs() < 1e-9 * want);
    }
}
