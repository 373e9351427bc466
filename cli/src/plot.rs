//! Small SVG plots, written by hand (a bar chart per pose and a histogram
//! need no plotting library): residuals before and after calibration.

use std::fmt::Write;

/// A bar chart of two series over the same poses (e.g. before and after).
pub fn bars(title: &str, unit: &str, before: &[f64], after: &[f64]) -> String {
    let (w, h, pad) = (900.0, 360.0, 50.0);
    let n = before.len().max(after.len()).max(1);
    let top = before
        .iter()
        .chain(after)
        .cloned()
        .fold(0.0, f64::max)
        .max(f64::MIN_POSITIVE);
    let bw = (w - 2.0 * pad) / n as f64;
    let y = |v: f64| h - pad - (v / top) * (h - 2.0 * pad);
    let mut s = header(w, h, title);
    for (series, colour, off) in [(before, "#d95f02", 0.0), (after, "#1b9e77", 0.5)] {
        for (k, v) in series.iter().enumerate() {
            let x = pad + k as f64 * bw + off * bw;
            let _ = writeln!(
                s,
                r#"<rect x="{x:.2}" y="{:.2}" width="{:.2}" height="{:.2}" fill="{colour}"/>"#,
                y(*v),
                (bw * 0.5).max(0.5),
                (h - pad - y(*v)).max(0.0)
            );
        }
    }
    axes(&mut s, w, h, pad, top, "pose", &format!("error ({unit})"));
    legend(&mut s, w, pad);
    s.push_str("</svg>\n");
    s
}

/// Histograms of two series on shared bins.
pub fn histogram(title: &str, unit: &str, before: &[f64], after: &[f64]) -> String {
    let (w, h, pad) = (900.0, 360.0, 50.0);
    let bins = 30;
    let top = before
        .iter()
        .chain(after)
        .cloned()
        .fold(0.0, f64::max)
        .max(f64::MIN_POSITIVE);
    let count = |v: &[f64]| {
        let mut c = vec![0usize; bins];
        for x in v {
            c[(((x / top) * bins as f64) as usize).min(bins - 1)] += 1;
        }
        c
    };
    let (cb, ca) = (count(before), count(after));
    let cmax = cb.iter().chain(&ca).cloned().max().unwrap_or(1).max(1) as f64;
    let bw = (w - 2.0 * pad) / bins as f64;
    let mut s = header(w, h, title);
    for (c, colour, off) in [(&cb, "#d95f02", 0.0), (&ca, "#1b9e77", 0.5)] {
        for (k, v) in c.iter().enumerate() {
            let hh = (*v as f64 / cmax) * (h - 2.0 * pad);
            let _ = writeln!(
                s,
                r#"<rect x="{:.2}" y="{:.2}" width="{:.2}" height="{hh:.2}" fill="{colour}"/>"#,
                pad + k as f64 * bw + off * bw,
                h - pad - hh,
                bw * 0.5
            );
        }
    }
    axes(
        &mut s,
        w,
        h,
        pad,
        cmax,
        &format!("error ({unit}), 0 to {top:.4}"),
        "count",
    );
    legend(&mut s, w, pad);
    s.push_str("</svg>\n");
    s
}

fn header(w: f64, h: f64, title: &str) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="sans-serif" font-size="12">"#
    );
    let _ = writeln!(s, r#"<rect width="{w}" height="{h}" fill="white"/>"#);
    let _ = writeln!(
        s,
        r#"<text x="{}" y="20" text-anchor="middle" font-size="14">{}</text>"#,
        w / 2.0,
        escape(title)
    );
    s
}

fn axes(s: &mut String, w: f64, h: f64, pad: f64, top: f64, xlabel: &str, ylabel: &str) {
    let _ = writeln!(
        s,
        r#"<line x1="{pad}" y1="{}" x2="{}" y2="{}" stroke="black"/>"#,
        h - pad,
        w - pad,
        h - pad
    );
    let _ = writeln!(
        s,
        r#"<line x1="{pad}" y1="{pad}" x2="{pad}" y2="{}" stroke="black"/>"#,
        h - pad
    );
    for i in 0..=4 {
        let v = top * i as f64 / 4.0;
        let y = h - pad - (i as f64 / 4.0) * (h - 2.0 * pad);
        let _ = writeln!(
            s,
            r#"<text x="{}" y="{y:.1}" text-anchor="end">{v:.3}</text>"#,
            pad - 4.0
        );
    }
    let _ = writeln!(
        s,
        r#"<text x="{}" y="{}" text-anchor="middle">{}</text>"#,
        w / 2.0,
        h - 12.0,
        escape(xlabel)
    );
    let _ = writeln!(
        s,
        r#"<text x="{}" y="{}" text-anchor="start">{}</text>"#,
        pad - 40.0,
        pad - 12.0,
        escape(ylabel)
    );
}

fn legend(s: &mut String, w: f64, pad: f64) {
    let x = w - pad - 160.0;
    let _ = writeln!(
        s,
        r##"<rect x="{x}" y="30" width="12" height="12" fill="#d95f02"/><text x="{}" y="41">before</text>"##,
        x + 16.0
    );
    let _ = writeln!(
        s,
        r##"<rect x="{}" y="30" width="12" height="12" fill="#1b9e77"/><text x="{}" y="41">after</text>"##,
        x + 80.0,
        x + 96.0
    );
}

fn escape(t: &str) -> String {
    t.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

#[cfg(test)]
mod tests {
    #[test]
    fn plots_are_svg_with_one_bar_per_value() {
        let s = super::bars("t <1>", "mm", &[1.0, 2.0, 3.0], &[0.1, 0.2, 0.3]);
        assert!(s.starts_with("<svg") && s.trim_end().ends_with("</svg>"));
        assert_eq!(s.matches("<rect x=").count(), 6 + 2);
        assert!(s.contains("t &lt;1&gt;"));
        let h = super::histogram("h", "mm", &[1.0, 2.0], &[0.5]);
        assert!(h.contains("error (mm), 0 to 2.0000") && h.contains(">count<"));
    }
}
