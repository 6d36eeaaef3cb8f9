//! PNG line plots for reports: every figure has a title, axis labels with units and a legend.
//!
//! ```no_run
//! use plot::{Figure, Series};
//! let s = Series::line("C800", vec![(0.0, 0.0), (1.0, 2.0)]);
//! Figure::new("Force–velocity", "velocity (m/s)", "force (kN)").draw("fv.png", &[s]).unwrap();
//! ```
//! Figures with several panels side by side: [`draw_grid`].

use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

static FONT: Once = Once::new();
const FONT_FAMILY: &str = "sans-serif";

fn register_font() {
    FONT.call_once(|| {
        let bytes: &'static [u8] = include_bytes!("../fonts/DejaVuSans.ttf");
        // Registration only fails on a malformed font, which is embedded and fixed.
        let _ = plotters::style::register_font(FONT_FAMILY, FontStyle::Normal, bytes);
    });
}

/// Errors of drawing a figure.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    #[error("cannot draw {path}: {message}")]
    Draw { path: String, message: String },
    #[error("{0}: no data to plot")]
    Empty(String),
}

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Style {
    Line,
    Points,
    LinePoints,
}

/// One named series of (x, y) points.
#[derive(Debug, Clone)]
pub struct Series {
    pub label: String,
    pub points: Vec<(f64, f64)>,
    pub style: Style,
    /// Index into the palette; `None` picks by the series' position.
    pub color: Option<usize>,
}

impl Series {
    pub fn line(label: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self {
            label: label.into(),
            points,
            style: Style::Line,
            color: None,
        }
    }
    pub fn points(label: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self {
            label: label.into(),
            points,
            style: Style::Points,
            color: None,
        }
    }
    pub fn line_points(label: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self {
            label: label.into(),
            points,
            style: Style::LinePoints,
            color: None,
        }
    }
    pub fn with_color(mut self, i: usize) -> Self {
        self.color = Some(i);
        self
    }
}

/// One panel: title, axis labels (with units) and axis options.
#[derive(Debug, Clone)]
pub struct Figure {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub log_x: bool,
    pub log_y: bool,
    pub x_range: Option<(f64, f64)>,
    pub y_range: Option<(f64, f64)>,
    pub width: u32,
    pub height: u32,
    /// One unit is as long on the x axis as on the y axis (profiles, geometry).
    pub equal_aspect: bool,
}

impl Figure {
    pub fn new(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
    ) -> Self {
        Self {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            log_x: false,
            log_y: false,
            x_range: None,
            y_range: None,
            width: 1000,
            height: 650,
            equal_aspect: false,
        }
    }
    pub fn log_x(mut self) -> Self {
        self.log_x = true;
        self
    }
    pub fn log_y(mut self) -> Self {
        self.log_y = true;
        self
    }
    pub fn x_range(mut self, lo: f64, hi: f64) -> Self {
        self.x_range = Some((lo, hi));
        self
    }
    pub fn y_range(mut self, lo: f64, hi: f64) -> Self {
        self.y_range = Some((lo, hi));
        self
    }
    /// Equal scales on both (linear) axes: the shorter range is widened about its centre.
    pub fn equal_aspect(mut self) -> Self {
        self.equal_aspect = true;
        self
    }
    pub fn size(mut self, width: u32, height: u32) -> Self {
        self.width = width;
        self.height = height;
        self
    }

    /// Draws the figure with its series into a PNG at `path`.
    pub fn draw(&self, path: impl AsRef<Path>, series: &[Series]) -> Result<(), PlotError> {
        draw_grid(
            path,
            self.width,
            self.height,
            1,
            &[(self.clone(), series.to_vec())],
        )
    }
}

/// Tick labels: plain with up to 4 decimals for moderate magnitudes, `1.5e-6` style otherwise.
pub fn tick(v: &f64) -> String {
    let a = v.abs();
    if a == 0.0 {
        return "0".into();
    }
    if !(1e-3..1e5).contains(&a) {
        let s = format!("{v:.2e}");
        let (m, e) = s.split_once('e').unwrap_or((&s, "0"));
        let m = m.trim_end_matches('0').trim_end_matches('.');
        return format!("{m}e{e}");
    }
    let s = format!("{v:.4}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// Tick label on an axis spanning `span`: a value within 1e-9 of the span from zero (the
/// round-off of a tick computed as `lo + k·step`, e.g. `-2.22e-16`) is written `0`.
pub fn tick_on(span: f64) -> impl Fn(&f64) -> String {
    move |v: &f64| {
        if v.abs() <= 1e-9 * span.abs() {
            "0".into()
        } else {
            tick(v)
        }
    }
}

/// Extends a y range upward so that a legend of `entries` lines in the upper right corner of a
/// plotting area `plot_px` pixels high sits above the data: the data keep the lower part of the
/// panel, the legend the top `(12 + 21·entries)` pixels (at most half the panel).
pub fn with_legend_headroom(
    (lo, hi): (f64, f64),
    log: bool,
    entries: usize,
    plot_px: f64,
) -> (f64, f64) {
    if entries == 0 || plot_px <= 0.0 || hi <= lo {
        return (lo, hi);
    }
    let frac = ((12.0 + 21.0 * entries as f64) / plot_px).min(0.5);
    if log {
        if lo <= 0.0 {
            return (lo, hi);
        }
        let (a, b) = (lo.ln(), hi.ln());
        (lo, (b + frac * (b - a) / (1.0 - frac)).exp())
    } else {
        (lo, hi + frac * (hi - lo) / (1.0 - frac))
    }
}

/// Widens one of the ranges about its centre so that both axes have the same units per pixel
/// on a `w × h` pixel plotting area.
pub fn equal_scales(
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
    (w, h): (f64, f64),
) -> ((f64, f64), (f64, f64)) {
    let (sx, sy) = ((x1 - x0) / w, (y1 - y0) / h);
    if sx > sy {
        let (c, half) = (0.5 * (y0 + y1), 0.5 * sx * h);
        ((x0, x1), (c - half, c + half))
    } else {
        let (c, half) = (0.5 * (x0 + x1), 0.5 * sy * w);
        ((c - half, c + half), (y0, y1))
    }
}

/// The points of a polyline that land on pixels other than the previous kept point's (the
/// first and last kept): what a `w × h` pixel panel can show of `pts` in the ranges given.
fn pixel_thin(
    pts: &[(f64, f64)],
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
    log: (bool, bool),
    (w, h): (f64, f64),
) -> Vec<(f64, f64)> {
    let map = |v: f64, lo: f64, hi: f64, log: bool, n: f64| -> i64 {
        let f = if log {
            (v.ln() - lo.ln()) / (hi.ln() - lo.ln())
        } else {
            (v - lo) / (hi - lo)
        };
        (f * n).round() as i64
    };
    let mut out: Vec<(f64, f64)> = Vec::with_capacity(pts.len().min(4 * (w + h) as usize));
    let mut last: Option<(i64, i64)> = None;
    for (i, &(x, y)) in pts.iter().enumerate() {
        let px = (map(x, x0, x1, log.0, w), map(y, y0, y1, log.1, h));
        if last != Some(px) || i + 1 == pts.len() {
            out.push((x, y));
            last = Some(px);
        }
    }
    out
}

const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
];

fn bounds(fig: &Figure, series: &[Series]) -> Option<((f64, f64), (f64, f64))> {
    let ok = |v: f64, log: bool| v.is_finite() && (!log || v > 0.0);
    let mut xs = (f64::INFINITY, f64::NEG_INFINITY);
    let mut ys = (f64::INFINITY, f64::NEG_INFINITY);
    for s in series {
        for &(x, y) in &s.points {
            if ok(x, fig.log_x) && ok(y, fig.log_y) {
                xs = (xs.0.min(x), xs.1.max(x));
                ys = (ys.0.min(y), ys.1.max(y));
            }
        }
    }
    if !xs.0.is_finite() {
        return None;
    }
    let pad = |(lo, hi): (f64, f64), log: bool| {
        if log {
            if hi <= lo {
                (lo / 2.0, hi * 2.0)
            } else {
                (lo, hi)
            }
        } else if hi <= lo {
            (
                lo - 1.0_f64.max(lo.abs() * 0.1),
                hi + 1.0_f64.max(hi.abs() * 0.1),
            )
        } else {
            let d = 0.05 * (hi - lo);
            (lo - d, hi + d)
        }
    };
    Some((
        fig.x_range.unwrap_or_else(|| pad(xs, fig.log_x)),
        fig.y_range.unwrap_or_else(|| pad(ys, fig.log_y)),
    ))
}

/// Draws several panels on one PNG, `columns` per row, each panel `(figure, series)`; the
/// image is `width × height` pixels in all.
pub fn draw_grid(
    path: impl AsRef<Path>,
    width: u32,
    height: u32,
    columns: usize,
    panels: &[(Figure, Vec<Series>)],
) -> Result<(), PlotError> {
    register_font();
    let path = path.as_ref();
    let err = |m: String| PlotError::Draw {
        path: path.display().to_string(),
        message: m,
    };
    // Drawn into memory, then encoded by `png` (plotters' own encoder would pull in the `image`
    // crate and its JPEG and BMP codecs: 12 s of the CI machine's build for one format).
    let mut rgb = vec![0u8; width as usize * height as usize * 3];
    let root = BitMapBackend::with_buffer(&mut rgb, (width, height)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
    let columns = columns.max(1);
    let rows = panels.len().div_ceil(columns);
    let areas = root.split_evenly((rows, columns));
    for ((fig, series), area) in panels.iter().zip(areas.iter()) {
        let ((x0, x1), (y0, y1)) =
            bounds(fig, series).ok_or_else(|| PlotError::Empty(fig.title.clone()))?;
        let (aw, ah) = area.dim_in_pixel();
        // Plotting area: the panel less caption (~32 px), x labels (45), margins (2 × 12).
        let (plot_w, plot_h) = ((aw as f64 - 104.0).max(1.0), (ah as f64 - 101.0).max(1.0));
        let (y0, y1) = if fig.y_range.is_some() {
            (y0, y1)
        } else {
            with_legend_headroom(
                (y0, y1),
                fig.log_y,
                series.iter().filter(|s| !s.label.is_empty()).count(),
                plot_h,
            )
        };
        let ((x0, x1), (y0, y1)) = if fig.equal_aspect && !fig.log_x && !fig.log_y {
            equal_scales((x0, x1), (y0, y1), (plot_w, plot_h))
        } else {
            ((x0, x1), (y0, y1))
        };
        let (x_tick, y_tick) = (tick_on(x1 - x0), tick_on(y1 - y0));
        macro_rules! body {
            ($chart:expr) => {{
                let mut chart = $chart;
                chart
                    .configure_mesh()
                    .x_desc(fig.x_label.as_str())
                    .y_desc(fig.y_label.as_str())
                    .x_label_formatter(&x_tick)
                    .y_label_formatter(&y_tick)
                    .label_style((FONT_FAMILY, 15))
                    .axis_desc_style((FONT_FAMILY, 17))
                    .light_line_style(RGBColor(235, 235, 235))
                    .draw()
                    .map_err(|e| err(e.to_string()))?;
                for (i, s) in series.iter().enumerate() {
                    let color = PALETTE[s.color.unwrap_or(i) % PALETTE.len()];
                    let pts: Vec<(f64, f64)> = s
                        .points
                        .iter()
                        .copied()
                        .filter(|(x, y)| x.is_finite() && y.is_finite())
                        .collect();
                    let style = ShapeStyle::from(&color).stroke_width(2);
                    match s.style {
                        Style::Line | Style::LinePoints => {
                            // Only the points on distinct pixels, each segment drawn on its own
                            // 2 px wide: a polyline of sub-pixel segments renders dotted, and
                            // plotters joins thick polylines with miters that shoot far out of the
                            // panel at one-sample spikes.
                            let line = pixel_thin(
                                &pts,
                                (x0, x1),
                                (y0, y1),
                                (fig.log_x, fig.log_y),
                                (plot_w, plot_h),
                            );
                            let anno = chart
                                .draw_series(
                                    line.windows(2)
                                        .map(|w| PathElement::new(vec![w[0], w[1]], style)),
                                )
                                .map_err(|e| err(e.to_string()))?;
                            anno.label(s.label.as_str()).legend(move |(x, y)| {
                                PathElement::new(vec![(x, y), (x + 20, y)], style)
                            });
                            if s.style == Style::LinePoints {
                                chart
                                    .draw_series(
                                        pts.iter().map(|&p| Circle::new(p, 3, color.filled())),
                                    )
                                    .map_err(|e| err(e.to_string()))?;
                            }
                        }
                        Style::Points => {
                            let anno = chart
                                .draw_series(pts.iter().map(|&p| Circle::new(p, 3, color.filled())))
                                .map_err(|e| err(e.to_string()))?;
                            anno.label(s.label.as_str())
                                .legend(move |(x, y)| Circle::new((x + 10, y), 3, color.filled()));
                        }
                    }
                }
                chart
                    .configure_series_labels()
                    .label_font((FONT_FAMILY, 15))
                    .background_style(WHITE.mix(0.85))
                    .border_style(BLACK)
                    .position(SeriesLabelPosition::UpperRight)
                    .draw()
                    .map_err(|e| err(e.to_string()))?;
            }};
        }
        let mut b = ChartBuilder::on(area);
        b.caption(fig.title.as_str(), (FONT_FAMILY, 20))
            .margin(12)
            .x_label_area_size(45)
            .y_label_area_size(80);
        match (fig.log_x, fig.log_y) {
            (false, false) => body!(
                b.build_cartesian_2d(x0..x1, y0..y1)
                    .map_err(|e| err(e.to_string()))?
            ),
            (true, false) => body!(
                b.build_cartesian_2d((x0..x1).log_scale(), y0..y1)
                    .map_err(|e| err(e.to_string()))?
            ),
            (false, true) => body!(
                b.build_cartesian_2d(x0..x1, (y0..y1).log_scale())
                    .map_err(|e| err(e.to_string()))?
            ),
            (true, true) => body!(
                b.build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
                    .map_err(|e| err(e.to_string()))?
            ),
        }
    }
    root.present().map_err(|e| err(e.to_string()))?;
    drop((areas, root));
    write_png(path, width, height, &rgb).map_err(err)
}

/// Writes 8-bit RGB pixels, row by row from the top, as a PNG file: through `<path>.partial`,
/// renamed when complete, so that a failed write (a full disk) leaves nothing under the final
/// name and an earlier figure of that name stays as it was.
fn write_png(path: &Path, width: u32, height: u32, rgb: &[u8]) -> Result<(), String> {
    let mut partial = path.as_os_str().to_owned();
    partial.push(".partial");
    let partial = std::path::PathBuf::from(partial);
    let mut bytes = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut bytes, width, height);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        // The settings plotters' encoder (`image` 0.24's PNG encoder) used: fast compression,
        // the adaptive filter, so that encoding costs what it did; png's own default is its
        // slower default deflate level.
        enc.set_compression(png::Compression::Fast);
        enc.set_filter(png::FilterType::Sub);
        enc.set_adaptive_filter(png::AdaptiveFilterType::Adaptive);
        let mut w = enc.write_header().map_err(|e| e.to_string())?;
        w.write_image_data(rgb).map_err(|e| e.to_string())?;
        w.finish().map_err(|e| e.to_string())?;
    }
    let write = || -> Result<(), String> {
        use std::io::Write as _;
        let mut file = std::fs::File::create(&partial).map_err(|e| e.to_string())?;
        file.write_all(&bytes).map_err(|e| e.to_string())?;
        file.sync_all().map_err(|e| e.to_string())?;
        std::fs::rename(&partial, path).map_err(|e| e.to_string())
    };
    write().inspect_err(|_| {
        let _ = std::fs::remove_file(&partial);
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A figure is a complete PNG under its name and nothing else (its 8-byte signature and the
    /// size asked for in the header); a write that fails at the end (the name is taken by a
    /// directory) leaves no `.partial` and the directory as it was.
    #[test]
    fn a_figure_is_written_whole_or_not_at_all() {
        let d = std::env::temp_dir().join(format!("yawdamp-plot-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        let fig = || {
            vec![(
                Figure::new("t", "x", "y"),
                vec![Series::line("a", vec![(0.0, 0.0), (1.0, 1.0)])],
            )]
        };
        let ok = d.join("ok.png");
        draw_grid(&ok, 320, 200, 1, &fig()).unwrap();
        let bytes = std::fs::read(&ok).unwrap();
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
        assert_eq!(u32::from_be_bytes(bytes[16..20].try_into().unwrap()), 320);
        assert_eq!(u32::from_be_bytes(bytes[20..24].try_into().unwrap()), 200);
        let taken = d.join("taken.png");
        std::fs::create_dir_all(taken.join("inside")).unwrap();
        assert!(draw_grid(&taken, 320, 200, 1, &fig()).is_err());
        assert!(taken.join("inside").is_dir());
        let left: Vec<_> = std::fs::read_dir(&d)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        assert!(!left.iter().any(|n| n.ends_with(".partial")), "{left:?}");
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn tick_labels_are_short() {
        assert_eq!(tick(&9.999999999e-6), "1e-5");
        assert_eq!(tick(&2.5e-7), "2.5e-7");
        assert_eq!(tick(&0.1), "0.1");
        assert_eq!(tick(&15.0), "15");
        assert_eq!(tick(&-2.125), "-2.125");
        assert_eq!(tick(&0.0), "0");
        // The round-off zero of a computed tick is written 0, a small real value not.
        assert_eq!(tick_on(20.0)(&-2.220446049250313e-16), "0");
        assert_eq!(tick_on(1e-5)(&2.5e-7), "2.5e-7");
    }

    /// The legend's share of the panel goes on top of the data: 2 entries (54 px) in a 540 px
    /// plotting area take the top 10 %, so the data's range 0–9 becomes 0–10; log axes the same
    /// in decades; no legend, no change.
    #[test]
    fn legend_headroom_keeps_the_data_below_the_legend() {
        let (lo, hi) = with_legend_headroom((0.0, 9.0), false, 2, 540.0);
        assert_eq!(lo, 0.0);
        assert!((hi - 10.0).abs() < 1e-12, "{hi}");
        let (_, hl) = with_legend_headroom((1.0, 1e9), true, 2, 540.0);
        assert!((hl.log10() - 10.0).abs() < 1e-9, "{hl}");
        assert_eq!(
            with_legend_headroom((0.0, 9.0), false, 0, 540.0),
            (0.0, 9.0)
        );
    }

    /// Equal scales: a 100 × 10 range on a 500 × 250 px area becomes 100 × 50 (0.2 units per
    /// pixel on both axes), centred on the data.
    #[test]
    fn equal_scales_give_the_same_units_per_pixel() {
        let ((x0, x1), (y0, y1)) = equal_scales((0.0, 100.0), (0.0, 10.0), (500.0, 250.0));
        assert_eq!((x0, x1), (0.0, 100.0));
        assert!(
            (y0 + 20.0).abs() < 1e-12 && (y1 - 30.0).abs() < 1e-12,
            "{y0} {y1}"
        );
        let ((a, b), _) = equal_scales((0.0, 1.0), (0.0, 10.0), (500.0, 250.0));
        assert!(((b - a) / 500.0 - 10.0 / 250.0).abs() < 1e-12);
    }

    /// Pixel thinning keeps a line's shape: 100 000 points of a sine (9.5 periods) on a
    /// 500 × 300 px panel become at most one point per pixel step of the trace, 500 across plus
    /// 9.5 · 4 · 273 up and down ≈ 10 900, the first and last kept, the extremes within a pixel.
    #[test]
    fn pixel_thinning_keeps_the_shape() {
        let pts: Vec<(f64, f64)> = (0..100_000)
            .map(|i| (i as f64 * 1e-4, (i as f64 * 1e-4 * 6.0).sin()))
            .collect();
        let t = pixel_thin(
            &pts,
            (0.0, 10.0),
            (-1.1, 1.1),
            (false, false),
            (500.0, 300.0),
        );
        assert!(t.len() < 11_000 && t.len() > 500, "{}", t.len());
        assert_eq!((t[0], *t.last().unwrap()), (pts[0], *pts.last().unwrap()));
        let ymax = t.iter().map(|p| p.1).fold(f64::MIN, f64::max);
        assert!(ymax > 1.0 - 2.2 / 300.0, "{ymax}");
    }

    #[test]
    fn draws_a_png_with_linear_and_log_axes() {
        let dir = std::env::temp_dir().join(format!("plot-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let s = vec![Series::line(
            "sine",
            (0..100)
                .map(|i| (i as f64 * 0.1 + 0.1, (i as f64 * 0.1).sin() + 2.0))
                .collect(),
        )];
        let p = dir.join("lin.png");
        Figure::new("A sine", "time (s)", "value (m)")
            .draw(&p, &s)
            .unwrap();
        let bytes = std::fs::read(&p).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
        Figure::new("Log", "f (Hz)", "PSD ((m/s²)²/Hz)")
            .log_x()
            .log_y()
            .draw(dir.join("log.png"), &s)
            .unwrap();
        assert!(matches!(
            Figure::new("e", "x", "y").draw(dir.join("e.png"), &[]),
            Err(PlotError::Empty(_))
        ));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
