//! SVG plots of the errors before and after a calibration, drawn with
//! plotters' SVG backend: one bar pair per pose, and histograms on shared
//! bins. Values come in the unit people read them in (mm, mrad).

use plotters::coord::Shift;
use plotters::coord::ranged1d::AsRangedCoord;
use plotters::prelude::*;

/// Colours of the two series: before (nominal, registered) and after.
const BEFORE: RGBColor = RGBColor(217, 95, 2);
const AFTER: RGBColor = RGBColor(27, 158, 119);
const SIZE: (u32, u32) = (960, 420);
/// A before/after plot: two panels.
const PAIR_SIZE: (u32, u32) = (960, 760);
const FONT: &str = "sans-serif";

/// A drawing error as text (the SVG backend writes into a string, so only a
/// plot that cannot be laid out fails).
fn failed(e: impl std::fmt::Display) -> String {
    format!("cannot draw the plot: {e}")
}

/// The top of a value axis: a little above the largest value, so that the
/// legend and the tallest bar do not meet.
fn top_of(values: &[&[f64]]) -> f64 {
    let max = values.iter().flat_map(|v| v.iter()).cloned().fold(0.0, f64::max);
    if max > 0.0 { max * 1.2 } else { 1.0 }
}

/// Draws the legend of the two series.
fn legend<'a, DB: DrawingBackend + 'a, CT: CoordTranslate>(
    chart: &mut ChartContext<'a, DB, CT>,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK)
        .label_font((FONT, 15))
        .draw()
}

fn root(s: &mut String) -> DrawingArea<SVGBackend<'_>, Shift> {
    SVGBackend::with_string(s, SIZE).into_drawing_area()
}

/// A chart on the SVG backend over the ranges `X` and `Y`.
type Chart<'a, 'b, X, Y> = ChartContext<
    'a,
    SVGBackend<'b>,
    Cartesian2d<<X as AsRangedCoord>::CoordDescType, <Y as AsRangedCoord>::CoordDescType>,
>;

/// A white area with the title and axis room, over `x` and `y`.
fn chart<'a, 'b, X: AsRangedCoord, Y: AsRangedCoord>(
    area: &'a DrawingArea<SVGBackend<'b>, Shift>,
    title: &str,
    x: X,
    y: Y,
) -> Result<Chart<'a, 'b, X, Y>, String> {
    area.fill(&WHITE).map_err(failed)?;
    ChartBuilder::on(area)
        .caption(title, (FONT, 20))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d(x, y)
        .map_err(failed)
}

/// A series of a bar chart or histogram: values, colour, where its bars
/// sit in a slot (fraction of the slot), label.
type Series<'v> = (&'v [f64], RGBColor, f64, &'v str);

/// The label of the calibrated series.
const AFTER_LABEL: &str = "after (calibrated)";

/// A before/after plot: the two series on one scale above, the calibrated
/// one alone on its own scale below (beside millimetres of nominal error,
/// hundredths of a millimetre would not show).
fn two_panels(
    title: &str,
    panel: impl Fn(&DrawingArea<SVGBackend<'_>, Shift>, &str, &[Series]) -> Result<(), String>,
    before: Series,
    after: Series,
) -> Result<String, String> {
    let mut s = String::new();
    {
        let area = SVGBackend::with_string(&mut s, PAIR_SIZE).into_drawing_area();
        let (top, bottom) = area.split_vertically(PAIR_SIZE.1 * 11 / 20);
        panel(&top, title, &[before, after])?;
        let alone = (after.0, after.1, -0.2, after.3);
        panel(&bottom, "Calibrated alone, on its own scale", &[alone])?;
        area.present().map_err(failed)?;
    }
    Ok(s)
}

/// A bar chart of two series over the same items (1-based on the x axis),
/// the items named `x` (pose, image, group), the first series labelled
/// `before_label`; below, the calibrated series on its own scale.
pub fn bars_over(
    title: &str,
    x: &str,
    before_label: &str,
    unit: &str,
    before: &[f64],
    after: &[f64],
) -> Result<String, String> {
    let n = before.len().max(after.len()).max(1);
    let panel = |area: &DrawingArea<SVGBackend<'_>, Shift>, title: &str, series: &[Series]| {
        let top = top_of(&series.iter().map(|s| s.0).collect::<Vec<_>>());
        let mut chart = chart(area, title, 0.5f64..n as f64 + 0.5, 0f64..top)?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_desc(x)
            .y_desc(format!("error ({unit})"))
            .x_labels(n.min(12))
            .x_label_formatter(&|v| format!("{v:.0}"))
            .label_style((FONT, 14))
            .axis_desc_style((FONT, 15))
            .draw()
            .map_err(failed)?;
        for &(values, colour, offset, label) in series {
            chart
                .draw_series(values.iter().enumerate().map(|(i, &v)| {
                    let x = i as f64 + 1.0 + offset;
                    Rectangle::new([(x, 0.0), (x + 0.4, v)], colour.filled())
                }))
                .map_err(failed)?
                .label(label)
                .legend(move |(x, y)| Rectangle::new([(x, y - 6), (x + 12, y + 6)], colour.filled()));
        }
        legend(&mut chart).map_err(failed)
    };
    two_panels(
        title,
        panel,
        (before, BEFORE, -0.4, before_label),
        (after, AFTER, 0.0, AFTER_LABEL),
    )
}

/// Histograms of two series on 30 shared bins, counts on the y axis, the
/// first series labelled `before_label`; below, the calibrated series on
/// bins of its own.
pub fn histogram_of(
    title: &str,
    before_label: &str,
    unit: &str,
    before: &[f64],
    after: &[f64],
) -> Result<String, String> {
    const BINS: usize = 30;
    let panel = |area: &DrawingArea<SVGBackend<'_>, Shift>, title: &str, series: &[Series]| {
        let max = series.iter().flat_map(|s| s.0.iter()).cloned().fold(0.0, f64::max);
        let width = if max > 0.0 {
            max / BINS as f64
        } else {
            1.0 / BINS as f64
        };
        let count = |v: &[f64]| {
            let mut c = [0u32; BINS];
            for x in v {
                c[((x / width) as usize).min(BINS - 1)] += 1;
            }
            c
        };
        let counts: Vec<[u32; BINS]> = series.iter().map(|s| count(s.0)).collect();
        let cmax = counts.iter().flatten().cloned().max().unwrap_or(0).max(1);
        // Integer counts on an integer axis, with room above the tallest bin.
        let ytop = cmax + cmax.div_ceil(5).max(1);
        let mut chart = chart(area, title, 0f64..width * BINS as f64, 0u32..ytop)?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_desc(format!("error ({unit})"))
            .y_desc("count")
            .x_labels(10)
            .y_labels(ytop.min(10) as usize)
            .label_style((FONT, 14))
            .axis_desc_style((FONT, 15))
            .draw()
            .map_err(failed)?;
        // Two series share each bin, side by side; one fills it.
        let share = 1.0 / series.len() as f64;
        for (k, (c, &(_, colour, _, label))) in counts.iter().zip(series).enumerate() {
            chart
                .draw_series(c.iter().enumerate().filter(|(_, c)| **c > 0).map(|(b, &c)| {
                    let x = (b as f64 + k as f64 * share) * width;
                    Rectangle::new([(x, 0), (x + share * width, c)], colour.filled())
                }))
                .map_err(failed)?
                .label(label)
                .legend(move |(x, y)| Rectangle::new([(x, y - 6), (x + 12, y + 6)], colour.filled()));
        }
        legend(&mut chart).map_err(failed)
    };
    two_panels(
        title,
        panel,
        (before, BEFORE, 0.0, before_label),
        (after, AFTER, 0.5, AFTER_LABEL),
    )
}

/// Two curves over the number of poses, `(n, value)`, on a logarithmic
/// value axis (an uncertainty falling like 1/sqrt(n) over a decade or two):
/// where more poses stop paying.
pub fn curves(
    title: &str,
    unit: &str,
    first: (&str, &[(f64, f64)]),
    second: (&str, &[(f64, f64)]),
) -> Result<String, String> {
    let pts = || first.1.iter().chain(second.1).filter(|p| p.1.is_finite() && p.1 > 0.0);
    let (xmax, ymin, ymax) = pts().fold((1.0f64, f64::INFINITY, 0.0f64), |a, p| {
        (a.0.max(p.0), a.1.min(p.1), a.2.max(p.1))
    });
    if ymax <= 0.0 {
        return Err("cannot draw the plot: no finite values".into());
    }
    let mut s = String::new();
    {
        let area = root(&mut s);
        // The value axis in log10, labelled in values: plotters' own log
        // axis leaves the lowest decade without labels.
        let (lo, hi) = ((ymin * 0.8).log10(), (ymax * 1.25).log10());
        let mut chart = chart(&area, title, 0f64..xmax * 1.02, lo..hi)?;
        chart
            .configure_mesh()
            .x_desc("poses")
            .y_desc(format!("predicted uncertainty ({unit})"))
            .x_labels(12)
            .x_label_formatter(&|v| format!("{v:.0}"))
            .y_labels(12)
            .y_label_formatter(&|v| {
                let x = 10f64.powf(*v);
                // Three significant digits, whatever the decade.
                let decimals = (2.0 - x.log10().floor()).clamp(0.0, 9.0) as usize;
                format!("{x:.decimals$}")
            })
            .label_style((FONT, 14))
            .axis_desc_style((FONT, 15))
            .draw()
            .map_err(failed)?;
        for ((label, series), colour) in [(first, AFTER), (second, BEFORE)] {
            chart
                .draw_series(LineSeries::new(
                    series
                        .iter()
                        .filter(|p| p.1.is_finite() && p.1 > 0.0)
                        .map(|p| (p.0, p.1.log10())),
                    colour.stroke_width(2),
                ))
                .map_err(failed)?
                .label(label)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 14, y)], colour.stroke_width(2)));
        }
        legend(&mut chart).map_err(failed)?;
        area.present().map_err(failed)?;
    }
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The plot rendered to pixels as a person sees it: (width, height, the
    /// share of pixels that are not white).
    fn render(svg: &str, png: &std::path::Path) -> (u32, u32, f64) {
        let mut opt = resvg::usvg::Options::default();
        opt.fontdb_mut().load_system_fonts();
        opt.fontdb_mut().set_sans_serif_family("DejaVu Sans");
        let tree = resvg::usvg::Tree::from_str(svg, &opt).expect("the plot is valid SVG");
        let size = tree.size().to_int_size();
        let mut pixmap = resvg::tiny_skia::Pixmap::new(size.width(), size.height()).expect("a canvas");
        resvg::render(&tree, resvg::tiny_skia::Transform::default(), &mut pixmap.as_mut());
        pixmap.save_png(png).expect("writes the PNG");
        let inked = pixmap
            .pixels()
            .iter()
            .filter(|p| p.red() < 250 || p.green() < 250 || p.blue() < 250)
            .count();
        (size.width(), size.height(), inked as f64 / pixmap.pixels().len() as f64)
    }

    /// Texts of an SVG's `<text>` elements.
    fn texts(svg: &str) -> Vec<String> {
        svg.split("<text")
            .skip(1)
            .filter_map(|t| {
                t.split_once('>')
                    .and_then(|(_, r)| r.split_once("</text>"))
                    .map(|(v, _)| v.trim().to_string())
            })
            .collect()
    }

    #[test]
    fn plots_render_with_ticks_on_both_axes_and_integer_counts() {
        let before: Vec<f64> = (0..146).map(|i| 1.5 + ((i * 37) % 100) as f64 * 0.02).collect();
        let after: Vec<f64> = (0..146).map(|i| 0.2 + ((i * 53) % 100) as f64 * 0.002).collect();
        let dir = std::env::temp_dir().join(format!("etalon-plots-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for (name, svg) in [
            (
                "bars",
                bars_over(
                    "Position error per pose",
                    "pose",
                    "before (nominal)",
                    "mm",
                    &before,
                    &after,
                )
                .unwrap(),
            ),
            (
                "histogram",
                histogram_of("Position error histogram", "before (nominal)", "mm", &before, &after).unwrap(),
            ),
        ] {
            let (w, h, inked) = render(&svg, &dir.join(format!("{name}.png")));
            assert_eq!((w, h), PAIR_SIZE, "{name}");
            // Bars, axes and text cover part of the canvas, not nothing and
            // not all of it.
            assert!((0.02..0.6).contains(&inked), "{name}: {inked} of the pixels inked");
            let t = texts(&svg);
            assert!(t.iter().any(|s| s.contains("error (mm)")), "{name}: {t:?}");
            assert!(t.iter().any(|s| s.starts_with("before")) && t.iter().any(|s| s.starts_with("after")));
            // Ticks on both axes: many numeric labels.
            let numbers: Vec<&String> = t.iter().filter(|s| s.parse::<f64>().is_ok()).collect();
            assert!(numbers.len() >= 8, "{name}: {numbers:?}");
            if name == "histogram" {
                // The count axis says integers, and reaches the tallest bin.
                assert!(t.iter().any(|s| s == "count"));
                let counts: Vec<u32> = t.iter().filter_map(|s| s.parse::<u32>().ok()).collect();
                assert!(counts.len() >= 4, "{t:?}");
                assert!(!t.iter().any(|s| s.ends_with(".500") || s.ends_with(".000")), "{t:?}");
            }
        }
        std::fs::remove_dir_all(&dir).ok();
    }

    /// Beside errors of millimetres, the calibrated ones of hundredths get a
    /// panel of their own: its axis reaches their largest value, not the
    /// nominal's.
    #[test]
    fn the_calibrated_errors_are_drawn_on_their_own_scale_too() {
        let before: Vec<f64> = (0..40).map(|i| 5.0 + (i % 9) as f64).collect();
        let after: Vec<f64> = (0..40).map(|i| 0.02 + (i % 4) as f64 * 0.01).collect();
        for svg in [
            bars_over("Position error per pose", "pose", "before", "mm", &before, &after).unwrap(),
            histogram_of("Position error histogram", "before", "mm", &before, &after).unwrap(),
        ] {
            let t = texts(&svg);
            let own = t
                .iter()
                .position(|s| s == "Calibrated alone, on its own scale")
                .expect("the second panel");
            // The second panel's tick labels: hundredths, below 0.06 (bars);
            // the first reaches past 10.
            let ticks = |labels: &[String]| -> Vec<f64> { labels.iter().filter_map(|s| s.parse().ok()).collect() };
            let (above, below) = (ticks(&t[..own]), ticks(&t[own..]));
            assert!(above.iter().cloned().fold(0.0, f64::max) >= 10.0, "{above:?}");
            if svg.contains("per pose") {
                let top = below.iter().cloned().filter(|v| v.fract() != 0.0).fold(0.0, f64::max);
                assert!(top > 0.04 && top < 0.07, "{below:?}");
            } else {
                let top = below.iter().cloned().filter(|v| v.fract() != 0.0).fold(0.0, f64::max);
                assert!(top > 0.03 && top < 0.06, "{below:?}");
            }
        }
    }

    /// The plan's curve: poses on the x axis, a logarithmic value axis
    /// with ticks, both series in the legend.
    #[test]
    fn the_plan_curve_renders_with_both_series() {
        let planned: Vec<(f64, f64)> = (10..=40).map(|n| (n as f64, 0.2 / (n as f64 - 8.0).sqrt())).collect();
        let random: Vec<(f64, f64)> = (10..=120).map(|n| (n as f64, 0.5 / (n as f64 - 9.5).sqrt())).collect();
        let svg = curves("Predicted accuracy", "mm", ("planned", &planned), ("random", &random)).unwrap();
        let dir = std::env::temp_dir().join(format!("etalon-curve-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let (w, h, inked) = render(&svg, &dir.join("curve.png"));
        assert_eq!((w, h), SIZE);
        assert!((0.01..0.6).contains(&inked), "{inked} of the pixels inked");
        let t = texts(&svg);
        for needle in ["poses", "predicted uncertainty (mm)", "planned", "random"] {
            assert!(t.iter().any(|s| s == needle), "{needle}: {t:?}");
        }
        let numbers = t.iter().filter(|s| s.parse::<f64>().is_ok()).count();
        assert!(numbers >= 8, "{t:?}");
        assert!(curves("x", "mm", ("a", &[]), ("b", &[(1.0, f64::NAN)])).is_err());
        std::fs::remove_dir_all(&dir).ok();
    }

    /// The vision plots: images on the x axis, pixels, the start as the
    /// first series.
    #[test]
    fn vision_plots_name_images_pixels_and_the_start() {
        let before: Vec<f64> = (0..25).map(|i| 3.0 + (i % 7) as f64 * 0.3).collect();
        let after: Vec<f64> = (0..25).map(|i| 0.2 + (i % 5) as f64 * 0.01).collect();
        let dir = std::env::temp_dir().join(format!("etalon-vision-plots-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let svg = bars_over(
            "Reprojection error per image",
            "image",
            "before (start)",
            "px",
            &before,
            &after,
        )
        .unwrap();
        let (w, h, inked) = render(&svg, &dir.join("per_image.png"));
        assert_eq!((w, h), PAIR_SIZE);
        assert!((0.02..0.6).contains(&inked), "{inked} of the pixels inked");
        let t = texts(&svg);
        for needle in ["image", "error (px)", "before (start)"] {
            assert!(t.iter().any(|s| s == needle), "{needle}: {t:?}");
        }
        std::fs::remove_dir_all(&dir).ok();
    }
}
