//! Wavefront OBJ meshes through tobj. tobj does the parsing; when it (or our checks)
//! reject a file, [`locate`] finds the offending line so the error can name it.

use std::path::Path;

use crate::geometry::Mesh;
use crate::math::{Vec2, Vec3A};

/// Loads every object of an OBJ file into one mesh (triangulated, one index per vertex).
/// Errors are complete sentences naming the line where one applies.
pub fn load(path: &Path) -> Result<Mesh, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    parse(path, &text)
}

/// Parses OBJ `text` read from `path` (named in errors).
pub fn parse(path: &Path, text: &str) -> Result<Mesh, String> {
    let options = tobj::LoadOptions {
        triangulate: true,
        single_index: true,
        ..Default::default()
    };
    let (models, _) = tobj::load_obj_buf(&mut text.as_bytes(), &options, |_| {
        // Materials are the scene file's business: ignore .mtl libraries.
        Ok(Default::default())
    })
    .map_err(|e| match locate(text) {
        Some((line, why)) => format!("{}:{line}: {why} ({e})", path.display()),
        None => format!("{}: {e}", path.display()),
    })?;
    if let Some((line, why)) = locate(text) {
        return Err(format!("{}:{line}: {why}", path.display()));
    }
    let (mut positions, mut normals, mut uvs, mut triangles) = (vec![], vec![], vec![], vec![]);
    // An attribute is used only if every vertex has it (tobj leaves it short when only
    // some faces give it): otherwise flat shading / barycentric uvs.
    let all_normals = models
        .iter()
        .all(|m| m.mesh.normals.len() == m.mesh.positions.len());
    let all_uvs = models
        .iter()
        .all(|m| m.mesh.texcoords.len() / 2 == m.mesh.positions.len() / 3);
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
    triangles.retain(|t: &[u32; 3]| {
        let [a, b, c] = t.map(|k| positions[k as usize]);
        crate::geometry::triangle::normal(a, b, c).is_some()
    });
    // Zero-length authored normals would make shading undefined: fall back to flat.
    if normals
        .iter()
        .any(|n: &Vec3A| n.length_squared() == 0.0 || !n.is_finite())
    {
        normals.clear();
    }
    Mesh::new(positions, normals, uvs, triangles).map_err(|e| format!("{}: {e}", path.display()))
}

/// The first line that makes the file unusable, with the reason: unparsable numbers,
/// non-finite coordinates, face indices out of range or zero.
pub fn locate(text: &str) -> Option<(usize, String)> {
    let (mut v, mut vt, mut vn) = (0i64, 0i64, 0i64);
    for (i, raw) in text.lines().enumerate() {
        let line = raw.split('#').next().unwrap_or("").trim();
        let mut words = line.split_whitespace();
        let Some(key) = words.next() else { continue };
        let rest: Vec<&str> = words.collect();
        let floats = |n: usize| -> Result<(), String> {
            if rest.len() < n {
                return Err(format!("expected {n} numbers after `{key}`"));
            }
            for w in &rest[..n] {
                match w.parse::<f32>() {
                    Ok(x) if x.is_finite() => {}
                    Ok(_) => return Err(format!("coordinate `{w}` is not finite")),
                    Err(_) => return Err(format!("`{w}` is not a number")),
                }
            }
            Ok(())
        };
        let check = match key {
            "v" => floats(3).map(|_| v += 1),
            "vn" => floats(3).map(|_| vn += 1),
            "vt" => floats(1).map(|_| vt += 1),
            "f" => {
                if rest.len() < 3 {
                    Err("a face needs at least 3 vertices".to_string())
                } else {
                    rest.iter().try_for_each(|corner| {
                        for (k, (part, count)) in corner.split('/').zip([v, vt, vn]).enumerate() {
                            if part.is_empty() && k > 0 {
                                continue;
                            }
                            let idx: i64 = part.parse().map_err(|_| format!("`{corner}` is not a vertex reference"))?;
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
