//! The extract system: reads what the renderer needs out of the World, in scene-file
//! order. It copies nothing per entity but the swept bounds: the rows are the World's own
//! archetype columns, borrowed while the frame's acceleration structures are built, and
//! the build copies each instance once, straight from those columns into BVH leaf order
//! ([`Rows::build`]).

use hecs::{Archetype, ArchetypeColumn, World};
use rayon::prelude::*;

use super::components::{MaterialId, Motion, Pose, Shape, SpawnOrder, Transform, WorldBounds};
use crate::accel::{Entries, Geometry, Instance, TopLevel};
use crate::math::Aabb;
use crate::motion::Placement;

/// The borrowed columns of every archetype that holds renderable entities (the
/// components of a row: spawn order, shape, transform, material and bounds, with motion
/// and pose where the archetype has them). The World stays locked while they live.
pub struct Columns<'w>(Vec<Borrowed<'w>>);

struct Borrowed<'w> {
    order: ArchetypeColumn<'w, SpawnOrder>,
    shape: ArchetypeColumn<'w, Shape>,
    transform: ArchetypeColumn<'w, Transform>,
    motion: Option<ArchetypeColumn<'w, Motion>>,
    pose: Option<ArchetypeColumn<'w, Pose>>,
    material: ArchetypeColumn<'w, MaterialId>,
    bounds: ArchetypeColumn<'w, WorldBounds>,
}

impl<'w> Columns<'w> {
    /// Borrows the columns of `world`'s non-empty renderable archetypes.
    pub fn borrow(world: &'w World) -> Columns<'w> {
        let of = |a: &'w Archetype| {
            Some(Borrowed {
                order: a.get::<&SpawnOrder>()?,
                shape: a.get::<&Shape>()?,
                transform: a.get::<&Transform>()?,
                motion: a.get::<&Motion>(),
                pose: a.get::<&Pose>(),
                material: a.get::<&MaterialId>()?,
                bounds: a.get::<&WorldBounds>()?,
            })
        };
        Columns(
            world
                .archetypes()
                .filter(|a| !a.is_empty())
                .filter_map(of)
                .collect(),
        )
    }
}

/// One archetype's rows, as slices.
#[derive(Clone, Copy, Debug)]
struct Chunk<'c> {
    order: &'c [SpawnOrder],
    shape: &'c [Shape],
    transform: &'c [Transform],
    motion: Option<&'c [Motion]>,
    pose: Option<&'c [Pose]>,
    material: &'c [MaterialId],
    bounds: &'c [WorldBounds],
}

impl Chunk<'_> {
    /// Row `r`'s placement over the shutter `[t0, t1]`: its pose where it has one (see
    /// `animate`), else what `animate` would have stored, from its transform and motion.
    #[inline]
    fn placement(&self, r: usize, t0: f32, t1: f32) -> Placement {
        match self.pose {
            Some(p) => p[r].0.clone(),
            None => Placement::of(&self.transform[r], self.motion.map(|m| &m[r]), t0, t1, None),
        }
    }

    /// Row `r` as an instance.
    fn instance(&self, r: usize, t0: f32, t1: f32) -> Instance {
        Instance {
            shape: self.shape[r].clone(),
            placement: self.placement(r, t0, t1),
            material: self.material[r].0,
            object: self.order[r].0 + 1,
        }
    }
}

/// Consecutive bounded entries that are consecutive rows of one chunk.
#[derive(Clone, Copy, Debug)]
struct Run {
    /// First entry.
    entry: u32,
    chunk: u32,
    /// First row.
    row: u32,
    len: u32,
}

/// Runs beyond this many also get a per-entry table (a World whose archetypes
/// alternate in scene order), so that finding an entry's row stays O(1).
const FEW_RUNS: usize = 32;

/// The renderable entities of a frame, in scene order: the bounded ones (with their
/// swept world bounds, copied) and the infinite planes.
#[derive(Clone, Debug, Default)]
pub struct Rows<'c> {
    chunks: Vec<Chunk<'c>>,
    runs: Vec<Run>,
    /// Per bounded entry, its chunk and row, when the runs are many (else empty).
    table: Vec<(u32, u32)>,
    /// Swept world bounds of the bounded entries.
    pub bounds: Vec<Aabb>,
    /// Infinite planes: chunk and row.
    planes: Vec<(u32, u32)>,
    /// The shutter interval.
    shutter: (f32, f32),
}

impl<'c> Rows<'c> {
    /// The rows of `columns` in scene order, for the shutter `[t0, t1]`. O(archetypes)
    /// plus a scan of the spawn orders and shape tags, when the archetypes hold
    /// disjoint, ascending ranges of the scene (the usual World: one archetype per
    /// component set, filled in scene order); else placed by spawn order in O(n) (spawn
    /// orders are unique).
    /// `bounds` is the vector to fill with the bounds (emptied first; a spare one keeps
    /// its allocation).
    pub fn new(columns: &'c Columns<'_>, t0: f32, t1: f32, mut bounds: Vec<Aabb>) -> Rows<'c> {
        bounds.clear();
        let chunks: Vec<Chunk<'c>> = columns
            .0
            .iter()
            .map(|b| Chunk {
                order: &b.order,
                shape: &b.shape,
                transform: &b.transform,
                motion: b.motion.as_deref(),
                pose: b.pose.as_deref(),
                material: &b.material,
                bounds: &b.bounds,
            })
            .collect();
        let mut rows = Rows {
            shutter: (t0, t1),
            bounds,
            ..Rows::default()
        };
        // Chunks by their first spawn order; in order if each ascends and they do not
        // interleave.
        let mut by_first: Vec<u32> = (0..chunks.len() as u32).collect();
        by_first.sort_unstable_by_key(|&c| chunks[c as usize].order[0].0);
        let ascending = |c: &Chunk| c.order.par_windows(2).all(|w| w[0].0 < w[1].0);
        let in_order = chunks.iter().all(ascending)
            && by_first.windows(2).all(|w| {
                let (a, b) = (&chunks[w[0] as usize], &chunks[w[1] as usize]);
                a.order[a.order.len() - 1].0 < b.order[0].0
            });
        if in_order {
            for &chunk in &by_first {
                let c = &chunks[chunk as usize];
                // The planes (rare) split the chunk into runs.
                let planes: Vec<u32> = c
                    .shape
                    .par_iter()
                    .enumerate()
                    .filter(|(_, s)| matches!(s, Shape::Plane { .. }))
                    .map(|(r, _)| r as u32)
                    .collect();
                let mut start = 0;
                for p in planes.into_iter().chain([c.shape.len() as u32]) {
                    rows.add_run(chunk, start, p - start);
                    if (p as usize) < c.shape.len() {
                        rows.planes.push((chunk, p));
                    }
                    start = p + 1;
                }
            }
        } else {
            let end = chunks
                .iter()
                .flat_map(|c| c.order.iter().map(|o| o.0 as usize + 1))
                .max()
                .unwrap_or(0);
            let mut slot = vec![(u32::MAX, 0u32); end];
            for (k, c) in chunks.iter().enumerate() {
                for (r, o) in c.order.iter().enumerate() {
                    slot[o.0 as usize] = (k as u32, r as u32);
                }
            }
            for (chunk, row) in slot.into_iter().filter(|s| s.0 != u32::MAX) {
                if matches!(
                    chunks[chunk as usize].shape[row as usize],
                    Shape::Plane { .. }
                ) {
                    rows.planes.push((chunk, row));
                } else {
                    rows.add_run(chunk, row, 1);
                }
            }
        }
        let len = rows.runs.last().map_or(0, |r| (r.entry + r.len) as usize);
        rows.bounds.reserve_exact(len);
        for r in &rows.runs {
            let b = &chunks[r.chunk as usize].bounds[r.row as usize..(r.row + r.len) as usize];
            rows.bounds.par_extend(b.par_iter().map(|b| b.0));
        }
        if rows.runs.len() > FEW_RUNS {
            rows.table = rows
                .runs
                .iter()
                .flat_map(|r| (r.row..r.row + r.len).map(move |row| (r.chunk, row)))
                .collect();
        }
        rows.chunks = chunks;
        rows
    }

    /// Appends `len` rows of `chunk` from `row` as the next bounded entries.
    fn add_run(&mut self, chunk: u32, row: u32, len: u32) {
        if len == 0 {
            return;
        }
        match self.runs.last_mut() {
            Some(r) if r.chunk == chunk && r.row + r.len == row => r.len += len,
            last => {
                let entry = last.map_or(0, |r| r.entry + r.len);
                self.runs.push(Run {
                    entry,
                    chunk,
                    row,
                    len,
                });
            }
        }
    }

    /// The chunk and row of bounded entry `i`.
    #[inline]
    fn locate(&self, i: usize) -> (&Chunk<'c>, usize) {
        let (chunk, row) = if !self.table.is_empty() {
            self.table[i]
        } else {
            let k = self.runs.partition_point(|r| (r.entry as usize) <= i) - 1;
            let r = &self.runs[k];
            (r.chunk, r.row + (i as u32 - r.entry))
        };
        (&self.chunks[chunk as usize], row as usize)
    }

    /// Builds the top-level BVH and the flat instance arrays (the acceleration-structure
    /// system).
    pub fn build(mut self, top: &mut TopLevel) -> Geometry {
        let (t0, t1) = self.shutter;
        let planes = self
            .planes
            .iter()
            .map(|&(c, r)| self.chunks[c as usize].instance(r as usize, t0, t1))
            .collect();
        let bounds = std::mem::take(&mut self.bounds);
        Geometry::build_with(bounds, planes, top, &self)
    }
}

impl Entries for Rows<'_> {
    #[inline]
    fn shape(&self, i: usize) -> &Shape {
        let (c, r) = self.locate(i);
        &c.shape[r]
    }
    #[inline]
    fn placement(&self, i: usize) -> Placement {
        let (c, r) = self.locate(i);
        c.placement(r, self.shutter.0, self.shutter.1)
    }
    #[inline]
    fn ids(&self, i: usize) -> (u32, u32) {
        let (c, r) = self.locate(i);
        (c.material[r].0, c.order[r].0 + 1)
    }
    #[inline]
    fn touch(&self, i: usize) -> u32 {
        let (c, r) = self.locate(i);
        let t = &c.transform[r];
        let moving = c.motion.map_or(0, |m| m[r].velocity.x.to_bits());
        let posed = c
            .pose
            .map_or(0, |p| matches!(p[r].0, Placement::Static { .. }) as u32);
        (matches!(c.shape[r], Shape::Sphere { .. }) as u32)
            ^ t.translation.x.to_bits()
            ^ t.scale.z.to_bits()
            ^ moving
            ^ posed
            ^ c.material[r].0
            ^ c.order[r].0
    }
}
