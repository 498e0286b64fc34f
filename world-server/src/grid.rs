//! A uniform grid over the arena that turns the world's neighbour searches (camera, IR,
//! collisions, placement) into local queries.
//!
//! [`Grid`] is a compressed cell list: every entry sits in one contiguous array, sorted by
//! cell in row-major order (a counting sort), so the cells of one grid row that a query box
//! covers are one slice of memory. It is rebuilt from scratch when its items changed, in
//! O(items + cells) with no allocation once sized; within a cell, entries keep item order.
//!
//! Queries return a superset of what a predicate accepts: the caller passes a box that
//! contains every point its exact test can accept, and runs that same exact test on each
//! entry. Cell indices come from a monotone map (subtract, multiply, floor, clamp), so an
//! entry whose position lies in the box is always in one of the cells the box covers, even
//! when the position is outside the grid. Which entries a query visits, and in what order,
//! therefore never changes a result whose outcome does not depend on visiting order.

use crate::geometry::Vec2;
use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

/// Largest cell count per item kept for a sparse arena, so the grid's memory and rebuild
/// time stay proportional to what is in it.
const CELLS_PER_ITEM: usize = 4;
/// Cells a grid may always have, however few items it holds.
const MIN_CELL_BUDGET: usize = 1024;

/// An axis-aligned box, metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aabb {
    /// Lower-left corner.
    pub lo: Vec2,
    /// Upper-right corner.
    pub hi: Vec2,
}

impl Aabb {
    /// The square of half-width `half` around `c`.
    pub fn around(c: &Vec2, half: f64) -> Aabb {
        Aabb {
            lo: Vec2::new(c.x - half, c.y - half),
            hi: Vec2::new(c.x + half, c.y + half),
        }
    }

    /// The smallest box holding both.
    pub fn union(&self, o: &Aabb) -> Aabb {
        Aabb {
            lo: Vec2::new(self.lo.x.min(o.lo.x), self.lo.y.min(o.lo.y)),
            hi: Vec2::new(self.hi.x.max(o.hi.x), self.hi.y.max(o.hi.y)),
        }
    }

    /// This box grown by `m` on every side.
    pub fn grown(&self, m: f64) -> Aabb {
        Aabb {
            lo: Vec2::new(self.lo.x - m, self.lo.y - m),
            hi: Vec2::new(self.hi.x + m, self.hi.y + m),
        }
    }

    /// Whether `p` lies in the box (borders included).
    pub fn contains(&self, p: &Vec2) -> bool {
        p.x >= self.lo.x && p.x <= self.hi.x && p.y >= self.lo.y && p.y <= self.hi.y
    }

    /// The bounding box of the circular sector with apex `apex`, radius `radius`, centred on
    /// the unit direction `dir` and spanning `±half` around it, given as `(cos, sin)` of the
    /// half angle (which must lie in [0, π/2]). No trigonometry: the edges are `dir` rotated.
    pub fn of_sector(apex: &Vec2, dir: &Vec2, half: (f64, f64), radius: f64) -> Aabb {
        let (c, s) = half;
        let right = Vec2::new(dir.x * c + dir.y * s, dir.y * c - dir.x * s);
        let left = Vec2::new(dir.x * c - dir.y * s, dir.y * c + dir.x * s);
        let (a, b) = (apex + right * radius, apex + left * radius);
        let mut lo = Vec2::new(apex.x.min(a.x).min(b.x), apex.y.min(a.y).min(b.y));
        let mut hi = Vec2::new(apex.x.max(a.x).max(b.x), apex.y.max(a.y).max(b.y));
        // The arc also reaches an axis extreme when that axis direction lies within the
        // sector, i.e. is within the half angle of `dir`.
        if dir.x >= c {
            hi.x = apex.x + radius;
        }
        if dir.y >= c {
            hi.y = apex.y + radius;
        }
        if -dir.x >= c {
            lo.x = apex.x - radius;
        }
        if -dir.y >= c {
            lo.y = apex.y - radius;
        }
        Aabb { lo, hi }
    }
}

/// Something kept in a grid: a position and the data queries read.
pub trait Entry: Copy {
    /// Where it is (the position the grid files it under).
    fn pos(&self) -> Vec2;
}

/// A uniform grid of square cells over the square `[-extent, extent]²`.
#[derive(Debug, Clone)]
pub struct Grid<E> {
    origin: f64,
    inv_cell: f64,
    cell: f64,
    dim: usize,
    /// `starts[c]..starts[c + 1]` are the entries of cell `c` (row-major: `c = y·dim + x`).
    starts: Vec<u32>,
    entries: Vec<E>,
    /// Scratch for rebuilds: the cell of each item.
    cell_of: Vec<u32>,
}

/// Origin, cell edge and cells per side of a grid over `[-extent, extent]²` with cells of at
/// least `cell` metres for about `items` items: a sparse arena gets coarser cells, so the
/// cell count stays below `max(CELLS_PER_ITEM × items, MIN_CELL_BUDGET)`.
fn layout(extent: f64, cell: f64, items: usize) -> (f64, f64, usize) {
    let extent = if extent.is_finite() && extent > 0.0 {
        extent
    } else {
        1.0
    };
    let budget = (CELLS_PER_ITEM * items).max(MIN_CELL_BUDGET);
    let side_max = (budget as f64).sqrt().floor().max(1.0);
    let cell = cell.max(2.0 * extent / side_max);
    let dim = ((2.0 * extent / cell).ceil().max(1.0) as usize).min(side_max as usize);
    (-extent, cell, dim)
}

/// The cell column (or row) of coordinate `v`: ⌊(v − origin) / cell⌋ clamped to
/// `0..dim`. Monotone in `v` (each step rounds monotonically; truncating a non-negative
/// value is its floor, and every negative value clamps to 0 either way); NaN reads as 0.
#[inline]
fn axis(v: f64, origin: f64, inv_cell: f64, dim: usize) -> usize {
    (((v - origin) * inv_cell).max(0.0) as usize).min(dim - 1)
}

impl<E: Entry> Grid<E> {
    /// A grid over `[-extent, extent]²` with cells of at least `cell` metres, sized for about
    /// `items` entries (see [`layout`]).
    pub fn new(extent: f64, cell: f64, items: usize) -> Grid<E> {
        let (origin, cell, dim) = layout(extent, cell, items);
        Grid {
            origin,
            inv_cell: 1.0 / cell,
            cell,
            dim,
            starts: vec![0; dim * dim + 1],
            entries: Vec::with_capacity(items),
            cell_of: Vec::with_capacity(items),
        }
    }

    /// Cell edge, metres.
    pub fn cell_size(&self) -> f64 {
        self.cell
    }

    /// Cells per side.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Every entry, in cell order.
    pub fn entries(&self) -> &[E] {
        &self.entries
    }

    /// Column or row index of a coordinate: monotone in `v`, clamped to the grid.
    #[inline]
    fn axis(&self, v: f64) -> usize {
        axis(v, self.origin, self.inv_cell, self.dim)
    }

    #[inline]
    fn cell_index(&self, p: &Vec2) -> usize {
        self.axis(p.y) * self.dim + self.axis(p.x)
    }

    /// Refiles every entry `make(i)` for `i` in `0..n` (`make` is called twice per item and
    /// must give the same entry both times). Allocates only when `n` outgrows every earlier
    /// rebuild.
    pub fn rebuild(&mut self, n: usize, mut make: impl FnMut(usize) -> E) {
        assert!(
            n < u32::MAX as usize,
            "a grid holds fewer than 2^32 entries"
        );
        self.starts.fill(0);
        self.cell_of.clear();
        for i in 0..n {
            let c = self.cell_index(&make(i).pos());
            self.cell_of.push(c as u32);
            self.starts[c] += 1;
        }
        // Inclusive prefix sums: starts[c] = end of cell c.
        let mut acc = 0u32;
        for s in self.starts.iter_mut() {
            acc += *s;
            *s = acc;
        }
        if n == 0 {
            self.entries.clear();
            return;
        }
        self.entries.resize(n, make(0));
        self.entries.truncate(n);
        // Walk back to front: each item takes the last free place of its cell, so a cell keeps
        // item order and starts[c] ends at the cell's first place.
        for i in (0..n).rev() {
            let c = self.cell_of[i] as usize;
            self.starts[c] -= 1;
            self.entries[self.starts[c] as usize] = make(i);
        }
    }

    /// Calls `f` on every entry filed in a cell that `b` overlaps: a superset of the entries
    /// whose position lies in `b`. Cells are visited row by row; each row's covered cells
    /// are one contiguous slice.
    #[inline]
    pub fn for_each_in(&self, b: &Aabb, mut f: impl FnMut(&E)) {
        let (x0, x1) = (self.axis(b.lo.x), self.axis(b.hi.x));
        let (y0, y1) = (self.axis(b.lo.y), self.axis(b.hi.y));
        for y in y0..=y1 {
            let row = y * self.dim;
            let from = self.starts[row + x0] as usize;
            let to = self.starts[row + x1 + 1] as usize;
            for e in &self.entries[from..to] {
                f(e);
            }
        }
    }
}

/// An incremental grid for random placement: items are only added, each to the head of its
/// cell's list.
#[derive(Debug, Clone)]
pub struct PlacementGrid {
    grid_origin: f64,
    inv_cell: f64,
    dim: usize,
    head: Vec<u32>,
    next: Vec<u32>,
    pos: Vec<Vec2>,
}

const NIL: u32 = u32::MAX;

impl PlacementGrid {
    /// A grid over `[-extent, extent]²` with cells of about `cell` metres for `items` items.
    pub fn new(extent: f64, cell: f64, items: usize) -> PlacementGrid {
        let (origin, cell, dim) = layout(extent, cell, items);
        PlacementGrid {
            grid_origin: origin,
            inv_cell: 1.0 / cell,
            dim,
            head: vec![NIL; dim * dim],
            next: Vec::with_capacity(items),
            pos: Vec::with_capacity(items),
        }
    }

    fn axis(&self, v: f64) -> usize {
        axis(v, self.grid_origin, self.inv_cell, self.dim)
    }

    /// Adds a point.
    pub fn push(&mut self, p: Vec2) {
        let c = self.axis(p.y) * self.dim + self.axis(p.x);
        self.next.push(self.head[c]);
        self.head[c] = self.pos.len() as u32;
        self.pos.push(p);
    }

    /// Whether any point filed in a cell that `b` overlaps satisfies `f` (a superset of the
    /// points in `b`).
    pub fn any_in(&self, b: &Aabb, mut f: impl FnMut(&Vec2) -> bool) -> bool {
        for y in self.axis(b.lo.y)..=self.axis(b.hi.y) {
            for x in self.axis(b.lo.x)..=self.axis(b.hi.x) {
                let mut k = self.head[y * self.dim + x];
                while k != NIL {
                    if f(&self.pos[k as usize]) {
                        return true;
                    }
                    k = self.next[k as usize];
                }
            }
        }
        false
    }
}

/// A bare point, for grids of positions only.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Point(pub Vec2);

impl Entry for Point {
    fn pos(&self) -> Vec2 {
        self.0
    }
}

/// Puck id → slot, for grasps: a hash map used only for lookups (never iterated), sized
/// once for the puck count. Ids are unique among the pucks on the floor.
#[derive(Debug, Clone, Default)]
pub struct IdIndex {
    map: HashMap<u32, u32, BuildHasherDefault<IdHasher>>,
}

impl IdIndex {
    /// An index with room for `n` ids (twice that, so steady-state removes and inserts
    /// never grow it).
    pub fn with_capacity(n: usize) -> IdIndex {
        IdIndex {
            map: HashMap::with_capacity_and_hasher(2 * n, Default::default()),
        }
    }

    /// Files `id` at `slot`; false when `id` was filed already (the old slot is kept).
    pub fn insert(&mut self, id: u32, slot: usize) -> bool {
        match self.map.entry(id) {
            std::collections::hash_map::Entry::Occupied(_) => false,
            std::collections::hash_map::Entry::Vacant(v) => {
                v.insert(slot as u32);
                true
            }
        }
    }

    /// Forgets `id`.
    pub fn remove(&mut self, id: u32) {
        self.map.remove(&id);
    }

    /// The slot of `id`.
    #[inline]
    pub fn get(&self, id: u32) -> Option<usize> {
        self.map.get(&id).map(|&s| s as usize)
    }

    /// Forgets every id.
    pub fn clear(&mut self) {
        self.map.clear();
    }
}

/// A multiplicative hash for `u32` keys (Fibonacci hashing, folded): ids are small and
/// sequential, so no protection against chosen keys is needed.
#[derive(Debug, Clone, Copy, Default)]
pub struct IdHasher(u64);

impl Hasher for IdHasher {
    fn finish(&self) -> u64 {
        self.0
    }

    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.write_u64(self.0 ^ b as u64);
        }
    }

    fn write_u32(&mut self, v: u32) {
        self.write_u64(v as u64);
    }

    fn write_u64(&mut self, v: u64) {
        let m = (v ^ self.0) as u128 * 0x9E37_79B9_7F4A_7C15u128;
        self.0 = (m as u64) ^ ((m >> 64) as u64);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use std::f64::consts::PI;

    impl Entry for (u32, Point) {
        fn pos(&self) -> Vec2 {
            self.1 .0
        }
    }

    fn points(n: usize, extent: f64, seed: u64) -> Vec<Vec2> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        (0..n)
            .map(|_| {
                // Some points outside the grid, to exercise clamping.
                let e = 1.2 * extent;
                Vec2::new(rng.random_range(-e..e), rng.random_range(-e..e))
            })
            .collect()
    }

    #[test]
    fn a_box_query_finds_every_point_in_the_box_once() {
        let pts = points(2000, 20.0, 1);
        let mut g: Grid<(u32, Point)> = Grid::new(20.0, 2.5, pts.len());
        g.rebuild(pts.len(), |i| (i as u32, Point(pts[i])));
        assert_eq!(g.entries().len(), pts.len());
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        for _ in 0..500 {
            let c = Vec2::new(rng.random_range(-26.0..26.0), rng.random_range(-26.0..26.0));
            let b = Aabb::around(&c, rng.random_range(0.0..6.0));
            let mut seen = vec![0u32; pts.len()];
            g.for_each_in(&b, |(i, _)| seen[*i as usize] += 1);
            for (i, p) in pts.iter().enumerate() {
                assert!(seen[i] <= 1, "point {i} visited twice");
                if b.contains(p) {
                    assert_eq!(seen[i], 1, "point {i} at {p:?} missed by {b:?}");
                }
            }
        }
    }

    #[test]
    fn cells_keep_item_order_and_rebuilds_reuse_the_buffers() {
        let pts = points(500, 10.0, 3);
        let mut g: Grid<(u32, Point)> = Grid::new(10.0, 2.5, pts.len());
        g.rebuild(pts.len(), |i| (i as u32, Point(pts[i])));
        let cap = g.entries.capacity();
        g.rebuild(pts.len(), |i| (i as u32, Point(pts[pts.len() - 1 - i])));
        assert_eq!(g.entries.capacity(), cap);
        for c in 0..g.dim * g.dim {
            let cell = &g.entries[g.starts[c] as usize..g.starts[c + 1] as usize];
            assert!(
                cell.windows(2).all(|w| w[0].0 < w[1].0),
                "cell {c} out of order"
            );
            for (_, p) in cell {
                assert_eq!(g.cell_index(&p.0), c);
            }
        }
    }

    #[test]
    fn sparse_arenas_get_coarser_cells() {
        let g: Grid<Point> = Grid::new(1000.0, 2.5, 20);
        assert!(g.dim() * g.dim() <= MIN_CELL_BUDGET);
        assert!(g.cell_size() * g.dim() as f64 >= 2000.0 - 1e-9);
        let g: Grid<Point> = Grid::new(10.01, 2.5, 70);
        assert_eq!(g.dim(), 9);
        assert_eq!(g.cell_size(), 2.5);
    }

    #[test]
    fn sector_boxes_hold_the_sector() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        for _ in 0..2000 {
            let apex = Vec2::new(rng.random_range(-5.0..5.0), rng.random_range(-5.0..5.0));
            let heading = rng.random_range(-PI..PI);
            let half: f64 = rng.random_range(0.0..1.5);
            let dir = Vec2::new(heading.cos(), heading.sin());
            let b = Aabb::of_sector(&apex, &dir, (half.cos(), half.sin()), 5.0).grown(1e-9);
            for k in 0..=64 {
                let a = heading - half + 2.0 * half * k as f64 / 64.0;
                for r in [0.0, 2.5, 5.0] {
                    let p = Vec2::new(apex.x + r * a.cos(), apex.y + r * a.sin());
                    assert!(b.contains(&p), "{p:?} outside {b:?}");
                }
            }
        }
    }

    #[test]
    fn the_id_index_finds_what_was_filed() {
        let mut ix = IdIndex::with_capacity(100);
        for id in 0..100u32 {
            assert!(ix.insert(id * 7, id as usize));
        }
        assert!(!ix.insert(14, 99), "a second filing of an id is refused");
        assert_eq!(ix.get(14), Some(2));
        ix.remove(14);
        assert_eq!(ix.get(14), None);
        assert_eq!(ix.get(15), None);
        assert_eq!(ix.get(7 * 99), Some(99));
    }

    #[test]
    fn placement_grid_finds_near_points() {
        let pts = points(300, 10.0, 5);
        let mut g = PlacementGrid::new(10.0, 0.5, pts.len());
        for p in &pts {
            g.push(*p);
        }
        for q in points(300, 10.0, 6) {
            let near = |p: &Vec2| (p - q).norm() < 0.7;
            let want = pts.iter().any(near);
            assert_eq!(g.any_in(&Aabb::around(&q, 0.7), near), want);
        }
    }
}
