//! Bad scene files: every error names the file and line:column (syntax) or the item and
//! field (values), and loading builds nothing.

use crate::util::{load_error, make};

fn with_entity(entity: &str) -> String {
    make(
        "width: 8, height: 8",
        "",
        r#"(name: "red", diffuse: Rgb(0.8, 0.1, 0.1))"#,
        "Point(position: (0, 5, 0))",
        entity,
    )
}

#[test]
fn syntax_error_names_file_line_and_column() {
    // Line 3 is `    render: (width: 8 height: 8),`: the missing comma is at column 23.
    let text = "Scene(\n    version: 1,\n    render: (width: 8 height: 8),\n)\n";
    let e = load_error(text);
    assert!(e.starts_with("test.ron:3:23: "), "{e}");
}

#[test]
fn a_value_of_the_wrong_form_says_how_the_field_is_written() {
    // Line 5 holds the materials, line 6 the lights.
    let texture = "`diffuse` is a texture: Rgb(r, g, b), Checker(even: (r, g, b), \
                   odd: (r, g, b)), Image(path: \"file.png\"), Noise(..), Marble(..) or Wood(..)";
    let e = load_error(&make("", "", r#"(name: "m", diffuse: (1, 0, 0))"#, "", ""));
    assert_eq!(e, format!("test.ron:5:38: Expected identifier: {texture}"));
    // ron's own words here suggest `r#0.8`: the hint replaces them.
    let e = load_error(&make("", "", r#"(name: "m", diffuse:0.8)"#, "", ""));
    assert_eq!(e, format!("test.ron:5:37: {texture}"));
    let e = load_error(&make(
        "",
        "",
        r#"(name: "m", mirror: Rgb(1, 1, 1))"#,
        "",
        "",
    ));
    assert_eq!(
        e,
        "test.ron:5:36: Expected opening `(`: `mirror` is a colour, written (r, g, b)"
    );
    let e = load_error(&make("", "", "", "Point(color: 0.5)", ""));
    assert_eq!(
        e,
        "test.ron:6:26: Expected opening `(`: `color` is a colour, written (r, g, b)"
    );
    // A number where a name goes, elsewhere: ron's words would suggest `r#1`.
    let text = make(
        "",
        "",
        r#"(name: "m", animate: (emission: (1, 0, 0)))"#,
        "",
        "",
    );
    assert_eq!(
        load_error(&text),
        "test.ron:5:50: Found `1` where a name (of a field or a variant) was expected"
    );
    // Whitespace of any width before the name (ron takes U+2028 for a space; a pasted
    // left-to-right mark, U+200E, is not trimmed): no panic, and the same hint.
    let e = load_error(&make(
        "",
        "",
        "(name: \"m\",\u{2028}diffuse: (1, 0, 0))",
        "",
        "",
    ));
    assert_eq!(e, format!("test.ron:5:38: Expected identifier: {texture}"));
    let e = load_error(&make("", "", "(name: \"m\", diffuse\u{200E}: 0.8)", "", ""));
    assert!(e.starts_with("test.ron:5:"), "{e}");
    // A triangle's corner `a` is a point, not a colour.
    let e = load_error(&make(
        "",
        "",
        "",
        "",
        r#"(name: "t", shape: Triangle(a: 0))"#,
    ));
    assert_eq!(e, "test.ron:7:46: Expected opening `(`");
    // Other fields keep the parser's words alone.
    let e = load_error(&make("", "position: 1", "", "", ""));
    assert_eq!(e, "test.ron:4:23: Expected opening `(`");
}

#[test]
fn unknown_field_is_an_error_with_position() {
    let text = "Scene(\n    version: 1,\n    render: (width: 8, colour: 3),\n)\n";
    let e = load_error(text);
    assert!(e.starts_with("test.ron:3:"), "{e}");
    assert!(e.contains("colour"), "{e}");
}

#[test]
fn unknown_shape_kind_is_an_error_with_position() {
    let text = with_entity(r#"(name: "b", shape: Cone(radius: 1.0))"#);
    let e = load_error(&text);
    assert!(e.starts_with("test.ron:7:"), "{e}");
    assert!(e.contains("Cone"), "{e}");
}

#[test]
fn negative_radius_names_the_entity_and_field() {
    let e = load_error(&with_entity(
        r#"(name: "ball", shape: Sphere(radius: -1.0), material: "red")"#,
    ));
    assert_eq!(
        e,
        r#"test.ron: entity "ball": shape.radius: must be positive, got -1"#
    );
}

#[test]
fn non_finite_numbers_are_rejected() {
    let e = load_error(&with_entity(
        r#"(name: "ball", shape: Sphere(radius: 1.0), transform: (translate: (NaN, 0, 0)))"#,
    ));
    assert!(
        e.starts_with(r#"test.ron: entity "ball": transform.translate: must be finite"#),
        "{e}"
    );
    let e = load_error(&with_entity(
        r#"(name: "ball", shape: Sphere(radius: inf))"#,
    ));
    assert_eq!(
        e,
        r#"test.ron: entity "ball": shape.radius: must be a finite number, got inf"#
    );
}

#[test]
fn zero_length_directions_are_rejected() {
    let e = load_error(&with_entity(
        r#"(name: "floor", shape: Plane(normal: (0, 0, 0)))"#,
    ));
    assert_eq!(
        e,
        r#"test.ron: entity "floor": shape.normal: must be a non-zero direction"#
    );
    let text = make("", "", "", "Directional(direction: (0, 0, 0))", "");
    assert_eq!(
        load_error(&text),
        "test.ron: light 0: direction: must be a non-zero direction"
    );
    let text = make("", "position: (1, 2, 3), look_at: (1, 2, 3)", "", "", "");
    assert_eq!(
        load_error(&text),
        "test.ron: camera: look_at: must differ from position"
    );
    let text = make(
        "",
        "position: (0, 5, 0), look_at: (0, 0, 0), up: (0, 1, 0)",
        "",
        "",
        "",
    );
    assert_eq!(
        load_error(&text),
        "test.ron: camera: up: must not be parallel to the view direction"
    );
}

#[test]
fn degenerate_triangles_are_rejected() {
    let e = load_error(&with_entity(
        r#"(name: "sliver", shape: Triangle(a: (0, 0, 0), b: (1, 1, 1), c: (2, 2, 2)))"#,
    ));
    assert_eq!(
        e,
        r#"test.ron: entity "sliver": shape: triangle is degenerate (zero area)"#
    );
    let e = load_error(&with_entity(
        r#"(name: "m", shape: Mesh(positions: [(0, 0, 0), (1, 0, 0), (0, 1, 0)], triangles: [(0, 1, 2), (0, 1, 1)]))"#,
    ));
    assert_eq!(
        e,
        r#"test.ron: entity "m": shape: triangle 1 is degenerate (zero area)"#
    );
    let e = load_error(&with_entity(
        r#"(name: "m", shape: Mesh(positions: [(0, 0, 0), (1, 0, 0), (0, 1, 0)], triangles: [(0, 1, 3)]))"#,
    ));
    assert_eq!(
        e,
        r#"test.ron: entity "m": shape: triangle 0 refers to vertex 3, but there are only 3 vertices"#
    );
}

#[test]
fn a_mesh_s_bad_normal_or_uv_is_named_as_one() {
    let mesh = |extra: &str| {
        with_entity(&format!(
            r#"(name: "m", shape: Mesh(positions: [(0, 0, 0), (1, 0, 0), (0, 1, 0)], triangles: [(0, 1, 2)]{extra}))"#
        ))
    };
    assert_eq!(
        load_error(&mesh(", normals: [(0, 0, 1), (0, 0, 1), (0, 0, 0)]")),
        r#"test.ron: entity "m": shape: the normal of vertex 2 is not a direction (zero, NaN or infinite)"#
    );
    // A pair is shown as a pair.
    assert_eq!(
        load_error(&mesh(", uvs: [(0, 0), (NaN, 0), (1, 1)]")),
        r#"test.ron: entity "m": shape.uvs[1]: must be finite, got [NaN, 0.0]"#
    );
    assert_eq!(
        load_error(&mesh(", uvs: [(0, 0), (1e38, 0), (1, 1)]")),
        r#"test.ron: entity "m": shape.uvs[1]: [1e38, 0.0] is outside the working range: components must be within ±1e6"#
    );
}

#[test]
fn absurd_material_coefficients_are_refused() {
    let with_material = |m: &str| {
        make(
            "width: 8, height: 8",
            "",
            &format!(r#"(name: "m", {m})"#),
            "",
            r#"(name: "s", shape: Sphere(), material: "m")"#,
        )
    };
    assert_eq!(
        load_error(&with_material("specular: 1e38")),
        r#"test.ron: material "m": specular: must be in 0..=1000, got 1e38"#
    );
    assert_eq!(
        load_error(&with_material("shininess: 1e30")),
        r#"test.ron: material "m": shininess: must be <= 1e6, got 1e30"#
    );
    assert_eq!(
        load_error(&with_material("diffuse: Rgb(1e30, 0, 0)")),
        r#"test.ron: material "m": diffuse: components must be <= 1000, got [1e30, 0.0, 0.0]"#
    );
    assert_eq!(
        load_error(&with_material(
            "diffuse: Checker(even: (1, 1, 1), odd: (2000, 0, 0))"
        )),
        r#"test.ron: material "m": diffuse.odd: components must be <= 1000, got [2000.0, 0.0, 0.0]"#
    );
}

#[test]
fn undefined_material_names_entity_and_lists_known_ones() {
    let e = load_error(&with_entity(
        r#"(name: "ball", shape: Sphere(radius: 1.0), material: "blue")"#,
    ));
    assert_eq!(
        e,
        r#"test.ron: entity "ball": material: no material named "blue" (defined: "red")"#
    );
}

#[test]
fn resolution_zero_or_absurd_is_rejected() {
    let e = load_error(&make("width: 0", "", "", "", ""));
    assert_eq!(e, "test.ron: render: width: must be in 1..=16384, got 0");
    let e = load_error(&make("height: 100000", "", "", "", ""));
    assert_eq!(
        e,
        "test.ron: render: height: must be in 1..=16384, got 100000"
    );
    let e = load_error(&make("samples: 0", "", "", "", ""));
    assert_eq!(e, "test.ron: render: samples: must be in 1..=65536, got 0");
}

#[test]
fn empty_frame_range_is_rejected() {
    let e = load_error(&make("frames: (start: 5, end: 5)", "", "", "", ""));
    assert_eq!(e, "test.ron: render: frames: frame range 5..5 is empty");
}

#[test]
fn other_invalid_values() {
    let e = load_error(&make("", "", r#"(name: "g", transparency: 1.5)"#, "", ""));
    assert_eq!(
        e,
        r#"test.ron: material "g": transparency: must be in 0..=1, got 1.5"#
    );
    let e = load_error(&with_entity(
        r#"(name: "flat", shape: Sphere(), transform: (scale: (1, 0, 1)))"#,
    ));
    assert!(
        e.starts_with(r#"test.ron: entity "flat": transform.scale: components must be non-zero"#),
        "{e}"
    );
    let e = load_error(&with_entity(
        r#"(name: "b", shape: Box(min: (0, 0, 0), max: (1, 0, 1)))"#,
    ));
    assert!(
        e.starts_with(r#"test.ron: entity "b": shape: box max"#),
        "{e}"
    );
    let e = load_error(&with_entity(
        r#"(name: "a", shape: Sphere()), (name: "a", shape: Sphere())"#,
    ));
    assert_eq!(e, r#"test.ron: entity "a": name: defined twice"#);
    let e = load_error("Scene(version: 2)");
    assert_eq!(
        e,
        "test.ron: scene: version: unsupported version 2 (this build reads version 1)"
    );
    let e = load_error(&make("", "shutter: (open: 0.6, close: 0.2)", "", "", ""));
    assert_eq!(
        e,
        "test.ron: camera: shutter: close (0.2) must not be before open (0.6)"
    );
}

#[test]
fn missing_file_names_the_path() {
    let e = kinescope::load_file(std::path::Path::new("no/such/scene.ron"))
        .err()
        .unwrap()
        .to_string();
    assert!(e.starts_with("no/such/scene.ron: "), "{e}");
}

#[test]
fn keyframe_and_area_light_errors_name_the_field() {
    let e = load_error(&with_entity(
        r#"(name: "k", shape: Sphere(), motion: (translate: (keys: [(time: 1, value: (0, 0, 0)), (time: 1, value: (1, 0, 0))])))"#,
    ));
    assert_eq!(
        e,
        r#"test.ron: entity "k": motion.translate.keys[1].time: key times must increase, got 1 after 1"#
    );
    let e = load_error(&with_entity(
        r#"(name: "k", shape: Sphere(), motion: (scale: (keys: [])))"#,
    ));
    assert_eq!(
        e,
        r#"test.ron: entity "k": motion.scale: a track needs at least one key"#
    );
    let e = load_error(&make(
        "",
        "",
        "",
        "Rect(position: (0, 3, 0), size: (0, 1))",
        "",
    ));
    assert_eq!(e, "test.ron: light 0: size: must be positive, got 0");
    let e = load_error(&make(
        "",
        "",
        "",
        "Sphere(position: (0, 3, 0), radius: 1, samples: 0)",
        "",
    ));
    assert_eq!(e, "test.ron: light 0: samples: must be in 1..=1024, got 0");
    let e = load_error(&make(
        "",
        "",
        r#"(name: "m", mirror: (1, 1, 1), roughness: 2)"#,
        "",
        "",
    ));
    assert_eq!(
        e,
        r#"test.ron: material "m": roughness: must be in 0..=1, got 2"#
    );
}

#[test]
fn fps_must_be_reasonable() {
    let e = load_error(&make("fps: 1e-39", "", "", "", ""));
    assert_eq!(
        e,
        "test.ron: render: fps: must be in 0.001..=10000, got 1e-39"
    );
}
