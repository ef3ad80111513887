//! A particle system as a user system of Kinescope's frame schedule: a fountain throws
//! up 100,000 spheres, which fall under gravity and bounce on the floor. The system (in
//! parallel over hecs query batches) integrates each particle to the frame's shutter
//! opening and writes its position and velocity; the built-in systems then blur every
//! sphere along that velocity over the shutter.
//!
//! ```text
//! cargo run --release --example particles                 # 100,000 spheres, 48 frames into out/particles/
//! cargo run --release --example particles -- --count 20000 --frames 0..12 --size 320x180
//! ```

use std::path::PathBuf;
use std::time::Instant;

use clap::Parser;
use kinescope::ecs::components::{Motion, Shape, Transform};
use kinescope::math::Vec3;
use kinescope::pipeline::{Hooks, PngFolder, render_sequence};
use kinescope::{EntitySpec, FrameTime, Job, SystemOrder};

/// Gravity (scene units per second squared).
const GRAVITY: f32 = 9.81;
/// Fraction of the normal speed a bounce keeps.
const RESTITUTION: f32 = 0.72;
/// Where particles wait, under the floor, until they are thrown.
const NOZZLE: Vec3 = Vec3::new(0.0, -1.0, 0.0);
/// Largest integration step (seconds).
const STEP: f32 = 1.0 / 480.0;

#[derive(Parser)]
#[command(about = "Renders a particle system of bouncing spheres with motion blur")]
struct Args {
    /// Particles.
    #[arg(long, default_value_t = 100_000)]
    count: u32,
    /// Frames to render (`0..48`, `1-10`, `0..100:5`).
    #[arg(long, default_value = "0..48")]
    frames: String,
    /// Image size, `WxH`.
    #[arg(long, default_value = "640x360")]
    size: String,
    /// Samples per pixel.
    #[arg(long, default_value_t = 4)]
    spp: u32,
    /// Output folder.
    #[arg(long, default_value = "out/particles")]
    out: PathBuf,
    /// Sampler and particle seed.
    #[arg(long, default_value_t = 7)]
    seed: u64,
}

/// The settings, camera, materials and lights: ordinary scene text.
const SCENE: &str = r#"Scene(
    version: 1,
    render: (width: 640, height: 360, samples: 4, fps: 24, frames: (start: 0, end: 48), max_depth: 3,
             background: (0.55, 0.62, 0.72), ambient: (0.08, 0.08, 0.1)),
    camera: (position: (0, 5.5, 12), look_at: (0, 1.2, 0), fov: 38, shutter: (open: 0, close: 0.5)),
    materials: [
        (name: "floor", diffuse: Checker(even: (0.75, 0.75, 0.72), odd: (0.35, 0.35, 0.38), size: 1)),
        (name: "red", diffuse: Rgb(0.85, 0.15, 0.1), specular: 0.4, shininess: 60),
        (name: "amber", diffuse: Rgb(0.9, 0.55, 0.1), specular: 0.4, shininess: 60),
        (name: "teal", diffuse: Rgb(0.1, 0.6, 0.6), specular: 0.4, shininess: 60),
        (name: "white", diffuse: Rgb(0.85, 0.85, 0.85), specular: 0.4, shininess: 60),
    ],
    lights: [
        Directional(direction: (-0.4, -1, -0.5), intensity: 2.2),
        Point(position: (3, 6, 4), intensity: 45),
    ],
    entities: [(name: "floor", shape: Plane(), material: "floor")],
)"#;

/// A particle's state (the system's own component): where it is and how fast it goes
/// at time `t`; it waits under the floor until `launch`, then leaves the fountain at
/// `throw`.
#[derive(Clone, Copy, Debug)]
struct Particle {
    p: Vec3,
    v: Vec3,
    t: f32,
    radius: f32,
    launch: f32,
    throw: Vec3,
}

impl Particle {
    /// Integrates the particle to time `t` (semi-implicit Euler in steps of at most
    /// [`STEP`], bouncing on the floor).
    fn advance_to(&mut self, t: f32) {
        if self.t < self.launch {
            if t < self.launch {
                self.t = t;
                return;
            }
            self.t = self.launch;
            self.p = Vec3::new(0.0, 0.3 + self.radius, 0.0);
            self.v = self.throw;
        }
        while self.t < t {
            let h = (t - self.t).min(STEP);
            self.v.y -= GRAVITY * h;
            self.p += self.v * h;
            let r = self.radius;
            if self.p.y < r {
                self.p.y = r + (r - self.p.y) * RESTITUTION;
                self.v.y = -self.v.y * RESTITUTION;
                // Friction on the floor.
                self.v.x *= 0.9;
                self.v.z *= 0.9;
            }
            self.t += h;
        }
    }
}

/// A deterministic random number in [0, 1) from a seed and an index (SplitMix64).
fn random(seed: u64, i: u64) -> f32 {
    let mut z = seed ^ i.wrapping_mul(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    ((z ^ (z >> 31)) >> 40) as f32 / (1u64 << 24) as f32
}

/// The particle system: each particle integrated to the shutter opening, its entity
/// placed there and moving at its velocity (velocities run from the authored
/// translation at time 0, hence `p - v · t`).
fn gravity(
    world: &mut kinescope::hecs::World,
    time: &FrameTime,
) -> Result<(), kinescope::SystemError> {
    // Particles are independent: integrate them in parallel over batches of the query
    // (the result does not depend on the thread count).
    kinescope::ecs::par_batches(
        world.query_mut::<(&mut Transform, &mut Motion, &mut Particle)>(),
        |(transform, motion, particle)| {
            particle.advance_to(time.open);
            motion.velocity = particle.v;
            transform.translation = particle.p - particle.v * time.open;
            false
        },
    );
    Ok(())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args = Args::parse();
    let mut stage = kinescope::load_str(SCENE, std::path::Path::new("particles.ron"))?;
    let materials: Vec<u32> = ["red", "amber", "teal", "white"]
        .iter()
        .map(|m| stage.material(m).expect("defined above"))
        .collect();

    // Spawn the particles: thrown up from a fountain at the centre at random times from
    // 1.5 s before the first frame (which then already shows a spray) to 2 s after it.
    let start = Instant::now();
    for i in 0..u64::from(args.count) {
        let r = |k: u64| random(args.seed, i * 8 + k);
        let radius = 0.025 + 0.03 * r(0);
        let angle = std::f32::consts::TAU * r(1);
        let spread = 1.6 * r(2).sqrt();
        let v = Vec3::new(angle.cos() * spread, 6.0 + 3.0 * r(3), angle.sin() * spread);
        let mut particle = Particle {
            p: NOZZLE,
            v: Vec3::ZERO,
            t: -1.5,
            radius,
            launch: -1.5 + 3.5 * r(4),
            throw: v,
        };
        particle.advance_to(0.0);
        let e = stage.spawn(
            EntitySpec::new(format!("particle[{i}]"), Shape::Sphere { radius })
                .with_transform(Transform {
                    translation: particle.p,
                    ..Transform::default()
                })
                .with_material(materials[(i % 4) as usize])
                .with_motion(Motion::linear(particle.v)),
        )?;
        stage.world_mut().insert_one(e, particle)?;
    }
    stage.add_system("gravity", SystemOrder::BeforeAnimate, gravity);
    eprintln!(
        "spawned {} particles in {:.2} s",
        args.count,
        start.elapsed().as_secs_f64()
    );

    let (width, height) = args
        .size
        .split_once('x')
        .and_then(|(w, h)| Some((w.parse().ok()?, h.parse().ok()?)))
        .ok_or("--size is WxH, for example 640x360")?;
    let mut job = Job::new().size(width, height).spp(args.spp);
    job.seed = Some(args.seed);
    job.frames = Some(kinescope::frames::FrameList::parse(&args.frames)?);
    std::fs::create_dir_all(&args.out)?;
    let mut sink = PngFolder::new(&args.out);
    let report = Box::new(|r: &kinescope::pipeline::FrameReport| {
        let s = &r.systems;
        eprintln!(
            "frame {:>3}: particles {:>5.1} ms, animate {:>5.1} ms, bounds {:>5.1} ms, extract {:>5.1} ms, BVH {:>6.1} ms, render {:>7.1} ms -> {}",
            r.frame,
            s.user.as_secs_f64() * 1e3,
            s.animate.as_secs_f64() * 1e3,
            s.bounds.as_secs_f64() * 1e3,
            s.extract.as_secs_f64() * 1e3,
            s.accel.as_secs_f64() * 1e3,
            r.render.as_secs_f64() * 1e3,
            r.path
                .as_deref()
                .map_or("-".into(), |p| p.display().to_string()),
        );
    });
    let hooks = Hooks {
        frame_done: report,
        ..Hooks::default()
    };
    render_sequence(&mut stage, &job, &mut sink, hooks)?;
    Ok(())
}
