//! `kinescope bench`: a standard suite on scenes generated in code (deterministic), timing
//! every system per frame through the frame loop that ships (`render_sequence`, with a
//! discarding sink), plus ray passes by kind (camera, shadow, bounce) on one thread, next
//! to raw obvhs tracing the very same rays over the same triangles.

use std::num::NonZeroUsize;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

mod chart;
mod dump;

pub use chart::{svg, write_svg};

use obvhs::BvhBuildParams;
use obvhs::cwbvh::builder::build_cwbvh_from_tris;
use obvhs::triangle::Triangle;
use serde::{Deserialize, Serialize};

use crate::accel::{Geometry, Occluder, TreeUpdate};
use crate::ecs::Stage;
use crate::error::{Error, Result};
use crate::frame::FrameSnapshot;
use crate::job::{Job, thread_pool};
use crate::math::{Ray, Vec2, Vec3A, bvh_ray, offset_ray_origin, orthonormal_basis};
use crate::pipeline::{Discard, FrameReport, Hooks, render_sequence};
use crate::sampling::sampler::hash;
use crate::scene::procedural::{icosphere_field, moving_spheres};

/// Options of `kinescope bench`.
#[derive(Clone, Debug, Default)]
pub struct BenchOptions {
    /// Small sizes, for a CI smoke run.
    pub quick: bool,
    /// Write machine-readable results here.
    pub json: Option<PathBuf>,
    /// Worker threads for the frame renders and the mesh BVH build (default: all cores).
    pub threads: Option<NonZeroUsize>,
    /// Only the moving-sphere scenes, at these counts.
    pub entities: Option<Vec<usize>>,
}

/// Per-frame averages for one scene.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CaseResult {
    /// Scene name.
    pub scene: String,
    /// Entities.
    pub entities: usize,
    /// Triangles (instances counted each time).
    pub triangles: usize,
    /// Image size and samples.
    pub resolution: String,
    /// Building the scene, mesh BVHs included (first frame only), ms.
    pub build_ms: f64,
    /// animate system, ms per frame.
    pub animate_ms: f64,
    /// bounds system, ms per frame.
    pub bounds_ms: f64,
    /// extract system, ms per frame.
    pub extract_ms: f64,
    /// Top-level BVH build, ms per frame.
    pub tlas_ms: f64,
    /// Mean top-level BVH time of the frames that built it from scratch.
    #[serde(default)]
    pub tlas_build_ms: f64,
    /// Mean top-level BVH time of the frames that refitted the kept tree (0 if none did).
    #[serde(default)]
    pub tlas_refit_ms: f64,
    /// Frames that refitted the kept tree (of `frames`).
    #[serde(default)]
    pub refits: u32,
    /// Frames measured.
    #[serde(default)]
    pub frames: u32,
    /// Rendering the snapshot, ms per frame.
    pub render_ms: f64,
    /// Rays per frame by kind.
    pub camera_rays: u64,
    /// Shadow rays per frame.
    pub shadow_rays: u64,
    /// Reflection rays per frame.
    pub reflection_rays: u64,
    /// Refraction rays per frame.
    pub refraction_rays: u64,
    /// Million rays per second of render time (all kinds).
    pub mrays_per_s: f64,
    /// Frames per second of the whole loop (systems + render).
    pub fps: f64,
    /// Peak resident memory of the process so far, MiB.
    pub peak_mib: f64,
}

/// One ray kind traced alone, on one thread.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PassResult {
    /// Scene name.
    pub scene: String,
    /// `camera`, `shadow` or `bounce`.
    pub kind: String,
    /// Rays traced.
    pub rays: u64,
    /// Kinescope (top-level BVH, instance transform, mesh BVH), Mrays/s.
    pub kinescope_mrays: f64,
    /// Raw obvhs on the same rays and triangles (world space, one CWBVH), Mrays/s.
    pub obvhs_mrays: Option<f64>,
}

/// A mesh built as the product builds it ([`Mesh::new`](crate::geometry::Mesh::new):
/// validation, the triangles' boxes, the eight-wide BVH and its triangle blocks).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BuildResult {
    /// Scene name.
    pub scene: String,
    /// Triangles.
    pub triangles: usize,
    /// Builds timed on the bench's threads.
    pub builds: usize,
    /// Fastest of them, ms.
    pub best_ms: f64,
    /// Slowest of them, ms.
    pub worst_ms: f64,
    /// One build on one thread, ms.
    pub one_thread_ms: f64,
}

/// Builds timed on all threads per [`BuildResult`] (as the Embree peer does).
pub const BUILDS: usize = 5;

/// Everything `kinescope bench` measured.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BenchReport {
    /// The commit the kinescope binary was built from.
    pub commit: String,
    /// CPU model.
    pub cpu: String,
    /// Threads used for frame renders and the mesh BVH build.
    pub threads: usize,
    /// Whether `--quick` was used.
    pub quick: bool,
    /// Per-scene results.
    pub cases: Vec<CaseResult>,
    /// Per-kind ray passes.
    pub passes: Vec<PassResult>,
    /// Mesh BVH builds (none in reports written before they were measured).
    #[serde(default)]
    pub builds: Vec<BuildResult>,
    /// Scaling probe: a trivially parallel loop's speed-up on all threads vs one.
    pub probe_speedup: f64,
    /// The showcase's speed-up on all threads vs one.
    pub showcase_speedup: f64,
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

/// Peak resident set size of this process (VmHWM), MiB.
pub fn peak_memory_mib() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines().find(|l| l.starts_with("VmHWM:")).and_then(|l| {
                l.split_whitespace()
                    .nth(1)
                    .and_then(|k| k.parse::<f64>().ok())
            })
        })
        .map_or(0.0, |kb| kb / 1024.0)
}

fn cpu_model() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_else(|| "unknown".into())
}

/// Renders `frames` frames of `stage` through the frame loop (results discarded) and
/// averages what the frame reports hold.
pub fn run_case(
    name: &str,
    mut stage: Stage,
    build: Duration,
    job: &Job,
    frames: u32,
) -> Result<CaseResult> {
    let mut job = job.clone();
    job.frames = Some(crate::frames::FrameList::range(0..frames));
    let settings = job.settings(&stage)?;
    let start = Instant::now();
    let reports = render_sequence(&mut stage, &job, &mut Discard, Hooks::default())?;
    let elapsed = start.elapsed();
    let n = reports.len().max(1);
    let mean = |f: &dyn Fn(&FrameReport) -> Duration| {
        ms(reports.iter().map(f).sum::<Duration>()) / n as f64
    };
    let rays = |f: &dyn Fn(&FrameReport) -> u64| reports.iter().map(f).sum::<u64>() / n as u64;
    let render_ms = mean(&|r| r.render);
    let total_rays: u64 = reports.iter().map(|r| r.stats.total()).sum();
    let summary = stage.summary();
    Ok(CaseResult {
        scene: name.into(),
        entities: summary.entities,
        triangles: summary.triangles,
        resolution: format!(
            "{}x{} {} spp",
            settings.width, settings.height, settings.spp
        ),
        build_ms: ms(build),
        animate_ms: mean(&|r| r.systems.animate),
        bounds_ms: mean(&|r| r.systems.bounds),
        extract_ms: mean(&|r| r.systems.extract),
        tlas_ms: mean(&|r| r.systems.accel),
        tlas_build_ms: mean_of(&reports, false),
        tlas_refit_ms: mean_of(&reports, true),
        refits: reports
            .iter()
            .filter(|r| matches!(r.systems.tree, TreeUpdate::Refit { .. }))
            .count() as u32,
        frames: reports.len() as u32,
        render_ms,
        camera_rays: rays(&|r| r.stats.camera),
        shadow_rays: rays(&|r| r.stats.shadow),
        reflection_rays: rays(&|r| r.stats.reflection),
        refraction_rays: rays(&|r| r.stats.refraction),
        mrays_per_s: total_rays as f64 / (render_ms * n as f64 / 1e3) / 1e6,
        fps: reports.len() as f64 / elapsed.as_secs_f64(),
        peak_mib: peak_memory_mib(),
    })
}

/// Mean top-level BVH time of the frames of `reports` that refitted the kept tree
/// (`refit`) or built one (0 if there are none).
fn mean_of(reports: &[FrameReport], refit: bool) -> f64 {
    let times: Vec<Duration> = reports
        .iter()
        .filter(|r| matches!(r.systems.tree, TreeUpdate::Refit { .. }) == refit)
        .map(|r| r.systems.accel)
        .collect();
    if times.is_empty() {
        0.0
    } else {
        ms(times.iter().sum::<Duration>()) / times.len() as f64
    }
}

/// Camera rays through pixel centres (pinhole), and the shadow and cosine-bounce rays
/// from their hit points: the ray sets of the per-kind passes.
pub struct RaySets {
    /// Camera rays.
    pub camera: Vec<Ray>,
    /// Shadow rays towards the first light.
    pub shadow: Vec<Ray>,
    /// One cosine-distributed bounce per hit.
    pub bounce: Vec<Ray>,
}

/// Builds the ray sets for `snap` at `width` x `height`.
pub fn ray_sets(snap: &FrameSnapshot, width: u32, height: u32) -> RaySets {
    let cam = snap.camera.at(snap.time_open);
    let mut cam = cam;
    cam.aspect = width as f32 / height as f32;
    let mut sets = RaySets {
        camera: Vec::with_capacity((width * height) as usize),
        shadow: Vec::new(),
        bounce: Vec::new(),
    };
    let light_dir = snap
        .lights
        .first()
        .map(|l| l.light.sample(Vec3A::ZERO, Vec2::ZERO));
    for y in 0..height {
        for x in 0..width {
            let film = Vec2::new(
                (x as f32 + 0.5) / width as f32,
                (y as f32 + 0.5) / height as f32,
            );
            let mut ray = cam.generate_ray(film, Vec2::splat(0.5), snap.time_open);
            ray.time = snap.time_open;
            sets.camera.push(ray);
            let Some(hit) = snap.geometry.intersect(&ray) else {
                continue;
            };
            let s = snap.geometry.surface(&ray, &hit);
            let n = if s.n_geom.dot(ray.dir) < 0.0 {
                s.n_geom
            } else {
                -s.n_geom
            };
            let o = offset_ray_origin(s.p, n);
            if let Some(l) = light_dir {
                let ls = snap.lights[0].light.sample(o, Vec2::ZERO);
                let wi = if l.distance.is_infinite() {
                    l.wi
                } else {
                    ls.wi
                };
                if wi.dot(n) > 0.0 {
                    sets.shadow.push(Ray {
                        origin: o,
                        dir: wi,
                        time: ray.time,
                        t_max: ls.distance,
                    });
                }
            }
            let h = hash(x.wrapping_mul(7919) ^ hash(y));
            let u = Vec2::new((h >> 16) as f32 / 65536.0, (h & 0xffff) as f32 / 65536.0);
            let (r, phi) = (u.x.sqrt(), std::f32::consts::TAU * u.y);
            let (t, b) = orthonormal_basis(n);
            let d = t * (r * phi.cos()) + b * (r * phi.sin()) + n * (1.0 - u.x).max(0.0).sqrt();
            sets.bounce.push(Ray::new(o, d, ray.time));
        }
    }
    sets
}

fn time_rays(rays: &[Ray], mut f: impl FnMut(&Ray) -> bool) -> (f64, u64) {
    let start = Instant::now();
    let mut hits = 0u64;
    for r in rays {
        hits += f(r) as u64;
    }
    (
        rays.len() as f64 / start.elapsed().as_secs_f64() / 1e6,
        hits,
    )
}

/// Traces each ray set alone through Kinescope's geometry (and, when `triangles` are
/// given, through raw obvhs over them), one thread, and checks both agree on hits.
pub fn ray_passes(
    name: &str,
    geom: &Geometry,
    sets: &RaySets,
    triangles: Option<&[Triangle]>,
) -> Vec<PassResult> {
    let raw = triangles.map(|tris| {
        let bvh = build_cwbvh_from_tris(
            tris,
            BvhBuildParams::medium_build(),
            &mut Duration::default(),
        );
        let ordered: Vec<Triangle> = bvh
            .primitive_indices
            .iter()
            .map(|&i| tris[i as usize])
            .collect();
        (bvh, ordered)
    });
    let mut out = Vec::new();
    for (kind, rays, closest) in [
        ("camera", &sets.camera, true),
        ("bounce", &sets.bounce, true),
        ("shadow", &sets.shadow, false),
    ] {
        let (kinescope, hits) = if closest {
            time_rays(rays, |r| geom.intersect(r).is_some())
        } else {
            let mut cache = Occluder::NONE;
            time_rays(rays, |r| geom.occluded(r, &mut cache))
        };
        let obvhs_mrays = raw.as_ref().map(|(bvh, tris)| {
            let (rate, raw_hits) = if closest {
                time_rays(rays, |r| {
                    let mut hit = obvhs::ray::RayHit::none();
                    bvh.ray_traverse(bvh_ray(r.origin, r.dir, r.t_max), &mut hit, |ray, i| {
                        tris[i].intersect(ray)
                    })
                })
            } else {
                time_rays(rays, |r| {
                    !bvh.ray_traverse_miss(bvh_ray(r.origin, r.dir, r.t_max), |ray, i| {
                        tris[i].intersect(ray)
                    })
                })
            };
            // Same rays, same triangles: the hit counts agree up to edge-case rays.
            debug_assert!(
                hits.abs_diff(raw_hits) <= rays.len() as u64 / 1000 + 1,
                "{kind}: {hits} vs {raw_hits}"
            );
            rate
        });
        out.push(PassResult {
            scene: name.into(),
            kind: kind.into(),
            rays: rays.len() as u64,
            kinescope_mrays: kinescope,
            obvhs_mrays,
        });
    }
    // Camera rays four at a time (neighbouring pixels of a row, as the renderer traces
    // them), and eight at a time as Embree's packets (AVX2 where the CPU has it); shadow
    // rays likewise (those of neighbouring hits); each against the same raw obvhs
    // single-ray figure.
    let count =
        |h: &[Option<crate::accel::SceneHit>]| h.iter().filter(|h| h.is_some()).count() as u32;
    let hit = |r: &Ray| geom.intersect(r).is_some();
    let blocked = |r: &Ray| geom.occluded(r, &mut { Occluder::NONE });
    let simd = crate::cpu::simd().name();
    let passes = [
        (
            "camera x4".to_string(),
            0,
            packet_pass(&sets.camera, |q: &[Ray; 4]| count(&geom.intersect4(q)), hit),
        ),
        (
            format!("camera x8 {simd}"),
            0,
            packet_pass(&sets.camera, |q: &[Ray; 8]| count(&geom.intersect8(q)), hit),
        ),
        (
            "shadow x4".to_string(),
            2,
            packet_pass(
                &sets.shadow,
                |q: &[Ray; 4]| geom.occluded4(q).count_ones(),
                blocked,
            ),
        ),
        (
            format!("shadow x8 {simd}"),
            2,
            packet_pass(
                &sets.shadow,
                |q: &[Ray; 8]| geom.occluded8(q).count_ones(),
                blocked,
            ),
        ),
    ];
    for (kind, single, (rays, mrays)) in passes {
        out.push(PassResult {
            scene: name.into(),
            kind,
            rays,
            kinescope_mrays: mrays,
            obvhs_mrays: out[single].obvhs_mrays,
        });
    }
    out
}

/// Traces `rays` in packets of `N` consecutive rays with `trace`, which counts the
/// packet's hits: the rays traced and the rate in Mrays/s (checked, in debug builds, to
/// count as many hits as `single` ray by ray).
fn packet_pass<const N: usize>(
    rays: &[Ray],
    trace: impl Fn(&[Ray; N]) -> u32,
    single: impl Fn(&Ray) -> bool,
) -> (u64, f64) {
    let n = rays.len() / N * N;
    let start = Instant::now();
    let mut hits = 0u64;
    for q in rays[..n].chunks_exact(N) {
        hits += trace(q.try_into().expect("chunks of N")) as u64;
    }
    let rate = n as f64 / start.elapsed().as_secs_f64() / 1e6;
    debug_assert_eq!(hits, rays[..n].iter().filter(|r| single(r)).count() as u64);
    (n as u64, rate)
}

/// Times [`Mesh::new`](crate::geometry::Mesh::new) over `positions` and `triangles`
/// (flat shaded, no texture coordinates): [`BUILDS`] builds on `job`'s pool, then one
/// on one thread. Each build gets its own copy of the data, made before its clock
/// starts; each mesh is freed after it stops.
fn time_builds(
    name: &str,
    positions: &[Vec3A],
    triangles: &[[u32; 3]],
    job: &Job,
) -> Result<BuildResult> {
    let build = || -> Result<f64> {
        let (p, t) = (positions.to_vec(), triangles.to_vec());
        let start = Instant::now();
        let mesh = crate::geometry::Mesh::new(p, Vec::new(), Vec::new(), t)
            .map_err(|e| Error::Internal(format!("the bench mesh: {e}")))?;
        let time = ms(start.elapsed());
        drop(mesh);
        Ok(time)
    };
    let times = (0..BUILDS)
        .map(|_| job.install(build))
        .collect::<Result<Vec<f64>>>()?;
    let one = thread_pool(Some(NonZeroUsize::MIN))?;
    Ok(BuildResult {
        scene: name.into(),
        triangles: triangles.len(),
        builds: times.len(),
        best_ms: times.iter().copied().fold(f64::INFINITY, f64::min),
        worst_ms: times.iter().copied().fold(0.0, f64::max),
        one_thread_ms: one.install(build)?,
    })
}

/// World-space triangles of a snapshot whose instances are all static meshes.
fn world_triangles(snap: &FrameSnapshot) -> Vec<Triangle> {
    let mut tris = Vec::new();
    for inst in &snap.geometry.meshes {
        let m = &inst.shape;
        let (_, w) = inst.placement.matrices(snap.time_open);
        for t in &m.triangles {
            let [v0, v1, v2] = t.map(|k| w.transform_point3a(m.positions[k as usize]));
            tris.push(Triangle { v0, v1, v2 });
        }
    }
    tris
}

/// `kinescope bench --dump DIR`: writes the ray-pass scenes (`instanced/`, `one-mesh/`)
/// with their triangles, rays and Kinescope's hits into `dir` (see `dump.rs` for the
/// format); returns the folders written with their triangle and ray counts.
pub fn dump(dir: &Path, quick: bool) -> Result<Vec<(PathBuf, usize, usize)>> {
    let subdiv = if quick { 3 } else { 5 };
    let (pw, ph) = if quick { (320, 180) } else { (1920, 1080) };
    let mut written = Vec::new();
    for (instanced, slug) in [(true, "instanced"), (false, "one-mesh")] {
        let mut stage = icosphere_field(subdiv, instanced, 640, 360, 1)?;
        let settings = stage.settings().clone();
        let (snap, _) = stage.run_frame(0, &settings)?;
        let sets = ray_sets(&snap, pw, ph);
        let tris = world_triangles(&snap);
        let out = dir.join(slug);
        dump::dump_scene(&out, &snap.geometry, &tris, &sets)?;
        let rays = sets.camera.len() + sets.bounce.len() + sets.shadow.len();
        written.push((out, tris.len(), rays));
    }
    Ok(written)
}

/// A trivially parallel loop: its speed-up tells how much of the second core is there.
fn probe(threads: usize) -> Result<f64> {
    use rayon::prelude::*;
    let work = |pool: &rayon::ThreadPool| {
        let start = Instant::now();
        let s: u64 = pool.install(|| {
            (0..64u32)
                .into_par_iter()
                .map(|i| (0..400_000u32).fold(i, |a, b| hash(a ^ b)) as u64)
                .sum()
        });
        std::hint::black_box(s);
        start.elapsed().as_secs_f64()
    };
    let one = thread_pool(Some(NonZeroUsize::MIN))?;
    let all = thread_pool(NonZeroUsize::new(threads))?;
    Ok(work(&one) / work(&all))
}

/// The showcase (small in quick mode), as `kinescope` renders it.
fn showcase(quick: bool) -> Result<(Stage, Job)> {
    let stage =
        crate::scene::load_str(crate::scene::SHOWCASE, std::path::Path::new("showcase.ron"))?;
    let job = if quick {
        Job::new().size(160, 90).spp(4)
    } else {
        Job::new()
    };
    Ok((stage, job))
}

fn showcase_speedup(threads: usize, quick: bool) -> Result<f64> {
    let time = |n: usize| -> Result<f64> {
        let (mut stage, job) = showcase(quick)?;
        let threads = NonZeroUsize::new(n).unwrap_or(NonZeroUsize::MIN);
        let job = job.frame(0)?.threads(threads)?;
        let reports = render_sequence(&mut stage, &job, &mut Discard, Hooks::default())?;
        Ok(reports.iter().map(|r| r.render.as_secs_f64()).sum())
    };
    Ok(time(1)? / time(threads)?)
}

/// Runs the suite, printing progress to stderr; returns the report.
pub fn run(opts: &BenchOptions) -> Result<BenchReport> {
    let job = Job {
        pool: Some(std::sync::Arc::new(thread_pool(opts.threads)?)),
        ..Job::new()
    };
    let n_threads = job.thread_count();
    let q = opts.quick;
    let (w, h) = if q { (160, 90) } else { (640, 360) };
    let frames = if q { 2 } else { 3 };
    let sphere_counts: &[usize] = match &opts.entities {
        Some(list) => list,
        None if q => &[1_000, 10_000],
        None => &[1_000, 10_000, 100_000, 1_000_000],
    };
    let subdiv = if q { 3 } else { 5 };
    let mut cases = Vec::new();
    let mut passes = Vec::new();
    let mut builds = Vec::new();
    for &n in sphere_counts {
        eprintln!("bench: {n} moving spheres");
        let start = Instant::now();
        let stage = job.install(|| moving_spheres(n, w, h, 1))?;
        let name = format!("spheres {n}");
        cases.push(run_case(&name, stage, start.elapsed(), &job, frames)?);
    }
    let only_spheres = opts.entities.is_some();
    for instanced in [true, false].into_iter().filter(|_| !only_spheres) {
        let name = if instanced {
            "icospheres (instanced)"
        } else {
            "icospheres (one mesh)"
        };
        eprintln!("bench: {name}");
        let start = Instant::now();
        let stage = job.install(|| icosphere_field(subdiv, instanced, w, h, 1))?;
        let build = start.elapsed();
        cases.push(run_case(name, stage, build, &job, frames)?);
        // The per-kind ray passes read a snapshot of the same scene, on one thread.
        let mut probe = job.install(|| icosphere_field(subdiv, instanced, w, h, 1))?;
        let settings = probe.settings().clone();
        let (snap, _) = job.install(|| probe.run_frame(0, &settings))?;
        let (pw, ph) = if q { (320, 180) } else { (1920, 1080) };
        let sets = ray_sets(&snap, pw, ph);
        let tris = world_triangles(&snap);
        passes.extend(ray_passes(name, &snap.geometry, &sets, Some(&tris)));
        if !instanced {
            // The mesh's own data; the rays and the snapshot go first, so that the
            // builds do not raise the peak memory the rows after report.
            let mesh = &snap
                .geometry
                .meshes
                .first()
                .ok_or_else(|| Error::Internal(format!("{name}: the bench scene has no mesh")))?
                .shape;
            let (positions, triangles) = (mesh.positions.clone(), mesh.triangles.clone());
            drop((sets, tris, snap, probe));
            eprintln!("bench: mesh BVH build");
            builds.push(time_builds(name, &positions, &triangles, &job)?);
        }
    }
    if !only_spheres {
        eprintln!("bench: showcase");
        let start = Instant::now();
        let (stage, showcase_job) = showcase(q)?;
        let showcase_job = Job {
            pool: job.pool.clone(),
            ..showcase_job
        };
        cases.push(run_case(
            "showcase",
            stage,
            start.elapsed(),
            &showcase_job,
            frames,
        )?);
        eprintln!("bench: scaling");
    }
    let report = BenchReport {
        commit: crate::COMMIT.to_string(),
        cpu: cpu_model(),
        threads: n_threads,
        quick: q,
        cases,
        passes,
        builds,
        probe_speedup: if only_spheres { 0.0 } else { probe(n_threads)? },
        showcase_speedup: if only_spheres {
            0.0
        } else {
            showcase_speedup(n_threads, q)?
        },
    };
    if let Some(path) = &opts.json {
        write_json(&report, path)?;
    }
    Ok(report)
}

/// Writes `report` as JSON at `path`, atomically.
pub fn write_json(report: &BenchReport, path: &Path) -> Result<()> {
    let text = serde_json::to_string_pretty(report).map_err(|e| Error::Report(e.to_string()))?;
    crate::output::write_atomic(path, text.as_bytes())
}

/// Reads a report written by [`write_json`] (`kinescope bench --json`).
pub fn read_json(path: &Path) -> Result<BenchReport> {
    let bytes = crate::scene::load::read_bounded(path, crate::scene::DEFAULT_MAX_FILE_BYTES)
        .map_err(|e| Error::io(path, e))?;
    let text = String::from_utf8_lossy(&bytes);
    serde_json::from_str(&text).map_err(|e| Error::Report(format!("{}: {e}", path.display())))
}

/// The marker lines around the figures in a Markdown document.
pub const MARKERS: [&str; 2] = ["<!-- bench:begin -->", "<!-- bench:end -->"];

/// `doc` with the text between its bench marker lines (each marker alone on its line)
/// replaced by `report`'s table, the markers kept; an error if they are missing or out of
/// order.
pub fn update_markdown(doc: &str, report: &BenchReport) -> std::result::Result<String, String> {
    let [begin, end] = MARKERS;
    // Byte offset of the start of the first line that is exactly `marker`.
    let line = |marker: &str| {
        let mut at = 0;
        doc.split_inclusive('\n').find_map(|l| {
            let start = at;
            at += l.len();
            (l.trim_end() == marker).then_some(start)
        })
    };
    let (Some(b), Some(e)) = (line(begin), line(end)) else {
        return Err(format!(
            "no {begin} ... {end} block (each marker alone on a line)"
        ));
    };
    if e < b {
        return Err(format!("{end} comes before {begin}"));
    }
    let head = &doc[..b + begin.len()];
    Ok(format!(
        "{head}\n```text\n{}```\n{}",
        table(report),
        &doc[e..]
    ))
}

/// Rewrites the bench block of the Markdown file at `path` with `report`, atomically.
pub fn write_markdown(report: &BenchReport, path: &Path) -> Result<()> {
    let doc = crate::scene::load::read_bounded(path, crate::scene::DEFAULT_MAX_FILE_BYTES)
        .map_err(|e| Error::io(path, e))
        .and_then(|b| {
            String::from_utf8(b)
                .map_err(|_| Error::Usage(format!("{}: not UTF-8 text", path.display())))
        })?;
    let text = update_markdown(&doc, report)
        .map_err(|msg| Error::Report(format!("{}: {msg}", path.display())))?;
    crate::output::write_atomic(path, text.as_bytes())
}

/// The report as a readable table.
pub fn table(r: &BenchReport) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "kinescope bench  commit {}  cpu {}  threads {}{}",
        &r.commit[..r.commit.len().min(12)],
        r.cpu,
        r.threads,
        if r.quick { "  (quick)" } else { "" }
    );
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "{:<24} {:>9} {:>9} {:>9} {:>8} {:>8} {:>8} {:>8} {:>9} {:>8} {:>8} {:>8} {:>8} {:>7} {:>6} {:>7}",
        "scene",
        "entities",
        "tris",
        "build ms",
        "anim ms",
        "bound ms",
        "extr ms",
        "tlas ms",
        "render ms",
        "camera",
        "shadow",
        "reflect",
        "refract",
        "Mray/s",
        "fps",
        "MiB"
    );
    for c in &r.cases {
        let _ = writeln!(
            s,
            "{:<24} {:>9} {:>9} {:>9.1} {:>8.2} {:>8.2} {:>8.2} {:>8.2} {:>9.1} {:>8} {:>8} {:>8} {:>8} {:>7.2} {:>6.2} {:>7.0}",
            c.scene,
            c.entities,
            c.triangles,
            c.build_ms,
            c.animate_ms,
            c.bounds_ms,
            c.extract_ms,
            c.tlas_ms,
            c.render_ms,
            c.camera_rays,
            c.shadow_rays,
            c.reflection_rays,
            c.refraction_rays,
            c.mrays_per_s,
            c.fps,
            c.peak_mib
        );
    }
    // Cost per entity of each system, by decade of the moving-sphere scenes: flat rows
    // mean the system scales linearly.
    let spheres: Vec<&CaseResult> = r
        .cases
        .iter()
        .filter(|c| c.scene.starts_with("spheres "))
        .collect();
    if !spheres.is_empty() {
        let _ = writeln!(s);
        let _ = writeln!(
            s,
            "ns per entity                 {:>9} {:>8} {:>8} {:>8} {:>8} {:>9} {:>9} {:>9} {:>7}",
            "entities",
            "animate",
            "bounds",
            "extract",
            "tlas",
            "a+b+e ms",
            "build ms",
            "refit ms",
            "refits"
        );
        for c in spheres {
            let per = |ms: f64| ms * 1e6 / c.entities.max(1) as f64;
            let _ = writeln!(
                s,
                "{:<29} {:>9} {:>8.1} {:>8.1} {:>8.1} {:>8.1} {:>9.2} {:>9.1} {:>9.1} {:>7}",
                c.scene,
                c.entities,
                per(c.animate_ms),
                per(c.bounds_ms),
                per(c.extract_ms),
                per(c.tlas_ms),
                c.animate_ms + c.bounds_ms + c.extract_ms,
                c.tlas_build_ms,
                c.tlas_refit_ms,
                format!("{}/{}", c.refits, c.frames)
            );
        }
    }
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "{:<24} {:<15} {:>9} {:>14} {:>8}",
        "ray passes, 1 thread", "kind", "rays", "kinescope Mr/s", "obvhs"
    );
    for p in &r.passes {
        let raw = p.obvhs_mrays.map_or("-".to_string(), |v| format!("{v:.2}"));
        let ratio = p.obvhs_mrays.map_or(String::new(), |v| {
            format!("  ({:.0} %)", 100.0 * p.kinescope_mrays / v)
        });
        let _ = writeln!(
            s,
            "{:<24} {:<15} {:>9} {:>14.2} {:>8}{}",
            p.scene, p.kind, p.rays, p.kinescope_mrays, raw, ratio
        );
    }
    if !r.builds.is_empty() {
        let _ = writeln!(s);
        let _ = writeln!(
            s,
            "{:<24} {:>9} {:>26} {:>10}",
            "mesh BVH build",
            "tris",
            format!("ms on {} threads", r.threads),
            "1 thread"
        );
        for b in &r.builds {
            let _ = writeln!(
                s,
                "{:<24} {:>9} {:>26} {:>10.1}",
                b.scene,
                b.triangles,
                format!("{:.1}-{:.1} ({} builds)", b.best_ms, b.worst_ms, b.builds),
                b.one_thread_ms
            );
        }
    }
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "scaling on {} threads: showcase {:.2}x, trivially parallel probe {:.2}x",
        r.threads, r.showcase_speedup, r.probe_speedup
    );
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The build row times real builds of a mesh: as many as it says, the fastest no
    /// slower than the slowest; and bad data is an error, not a time.
    #[test]
    fn build_rows_time_real_mesh_builds() {
        let positions: Vec<Vec3A> = (0..3000)
            .map(|i| Vec3A::new((i % 50) as f32, (i / 50) as f32, (i % 7) as f32))
            .collect();
        let triangles: Vec<[u32; 3]> = (0..2000u32).map(|i| [i, i + 1, i + 50]).collect();
        let job = Job::new().threads(NonZeroUsize::new(2).unwrap()).unwrap();
        let row = time_builds("grid", &positions, &triangles, &job).unwrap();
        assert_eq!(
            (row.scene.as_str(), row.triangles, row.builds),
            ("grid", 2000, BUILDS)
        );
        assert!(row.best_ms > 0.0 && row.best_ms <= row.worst_ms, "{row:?}");
        assert!(row.one_thread_ms > 0.0 && row.one_thread_ms.is_finite());
        let err = time_builds("bad", &positions[..10], &triangles, &job).unwrap_err();
        assert!(err.to_string().contains("the bench mesh"), "{err}");
    }
}
