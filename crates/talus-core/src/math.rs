//! The `Dim` trait: everything that differs between 2D (discs) and 3D (spheres) lives here.
//!
//! Physics code is written once against `D: Dim` and never tests the dimension; the compiler
//! specialises every hot loop for `D2` and `D3`.

use glam::{DQuat, DVec2, DVec3};
use std::fmt::Debug;
use std::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};

/// A small vector of f64 components: `DVec2`, `DVec3`, or `f64` (the 2D angular quantity).
pub trait Vector:
    Copy
    + Debug
    + Default
    + PartialEq
    + Send
    + Sync
    + Add<Output = Self>
    + Sub<Output = Self>
    + Neg<Output = Self>
    + Mul<f64, Output = Self>
    + Div<f64, Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign<f64>
    + serde::Serialize
    + serde::de::DeserializeOwned
    + 'static
{
    /// Number of components (degrees of freedom).
    const DOF: usize;
    const ZERO: Self;
    fn dot(self, o: Self) -> f64;
    #[inline]
    fn norm2(self) -> f64 {
        self.dot(self)
    }
    #[inline]
    fn norm(self) -> f64 {
        self.norm2().sqrt()
    }
    fn comp(self, i: usize) -> f64;
    fn set_comp(&mut self, i: usize, v: f64);
    /// Component-wise map.
    fn map(self, f: impl Fn(f64) -> f64) -> Self;
    /// Components padded with zeros to three (for output).
    fn to3(self) -> [f64; 3];
    /// Build from the first `DOF` entries of `a`.
    fn from3(a: [f64; 3]) -> Self;
    #[inline]
    fn is_finite_vec(self) -> bool {
        (0..Self::DOF).all(|i| self.comp(i).is_finite())
    }
    /// The sum of the components, in order.
    #[inline]
    fn sum_all(self) -> f64 {
        (1..Self::DOF).fold(self.comp(0), |s, i| s + self.comp(i))
    }
}

impl Vector for f64 {
    const DOF: usize = 1;
    const ZERO: Self = 0.0;
    #[inline]
    fn is_finite_vec(self) -> bool {
        self.is_finite()
    }
    #[inline]
    fn dot(self, o: Self) -> f64 {
        self * o
    }
    #[inline]
    fn comp(self, _i: usize) -> f64 {
        self
    }
    #[inline]
    fn set_comp(&mut self, _i: usize, v: f64) {
        *self = v
    }
    #[inline]
    fn map(self, f: impl Fn(f64) -> f64) -> Self {
        f(self)
    }
    fn to3(self) -> [f64; 3] {
        [0.0, 0.0, self]
    }
    fn from3(a: [f64; 3]) -> Self {
        a[2]
    }
}

impl Vector for DVec2 {
    const DOF: usize = 2;
    const ZERO: Self = DVec2::ZERO;
    #[inline]
    #[allow(clippy::eq_op)] // x − x is the test itself
    fn is_finite_vec(self) -> bool {
        // x − x is 0 for a finite x and NaN otherwise: one comparison, no branch per component.
        (self.x - self.x) + (self.y - self.y) == 0.0
    }
    #[inline]
    fn dot(self, o: Self) -> f64 {
        DVec2::dot(self, o)
    }
    #[inline]
    fn comp(self, i: usize) -> f64 {
        self[i]
    }
    #[inline]
    fn set_comp(&mut self, i: usize, v: f64) {
        self[i] = v
    }
    #[inline]
    fn map(self, f: impl Fn(f64) -> f64) -> Self {
        DVec2::new(f(self.x), f(self.y))
    }
    fn to3(self) -> [f64; 3] {
        [self.x, self.y, 0.0]
    }
    fn from3(a: [f64; 3]) -> Self {
        DVec2::new(a[0], a[1])
    }
}

impl Vector for DVec3 {
    const DOF: usize = 3;
    const ZERO: Self = DVec3::ZERO;
    #[inline]
    #[allow(clippy::eq_op)] // x − x is the test itself
    fn is_finite_vec(self) -> bool {
        // As for DVec2.
        (self.x - self.x) + (self.y - self.y) + (self.z - self.z) == 0.0
    }
    #[inline]
    fn dot(self, o: Self) -> f64 {
        DVec3::dot(self, o)
    }
    #[inline]
    fn comp(self, i: usize) -> f64 {
        self[i]
    }
    #[inline]
    fn set_comp(&mut self, i: usize, v: f64) {
        self[i] = v
    }
    #[inline]
    fn map(self, f: impl Fn(f64) -> f64) -> Self {
        DVec3::new(f(self.x), f(self.y), f(self.z))
    }
    fn to3(self) -> [f64; 3] {
        self.to_array()
    }
    fn from3(a: [f64; 3]) -> Self {
        DVec3::from_array(a)
    }
}

/// Which closest feature of a facet a point projects onto. Indices are the facet's local vertex
/// slots (0..FACET_VERTS).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Feature {
    Face,
    Edge(u8, u8),
    Vertex(u8),
}

/// The spatial dimension: 2D discs of unit thickness, or 3D spheres.
pub trait Dim:
    Copy
    + Clone
    + Debug
    + Default
    + Send
    + Sync
    + serde::Serialize
    + serde::de::DeserializeOwned
    + 'static
{
    /// Spatial dimension (2 or 3).
    const N: usize;
    const NAME: &'static str;
    /// Vertices per wall facet: 2 (segment) or 3 (triangle).
    const FACET_VERTS: usize;
    type Vector: Vector;
    /// Angular quantities: a scalar (out of plane) in 2D, a vector in 3D.
    type Ang: Vector;
    /// A rigid rotation: an angle in 2D, a unit quaternion in 3D.
    type Rotation: Copy
        + Debug
        + Send
        + Sync
        + serde::Serialize
        + serde::de::DeserializeOwned
        + 'static;
    /// Facet vertex indices.
    type Facet: Copy
        + Debug
        + Send
        + Sync
        + AsRef<[u32]>
        + serde::Serialize
        + serde::de::DeserializeOwned
        + 'static;

    /// Ball volume [m³] (2D: disc area × 1 m thickness [m³ per m]).
    fn ball_volume(r: f64) -> f64;
    /// Moment of inertia factor: I = factor · m · r² (2D disc 1/2, sphere 2/5).
    const INERTIA_FACTOR: f64;
    /// Contact cross-section of radius r used by the deformability method:
    /// 3D πr², 2D 2r·t with t = 1 m.
    fn contact_area(r: f64) -> f64;
    /// ω × r.
    fn cross_av(w: Self::Ang, r: Self::Vector) -> Self::Vector;
    /// a × b (2D: the out-of-plane scalar).
    fn cross_vv(a: Self::Vector, b: Self::Vector) -> Self::Ang;
    /// Twist component (ω·n̂) of an angular quantity about the contact normal; 0 in 2D.
    fn twist(w: Self::Ang, n: Self::Vector) -> f64;
    /// The bending part of a relative rotation (remove the twist about n̂; identity in 2D).
    fn bend(w: Self::Ang, n: Self::Vector) -> Self::Ang;
    /// Rotate a vector lying in the old contact plane (normal `n_old`) into the new plane
    /// (normal `n_new`), then turn it about `n_new` by `twist` radians.
    fn rotate_tangent(
        v: Self::Vector,
        n_old: Self::Vector,
        n_new: Self::Vector,
        twist: f64,
    ) -> Self::Vector;
    /// Carry a stored shear quantity (⊥ old normal) into the plane of the new normal `n`:
    /// project, restore the length (a rotation to first order in the normal's turn, exact in
    /// magnitude), then turn about `n` by `twist` radians. Needs no memory of the old normal.
    fn follow_plane(v: Self::Vector, n: Self::Vector, twist: f64) -> Self::Vector;
    /// The same for bend moments (2D: unchanged).
    fn follow_plane_ang(v: Self::Ang, n: Self::Vector, twist: f64) -> Self::Ang;
    /// Rotate an angular quantity the same way (bend moments stored in the contact frame).
    fn rotate_ang(w: Self::Ang, n_old: Self::Vector, n_new: Self::Vector, twist: f64) -> Self::Ang;

    const ROT_IDENTITY: Self::Rotation;
    fn rot_apply(q: Self::Rotation, v: Self::Vector) -> Self::Vector;
    fn rot_apply_inv(q: Self::Rotation, v: Self::Vector) -> Self::Vector;
    /// Advance a rotation by the angular velocity `w` over `dt` (exact for constant `w`).
    fn rot_advance(q: Self::Rotation, w: Self::Ang, dt: f64) -> Self::Rotation;
    /// Rotation angle magnitude of q [rad].
    fn rot_angle(q: Self::Rotation) -> f64;

    /// Closest point on a facet to `p`, and the feature it lies on.
    fn closest_on_facet(p: Self::Vector, v: &[Self::Vector]) -> (Self::Vector, Feature);
    /// Build a facet from indices.
    fn facet_from(idx: &[u32]) -> Self::Facet;
}

#[derive(Clone, Copy, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct D2;
#[derive(Clone, Copy, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct D3;

#[inline]
fn rot2(v: DVec2, a: f64) -> DVec2 {
    let (s, c) = a.sin_cos();
    DVec2::new(c * v.x - s * v.y, s * v.x + c * v.y)
}

impl Dim for D2 {
    const N: usize = 2;
    const NAME: &'static str = "2D";
    const FACET_VERTS: usize = 2;
    type Vector = DVec2;
    type Ang = f64;
    type Rotation = f64;
    type Facet = [u32; 2];
    const INERTIA_FACTOR: f64 = 0.5;

    #[inline]
    fn ball_volume(r: f64) -> f64 {
        std::f64::consts::PI * r * r
    }
    #[inline]
    fn contact_area(r: f64) -> f64 {
        2.0 * r
    }
    #[inline]
    fn cross_av(w: f64, r: DVec2) -> DVec2 {
        DVec2::new(-w * r.y, w * r.x)
    }
    #[inline]
    fn cross_vv(a: DVec2, b: DVec2) -> f64 {
        a.x * b.y - a.y * b.x
    }
    #[inline]
    fn twist(_w: f64, _n: DVec2) -> f64 {
        0.0
    }
    #[inline]
    fn bend(w: f64, _n: DVec2) -> f64 {
        w
    }
    #[inline]
    fn rotate_tangent(v: DVec2, n_old: DVec2, n_new: DVec2, _twist: f64) -> DVec2 {
        // In 2D the tangent turns with the normal: rotate by the signed angle old -> new.
        let s = n_old.x * n_new.y - n_old.y * n_new.x;
        let c = n_old.dot(n_new);
        DVec2::new(c * v.x - s * v.y, s * v.x + c * v.y)
    }
    #[inline]
    fn rotate_ang(w: f64, _o: DVec2, _n: DVec2, _t: f64) -> f64 {
        w
    }
    #[inline]
    fn follow_plane(v: DVec2, n: DVec2, _twist: f64) -> DVec2 {
        // In 2D the tangent is the normal turned by 90°: keep the signed magnitude along it.
        let t = DVec2::new(-n.y, n.x);
        let l = v.length();
        if l == 0.0 {
            return v;
        }
        t * if v.dot(t) >= 0.0 { l } else { -l }
    }
    #[inline]
    fn follow_plane_ang(w: f64, _n: DVec2, _t: f64) -> f64 {
        w
    }
    const ROT_IDENTITY: f64 = 0.0;
    #[inline]
    fn rot_apply(q: f64, v: DVec2) -> DVec2 {
        if q == 0.0 {
            v
        } else {
            rot2(v, q)
        }
    }
    #[inline]
    fn rot_apply_inv(q: f64, v: DVec2) -> DVec2 {
        if q == 0.0 {
            v
        } else {
            rot2(v, -q)
        }
    }
    fn rot_advance(q: f64, w: f64, dt: f64) -> f64 {
        q + w * dt
    }
    fn rot_angle(q: f64) -> f64 {
        q.abs()
    }
    #[inline]
    fn closest_on_facet(p: DVec2, v: &[DVec2]) -> (DVec2, Feature) {
        let (a, b) = (v[0], v[1]);
        let ab = b - a;
        let l2 = ab.length_squared();
        if l2 == 0.0 {
            return (a, Feature::Vertex(0));
        }
        let t = (p - a).dot(ab) / l2;
        if t <= 0.0 {
            (a, Feature::Vertex(0))
        } else if t >= 1.0 {
            (b, Feature::Vertex(1))
        } else {
            (a + ab * t, Feature::Face)
        }
    }
    fn facet_from(idx: &[u32]) -> [u32; 2] {
        [idx[0], idx[1]]
    }
}

/// Rotation taking unit vector `a` onto unit vector `b` by the shortest arc, applied to `v`
/// (Rodrigues). Returns `v` unchanged when a ≈ b.
#[inline]
fn rodrigues(v: DVec3, a: DVec3, b: DVec3) -> DVec3 {
    let axis = a.cross(b);
    let s = axis.length();
    let c = a.dot(b);
    if s < 1e-300 {
        return v;
    }
    let k = axis / s;
    v * c + k.cross(v) * s + k * (k.dot(v) * (1.0 - c))
}

/// Rotation about the unit axis k by a (usually tiny) angle: Taylor series below 1e-3 rad,
/// where the truncation error (ang⁴/24 < 5e-14) is below round-off, else sin/cos.
#[inline(always)]
fn rot_about_small(v: DVec3, k: DVec3, ang: f64) -> DVec3 {
    if ang.abs() < 1e-3 {
        let a2 = ang * ang;
        let (s, c1) = (ang * (1.0 - a2 / 6.0), a2 * 0.5 * (1.0 - a2 / 12.0));
        v * (1.0 - c1) + k.cross(v) * s + k * (k.dot(v) * c1)
    } else {
        rot_about(v, k, ang)
    }
}

#[inline]
fn rot_about(v: DVec3, k: DVec3, ang: f64) -> DVec3 {
    if ang == 0.0 {
        return v;
    }
    let (s, c) = ang.sin_cos();
    v * c + k.cross(v) * s + k * (k.dot(v) * (1.0 - c))
}

impl Dim for D3 {
    const N: usize = 3;
    const NAME: &'static str = "3D";
    const FACET_VERTS: usize = 3;
    type Vector = DVec3;
    type Ang = DVec3;
    type Rotation = DQuat;
    type Facet = [u32; 3];
    const INERTIA_FACTOR: f64 = 0.4;

    #[inline]
    fn ball_volume(r: f64) -> f64 {
        4.0 / 3.0 * std::f64::consts::PI * r * r * r
    }
    #[inline]
    fn contact_area(r: f64) -> f64 {
        std::f64::consts::PI * r * r
    }
    #[inline]
    fn cross_av(w: DVec3, r: DVec3) -> DVec3 {
        w.cross(r)
    }
    #[inline]
    fn cross_vv(a: DVec3, b: DVec3) -> DVec3 {
        a.cross(b)
    }
    #[inline]
    fn twist(w: DVec3, n: DVec3) -> f64 {
        w.dot(n)
    }
    #[inline]
    fn bend(w: DVec3, n: DVec3) -> DVec3 {
        w - n * w.dot(n)
    }
    #[inline]
    fn rotate_tangent(v: DVec3, n_old: DVec3, n_new: DVec3, twist: f64) -> DVec3 {
        // Shortest-arc rotation n_old → n_new applied to v ⊥ n_old, in closed form:
        // R v = v − (v·n_new)/(1 + n_old·n_new) (n_old + n_new)  (no trigonometry, no sqrt).
        let c = n_old.dot(n_new);
        let r = if c > -0.999_999 {
            v - (n_old + n_new) * (v.dot(n_new) / (1.0 + c))
        } else {
            rodrigues(v, n_old, n_new)
        };
        let r = rot_about_small(r, n_new, twist);
        // Remove round-off drift out of the plane.
        r - n_new * r.dot(n_new)
    }
    #[inline]
    fn rotate_ang(w: DVec3, n_old: DVec3, n_new: DVec3, twist: f64) -> DVec3 {
        rot_about_small(rodrigues(w, n_old, n_new), n_new, twist)
    }
    #[inline(always)]
    fn follow_plane(v: DVec3, n: DVec3, twist: f64) -> DVec3 {
        let l2 = v.length_squared();
        if l2 == 0.0 {
            return v;
        }
        // Project onto the new plane; the normal turns by a tiny angle θ per step, so the lost
        // length fraction is ½(v·n̂)²/|v|² = O(θ²), restored to O(θ⁴) without a square root.
        let vn = v.dot(n);
        let p = (v - n * vn) * (1.0 + 0.5 * vn * vn / l2);
        if twist == 0.0 {
            return p;
        }
        // Turn about n̂ (p ⊥ n̂): p cos φ + (n̂ × p) sin φ.
        if twist.abs() < 1e-3 {
            let a2 = twist * twist;
            p * (1.0 - 0.5 * a2) + n.cross(p) * (twist * (1.0 - a2 / 6.0))
        } else {
            let (s, c) = twist.sin_cos();
            p * c + n.cross(p) * s
        }
    }
    #[inline(always)]
    fn follow_plane_ang(w: DVec3, n: DVec3, twist: f64) -> DVec3 {
        Self::follow_plane(w, n, twist)
    }
    const ROT_IDENTITY: DQuat = DQuat::IDENTITY;
    #[inline]
    fn rot_apply(q: DQuat, v: DVec3) -> DVec3 {
        q * v
    }
    #[inline]
    fn rot_apply_inv(q: DQuat, v: DVec3) -> DVec3 {
        q.inverse() * v
    }
    fn rot_advance(q: DQuat, w: DVec3, dt: f64) -> DQuat {
        let a = w.length() * dt;
        if a == 0.0 {
            return q;
        }
        (DQuat::from_axis_angle(w.normalize(), a) * q).normalize()
    }
    fn rot_angle(q: DQuat) -> f64 {
        q.to_axis_angle().1.abs()
    }
    /// Closest point on triangle (Ericson, Real-Time Collision Detection §5.1.5: Voronoi regions).
    #[inline(always)]
    fn closest_on_facet(p: DVec3, v: &[DVec3]) -> (DVec3, Feature) {
        let (a, b, c) = (v[0], v[1], v[2]);
        let ab = b - a;
        let ac = c - a;
        let ap = p - a;
        let d1 = ab.dot(ap);
        let d2 = ac.dot(ap);
        if d1 <= 0.0 && d2 <= 0.0 {
            return (a, Feature::Vertex(0));
        }
        let bp = p - b;
        let d3 = ab.dot(bp);
        let d4 = ac.dot(bp);
        if d3 >= 0.0 && d4 <= d3 {
            return (b, Feature::Vertex(1));
        }
        let vc = d1 * d4 - d3 * d2;
        if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
            let t = d1 / (d1 - d3);
            return (a + ab * t, Feature::Edge(0, 1));
        }
        let cp = p - c;
        let d5 = ab.dot(cp);
        let d6 = ac.dot(cp);
        if d6 >= 0.0 && d5 <= d6 {
            return (c, Feature::Vertex(2));
        }
        let vb = d5 * d2 - d1 * d6;
        if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
            let t = d2 / (d2 - d6);
            return (a + ac * t, Feature::Edge(0, 2));
        }
        let va = d3 * d6 - d5 * d4;
        if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
            let t = (d4 - d3) / ((d4 - d3) + (d5 - d6));
            return (b + (c - b) * t, Feature::Edge(1, 2));
        }
        let denom = 1.0 / (va + vb + vc);
        let s = vb * denom;
        let t = vc * denom;
        (a + ab * s + ac * t, Feature::Face)
    }
    fn facet_from(idx: &[u32]) -> [u32; 3] {
        [idx[0], idx[1], idx[2]]
    }
}

/// Deterministic parallel sum: fixed-size chunks summed in parallel, partial sums added in
/// order, so the result does not depend on the number of threads.
pub fn det_sum<T: Sync>(items: &[T], f: impl Fn(&T) -> f64 + Sync) -> f64 {
    det_sum_n(items.len(), |i| f(&items[i]))
}

/// [`det_sum`] over the indices 0..n (same chunking, so the same bits).
pub fn det_sum_n(n: usize, f: impl Fn(usize) -> f64 + Sync) -> f64 {
    use rayon::prelude::*;
    const CHUNK: usize = 4096;
    let partial: Vec<f64> = (0..n.div_ceil(CHUNK))
        .into_par_iter()
        .map(|c| (c * CHUNK..((c + 1) * CHUNK).min(n)).map(&f).sum::<f64>())
        .collect();
    partial.iter().sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finiteness_of_vectors() {
        assert!(DVec3::new(1e308, -1e308, 0.0).is_finite_vec());
        assert!(DVec2::new(-0.0, 5e-324).is_finite_vec());
        for bad in [f64::INFINITY, f64::NEG_INFINITY, f64::NAN] {
            for k in 0..3 {
                let mut v = DVec3::new(1.0, 2.0, 3.0);
                v[k] = bad;
                assert!(!v.is_finite_vec(), "{v:?}");
            }
            assert!(!DVec2::new(0.0, bad).is_finite_vec());
            assert!(!bad.is_finite_vec());
        }
    }

    #[test]
    fn rotate_tangent_keeps_length_and_plane_3d() {
        let n0 = DVec3::new(0.0, 0.0, 1.0);
        let n1 = DVec3::new(0.1, 0.0, 1.0).normalize();
        let v = DVec3::new(1.0, 2.0, 0.0);
        let r = D3::rotate_tangent(v, n0, n1, 0.0);
        assert!((r.length() - v.length()).abs() < 1e-12);
        assert!(r.dot(n1).abs() < 1e-12);
    }

    #[test]
    fn closed_form_shortest_arc_matches_rodrigues() {
        let n0 = DVec3::new(0.3, -0.2, 1.0).normalize();
        let n1 = DVec3::new(0.1, 0.4, 0.9).normalize();
        let v = DVec3::new(1.0, 2.0, 0.5);
        let v = v - n0 * v.dot(n0);
        let a = D3::rotate_tangent(v, n0, n1, 0.0);
        let b = rodrigues(v, n0, n1);
        assert!((a - b).length() < 1e-14);
        // Small and large twists agree with the exact rotation.
        for ang in [1e-6, 5e-4, 0.3] {
            let r1 = rot_about_small(v, n0, ang);
            let r2 = rot_about(v, n0, ang);
            assert!((r1 - r2).length() < 1e-15 * (1.0 + v.length()));
        }
    }

    #[test]
    fn rotate_tangent_2d_follows_normal() {
        let n0 = DVec2::new(1.0, 0.0);
        let n1 = DVec2::new(0.0, 1.0);
        let t0 = DVec2::new(0.0, 2.0);
        let r = D2::rotate_tangent(t0, n0, n1, 0.0);
        assert!((r - DVec2::new(-2.0, 0.0)).length() < 1e-12);
    }

    #[test]
    fn triangle_features() {
        let v = [DVec3::ZERO, DVec3::X, DVec3::Y];
        assert_eq!(
            D3::closest_on_facet(DVec3::new(0.2, 0.2, 1.0), &v).1,
            Feature::Face
        );
        assert_eq!(
            D3::closest_on_facet(DVec3::new(0.5, -1.0, 1.0), &v).1,
            Feature::Edge(0, 1)
        );
        assert_eq!(
            D3::closest_on_facet(DVec3::new(-1.0, 0.5, 1.0), &v).1,
            Feature::Edge(0, 2)
        );
        assert_eq!(
            D3::closest_on_facet(DVec3::new(1.0, 1.0, 0.0), &v).1,
            Feature::Edge(1, 2)
        );
        assert_eq!(
            D3::closest_on_facet(DVec3::new(-1.0, -1.0, 0.0), &v).1,
            Feature::Vertex(0)
        );
        assert_eq!(
            D3::closest_on_facet(DVec3::new(2.0, -0.1, 0.0), &v).1,
            Feature::Vertex(1)
        );
        let (p, _) = D3::closest_on_facet(DVec3::new(0.2, 0.3, 5.0), &v);
        assert!((p - DVec3::new(0.2, 0.3, 0.0)).length() < 1e-15);
    }

    #[test]
    fn det_sum_is_thread_independent() {
        let v: Vec<f64> = (0..100_000)
            .map(|i| (i as f64).sin() * 1e-3 + 1.0)
            .collect();
        let p1 = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let p2 = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        let a = p1.install(|| det_sum(&v, |x| *x));
        let b = p2.install(|| det_sum(&v, |x| *x));
        assert_eq!(a.to_bits(), b.to_bits());
    }
}
