//! Helpers shared by the integration tests.

use std::path::Path;
use std::sync::atomic::AtomicBool;

use kinescope::Scene;
use kinescope::film::Film;
use kinescope::math::Vec3A;
use kinescope::render::RayStats;

/// Loads a scene from text (panics with the error: tests want valid scenes here).
pub fn scene(text: &str) -> Scene {
    match kinescope::load_str(text, Path::new("test.ron")) {
        Ok(s) => s,
        Err(e) => panic!("scene failed to load: {e}\n{text}"),
    }
}

/// The error message of loading `text` as `test.ron`.
pub fn load_error(text: &str) -> String {
    match kinescope::load_str(text, Path::new("test.ron")) {
        Ok(_) => panic!("scene loaded but should not have:\n{text}"),
        Err(e) => e.to_string(),
    }
}

/// Renders `frame` of a scene to a film on the current thread pool.
pub fn render(scene: &mut Scene, frame: u32) -> (Film, RayStats) {
    kinescope::pipeline::render_to_film(scene, frame, &AtomicBool::new(false)).expect("render")
}

/// Renders on a dedicated pool of `threads` threads.
pub fn render_threads(scene: &mut Scene, frame: u32, threads: usize) -> (Film, RayStats) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| render(scene, frame))
}

/// Mean of the film over a rectangle of pixels.
pub fn mean(film: &Film, x0: u32, y0: u32, x1: u32, y1: u32) -> Vec3A {
    let mut s = Vec3A::ZERO;
    for y in y0..y1 {
        for x in x0..x1 {
            s += film.get(x, y);
        }
    }
    s / ((x1 - x0) * (y1 - y0)) as f32
}

/// Luminance-ish brightness (channel mean).
pub fn lum(c: Vec3A) -> f32 {
    (c.x + c.y + c.z) / 3.0
}

/// A scene with the given render/camera blocks and list bodies.
pub fn make(render: &str, camera: &str, materials: &str, lights: &str, entities: &str) -> String {
    format!(
        "Scene(\n    version: 1,\n    render: ({render}),\n    camera: ({camera}),\n    materials: [{materials}],\n    lights: [{lights}],\n    entities: [{entities}],\n)\n"
    )
}

/// The pixel containing the projection of world point `p` for a scene's camera.
pub fn project(scene: &Scene, p: Vec3A) -> (u32, u32) {
    let s = &scene.settings;
    let cam = scene.camera.camera(s).at(0.0);
    let d = p - cam.position;
    let z = d.dot(cam.forward);
    let x = d.dot(cam.right) / z / (cam.tan_half_fov * cam.aspect);
    let y = d.dot(cam.up) / z / cam.tan_half_fov;
    let px = (x + 1.0) * 0.5 * s.width as f32;
    let py = (1.0 - y) * 0.5 * s.height as f32;
    (px as u32, py as u32)
}
