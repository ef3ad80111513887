//! `docs/FORMAT.md` against the format itself.
//!
//! The serde types in `src/scene/format.rs` are the format, and their `///` docs are its
//! reference: each field's doc ends with a line `Default: …; unit: …; range: …`. This test
//! reads format.rs (every struct, enum, variant and field, with its Rust type and docs) and
//!
//! 1. regenerates the reference tables of `docs/FORMAT.md` (between the `format:begin`
//!    and `format:end` markers) and requires them to be identical, so a field added,
//!    removed, renamed or retyped in format.rs, or a changed doc, default, unit or range,
//!    fails until FORMAT.md is regenerated (`KINESCOPE_BLESS=1 cargo test format_doc`);
//! 2. checks every documented default against the code: a scene that spells the default
//!    out must deserialise exactly like one that leaves the field out, and a field
//!    documented as required must be an error when left out;
//! 3. checks every numeric range against the loader: ranges quote the constants of
//!    `kinescope::scene::limits` by name, and a scene with the field at each bound must
//!    load while one just past it must fail with an error naming that field;
//! 4. checks that every constant in `limits` is quoted by the docs.
//!
//! The parser knows only the shapes of items format.rs uses and fails on any other line,
//! so a new construct cannot be skipped silently.

use std::collections::BTreeSet;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use kinescope::scene::{format, limits};

const BEGIN: &str = "<!-- format:begin: generated from src/scene/format.rs by tests/it/format_doc.rs; regenerate with KINESCOPE_BLESS=1 cargo test format_doc -->";
const END: &str = "<!-- format:end -->";

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

// ---------------------------------------------------------------------------------------
// format.rs, as data

#[derive(Debug)]
struct Field {
    name: String,
    ty: String,
    prose: String,
    default: String,
    unit: String,
    range: String,
    line: usize,
}

#[derive(Debug)]
enum Body {
    Unit,
    Tuple(String),
    Fields(Vec<Field>),
}

#[derive(Debug)]
struct Variant {
    name: String,
    doc: String,
    body: Body,
}

#[derive(Debug)]
enum Kind {
    Struct(Vec<Field>),
    Enum(Vec<Variant>),
}

#[derive(Debug)]
struct Item {
    name: String,
    doc: String,
    kind: Kind,
}

fn doc_line(line: &str) -> Option<&str> {
    let t = line.trim_start();
    t.strip_prefix("///")
        .map(|d| d.strip_prefix(' ').unwrap_or(d))
}

fn is_ident(s: &str) -> bool {
    !s.is_empty() && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
}

/// Splits a field's doc into prose and the `Default: …; unit: …; range: …` line.
fn field(name: &str, ty: &str, doc: &[String], line: usize) -> Field {
    let where_ = format!("src/scene/format.rs:{line}: field `{name}`");
    let (last, rest) = doc
        .split_last()
        .unwrap_or_else(|| panic!("{where_} has no doc"));
    let trailer = last
        .strip_suffix('.')
        .unwrap_or_else(|| panic!("{where_}: the last doc line must end with '.'"));
    let parts: Vec<&str> = trailer.splitn(3, "; ").collect();
    let &[d, u, r] = parts.as_slice() else {
        panic!("{where_}: its doc must end with `Default: …; unit: …; range: ….`, got {last:?}")
    };
    let (Some(default), Some(unit), Some(range)) = (
        d.strip_prefix("Default: "),
        u.strip_prefix("unit: "),
        r.strip_prefix("range: "),
    ) else {
        panic!("{where_}: its doc must end with `Default: …; unit: …; range: ….`, got {last:?}")
    };
    let default = if default == "required" || default == "none" {
        default.to_string()
    } else {
        default
            .strip_prefix('`')
            .and_then(|d| d.strip_suffix('`'))
            .unwrap_or_else(|| {
                panic!(
                    "{where_}: a default is `required`, `none` or RON in backticks, got {default:?}"
                )
            })
            .to_string()
    };
    let (blank, prose) = rest
        .split_last()
        .unwrap_or_else(|| panic!("{where_}: its doc needs a sentence before the defaults line"));
    assert!(
        blank.is_empty(),
        "{where_}: put a blank `///` line before the defaults line"
    );
    Field {
        name: name.into(),
        ty: ty.into(),
        prose: prose.join(" "),
        default,
        unit: unit.into(),
        range: range.into(),
        line,
    }
}

struct SerdeAttr {
    rename: Option<String>,
}

/// Reads an attribute line: a `rename` is returned (a field's or variant's name in the
/// file), and serde options that would make the file differ from the Rust items in ways
/// this test does not model are refused.
fn serde_attr(line: &str, i: usize) -> SerdeAttr {
    let t = line.trim();
    if !t.starts_with("#[serde(") {
        return SerdeAttr { rename: None };
    }
    for unsupported in [
        "rename_all",
        "alias",
        "flatten",
        "skip",
        "untagged",
        "tag =",
    ] {
        assert!(
            !t.contains(unsupported),
            "src/scene/format.rs:{i}: format_doc does not model serde's `{unsupported}`; extend it"
        );
    }
    let rename = t
        .split_once("rename = \"")
        .map(|(_, r)| r.split_once('"').unwrap().0.to_string());
    SerdeAttr { rename }
}

/// `name: Type,` or `pub name: Type,`.
fn field_line(t: &str) -> Option<(&str, &str)> {
    let t = t.strip_prefix("pub ").unwrap_or(t);
    let (name, ty) = t.split_once(": ")?;
    let ty = ty.strip_suffix(',')?;
    is_ident(name).then_some((name, ty))
}

fn parse_format_rs(text: &str) -> Vec<Item> {
    let lines: Vec<&str> = text.lines().collect();
    let mut items = Vec::new();
    let mut doc: Vec<String> = Vec::new();
    let mut i = 0;
    fn unexpected(i: usize, l: &str) -> ! {
        panic!(
            "src/scene/format.rs:{}: format_doc does not understand {l:?}; extend its parser",
            i + 1
        )
    }
    // Fields of a struct or struct variant at `indent`, up to the closing line `close`.
    let fields = |i: &mut usize, indent: usize, close: &str| -> Vec<Field> {
        let mut out = Vec::new();
        let mut doc: Vec<String> = Vec::new();
        let mut rename = None;
        loop {
            let l = lines[*i];
            *i += 1;
            if l == close {
                return out;
            }
            let t = l
                .strip_prefix(&" ".repeat(indent))
                .filter(|t| !t.starts_with(' '))
                .unwrap_or_else(|| unexpected(*i - 1, l));
            if let Some(d) = doc_line(t) {
                doc.push(d.to_string());
            } else if t.starts_with("#[") {
                if let Some(r) = serde_attr(t, *i).rename {
                    rename = Some(r);
                }
            } else if let Some((name, ty)) = field_line(t) {
                // The name in the file is serde's: the field's, or its `rename`.
                let name = rename.take().unwrap_or_else(|| name.to_string());
                out.push(field(&name, ty, &doc, *i));
                doc.clear();
            } else {
                unexpected(*i - 1, l)
            }
        }
    };
    while i < lines.len() {
        let l = lines[i];
        i += 1;
        if let Some(d) = l
            .strip_prefix("///")
            .map(|d| d.strip_prefix(' ').unwrap_or(d))
        {
            doc.push(d.to_string());
            continue;
        }
        if l.starts_with("#[") {
            serde_attr(l, i);
            continue;
        }
        let item_doc = std::mem::take(&mut doc).join(" ");
        if let Some(name) = l
            .strip_prefix("pub struct ")
            .and_then(|r| r.strip_suffix(" {"))
        {
            let f = fields(&mut i, 4, "}");
            items.push(Item {
                name: name.into(),
                doc: item_doc,
                kind: Kind::Struct(f),
            });
        } else if let Some(name) = l
            .strip_prefix("pub enum ")
            .and_then(|r| r.strip_suffix(" {"))
        {
            let mut variants = Vec::new();
            let mut vdoc: Vec<String> = Vec::new();
            let mut vrename: Option<String> = None;
            loop {
                let l = lines[i];
                i += 1;
                if l == "}" {
                    break;
                }
                let t = l
                    .strip_prefix("    ")
                    .filter(|t| !t.starts_with(' '))
                    .unwrap_or_else(|| unexpected(i - 1, l));
                if let Some(d) = doc_line(t) {
                    vdoc.push(d.to_string());
                    continue;
                }
                if t.starts_with("#[") {
                    vrename = serde_attr(t, i).rename.or(vrename);
                    continue;
                }
                let (vname, body) = if let Some(n) = t.strip_suffix(" {") {
                    (n, Body::Fields(fields(&mut i, 8, "    },")))
                } else if let Some((n, rest)) = t.split_once('(') {
                    let types = rest
                        .strip_suffix("),")
                        .unwrap_or_else(|| unexpected(i - 1, l));
                    (n, Body::Tuple(types.into()))
                } else if let Some(n) = t.strip_suffix(',') {
                    (n, Body::Unit)
                } else {
                    unexpected(i - 1, l)
                };
                assert!(
                    is_ident(vname),
                    "src/scene/format.rs:{i}: variant {vname:?}"
                );
                variants.push(Variant {
                    name: vrename.take().unwrap_or_else(|| vname.into()),
                    doc: std::mem::take(&mut vdoc).join(" "),
                    body,
                });
            }
            items.push(Item {
                name: name.into(),
                doc: item_doc,
                kind: Kind::Enum(variants),
            });
        } else if l.starts_with("pub struct") || l.starts_with("pub enum") {
            unexpected(i - 1, l)
        } else if l.starts_with("fn ") || l.starts_with("impl") {
            // Default impls and default functions: their values are checked by
            // deserialising, not by reading them.
            while lines[i] != "}" {
                i += 1;
            }
            i += 1;
        }
    }
    items
}

// ---------------------------------------------------------------------------------------
// Constants quoted by the docs

/// The value of a constant the docs may quote, as it prints.
fn constant(name: &str) -> Option<String> {
    Some(match name {
        "VERSION" => format::VERSION.to_string(),
        "MIN_IMAGE_SIDE" => limits::MIN_IMAGE_SIDE.to_string(),
        "MAX_IMAGE_SIDE" => limits::MAX_IMAGE_SIDE.to_string(),
        "MIN_SAMPLES" => limits::MIN_SAMPLES.to_string(),
        "MAX_SAMPLES" => limits::MAX_SAMPLES.to_string(),
        "MIN_DEPTH" => limits::MIN_DEPTH.to_string(),
        "MAX_DEPTH" => limits::MAX_DEPTH.to_string(),
        "MIN_FPS" => limits::MIN_FPS.to_string(),
        "MAX_FPS" => limits::MAX_FPS.to_string(),
        "MIN_FOV" => limits::MIN_FOV.to_string(),
        "MAX_FOV" => limits::MAX_FOV.to_string(),
        "MIN_SPOT_ANGLE" => limits::MIN_SPOT_ANGLE.to_string(),
        "MAX_SPOT_ANGLE" => limits::MAX_SPOT_ANGLE.to_string(),
        "MIN_FRACTION" => limits::MIN_FRACTION.to_string(),
        "MAX_FRACTION" => limits::MAX_FRACTION.to_string(),
        "MIN_LIGHT_SAMPLES" => limits::MIN_LIGHT_SAMPLES.to_string(),
        "MAX_LIGHT_SAMPLES" => limits::MAX_LIGHT_SAMPLES.to_string(),
        "MIN_OCTAVES" => limits::MIN_OCTAVES.to_string(),
        "MAX_OCTAVES" => limits::MAX_OCTAVES.to_string(),
        "MAX_SMOOTH_TURN" => limits::MAX_SMOOTH_TURN.to_string(),
        "MAX_COORD" => limits::MAX_COORD.to_string(),
        "MIN_LENGTH" => limits::MIN_LENGTH.to_string(),
        "MIN_SCALE" => limits::MIN_SCALE.to_string(),
        "MAX_SCALE" => limits::MAX_SCALE.to_string(),
        "MAX_ANGLE" => limits::MAX_ANGLE.to_string(),
        "MAX_ROTATION_KEYS" => limits::MAX_ROTATION_KEYS.to_string(),
        "MIN_EXPOSURE" => limits::MIN_EXPOSURE.to_string(),
        "MAX_GENERATED" => limits::MAX_GENERATED.to_string(),
        "MAX_EXPOSURE" => limits::MAX_EXPOSURE.to_string(),
        "MIN_FILTER_RADIUS" => limits::MIN_FILTER_RADIUS.to_string(),
        "MAX_FILTER_RADIUS" => limits::MAX_FILTER_RADIUS.to_string(),
        "MAX_COEFFICIENT" => limits::MAX_COEFFICIENT.to_string(),
        "MAX_SHININESS" => limits::MAX_SHININESS.to_string(),
        _ => return None,
    })
}

/// Rewrites rustdoc links in doc text: [`CONSTANT`] becomes its value, [`Type`] a link to
/// its section; anything else in brackets is an error (a typo would otherwise survive).
fn resolve(text: &str, types: &BTreeSet<String>) -> String {
    let mut out = String::new();
    let mut rest = text;
    while let Some(start) = rest.find("[`") {
        out.push_str(&rest[..start]);
        let after = &rest[start + 2..];
        let end = after
            .find("`]")
            .unwrap_or_else(|| panic!("unclosed [` in {text:?}"));
        let name = &after[..end];
        rest = &after[end + 2..];
        if let Some(v) = constant(name) {
            out.push_str(&v);
        } else if types.contains(name) {
            write!(out, "[`{name}`](#{})", name.to_lowercase()).unwrap();
        } else {
            panic!(
                "format.rs docs link [`{name}`], which is neither a type of format.rs nor a constant format_doc knows (add it to `constant`)"
            );
        }
    }
    out.push_str(rest);
    out
}

// ---------------------------------------------------------------------------------------
// Generating the tables

fn render_type(ty: &str, types: &BTreeSet<String>) -> String {
    let ty = ty.trim();
    if let Some(inner) = ty.strip_prefix("Option<").and_then(|t| t.strip_suffix('>')) {
        return format!("{}, optional", render_type(inner, types));
    }
    if let Some(inner) = ty.strip_prefix("Vec<").and_then(|t| t.strip_suffix('>')) {
        return format!("list of {}", render_type(inner, types));
    }
    if let Some((elem, n)) = ty
        .strip_prefix('[')
        .and_then(|t| t.strip_suffix(']'))
        .and_then(|t| t.split_once("; "))
    {
        let n: usize = n.parse().unwrap();
        return format!("`({})`", vec![elem; n].join(", "));
    }
    match ty {
        "u32" | "u64" | "f32" | "bool" | "(f32, f32)" => format!("`{ty}`"),
        "String" => "string".into(),
        "V3" => "`(x, y, z)`".into(),
        "Rgb" => "`(r, g, b)`".into(),
        t if types.contains(t) => format!("[`{t}`](#{})", t.to_lowercase()),
        t => panic!("format_doc does not know how to show the type `{t}`; extend render_type"),
    }
}

fn cell(s: &str) -> String {
    s.replace('|', "\\|")
}

fn table(out: &mut String, fields: &[Field], types: &BTreeSet<String>) {
    out.push_str("| field | type | default | unit | range | meaning |\n");
    out.push_str("|---|---|---|---|---|---|\n");
    for f in fields {
        let default = match f.default.as_str() {
            "required" | "none" => f.default.clone(),
            d => format!("`{d}`"),
        };
        writeln!(
            out,
            "| `{}` | {} | {} | {} | {} | {} |",
            f.name,
            cell(&render_type(&f.ty, types)),
            cell(&default),
            cell(&f.unit),
            cell(&resolve(&f.range, types)),
            cell(&resolve(&f.prose, types)),
        )
        .unwrap();
    }
}

fn generate(items: &[Item]) -> String {
    let types: BTreeSet<String> = items.iter().map(|i| i.name.clone()).collect();
    let mut out = String::new();
    for item in items {
        writeln!(out, "### {}\n", item.name).unwrap();
        writeln!(out, "{}\n", resolve(&item.doc, &types)).unwrap();
        match &item.kind {
            Kind::Struct(fields) => table(&mut out, fields, &types),
            Kind::Enum(variants) if variants.iter().all(|v| matches!(v.body, Body::Unit)) => {
                out.push_str("| value | meaning |\n|---|---|\n");
                for v in variants {
                    writeln!(out, "| `{}` | {} |", v.name, cell(&v.doc)).unwrap();
                }
            }
            Kind::Enum(variants) => {
                for (k, v) in variants.iter().enumerate() {
                    if k > 0 {
                        out.push('\n');
                    }
                    writeln!(out, "#### {}::{}\n", item.name, v.name).unwrap();
                    writeln!(out, "{}\n", resolve(&v.doc, &types)).unwrap();
                    match &v.body {
                        Body::Unit => writeln!(out, "Written `{}`.", v.name).unwrap(),
                        Body::Tuple(t) => writeln!(out, "Written `{}({t})`.", v.name).unwrap(),
                        Body::Fields(fields) => table(&mut out, fields, &types),
                    }
                }
            }
        }
        out.push('\n');
    }
    out
}

// ---------------------------------------------------------------------------------------
// Scenes that hold one type, for checking defaults and ranges

/// A scene with a hole `{}` for the fields of `key`, and values for the fields it needs
/// (every required field, and whatever keeps the probes valid). Paths are relative to
/// scenes/.
fn template(key: &str) -> Option<(&'static str, &'static [(&'static str, &'static str)])> {
    Some(match key {
        "SceneFile" => ("Scene({})", &[("version", "1")]),
        "RenderDesc" => ("Scene(version: 1, render: ({}))", &[]),
        "FrameRangeDesc" => (
            "Scene(version: 1, render: (frames: ({})))",
            &[("start", "0"), ("end", "1")],
        ),
        "CameraDesc" => ("Scene(version: 1, camera: ({}))", &[]),
        "FilterDesc::Triangle" => ("Scene(version: 1, render: (filter: Triangle({})))", &[]),
        "FilterDesc::Gaussian" => ("Scene(version: 1, render: (filter: Gaussian({})))", &[]),
        "FilterDesc::Mitchell" => ("Scene(version: 1, render: (filter: Mitchell({})))", &[]),
        "FilterDesc::BlackmanHarris" => (
            "Scene(version: 1, render: (filter: BlackmanHarris({})))",
            &[],
        ),
        "ShutterDesc" => (
            "Scene(version: 1, camera: (shutter: ({})))",
            &[("close", "1.0")],
        ),
        "CameraMotionDesc" => ("Scene(version: 1, camera: (motion: ({})))", &[]),
        "ProjectionDesc::Orthographic" => (
            "Scene(version: 1, camera: (projection: Orthographic({})))",
            &[("height", "2.0")],
        ),
        "MaterialDesc" => ("Scene(version: 1, materials: [({})])", &[("name", "\"m\"")]),
        "TextureDesc::Checker" => (
            "Scene(version: 1, materials: [(name: \"m\", diffuse: Checker({}))])",
            &[("even", "(1.0, 1.0, 1.0)"), ("odd", "(0.0, 0.0, 0.0)")],
        ),
        "TextureDesc::Image" => (
            "Scene(version: 1, materials: [(name: \"m\", diffuse: Image({}))])",
            &[("path", "\"assets/bricks.png\"")],
        ),
        "TextureDesc::Noise" => (
            "Scene(version: 1, materials: [(name: \"m\", diffuse: Noise({}))])",
            &[("a", "(1.0, 1.0, 1.0)"), ("b", "(0.0, 0.0, 0.0)")],
        ),
        "TextureDesc::Marble" => (
            "Scene(version: 1, materials: [(name: \"m\", diffuse: Marble({}))])",
            &[("a", "(1.0, 1.0, 1.0)"), ("b", "(0.0, 0.0, 0.0)")],
        ),
        "TextureDesc::Wood" => (
            "Scene(version: 1, materials: [(name: \"m\", diffuse: Wood({}))])",
            &[("a", "(1.0, 1.0, 1.0)"), ("b", "(0.0, 0.0, 0.0)")],
        ),
        "BumpDesc::Noise" => (
            "Scene(version: 1, materials: [(name: \"m\", bump: Noise({}))])",
            &[],
        ),
        "BumpDesc::Height" => (
            "Scene(version: 1, materials: [(name: \"m\", bump: Height({}))])",
            &[("path", "\"assets/bricks_height.png\"")],
        ),
        "BumpDesc::Normal" => (
            "Scene(version: 1, materials: [(name: \"m\", bump: Normal({}))])",
            &[("path", "\"assets/bricks_normal.png\"")],
        ),
        "LightDesc::Spot" => ("Scene(version: 1, lights: [Spot({})])", &[]),
        "LightDesc::Point" => (
            "Scene(version: 1, lights: [Point({})])",
            &[("position", "(0.0, 5.0, 0.0)")],
        ),
        "LightDesc::Directional" => (
            "Scene(version: 1, lights: [Directional({})])",
            &[("direction", "(0.0, -1.0, 0.0)")],
        ),
        "LightDesc::Rect" => (
            "Scene(version: 1, lights: [Rect({})])",
            &[("position", "(0.0, 5.0, 0.0)"), ("size", "(1.0, 1.0)")],
        ),
        "LightDesc::Sphere" => (
            "Scene(version: 1, lights: [Sphere({})])",
            &[("position", "(0.0, 5.0, 0.0)"), ("radius", "0.5")],
        ),
        "EntityDesc" => (
            "Scene(version: 1, entities: [({})])",
            &[("name", "\"e\""), ("shape", "Sphere(radius: 1.0)")],
        ),
        "ShapeDesc::Sphere" => (
            "Scene(version: 1, entities: [(name: \"e\", shape: Sphere({}))])",
            &[],
        ),
        "ShapeDesc::Plane" => (
            "Scene(version: 1, entities: [(name: \"e\", shape: Plane({}))])",
            &[],
        ),
        "ShapeDesc::Triangle" => (
            "Scene(version: 1, entities: [(name: \"e\", shape: Triangle({}))])",
            &[
                ("a", "(0.0, 0.0, 0.0)"),
                ("b", "(1.0, 0.0, 0.0)"),
                ("c", "(0.0, 1.0, 0.0)"),
            ],
        ),
        "ShapeDesc::Box" => (
            "Scene(version: 1, entities: [(name: \"e\", shape: Box({}))])",
            &[],
        ),
        "ShapeDesc::Gltf" => (
            "Scene(version: 1, entities: [(name: \"e\", shape: Gltf({}))])",
            &[("path", "\"assets/gltf/keys.glb\"")],
        ),
        "ImportDesc" => (
            "Scene(version: 1, import: ({}))",
            &[("path", "\"assets/gltf/keys.glb\"")],
        ),
        "ShapeDesc::Obj" => (
            "Scene(version: 1, entities: [(name: \"e\", shape: Obj({}))])",
            &[("path", "\"assets/torus.obj\"")],
        ),
        "ShapeDesc::Mesh" => (
            "Scene(version: 1, entities: [(name: \"e\", shape: Mesh({}))])",
            &[
                (
                    "positions",
                    "[(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)]",
                ),
                ("triangles", "[(0, 1, 2)]"),
            ],
        ),
        "TransformDesc" => (
            "Scene(version: 1, entities: [(name: \"e\", shape: Sphere(), transform: ({}))])",
            &[],
        ),
        "ArrayDesc" => (
            "Scene(version: 1, entities: [(name: \"e\", shape: Sphere(), array: ({}))])",
            &[("count", "2")],
        ),
        "ScatterDesc" => (
            "Scene(version: 1, entities: [(name: \"e\", shape: Sphere(), scatter: ({}))])",
            &[
                ("count", "2"),
                ("min", "(0.0, 0.0, 0.0)"),
                ("max", "(1.0, 1.0, 1.0)"),
            ],
        ),
        "MotionDesc" => (
            "Scene(version: 1, entities: [(name: \"e\", shape: Sphere(), motion: ({}))])",
            &[],
        ),
        "TrackDesc" => (
            "Scene(version: 1, entities: [(name: \"e\", shape: Sphere(), motion: (translate: ({})))])",
            &[("keys", "[(time: 0.0, value: (0.0, 0.0, 0.0))]")],
        ),
        "KeyDesc" => (
            "Scene(version: 1, entities: [(name: \"e\", shape: Sphere(), motion: (translate: (keys: [({})])))])",
            &[("time", "0.0"), ("value", "(0.0, 0.0, 0.0)")],
        ),
        "ScalarTrackDesc" => (
            "Scene(version: 1, camera: (motion: (focus_distance: ({}))))",
            &[("keys", "[(time: 0.0, value: 1.0)]")],
        ),
        "MaterialKeysDesc" => (
            "Scene(version: 1, materials: [(name: \"m\", diffuse: Image(path: \"assets/bricks.png\"), animate: ({}))])",
            &[],
        ),
        "LightKeysDesc" => ("Scene(version: 1, lights: [Point(animate: ({}))])", &[]),
        "UvTrackDesc" => (
            "Scene(version: 1, materials: [(name: \"m\", diffuse: Image(path: \"assets/bricks.png\"), animate: (texture_offset: ({})))])",
            &[("keys", "[(time: 0.0, value: (0.0, 0.0))]")],
        ),
        "UvKeyDesc" => (
            "Scene(version: 1, materials: [(name: \"m\", diffuse: Image(path: \"assets/bricks.png\"), animate: (texture_offset: (keys: [({})])))])",
            &[("time", "0.0"), ("value", "(0.0, 0.0)")],
        ),
        "ScalarKeyDesc" => (
            "Scene(version: 1, camera: (motion: (focus_distance: (keys: [({})]))))",
            &[("time", "0.0"), ("value", "1.0")],
        ),
        _ => return None,
    })
}

/// The scene text for `key` with `field` set to `value` (None: left out).
fn scene_text(key: &str, field: &str, value: Option<&str>) -> String {
    let (wrapper, base) = template(key).unwrap();
    let mut parts: Vec<String> = base
        .iter()
        .filter(|(n, _)| *n != field)
        .map(|(n, v)| format!("{n}: {v}"))
        .collect();
    if let Some(v) = value {
        parts.push(format!("{field}: {v}"));
    }
    wrapper.replace("{}", &parts.join(", "))
}

/// Every struct and struct variant, keyed as `templates` keys them.
fn field_sets(items: &[Item]) -> Vec<(String, &[Field])> {
    let mut out = Vec::new();
    for item in items {
        match &item.kind {
            Kind::Struct(f) => out.push((item.name.clone(), &f[..])),
            Kind::Enum(vs) => {
                for v in vs {
                    if let Body::Fields(f) = &v.body {
                        out.push((format!("{}::{}", item.name, v.name), &f[..]));
                    }
                }
            }
        }
    }
    out
}

fn parse(text: &str) -> Result<String, String> {
    kinescope::scene::load::parse(text, Path::new("probe.ron"))
        .map(|f| format!("{f:?}"))
        .map_err(|e| e.to_string())
}

fn check_default(key: &str, f: &Field, errors: &mut Vec<String>) {
    let at = format!("format.rs:{}: {key}.{}", f.line, f.name);
    let omitted = parse(&scene_text(key, &f.name, None));
    if f.default == "required" {
        if template(key).unwrap().1.iter().all(|(n, _)| *n != f.name) {
            errors.push(format!(
                "{at}: documented as required, but format_doc's template for {key} gives it no value"
            ));
        } else if omitted.is_ok() {
            errors.push(format!(
                "{at}: documented as required, but a scene without it parses"
            ));
        }
        return;
    }
    let value = if f.default == "none" {
        "None"
    } else {
        &f.default
    };
    let text = scene_text(key, &f.name, Some(value));
    match (omitted, parse(&text)) {
        (Ok(a), Ok(b)) if a == b => {}
        (Ok(a), Ok(b)) => {
            // Show where the two parses differ, not the whole scene.
            let start = a.bytes().zip(b.bytes()).take_while(|(x, y)| x == y).count();
            let from = a[..start].rfind(", ").map_or(0, |k| k + 2);
            let snip = |s: &str| s[from..].chars().take(60).collect::<String>();
            errors.push(format!(
                "{at}: documented default `{value}` is not the real default:\n  left out:  …{}\n  spelt out: …{}",
                snip(&a),
                snip(&b)
            ))
        }
        (Err(e), _) => errors.push(format!(
            "{at}: documented default `{value}`, but leaving the field out fails: {e}"
        )),
        (_, Err(e)) => errors.push(format!(
            "{at}: documented default `{value}` does not parse: {e}\n  {text}"
        )),
    }
}

/// Values on and just past each bound of a numeric range: (value, should load).
fn probes(range: &str, integer: bool) -> Option<Vec<(f64, bool)>> {
    let mut out = Vec::new();
    for atom in range.split(" and ") {
        let num = |s: &str| s.trim().parse::<f64>().ok();
        let step = |a: f64| {
            if integer {
                1.0
            } else {
                1e-3 * a.abs().max(1.0)
            }
        };
        let below = |a: f64| (!integer || a >= 1.0).then(|| a - step(a));
        if let Some((a, b)) = atom.split_once("..=") {
            let (a, b) = (num(a)?, num(b)?);
            out.extend([(a, true), (b, true), (b + step(b), false)]);
            out.extend(below(a).map(|v| (v, false)));
        } else if let Some(a) = atom.strip_prefix(">= ") {
            let a = num(a)?;
            out.push((a, true));
            out.extend(below(a).map(|v| (v, false)));
        } else if let Some(a) = atom.strip_prefix("> ") {
            let a = num(a)?;
            out.extend([(a, false), (a + step(a), true)]);
        } else if let Some(b) = atom.strip_prefix("<= ") {
            let b = num(b)?;
            out.extend([(b, true), (b + step(b), false)]);
        } else if let Some(b) = atom.strip_prefix("< ") {
            let b = num(b)?;
            out.extend([(b, false), (b - step(b), true)]);
        } else if let Some(a) = atom.strip_prefix("= ") {
            let a = num(a)?;
            out.extend([(a, true), (a + step(a), false)]);
            out.extend(below(a).map(|v| (v, false)));
        } else {
            return None;
        }
    }
    Some(out)
}

fn check_range(key: &str, f: &Field, types: &BTreeSet<String>, errors: &mut Vec<String>) -> bool {
    let range = resolve(&f.range, types);
    let ty =
        f.ty.strip_prefix("Option<")
            .and_then(|t| t.strip_suffix('>'))
            .unwrap_or(&f.ty);
    let (range, per_component) = match range.strip_suffix(" per component") {
        Some(r) if ty == "V3" || ty == "Rgb" => (r.to_string(), true),
        _ if ty == "u32" || ty == "u64" || ty == "f32" => (range, false),
        _ => return false,
    };
    let integer = ty.starts_with('u');
    let Some(probes) = probes(&range, integer) else {
        return false;
    };
    let dir = root().join("scenes");
    for (v, ok) in probes {
        let mut s = if integer {
            format!("{}", v as u64)
        } else {
            format!("{v}")
        };
        if !integer && !s.contains('.') {
            s.push_str(".0");
        }
        if per_component {
            s = format!("({s}, {s}, {s})");
        }
        let text = scene_text(key, &f.name, Some(&s));
        let at = format!(
            "format.rs:{}: {key}.{} = {s} (documented range {range})",
            f.line, f.name
        );
        match (kinescope::load_str(&text, &dir.join("probe.ron")), ok) {
            (Ok(_), true) => {}
            (Err(kinescope::Error::Invalid { field, .. }), false)
                if field == f.name || field.ends_with(&format!(".{}", f.name)) => {}
            (Ok(_), false) => errors.push(format!("{at}: loads, but should be rejected")),
            (Err(e), _) => errors.push(format!(
                "{at}: {} but got: {e}\n  {text}",
                if ok {
                    "should load,"
                } else {
                    "should be rejected for this field,"
                }
            )),
        }
    }
    true
}

fn format_rs() -> Vec<Item> {
    parse_format_rs(&std::fs::read_to_string(root().join("src/scene/format.rs")).unwrap())
}

// ---------------------------------------------------------------------------------------
// The tests

#[test]
fn format_md_is_generated_from_format_rs() {
    let generated = generate(&format_rs());
    let path = root().join("docs/FORMAT.md");
    let doc = std::fs::read_to_string(&path).unwrap();
    let (head, rest) = doc
        .split_once(BEGIN)
        .unwrap_or_else(|| panic!("docs/FORMAT.md lacks the line {BEGIN}"));
    let (body, tail) = rest
        .split_once(END)
        .unwrap_or_else(|| panic!("docs/FORMAT.md lacks the line {END}"));
    let body = body.strip_prefix('\n').unwrap_or(body);
    if body == generated {
        return;
    }
    if std::env::var("KINESCOPE_BLESS").is_ok_and(|v| !v.is_empty() && v != "0") {
        std::fs::write(&path, format!("{head}{BEGIN}\n{generated}{END}{tail}")).unwrap();
        return;
    }
    let (n, (want, got)) = generated
        .lines()
        .chain(std::iter::repeat(""))
        .zip(body.lines().chain(std::iter::repeat("")))
        .enumerate()
        .find(|(_, (a, b))| a != b)
        .unwrap();
    panic!(
        "docs/FORMAT.md disagrees with src/scene/format.rs (line {} of the generated block):\n  \
         format.rs says: {want}\n  FORMAT.md says: {got}\n\
         Edit the docs in src/scene/format.rs, not FORMAT.md's tables, then regenerate them with\n  \
         KINESCOPE_BLESS=1 cargo test --test it format_doc",
        n + 1
    );
}

#[test]
fn documented_defaults_are_the_real_defaults() {
    let items = format_rs();
    let mut errors = Vec::new();
    let mut checked = 0;
    for (key, fields) in field_sets(&items) {
        if template(&key).is_none() {
            errors.push(format!(
                "format_doc has no template scene for {key}: add one"
            ));
            continue;
        }
        for f in fields {
            check_default(&key, f, &mut errors);
            checked += 1;
        }
    }
    assert!(errors.is_empty(), "{}", errors.join("\n"));
    assert!(checked > 80, "only {checked} fields checked");
}

#[test]
fn documented_ranges_are_what_the_loader_accepts() {
    let items = format_rs();
    let types: BTreeSet<String> = items.iter().map(|i| i.name.clone()).collect();
    let mut errors = Vec::new();
    let mut probed = Vec::new();
    for (key, fields) in field_sets(&items) {
        for f in fields {
            if template(&key).is_some() && check_range(&key, f, &types, &mut errors) {
                probed.push(format!("{key}.{}", f.name));
            }
        }
    }
    assert!(errors.is_empty(), "{}", errors.join("\n"));
    // The ranges that quote limits must all have been probed.
    for must in [
        "RenderDesc.width",
        "RenderDesc.samples",
        "RenderDesc.max_depth",
        "RenderDesc.min_weight",
        "RenderDesc.fps",
        "CameraDesc.fov",
        "ShutterDesc.open",
        "MaterialDesc.mirror",
        "MaterialDesc.roughness",
        "MaterialDesc.specular",
        "MaterialDesc.shininess",
        "TextureDesc::Checker.even",
        "LightDesc::Rect.samples",
        "TextureDesc::Noise.octaves",
        "SceneFile.version",
        "CameraDesc.position",
        "CameraDesc.aperture",
        "CameraDesc.focus_distance",
        "LightDesc::Sphere.radius",
        "ShapeDesc::Sphere.radius",
        "TransformDesc.translate",
        "TransformDesc.rotate",
        "MotionDesc.velocity",
        "MotionDesc.angular_velocity",
    ] {
        assert!(probed.iter().any(|p| p == must), "{must} was not probed");
    }
}

#[test]
fn every_limit_is_quoted_by_the_format_docs() {
    let limits_rs = std::fs::read_to_string(root().join("src/scene/limits.rs")).unwrap();
    let format_rs = std::fs::read_to_string(root().join("src/scene/format.rs")).unwrap();
    for line in limits_rs.lines() {
        let Some(rest) = line.strip_prefix("pub const ") else {
            continue;
        };
        let name = rest.split(':').next().unwrap();
        assert!(
            constant(name).is_some(),
            "limits::{name} is not known to format_doc's `constant`"
        );
        assert!(
            format_rs.contains(&format!("[`{name}`]")),
            "limits::{name} is not quoted by any doc in src/scene/format.rs"
        );
    }
}
