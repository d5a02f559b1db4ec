//! Bar chart of the mean landmark error per method (plotters, drawn into a
//! bitmap, text in egui's bundled Ubuntu Light font).

use anyhow::{Result, anyhow};
use plotters::prelude::*;

/// Draws `bars` (label, value in pixels) on a logarithmic axis as a PNG.
pub fn bar_chart_png(title: &str, bars: &[(String, f64)]) -> Result<Vec<u8>> {
    static FONT: std::sync::Once = std::sync::Once::new();
    FONT.call_once(|| {
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            epaint_default_fonts::UBUNTU_LIGHT,
        );
    });
    let (w, h) = (960u32, 540u32);
    let mut buffer = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buffer, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| anyhow!("chart: {e}"))?;
        let lo = bars
            .iter()
            .map(|b| b.1)
            .filter(|v| *v > 0.0)
            .fold(f64::INFINITY, f64::min)
            .min(1e-3)
            / 2.0;
        let hi = bars.iter().map(|b| b.1).fold(0.0f64, f64::max).max(1.0) * 2.0;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 26))
            .margin(16)
            .x_label_area_size(60)
            .y_label_area_size(80)
            .build_cartesian_2d(
                (0..bars.len().saturating_sub(1)).into_segmented(),
                (lo..hi).log_scale(),
            )
            .map_err(|e| anyhow!("chart: {e}"))?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(bars.len())
            .x_label_formatter(&|v| match v {
                SegmentValue::CenterOf(i) => bars.get(*i).map(|b| b.0.clone()).unwrap_or_default(),
                _ => String::new(),
            })
            .y_desc("mean landmark RMS (px, log scale)")
            .label_style(("sans-serif", 16))
            .draw()
            .map_err(|e| anyhow!("chart: {e}"))?;
        let colour = |label: &str| {
            if label == "Ours" {
                RGBColor(200, 40, 50)
            } else {
                RGBColor(70, 110, 170)
            }
        };
        chart
            .draw_series(bars.iter().enumerate().map(|(i, (label, v))| {
                let top = v.max(lo);
                let mut bar = Rectangle::new(
                    [
                        (SegmentValue::Exact(i), lo),
                        (SegmentValue::Exact(i + 1), top),
                    ],
                    colour(label).filled(),
                );
                bar.set_margin(0, 0, 14, 14);
                bar
            }))
            .map_err(|e| anyhow!("chart: {e}"))?;
        root.present().map_err(|e| anyhow!("chart: {e}"))?;
    }
    let img = image::RgbImage::from_raw(w, h, buffer).ok_or_else(|| anyhow!("chart buffer"))?;
    let mut png = Vec::new();
    image::DynamicImage::ImageRgb8(img)
        .write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)?;
    Ok(png)
}
