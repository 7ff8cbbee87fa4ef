//! A small layer over plotters: figures of line panels, drawn to SVG text.
//! Every figure of a report goes through [`render`], so that they share
//! one look and one way of handling logarithmic axes and empty data.

use plotters::prelude::*;

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Style {
    Line,
    Dashed,
    Points,
}

/// One series of a panel.
#[derive(Debug, Clone)]
pub struct Series {
    /// The legend entry; empty for none.
    pub label: String,
    pub color: RGBColor,
    pub points: Vec<(f64, f64)>,
    pub style: Style,
}

impl Series {
    pub fn new(label: impl Into<String>, color: RGBColor, points: Vec<(f64, f64)>) -> Self {
        Self {
            label: label.into(),
            color,
            points,
            style: Style::Line,
        }
    }

    pub fn styled(mut self, style: Style) -> Self {
        self.style = style;
        self
    }
}

/// How an axis maps values.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Axis {
    Linear,
    /// Base-10 logarithm; values ≤ `LOG_FLOOR` are drawn at the floor.
    Log10,
    /// Base-2 logarithm (performance profiles).
    Log2,
}

/// Values at or below this are drawn at it on a logarithmic axis.
pub const LOG_FLOOR: f64 = 1e-16;

impl Axis {
    fn map(self, v: f64) -> f64 {
        match self {
            Axis::Linear => v,
            Axis::Log10 => v.max(LOG_FLOOR).log10(),
            Axis::Log2 => v.max(LOG_FLOOR).log2(),
        }
    }

    fn label(self, v: f64) -> String {
        match self {
            Axis::Linear => {
                let a = v.abs();
                // A tick at zero computed as a rounding residue (−3.5e-18).
                if a < 1e-12 {
                    return "0".to_string();
                }
                if !(1e-3..1e4).contains(&a) {
                    format!("{v:.1e}")
                } else {
                    let s = format!("{v:.3}");
                    let s = s.trim_end_matches('0').trim_end_matches('.');
                    if s == "-0" {
                        "0".to_string()
                    } else {
                        s.to_string()
                    }
                }
            }
            // Decades as 1e1; ticks between them with two digits (1.6e1),
            // so that no two ticks of a short axis read the same.
            Axis::Log10 if (v - v.round()).abs() < 1e-9 => format!("1e{}", v.round()),
            Axis::Log10 => format!("{:.1e}", 10f64.powf(v)),
            Axis::Log2 => format!("{:.3}", 2f64.powf(v))
                .trim_end_matches('0')
                .trim_end_matches('.')
                .to_string(),
        }
    }
}

/// One panel of a figure.
#[derive(Debug, Clone)]
pub struct Panel {
    pub title: String,
    pub x_desc: String,
    pub y_desc: String,
    pub x_axis: Axis,
    pub y_axis: Axis,
    /// Fixed ranges (in data units); `None` to fit the data.
    pub x_range: Option<(f64, f64)>,
    pub y_range: Option<(f64, f64)>,
    pub series: Vec<Series>,
    /// Draws the labelled lines in layers, the earlier ones wider, so that
    /// lines that coincide (backends at the same optimum) all stay
    /// visible.
    pub layered: bool,
}

impl Panel {
    pub fn new(
        title: impl Into<String>,
        x_desc: impl Into<String>,
        y_desc: impl Into<String>,
    ) -> Self {
        Self {
            title: title.into(),
            x_desc: x_desc.into(),
            y_desc: y_desc.into(),
            x_axis: Axis::Linear,
            y_axis: Axis::Linear,
            x_range: None,
            y_range: None,
            series: Vec::new(),
            layered: false,
        }
    }

    pub fn layered(mut self) -> Self {
        self.layered = true;
        self
    }

    pub fn log_y(mut self) -> Self {
        self.y_axis = Axis::Log10;
        self
    }
}

/// The palette of the backends and of the joints.
pub const COLORS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(140, 86, 75),
];

/// A range that holds `values` with a margin, never empty.
fn fit(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let span = hi - lo;
    if span <= 1e-12 * lo.abs().max(1.0) {
        let pad = 0.5 * lo.abs().max(1e-3);
        return (lo - pad, hi + pad);
    }
    (lo - 0.05 * span, hi + 0.05 * span)
}

type Error = String;

/// The corner of the plot with the fewest data points, for the legend.
fn emptiest_corner(
    series: &[Vec<(f64, f64)>],
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
) -> SeriesLabelPosition {
    let (wx, wy) = (0.4 * (x1 - x0), 0.4 * (y1 - y0));
    let corners = [
        (SeriesLabelPosition::UpperRight, x1 - wx, x1, y1 - wy, y1),
        (SeriesLabelPosition::UpperLeft, x0, x0 + wx, y1 - wy, y1),
        (SeriesLabelPosition::LowerRight, x1 - wx, x1, y0, y0 + wy),
        (SeriesLabelPosition::LowerLeft, x0, x0 + wx, y0, y0 + wy),
    ];
    let count = |&(_, a, b, c, d): &(SeriesLabelPosition, f64, f64, f64, f64)| {
        series
            .iter()
            .flatten()
            .filter(|(x, y)| (a..=b).contains(x) && (c..=d).contains(y))
            .count()
    };
    let mut best = 0;
    for i in 1..corners.len() {
        if count(&corners[i]) < count(&corners[best]) {
            best = i;
        }
    }
    corners[best].0.clone()
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    p: &Panel,
) -> Result<(), Error>
where
    DB::ErrorType: 'static,
{
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| format!("drawing '{}': {e}", p.title);
    let mapped: Vec<Vec<(f64, f64)>> = p
        .series
        .iter()
        .map(|s| {
            s.points
                .iter()
                .filter(|(x, y)| x.is_finite() && y.is_finite())
                .map(|&(x, y)| (p.x_axis.map(x), p.y_axis.map(y)))
                .collect()
        })
        .collect();
    let x_range = match p.x_range {
        Some((a, b)) => (p.x_axis.map(a), p.x_axis.map(b)),
        None => fit(mapped.iter().flatten().map(|q| q.0)),
    };
    let y_range = match p.y_range {
        Some((a, b)) => (p.y_axis.map(a), p.y_axis.map(b)),
        None => fit(mapped.iter().flatten().map(|q| q.1)),
    };
    let legend_at = emptiest_corner(&mapped, x_range, y_range);
    let mut chart = ChartBuilder::on(area)
        .caption(&p.title, ("sans-serif", 16))
        .margin(8)
        .x_label_area_size(36)
        .y_label_area_size(62)
        .build_cartesian_2d(x_range.0..x_range.1, y_range.0..y_range.1)
        .map_err(e)?;
    let (xa, ya) = (p.x_axis, p.y_axis);
    let xf = move |v: &f64| xa.label(*v);
    let yf = move |v: &f64| ya.label(*v);
    chart
        .configure_mesh()
        .x_desc(&p.x_desc)
        .y_desc(&p.y_desc)
        .x_labels(6)
        .y_labels(6)
        .x_label_formatter(&xf)
        .y_label_formatter(&yf)
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(e)?;
    let mut any_label = false;
    // In a layered panel, the earlier a labelled line the wider, each drawn
    // over the ones before.
    let layer = |s: &Series| p.layered && s.style == Style::Line && !s.label.is_empty();
    let lines = p.series.iter().filter(|s| layer(s)).count();
    let mut line_index = 0;
    for (s, pts) in p.series.iter().zip(mapped) {
        let color = s.color;
        let width = if layer(s) {
            line_index += 1;
            1 + 2 * (lines - line_index) as u32
        } else {
            2
        };
        let style = ShapeStyle::from(&color).stroke_width(width.min(9));
        let drawn = match s.style {
            Style::Line => chart.draw_series(LineSeries::new(pts, style)).map_err(e)?,
            Style::Dashed => chart
                .draw_series(DashedLineSeries::new(
                    pts,
                    6,
                    4,
                    ShapeStyle::from(&color).stroke_width(1),
                ))
                .map_err(e)?,
            Style::Points => chart
                .draw_series(pts.into_iter().map(|q| Circle::new(q, 4, style.filled())))
                .map_err(e)?,
        };
        if !s.label.is_empty() {
            any_label = true;
            // The legend's sample is drawn as the series is.
            let kind = s.style;
            drawn.label(s.label.clone()).legend(move |(x, y)| {
                // Three segments (relative to the sample's anchor): joined
                // for a line, apart for a dashed line, one short thick one
                // for points.
                let (segments, w): ([(i32, i32); 3], u32) = match kind {
                    Style::Line => ([(0, 6), (6, 12), (12, 18)], 2),
                    Style::Dashed => ([(0, 5), (8, 13), (16, 18)], 1),
                    Style::Points => ([(7, 11), (9, 9), (9, 9)], 6),
                };
                let seg = |(a, b): (i32, i32)| {
                    PathElement::new(
                        vec![(a, 0), (b, 0)],
                        ShapeStyle::from(&color).stroke_width(w),
                    )
                };
                EmptyElement::at((x, y)) + seg(segments[0]) + seg(segments[1]) + seg(segments[2])
            });
        }
    }
    if any_label {
        chart
            .configure_series_labels()
            .position(legend_at)
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(180, 180, 180))
            .label_font(("sans-serif", 12))
            .draw()
            .map_err(e)?;
    }
    Ok(())
}

/// Draws `panels` on a grid of `rows × cols` cells of `cell` pixels each
/// and returns the SVG text.
pub fn render(
    panels: &[Panel],
    (rows, cols): (usize, usize),
    cell: (u32, u32),
) -> Result<String, Error> {
    let mut svg = String::new();
    {
        let size = (cell.0 * cols as u32, cell.1 * rows as u32);
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        for (area, panel) in root.split_evenly((rows, cols)).iter().zip(panels) {
            draw_panel(area, panel)?;
        }
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(svg)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_figure_renders_the_same_bytes_twice_and_survives_empty_or_degenerate_data() {
        let panels = vec![
            Panel {
                series: vec![Series::new(
                    "a",
                    COLORS[0],
                    vec![(0.0, 1e-3), (1.0, 1e-9), (2.0, 0.0)],
                )],
                ..Panel::new("log", "iteration", "violation").log_y()
            },
            Panel::new("empty", "x", "y"),
            Panel {
                series: vec![Series::new("", COLORS[1], vec![(1.0, 2.0)]).styled(Style::Points)],
                ..Panel::new("one point", "x", "y")
            },
        ];
        let a = render(&panels, (1, 3), (300, 200)).unwrap();
        let b = render(&panels, (1, 3), (300, 200)).unwrap();
        assert_eq!(a, b);
        assert!(a.starts_with("<svg"));
        assert!(a.contains("\n1e-5\n</text>"), "log labels: {a}");
    }

    #[test]
    fn axis_labels() {
        assert_eq!(Axis::Log10.label(-3.0), "1e-3");
        assert_eq!(Axis::Log2.label(1.0), "2");
        assert_eq!(Axis::Linear.label(0.25), "0.25");
        assert_eq!(Axis::Linear.label(2.0), "2");
        assert_eq!(Axis::Linear.label(12345.0), "1.2e4");
    }
}
