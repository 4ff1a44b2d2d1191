//! Statistics of a grid's values: average, minimum, median, maximum, uniformity and the share
//! of the area at or above thresholds (every cell of a grid has the same area, so shares of
//! points are shares of area), and museum limit checks.

use crate::radiosity::sensors::Sensor;

/// Statistics of one set of values, in the values' unit.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Stats {
    /// The unit of the values.
    pub unit: String,
    /// Points counted.
    pub points: usize,
    /// Mean value.
    pub average: f64,
    /// Least value.
    pub minimum: f64,
    /// Median value.
    pub median: f64,
    /// Largest value.
    pub maximum: f64,
    /// Uniformity U0 = minimum / average (EN 12464-1, EN 17037).
    pub uniformity_min_over_average: f64,
    /// Diversity maximum / minimum (infinite when the minimum is 0).
    pub diversity_max_over_min: Option<f64>,
    /// Share of the grid's area at or above each threshold, in [0, 1].
    pub share_at_or_above: Vec<Share>,
}

/// The share of points at or above a threshold.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Share {
    /// The threshold.
    pub threshold: f64,
    /// The share of points at or above it.
    pub share: f64,
}

/// Statistics of `values` (none may be NaN), with shares above `thresholds`.
pub fn stats(values: &[f64], unit: &'static str, thresholds: &[f64]) -> Stats {
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let n = sorted.len();
    let average = if n > 0 {
        sorted.iter().sum::<f64>() / n as f64
    } else {
        0.0
    };
    let median = match n {
        0 => 0.0,
        _ if n % 2 == 1 => sorted[n / 2],
        _ => 0.5 * (sorted[n / 2 - 1] + sorted[n / 2]),
    };
    let (minimum, maximum) = (
        sorted.first().copied().unwrap_or(0.0),
        sorted.last().copied().unwrap_or(0.0),
    );
    Stats {
        unit: unit.into(),
        points: n,
        average,
        minimum,
        median,
        maximum,
        uniformity_min_over_average: if average > 0.0 {
            minimum / average
        } else {
            0.0
        },
        diversity_max_over_min: (minimum > 0.0).then(|| maximum / minimum),
        share_at_or_above: thresholds
            .iter()
            .map(|&t| Share {
                threshold: t,
                share: if n > 0 {
                    values.iter().filter(|&&v| v >= t).count() as f64 / n as f64
                } else {
                    0.0
                },
            })
            .collect(),
    }
}

/// One sensor above a conservation limit.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Exceedance {
    /// The grid the point is on.
    pub grid: String,
    /// Where it is, metres.
    pub position_m: [f64; 3],
    /// Its illuminance, lux.
    pub illuminance_lux: f64,
    /// The limit, lux.
    pub limit_lux: f64,
    /// `illuminance - limit`, lux.
    pub excess_lux: f64,
    /// `illuminance / limit`.
    pub ratio: f64,
}

/// The sensors of a grid above `limit_lux`, worst first.
pub fn exceedances(grid: &str, sensors: &[Sensor], lux: &[f64], limit_lux: f64) -> Vec<Exceedance> {
    let mut out: Vec<Exceedance> = sensors
        .iter()
        .zip(lux)
        .filter(|(_, &e)| e > limit_lux)
        .map(|(s, &e)| Exceedance {
            grid: grid.into(),
            position_m: s.position.to_array(),
            illuminance_lux: e,
            limit_lux,
            excess_lux: e - limit_lux,
            ratio: e / limit_lux,
        })
        .collect();
    out.sort_by(|a, b| b.ratio.total_cmp(&a.ratio));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn statistics() {
        let s = stats(&[1.0, 2.0, 3.0, 4.0], "%", &[2.0, 5.0]);
        assert_eq!(s.average, 2.5);
        assert_eq!(s.median, 2.5);
        assert_eq!(s.uniformity_min_over_average, 0.4);
        assert_eq!(s.diversity_max_over_min, Some(4.0));
        assert_eq!(s.share_at_or_above[0].share, 0.75);
        assert_eq!(s.share_at_or_above[1].share, 0.0);
        let s = stats(&[0.0, 3.0, 6.0], "lx", &[]);
        assert_eq!(s.median, 3.0);
        assert_eq!(s.diversity_max_over_min, None);
    }
}

/// One target of a grid against what it reached.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct TargetCheck {
    /// What is checked, with its standard.
    pub target: String,
    /// The value the standard requires.
    pub required: f64,
    /// The value reached.
    pub achieved: f64,
    /// Their unit.
    pub unit: String,
    /// Whether the target is met.
    pub passes: bool,
}

/// `targets` against a grid's readings (`lux`, and its daylight factors `df` where the case has
/// them): EN 12464-1's maintained illuminance (the average) and uniformity U0; EN 17037's target
/// daylight factor over half the grid and its minimum over 95% (the share of points at or
/// above it, the points standing for equal cells). A daylight target without daylight factors
/// (a sunny or electric case) is not checked.
pub fn check_targets(
    targets: &super::file::Targets,
    lux: &[f64],
    df: Option<&[f64]>,
) -> Vec<TargetCheck> {
    let mut out = Vec::new();
    let n = lux.len().max(1) as f64;
    let average = lux.iter().sum::<f64>() / n;
    let minimum = lux.iter().cloned().fold(f64::INFINITY, f64::min);
    if let Some(e) = targets.maintained_lux {
        out.push(TargetCheck {
            target: "maintained illuminance, average (EN 12464-1)".into(),
            required: e,
            achieved: average,
            unit: "lx".into(),
            passes: average >= e,
        });
    }
    if let Some(u) = targets.uniformity {
        let u0 = if average > 0.0 {
            minimum / average
        } else {
            0.0
        };
        out.push(TargetCheck {
            target: "uniformity U0 = min / average (EN 12464-1)".into(),
            required: u,
            achieved: u0,
            unit: "".into(),
            passes: u0 >= u,
        });
    }
    if let Some(df) = df {
        let share = |t: f64| df.iter().filter(|&&v| v >= t).count() as f64 / df.len().max(1) as f64;
        for (t, over, name) in [
            (
                targets.daylight_factor_percent,
                0.5,
                "share of the grid at or above D_T (EN 17037, 50%)",
            ),
            (
                targets.minimum_daylight_factor_percent,
                0.95,
                "share of the grid at or above D_TM (EN 17037, 95%)",
            ),
        ] {
            if let Some(t) = t {
                let s = share(t);
                out.push(TargetCheck {
                    target: name.into(),
                    required: over,
                    achieved: s,
                    unit: "share".into(),
                    passes: s >= over,
                });
            }
        }
    }
    out
}
