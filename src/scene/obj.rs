//! Wavefront OBJ meshes through tobj. tobj does the parsing; when it (or our checks)
//! reject a file, [`locate`] finds the offending line so the error can name it.

use std::path::Path;

use super::limits::MAX_COORD;
use crate::error::clip;
use crate::geometry::Mesh;
use crate::math::{Vec2, Vec3A};

/// Parses OBJ `text` read from `path` (named in errors), with warnings of what was
/// dropped (degenerate triangles, and texture coordinates or normals that only some
/// faces give), which do not name the file: a cached mesh may be read again from
/// another path.
pub fn parse(path: &Path, text: &str) -> Result<(Mesh, Vec<String>), String> {
    // A byte-order mark would hide the first line's keyword.
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let options = tobj::LoadOptions {
        triangulate: true,
        single_index: true,
        ..Default::default()
    };
    // Our line checks first: they name the line, and tobj then only sees sound input.
    if let Some((line, why)) = locate(text) {
        return Err(format!("{}:{line}: {why}", path.display()));
    }
    let (models, _) = tobj::load_obj_buf(&mut text.as_bytes(), &options, |_| {
        // Materials are the scene file's business: ignore .mtl libraries.
        Ok(Default::default())
    })
    .map_err(|e| format!("{}: {e}", path.display()))?;
    let (mut positions, mut normals, mut uvs, mut triangles) = (vec![], vec![], vec![], vec![]);
    // An attribute is used only if every vertex has it (tobj leaves it short when only
    // some faces give it): otherwise flat shading / barycentric uvs.
    let all_normals = models
        .iter()
        .all(|m| m.mesh.normals.len() == m.mesh.positions.len());
    let all_uvs = models
        .iter()
        .all(|m| m.mesh.texcoords.len() / 2 == m.mesh.positions.len() / 3);
    let mut warnings = Vec::new();
    for (all, some, what) in [
        (
            all_uvs,
            models.iter().any(|m| !m.mesh.texcoords.is_empty()),
            "texture coordinates (vt): none are used, and textures fall back to the triangles' own coordinates",
        ),
        (
            all_normals,
            models.iter().any(|m| !m.mesh.normals.is_empty()),
            "normals (vn): none are used, and the mesh is flat shaded",
        ),
    ] {
        if some && !all {
            warnings.push(format!("only some faces give {what}"));
        }
    }
    for m in &models {
        let base = positions.len() as u32;
        let mesh = &m.mesh;
        positions.extend(
            mesh.positions
                .chunks_exact(3)
                .map(|p| Vec3A::new(p[0], p[1], p[2])),
        );
        if all_normals {
            normals.extend(
                mesh.normals
                    .chunks_exact(3)
                    .map(|p| Vec3A::new(p[0], p[1], p[2])),
            );
        }
        if all_uvs {
            uvs.extend(
                mesh.texcoords
                    .chunks_exact(2)
                    .map(|p| Vec2::new(p[0], p[1])),
            );
        }
        triangles.extend(
            mesh.indices
                .chunks_exact(3)
                .map(|t| [base + t[0], base + t[1], base + t[2]]),
        );
    }
    // Degenerate triangles are common in modelled meshes: drop them rather than refuse.
    let before = triangles.len();
    triangles.retain(|t: &[u32; 3]| {
        let [a, b, c] = t.map(|k| positions[k as usize]);
        crate::geometry::triangle::normal(a, b, c).is_some()
    });
    let dropped = before - triangles.len();
    if dropped > 0 && triangles.is_empty() {
        return Err(format!(
            "{}: all {before} of its triangles are degenerate (zero area)",
            path.display()
        ));
    }
    if dropped > 0 {
        warnings.push(format!(
            "{dropped} of its {before} triangles {} degenerate (zero area) and left out",
            if dropped == 1 { "is" } else { "are" }
        ));
    }
    // Zero-length authored normals would make shading undefined: fall back to flat.
    if normals
        .iter()
        .any(|n: &Vec3A| n.length_squared() == 0.0 || !n.is_finite())
    {
        normals.clear();
        warnings.push(
            "a normal (vn) is zero or not finite: none are used, and the mesh is flat shaded"
                .into(),
        );
    }
    let mesh = Mesh::new(positions, normals, uvs, triangles)
        .map_err(|e| format!("{}: {e}", path.display()))?;
    Ok((mesh, warnings))
}

/// The most characters of a file's token an error repeats: enough to find it, too few
/// to copy a file's secrets into logs.
const TOKEN: usize = 8;

/// The first line that makes the file unusable, with the reason: unparsable numbers,
/// non-finite coordinates, face indices out of range or zero.
pub fn locate(text: &str) -> Option<(usize, String)> {
    let (mut v, mut vt, mut vn) = (0i64, 0i64, 0i64);
    for (i, raw) in text.lines().enumerate() {
        let line = raw.split('#').next().unwrap_or("").trim();
        let mut words = line.split_whitespace();
        let Some(key) = words.next() else { continue };
        let rest: Vec<&str> = words.collect();
        // Numbers after `key`: `counts` lists how many may follow (`v x y z`, `v x y z w`,
        // `v x y z r g b`); the first `ranged` of them are coordinates in the working range.
        let floats = |counts: &[usize], ranged: usize| -> Result<(), String> {
            if !counts.contains(&rest.len()) {
                let list: Vec<String> = counts.iter().map(|c| c.to_string()).collect();
                return Err(format!(
                    "expected {} numbers after `{key}`, got {}",
                    list.join(" or "),
                    rest.len()
                ));
            }
            for (i, w) in rest.iter().enumerate() {
                match w.parse::<f32>() {
                    Ok(x) if !x.is_finite() => {
                        return Err(format!("coordinate `{}` is not finite", clip(w, TOKEN)));
                    }
                    Ok(x) if i < ranged && x.abs() > MAX_COORD => {
                        return Err(format!(
                            "coordinate `{}` is outside the working range ±{MAX_COORD:e}",
                            clip(w, TOKEN)
                        ));
                    }
                    Ok(_) => {}
                    Err(_) => return Err(format!("`{}` is not a number", clip(w, TOKEN))),
                }
            }
            Ok(())
        };
        let check = match key {
            "v" => floats(&[3, 4, 6, 7], 3).map(|_| v += 1),
            "vn" => floats(&[3], 3).map(|_| vn += 1),
            "vt" => floats(&[1, 2, 3], 3).map(|_| vt += 1),
            "f" => {
                if rest.len() < 3 {
                    Err("a face needs at least 3 vertices".to_string())
                } else {
                    rest.iter().try_for_each(|corner| {
                        for (k, (part, count)) in corner.split('/').zip([v, vt, vn]).enumerate() {
                            if part.is_empty() && k > 0 {
                                continue;
                            }
                            let idx: i64 = part.parse().map_err(|_| format!("`{}` is not a vertex reference", clip(corner, TOKEN)))?;
                            let resolved = if idx < 0 { count + idx + 1 } else { idx };
                            if idx == 0 || resolved < 1 || resolved > count {
                                let what = ["vertex", "texture coordinate", "normal"][k];
                                return Err(format!("{what} index {idx} is out of range (1..={count} defined so far)"));
                            }
                        }
                        Ok(())
                    })
                }
            }
            _ => Ok(()),
        };
        if let Err(why) = check {
            return Some((i + 1, why));
        }
    }
    None
}
