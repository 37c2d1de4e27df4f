//! Line plots of study results and the outline picture of a run, as PNG and SVG (plotters).
//!
//! Text is drawn with DejaVu Sans embedded in the binary (`scenarios/fonts/`), registered with
//! plotters' `ab_glyph` backend: no system font is looked up, so a bare machine draws the
//! same labels.

use crate::run_error::RunError;
use plotters::prelude::*;
use std::path::Path;
use std::sync::OnceLock;

/// One named curve.
#[derive(Debug, Clone)]
pub struct Curve {
    /// Legend label.
    pub label: String,
    /// Points (x, y).
    pub points: Vec<(f64, f64)>,
    /// Draw markers instead of a line.
    pub markers: bool,
}

/// What a figure shows.
#[derive(Debug, Clone)]
pub struct Figure<'a> {
    /// Title.
    pub title: &'a str,
    /// x-axis label.
    pub x_label: &'a str,
    /// y-axis label.
    pub y_label: &'a str,
    /// The curves.
    pub curves: Vec<Curve>,
}

/// DejaVu Sans 2.37 (Bitstream Vera licence, `scenarios/fonts/LICENSE-DejaVu.txt`), the one
/// font of every plot.
const FONT: &[u8] = include_bytes!("../../fonts/DejaVuSans.ttf");

/// Registers the embedded font as `sans-serif` (plotters' `ab_glyph` backend looks up only
/// registered fonts, never the system's). False only if the embedded bytes do not parse.
fn font_available() -> bool {
    static OK: OnceLock<bool> = OnceLock::new();
    *OK.get_or_init(|| {
        plotters::style::register_font("sans-serif", FontStyle::Normal, FONT).is_ok()
    })
}

const COLORS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(140, 86, 75),
];

fn draw_figure<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    fig: &Figure<'_>,
    text: bool,
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    let pts = fig.curves.iter().flat_map(|c| c.points.iter());
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for &(x, y) in pts {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    if x0 > x1 {
        (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
    }
    let pad = ((y1 - y0) * 0.05).max(1e-12);
    let mut builder = ChartBuilder::on(&root);
    builder.margin(15);
    if text {
        builder
            .caption(fig.title, ("sans-serif", 22))
            .x_label_area_size(45)
            .y_label_area_size(70);
    }
    let mut chart = builder
        .build_cartesian_2d(x0..x1.max(x0 + 1e-12), (y0 - pad)..(y1 + pad))
        .map_err(e)?;
    let mut mesh = chart.configure_mesh();
    if text {
        mesh.x_desc(fig.x_label).y_desc(fig.y_label);
    } else {
        mesh.x_labels(0).y_labels(0);
    }
    mesh.draw().map_err(e)?;
    for (i, c) in fig.curves.iter().enumerate() {
        let color = COLORS[i % COLORS.len()];
        let series = if c.markers {
            chart
                .draw_series(c.points.iter().map(|&p| Circle::new(p, 3, color.filled())))
                .map_err(e)?
        } else {
            chart
                .draw_series(LineSeries::new(
                    c.points.iter().copied(),
                    color.stroke_width(2),
                ))
                .map_err(e)?
        };
        // A curve without a label (the markers of a line drawn as its own curve) has no
        // legend entry.
        if text && !c.label.is_empty() {
            let label = c.label.clone();
            series
                .label(label)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color));
        }
    }
    if text {
        chart
            .configure_series_labels()
            .position(legend_position(fig, (x0, x1), (y0 - pad, y1 + pad)))
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(e)?;
    }
    root.present().map_err(e)?;
    Ok(())
}

/// Where the legend of `fig` goes: of the middle of the right side (plotters' default) and
/// the four corners, the first, in that order, that holds the fewest of the curves' points
/// (each region a 40 % × 40 % box of the plot), so that the legend hides as little as it can.
fn legend_position(fig: &Figure<'_>, x: (f64, f64), y: (f64, f64)) -> SeriesLabelPosition {
    let (wx, wy) = ((x.1 - x.0).max(1e-300), (y.1 - y.0).max(1e-300));
    let regions = [
        (SeriesLabelPosition::MiddleRight, (0.6, 1.0), (0.3, 0.7)),
        (SeriesLabelPosition::UpperRight, (0.6, 1.0), (0.6, 1.0)),
        (SeriesLabelPosition::LowerRight, (0.6, 1.0), (0.0, 0.4)),
        (SeriesLabelPosition::UpperLeft, (0.0, 0.4), (0.6, 1.0)),
        (SeriesLabelPosition::LowerLeft, (0.0, 0.4), (0.0, 0.4)),
    ];
    let count = |(ux, uy): ((f64, f64), (f64, f64))| {
        fig.curves
            .iter()
            .flat_map(|c| c.points.iter())
            .filter(|&&(px, py)| {
                let (u, v) = ((px - x.0) / wx, (py - y.0) / wy);
                (ux.0..=ux.1).contains(&u) && (uy.0..=uy.1).contains(&v)
            })
            .count()
    };
    let mut best = (usize::MAX, SeriesLabelPosition::MiddleRight);
    for (pos, ux, uy) in regions {
        let n = count((ux, uy));
        if n < best.0 {
            best = (n, pos);
        }
    }
    best.1
}

/// Something drawn the same way into a bitmap and an SVG.
trait Drawing {
    /// Size in pixels.
    fn size(&self) -> (u32, u32);
    /// Draws into `root`, with text or without.
    fn draw<DB: DrawingBackend>(
        &self,
        root: DrawingArea<DB, plotters::coord::Shift>,
        text: bool,
    ) -> Result<(), String>;
}

impl Drawing for Figure<'_> {
    fn size(&self) -> (u32, u32) {
        (900, 600)
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: DrawingArea<DB, plotters::coord::Shift>,
        text: bool,
    ) -> Result<(), String> {
        draw_figure(root, self, text)
    }
}

/// One segment (u, v) → (u, v).
pub type Segment = [(f64, f64); 2];

/// One panel of an outline picture: the objects' cuts at one time.
#[derive(Debug, Clone)]
pub struct OutlinePanel {
    /// Panel title (the time).
    pub title: String,
    /// Per object (in the order of [`OutlineFigure::labels`]), its segments.
    pub segments: Vec<Vec<Segment>>,
}

/// The outline picture: panels stacked top to bottom over the same walls.
#[derive(Debug, Clone)]
pub struct OutlineFigure {
    /// Title over the panels.
    pub title: String,
    /// Horizontal and vertical axis labels.
    pub axis_labels: [String; 2],
    /// Object names, the legend.
    pub labels: Vec<String>,
    /// Centres (u, v) of the solid squares.
    pub solid: Vec<(f64, f64)>,
    /// Side of a solid square.
    pub cell: f64,
    /// The box along (u, v) (the vertical range shown; the horizontal one when no outline).
    pub bounds: Option<[(f64, f64); 2]>,
    /// The panels.
    pub panels: Vec<OutlinePanel>,
}

impl OutlineFigure {
    const WIDTH: u32 = 900;
    const TITLE: u32 = 40;
    /// Caption and x-label area of a panel, and the y-label area and margins.
    const PANEL_EXTRA: u32 = 80;
    const SIDE_EXTRA: u32 = 90;

    /// The shown ranges: horizontally the outlines' span with a margin of a third of it (at
    /// least two cells), clipped to the box; vertically the box (or the outlines' span).
    fn ranges(&self) -> [(f64, f64); 2] {
        let mut r = [(f64::MAX, f64::MIN); 2];
        for p in &self.panels {
            for (u, v) in p.segments.iter().flatten().flatten() {
                r[0] = (r[0].0.min(*u), r[0].1.max(*u));
                r[1] = (r[1].0.min(*v), r[1].1.max(*v));
            }
        }
        let pad = |(a, b): (f64, f64)| {
            let m = ((b - a) / 3.0).max(2.0 * self.cell);
            (a - m, b + m)
        };
        match (self.bounds, r[0].0 <= r[0].1) {
            (Some(b), true) => {
                let (a, c) = pad(r[0]);
                [(a.max(b[0].0), c.min(b[0].1)), b[1]]
            }
            (Some(b), false) => b,
            (None, true) => [pad(r[0]), pad(r[1])],
            (None, false) => [(0.0, 1.0), (0.0, 1.0)],
        }
    }

    /// Plot height of one panel at the shown aspect ratio (equal scales).
    fn panel_height(&self) -> u32 {
        let [(u0, u1), (v0, v1)] = self.ranges();
        let w = f64::from(Self::WIDTH - Self::SIDE_EXTRA);
        (w * (v1 - v0) / (u1 - u0).max(1e-12)).clamp(60.0, 900.0) as u32 + Self::PANEL_EXTRA
    }
}

impl Drawing for OutlineFigure {
    fn size(&self) -> (u32, u32) {
        let n = self.panels.len().max(1) as u32;
        (Self::WIDTH, Self::TITLE + n * self.panel_height())
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: DrawingArea<DB, plotters::coord::Shift>,
        text: bool,
    ) -> Result<(), String> {
        let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        root.fill(&WHITE).map_err(e)?;
        let root = if text {
            root.titled(&self.title, ("sans-serif", 20)).map_err(e)?
        } else {
            root.margin(Self::TITLE, 0, 0, 0)
        };
        let [(u0, u1), (v0, v1)] = self.ranges();
        let areas = root.split_evenly((self.panels.len().max(1), 1));
        let gray = RGBColor(190, 190, 190);
        let half = 0.5 * self.cell;
        for (panel, area) in self.panels.iter().zip(&areas) {
            let mut builder = ChartBuilder::on(area);
            builder.margin(10);
            if text {
                builder
                    .caption(&panel.title, ("sans-serif", 16))
                    .x_label_area_size(35)
                    .y_label_area_size(50);
            }
            let mut chart = builder.build_cartesian_2d(u0..u1, v0..v1).map_err(e)?;
            let mut mesh = chart.configure_mesh();
            mesh.disable_mesh();
            if text {
                mesh.x_desc(&self.axis_labels[0])
                    .y_desc(&self.axis_labels[1]);
            } else {
                mesh.x_labels(0).y_labels(0);
            }
            mesh.draw().map_err(e)?;
            chart
                .draw_series(
                    self.solid
                        .iter()
                        .filter(|(u, v)| {
                            *u + half >= u0 && *u - half <= u1 && *v + half >= v0 && *v - half <= v1
                        })
                        .map(|&(u, v)| {
                            Rectangle::new(
                                [
                                    ((u - half).max(u0), (v - half).max(v0)),
                                    ((u + half).min(u1), (v + half).min(v1)),
                                ],
                                gray.filled(),
                            )
                        }),
                )
                .map_err(e)?;
            let n = panel.segments.len() as u32;
            for (i, segs) in panel.segments.iter().enumerate() {
                let color = COLORS[i % COLORS.len()];
                // NOTE: earlier objects are drawn wider, so that outlines that coincide (like
                // laws that barely differ) still show every colour.
                let width = 2 + 2 * (n - 1 - i as u32).min(3);
                let series = chart
                    .draw_series(
                        segs.iter()
                            .map(|s| PathElement::new(s.to_vec(), color.stroke_width(width))),
                    )
                    .map_err(e)?;
                if text && let Some(label) = self.labels.get(i) {
                    series.label(label.clone()).legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(width))
                    });
                }
            }
            if text {
                chart
                    .configure_series_labels()
                    .position(SeriesLabelPosition::UpperRight)
                    .background_style(WHITE.mix(0.8))
                    .border_style(BLACK)
                    .draw()
                    .map_err(e)?;
            }
        }
        root.present().map_err(e)?;
        Ok(())
    }
}

/// Writes `stem.png` and `stem.svg`.
pub fn write(stem: &Path, fig: &Figure<'_>) -> Result<(), RunError> {
    write_drawing(stem, fig)
}

/// Writes the outline picture as `stem.png` and `stem.svg`.
pub fn write_outlines(stem: &Path, fig: &OutlineFigure) -> Result<(), RunError> {
    write_drawing(stem, fig)
}

fn write_drawing(stem: &Path, fig: &impl Drawing) -> Result<(), RunError> {
    let text = font_available();
    let size = fig.size();
    let fail = |path: &Path, what: String| RunError::Write {
        path: path.to_owned(),
        source: std::io::Error::other(what),
    };
    if let Some(dir) = stem.parent() {
        std::fs::create_dir_all(dir).map_err(|e| fail(dir, e.to_string()))?;
    }
    let png = stem.with_extension("png");
    let tmp = stem.with_extension("tmp.png");
    fig.draw(BitMapBackend::new(&tmp, size).into_drawing_area(), text)
        .map_err(|w| fail(&png, w))?;
    std::fs::rename(&tmp, &png).map_err(|e| fail(&png, e.to_string()))?;
    let mut svg = String::new();
    fig.draw(
        SVGBackend::with_string(&mut svg, size).into_drawing_area(),
        true,
    )
    .or_else(|_| {
        svg.clear();
        fig.draw(
            SVGBackend::with_string(&mut svg, size).into_drawing_area(),
            false,
        )
    })
    .map_err(|w| fail(&stem.with_extension("svg"), w))?;
    crate::outdir::write_atomic(&stem.with_extension("svg"), svg.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Pixels darker than the light grey of the fine grid in rows `rows` of the PNG at `path`.
    fn ink(path: &Path, rows: std::ops::Range<u32>) -> usize {
        let img = image::open(path).unwrap().to_rgb8();
        rows.flat_map(|y| (0..img.width()).map(move |x| (x, y)))
            .filter(|&(x, y)| img.get_pixel(x, y).0.iter().any(|&c| c < 200))
            .count()
    }

    #[test]
    fn the_embedded_font_draws_the_axis_labels_on_any_machine() {
        assert!(font_available(), "the embedded font registers");
        let dir = tempfile::tempdir().unwrap();
        let fig = |x_label| Figure {
            title: "",
            x_label,
            y_label: "",
            curves: vec![Curve {
                label: "c".into(),
                points: vec![(0.0, 0.0), (1.0, 1.0)],
                markers: false,
            }],
        };
        write(
            &dir.path().join("with"),
            &fig("time t / µs (the membrane, γ̇ t)"),
        )
        .unwrap();
        write(&dir.path().join("without"), &fig("")).unwrap();
        // The 900 × 600 figure: a 15 px margin and the 45 px x-label area above it hold the
        // tick numbers (rows ≈ 545–555) and, below them, the axis label (rows ≈ 572–584).
        let band = 562..598;
        let with = ink(&dir.path().join("with.png"), band.clone());
        let without = ink(&dir.path().join("without.png"), band.clone());
        assert!(
            with > without + 150,
            "label band: {with} dark pixels with the label, {without} without"
        );
        // The tick numbers are text too: without a font they would be missing.
        let ticks = ink(&dir.path().join("without.png"), 542..560);
        assert!(ticks > 150, "tick numbers: {ticks} dark pixels");
        let svg = std::fs::read_to_string(dir.path().join("with.svg")).unwrap();
        assert!(
            svg.contains("time t / µs"),
            "the SVG carries the label as text"
        );
    }
}
