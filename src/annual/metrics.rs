//! Annual metrics of hourly illuminance: daylight autonomy, spatial daylight autonomy and annual
//! sunlight exposure (IES LM-83-12), useful daylight illuminance (Mardaljevic et al. 2012) and
//! exposure in lux hours for museum limits.

use super::HourState;

/// Which hours count as occupied: those whose middle falls in `[from, to)` local clock time
/// (IES LM-83: 8 to 18; standard time unless daylight saving is set), every day of the file.
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct Thresholds {
    /// Occupied from this local clock time, hours.
    pub occupied_from_hours: f64,
    /// Occupied until this local clock time, hours.
    pub occupied_to_hours: f64,
    /// Daylight autonomy threshold (LM-83: 300 lux) and the share of occupied hours a point
    /// must reach it for spatial daylight autonomy (0.5).
    pub da_lux: f64,
    /// The share of occupied hours a point must reach `da_lux` for sDA.
    pub sda_share: f64,
    /// Annual sunlight exposure: direct sun above `ase_lux` (1000) for more than `ase_hours`
    /// (250) occupied hours.
    pub ase_lux: f64,
    /// Hours of direct sun over `ase_lux` past which a point counts for ASE.
    pub ase_hours: f64,
    /// Useful daylight illuminance bands (Mardaljevic et al. 2012): fell short below the
    /// first, supplementary to the second, autonomous to the third, exceeded above.
    pub udi_lux: [f64; 3],
    /// Museum exposure counts every hour of the file (false: occupied hours only).
    pub exposure_all_hours: bool,
}

impl Default for Thresholds {
    fn default() -> Thresholds {
        Thresholds {
            occupied_from_hours: 8.0,
            occupied_to_hours: 18.0,
            da_lux: 300.0,
            sda_share: 0.5,
            ase_lux: 1000.0,
            ase_hours: 250.0,
            udi_lux: [100.0, 300.0, 3000.0],
            exposure_all_hours: true,
        }
    }
}

impl Thresholds {
    /// Whether hour `h` is occupied.
    pub fn occupied(&self, h: &HourState) -> bool {
        (self.occupied_from_hours..self.occupied_to_hours).contains(&h.clock_hours)
    }
}

/// Annual metrics at one point.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct PointMetrics {
    /// Daylight autonomy: percent of occupied hours at or above `da_lux`.
    pub daylight_autonomy_percent: f64,
    /// Percent of occupied hours in each UDI band: fell short, supplementary, autonomous,
    /// exceeded.
    pub udi_percent: [f64; 4],
    /// Occupied hours with direct sun above `ase_lux`.
    pub direct_sun_hours: f64,
    /// Annual exposure, lux hours (every hour of the file, or occupied ones).
    pub exposure_lux_hours: f64,
    /// Mean illuminance over the occupied hours, lux.
    pub mean_occupied_lux: f64,
}

/// The metrics of one point's hourly values (`sun`: the direct sun part alone).
pub fn point_metrics(
    values: &[f32],
    sun: &[f32],
    hours: &[HourState],
    t: &Thresholds,
) -> PointMetrics {
    let mut m = PointMetrics::default();
    let mut occupied = 0usize;
    for ((&e, &s), h) in values.iter().zip(sun).zip(hours) {
        let (e, s) = (e as f64, s as f64);
        let occ = t.occupied(h);
        if t.exposure_all_hours || occ {
            // Records are hourly: lux times one hour.
            m.exposure_lux_hours += e;
        }
        if !occ {
            continue;
        }
        occupied += 1;
        m.mean_occupied_lux += e;
        if e >= t.da_lux {
            m.daylight_autonomy_percent += 1.0;
        }
        let band = t.udi_lux.iter().filter(|&&b| e >= b).count();
        m.udi_percent[band] += 1.0;
        if s > t.ase_lux {
            m.direct_sun_hours += 1.0;
        }
    }
    if occupied > 0 {
        let k = 100.0 / occupied as f64;
        m.daylight_autonomy_percent *= k;
        m.udi_percent.iter_mut().for_each(|u| *u *= k);
        m.mean_occupied_lux /= occupied as f64;
    }
    m
}

/// A grid's annual summary: spatial daylight autonomy and annual sunlight exposure (IES LM-83),
/// mean UDI shares and the exposure range.
#[derive(Debug, Clone, Copy, Default, serde::Serialize)]
pub struct GridMetrics {
    /// Percent of points whose daylight autonomy reaches `sda_share` of occupied hours.
    pub sda_percent: f64,
    /// Percent of points with direct sun above `ase_lux` for more than `ase_hours`.
    pub ase_percent: f64,
    /// Mean daylight autonomy over the points, percent of occupied hours.
    pub mean_daylight_autonomy_percent: f64,
    /// Mean UDI bands over the points, percent of occupied hours.
    pub mean_udi_percent: [f64; 4],
    /// Largest annual exposure, lux hours.
    pub max_exposure_lux_hours: f64,
    /// Mean annual exposure, lux hours.
    pub mean_exposure_lux_hours: f64,
    /// Occupied hours of the year.
    pub occupied_hours: usize,
}

/// A grid's metrics from its points' (sDA, ASE, means).
pub fn grid_metrics(points: &[PointMetrics], hours: &[HourState], t: &Thresholds) -> GridMetrics {
    let n = points.len().max(1) as f64;
    let mut g = GridMetrics {
        occupied_hours: hours.iter().filter(|h| t.occupied(h)).count(),
        ..Default::default()
    };
    let share = |f: &dyn Fn(&PointMetrics) -> bool| {
        100.0 * points.iter().filter(|p| f(p)).count() as f64 / n
    };
    g.sda_percent = share(&|p| p.daylight_autonomy_percent >= 100.0 * t.sda_share);
    g.ase_percent = share(&|p| p.direct_sun_hours > t.ase_hours);
    for p in points {
        g.mean_daylight_autonomy_percent += p.daylight_autonomy_percent / n;
        for k in 0..4 {
            g.mean_udi_percent[k] += p.udi_percent[k] / n;
        }
        g.max_exposure_lux_hours = g.max_exposure_lux_hours.max(p.exposure_lux_hours);
        g.mean_exposure_lux_hours += p.exposure_lux_hours / n;
    }
    g
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn point_metrics_count_occupied_hours() {
        let t = Thresholds::default();
        // Ten days of 24 hours: 10 occupied hours a day (mid 8.5 .. 17.5).
        let hours: Vec<HourState> = (0..240)
            .map(|k| HourState {
                mid_hours: (k % 24) as f64 + 0.5,
                clock_hours: (k % 24) as f64 + 0.5,
                daylit: true,
                ..Default::default()
            })
            .collect();
        // 50 lux in the morning (mid < 12), 500 in the afternoon, with direct sun of 2000 lux in
        // the last two occupied hours (and so 4000 lux in total then).
        let values: Vec<f32> = hours
            .iter()
            .map(|h| match h.mid_hours {
                m if m > 15.0 && m < 18.0 => 4000.0,
                m if m < 12.0 => 50.0,
                _ => 500.0,
            })
            .collect();
        let sun: Vec<f32> = hours
            .iter()
            .map(|h| {
                if h.mid_hours > 15.0 && h.mid_hours < 18.0 {
                    2000.0
                } else {
                    0.0
                }
            })
            .collect();
        let m = point_metrics(&values, &sun, &hours, &t);
        // Occupied mids 8.5..17.5: 4 at 50 (8.5-11.5), 3 at 500 (12.5-14.5), 3 at 4000.
        assert!((m.daylight_autonomy_percent - 60.0).abs() < 1e-9);
        assert_eq!(m.udi_percent, [40.0, 0.0, 30.0, 30.0]);
        assert_eq!(m.direct_sun_hours, 30.0);
        let daily: f64 = values[..24].iter().map(|&v| v as f64).sum();
        assert!((m.exposure_lux_hours - 10.0 * daily).abs() < 1e-6);
        let g = grid_metrics(&[m, PointMetrics::default()], &hours, &t);
        assert_eq!(g.occupied_hours, 100);
        assert!((g.sda_percent - 50.0).abs() < 1e-9);
        assert!(
            (g.ase_percent - 0.0).abs() < 1e-9,
            "30 sun hours is not over 250"
        );
    }
}
