//! PNG charts: a [`Chart`] is one panel of line or point series; [`save`] draws one or more panels
//! stacked vertically (a Bode plot is two). Axes fit the data; log axes drop non-positive values.

use std::path::Path;
use std::sync::OnceLock;

use plotters::prelude::*;

use crate::ReportError;

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Style {
    Line,
    Points,
    /// Dashed-looking thin line for targets and bounds.
    Reference,
}

#[derive(Debug, Clone)]
pub struct Series {
    pub label: String,
    pub points: Vec<(f64, f64)>,
    pub style: Style,
}

impl Series {
    pub fn line(label: &str, points: Vec<(f64, f64)>) -> Self {
        Series { label: label.to_string(), points, style: Style::Line }
    }
    pub fn points(label: &str, points: Vec<(f64, f64)>) -> Self {
        Series { label: label.to_string(), points, style: Style::Points }
    }
    pub fn reference(label: &str, points: Vec<(f64, f64)>) -> Self {
        Series { label: label.to_string(), points, style: Style::Reference }
    }
    /// A series from parallel x and y slices.
    pub fn xy(label: &str, x: &[f64], y: &[f64], style: Style) -> Self {
        Series { label: label.to_string(), points: x.iter().copied().zip(y.iter().copied()).collect(), style }
    }
}

/// One panel.
#[derive(Debug, Clone, Default)]
pub struct Chart {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub log_x: bool,
    pub log_y: bool,
    pub series: Vec<Series>,
    /// Fixed y range instead of the data's.
    pub y_range: Option<(f64, f64)>,
}

impl Chart {
    pub fn new(title: &str, x_label: &str, y_label: &str) -> Self {
        Chart { title: title.into(), x_label: x_label.into(), y_label: y_label.into(), ..Default::default() }
    }
    pub fn log_x(mut self) -> Self {
        self.log_x = true;
        self
    }
    pub fn log_y(mut self) -> Self {
        self.log_y = true;
        self
    }
    pub fn y_range(mut self, lo: f64, hi: f64) -> Self {
        self.y_range = Some((lo, hi));
        self
    }
    pub fn with(mut self, s: Series) -> Self {
        self.series.push(s);
        self
    }
}

const PALETTE: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
];

/// plotters draws text only with a registered font; we load DejaVu once (no system font library).
fn ensure_font() -> Result<(), ReportError> {
    static FONT: OnceLock<Result<(), String>> = OnceLock::new();
    FONT.get_or_init(|| {
        let candidates: Vec<String> = std::env::var("TENDON_FONT")
            .ok()
            .into_iter()
            .chain(
                [
                    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
                    "/usr/share/fonts/TTF/DejaVuSans.ttf",
                    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
                ]
                .map(String::from),
            )
            .collect();
        for c in &candidates {
            if let Ok(bytes) = std::fs::read(c) {
                // register_font wants 'static bytes; one font per process, so leaking it is the intent.
                let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
                return plotters::style::register_font("sans-serif", FontStyle::Normal, bytes)
                    .map_err(|_| format!("{c} is not a usable TrueType font"));
            }
        }
        Err(format!("none of {candidates:?} exists"))
    })
    .clone()
    .map_err(ReportError::Font)
}

fn finite_range(vals: impl Iterator<Item = f64>, log: bool) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in vals.filter(|v| v.is_finite() && (!log || *v > 0.0)) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return if log { (0.1, 10.0) } else { (0.0, 1.0) };
    }
    if log {
        if hi <= lo {
            return (lo / 2.0, hi * 2.0);
        }
        let f = (hi / lo).powf(0.05);
        (lo / f, hi * f)
    } else {
        let pad = if hi > lo { 0.05 * (hi - lo) } else { lo.abs().max(1.0) * 0.1 };
        (lo - pad, hi + pad)
    }
}

fn draw_panel<DB: DrawingBackend>(area: &DrawingArea<DB, plotters::coord::Shift>, c: &Chart) -> Result<(), String> {
    let e = |x: &dyn std::fmt::Display| x.to_string();
    let xs = || c.series.iter().flat_map(|s| s.points.iter().map(|p| p.0));
    let ys = || c.series.iter().flat_map(|s| s.points.iter().map(|p| p.1));
    let (x0, x1) = finite_range(xs(), c.log_x);
    let (y0, y1) = c.y_range.unwrap_or_else(|| finite_range(ys(), c.log_y));
    let mut b = ChartBuilder::on(area);
    b.caption(&c.title, ("sans-serif", 20)).margin(10).x_label_area_size(40).y_label_area_size(70);
    // Four coordinate combinations are four types in plotters; one macro draws them all.
    macro_rules! body {
        ($xr:expr, $yr:expr) => {{
            let mut ch = b.build_cartesian_2d($xr, $yr).map_err(|x| e(&x))?;
            ch.configure_mesh().x_desc(&c.x_label).y_desc(&c.y_label).label_style(("sans-serif", 14)).draw().map_err(|x| e(&x))?;
            let ok = |p: &(f64, f64)| p.0.is_finite() && p.1.is_finite() && (!c.log_x || p.0 > 0.0) && (!c.log_y || p.1 > 0.0);
            for (i, s) in c.series.iter().enumerate() {
                let color = PALETTE[i % PALETTE.len()];
                let pts: Vec<(f64, f64)> = s.points.iter().copied().filter(ok).collect();
                let drawn = match s.style {
                    Style::Line => ch.draw_series(LineSeries::new(pts, color.stroke_width(2))).map_err(|x| e(&x))?,
                    Style::Reference => ch.draw_series(LineSeries::new(pts, color.mix(0.6).stroke_width(1))).map_err(|x| e(&x))?,
                    Style::Points => ch.draw_series(pts.into_iter().map(|p| Circle::new(p, 3, color.filled()))).map_err(|x| e(&x))?,
                };
                if !s.label.is_empty() {
                    drawn.label(s.label.clone()).legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
                }
            }
            if c.series.iter().any(|s| !s.label.is_empty()) {
                ch.configure_series_labels()
                    .background_style(WHITE.mix(0.8))
                    .border_style(BLACK)
                    .label_font(("sans-serif", 13))
                    .draw()
                    .map_err(|x| e(&x))?;
            }
        }};
    }
    match (c.log_x, c.log_y) {
        (false, false) => body!(x0..x1, y0..y1),
        (true, false) => body!((x0..x1).log_scale(), y0..y1),
        (false, true) => body!(x0..x1, (y0..y1).log_scale()),
        (true, true) => body!((x0..x1).log_scale(), (y0..y1).log_scale()),
    }
    Ok(())
}

/// Draws `panels` stacked vertically into a PNG of `width` × (`panel_height` · n) pixels.
pub fn save_sized(path: &Path, panels: &[Chart], width: u32, panel_height: u32) -> Result<(), ReportError> {
    ensure_font()?;
    let err = |reason: String| ReportError::Plot { path: path.to_path_buf(), reason };
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(|source| ReportError::Write { path: dir.to_path_buf(), source })?;
    }
    let n = panels.len().max(1) as u32;
    let root = BitMapBackend::new(path, (width, panel_height * n)).into_drawing_area();
    root.fill(&WHITE).map_err(|x| err(x.to_string()))?;
    let areas = root.split_evenly((n as usize, 1));
    for (a, c) in areas.iter().zip(panels) {
        draw_panel(a, c).map_err(err)?;
    }
    root.present().map_err(|x| err(x.to_string()))?;
    Ok(())
}

/// [`save_sized`] at 900 px wide, 400 px per panel.
pub fn save(path: &Path, panels: &[Chart]) -> Result<(), ReportError> {
    save_sized(path, panels, 900, 400)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_linear_and_log_panels_to_png() {
        let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
        let f: Vec<f64> = (0..50).map(|i| 0.5 * 1.1f64.powi(i)).collect();
        let mag: Vec<f64> = f.iter().map(|f| 1.0 / (1.0 + (f / 10.0).powi(2)).sqrt()).collect();
        let p = dir.path().join("bode.png");
        save(
            &p,
            &[
                Chart::new("magnitude", "f (Hz)", "|H|").log_x().log_y().with(Series::xy("H", &f, &mag, Style::Line)),
                Chart::new("time", "t (s)", "x (m)").with(Series::points("x", vec![(0.0, 1.0), (1.0, f64::NAN), (2.0, 3.0)])),
            ],
        )
        .unwrap_or_else(|e| panic!("{e}"));
        let bytes = std::fs::read(&p).unwrap_or_default();
        assert_eq!(&bytes[1..4], b"PNG");
        assert!(bytes.len() > 5000, "a chart with text and lines, got {} bytes", bytes.len());
    }
}
