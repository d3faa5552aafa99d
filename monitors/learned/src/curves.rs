//! Training curves as a PNG: loss on the left, accuracy (or MAE) on the right, training and
//! validation per epoch, with the restored epoch marked.

use thiserror::Error;

use crate::train::History;

const WIDTH: u32 = 1200;
const HEIGHT: u32 = 500;

/// A chart that could not be drawn.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[non_exhaustive]
pub enum PlotError {
    /// The history has no epoch.
    #[error("the training history has no epoch to draw")]
    Empty,
    /// Drawing or encoding failed.
    #[error("drawing the training curves failed: {0}")]
    Draw(String),
}

/// The curves of `history` as PNG bytes (1200 × 500).
pub fn training_curves_png(history: &History, title: &str) -> Result<Vec<u8>, PlotError> {
    if history.epochs.is_empty() {
        return Err(PlotError::Empty);
    }
    let mut rgb = vec![255u8; (WIDTH * HEIGHT * 3) as usize];
    draw(history, title, &mut rgb).map_err(PlotError::Draw)?;
    sous_chart::encode_png(&rgb, WIDTH, HEIGHT).map_err(PlotError::Draw)
}

type Series = Vec<(f64, f64)>;

fn draw(history: &History, title: &str, rgb: &mut [u8]) -> Result<(), String> {
    use plotters::prelude::*;
    let family = sous_chart::font_family()?;
    let font = |size: f64| (family, size).into_font();
    let e = |e: DrawingAreaErrorKind<_>| e.to_string();
    let epochs = history.epochs.len() as f64;
    let series = |f: fn(&crate::train::EpochStats) -> Option<f32>| -> Series {
        history
            .epochs
            .iter()
            .filter_map(|s| f(s).map(|v| (s.epoch as f64, f64::from(v))))
            .filter(|(_, v)| v.is_finite())
            .collect()
    };
    // Each legend where its curves are not: loss and MAE fall, accuracy rises.
    let metric_legend = match history.metric {
        crate::train::Metric::Accuracy => SeriesLabelPosition::LowerRight,
        crate::train::Metric::Mae => SeriesLabelPosition::UpperRight,
    };
    let panels: [(&str, Series, Series, SeriesLabelPosition); 2] = [
        (
            "loss",
            series(|s| Some(s.train_loss)),
            series(|s| s.val_loss),
            SeriesLabelPosition::UpperRight,
        ),
        (
            history.metric.label(),
            series(|s| Some(s.train_metric)),
            series(|s| s.val_metric),
            metric_legend,
        ),
    ];
    let root = BitMapBackend::with_buffer(rgb, (WIDTH, HEIGHT)).into_drawing_area();
    root.fill(&WHITE).map_err(e)?;
    let root = root.titled(title, font(22.0)).map_err(e)?;
    let areas = root.split_evenly((1, 2));
    for (area, (name, train, val, legend)) in areas.iter().zip(panels) {
        let (lo, hi) = train
            .iter()
            .chain(&val)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &(_, v)| {
                (lo.min(v), hi.max(v))
            });
        let (lo, hi) = if lo.is_finite() { (lo, hi) } else { (0.0, 1.0) };
        let pad = ((hi - lo) * 0.08).max(1e-6);
        let mut chart = ChartBuilder::on(area)
            .caption(name, font(18.0))
            .margin(14)
            .x_label_area_size(36)
            .y_label_area_size(64)
            .build_cartesian_2d(1f64..epochs.max(2.0), (lo - pad)..(hi + pad))
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc("epoch")
            .x_label_formatter(&|x| format!("{x:.0}"))
            .label_style(font(13.0))
            .axis_desc_style(font(14.0))
            .draw()
            .map_err(e)?;
        let blue = RGBColor(25, 90, 170);
        let orange = RGBColor(230, 120, 30);
        chart
            .draw_series(LineSeries::new(train, blue.stroke_width(2)))
            .map_err(e)?
            .label("training")
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 18, y)], blue.stroke_width(2))
            });
        if !val.is_empty() {
            chart
                .draw_series(LineSeries::new(val, orange.stroke_width(2)))
                .map_err(e)?
                .label("validation")
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], orange.stroke_width(2))
                });
        }
        if let Some(best) = history.best_epoch {
            let b = best as f64;
            chart
                .draw_series(std::iter::once(PathElement::new(
                    vec![(b, lo - pad), (b, hi + pad)],
                    BLACK.mix(0.6).stroke_width(2),
                )))
                .map_err(e)?
                .label(format!("kept: epoch {best}"))
                .legend(|(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], BLACK.mix(0.6).stroke_width(2))
                });
        }
        chart
            .configure_series_labels()
            .position(legend)
            .label_font(font(13.0))
            .background_style(WHITE.mix(0.9))
            .border_style(BLACK)
            .draw()
            .map_err(e)?;
    }
    root.present().map_err(e)?;
    Ok(())
}
