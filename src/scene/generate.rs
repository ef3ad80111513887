//! Generators: an entity with an `array` or a `scatter` stands for many copies, expanded
//! here before anything else reads the entity list, so every later step (validation,
//! parents, lights, messages) sees plain entities named `name[i]`. Scatters draw from a
//! counter-based hash of (seed, copy, draw): the same seed gives the same copies whatever
//! else changes in the file.

use std::path::Path;

use super::format::*;
use super::validate::Ctx;
use crate::error::{Result, quoted};

/// The entity list with every generator expanded in place.
pub(super) fn expand(path: &Path, entities: Vec<EntityDesc>) -> Result<Vec<EntityDesc>> {
    if entities
        .iter()
        .all(|e| e.array.is_none() && e.scatter.is_none())
    {
        return Ok(entities);
    }
    let ctx = |e: &EntityDesc| Ctx {
        path,
        context: format!("entity {}", quoted(&e.name)),
    };
    // The counts first, all of them: a scene whose generators make too many together is
    // refused before any copy is made (the copies of two arrays of two million would
    // take a gigabyte before the second's count were seen).
    let mut made = 0u32;
    for e in &entities {
        match (&e.array, &e.scatter) {
            (Some(_), Some(_)) => {
                return Err(ctx(e).err("scatter", "an entity is an array or a scatter, not both"));
            }
            (Some(a), None) => count(&ctx(e), "array.count", a.count, &mut made)?,
            (None, Some(s)) => count(&ctx(e), "scatter.count", s.count, &mut made)?,
            (None, None) => {}
        }
    }
    let mut out = Vec::with_capacity(entities.len() + made as usize);
    for e in entities {
        let c = ctx(&e);
        match (&e.array, &e.scatter) {
            (None, None) => out.push(e),
            // (An array and a scatter both were refused above.)
            (Some(a), _) => {
                c.vec3("array.step", a.step)?;
                c.vec3("array.rotate_step", a.rotate_step)?;
                let a = a.clone();
                for i in 0..a.count {
                    let k = i as f32;
                    let mut copy = template(&e, i);
                    let t = &mut copy.transform;
                    for axis in 0..3 {
                        t.translate[axis] += a.step[axis] * k;
                        t.rotate[axis] += a.rotate_step[axis] * k;
                    }
                    out.push(copy);
                }
            }
            (None, Some(s)) => {
                c.coord("scatter.min", s.min)?;
                c.coord("scatter.max", s.max)?;
                let turn = c.angles("scatter.rotate", s.rotate)?;
                if turn.min_element() < 0.0 {
                    return Err(c.err(
                        "scatter.rotate",
                        format!("largest turns must be >= 0, got {:?}", s.rotate),
                    ));
                }
                let (lo, hi) = s.scale;
                if !(lo.is_finite() && hi.is_finite() && lo > 0.0 && lo <= hi) {
                    return Err(c.err(
                        "scatter.scale",
                        format!("must be (least, most) with 0 < least <= most, got ({lo}, {hi})"),
                    ));
                }
                let s = s.clone();
                for i in 0..s.count {
                    let u = |draw: u64| unit(s.seed, i, draw);
                    let mut copy = template(&e, i);
                    let t = &mut copy.transform;
                    for axis in 0..3 {
                        let d = axis as u64;
                        t.translate[axis] += s.min[axis] + (s.max[axis] - s.min[axis]) * u(d);
                        t.rotate[axis] += s.rotate[axis] * (2.0 * u(3 + d) - 1.0);
                    }
                    let size = lo + (hi - lo) * u(6);
                    for v in &mut t.scale {
                        *v *= size;
                    }
                    if !s.materials.is_empty() {
                        let pick = ((u(7) as f64 * s.materials.len() as f64) as usize)
                            .min(s.materials.len() - 1);
                        copy.material = Some(s.materials[pick].clone());
                    }
                    out.push(copy);
                }
            }
        }
    }
    Ok(out)
}

/// Checks a generator's count, and that the scene's generators together stay within
/// [`MAX_GENERATED`] (`made` so far).
fn count(c: &Ctx, field: &str, n: u32, made: &mut u32) -> Result<()> {
    if !(1..=MAX_GENERATED).contains(&n) {
        return Err(c.err(field, format!("must be in 1..={MAX_GENERATED}, got {n}")));
    }
    *made = made.saturating_add(n);
    if *made > MAX_GENERATED {
        return Err(c.err(
            field,
            format!("the scene's generators make more than {MAX_GENERATED} entities together"),
        ));
    }
    Ok(())
}

/// Copy `i` of generator entity `e`, named `name[i]`, without the generator.
fn template(e: &EntityDesc, i: u32) -> EntityDesc {
    EntityDesc {
        name: format!("{}[{i}]", e.name),
        array: None,
        scatter: None,
        ..e.clone()
    }
}

/// A uniform number in `[0, 1)` for draw `draw` of copy `copy` (SplitMix64 finaliser of
/// the three, 24 bits).
fn unit(seed: u64, copy: u32, draw: u64) -> f32 {
    let mut z = seed
        ^ (u64::from(copy).wrapping_mul(0x9e37_79b9_7f4a_7c15))
        ^ draw.wrapping_mul(0xd1b5_4a32_d192_ed03);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^= z >> 31;
    (z >> 40) as f32 / (1u64 << 24) as f32
}
