//! Helpers shared by the integration tests.

use std::path::Path;

use kinescope::film::Film;
use kinescope::math::Vec3A;
use kinescope::pipeline::render_film;
use kinescope::render::RayStats;
use kinescope::{Job, Stage};

/// Loads a scene from text (panics with the error: tests want valid scenes here).
pub fn scene(text: &str) -> Stage {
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

/// Renders `frame` of a scene at its own settings to a film, on the current thread pool
/// (through the frame loop that ships, with an in-memory sink).
pub fn render(stage: &mut Stage, frame: u32) -> (Film, RayStats) {
    render_job(stage, &Job::new(), frame)
}

/// Renders `frame` of a scene as `job` says.
pub fn render_job(stage: &mut Stage, job: &Job, frame: u32) -> (Film, RayStats) {
    let (film, report) = render_film(stage, job, frame).expect("render");
    (film, report.stats)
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
pub fn project(stage: &Stage, p: Vec3A) -> (u32, u32) {
    let s = stage.settings();
    let cam = stage.camera().camera(s.width, s.height).at(0.0);
    let d = p - cam.position;
    let z = d.dot(cam.forward);
    let x = d.dot(cam.right) / z / (cam.tan_half_fov * cam.aspect);
    let y = d.dot(cam.up) / z / cam.tan_half_fov;
    let px = (x + 1.0) * 0.5 * s.width as f32;
    let py = (1.0 - y) * 0.5 * s.height as f32;
    (px as u32, py as u32)
}

/// The placement of the sphere whose object id (place in the scene, from 1) is `object`.
pub fn sphere_of(snap: &kinescope::FrameSnapshot, object: u32) -> &kinescope::motion::Placement {
    &snap
        .geometry
        .spheres
        .iter()
        .find(|s| s.object == object)
        .expect("the sphere")
        .placement
}

/// A number drawn uniformly from `[lo, hi)`: the one thing tests want of `fastrand` that it
/// lacks for floats.
pub trait Range {
    fn range(&mut self, lo: f32, hi: f32) -> f32;
}

impl Range for fastrand::Rng {
    fn range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.f32()
    }
}
