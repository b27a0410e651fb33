//! Contact detection: a cell grid with Verlet lists and a skin. Ball–ball pairs (i < j) and
//! ball–wall candidates are found within the skin; per-contact history is carried across
//! rebuilds by merging the sorted old and new lists.

pub mod grid;

use crate::contact::{ContactExtra, ContactHistory};
use crate::math::{Dim, Vector};
use crate::walls::Wall;
use grid::BallGrid;
use rayon::prelude::*;

/// Per-pair output of the force pass for the second ball of the pair (read by the per-ball
/// gather; the first ball accumulates its share during the pass itself).
#[derive(Clone, Copy, Debug, Default, serde::Serialize, serde::Deserialize)]
#[serde(bound = "")]
pub struct PairForce<D: Dim> {
    /// Force on ball j (ball i receives −f) [N].
    pub f: D::Vector,
    /// Torque on ball j [N·m].
    pub tj: D::Ang,
}

/// Ball–ball contacts (Verlet pairs), sorted by (i, j) with i < j.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
#[serde(bound = "")]
pub struct BallContacts<D: Dim> {
    pub i: Vec<u32>,
    pub j: Vec<u32>,
    pub hist: Vec<ContactHistory<D>>,
    /// Cold per-pair state (rolling moment, incremental normal force, bond index): either one
    /// per pair, or empty while every pair's is the default (the linear law without bonds
    /// never needs it, and it is the largest per-pair record). Read it with
    /// [`BallContacts::extra_at`]; [`BallContacts::ensure_extra`] makes it one per pair.
    pub extra: Vec<ContactExtra<D>>,
    /// Ball j's share of each pair that reaches into a later force block, by slot: the
    /// slots of ball b are `xstart[b]..xstart[b+1]`, in pair order. A slot holds zero while
    /// its pair does not touch.
    pub(crate) out: Vec<PairForce<D>>,
    /// Per pair: its slot in `out`, or `u32::MAX` for a pair inside one block.
    pub(crate) xslot: Vec<u32>,
    /// Compact per-pair state read on the hot path: [`STATE_OUT`], [`STATE_HIST`].
    pub(crate) state: Vec<u8>,
    /// Per ball b: pairs `start[b]..start[b+1]` have i = b (the list is sorted by i).
    pub(crate) start: Vec<u32>,
    /// Per ball b: slots `xstart[b]..xstart[b+1]` of `out` are the pairs with j = b whose
    /// first ball lies in an earlier force block (see [`force_block`]).
    pub(crate) xstart: Vec<u32>,
}

/// One range's share of a list rebuild.
struct Merged<D: Dim> {
    i: Vec<u32>,
    j: Vec<u32>,
    hist: Vec<ContactHistory<D>>,
    extra: Vec<ContactExtra<D>>,
}

/// One ball–facet contact candidate.
#[derive(Clone, Copy, Debug, serde::Serialize, serde::Deserialize)]
#[serde(bound = "")]
pub struct WallContact<D: Dim> {
    pub wall: u32,
    pub facet: u32,
    pub hist: ContactHistory<D>,
    pub extra: ContactExtra<D>,
    /// Force exerted by the ball on the wall in the last cycle [N].
    pub force: D::Vector,
    /// Contact point of the last cycle [m].
    pub point: D::Vector,
}

/// Ball–wall candidates per ball (CSR over balls), sorted by (wall, facet) within a ball.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
#[serde(bound = "")]
pub struct WallContacts<D: Dim> {
    pub start: Vec<u32>,
    pub entries: Vec<WallContact<D>>,
}

/// Balls per task of the force pass, for n balls. A block's task adds both shares of the
/// pairs inside it; pairs reaching into a later block leave ball j's share for the gather
/// (a slot written and read back). It depends on n only, never on the thread count, so that
/// sums do not either. Larger blocks leave fewer pairs to the gather (in a grid-ordered
/// packing a pair crosses a block boundary when it joins two layers of cells, which lie a
/// layer's balls apart: in a 100k column, 45 % of the pairs with 1024-ball blocks); at least
/// `FORCE_TASKS` blocks keep the threads busy.
pub fn force_block(n: usize) -> usize {
    (n / FORCE_TASKS).clamp(1024, 8192)
}

/// The fewest force blocks that [`force_block`] aims at for large assemblies.
pub const FORCE_TASKS: usize = 16;

/// The pair's `out` slot holds this cycle's force.
pub const STATE_OUT: u8 = 1;
/// `hist[k]` holds something (not a fresh history).
pub const STATE_HIST: u8 = 2;

#[inline]
fn pair_key(i: u32, j: u32) -> u64 {
    ((i as u64) << 32) | j as u64
}

/// Verlet pair candidates i < j with centre distance < r_i + r_j + skin, sorted.
pub fn find_pairs<D: Dim>(pos: &[D::Vector], radius: &[f64], skin: f64) -> Vec<(u32, u32)> {
    let n = pos.len();
    if n < 2 {
        return vec![];
    }
    let rmax = radius.iter().cloned().fold(0.0, f64::max);
    let p3: Vec<[f64; 3]> = pos.iter().map(|p| p.to3()).collect();
    let grid = BallGrid::build(&p3, 2.0 * rmax + skin, D::N);
    const CHUNK: usize = 512;
    let chunks: Vec<Vec<(u32, u32)>> = (0..n.div_ceil(CHUNK))
        .into_par_iter()
        .map(|c| {
            let mut out = Vec::new();
            let mut row: Vec<u32> = Vec::with_capacity(32);
            for i in c * CHUNK..((c + 1) * CHUNK).min(n) {
                row.clear();
                let (pi, ri) = (pos[i], radius[i]);
                grid.for_each_near(p3[i], |j| {
                    let j = j as usize;
                    if j > i {
                        let r = ri + radius[j] + skin;
                        if (pos[j] - pi).norm2() < r * r {
                            row.push(j as u32);
                        }
                    }
                });
                row.sort_unstable();
                out.extend(row.iter().map(|&j| (i as u32, j)));
            }
            out
        })
        .collect();
    chunks.concat()
}

impl<D: Dim> BallContacts<D> {
    /// Replace the pair list by `pairs` (sorted), carrying history from the old list; old
    /// pairs that must persist (bonded) are kept even when they are no longer candidates.
    pub fn rebuild(&mut self, pairs: Vec<(u32, u32)>, nballs: usize) {
        // The slots, their index and the pair states are rebuilt from scratch below: freed
        // now, they are not held through the merge, where the memory peak of a rebuild is.
        self.out = Vec::new();
        self.xslot = Vec::new();
        self.state = Vec::new();
        self.keep_only_history();
        // Both lists are sorted by (i, j): merge them in parallel over ranges of first balls;
        // the concatenation in range order is the serial merge's result.
        const RANGE: usize = 4096;
        let nr = nballs.div_ceil(RANGE).max(1);
        let old_i = &self.i;
        let cut = |r: usize| -> (usize, usize) {
            if r == nr {
                (pairs.len(), old_i.len())
            } else {
                let a = (r * RANGE) as u32;
                (
                    pairs.partition_point(|p| p.0 < a),
                    old_i.partition_point(|&i| i < a),
                )
            }
        };
        let this = &*self;
        let parts: Vec<Merged<D>> = (0..nr)
            .into_par_iter()
            .map(|r| {
                let ((n0, o0), (n1, o1)) = (cut(r), cut(r + 1));
                this.merge(&pairs[n0..n1], o0..o1)
            })
            .collect();
        // The old lists and the candidates are spent: free them before the merged parts are
        // joined, so that the peak holds two copies of the list, not three.
        let dense = !self.extra.is_empty();
        drop(pairs);
        self.i = Vec::new();
        self.j = Vec::new();
        self.hist = Vec::new();
        self.extra = Vec::new();
        let cap = parts.iter().map(|m| m.i.len()).sum();
        let mut ni = Vec::with_capacity(cap);
        let mut nj = Vec::with_capacity(cap);
        let mut nh = Vec::with_capacity(cap);
        let mut nx = Vec::with_capacity(if dense { cap } else { 0 });
        for m in parts {
            ni.extend(m.i);
            nj.extend(m.j);
            nh.extend(m.hist);
            nx.extend(m.extra);
        }
        self.i = ni;
        self.j = nj;
        self.hist = nh;
        self.extra = nx;
        self.state = self
            .hist
            .par_iter()
            .with_min_len(4096)
            .map(|h| if h.is_fresh() { 0 } else { STATE_HIST })
            .collect();
        self.build_csr(nballs);
    }

    /// Shrink the list to the pairs whose history is not the default, bit for bit (touching,
    /// sliding or bonded ones), when no pair stores a cold record: the merge gives every
    /// other new pair the default anyway, and the full old list need not be held beside the
    /// new one (the memory peak of a rebuild). Order is kept.
    fn keep_only_history(&mut self) {
        if !self.extra.is_empty() {
            return;
        }
        let mut w = 0;
        for k in 0..self.i.len() {
            if !self.hist[k].is_untouched() {
                self.i[w] = self.i[k];
                self.j[w] = self.j[k];
                self.hist[w] = self.hist[k];
                w += 1;
            }
        }
        for v in [&mut self.i, &mut self.j] {
            v.truncate(w);
            v.shrink_to_fit();
        }
        self.hist.truncate(w);
        self.hist.shrink_to_fit();
    }

    /// Merge new candidate pairs with the old pairs `old` (both sorted, covering the same
    /// range of first balls): history carried over, old bonded pairs kept.
    fn merge(&self, pairs: &[(u32, u32)], old: std::ops::Range<usize>) -> Merged<D> {
        let mut m = Merged {
            i: Vec::with_capacity(pairs.len()),
            j: Vec::with_capacity(pairs.len()),
            hist: Vec::with_capacity(pairs.len()),
            extra: Vec::with_capacity(if self.extra.is_empty() {
                0
            } else {
                pairs.len()
            }),
        };
        let mut o = old.start;
        // Without per-pair records the merged list has none either.
        let dense = !self.extra.is_empty();
        let keep_old = |m: &mut Merged<D>, o: usize| {
            if self.hist[o].is_bonded() {
                m.i.push(self.i[o]);
                m.j.push(self.j[o]);
                m.hist.push(self.hist[o]);
                if dense {
                    m.extra.push(self.extra[o]);
                }
            }
        };
        for &(i, j) in pairs {
            let key = pair_key(i, j);
            while o < old.end && pair_key(self.i[o], self.j[o]) < key {
                keep_old(&mut m, o);
                o += 1;
            }
            m.i.push(i);
            m.j.push(j);
            if o < old.end && pair_key(self.i[o], self.j[o]) == key {
                m.hist.push(self.hist[o]);
                if dense {
                    m.extra.push(self.extra[o]);
                }
                o += 1;
            } else {
                m.hist.push(ContactHistory::default());
                if dense {
                    m.extra.push(ContactExtra::default());
                }
            }
        }
        while o < old.end {
            keep_old(&mut m, o);
            o += 1;
        }
        m
    }

    /// Pair k's cold state (the default while none is stored).
    #[inline]
    pub fn extra_at(&self, k: usize) -> ContactExtra<D> {
        self.extra.get(k).copied().unwrap_or_default()
    }

    /// Store one cold record per pair (defaults), before anything writes one.
    pub fn ensure_extra(&mut self) {
        if self.extra.len() != self.i.len() {
            debug_assert!(self.extra.is_empty());
            self.extra = vec![ContactExtra::default(); self.i.len()];
        }
    }

    fn build_csr(&mut self, nballs: usize) {
        let mut istart = vec![0u32; nballs + 1];
        let mut xstart = vec![0u32; nballs + 1];
        let fb = force_block(nballs);
        let cross = |i: u32, j: u32| i as usize / fb != j as usize / fb;
        for (&i, &j) in self.i.iter().zip(&self.j) {
            istart[i as usize + 1] += 1;
            if cross(i, j) {
                xstart[j as usize + 1] += 1;
            }
        }
        for b in 0..nballs {
            istart[b + 1] += istart[b];
            xstart[b + 1] += xstart[b];
        }
        let mut fill = xstart.clone();
        let mut xslot = vec![u32::MAX; self.i.len()];
        for (k, (&i, &j)) in self.i.iter().zip(&self.j).enumerate() {
            if cross(i, j) {
                xslot[k] = fill[j as usize];
                fill[j as usize] += 1;
            }
        }
        self.out = vec![PairForce::default(); xstart[nballs] as usize];
        self.xslot = xslot;
        self.start = istart;
        self.xstart = xstart;
    }

    /// Renumber balls after a permutation or deletion: `map[old] = Some(new)`. Pairs that lose
    /// a ball are dropped. The list is re-sorted and the CSR rebuilt.
    pub fn remap(&mut self, map: &[Option<u32>], nballs: usize) {
        let mut v: Vec<(u32, u32, ContactHistory<D>, ContactExtra<D>)> =
            Vec::with_capacity(self.i.len());
        for k in 0..self.i.len() {
            if let (Some(a), Some(b)) = (map[self.i[k] as usize], map[self.j[k] as usize]) {
                v.push((a.min(b), a.max(b), self.hist[k], self.extra_at(k)));
            }
        }
        v.sort_unstable_by_key(|x| pair_key(x.0, x.1));
        self.i = v.iter().map(|x| x.0).collect();
        self.j = v.iter().map(|x| x.1).collect();
        self.hist = v.iter().map(|x| x.2).collect();
        if !self.extra.is_empty() {
            self.extra = v.iter().map(|x| x.3).collect();
        }
        self.state = self
            .hist
            .iter()
            .map(|h| if h.is_fresh() { 0 } else { STATE_HIST })
            .collect();
        self.build_csr(nballs);
    }

    pub fn len(&self) -> usize {
        self.i.len()
    }
    /// Pairs whose balls lie in different force blocks (their second share goes through the
    /// gather).
    pub fn cross_block_pairs(&self) -> usize {
        self.out.len()
    }
    pub fn is_empty(&self) -> bool {
        self.i.is_empty()
    }
}

impl<D: Dim> WallContacts<D> {
    /// Rebuild the per-ball candidate lists, carrying history of (ball, wall, facet) entries.
    pub fn rebuild(&mut self, pos: &[D::Vector], radius: &[f64], walls: &[Wall<D>], skin: f64) {
        let n = pos.len();
        const CHUNK: usize = 512;
        let old = &*self;
        let lists: Vec<(Vec<u32>, Vec<WallContact<D>>)> = (0..n.div_ceil(CHUNK))
            .into_par_iter()
            .map(|c| {
                let mut counts = Vec::new();
                let mut out = Vec::new();
                let mut cand = Vec::new();
                for b in c * CHUNK..((c + 1) * CHUNK).min(n) {
                    let before = out.len();
                    let olds: &[WallContact<D>] = if old.start.len() == n + 1 {
                        &old.entries[old.start[b] as usize..old.start[b + 1] as usize]
                    } else {
                        &[]
                    };
                    let mut oi = 0;
                    for (w, wall) in walls.iter().enumerate() {
                        cand.clear();
                        wall.candidates(pos[b], radius[b] + skin, &mut cand);
                        for &f in &cand {
                            let key = ((w as u64) << 32) | f as u64;
                            while oi < olds.len()
                                && (((olds[oi].wall as u64) << 32) | olds[oi].facet as u64) < key
                            {
                                oi += 1;
                            }
                            let (hist, extra) = if oi < olds.len()
                                && olds[oi].wall == w as u32
                                && olds[oi].facet == f
                            {
                                (olds[oi].hist, olds[oi].extra)
                            } else {
                                (ContactHistory::default(), ContactExtra::default())
                            };
                            out.push(WallContact {
                                wall: w as u32,
                                facet: f,
                                hist,
                                extra,
                                force: D::Vector::ZERO,
                                point: D::Vector::ZERO,
                            });
                        }
                    }
                    counts.push((out.len() - before) as u32);
                }
                (counts, out)
            })
            .collect();
        let mut start = Vec::with_capacity(n + 1);
        start.push(0u32);
        let mut entries = Vec::new();
        for (counts, e) in lists {
            for c in counts {
                let last = *start.last().unwrap();
                start.push(last + c);
            }
            entries.extend(e);
        }
        self.start = start;
        self.entries = entries;
    }

    /// Drop the lists (after balls were renumbered); they are rebuilt from scratch, so
    /// ball–wall shear history is lost — callers remap instead where it matters.
    pub fn remap(&mut self, map: &[Option<u32>], nballs: usize) {
        let mut per: Vec<Vec<WallContact<D>>> = vec![Vec::new(); nballs];
        for b in 0..self.start.len().saturating_sub(1) {
            if let Some(nb) = map[b] {
                per[nb as usize].extend_from_slice(
                    &self.entries[self.start[b] as usize..self.start[b + 1] as usize],
                );
            }
        }
        let mut start = Vec::with_capacity(nballs + 1);
        start.push(0u32);
        let mut entries = Vec::new();
        for v in per {
            entries.extend(v);
            start.push(entries.len() as u32);
        }
        self.start = start;
        self.entries = entries;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::D3;
    use glam::DVec3;

    #[test]
    fn pairs_match_brute_force() {
        let mut g = crate::forces::testkit::Rng(12345);
        let mut rnd = || g.next();
        let n = 600;
        let pos: Vec<DVec3> = (0..n)
            .map(|_| DVec3::new(rnd(), rnd(), rnd() * 0.5))
            .collect();
        let rad: Vec<f64> = (0..n).map(|_| 0.01 + 0.03 * rnd()).collect();
        let skin = 0.01;
        let got = find_pairs::<D3>(&pos, &rad, skin);
        let mut want = vec![];
        for i in 0..n {
            for j in i + 1..n {
                let r = rad[i] + rad[j] + skin;
                if (pos[j] - pos[i]).length_squared() < r * r {
                    want.push((i as u32, j as u32));
                }
            }
        }
        assert_eq!(got, want);
    }

    /// The range-parallel merge carries every surviving pair's history, keeps old bonded
    /// pairs that are no longer candidates, gives new pairs fresh histories, and stays sorted,
    /// across many ranges of first balls.
    /// The cold records stay unstored through rebuilds and remaps while no pair needs one;
    /// once stored, they follow their pairs like the history does.
    #[test]
    fn cold_records_are_stored_only_when_needed() {
        let mut c = BallContacts::<D3>::default();
        c.rebuild(vec![(0, 1), (0, 2), (1, 2)], 3);
        assert!(c.extra.is_empty());
        assert_eq!(c.extra_at(1).bond, ContactExtra::<D3>::default().bond);
        c.remap(&[Some(2), Some(1), Some(0)], 3);
        c.rebuild(vec![(0, 1), (1, 2)], 3);
        assert!(c.extra.is_empty(), "no pair needed one");
        c.ensure_extra();
        assert_eq!(c.extra.len(), c.len());
        let k = (0..c.len()).find(|&k| (c.i[k], c.j[k]) == (1, 2)).unwrap();
        c.extra[k].bond = 7;
        c.rebuild(vec![(0, 2), (1, 2)], 3);
        assert_eq!(c.extra.len(), c.len());
        let k = (0..c.len()).find(|&k| (c.i[k], c.j[k]) == (1, 2)).unwrap();
        assert_eq!(c.extra_at(k).bond, 7, "carried with its pair");
        let k = (0..c.len()).find(|&k| (c.i[k], c.j[k]) == (0, 2)).unwrap();
        assert_eq!(
            c.extra_at(k).bond,
            crate::contact::law::NO_BOND,
            "a new pair starts fresh"
        );
    }

    #[test]
    fn rebuild_merge_keeps_history_and_bonded_pairs() {
        use crate::contact::law::{ACTIVE, BONDED};
        use std::collections::HashMap;
        let n = 20_000u32;
        let mut s = 99u64;
        let mut rnd = move || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            s >> 33
        };
        let mut list = |count: usize| {
            let mut v: Vec<(u32, u32)> = (0..count)
                .map(|_| {
                    let i = (rnd() % (n as u64 - 1)) as u32;
                    (i, i + 1 + (rnd() % 40) as u32 % (n - i - 1).max(1))
                })
                .filter(|p| p.1 < n)
                .collect();
            v.sort_unstable();
            v.dedup();
            v
        };
        let old = list(60_000);
        let new = list(60_000);
        let mut c = BallContacts::<D3>::default();
        c.rebuild(old.clone(), n as usize);
        let mut want: HashMap<(u32, u32), ContactHistory<D3>> = HashMap::new();
        for k in 0..c.len() {
            let h = ContactHistory {
                fs: DVec3::new(k as f64, 1.0, 2.0),
                flags: if k % 7 == 0 { ACTIVE | BONDED } else { ACTIVE },
            };
            c.hist[k] = h;
            want.insert((c.i[k], c.j[k]), h);
        }
        c.rebuild(new.clone(), n as usize);
        let got: Vec<(u32, u32)> = c.i.iter().zip(&c.j).map(|(&i, &j)| (i, j)).collect();
        assert!(got.windows(2).all(|w| w[0] < w[1]), "sorted, no duplicates");
        let newset: std::collections::HashSet<_> = new.iter().copied().collect();
        let mut bonded_kept = 0;
        for (k, p) in got.iter().enumerate() {
            match want.get(p) {
                Some(h) if newset.contains(p) || h.is_bonded() => {
                    assert_eq!(
                        (c.hist[k].fs, c.hist[k].flags),
                        (h.fs, h.flags),
                        "history of {p:?}"
                    );
                    if !newset.contains(p) {
                        bonded_kept += 1;
                    }
                }
                Some(h) => panic!("old unbonded pair {p:?} kept: {h:?}"),
                None => {
                    assert!(newset.contains(p));
                    assert!(c.hist[k].is_fresh(), "new pair {p:?} has a fresh history");
                }
            }
        }
        let bonded_dropped = want
            .iter()
            .filter(|(p, h)| h.is_bonded() && !newset.contains(p))
            .count();
        assert_eq!(
            bonded_kept, bonded_dropped,
            "every old bonded pair survives"
        );
        assert!(bonded_kept > 1000);
        assert_eq!(c.len(), newset.len() + bonded_kept);
    }
}
