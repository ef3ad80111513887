//! Tests of the renderer's lane paths on frames loaded from scene text: the renderer may
//! not name the scene loader (see `tests/it/layers.rs`), so its checks take a snapshot,
//! and these tests make one.

use std::path::Path;

use crate::frame::FrameSnapshot;

/// The snapshot of frame 0 of a scene of one plane (turned, unevenly scaled and moved)
/// of material `material`, seen by a camera of `camera`'s extra fields.
fn plane_frame(camera: &str, material: &str) -> FrameSnapshot {
    let text = format!(
        r#"Scene(version: 1, render: (width: 40, height: 30, samples: 1),
            camera: (position: (0.3, 2.0, 5.0), look_at: (0.0, 0.5, 0.0), {camera}),
            materials: [(name: "m", {material})], lights: [],
            entities: [(name: "floor", shape: Plane(), material: "m",
                transform: (translate: (0.2, -0.3, 0.1), rotate: (20.0, 30.0, -10.0), scale: (1.5, 1.0, 0.6)))])"#
    );
    let mut stage = crate::scene::load_str(&text, Path::new("t.ron")).unwrap();
    stage.snapshot(0).unwrap()
}

const CHECKER: &str = "diffuse: Checker(even: (1, 1, 1), odd: (0, 0, 0), size: 0.4)";

/// A quad's camera differentials in lanes are each lane's, bit for bit: a still pinhole,
/// thin lens and orthographic camera by their closed forms in lanes, a panoramic and a
/// moving camera lane by lane.
#[test]
fn camera_differentials_in_lanes_are_each_rays() {
    for camera in [
        "fov: 50.0",
        "fov: 50.0, aperture: 0.2, focus_distance: 4.0",
        "projection: Orthographic(height: 3.0)",
        "projection: Panoramic",
        "motion: (look_at: (keys: [(time: 0.0, value: (-0.5, 1.0, 0.0)), (time: 0.5, value: (0.5, 1.0, 0.0))]))",
    ] {
        let snap = plane_frame(camera, CHECKER);
        assert_eq!(snap.camera.is_moving(), camera.starts_with("motion"));
        crate::render::check_camera_diffs4(&snap, camera);
    }
}

/// A quad's shading points on a still plane are the one-ray path's, field by field and
/// bit for bit, for a filtered checker, a mirror and a checkered mirror.
#[test]
fn still_quads_make_the_shading_points_of_their_rays() {
    let mut rng = fastrand::Rng::with_seed(0x1234_5678);
    let mut next = move || rng.f32();
    for material in [
        format!("{CHECKER}, mirror: (0.5, 0.5, 0.5)"),
        CHECKER.to_string(),
        "diffuse: Rgb(0.2, 0.2, 0.2), mirror: (0.5, 0.5, 0.5)".to_string(),
    ] {
        let snap = plane_frame("fov: 50.0", &material);
        let compared = crate::render::integrator::check_still_quads(&snap, &mut next);
        assert!(compared > 100, "{material}: {compared} quads");
    }
}
