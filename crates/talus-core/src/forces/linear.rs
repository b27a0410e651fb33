//! The linear law of the common case (linear springs, absolute normal force, Coulomb slip,
//! dashpots, no rolling resistance, no bonds, no energy tracking), specialised for the pair
//! loop. It performs exactly the floating-point operations of [`crate::contact::law`]'s
//! composed law for such a model, in the same order, so that choosing it changes no bit of a
//! run; what it saves is the composed law's generality: the per-pair model lookups through
//! enums, the cold `ContactExtra` record and the energy bookkeeping.

use crate::contact::law::{coulomb_cap, linear_stiffness, ContactHistory, ACTIVE, BONDED, SLIDING};
use crate::contact::model::{ContactModel, DashpotCoefficients, LinMode, NormalLaw, Stiffness};
use crate::contact::ContactTable;
use crate::math::{Dim, Vector};

/// One material pair's linear model, flattened.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct LinearLaw {
    pub(super) stiffness: Stiffness,
    pub(super) friction: f64,
    /// Coulomb limit on spring + dashpot normal force (LAMMPS' rule) instead of the spring's.
    pub(super) total_basis: bool,
    pub(super) dashpot: DashpotCoefficients,
    pub(super) no_tension: bool,
    pub(super) slip_limited: bool,
    pub(super) activation: bool,
    /// Rolling-resistance coefficient μ_r (`rrlinear`); above 0 only in a table made by
    /// [`LinearTable::with_rolling`], which only the kernel reads.
    pub(super) rolling: f64,
}

impl LinearLaw {
    /// The flattened law, or `None` when the model needs the composed law (Hertz,
    /// incremental normal force, rolling resistance).
    pub(crate) fn from_model(m: &ContactModel) -> Option<Self> {
        if m.rolling_friction > 0.0 {
            return None;
        }
        Self::with_rolling(m)
    }

    /// [`LinearLaw::from_model`] with rolling resistance allowed (for the kernel alone).
    fn with_rolling(m: &ContactModel) -> Option<Self> {
        let NormalLaw::Linear(stiffness) = m.normal else {
            return None;
        };
        if m.lin_mode != LinMode::Absolute {
            return None;
        }
        Some(LinearLaw {
            stiffness,
            friction: m.friction,
            total_basis: m.friction_basis == crate::contact::model::FrictionBasis::Total,
            dashpot: m.dashpot.coefficients,
            no_tension: m.dashpot.normal_no_tension,
            slip_limited: m.dashpot.shear_slip_limited,
            activation: m.activation_correction,
            rolling: m.rolling_friction,
        })
    }
}

/// Every material pair's flattened law, or `None` when one pair needs the composed law.
pub(crate) struct LinearTable {
    n: usize,
    laws: Vec<LinearLaw>,
}

impl LinearTable {
    pub(crate) fn new(t: &ContactTable) -> Option<Self> {
        Self::of(t, LinearLaw::from_model)
    }
    /// [`LinearTable::new`] with rolling resistance allowed: for the kernel alone (its table,
    /// [`super::simd::SimdTable`]), as neither [`linear_force`] nor the wall passes have it.
    pub(crate) fn with_rolling(t: &ContactTable) -> Option<Self> {
        Self::of(t, LinearLaw::with_rolling)
    }
    /// Every pair's law by `law`, or `None` where one has none.
    fn of(t: &ContactTable, law: fn(&ContactModel) -> Option<LinearLaw>) -> Option<Self> {
        let laws = t.iter().map(law).collect::<Option<Vec<_>>>()?;
        Some(LinearTable {
            n: t.materials(),
            laws,
        })
    }
    pub(crate) fn laws(&self) -> &[LinearLaw] {
        &self.laws
    }
    pub(crate) fn materials(&self) -> usize {
        self.n
    }
    #[inline]
    pub(crate) fn get(&self, a: u16, b: u16) -> &LinearLaw {
        &self.laws[a as usize * self.n + b as usize]
    }
}

/// One cycle of one touching contact (overlap = −gap ≥ 0). `mass` gives the contact's
/// inertial mass, asked for only by damping ratios. Updates `h`; returns the force on
/// piece 2.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(crate) fn linear_force<D: Dim>(
    l: &LinearLaw,
    n: D::Vector,
    gap: f64,
    r1: f64,
    r2: f64,
    vc: D::Vector,
    spin_n: f64,
    mass: impl FnOnce() -> f64,
    h: &mut ContactHistory<D>,
    dt: f64,
) -> D::Vector {
    let overlap = -gap;
    let was_active = h.is_active();
    let fs_old = if was_active {
        D::follow_plane(h.fs, n, spin_n * dt)
    } else {
        D::Vector::ZERO
    };
    let vn = vc.dot(n);
    let ddn = -vn * dt;
    let vt = vc - n * vn;
    let dds = vt * dt;
    let c = if !was_active && l.activation && ddn > 0.0 {
        (overlap / ddn).min(1.0)
    } else {
        1.0
    };
    let (kn, ks) = linear_stiffness::<D>(&l.stiffness, r1, r2);
    let fn_el = (kn * overlap).max(0.0);
    let fs_trial = fs_old - dds * (ks * c);
    let (cn, cs) = match l.dashpot {
        DashpotCoefficients::None => (0.0, 0.0),
        DashpotCoefficients::Absolute { normal, shear } => (normal, shear),
        DashpotCoefficients::Ratio { normal, shear } => {
            let m = mass();
            (
                2.0 * normal * (m * kn).sqrt(),
                2.0 * shear * (m * ks).sqrt(),
            )
        }
    };
    let mut fdn = -cn * vn;
    if l.no_tension && fn_el + fdn < 0.0 {
        fdn = -fn_el;
    }
    let mut fds = if cs > 0.0 {
        vt * (-cs)
    } else {
        D::Vector::ZERO
    };
    let fn_lim = if l.total_basis { fn_el + fdn } else { fn_el };
    let fs_max = l.friction * fn_lim.max(0.0);
    let (fs, sliding) = coulomb_cap(fs_trial, fs_max);
    let mut flags = ACTIVE;
    if sliding {
        flags |= SLIDING;
        if l.slip_limited {
            fds = D::Vector::ZERO;
        }
    }
    h.fs = fs;
    h.flags = flags | (h.flags & BONDED);
    n * (fn_el + fdn) + fs + fds
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contact::law::{evaluate, ContactExtra, PairState};
    use crate::contact::model::FrictionBasis;
    use crate::math::{D2, D3};
    use glam::{DVec2, DVec3};

    use crate::forces::testkit::{dashpots, stiffnesses, Rng};

    fn models() -> Vec<ContactModel> {
        let mut v = Vec::new();
        for (k, stiff) in stiffnesses().into_iter().enumerate() {
            for dash in dashpots() {
                let mut m = ContactModel::linear(1.0, 1.0, 0.4);
                m.normal = NormalLaw::Linear(stiff);
                m.dashpot = dash;
                m.friction_basis = if k == 0 {
                    FrictionBasis::Total
                } else {
                    FrictionBasis::Elastic
                };
                m.activation_correction = k == 1;
                v.push(m);
            }
        }
        v
    }

    /// The specialised law and the composed law give bit-identical forces and histories
    /// over random contacts (fresh and active, sticking and sliding, approaching and
    /// separating) for every dashpot form, both stiffness forms and both friction bases. This
    /// is what lets the pair loop pick it without changing any result.
    fn same_as_composed<D: Dim>(
        vec: impl Fn(&mut Rng) -> D::Vector,
        spin: impl Fn(&mut Rng) -> D::Ang,
    ) {
        let mut r = Rng(7);
        for m in models() {
            let l = LinearLaw::from_model(&m).unwrap();
            for case in 0..400 {
                let v = vec(&mut r);
                let n = v / v.norm();
                let gap = -1e-4 * r.next();
                let vc = vec(&mut r) * (0.5 * r.next());
                let w = spin(&mut r);
                let spin_n = 0.5 * D::twist(w, n);
                let fs0 = if case % 3 == 0 {
                    D::Vector::ZERO
                } else {
                    vec(&mut r) * (100.0 * r.next())
                };
                let flags = if case % 3 == 0 { 0 } else { ACTIVE };
                let mut ha = ContactHistory::<D> { fs: fs0, flags };
                let mut hb = ha;
                let ps = PairState::<D> {
                    n,
                    gap,
                    r1: 0.01,
                    r2: if case % 5 == 0 { f64::INFINITY } else { 0.013 },
                    mass: 2e-3,
                    vc,
                    dw: w,
                    spin_n,
                };
                let mut x = ContactExtra::default();
                let want = evaluate(&m, &ps, &mut ha, &mut x, 1e-5, false).f;
                let got =
                    linear_force::<D>(&l, n, gap, ps.r1, ps.r2, vc, spin_n, || 2e-3, &mut hb, 1e-5);
                let bits = |v: D::Vector| v.to3().map(f64::to_bits);
                assert_eq!(bits(got), bits(want), "model {m:?} case {case}");
                assert_eq!(bits(ha.fs), bits(hb.fs), "model {m:?} case {case}");
                assert_eq!(ha.flags, hb.flags, "model {m:?} case {case}");
            }
        }
    }

    #[test]
    fn bit_identical_to_composed_law_3d() {
        same_as_composed::<D3>(
            |r| DVec3::new(r.sym(), r.sym(), r.sym()),
            |r| DVec3::new(r.sym(), r.sym(), r.sym()) * 50.0,
        );
    }

    #[test]
    fn bit_identical_to_composed_law_2d() {
        same_as_composed::<D2>(|r| DVec2::new(r.sym(), r.sym()), |r| 50.0 * r.sym());
    }

    #[test]
    fn composed_only_models_are_refused() {
        let mut m = ContactModel::linear(1e6, 1e6, 0.5);
        assert!(LinearLaw::from_model(&m).is_some());
        m.rolling_friction = 0.1;
        assert!(LinearLaw::from_model(&m).is_none());
        let mut m = ContactModel::linear(1e6, 1e6, 0.5);
        m.lin_mode = LinMode::Incremental;
        assert!(LinearLaw::from_model(&m).is_none());
        let h = ContactModel::hertz(NormalLaw::hertz_from_materials(7e10, 0.3, 7e10, 0.3), 0.3);
        assert!(LinearLaw::from_model(&h).is_none());
    }
}
