//! Ball storage: struct of arrays, one entry per ball, indexed by position in the arrays.
//!
//! Balls carry a permanent `id` so that monitors and output survive spatial reordering.

use crate::math::{Dim, Vector};

/// Per-degree-of-freedom fixity bits: bit k (k < N) fixes translation k, bit N + k fixes
/// rotation k. A fixed degree of freedom keeps its (prescribed) velocity.
pub type Fixity = u8;

#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
#[serde(bound = "")]
pub struct Balls<D: Dim> {
    pub id: Vec<u32>,
    /// Centre position [m].
    pub pos: Vec<D::Vector>,
    /// Velocity [m/s].
    pub vel: Vec<D::Vector>,
    /// Angular velocity [rad/s].
    pub spin: Vec<D::Ang>,
    /// Radius [m].
    pub radius: Vec<f64>,
    /// Density [kg/m³].
    pub density: Vec<f64>,
    /// Mass [kg] (2D: disc of unit thickness).
    pub mass: Vec<f64>,
    /// Moment of inertia [kg·m²]: one per ball, or empty while every ball is a solid one
    /// (I = f m r², formed when asked with the same bits: [`Balls::inertia`]); the first
    /// [`Balls::set_inertia`] makes it.
    pub(crate) inertia: Vec<f64>,
    /// Material index into the contact table.
    pub material: Vec<u16>,
    /// User group (layers, regions).
    pub group: Vec<u16>,
    pub fixity: Vec<Fixity>,
    /// Local (Cundall) damping coefficient α per ball: one per ball, or empty while every
    /// ball has `damp_all` (the usual case: one coefficient for the model, set at any time;
    /// 0 for a new ball).
    /// Read and write them with [`Balls::damping`], [`Balls::set_damping`] and
    /// [`Balls::set_damping_all`].
    pub(crate) damp: Vec<f64>,
    pub(crate) damp_all: f64,
    /// Where each ball was at the last displacement reset [m]: its displacement is
    /// `pos − disp_origin` ([`Balls::disp`]), formed when asked rather than summed every
    /// cycle. (Moving a ball by hand moves its displacement with it.)
    pub disp_origin: Vec<D::Vector>,
    /// Applied (external) force [N], added each cycle: one per ball, or empty while no ball
    /// has one (most models never apply any, and it is a vector per ball). Read and write
    /// it with [`Balls::applied_force`] and [`Balls::set_applied_force`].
    pub(crate) applied_force: Vec<D::Vector>,
    // Working arrays of the cycle.
    pub(crate) force: Vec<D::Vector>,
    pub(crate) moment: Vec<D::Ang>,
    /// Which factor local damping took in each degree of freedom at the last force
    /// evaluation ([`crate::forces::damping_sides`]): with `force` and `moment` it gives that
    /// evaluation's damped accelerations, which the next cycle's first half kick applies
    /// ([`crate::forces::acceleration`]), in two bytes rather than two vectors.
    pub(crate) damping_sides: Vec<u16>,
    /// Sum of the magnitudes of all forces on the ball (for equilibrium ratios): one per
    /// ball while the world measures them (`World::track_ratios`), empty otherwise.
    pub(crate) force_mag: Vec<f64>,
    pub(crate) next_id: u32,
}

/// Ball k's moment of inertia from `inertia` (one per ball), or a solid ball's
/// f m r² (`Dim::INERTIA_FACTOR`, the bits [`Balls::add`] gives) where it is empty.
#[inline(always)]
pub(crate) fn solid_or<D: Dim>(inertia: &[f64], mass: &[f64], radius: &[f64], k: usize) -> f64 {
    match inertia.get(k) {
        Some(&i) => i,
        None => D::INERTIA_FACTOR * mass[k] * radius[k] * radius[k],
    }
}

impl<D: Dim> Default for Balls<D> {
    fn default() -> Self {
        Self {
            id: vec![],
            pos: vec![],
            vel: vec![],
            spin: vec![],
            radius: vec![],
            density: vec![],
            mass: vec![],
            inertia: vec![],
            material: vec![],
            group: vec![],
            fixity: vec![],
            damp: vec![],
            damp_all: 0.0,
            disp_origin: vec![],
            applied_force: vec![],
            force: vec![],
            moment: vec![],
            damping_sides: vec![],
            force_mag: vec![],
            next_id: 0,
        }
    }
}

impl<D: Dim> Balls<D> {
    /// Displacement of ball i since the last reset [m].
    pub fn disp(&self, i: usize) -> D::Vector {
        self.pos[i] - self.disp_origin[i]
    }

    /// Displacements of all balls since the last reset [m], in ball order.
    pub fn displacements(&self) -> impl Iterator<Item = D::Vector> + '_ {
        (self.pos.iter().zip(&self.disp_origin)).map(|(x, o)| *x - *o)
    }

    pub fn len(&self) -> usize {
        self.pos.len()
    }
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    /// Add a ball; mass and inertia follow from density and radius (2D: disc of unit thickness).
    /// Returns its id.
    pub fn add(&mut self, pos: D::Vector, radius: f64, density: f64, material: u16) -> u32 {
        assert!(
            radius > 0.0 && radius.is_finite(),
            "ball radius must be positive"
        );
        let m = density * D::ball_volume(radius);
        // A new ball starts undamped: where the others share a nonzero coefficient, each
        // gets its own.
        if self.damp.is_empty() && self.damp_all.to_bits() != 0 {
            self.damp = vec![self.damp_all; self.len()];
        }
        let id = self.next_id;
        self.next_id += 1;
        self.id.push(id);
        self.pos.push(pos);
        self.vel.push(D::Vector::ZERO);
        self.spin.push(D::Ang::ZERO);
        self.radius.push(radius);
        self.density.push(density);
        self.mass.push(m);
        if !self.inertia.is_empty() {
            self.inertia.push(D::INERTIA_FACTOR * m * radius * radius);
        }
        self.material.push(material);
        self.group.push(0);
        self.fixity.push(0);
        if !self.damp.is_empty() {
            self.damp.push(0.0);
        }
        self.disp_origin.push(pos);
        if !self.applied_force.is_empty() {
            self.applied_force.push(D::Vector::ZERO);
        }
        self.force.push(D::Vector::ZERO);
        self.moment.push(D::Ang::ZERO);
        self.damping_sides.push(0);
        if !self.force_mag.is_empty() {
            self.force_mag.push(0.0);
        }
        id
    }

    /// Set the radius and update mass and inertia from the density.
    pub fn set_radius(&mut self, i: usize, r: f64) {
        self.radius[i] = r;
        self.mass[i] = self.density[i] * D::ball_volume(r);
        if !self.inertia.is_empty() {
            self.inertia[i] = D::INERTIA_FACTOR * self.mass[i] * r * r;
        }
    }

    /// Index of the ball with permanent id `id` (linear search; build a map for many look-ups).
    pub fn index_of(&self, id: u32) -> Option<usize> {
        self.id.iter().position(|&x| x == id)
    }

    /// Fix or free translational degree of freedom `k`.
    pub fn fix_translation(&mut self, i: usize, k: usize, fixed: bool) {
        let bit = 1u8 << k;
        if fixed {
            self.fixity[i] |= bit
        } else {
            self.fixity[i] &= !bit
        }
    }

    /// Fix or free rotational degree of freedom `k` (2D: k = 0 is the only rotation).
    pub fn fix_rotation(&mut self, i: usize, k: usize, fixed: bool) {
        let bit = 1u8 << (D::N + k);
        if fixed {
            self.fixity[i] |= bit
        } else {
            self.fixity[i] &= !bit
        }
    }

    /// Ball i's local damping coefficient α.
    pub fn damping(&self, i: usize) -> f64 {
        assert!(i < self.len(), "ball index {i} out of range");
        self.damp.get(i).copied().unwrap_or(self.damp_all)
    }

    /// Set ball i's local damping coefficient α (the first one that differs from the
    /// others' makes the array, one per ball).
    pub fn set_damping(&mut self, i: usize, alpha: f64) {
        assert!(i < self.len(), "ball index {i} out of range");
        if self.damp.is_empty() {
            if alpha.to_bits() == self.damp_all.to_bits() {
                return;
            }
            self.damp = vec![self.damp_all; self.len()];
        }
        self.damp[i] = alpha;
    }

    /// Give every ball the local damping coefficient α (one added later starts at 0).
    pub fn set_damping_all(&mut self, alpha: f64) {
        self.damp = Vec::new();
        self.damp_all = alpha;
    }

    /// Ball i's moment of inertia [kg·m²] (a solid ball's unless set).
    pub fn inertia(&self, i: usize) -> f64 {
        solid_or::<D>(&self.inertia, &self.mass, &self.radius, i)
    }

    /// Set ball i's moment of inertia [kg·m²] (the first one set makes the array, one per
    /// ball, of solid balls' inertias but for this one).
    pub fn set_inertia(&mut self, i: usize, inertia: f64) {
        assert!(i < self.len(), "ball index {i} out of range");
        if self.inertia.is_empty() {
            self.inertia = (0..self.len()).map(|k| self.inertia(k)).collect();
        }
        self.inertia[i] = inertia;
    }

    /// The force applied to ball i [N] (zero unless set).
    pub fn applied_force(&self, i: usize) -> D::Vector {
        assert!(i < self.len(), "ball index {i} out of range");
        self.applied_force
            .get(i)
            .copied()
            .unwrap_or(D::Vector::ZERO)
    }

    /// Apply force `f` [N] to ball i, added each cycle until changed (the first force set
    /// makes the array of applied forces, one per ball).
    pub fn set_applied_force(&mut self, i: usize, f: D::Vector) {
        assert!(i < self.len(), "ball index {i} out of range");
        if self.applied_force.is_empty() {
            self.applied_force.resize(self.len(), D::Vector::ZERO);
        }
        self.applied_force[i] = f;
    }

    /// Remove every applied force (and the array that held them).
    pub fn clear_applied_forces(&mut self) {
        self.applied_force = Vec::new();
    }

    /// Contact force + moment sum of the last cycle (unbalanced, before damping) [N].
    pub fn last_force(&self, i: usize) -> D::Vector {
        self.force[i]
    }
    pub fn last_moment(&self, i: usize) -> D::Ang {
        self.moment[i]
    }

    /// Remove balls for which `keep` is false; returns the number removed. Contacts must be
    /// rebuilt afterwards (the world does this).
    pub(crate) fn retain(&mut self, keep: &[bool]) -> usize {
        // (An array kept only where used may be empty: it stays so.)
        fn filt<T: Copy>(v: &mut Vec<T>, keep: &[bool]) {
            let mut k = 0;
            v.retain(|_| {
                let r = keep[k];
                k += 1;
                r
            });
        }
        let before = self.len();
        filt(&mut self.id, keep);
        filt(&mut self.pos, keep);
        filt(&mut self.vel, keep);
        filt(&mut self.spin, keep);
        filt(&mut self.radius, keep);
        filt(&mut self.density, keep);
        filt(&mut self.mass, keep);
        filt(&mut self.inertia, keep);
        filt(&mut self.material, keep);
        filt(&mut self.group, keep);
        filt(&mut self.fixity, keep);
        filt(&mut self.damp, keep);
        filt(&mut self.disp_origin, keep);
        filt(&mut self.applied_force, keep);
        filt(&mut self.force, keep);
        filt(&mut self.moment, keep);
        filt(&mut self.damping_sides, keep);
        filt(&mut self.force_mag, keep);
        before - self.len()
    }

    /// Reorder the balls: new index k holds old ball `order[k]`.
    pub(crate) fn permute(&mut self, order: &[u32]) {
        // (An array kept only where used may be empty: it stays so.)
        fn p<T: Copy>(v: &mut Vec<T>, order: &[u32]) {
            if v.is_empty() {
                return;
            }
            let old = std::mem::take(v);
            *v = order.iter().map(|&o| old[o as usize]).collect();
        }
        p(&mut self.id, order);
        p(&mut self.pos, order);
        p(&mut self.vel, order);
        p(&mut self.spin, order);
        p(&mut self.radius, order);
        p(&mut self.density, order);
        p(&mut self.mass, order);
        p(&mut self.inertia, order);
        p(&mut self.material, order);
        p(&mut self.group, order);
        p(&mut self.fixity, order);
        p(&mut self.damp, order);
        p(&mut self.disp_origin, order);
        p(&mut self.applied_force, order);
        p(&mut self.force, order);
        p(&mut self.moment, order);
        p(&mut self.damping_sides, order);
        p(&mut self.force_mag, order);
    }

    /// Translational kinetic energy Σ½mv² [J].
    pub fn kinetic_energy_translational(&self) -> f64 {
        crate::math::det_sum_n(self.len(), |i| 0.5 * self.mass[i] * self.vel[i].norm2())
    }

    /// Rotational kinetic energy Σ½Iω² [J].
    pub fn kinetic_energy_rotational(&self) -> f64 {
        crate::math::det_sum_n(self.len(), |i| 0.5 * self.inertia(i) * self.spin[i].norm2())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::{D2, D3};
    use glam::{DVec2, DVec3};

    #[test]
    fn disc_and_sphere_mass_and_inertia() {
        let mut b2 = Balls::<D2>::default();
        b2.add(DVec2::ZERO, 0.5, 2000.0, 0);
        let m = 2000.0 * std::f64::consts::PI * 0.25;
        assert!((b2.mass[0] - m).abs() < 1e-12 * m);
        assert!((b2.inertia(0) - 0.5 * m * 0.25).abs() < 1e-12 * m);
        let mut b3 = Balls::<D3>::default();
        b3.add(DVec3::ZERO, 0.005, 2500.0, 0);
        // The peers' sphere: m = 1.309e-3 kg.
        assert!((b3.mass[0] - 1.309e-3).abs() < 1e-6);
        assert!((b3.inertia(0) - 0.4 * b3.mass[0] * 0.005f64.powi(2)).abs() < 1e-18);
    }
}
