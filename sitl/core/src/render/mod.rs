//! Top-down map pictures: obstacles by kind, the spawn point, trajectories read from the
//! [`trajectory`] CSV. The font set-up is in [`font`]; both are re-exported here.

use std::io;
use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;

use crate::map::model::{Map, ObstacleShape};
use crate::map::prism::{Footprint, Prism};

pub mod font;
pub mod trajectory;

pub use font::{FONT_PATH, ensure_font};
pub use trajectory::{
    TRAJECTORY_HEADER, Trajectory, TrajectoryPoint, TrajectoryWriter, parse_trajectories,
    read_trajectories,
};

/// Why a picture or a trajectory file could not be made or read.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// The font file could not be read or is not a font.
    #[error("font {}: {message}", file.display())]
    Font {
        /// The font file.
        file: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// A trajectory file could not be read.
    #[error("{}: cannot read: {source}", file.display())]
    Read {
        /// The file.
        file: PathBuf,
        /// The I/O error.
        #[source]
        source: io::Error,
    },
    /// A trajectory file holds something that is not the format.
    #[error("{}:{line}: {message}", file.display())]
    Csv {
        /// The file.
        file: PathBuf,
        /// 1-based line.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// Drawing or writing the PNG failed.
    #[error("{}: cannot draw: {message}", file.display())]
    Draw {
        /// The picture being made.
        file: PathBuf,
        /// What went wrong, from plotters.
        message: String,
    },
}

/// Pixels per metre when the arena fits; larger arenas are scaled down to fit [`MAX_PLOT_PX`].
const PX_PER_M: f64 = 40.0;
/// Largest side of the plot area, px.
const MAX_PLOT_PX: f64 = 1200.0;
/// Smallest side of the plot area, px.
const MIN_PLOT_PX: u32 = 100;
/// Room drawn around the arena, m, so the boundary walls show.
const PAD_M: f64 = 0.5;
const MARGIN_PX: u32 = 15;
const Y_LABEL_PX: u32 = 45;
const X_LABEL_PX: u32 = 35;
const TITLE_PX: u32 = 40;
const LEGEND_PX: u32 = 200;

const CYLINDER_FILL: RGBColor = RGBColor(70, 130, 180);
const WALL_FILL: RGBColor = RGBColor(90, 90, 90);
const PILLAR_FILL: RGBColor = RGBColor(205, 133, 63);
const PERSON_FILL: RGBColor = RGBColor(186, 85, 211);
const PERSON_HEAD: RGBColor = RGBColor(110, 30, 140);
const SPAWN_FILL: RGBColor = RGBColor(0, 160, 60);
const GRID: RGBColor = RGBColor(225, 225, 225);
const GRID_MAJOR: RGBColor = RGBColor(190, 190, 190);
/// Trajectory colours, cycled; none of them red (red marks collisions).
const TRAJECTORY_COLOURS: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
    RGBColor(188, 189, 34),
];

/// Picture size for `map`, px: `[width, height]`. The plot has equal scales on x and y.
pub fn picture_size(map: &Map) -> [u32; 2] {
    let [plot_w, plot_h] = plot_size(map);
    [
        plot_w + Y_LABEL_PX + 2 * MARGIN_PX + LEGEND_PX,
        plot_h + X_LABEL_PX + 2 * MARGIN_PX + TITLE_PX,
    ]
}

fn plot_size(map: &Map) -> [u32; 2] {
    let (w_m, h_m) = (map.arena.size_x as f64 + 2.0 * PAD_M, map.arena.size_y as f64 + 2.0 * PAD_M);
    let px_per_m = PX_PER_M.min(MAX_PLOT_PX / w_m.max(h_m));
    // A long thin arena still gets a plot tall (or wide) enough to draw in.
    [
        ((w_m * px_per_m).round() as u32).max(MIN_PLOT_PX),
        ((h_m * px_per_m).round() as u32).max(MIN_PLOT_PX),
    ]
}

/// Draws `map` seen from above into a PNG at `out`: x east to the right, y north up, a metre grid,
/// the arena boundary, obstacles filled by kind with a legend, the spawn point (with its heading
/// when fixed), and each trajectory as a line with a dot at its start and a red ✕ where it ended
/// in a collision.
pub fn render_map(map: &Map, trajectories: &[Trajectory], out: &Path) -> Result<(), RenderError> {
    ensure_font()?;
    let sane = |v: f32| v.is_finite() && v > 0.0 && v <= 10_000.0;
    if !(sane(map.arena.size_x) && sane(map.arena.size_y)) {
        let message = format!(
            "arena size {} × {} m is not a positive size up to 10 km",
            map.arena.size_x, map.arena.size_y
        );
        return Err(RenderError::Draw { file: out.to_path_buf(), message });
    }
    let [width, height] = picture_size(map);
    let root = BitMapBackend::new(out, (width, height)).into_drawing_area();
    let draw_err = |e: &dyn std::fmt::Display| RenderError::Draw {
        file: out.to_path_buf(),
        message: e.to_string(),
    };
    draw(&root, map, trajectories).map_err(|e| draw_err(&e))?;
    root.present().map_err(|e| draw_err(&e))
}

type DrawResult<T> =
    Result<T, DrawingAreaErrorKind<<BitMapBackend<'static> as DrawingBackend>::ErrorType>>;

fn draw(
    root: &DrawingArea<BitMapBackend<'_>, Shift>,
    map: &Map,
    trajectories: &[Trajectory],
) -> Result<(), Box<dyn std::error::Error>> {
    root.fill(&WHITE)?;
    let (title_area, body) = root.split_vertically(TITLE_PX);
    let arena = &map.arena;
    let title = format!(
        "{} — {} × {} m, ceiling {} m, {} obstacles",
        map.name,
        arena.size_x,
        arena.size_y,
        arena.ceiling,
        map.obstacles.len()
    );
    title_area.draw(&Text::new(
        title,
        (MARGIN_PX as i32, 12),
        ("sans-serif", 20).into_font().style(FontStyle::Bold).color(&BLACK),
    ))?;
    let [plot_w, _] = plot_size(map);
    let (plot_area, legend_area) = body.split_horizontally(plot_w + Y_LABEL_PX + 2 * MARGIN_PX);

    let (hx, hy) = (arena.size_x as f64 / 2.0, arena.size_y as f64 / 2.0);
    let (x_range, y_range) = (-hx - PAD_M..hx + PAD_M, -hy - PAD_M..hy + PAD_M);
    let mut chart = ChartBuilder::on(&plot_area)
        .margin(MARGIN_PX)
        .x_label_area_size(X_LABEL_PX)
        .y_label_area_size(Y_LABEL_PX)
        .build_cartesian_2d(x_range, y_range)?;

    // Metre grid, every 5 m darker and labelled.
    let label_step = if hx.max(hy) > 15.0 { 10.0 } else { 5.0 };
    for (extent, vertical) in [(hx, true), (hy, false)] {
        let n = (extent + PAD_M).floor() as i32;
        for i in -n..=n {
            let v = i as f64;
            let colour = if v.rem_euclid(label_step) == 0.0 { GRID_MAJOR } else { GRID };
            let line = if vertical {
                vec![(v, -hy - PAD_M), (v, hy + PAD_M)]
            } else {
                vec![(-hx - PAD_M, v), (hx + PAD_M, v)]
            };
            chart.draw_series(std::iter::once(PathElement::new(line, colour.stroke_width(1))))?;
        }
    }
    chart
        .configure_mesh()
        .disable_mesh()
        .x_labels(((2.0 * hx) / label_step) as usize + 1)
        .y_labels(((2.0 * hy) / label_step) as usize + 1)
        .x_label_formatter(&|v| format!("{v:.0}"))
        .y_label_formatter(&|v| format!("{v:.0}"))
        .x_desc("x east (m)")
        .y_desc("y north (m)")
        .label_style(("sans-serif", 13))
        .draw()?;

    // Stray points (from a map or trajectory built in code) are pinned to just outside the plot:
    // plotters overflows on huge coordinates.
    let limits = (hx + 2.0 * PAD_M, hy + 2.0 * PAD_M);

    // Boundary walls just outside the arena, and the arena outline.
    for prism in arena.boundary_prisms() {
        chart.draw_series(std::iter::once(footprint_polygon(&prism, WALL_FILL, limits)))?;
    }
    chart.draw_series(std::iter::once(PathElement::new(
        vec![(-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy), (-hx, -hy)],
        BLACK.stroke_width(2),
    )))?;

    for obstacle in &map.obstacles {
        let prisms = obstacle.shape.prisms();
        let fill = match obstacle.shape {
            ObstacleShape::Cylinder { .. } => CYLINDER_FILL,
            ObstacleShape::Wall { .. } => WALL_FILL,
            ObstacleShape::Pillar { .. } => PILLAR_FILL,
            ObstacleShape::Person { .. } => PERSON_FILL,
        };
        for (i, prism) in prisms.iter().enumerate() {
            // A person's second prism is the head, seen from above on top of the body.
            let colour = if i > 0 { PERSON_HEAD } else { fill };
            chart.draw_series(std::iter::once(footprint_polygon(prism, colour, limits)))?;
            chart.draw_series(std::iter::once(footprint_outline(prism, limits)))?;
        }
    }

    for (i, trajectory) in trajectories.iter().enumerate() {
        let colour = TRAJECTORY_COLOURS[i % TRAJECTORY_COLOURS.len()];
        let points: Vec<(f64, f64)> = trajectory
            .points
            .iter()
            .filter(|p| p[0].is_finite() && p[1].is_finite())
            .map(|p| pin((p[0] as f64, p[1] as f64), limits))
            .collect();
        chart.draw_series(std::iter::once(PathElement::new(
            points.clone(),
            colour.stroke_width(2),
        )))?;
        if let Some(&start) = points.first() {
            chart.draw_series(std::iter::once(Circle::new(start, 4, colour.filled())))?;
        }
        if let (true, Some(&end)) = (trajectory.collided, points.last()) {
            chart.draw_series(std::iter::once(Cross::new(end, 7, RED.stroke_width(3))))?;
        }
    }

    let spawn = &map.spawn;
    let at = pin((spawn.position[0] as f64, spawn.position[1] as f64), limits);
    if let Some(yaw) = spawn.yaw {
        let tip = pin((at.0 + (yaw as f64).cos(), at.1 + (yaw as f64).sin()), limits);
        chart.draw_series(std::iter::once(PathElement::new(
            vec![at, tip],
            SPAWN_FILL.stroke_width(3),
        )))?;
    }
    chart.draw_series(std::iter::once(Circle::new(at, 7, SPAWN_FILL.filled())))?;
    chart.draw_series(std::iter::once(Circle::new(at, 7, BLACK.stroke_width(1))))?;

    draw_legend(&legend_area, spawn.yaw.is_some(), trajectories)?;
    Ok(())
}

fn draw_legend(
    area: &DrawingArea<BitMapBackend<'_>, Shift>,
    fixed_yaw: bool,
    trajectories: &[Trajectory],
) -> DrawResult<()> {
    let font = ("sans-serif", 15).into_font().color(&BLACK);
    let (x0, mut y) = (10i32, MARGIN_PX as i32 + 5);
    let row = 24;
    let swatch = |area: &DrawingArea<BitMapBackend<'_>, Shift>, y: i32, colour: RGBColor| {
        area.draw(&Rectangle::new([(x0, y), (x0 + 18, y + 14)], colour.filled()))
    };
    for (label, colour) in [
        ("cylinder", CYLINDER_FILL),
        ("wall", WALL_FILL),
        ("pillar", PILLAR_FILL),
        ("person", PERSON_FILL),
    ] {
        swatch(area, y, colour)?;
        area.draw(&Text::new(label, (x0 + 26, y), font.clone()))?;
        y += row;
    }
    area.draw(&Circle::new((x0 + 9, y + 7), 7, SPAWN_FILL.filled()))?;
    let spawn_label = if fixed_yaw { "spawn (heading)" } else { "spawn (random yaw)" };
    area.draw(&Text::new(spawn_label, (x0 + 26, y), font.clone()))?;
    y += row;
    if trajectories.is_empty() {
        return Ok(());
    }
    area.draw(&Cross::new((x0 + 9, y + 7), 6, RED.stroke_width(3)))?;
    area.draw(&Text::new("collision", (x0 + 26, y), font.clone()))?;
    y += row;
    const MAX_LISTED: usize = 12;
    for (i, trajectory) in trajectories.iter().take(MAX_LISTED).enumerate() {
        let colour = TRAJECTORY_COLOURS[i % TRAJECTORY_COLOURS.len()];
        area.draw(&PathElement::new(vec![(x0, y + 7), (x0 + 18, y + 7)], colour.stroke_width(3)))?;
        area.draw(&Text::new(format!("trial {}", trajectory.trial), (x0 + 26, y), font.clone()))?;
        y += row;
    }
    if trajectories.len() > MAX_LISTED {
        let more = format!("… {} more", trajectories.len() - MAX_LISTED);
        area.draw(&Text::new(more, (x0 + 26, y), font))?;
    }
    Ok(())
}

/// The footprint's outline as a closed list of points, m.
fn footprint_points(footprint: &Footprint) -> Vec<(f64, f64)> {
    match *footprint {
        Footprint::Circle { center, radius } => {
            const SEGMENTS: usize = 48;
            (0..SEGMENTS)
                .map(|i| {
                    let a = i as f64 / SEGMENTS as f64 * std::f64::consts::TAU;
                    (
                        center[0] as f64 + radius as f64 * a.cos(),
                        center[1] as f64 + radius as f64 * a.sin(),
                    )
                })
                .collect()
        }
        Footprint::Rect { center, half, yaw } => {
            let (s, c) = (yaw as f64).sin_cos();
            [(1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0)]
                .iter()
                .map(|(sx, sy)| {
                    let (lx, ly) = (sx * half[0] as f64, sy * half[1] as f64);
                    (center[0] as f64 + c * lx - s * ly, center[1] as f64 + s * lx + c * ly)
                })
                .collect()
        }
    }
}

/// `p` moved into `[-limits.0, limits.0] × [-limits.1, limits.1]`; NaN goes to the centre.
fn pin(p: (f64, f64), limits: (f64, f64)) -> (f64, f64) {
    let pin1 = |v: f64, lim: f64| if v.is_nan() { 0.0 } else { v.clamp(-lim, lim) };
    (pin1(p.0, limits.0), pin1(p.1, limits.1))
}

fn footprint_polygon(prism: &Prism, colour: RGBColor, limits: (f64, f64)) -> Polygon<(f64, f64)> {
    let points = footprint_points(&prism.footprint).into_iter().map(|p| pin(p, limits));
    Polygon::new(points.collect::<Vec<_>>(), colour.filled())
}

fn footprint_outline(prism: &Prism, limits: (f64, f64)) -> PathElement<(f64, f64)> {
    let mut points: Vec<(f64, f64)> =
        footprint_points(&prism.footprint).into_iter().map(|p| pin(p, limits)).collect();
    points.push(points[0]);
    PathElement::new(points, BLACK.mix(0.6).stroke_width(1))
}
