//! Contact detection: a cell grid with Verlet lists and a skin. Ball–ball pairs (i < j) and
//! ball–wall candidates are found within the skin; per-contact history is carried across
//! rebuilds by merging the sorted old and new lists.

pub mod curve;
pub mod grid;
#[cfg(target_arch = "x86_64")]
mod search4;

use crate::contact::{ContactExtra, ContactHistory};
use crate::math::{Dim, Vector};
use crate::shared::SharedMut;
use crate::walls::Wall;
use grid::BallGrid;
use rayon::prelude::*;
use std::borrow::Cow;

/// Per-pair output of the force pass for the second ball of the pair (read by the per-ball
/// gather; the first ball accumulates its share during the pass itself).
#[derive(Clone, Copy, Debug, Default, serde::Serialize, serde::Deserialize)]
#[serde(bound = "")]
#[repr(C)]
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
    /// The rebuilds' working memory (see [`Room`]).
    #[serde(skip)]
    room: Room,
    /// The old pairs with a history, copied aside by a merge ([`BallContacts::rebuild`]),
    /// their memory kept as the room's.
    #[serde(skip)]
    carried_keys: Vec<u64>,
    #[serde(skip)]
    carried_hist: Vec<ContactHistory<D>>,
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
/// `FORCE_TASKS` blocks keep the threads busy. Below `FORCE_TASKS` × 1024 balls the blocks
/// are equal, four per 4096 balls (rounded up) and at least `MIN_FORCE_BLOCK` balls each: with
/// 1024-ball blocks a 2341-ball model had blocks of 1024, 1024 and 293, and one of two threads
/// waited for the other; an 860-ball one had a single block, which one thread ran alone.
pub fn force_block(n: usize) -> usize {
    if n >= FORCE_TASKS * 1024 {
        return (n / FORCE_TASKS).clamp(1024, 8192);
    }
    let blocks = (4 * n.div_ceil(4096)).min(n / MIN_FORCE_BLOCK).max(1);
    n.div_ceil(blocks).max(1)
}

/// The fewest balls of a force block below `FORCE_TASKS` × 1024 balls (a smaller assembly
/// has one block): smaller ones cost more in pairs left to the gather and in handing out
/// than a second thread gains.
pub const MIN_FORCE_BLOCK: usize = 200;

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

/// [`BallContacts::merge_walk`] over old pairs given by their keys and whether each is
/// bonded.
#[inline]
fn merge_walk_by(
    pairs: &[(u32, u32)],
    old: std::ops::Range<usize>,
    key_of: impl Fn(usize) -> u64,
    bonded: impl Fn(usize) -> bool,
    mut emit: impl FnMut(u32, u32, Option<usize>),
) {
    let split = |k: u64| ((k >> 32) as u32, k as u32);
    let mut o = old.start;
    for &(i, j) in pairs {
        let key = pair_key(i, j);
        while o < old.end && key_of(o) < key {
            if bonded(o) {
                let (a, b) = split(key_of(o));
                emit(a, b, Some(o));
            }
            o += 1;
        }
        if o < old.end && key_of(o) == key {
            emit(i, j, Some(o));
            o += 1;
        } else {
            emit(i, j, None);
        }
    }
    for o in o..old.end {
        if bonded(o) {
            let (a, b) = split(key_of(o));
            emit(a, b, Some(o));
        }
    }
}

/// The first balls of each range that a rebuild's merge walks as one task.
const MERGE_RANGE: usize = 1024;

/// Where each of `nr` ranges of [`MERGE_RANGE`] first balls starts among the candidates
/// `pairs` and among the old pairs (`old_first(a)`: the first old pair whose first ball is
/// a or more), then the ends (`old_len` old pairs).
fn merge_cuts(
    pairs: &[(u32, u32)],
    nr: usize,
    old_first: impl Fn(u32) -> usize,
    old_len: usize,
) -> Vec<(usize, usize)> {
    (0..=nr)
        .map(|r| {
            if r == nr {
                (pairs.len(), old_len)
            } else {
                let a = (r * MERGE_RANGE) as u32;
                (pairs.partition_point(|p| p.0 < a), old_first(a))
            }
        })
        .collect()
}

/// The largest derived array of the pair list that a rebuild keeps for the next (see
/// [`BallContacts::free_derived`]): the allocator's mmap threshold (set by the binary), below
/// which its blocks come from the heap.
pub const KEEP_BYTES: usize = 2 << 20;

/// `v`'s memory as a vector of n copies of `x`. Where it is too small, a fresh block takes
/// its place (growing it would copy its spent contents) with an eighth more room where that
/// is kept ([`KEEP_BYTES`]), so that a list that grows by a few pairs does not outgrow it
/// at the next rebuild.
fn reused<T: Clone>(v: &mut Vec<T>, n: usize, x: T) -> Vec<T> {
    let mut v = std::mem::take(v);
    v.clear();
    if v.capacity() < n {
        let roomy = n + n / 8;
        let keep = roomy * std::mem::size_of::<T>() <= KEEP_BYTES;
        v = Vec::with_capacity(if keep { roomy } else { n });
    }
    v.resize(n, x);
    v
}

/// Verlet pair candidates i < j with centre distance < r_i + r_j + skin, sorted.
pub fn find_pairs<D: Dim>(pos: &[D::Vector], radius: &[f64], skin: f64) -> Vec<(u32, u32)> {
    find_pairs_in::<D>(&mut Room::default(), pos, radius, skin)
}

/// The merged list of each range r of first balls (`lens[r]` pairs: its candidates and old
/// pairs `range(r)`, walked as [`merge_walk_by`] with the old pairs' keys, histories and,
/// with `extra`, cold records) appended to the empty lists `out` (first balls, second
/// balls, histories, pair states, cold records), the ranges in parallel, each writing its
/// part of their memory once.
#[allow(clippy::type_complexity)]
fn write_merge<'p, D: Dim>(
    lens: &[usize],
    range: impl Fn(usize) -> (&'p [(u32, u32)], std::ops::Range<usize>) + Sync,
    key: impl Fn(usize) -> u64 + Sync,
    hist: impl Fn(usize) -> ContactHistory<D> + Sync,
    extra: Option<impl Fn(usize) -> ContactExtra<D> + Sync>,
    out: (
        &mut Vec<u32>,
        &mut Vec<u32>,
        &mut Vec<ContactHistory<D>>,
        &mut Vec<u8>,
        &mut Vec<ContactExtra<D>>,
    ),
) {
    let total: usize = lens.iter().sum();
    let (oi, oj, oh, os, ox) = out;
    assert!(oi.is_empty() && oj.is_empty() && oh.is_empty() && os.is_empty() && ox.is_empty());
    let nx = if extra.is_some() { total } else { 0 };
    oi.reserve(total);
    oj.reserve(total);
    oh.reserve(total);
    os.reserve(total);
    ox.reserve(nx);
    {
        let lens_x = lens.iter().map(|&len| if nx > 0 { len } else { 0 });
        let parts = (
            cut(&mut oi.spare_capacity_mut()[..total], lens.iter().copied()),
            cut(&mut oj.spare_capacity_mut()[..total], lens.iter().copied()),
            cut(&mut oh.spare_capacity_mut()[..total], lens.iter().copied()),
            cut(&mut os.spare_capacity_mut()[..total], lens.iter().copied()),
            cut(&mut ox.spare_capacity_mut()[..nx], lens_x),
        );
        let (key, hist, extra) = (&key, &hist, &extra);
        parts
            .into_par_iter()
            .enumerate()
            .for_each(|(r, (pi, pj, ph, ps, px))| {
                let (new, old) = range(r);
                let mut w = 0;
                let bonded = |o: usize| hist(o).is_bonded();
                merge_walk_by(new, old, key, bonded, |i, j, from| {
                    let h = from.map_or_else(ContactHistory::default, hist);
                    pi[w].write(i);
                    pj[w].write(j);
                    ph[w].write(h);
                    ps[w].write(if h.is_fresh() { 0 } else { STATE_HIST });
                    if let Some(x) = extra {
                        px[w].write(from.map_or_else(ContactExtra::default, x));
                    }
                    w += 1;
                });
                assert_eq!(w, pi.len(), "the two walks of range {r} agree");
            });
    }
    // SAFETY: the parts cover entries 0..total of each list (the lens sum to total; the
    // cold records only with `extra`), and each part's walk wrote every one of its entries
    // (asserted).
    unsafe {
        oi.set_len(total);
        oj.set_len(total);
        oh.set_len(total);
        os.set_len(total);
        ox.set_len(nx);
    }
}

/// `s` cut into consecutive parts of the given lengths (which sum to at most its length),
/// for tasks that each write one part.
fn cut<T>(mut s: &mut [T], lens: impl IntoIterator<Item = usize>) -> Vec<&mut [T]> {
    let mut parts = Vec::new();
    for len in lens {
        let (part, rest) = std::mem::take(&mut s).split_at_mut(len);
        parts.push(part);
        s = rest;
    }
    parts
}

/// A rebuild's working arrays, lent from one rebuild to the next where small (see
/// [`KEEP_BYTES`]): the allocator gives a freed block of the heap's top back to the system,
/// and the next rebuild faults its pages in afresh, at a few microseconds each (flow20k:
/// some 300 pages per rebuild). Larger ones are freed as before, so that the memory peaks
/// of large assemblies do not rise.
#[derive(Clone, Debug, Default)]
pub(crate) struct Room {
    /// The search's centres and radii, and balls, in table order.
    rows: Vec<[f64; 4]>,
    order: Vec<u32>,
    /// The pairs the search finds: each chunk's in its own part of one block (made zeroed,
    /// so that its pages are faulted in only where written), or in a vector of its own
    /// where they outgrow that part.
    found: Vec<(u32, u32)>,
    spilled: Vec<Vec<(u32, u32)>>,
    /// The slot index's fill marks.
    fill: Vec<u32>,
    /// The sorted candidates, lent to the merge and given back after it.
    pairs: Vec<(u32, u32)>,
    /// The cross-block pairs of each chunk of the slot index.
    cross: Vec<Vec<(u32, u32)>>,
}

/// `v` emptied, its memory kept where no larger than [`KEEP_BYTES`] (see [`Room`]).
fn emptied<T>(v: &mut Vec<T>) {
    if v.capacity() * std::mem::size_of::<T>() <= KEEP_BYTES {
        v.clear();
    } else {
        *v = Vec::new();
    }
}

/// Each of `vs` emptied, their memory kept where it adds up to no more than [`KEEP_BYTES`].
fn emptied_all<T>(vs: &mut Vec<Vec<T>>) {
    let bytes: usize = vs
        .iter()
        .map(|v| v.capacity() * std::mem::size_of::<T>())
        .sum();
    if bytes <= KEEP_BYTES {
        vs.iter_mut().for_each(Vec::clear);
    } else {
        vs.clear();
    }
}

/// [`find_pairs`] with the working memory of `room`; the result is `room.pairs`' memory.
pub(crate) fn find_pairs_in<D: Dim>(
    room: &mut Room,
    pos: &[D::Vector],
    radius: &[f64],
    skin: f64,
) -> Vec<(u32, u32)> {
    let n = pos.len();
    if n < 2 {
        return vec![];
    }
    let rmax = radius.iter().cloned().fold(0.0, f64::max);
    let p3: Cow<[[f64; 3]]> = match rows_of_three::<D>(pos) {
        Some(rows) => Cow::Borrowed(rows),
        None => Cow::Owned(pos.par_iter().map(|p| p.to3()).collect()),
    };
    // Cells a hair wider than the longest reach, so that rounding in the binning cannot
    // put two balls within reach two cells apart.
    let grid = BallGrid::build(&p3, (2.0 * rmax + skin) * (1.0 + 1e-9), D::N);
    match (grid.is_dense(), D::N) {
        (true, 3) => half_stencil_pairs::<3>(room, &grid, p3, radius, skin, four_lanes()),
        (true, _) => half_stencil_pairs::<2>(room, &grid, p3, radius, skin, four_lanes()),
        (false, 3) => full_stencil_pairs::<3>(&grid, &p3, radius, skin),
        (false, _) => full_stencil_pairs::<2>(&grid, &p3, radius, skin),
    }
}

/// The centres as rows of three numbers, without a copy where they are that already (3D):
/// a rebuild's fresh pages cost more than its copies.
fn rows_of_three<D: Dim>(pos: &[D::Vector]) -> Option<&[[f64; 3]]> {
    const _: () = assert!(
        std::mem::size_of::<glam::DVec3>() == 24 && std::mem::align_of::<glam::DVec3>() == 8
    );
    (std::any::TypeId::of::<D::Vector>() == std::any::TypeId::of::<glam::DVec3>()).then(|| {
        // SAFETY: `DVec3` is `repr(C)` with fields x, y, z of f64 (24 bytes, asserted
        // above), the layout of `[f64; 3]`.
        unsafe { std::slice::from_raw_parts(pos.as_ptr() as *const [f64; 3], pos.len()) }
    })
}

/// The pair test of both searches, the same bits whichever ball comes first:
/// |d|² < (r_a + r_b + skin)², with d's squares summed x, y, z as `norm2` does (a sign does
/// not change a square, and the sum of the radii commutes).
#[inline(always)]
fn within_reach<const DIM: usize>(d: [f64; 3], ra: f64, rb: f64, skin: f64) -> bool {
    let r = ra + rb + skin;
    let d2 = if DIM == 3 {
        d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
    } else {
        d[0] * d[0] + d[1] * d[1]
    };
    d2 < r * r
}

/// Whether the half-stencil search tests four candidates at a time ([`search4`]).
fn four_lanes() -> bool {
    #[cfg(target_arch = "x86_64")]
    return search4::available();
    #[cfg(not(target_arch = "x86_64"))]
    false
}

/// Where a chunk of the search writes its pairs: its part of the found block, then, once
/// they outgrow it, a vector of its own.
pub(crate) type ChunkOut<'a> = (&'a mut [(u32, u32)], &'a mut Vec<(u32, u32)>);

/// The pairs that the balls at sorted positions `balls` find with the balls after them in
/// the half stencil ([`BallGrid::forward_ranges`]), in the order found, into `part` while
/// they fit there and into `over` from the first run that does not: returns how many, and
/// whether they are in `over`. `test(s, run, dst)` writes ball s's pairs within reach among
/// positions `run` to the front of `dst`, which has room for the run's candidates and four
/// more, and returns how many.
#[inline(always)]
fn chunk_pairs(
    grid: &BallGrid,
    rows: &[[f64; 4]],
    balls: std::ops::Range<usize>,
    (part, over): ChunkOut<'_>,
    mut test: impl FnMut(usize, (usize, usize), &mut [(u32, u32)]) -> usize,
) -> (usize, bool) {
    let mut runs = [(0u32, 0u32); 5];
    let (mut len, mut spilled) = (0, false);
    for s in balls {
        let [x, y, z, _] = rows[s];
        let k = grid.forward_ranges(s, [x, y, z], &mut runs);
        for &(t0, t1) in &runs[..k] {
            let (t0, t1) = (t0 as usize, t1 as usize);
            let need = len + (t1 - t0) + 4;
            if !spilled && part.len() < need {
                over.clear();
                over.extend_from_slice(&part[..len]);
                spilled = true;
            }
            if spilled && over.len() < need {
                over.resize(2 * need, (0, 0));
            }
            let dst = if spilled {
                &mut over[len..]
            } else {
                &mut part[len..]
            };
            len += test(s, (t0, t1), dst);
        }
    }
    if spilled {
        over.truncate(len);
    }
    (len, spilled)
}

/// The first room for the pairs that a chunk of `balls` balls finds: eight per ball (a dense
/// packing has four or five), and below the allocator's threshold for a fresh mapping at
/// 1024 balls, so that the memory is reused from one rebuild to the next rather than
/// faulted in anew.
fn found_room(balls: usize) -> usize {
    8 * balls + 16
}

/// The search over the dense cell table: each ball tests only the balls after it in the half
/// stencil ([`BallGrid::forward_ranges`]), reading centres and radii copied in table order
/// (one contiguous run per row of cells). Pairs come out as found, then are sorted by first
/// ball with a counting sort and by second ball within each first ball.
fn half_stencil_pairs<const DIM: usize>(
    room: &mut Room,
    grid: &BallGrid,
    p3: Cow<[[f64; 3]]>,
    radius: &[f64],
    skin: f64,
    four_lanes: bool,
) -> Vec<(u32, u32)> {
    let n = p3.len();
    // Centre and radius of each ball in table order, as rows of four, and the balls in that
    // order; both with three entries of padding, which the four-lane test reads (and masks
    // off) past the last ball.
    const PAD: usize = 3;
    let mut rows = std::mem::take(&mut room.rows);
    // Room for the padding too: growing by it afterwards would double the block.
    rows.clear();
    rows.reserve_exact(n + PAD);
    grid.order
        .par_iter()
        .with_min_len(4096)
        .map(|&b| {
            let p = p3[b as usize];
            [p[0], p[1], p[2], radius[b as usize]]
        })
        .collect_into_vec(&mut rows);
    rows.extend([[0.0; 4]; PAD]);
    let mut order = std::mem::take(&mut room.order);
    order.clear();
    order.reserve_exact(n + PAD);
    order.extend_from_slice(&grid.order);
    order.extend([0; PAD]);
    // Spent: not held through the search and the sort, near a rebuild's memory peak.
    drop(p3);
    const CHUNK: usize = 1024;
    let (chunks, per) = (n.div_ceil(CHUNK), found_room(CHUNK));
    let mut found = std::mem::take(&mut room.found);
    if found.len() < chunks * per {
        // Zeroed memory of a fresh mapping is not touched until written: a chunk's unused
        // room costs no resident memory.
        found = vec![(0, 0); chunks * per];
    }
    let mut spilled = std::mem::take(&mut room.spilled);
    spilled.resize_with(chunks, Vec::new);
    let mut lens = vec![(0, false); chunks];
    found[..chunks * per]
        .par_chunks_mut(per)
        .zip(spilled.par_iter_mut())
        .zip(lens.par_iter_mut())
        .enumerate()
        .for_each(|(c, ((part, over), len))| {
            let balls = c * CHUNK..((c + 1) * CHUNK).min(n);
            #[cfg(target_arch = "x86_64")]
            if four_lanes {
                // SAFETY: AVX2 is present (`four_lanes`); rows and order hold PAD entries
                // of padding.
                *len = unsafe {
                    search4::found::<DIM>(grid, &rows, &order, balls, skin, (part, over))
                };
                return;
            }
            *len = chunk_pairs(grid, &rows, balls, (part, over), |s, (t0, t1), dst| {
                let [xs, ys, zs, rs] = rows[s];
                let a = order[s];
                // Whether a neighbour is within reach is a coin toss in a packing: every
                // candidate is written, and only those within reach are counted.
                let mut m = 0;
                for q in 0..t1 - t0 {
                    let [xt, yt, zt, rt] = rows[t0 + q];
                    let b = order[t0 + q];
                    dst[m] = (a.min(b), a.max(b));
                    m += within_reach::<DIM>([xt - xs, yt - ys, zt - zs], rs, rt, skin) as usize;
                }
                m
            });
        });
    let parts: Vec<&[(u32, u32)]> = (lens.iter().enumerate())
        .map(|(c, &(len, over))| {
            if over {
                &spilled[c][..]
            } else {
                &found[c * per..c * per + len]
            }
        })
        .collect();
    (room.rows, room.order) = (rows, order);
    emptied(&mut room.rows);
    emptied(&mut room.order);
    let pairs = sort_by_first_ball(&mut room.pairs, &parts, n);
    drop(parts);
    // (Kept whole where small: its contents are written before they are read.)
    if found.len() * std::mem::size_of::<(u32, u32)>() > KEEP_BYTES {
        found = Vec::new();
    }
    room.found = found;
    emptied_all(&mut spilled);
    room.spilled = spilled;
    pairs
}

/// The balls of one range of first balls in the sort of the pair candidates
/// ([`sort_by_first_ball`]); a power of two, so that a ball's range is a shift.
const SORT_BALLS: usize = 4096;

/// The pairs of `parts` (i < j, each pair once, over balls 0..n), sorted by (i, j), in the
/// memory of `into`. The pairs are dealt to ranges of [`SORT_BALLS`] first balls, the parts
/// in parallel, each at its own place in each range (found from every part's count per
/// range); then each range is sorted, the ranges in parallel: by first ball with a counting
/// sort, and each ball's few partners in place. The pairs being distinct, the sorted list
/// is the same whatever order they reached their range in.
fn sort_by_first_ball(
    into: &mut Vec<(u32, u32)>,
    parts: &[&[(u32, u32)]],
    n: usize,
) -> Vec<(u32, u32)> {
    let ranges = n.div_ceil(SORT_BALLS);
    let range_of = |p: &(u32, u32)| p.0 as usize / SORT_BALLS;
    // Each part's count per range, then, in place, where its pairs of each range go.
    let mut at: Vec<Vec<usize>> = parts
        .par_iter()
        .map(|part| {
            let mut c = vec![0; ranges];
            for p in *part {
                c[range_of(p)] += 1;
            }
            c
        })
        .collect();
    let mut first = vec![0; ranges + 1];
    for r in 0..ranges {
        let mut next = first[r];
        for c in &mut at {
            (c[r], next) = (next, next + c[r]);
        }
        first[r + 1] = next;
    }
    let total = first[ranges];
    let mut pairs = std::mem::take(into);
    pairs.clear();
    pairs.reserve_exact(total);
    {
        let dealt = SharedMut::new(&mut pairs.spare_capacity_mut()[..total]);
        parts.par_iter().zip(&mut at).for_each(|(part, at)| {
            for p in *part {
                let r = range_of(p);
                // SAFETY: the places of each part's pairs of each range are its own
                // (`at`), so every place is written by one task once.
                unsafe { dealt.get(at[r]).write(*p) };
                at[r] += 1;
            }
        });
    }
    // SAFETY: the parts' places cover 0..total (their counts sum to it), each written.
    unsafe { pairs.set_len(total) };
    let slices = cut(&mut pairs[..], first.windows(2).map(|w| w[1] - w[0]));
    slices.into_par_iter().enumerate().for_each(|(r, range)| {
        let b0 = r * SORT_BALLS;
        let mut start = vec![0u32; SORT_BALLS + 1];
        for p in range.iter() {
            start[p.0 as usize - b0 + 1] += 1;
        }
        for b in 0..SORT_BALLS {
            start[b + 1] += start[b];
        }
        let mut sorted = vec![(0, 0); range.len()];
        let mut fill = start.clone();
        for p in range.iter() {
            let b = p.0 as usize - b0;
            sorted[fill[b] as usize] = *p;
            fill[b] += 1;
        }
        for b in 0..SORT_BALLS {
            sorted[start[b] as usize..start[b + 1] as usize].sort_unstable_by_key(|p| p.1);
        }
        range.copy_from_slice(&sorted);
    });
    pairs
}

/// The search for a grid without its dense table (balls spread over a box of many empty
/// cells): each ball tests the balls of its 3^dim cells.
fn full_stencil_pairs<const DIM: usize>(
    grid: &BallGrid,
    p3: &[[f64; 3]],
    radius: &[f64],
    skin: f64,
) -> Vec<(u32, u32)> {
    let n = p3.len();
    const CHUNK: usize = 512;
    let chunks: Vec<Vec<(u32, u32)>> = (0..n.div_ceil(CHUNK))
        .into_par_iter()
        .map(|c| {
            let mut out = Vec::new();
            let mut row: Vec<u32> = Vec::with_capacity(32);
            for i in c * CHUNK..((c + 1) * CHUNK).min(n) {
                row.clear();
                let ([xi, yi, zi], ri) = (p3[i], radius[i]);
                grid.for_each_near(p3[i], |j| {
                    let j = j as usize;
                    if j > i {
                        let [xj, yj, zj] = p3[j];
                        if within_reach::<DIM>([xj - xi, yj - yi, zj - zi], ri, radius[j], skin) {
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
    /// The pair candidates of a rebuild ([`find_pairs`]), found with the list's working
    /// memory; hand them to [`BallContacts::rebuild`].
    pub fn find_pairs(&mut self, pos: &[D::Vector], radius: &[f64], skin: f64) -> Vec<(u32, u32)> {
        find_pairs_in::<D>(&mut self.room, pos, radius, skin)
    }

    /// Replace the pair list by `pairs` (sorted), carrying history from the old list; old
    /// pairs that must persist (bonded) are kept even when they are no longer candidates.
    pub fn rebuild(&mut self, pairs: Vec<(u32, u32)>, nballs: usize) {
        self.free_derived();
        if self.extra.is_empty() {
            self.rebuild_in_place(pairs, nballs);
            return;
        }
        // Both lists are sorted by (i, j). A first walk over each range of first balls counts
        // its new pairs; then the ranges merge in parallel, each into its own part of new
        // lists, in range order (the serial merge's result), cut by the counts so that the
        // new lists are held once.
        let nr = nballs.div_ceil(MERGE_RANGE).max(1);
        let cuts = merge_cuts(
            &pairs,
            nr,
            |a| self.i.partition_point(|&i| i < a),
            self.i.len(),
        );
        let range = |r: usize| {
            let ((n0, o0), (n1, o1)) = (cuts[r], cuts[r + 1]);
            (&pairs[n0..n1], o0..o1)
        };
        let this = &*self;
        let lens: Vec<usize> = (0..nr)
            .into_par_iter()
            .map(|r| {
                let (new, old) = range(r);
                let mut len = 0;
                this.merge_walk(new, old, |_, _, _| len += 1);
                len
            })
            .collect();
        let total: usize = lens.iter().sum();
        let mut ni = Vec::with_capacity(total);
        let mut nj = Vec::with_capacity(total);
        let mut nh = Vec::with_capacity(total);
        let mut nx = Vec::with_capacity(total);
        let mut ns = std::mem::take(&mut self.state);
        ns.clear();
        ns.reserve(total);
        let this = &*self;
        write_merge(
            &lens,
            range,
            |o| pair_key(this.i[o], this.j[o]),
            |o| this.hist[o],
            Some(|o: usize| this.extra[o]),
            (&mut ni, &mut nj, &mut nh, &mut ns, &mut nx),
        );
        self.i = ni;
        self.j = nj;
        self.hist = nh;
        self.extra = nx;
        self.state = ns;
        self.give_back(pairs);
        self.build_csr(nballs);
    }

    /// [`BallContacts::rebuild`] where no pair stores a cold record: the old pairs whose
    /// history is not the default, bit for bit (touching, sliding or bonded ones: the merge
    /// gives every other new pair the default anyway), are copied aside, chunks of the old
    /// list in parallel; then the new list is written into the old lists' memory (pages
    /// that are already the process's, rather than fresh ones, each of which costs a page
    /// fault), ranges of first balls in parallel, each at its place found by a first walk
    /// that counts its pairs.
    fn rebuild_in_place(&mut self, pairs: Vec<(u32, u32)>, nballs: usize) {
        let mut keys = std::mem::take(&mut self.carried_keys);
        let mut hist = std::mem::take(&mut self.carried_hist);
        {
            // Each chunk of the old list first moves its kept pairs to its front, then they
            // are copied aside at their places, the chunks in parallel both times.
            const CHUNK: usize = 16384;
            let counts: Vec<usize> = (self.i.par_chunks_mut(CHUNK))
                .zip(self.j.par_chunks_mut(CHUNK))
                .zip(self.hist.par_chunks_mut(CHUNK))
                .map(|((ci, cj), ch)| {
                    let mut w = 0;
                    for k in 0..ci.len() {
                        if !ch[k].is_untouched() {
                            (ci[w], cj[w], ch[w]) = (ci[k], cj[k], ch[k]);
                            w += 1;
                        }
                    }
                    w
                })
                .collect();
            let total: usize = counts.iter().sum();
            keys.clear();
            hist.clear();
            keys.reserve_exact(total);
            hist.reserve_exact(total);
            let parts = (
                cut(
                    &mut keys.spare_capacity_mut()[..total],
                    counts.iter().copied(),
                ),
                cut(
                    &mut hist.spare_capacity_mut()[..total],
                    counts.iter().copied(),
                ),
            );
            let old = &*self;
            parts.into_par_iter().enumerate().for_each(|(c, (pk, ph))| {
                for w in 0..pk.len() {
                    let k = c * CHUNK + w;
                    pk[w].write(pair_key(old.i[k], old.j[k]));
                    ph[w].write(old.hist[k]);
                }
            });
            // SAFETY: the parts cover 0..total (the counts sum to it), and each wrote all
            // its entries.
            unsafe {
                keys.set_len(total);
                hist.set_len(total);
            }
        }
        let nr = nballs.div_ceil(MERGE_RANGE).max(1);
        let cuts = merge_cuts(
            &pairs,
            nr,
            |a| keys.partition_point(|&k| k < pair_key(a, 0)),
            keys.len(),
        );
        let range = |r: usize| {
            let ((n0, o0), (n1, o1)) = (cuts[r], cuts[r + 1]);
            (&pairs[n0..n1], o0..o1)
        };
        let (keys_ref, hist_ref) = (&keys, &hist);
        let lens: Vec<usize> = (0..nr)
            .into_par_iter()
            .map(|r| {
                let (new, old) = range(r);
                let mut len = 0;
                let bonded = |o: usize| hist_ref[o].is_bonded();
                merge_walk_by(new, old, |o| keys_ref[o], bonded, |_, _, _| len += 1);
                len
            })
            .collect();
        // The lists' memory, emptied: every entry of the new list is written once into it.
        let mut state = std::mem::take(&mut self.state);
        for v in [&mut self.i, &mut self.j] {
            v.clear();
        }
        self.hist.clear();
        state.clear();
        write_merge(
            &lens,
            range,
            |o| keys_ref[o],
            |o| hist_ref[o],
            None::<fn(usize) -> ContactExtra<D>>,
            (
                &mut self.i,
                &mut self.j,
                &mut self.hist,
                &mut state,
                &mut Vec::new(),
            ),
        );
        self.state = state;
        emptied(&mut keys);
        emptied(&mut hist);
        self.carried_keys = keys;
        self.carried_hist = hist;
        self.give_back(pairs);
        self.build_csr(nballs);
    }

    /// The candidates' memory, spent by the merge, back to the working memory.
    fn give_back(&mut self, mut pairs: Vec<(u32, u32)>) {
        emptied(&mut pairs);
        self.room.pairs = pairs;
    }

    /// Drop the rebuilds' working memory: the room and the carried pairs' copies.
    pub(crate) fn free_room(&mut self) {
        self.room = Room::default();
        self.carried_keys = Vec::new();
        self.carried_hist = Vec::new();
    }

    /// Free the slots, their index and the pair states, which a rebuild makes from scratch:
    /// called before the pair search too, so that neither the search nor the merge (where
    /// the memory peak of a rebuild is) holds them. Only a rebuild may follow.
    ///
    /// An array no larger than [`KEEP_BYTES`] keeps its memory for the next: the allocator
    /// serves such blocks from its heap, and one freed there is given back and faulted in
    /// afresh by the next rebuild (flow20k: about 540 page faults per rebuild, most of the
    /// slot index's time). Larger ones, which hold the memory peak up, are freed.
    pub(crate) fn free_derived(&mut self) {
        emptied(&mut self.out);
        emptied(&mut self.xslot);
        emptied(&mut self.state);
    }

    /// Walk new candidate pairs and the old pairs `old` (both sorted, covering the same range
    /// of first balls) in merged order, calling `emit(i, j, from)` for each pair of the new
    /// list: every candidate, with `from` the old pair whose history and cold record it
    /// carries (None: a fresh one), and each old bonded pair that is no longer a candidate.
    fn merge_walk(
        &self,
        pairs: &[(u32, u32)],
        old: std::ops::Range<usize>,
        emit: impl FnMut(u32, u32, Option<usize>),
    ) {
        let key = |o: usize| pair_key(self.i[o], self.j[o]);
        merge_walk_by(pairs, old, key, |o| self.hist[o].is_bonded(), emit);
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

    /// The pair index of the ball lists (`start`) and the slots of the pairs that reach into
    /// a later force block (`xslot`, `xstart`, `out`). Chunks of pairs run in parallel: the
    /// list is sorted by first ball, so the balls whose first pair lies in a chunk are that
    /// chunk's to write, and each chunk lists its cross-block pairs; only those (about a
    /// fifth of the pairs in a packing) are then counted and numbered in pair order.
    fn build_csr(&mut self, nballs: usize) {
        let np = self.i.len();
        let fb = force_block(nballs);
        const CHUNK: usize = 16384;
        let ci = &self.i;
        let cj = &self.j;
        assert_eq!(cj.len(), np);
        // Chunk c writes start[b] for the balls b in (i[k0 − 1], i[k1 − 1]]: the first pair
        // of each lies in the chunk.
        let first_ball = |k: usize| if k == 0 { 0 } else { ci[k - 1] as usize + 1 };
        let bounds: Vec<(usize, usize)> = (0..np.div_ceil(CHUNK))
            .map(|c| (c * CHUNK, ((c + 1) * CHUNK).min(np)))
            .collect();
        let mut istart = reused(&mut self.start, nballs + 1, 0);
        let last = first_ball(np);
        let mut parts = Vec::with_capacity(bounds.len());
        let mut rest = &mut istart[..last];
        for &(k0, k1) in &bounds {
            let (part, tail) =
                std::mem::take(&mut rest).split_at_mut(first_ball(k1) - first_ball(k0));
            parts.push((k0, k1, part));
            rest = tail;
        }
        let mut cross = std::mem::take(&mut self.room.cross);
        cross.resize_with(parts.len(), Vec::new);
        parts
            .into_par_iter()
            .zip(cross.par_iter_mut())
            .for_each(|((k0, k1, part), cross)| {
                let base = first_ball(k0);
                let mut b = base;
                cross.clear();
                let mut end = 0u32;
                for k in k0..k1 {
                    let (i, j) = (ci[k], cj[k]);
                    while b <= i as usize {
                        part[b - base] = k as u32;
                        b += 1;
                    }
                    // Pair (i, j), i < j, reaches into a later block when j lies past the end
                    // of i's block (found without a division per pair: the list is sorted).
                    if i >= end {
                        end = ((i as usize / fb + 1) * fb).min(u32::MAX as usize) as u32;
                    }
                    if j >= end {
                        cross.push((k as u32, j));
                    }
                }
            });
        istart[last..].fill(np as u32);
        let mut xstart = reused(&mut self.xstart, nballs + 1, 0);
        for &(_, j) in cross.iter().flatten() {
            xstart[j as usize + 1] += 1;
        }
        for b in 0..nballs {
            xstart[b + 1] += xstart[b];
        }
        let mut fill = std::mem::take(&mut self.room.fill);
        fill.clone_from(&xstart);
        let mut xslot = reused(&mut self.xslot, np, u32::MAX);
        for &(k, j) in cross.iter().flatten() {
            xslot[k as usize] = fill[j as usize];
            fill[j as usize] += 1;
        }
        self.room.fill = fill;
        emptied(&mut self.room.fill);
        emptied_all(&mut cross);
        self.room.cross = cross;
        self.out = reused(&mut self.out, xstart[nballs] as usize, PairForce::default());
        self.xslot = xslot;
        self.start = istart;
        self.xstart = xstart;
    }

    /// Renumber balls after a permutation or deletion: `map[old] = Some(new)`. Pairs that lose
    /// a ball are dropped. The list is re-sorted and the CSR rebuilt.
    pub fn remap(&mut self, map: &[Option<u32>], nballs: usize) {
        self.renumber(map, false);
        self.build_csr(nballs);
    }

    /// [`BallContacts::remap`] for a rebuild that follows at once ([`BallContacts::rebuild`]):
    /// only the pairs with a history are kept where no pair stores a cold record (the
    /// rebuild finds the others again, with the default history they hold), and the slot
    /// index is left to the rebuild. A world renumbering its balls by cell every few
    /// rebuilds thus sorts a seventh of the list rather than all of it.
    pub(crate) fn remap_for_rebuild(&mut self, map: &[Option<u32>]) {
        self.renumber(map, self.extra.is_empty());
    }

    /// The pairs renumbered by `map` and sorted, those that lose a ball dropped (and, with
    /// `only_history`, those whose history is the default); the slot index is not built.
    fn renumber(&mut self, map: &[Option<u32>], only_history: bool) {
        let mut keys: Vec<(u64, u32)> = (0..self.i.len())
            .filter(|&k| !(only_history && self.hist[k].is_untouched()))
            .filter_map(|k| {
                let (a, b) = (map[self.i[k] as usize]?, map[self.j[k] as usize]?);
                Some((pair_key(a.min(b), a.max(b)), k as u32))
            })
            .collect();
        keys.par_sort_unstable();
        self.i = keys.iter().map(|x| (x.0 >> 32) as u32).collect();
        self.j = keys.iter().map(|x| x.0 as u32).collect();
        self.hist = keys.iter().map(|x| self.hist[x.1 as usize]).collect();
        if !self.extra.is_empty() {
            self.extra = keys.iter().map(|x| self.extra[x.1 as usize]).collect();
        }
        self.state = self
            .hist
            .iter()
            .map(|h| if h.is_fresh() { 0 } else { STATE_HIST })
            .collect();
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
    #[allow(clippy::needless_range_loop)] // the index addresses several arrays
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

    /// The two lists equal, or a failure that names the first difference.
    fn same_pairs(got: &[(u32, u32)], want: &[(u32, u32)], what: &str) {
        if let Some(k) = (0..got.len().max(want.len())).find(|&k| got.get(k) != want.get(k)) {
            panic!(
                "{what}: {} pairs against {}; first difference at {k}: {:?} against {:?}",
                got.len(),
                want.len(),
                got.get(k),
                want.get(k)
            );
        }
    }

    /// Every pair within reach, once, sorted, as a brute-force search finds them: 3D and 2D,
    /// polydisperse, balls in random order (not the grid's), on the dense cell table (its
    /// half stencil, both candidate tests, also one cell wide) and on the keyed grid of a
    /// sparse box (two far clusters).
    #[test]
    fn pairs_match_brute_force() {
        use crate::math::D2;
        use glam::DVec2;
        fn brute(p: &[[f64; 3]], rad: &[f64], skin: f64, dim: usize) -> Vec<(u32, u32)> {
            let mut want = vec![];
            for i in 0..p.len() {
                for j in i + 1..p.len() {
                    let r = rad[i] + rad[j] + skin;
                    let d: f64 = (0..dim).map(|k| (p[j][k] - p[i][k]).powi(2)).sum();
                    if d < r * r {
                        want.push((i as u32, j as u32));
                    }
                }
            }
            want
        }
        let mut g = crate::forces::testkit::Rng(12345);
        let mut rnd = || g.next();
        // One working memory for every search below: what one search leaves there (larger
        // or smaller than the next needs) changes nothing of the next.
        let mut room = Room::default();
        // Balls in a box; two far clusters; a box one cell wide in x (every row of the table
        // one cell, so that a run's end is the next run's start).
        for (far, wide) in [(false, 0.6), (true, 0.6), (false, 0.05)] {
            let n = 1500;
            let mut p: Vec<[f64; 3]> = (0..n)
                .map(|_| [wide * rnd(), 0.6 * rnd(), 0.3 * rnd()])
                .collect();
            if far {
                for q in p.iter_mut().skip(n / 2) {
                    q[0] += 1000.0;
                    q[1] -= 500.0;
                }
            }
            let rad: Vec<f64> = (0..n).map(|_| 0.01 + 0.03 * rnd()).collect();
            let skin = 0.01;
            for dim in [3, 2] {
                let p3: Vec<[f64; 3]> = p
                    .iter()
                    .map(|q| if dim == 3 { *q } else { [q[0], q[1], 0.0] })
                    .collect();
                let grid = BallGrid::build(&p3, 2.0 * 0.04 + skin, dim);
                assert_eq!(
                    grid.is_dense(),
                    !far,
                    "the layout this case is meant to test"
                );
                let got = if dim == 3 {
                    let pos: Vec<DVec3> = p3.iter().map(|q| DVec3::from_array(*q)).collect();
                    find_pairs_in::<D3>(&mut room, &pos, &rad, skin)
                } else {
                    let pos: Vec<DVec2> = p3.iter().map(|q| DVec2::new(q[0], q[1])).collect();
                    find_pairs::<D2>(&pos, &rad, skin)
                };
                let want = brute(&p3, &rad, skin, dim);
                assert!(want.len() > 2 * n, "{} pairs: too few to test", want.len());
                same_pairs(
                    &got,
                    &want,
                    &format!("dim {dim}, far clusters {far}, width {wide}"),
                );
                if !far {
                    // Both candidate tests of the dense table, whichever `find_pairs` took.
                    let cow = || Cow::Borrowed(&p3[..]);
                    for four in [false, four_lanes()] {
                        let r = &mut room;
                        let got = if dim == 3 {
                            half_stencil_pairs::<3>(r, &grid, cow(), &rad, skin, four)
                        } else {
                            half_stencil_pairs::<2>(r, &grid, cow(), &rad, skin, four)
                        };
                        same_pairs(
                            &got,
                            &want,
                            &format!("dim {dim}, width {wide}, four lanes {four}"),
                        );
                    }
                    if wide < 0.1 && dim == 3 {
                        // Crowded: more pairs per ball than a chunk's part of the found
                        // block holds, so chunks spill into vectors of their own (and
                        // still find every pair, as above).
                        let mut fresh = Room::default();
                        let _ = half_stencil_pairs::<3>(&mut fresh, &grid, cow(), &rad, skin, true);
                        let spilled = fresh.spilled.iter().any(|v| v.capacity() > 0);
                        assert!(spilled, "no chunk spilled");
                    }
                }
            }
        }
    }

    /// The sort of the candidates by first ball: over several ranges of first balls (the
    /// last one short), parts in any order, with pairs of one range in many parts and parts
    /// spanning ranges, gives the pairs sorted by (i, j), as a plain sort does; into memory
    /// too small or larger than it needs alike.
    #[test]
    fn candidates_sort_by_first_ball_over_many_ranges() {
        let mut g = crate::forces::testkit::Rng(777);
        let n = 2 * SORT_BALLS + 1234;
        let mut pairs: Vec<(u32, u32)> = Vec::new();
        for i in 0..n as u32 - 1 {
            // Zero to nine partners after i, some far (in a later range), none twice.
            let mut js: Vec<u32> = (0..(10.0 * g.next()) as u32)
                .map(|_| i + 1 + ((n as u32 - i - 1) as f64 * g.next() * g.next()) as u32)
                .map(|j| j.min(n as u32 - 1))
                .collect();
            js.sort_unstable();
            js.dedup();
            pairs.extend(js.into_iter().map(|j| (i, j)));
        }
        let mut want = pairs.clone();
        want.sort_unstable();
        // Shuffled, then cut into parts of uneven lengths (some empty).
        for k in (1..pairs.len()).rev() {
            pairs.swap(k, (g.next() * (k + 1) as f64) as usize % (k + 1));
        }
        let mut parts: Vec<&[(u32, u32)]> = Vec::new();
        let mut rest = &pairs[..];
        while !rest.is_empty() {
            let len = ((3000.0 * g.next()) as usize).min(rest.len());
            let (part, tail) = rest.split_at(len);
            parts.push(part);
            rest = tail;
        }
        assert!(
            want.len() > 4 * n / 2 && parts.len() > 8,
            "a case worth testing"
        );
        for room in [Vec::new(), vec![(0, 0); 3 * want.len()]] {
            let mut room = room;
            let got = sort_by_first_ball(&mut room, &parts, n);
            assert!(got == want, "sorted as by (i, j)");
        }
    }

    /// Force blocks depend on the number of balls alone: equal ones below 16 × 1024 balls,
    /// none under `MIN_FORCE_BLOCK` balls but in a single block, n/16 above.
    #[test]
    fn force_blocks_are_equal_below_sixteen_thousand_balls() {
        let blocks = |n: usize| n.div_ceil(force_block(n));
        assert_eq!((force_block(1), blocks(1)), (1, 1));
        assert_eq!((force_block(300), blocks(300)), (300, 1));
        assert_eq!((force_block(600), blocks(600)), (200, 3));
        assert_eq!((force_block(860), blocks(860)), (215, 4));
        assert_eq!((force_block(2341), blocks(2341)), (586, 4));
        assert_eq!((force_block(5000), blocks(5000)), (625, 8));
        assert_eq!(blocks(16 * 1024 - 1), 16);
        assert_eq!(force_block(20628), 1289);
        assert_eq!(force_block(1 << 20), 8192);
        for n in 1..20_000 {
            let (b, k) = (force_block(n), blocks(n));
            assert!(
                b >= 1 && (k == 1 || b >= MIN_FORCE_BLOCK),
                "n {n}: block {b}"
            );
            // Equal blocks: the last one is short by less than one ball per block.
            assert!(n >= 16 * 1024 || b * k - n < k, "n {n}: {k} blocks of {b}");
        }
    }

    /// The slots of the pairs that reach into a later force block: exactly those pairs, each
    /// ball's in pair order, numbered from its `xstart`.
    #[test]
    #[allow(clippy::needless_range_loop)] // the index addresses several arrays
    fn cross_block_slots_follow_the_blocks() {
        let n = 5000u32;
        let fb = force_block(n as usize) as u32;
        let mut s = 7u64;
        let mut rnd = move || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 33) as u32
        };
        let mut pairs: Vec<(u32, u32)> = (0..30_000)
            .map(|_| {
                let i = rnd() % (n - 1);
                (i, (i + 1 + rnd() % 1500).min(n - 1))
            })
            .collect();
        pairs.sort_unstable();
        pairs.dedup();
        let mut c = BallContacts::<D3>::default();
        c.rebuild(pairs.clone(), n as usize);
        let mut next = c.xstart.clone();
        let mut crossing = 0;
        for (k, &(i, j)) in pairs.iter().enumerate() {
            if i / fb != j / fb {
                assert_eq!(c.xslot[k], next[j as usize], "pair {k}: ({i}, {j})");
                next[j as usize] += 1;
                crossing += 1;
            } else {
                assert_eq!(
                    c.xslot[k],
                    u32::MAX,
                    "pair {k}: ({i}, {j}) is inside a block"
                );
            }
        }
        for b in 0..n as usize {
            assert_eq!(next[b], c.xstart[b + 1], "ball {b}'s slots all used");
            assert_eq!(
                c.start[b + 1] - c.start[b],
                pairs.iter().filter(|p| p.0 == b as u32).count() as u32
            );
        }
        assert!(crossing > 1000 && crossing < pairs.len() - 1000);
        assert_eq!(c.cross_block_pairs(), crossing);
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

    /// The parallel index of the lists equals a plain serial count: random sorted lists
    /// over several chunks and force blocks, with balls that have no pairs at the start, in
    /// the middle and at the end, and an empty list.
    #[test]
    fn ball_index_and_slots_match_a_serial_count() {
        let mut s = 5u64;
        let mut rnd = move || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            s >> 33
        };
        for (n, count) in [
            (50_000u32, 120_000usize),
            (3000, 9000),
            (10, 0),
            (40_000, 5),
        ] {
            let mut v: Vec<(u32, u32)> = (0..count)
                .map(|_| {
                    let i = 7 + (rnd() % (n as u64 - 20)) as u32;
                    (i, (i + 1 + (rnd() % 3000) as u32).min(n - 5))
                })
                .filter(|p| p.0 < p.1 && !(20_000..20_100).contains(&p.0))
                .collect();
            v.sort_unstable();
            v.dedup();
            let mut c = BallContacts::<D3> {
                i: v.iter().map(|p| p.0).collect(),
                j: v.iter().map(|p| p.1).collect(),
                ..Default::default()
            };
            c.build_csr(n as usize);
            let nb = n as usize;
            let fb = force_block(nb);
            let mut start = vec![0u32; nb + 1];
            let mut xstart = vec![0u32; nb + 1];
            for &(i, j) in &v {
                start[i as usize + 1] += 1;
                xstart[j as usize + 1] += (j as usize / fb > i as usize / fb) as u32;
            }
            for b in 0..nb {
                start[b + 1] += start[b];
                xstart[b + 1] += xstart[b];
            }
            let mut fill = xstart.clone();
            let xslot: Vec<u32> = v
                .iter()
                .map(|&(i, j)| {
                    if j as usize / fb > i as usize / fb {
                        fill[j as usize] += 1;
                        fill[j as usize] - 1
                    } else {
                        u32::MAX
                    }
                })
                .collect();
            assert_eq!(c.start, start, "{n} balls, {} pairs", v.len());
            assert_eq!(c.xstart, xstart);
            assert_eq!(c.xslot, xslot);
            assert_eq!(c.out.len(), xstart[nb] as usize);
        }
    }

    /// About `count` distinct pairs (i, j), i < j < n, with j at most 40 after i, sorted.
    fn random_pairs(s: &mut u64, n: u32, count: usize) -> Vec<(u32, u32)> {
        let mut rnd = || {
            *s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            *s >> 33
        };
        let mut v: Vec<(u32, u32)> = (0..count)
            .map(|_| {
                let i = (rnd() % (n as u64 - 1)) as u32;
                (i, (i + 1 + (rnd() % 40) as u32).min(n - 1))
            })
            .collect();
        v.sort_unstable();
        v.dedup();
        v
    }

    /// Renumbering for a rebuild (a world sorting its balls by cell) keeps only the pairs with
    /// a history, and the rebuild after it gives the list, histories, states and slots that
    /// the full renumbering and the same rebuild give.
    #[test]
    fn renumbering_for_a_rebuild_gives_the_full_renumberings_list() {
        use crate::contact::law::{ACTIVE, BONDED};
        let n = 20_000u32;
        let mut s = 43u64;
        let old = random_pairs(&mut s, n, 60_000);
        // Renumber by a fixed shuffle (an odd multiplier modulo n is a permutation), ball 7
        // deleted.
        let map: Vec<Option<u32>> = (0..n)
            .map(|b| (b != 7).then_some(((b as u64 * 7919) % n as u64) as u32))
            .collect();
        let mut base = BallContacts::<D3>::default();
        base.rebuild(old.clone(), n as usize);
        for k in 0..base.len() {
            if k % 3 == 0 || k % 11 == 0 {
                base.hist[k] = ContactHistory {
                    fs: DVec3::new(k as f64, -1.0, 0.5),
                    flags: ACTIVE | if k % 11 == 0 { BONDED } else { 0 },
                };
            }
        }
        // The candidates after the renumbering: the old pairs renumbered, less a few.
        let mut new: Vec<(u32, u32)> = (0..base.len())
            .filter(|&k| k % 5 != 0)
            .filter_map(|k| {
                let (a, b) = (map[base.i[k] as usize]?, map[base.j[k] as usize]?);
                Some((a.min(b), a.max(b)))
            })
            .collect();
        new.sort_unstable();
        let (mut full, mut part) = (base.clone(), base);
        full.remap(&map, n as usize);
        part.remap_for_rebuild(&map);
        assert!(
            part.len() < full.len() / 2,
            "only the pairs with a history are sorted"
        );
        full.rebuild(new.clone(), n as usize);
        part.rebuild(new, n as usize);
        let rows = |c: &BallContacts<D3>| -> Vec<_> {
            (0..c.len())
                .map(|k| {
                    let h = c.hist[k];
                    (
                        c.i[k],
                        c.j[k],
                        h.fs.to_array().map(f64::to_bits),
                        h.flags,
                        c.state[k],
                    )
                })
                .collect()
        };
        assert_eq!(rows(&part), rows(&full));
        assert!(part.hist.iter().filter(|h| h.is_bonded()).count() > 500);
        assert_eq!(part.start, full.start);
        assert_eq!((&part.xstart, &part.xslot), (&full.xstart, &full.xslot));
    }

    /// A rebuild merges into the old lists' memory, by ranges in parallel, whether every old
    /// pair with a history is a candidate again or bonded (the usual case) or a touching one
    /// is no longer a candidate, which it drops: the same list, histories and pair states
    /// either way, and the old lists' own memory is kept. (20 000 balls: twenty ranges,
    /// each with bonded old pairs that are no candidates.)
    #[test]
    fn rebuild_into_the_old_lists_drops_a_stray_touching_pair() {
        use crate::contact::law::{ACTIVE, BONDED};
        let n = 20_000u32;
        let mut s = 41u64;
        let (old, new) = (
            random_pairs(&mut s, n, 60_000),
            random_pairs(&mut s, n, 60_000),
        );
        let newset: std::collections::HashSet<_> = new.iter().copied().collect();
        let make = |usual: bool| {
            let mut c = BallContacts::<D3>::default();
            c.rebuild(old.clone(), n as usize);
            let outside = (0..c.len())
                .find(|&k| k % 11 != 0 && !newset.contains(&(c.i[k], c.j[k])))
                .expect("an old pair that is not a candidate");
            for k in 0..c.len() {
                let p = (c.i[k], c.j[k]);
                // Touching pairs are candidates again; bonded ones may be anything. Without
                // `usual`, one touching pair is not a candidate.
                let touching = newset.contains(&p) && k % 3 != 0;
                let bonded = k % 11 == 0;
                let stray = !usual && k == outside;
                if touching || bonded || stray {
                    c.hist[k] = ContactHistory {
                        fs: DVec3::new(k as f64, -1.0, 0.5),
                        flags: ACTIVE | if bonded { BONDED } else { 0 },
                    };
                }
            }
            let kept_old = old.len();
            c.rebuild(new.clone(), n as usize);
            (c, kept_old)
        };
        let (a, cap) = make(true);
        assert!(a.hist.capacity() >= cap, "the old lists' memory is reused");
        let (b, cap) = make(false);
        assert!(b.hist.capacity() >= cap, "the old lists' memory is reused");
        // b's stray old pair is dropped by the merge, so both lists agree.
        let key = |c: &BallContacts<D3>, k: usize| (c.i[k], c.j[k]);
        let row = |c: &BallContacts<D3>, k: usize| {
            let h = c.hist[k];
            (
                key(c, k),
                h.fs.to_array().map(f64::to_bits),
                h.flags,
                c.state[k],
            )
        };
        let bl: Vec<_> = (0..b.len()).map(|k| row(&b, k)).collect();
        let al: Vec<_> = (0..a.len()).map(|k| row(&a, k)).collect();
        assert_eq!(al, bl);
        assert!(a.hist.iter().filter(|h| h.is_bonded()).count() > 500);
        assert!(al.windows(2).all(|w| w[0].0 < w[1].0));
        assert!(al.iter().all(|r| (r.3 == STATE_HIST) == (r.2 != 0)));
        assert_eq!(a.start, b.start);
        assert_eq!((&a.xstart, &a.xslot), (&b.xstart, &b.xslot));
    }

    #[test]
    fn rebuild_merge_keeps_history_and_bonded_pairs() {
        use crate::contact::law::{ACTIVE, BONDED};
        use std::collections::HashMap;
        let n = 20_000u32;
        let mut s = 99u64;
        let old = random_pairs(&mut s, n, 60_000);
        let new = random_pairs(&mut s, n, 60_000);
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
