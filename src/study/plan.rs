//! Plan and elevation views of a grid in false colour: one square per cell, its value written
//! in it where it fits, a legend with the unit, and a title line.

use super::grid::{Grid, GridKind};
use crate::io::image::{false_color, palette, Pixels, Scale};

/// Picture of `values` (one per sensor of `grid`) on `scale`, titled `title`, with a line of
/// statistics under the title. Row 0 of the grid is at the bottom (its `v` points up the
/// picture). Plans get a north arrow: true north is `north_deg` clockwise from up (model -Z).
// Long: one picture drawn in order: cells, legend, north arrow, title, statistics.
pub fn picture(
    grid: &Grid,
    values: &[f64],
    scale: &Scale,
    unit: &str,
    title: &str,
    north_deg: f64,
) -> Pixels {
    let longest = grid.columns.max(grid.rows).max(1) as u32;
    let cell = (720 / longest).clamp(6, 64);
    let header = 30u32;
    let orientation = match grid.kind {
        GridKind::Horizontal => "plan, model -Z up",
        GridKind::Vertical => "elevation seen from the room",
    };
    let title = format!("{title}, {orientation}");
    let n = values.len().max(1) as f64;
    let mean = values.iter().sum::<f64>() / n;
    let min = values.iter().cloned().fold(f64::INFINITY, f64::min);
    let max = values.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let stats = format!(
        "average {} min {} max {} min/average {:.2}",
        short(mean),
        short(min),
        short(max),
        if mean > 0.0 { min / mean } else { 0.0 }
    );
    // Room for the north arrow at the header's right end.
    let text_width = 6 * title.len().max(stats.len()) as u32 + 36;
    let (w, body) = (grid.columns as u32 * cell, grid.rows as u32 * cell);
    let h = (header + body).max(140);
    // The legend sits right of `w`, its unit at the top: the text must fit left of it.
    let w = w.max(240).max(text_width);
    let top_of = |j: usize| header + (grid.rows - 1 - j) as u32 * cell;
    let mut field = vec![f64::NAN; (w * h) as usize];
    for (k, &(i, j)) in grid.cells.iter().enumerate() {
        for y in 0..cell {
            for x in 0..cell {
                let (px, py) = (i as u32 * cell + x, top_of(j) + y);
                field[(py * w + px) as usize] = values[k];
            }
        }
    }
    let mut img = false_color(w, h, &field, scale, unit);
    // No sensor there (outside the floor, a window in the wall): dark grey; the header black.
    for y in 0..h {
        for x in 0..w {
            if field[(y * w + x) as usize].is_nan() {
                img.set(x, y, if y < header { [0, 0, 0] } else { [48, 48, 48] });
            }
        }
    }
    if cell > 1 {
        for (k, &(i, j)) in grid.cells.iter().enumerate() {
            // Cell borders, so single cells read as squares.
            let (x0, y0) = (i as u32 * cell, top_of(j));
            for t in 0..cell {
                img.set(x0 + t, y0, [0, 0, 0]);
                img.set(x0, y0 + t, [0, 0, 0]);
            }
            let label = short(values[k]);
            let width = 6 * label.len() as u32;
            if cell >= width + 4 && cell >= 12 {
                let c = palette(scale.position(values[k]));
                let dark =
                    0.2126 * c[0] as f64 + 0.7152 * c[1] as f64 + 0.0722 * c[2] as f64 > 110.0;
                let ink = if dark { [0, 0, 0] } else { [255, 255, 255] };
                img.text(x0 + (cell - width) / 2 + 1, y0 + cell / 2 - 3, &label, ink);
            }
        }
    }
    if grid.kind == GridKind::Horizontal {
        north_arrow(&mut img, w.saturating_sub(15), 15, north_deg);
    }
    img.text(3, 4, &title, [255, 255, 255]);
    img.text(3, 16, &stats, [200, 200, 200]);
    img
}

/// An arrow through `(cx, cy)` toward true north, `north_deg` clockwise from up, with an N at
/// its tail, in white on a black disk.
fn north_arrow(img: &mut Pixels, cx: u32, cy: u32, north_deg: f64) {
    let (cx, cy) = (cx as f64, cy as f64);
    for y in -14i32..=14 {
        for x in -14i32..=14 {
            if x * x + y * y <= 14 * 14 {
                img.set((cx + x as f64) as u32, (cy + y as f64) as u32, [0, 0, 0]);
            }
        }
    }
    let a = north_deg.to_radians();
    let (dx, dy) = (a.sin(), -a.cos());
    for k in 0..=80 {
        let t = k as f64 / 80.0 * 10.0 - 4.0;
        img.set(
            (cx + dx * t).round() as u32,
            (cy + dy * t).round() as u32,
            [255, 255, 255],
        );
        // The head: two short strokes back from the tip.
        if k > 56 {
            let back = 6.0 - t;
            for side in [-1.0, 1.0] {
                let (px, py) = (-dy * side, dx * side);
                img.set(
                    (cx + dx * (6.0 - back * 2.0) + px * back).round() as u32,
                    (cy + dy * (6.0 - back * 2.0) + py * back).round() as u32,
                    [255, 255, 255],
                );
            }
        }
    }
    img.text(
        (cx - dx * 8.0 - 2.0).round().max(0.0) as u32,
        (cy - dy * 8.0 - 3.0).round().max(0.0) as u32,
        "N",
        [255, 255, 255],
    );
}

/// A value in at most 4 characters.
fn short(v: f64) -> String {
    if v >= 9999.5 {
        format!("{:.0}k", v / 1000.0)
    } else if v >= 99.95 {
        format!("{v:.0}")
    } else if v >= 9.995 {
        format!("{v:.1}")
    } else {
        format!("{v:.2}")
    }
}

/// A scale from 0 to a round number above the largest value.
pub fn auto_scale(values: &[f64]) -> Scale {
    let max = values.iter().cloned().fold(0.0, f64::max);
    let max = if max > 0.0 {
        let step = 10f64.powf(max.log10().floor());
        (max / step).ceil() * step
    } else {
        1.0
    };
    Scale {
        min: 0.0,
        max,
        log: false,
    }
}
