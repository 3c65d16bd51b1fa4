//! Training curves: read back from a run's CSV logs and drawn as one PNG of four panels
//! (return, episode length, success, loss), each raw and as a running mean.

use std::path::{Path, PathBuf};

use plotters::prelude::*;

/// Why curves cannot be drawn.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// A log cannot be read.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A log line is not numbers.
    #[error("{path} line {line}: not a row of numbers")]
    Csv {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
    },
    /// plotters failed (font, file).
    #[error("drawing {path}: {message}")]
    Draw {
        /// The picture.
        path: PathBuf,
        /// plotters' explanation.
        message: String,
    },
}

/// A CSV log: header names and rows of numbers.
#[derive(Debug, Clone, Default)]
pub struct Table {
    /// Column names.
    pub header: Vec<String>,
    /// Rows, each as long as the header.
    pub rows: Vec<Vec<f64>>,
}

impl Table {
    /// Reads a CSV of numbers with one header line; a missing file reads as empty.
    pub fn read(path: &Path) -> Result<Self, PlotError> {
        if !path.exists() {
            return Ok(Self::default());
        }
        let text = std::fs::read_to_string(path)
            .map_err(|source| PlotError::Io { path: path.into(), source })?;
        let mut lines = text.lines();
        let header = lines.next().unwrap_or("").split(',').map(str::to_owned).collect::<Vec<_>>();
        let mut rows = Vec::new();
        for (i, line) in lines.enumerate() {
            if line.trim().is_empty() {
                continue;
            }
            let row: Option<Vec<f64>> = line.split(',').map(|v| v.trim().parse().ok()).collect();
            match row {
                Some(r) if r.len() == header.len() => rows.push(r),
                _ => return Err(PlotError::Csv { path: path.into(), line: i + 2 }),
            }
        }
        Ok(Self { header, rows })
    }

    /// The column named `name` (empty if absent).
    pub fn column(&self, name: &str) -> Vec<f64> {
        match self.header.iter().position(|h| h == name) {
            Some(i) => self.rows.iter().map(|r| r[i]).collect(),
            None => Vec::new(),
        }
    }
}

/// Running mean over the last `window` values.
pub fn running_mean(values: &[f64], window: usize) -> Vec<f64> {
    let mut out = Vec::with_capacity(values.len());
    let mut sum = 0.0;
    for (i, v) in values.iter().enumerate() {
        sum += v;
        if i >= window {
            sum -= values[i - window];
        }
        out.push(sum / (i + 1).min(window) as f64);
    }
    out
}

type Series = (Vec<(f64, f64)>, RGBColor, String);

fn panel(
    area: &DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>,
    title: &str,
    series: &[Series],
) -> Result<(), String> {
    let points = series.iter().flat_map(|s| s.0.iter());
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for &(x, y) in points {
        if x.is_finite() && y.is_finite() {
            (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
        }
    }
    if x0 > x1 {
        (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
    }
    let pad = ((y1 - y0) * 0.05).max(1e-3);
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 20))
        .margin(8)
        .x_label_area_size(30)
        .y_label_area_size(50)
        .build_cartesian_2d(x0..x1.max(x0 + 1.0), (y0 - pad)..(y1 + pad))
        .map_err(|e| e.to_string())?;
    chart.configure_mesh().x_desc("environment steps").draw().map_err(|e| e.to_string())?;
    for (data, color, label) in series {
        let pts = data.iter().copied().filter(|(x, y)| x.is_finite() && y.is_finite());
        let color = *color;
        chart
            .draw_series(LineSeries::new(
                pts,
                color.stroke_width(if label.contains("mean") { 2 } else { 1 }),
            ))
            .map_err(|e| e.to_string())?
            .label(label.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], color));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(|e| e.to_string())?;
    Ok(())
}

/// Draws `curves.png` in `run_dir` from its `episodes.csv`, `updates.csv` and `eval.csv`.
pub fn draw_curves(run_dir: &Path, out: &Path) -> Result<(), PlotError> {
    let episodes = Table::read(&run_dir.join("episodes.csv"))?;
    let updates = Table::read(&run_dir.join("updates.csv"))?;
    let eval = Table::read(&run_dir.join("eval.csv"))?;
    let step = episodes.column("global_step");
    let zip =
        |xs: &[f64], ys: &[f64]| xs.iter().copied().zip(ys.iter().copied()).collect::<Vec<_>>();
    let with_mean = |name: &str, label: &str| -> Vec<Series> {
        let v = episodes.column(name);
        let light = RGBColor(170, 190, 230);
        vec![
            (zip(&step, &v), light, label.to_owned()),
            (zip(&step, &running_mean(&v, 50)), BLUE, format!("{label}, mean of 50")),
        ]
    };
    let mut success = vec![(
        zip(&step, &running_mean(&episodes.column("success"), 50)),
        BLUE,
        "training episodes, mean of 50".to_owned(),
    )];
    let colors = [RED, GREEN, MAGENTA, CYAN, BLACK];
    let eval_map = eval.column("map");
    let eval_step = eval.column("global_step");
    let eval_rate = eval.column("success_rate");
    let maps = eval_map.iter().fold(0, |m, &v| m.max(v as usize + 1));
    // The run's config names the eval maps; without it they are numbered.
    let config = crate::config::Config::from_toml_file(&run_dir.join("config.toml")).ok();
    let map_names: Vec<String> = config
        .as_ref()
        .map(|c| {
            c.eval_maps
                .iter()
                .map(|p| p.file_stem().unwrap_or_default().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default();
    let points_of = |m: usize| -> Vec<(f64, f64)> {
        (0..eval_map.len())
            .filter(|&i| eval_map[i] as usize == m)
            .map(|i| (eval_step[i], eval_rate[i]))
            .collect()
    };
    if maps <= colors.len() {
        for m in 0..maps {
            let name = map_names.get(m).cloned().unwrap_or_else(|| format!("map {m}"));
            success.push((points_of(m), colors[m % colors.len()], format!("greedy eval, {name}")));
        }
    } else {
        // Too many worlds for one line each: the mean over those that choose checkpoint_best
        // (the selection score), and the first world (the training map) alone.
        let judged = config.as_ref().map_or(maps, |c| c.best_on.clamp(1, maps));
        let per_map: Vec<Vec<(f64, f64)>> = (0..judged).map(points_of).collect();
        let mean = (0..per_map.iter().map(Vec::len).min().unwrap_or(0))
            .map(|k| {
                let rate = per_map.iter().map(|p| p[k].1).sum::<f64>() / judged as f64;
                (per_map[0][k].0, rate)
            })
            .collect();
        success.push((mean, BLACK, format!("greedy eval, mean of the {judged} selection worlds")));
        let name = map_names.first().cloned().unwrap_or_else(|| "map 0".into());
        success.push((points_of(0), RED, format!("greedy eval, {name}")));
    }
    let ustep = updates.column("global_step");
    let loss = updates.column("loss");
    let loss_series = vec![
        (zip(&ustep, &loss), RGBColor(230, 170, 170), "Huber loss".to_owned()),
        (zip(&ustep, &running_mean(&loss, 20)), RED, "Huber loss, mean of 20".to_owned()),
    ];

    let draw_err = |message: String| PlotError::Draw { path: out.into(), message };
    sitl::render::ensure_font().map_err(|e| draw_err(e.to_string()))?;
    let root = BitMapBackend::new(out, (1400, 900)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| draw_err(e.to_string()))?;
    let areas = root.split_evenly((2, 2));
    panel(&areas[0], "episode return", &with_mean("return", "return")).map_err(draw_err)?;
    panel(&areas[1], "episode length (steps)", &with_mean("length", "length")).map_err(draw_err)?;
    panel(&areas[2], "success (500 steps without collision)", &success).map_err(draw_err)?;
    panel(&areas[3], "loss", &loss_series).map_err(draw_err)?;
    root.present().map_err(|e| draw_err(e.to_string()))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn running_mean_over_a_short_window() {
        assert_eq!(running_mean(&[1.0, 3.0, 5.0, 7.0], 2), vec![1.0, 2.0, 4.0, 6.0]);
    }

    #[test]
    fn bad_csv_names_the_line() {
        let dir = std::env::temp_dir().join(format!("train-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("x.csv");
        std::fs::write(&p, "a,b\n1,2\n3,x\n").unwrap();
        assert!(matches!(Table::read(&p), Err(PlotError::Csv { line: 3, .. })));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
