//! `kinescope bench --svg FILE`: the bench table drawn as one SVG (the plotters crate's
//! SVG backend; text is left to the viewer's sans-serif font, so no font library is
//! needed). Four panels, top to bottom:
//!
//! 1. cost per entity of each per-frame system against the entity count of the
//!    moving-sphere scenes, log–log: a flat line scales linearly;
//! 2. each scene's frame time split by system (animate, bounds, extract, top-level BVH,
//!    render), as shares of the frame with the total written beside the bar;
//! 3. each scene's rays per frame split by kind (camera, shadow, reflection,
//!    refraction): the integrator interleaves the kinds within a frame, so the render
//!    time is not split by kind; panel 4 gives each kind's own speed;
//! 4. the single-thread ray passes: million rays per second by kind, Kinescope next to
//!    raw obvhs on the same rays.

use plotters::coord::Shift;
use plotters::prelude::*;

use super::{BenchReport, CaseResult};
use crate::error::{Error, Result};

/// Width of the drawing, pixels.
const WIDTH: u32 = 960;
/// Height of one panel, pixels.
const PANEL: u32 = 380;

/// The series colours (Okabe–Ito, distinguishable with colour blindness).
const COLOURS: [RGBColor; 6] = [
    RGBColor(0, 114, 178),
    RGBColor(230, 159, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(86, 180, 233),
    RGBColor(213, 94, 0),
];

/// Draws `report` as an SVG document.
pub fn svg(report: &BenchReport) -> Result<String> {
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (WIDTH, 4 * PANEL)).into_drawing_area();
        draw(&root, report).map_err(|e| Error::Report(format!("drawing the chart: {e}")))?;
        root.present()
            .map_err(|e| Error::Report(format!("drawing the chart: {e}")))?;
    }
    Ok(out)
}

/// Writes [`svg`] to `path` atomically.
pub fn write_svg(report: &BenchReport, path: &std::path::Path) -> Result<()> {
    crate::output::write_atomic(path, svg(report)?.as_bytes())
}

type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;
type Drawn<E> = std::result::Result<(), DrawingAreaErrorKind<E>>;

fn draw<'a>(
    root: &Area<'a>,
    r: &BenchReport,
) -> Drawn<<SVGBackend<'a> as DrawingBackend>::ErrorType> {
    root.fill(&WHITE)?;
    let title = format!(
        "kinescope bench, commit {}, {} threads{}, {}",
        &r.commit[..r.commit.len().min(12)],
        r.threads,
        if r.quick { " (quick)" } else { "" },
        r.cpu
    );
    let root = root.titled(&title, ("sans-serif", 20))?;
    let panels = root.split_evenly((4, 1));
    per_entity(&panels[0], r)?;
    frame_split(&panels[1], &r.cases)?;
    ray_split(&panels[2], &r.cases)?;
    passes(&panels[3], r)?;
    Ok(())
}

/// The moving-sphere cases, by entity count.
fn sphere_cases(r: &BenchReport) -> Vec<&CaseResult> {
    let mut v: Vec<&CaseResult> = r
        .cases
        .iter()
        .filter(|c| c.scene.starts_with("spheres ") && c.entities > 0)
        .collect();
    v.sort_by_key(|c| c.entities);
    v
}

/// Panel 1: ns per entity of each system against entities, log–log.
fn per_entity<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    r: &BenchReport,
) -> Drawn<DB::ErrorType> {
    let cases = sphere_cases(r);
    let systems: [(&str, Field); 4] = [
        ("animate", |c| c.animate_ms),
        ("bounds", |c| c.bounds_ms),
        ("extract", |c| c.extract_ms),
        ("top-level BVH", |c| c.tlas_ms),
    ];
    let ns = |c: &CaseResult, f: Field| f(c) * 1e6 / c.entities as f64;
    let mut chart = ChartBuilder::on(area);
    chart
        .caption(
            "cost per entity of each system (moving spheres), log-log",
            ("sans-serif", 18),
        )
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(70);
    if cases.is_empty() {
        area.draw(&Text::new(
            "no moving-sphere scenes in this report",
            (40, 60),
            ("sans-serif", 16),
        ))?;
        return Ok(());
    }
    let values: Vec<f64> = cases
        .iter()
        .flat_map(|c| systems.iter().map(move |s| ns(c, s.1)))
        .filter(|v| *v > 0.0)
        .collect();
    let (lo, hi) = values
        .iter()
        .fold((f64::MAX, f64::MIN), |(lo, hi), &v| (lo.min(v), hi.max(v)));
    let (lo, hi) = if values.is_empty() {
        (0.1, 10.0)
    } else {
        (lo / 2.0, hi * 2.0)
    };
    let (n0, n1) = (
        cases[0].entities as f64,
        cases[cases.len() - 1].entities as f64,
    );
    let mut chart =
        chart.build_cartesian_2d((n0 / 2.0..n1 * 2.0).log_scale(), (lo..hi).log_scale())?;
    chart
        .configure_mesh()
        .x_desc("entities")
        .y_desc("ns per entity per frame")
        .max_light_lines(3)
        .x_label_formatter(&|x| count(*x))
        .y_label_formatter(&|y| match *y {
            y if y >= 10.0 => format!("{y:.0}"),
            y if y >= 1.0 => format!("{y:.1}"),
            y => format!("{y:.2}"),
        })
        .draw()?;
    for (k, (name, f)) in systems.iter().enumerate() {
        let colour = COLOURS[k];
        let points: Vec<(f64, f64)> = cases
            .iter()
            .map(|c| (c.entities as f64, ns(c, *f)))
            .filter(|p| p.1 > 0.0)
            .collect();
        chart
            .draw_series(LineSeries::new(points.clone(), colour.stroke_width(2)))?
            .label(*name)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
            });
        chart.draw_series(
            points
                .into_iter()
                .map(|p| Circle::new(p, 4, colour.filled())),
        )?;
    }
    // Bottom left: the costs per entity fall with the count, so the top right holds the
    // largest scene's points.
    legend(&mut chart, SeriesLabelPosition::LowerLeft)
}

/// The series legend, at `position` in the plot.
fn legend<'a, DB: DrawingBackend + 'a, X: Ranged, Y: Ranged>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<X, Y>>,
    position: SeriesLabelPosition,
) -> Drawn<DB::ErrorType> {
    chart
        .configure_series_labels()
        .position(position)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
}

/// A per-frame figure of a case, ms.
type Field = fn(&CaseResult) -> f64;

/// `1000000` as `1M`, `10000` as `10k`.
fn count(n: f64) -> String {
    if n >= 1e6 {
        format!("{}M", n / 1e6)
    } else if n >= 1e3 {
        format!("{}k", n / 1e3)
    } else {
        format!("{n}")
    }
}

/// One horizontal bar per case, split into shares of its total, the total written
/// after the bar.
fn shares<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    caption: &str,
    names: &[&str],
    rows: &[(String, Vec<f64>, String)],
) -> Drawn<DB::ErrorType> {
    let n = rows.len().max(1);
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(170)
        .build_cartesian_2d(0f64..175.0, (0..n).into_segmented())?;
    chart
        .configure_mesh()
        .disable_y_mesh()
        .x_labels(6)
        .x_labels(8)
        .x_label_formatter(&|x| {
            if *x <= 100.0 {
                format!("{x:.0} %")
            } else {
                String::new()
            }
        })
        .y_label_formatter(&|y| match y {
            SegmentValue::CenterOf(i) => rows
                .get((n - 1).checked_sub(*i).unwrap_or(usize::MAX))
                .map(|r| r.0.clone())
                .unwrap_or_default(),
            _ => String::new(),
        })
        .draw()?;
    for (k, name) in names.iter().enumerate() {
        let colour = COLOURS[k % COLOURS.len()];
        let bars: Vec<Rectangle<(f64, SegmentValue<usize>)>> = rows
            .iter()
            .enumerate()
            .filter_map(|(i, (_, parts, _))| {
                let total: f64 = parts.iter().sum();
                if total <= 0.0 || parts[k] <= 0.0 {
                    return None;
                }
                let x0 = 100.0 * parts[..k].iter().sum::<f64>() / total;
                let x1 = x0 + 100.0 * parts[k] / total;
                let y = n - 1 - i;
                let mut bar = Rectangle::new(
                    [
                        (x0, SegmentValue::Exact(y)),
                        (x1, SegmentValue::Exact(y + 1)),
                    ],
                    colour.filled(),
                );
                bar.set_margin(4, 4, 0, 0);
                Some(bar)
            })
            .collect();
        chart
            .draw_series(bars)?
            .label(*name)
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], colour.filled()));
    }
    chart.draw_series(rows.iter().enumerate().map(|(i, (_, _, total))| {
        Text::new(
            total.clone(),
            (101.0, SegmentValue::CenterOf(n - 1 - i)),
            ("sans-serif", 13),
        )
    }))?;
    legend(&mut chart, SeriesLabelPosition::UpperRight)
}

/// Panel 2: each case's frame time by system.
fn frame_split<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    cases: &[CaseResult],
) -> Drawn<DB::ErrorType> {
    let rows: Vec<_> = cases
        .iter()
        .map(|c| {
            let parts = vec![
                c.animate_ms,
                c.bounds_ms,
                c.extract_ms,
                c.tlas_ms,
                c.render_ms,
            ];
            let total: f64 = parts.iter().sum();
            (c.scene.clone(), parts, format!("{total:.1} ms"))
        })
        .collect();
    shares(
        area,
        "frame time by system",
        &["animate", "bounds", "extract", "top-level BVH", "render"],
        &rows,
    )
}

/// Panel 3: each case's rays per frame by kind.
fn ray_split<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    cases: &[CaseResult],
) -> Drawn<DB::ErrorType> {
    let rows: Vec<_> = cases
        .iter()
        .map(|c| {
            let parts = [
                c.camera_rays,
                c.shadow_rays,
                c.reflection_rays,
                c.refraction_rays,
            ]
            .map(|n| n as f64)
            .to_vec();
            let total: f64 = parts.iter().sum();
            (
                c.scene.clone(),
                parts,
                format!("{:.2} M rays, {:.1} M/s", total / 1e6, c.mrays_per_s),
            )
        })
        .collect();
    shares(
        area,
        "rays per frame by kind (render time is shared by all kinds)",
        &["camera", "shadow", "reflection", "refraction"],
        &rows,
    )
}

/// Panel 4: single-thread rates by pass, Kinescope and raw obvhs.
fn passes<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    r: &BenchReport,
) -> Drawn<DB::ErrorType> {
    let n = r.passes.len().max(1);
    let hi = r
        .passes
        .iter()
        .flat_map(|p| [p.kinescope_mrays, p.obvhs_mrays.unwrap_or(0.0)])
        .fold(1.0f64, f64::max)
        * 1.35;
    let mut chart = ChartBuilder::on(area)
        .caption(
            "ray passes on one thread, million rays per second",
            ("sans-serif", 18),
        )
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(250)
        .build_cartesian_2d(0f64..hi, (0..n).into_segmented())?;
    chart
        .configure_mesh()
        .disable_y_mesh()
        // (A label for every pass: plotters' default is about ten.)
        .y_labels(n + 1)
        .x_desc("Mrays/s")
        .y_label_formatter(&|y| match y {
            SegmentValue::CenterOf(i) => r
                .passes
                .get((n - 1).checked_sub(*i).unwrap_or(usize::MAX))
                .map(|p| format!("{} {}", p.scene, p.kind))
                .unwrap_or_default(),
            _ => String::new(),
        })
        .draw()?;
    // The two bars of a pass share its row: each takes most of a half (in pixels; the
    // axis has a row more than there are passes).
    let row = chart.plotting_area().dim_in_pixel().1 as f64 / (n + 1) as f64;
    let (edge, middle) = ((row * 0.12) as u32, (row * 0.52) as u32);
    let bar = |i: usize, v: f64, top: bool, colour: RGBColor| {
        let i = n - 1 - i;
        let mut b = Rectangle::new(
            [
                (0.0, SegmentValue::Exact(i)),
                (v, SegmentValue::Exact(i + 1)),
            ],
            colour.filled(),
        );
        if top {
            b.set_margin(edge, middle, 0, 0);
        } else {
            b.set_margin(middle, edge, 0, 0);
        }
        b
    };
    let [k, o] = [COLOURS[0], COLOURS[1]];
    chart
        .draw_series(
            r.passes
                .iter()
                .enumerate()
                .map(|(i, p)| bar(i, p.kinescope_mrays, true, k)),
        )?
        .label("Kinescope")
        .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], k.filled()));
    chart
        .draw_series(
            r.passes
                .iter()
                .enumerate()
                .filter_map(|(i, p)| p.obvhs_mrays.map(|v| bar(i, v, false, o))),
        )?
        .label("obvhs alone")
        .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], o.filled()));
    legend(&mut chart, SeriesLabelPosition::UpperRight)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn case(scene: &str, entities: usize, ms: [f64; 5]) -> CaseResult {
        CaseResult {
            scene: scene.into(),
            entities,
            triangles: 0,
            resolution: "64x36".into(),
            build_ms: 1.0,
            animate_ms: ms[0],
            bounds_ms: ms[1],
            extract_ms: ms[2],
            tlas_ms: ms[3],
            tlas_build_ms: ms[3],
            tlas_refit_ms: 0.0,
            refits: 0,
            frames: 1,
            render_ms: ms[4],
            camera_rays: 300,
            shadow_rays: 100,
            reflection_rays: 0,
            refraction_rays: 0,
            mrays_per_s: 1.0,
            fps: 1.0,
            peak_mib: 1.0,
        }
    }

    fn report(cases: Vec<CaseResult>) -> BenchReport {
        BenchReport {
            commit: "0123456789abcdef".into(),
            cpu: "test cpu".into(),
            threads: 2,
            quick: true,
            cases,
            passes: Vec::new(),
            builds: Vec::new(),
            probe_speedup: 0.0,
            showcase_speedup: 0.0,
        }
    }

    /// `(x, y)` of the filled circles (the data points) of one colour.
    fn points(svg: &str, colour: RGBColor) -> Vec<(f64, f64)> {
        let fill = format!("fill=\"#{:02X}{:02X}{:02X}\"", colour.0, colour.1, colour.2);
        let attr = |e: &str, name: &str| -> f64 {
            let start = e.find(&format!(" {name}=\"")).unwrap() + name.len() + 3;
            e[start..start + e[start..].find('"').unwrap()]
                .parse()
                .unwrap()
        };
        svg.split("<circle")
            .skip(1)
            .map(|e| &e[..e.find('>').unwrap()])
            .filter(|e| e.contains(&fill))
            .map(|e| (attr(e, "cx"), attr(e, "cy")))
            .collect()
    }

    /// Widths of the filled rectangles of one colour, in document order.
    fn widths(svg: &str, colour: RGBColor) -> Vec<f64> {
        let fill = format!("fill=\"#{:02X}{:02X}{:02X}\"", colour.0, colour.1, colour.2);
        svg.split("<rect")
            .skip(1)
            .map(|e| &e[..e.find('>').unwrap()])
            .filter(|e| e.contains(&fill) && !e.contains("width=\"12\""))
            .map(|e| {
                let start = e.find(" width=\"").unwrap() + 8;
                e[start..start + e[start..].find('"').unwrap()]
                    .parse()
                    .unwrap()
            })
            .collect()
    }

    #[test]
    fn a_system_of_constant_cost_per_entity_draws_a_flat_line_with_decades_evenly_spaced() {
        // animate: 20 ns per entity at every count; bounds grows tenfold per decade.
        let cases = [1_000, 10_000, 100_000]
            .iter()
            .enumerate()
            .map(|(k, &n)| {
                let per = |ns: f64| ns * n as f64 / 1e6;
                case(
                    &format!("spheres {n}"),
                    n,
                    [
                        per(20.0),
                        per(5.0 * 10f64.powi(k as i32)),
                        per(30.0),
                        per(400.0),
                        10.0,
                    ],
                )
            })
            .collect();
        let svg = svg(&report(cases)).unwrap();
        let flat = points(&svg, COLOURS[0]);
        assert_eq!(flat.len(), 3, "{flat:?}");
        assert!(flat.iter().all(|p| p.1 == flat[0].1), "{flat:?}");
        let (d1, d2) = (flat[1].0 - flat[0].0, flat[2].0 - flat[1].0);
        assert!(d1 > 100.0 && (d1 - d2).abs() <= 1.0, "{flat:?}");
        // Tenfold per decade rises by one decade of the y axis per decade of x, the same
        // step each time, and upwards (smaller y in SVG).
        let rising = points(&svg, COLOURS[1]);
        let (s1, s2) = (rising[0].1 - rising[1].1, rising[1].1 - rising[2].1);
        assert!(s1 > 20.0 && (s1 - s2).abs() <= 1.0, "{rising:?}");
        assert!(svg.contains("kinescope bench, commit 0123456789ab, 2 threads (quick), test cpu"));
    }

    #[test]
    fn frame_bars_split_the_frame_in_proportion_to_each_system() {
        // One case: 1 + 2 + 3 + 4 + 10 ms.
        let svg = svg(&report(vec![case(
            "showcase",
            8,
            [1.0, 2.0, 3.0, 4.0, 10.0],
        )]))
        .unwrap();
        let w: Vec<f64> = (0..5).map(|k| widths(&svg, COLOURS[k])[0]).collect();
        let total: f64 = w.iter().sum();
        for (k, ms) in [1.0, 2.0, 3.0, 4.0, 10.0].iter().enumerate() {
            let share = w[k] / total;
            assert!((share - ms / 20.0).abs() < 0.01, "system {k}: {w:?}");
        }
        assert!(
            svg.contains("20.0 ms"),
            "the total is written beside the bar"
        );
        // Rays: camera 300, shadow 100 of the same case, in the ray panel (the second
        // bar of the camera colour).
        let cam = widths(&svg, COLOURS[0]);
        let shadow = widths(&svg, COLOURS[1]);
        assert!((cam[1] / shadow[1] - 3.0).abs() < 0.1, "{cam:?} {shadow:?}");
        assert!(svg.contains("no moving-sphere scenes in this report"));
    }
}
