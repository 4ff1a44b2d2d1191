//! Clock time for occupied hours: the daylight-saving rules of the European Union and of the
//! United States, on the calendar of a given year.

use crate::daylight::sun;

/// Daylight-saving rules for occupied hours given in clock time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DaylightSaving {
    /// Clock time is standard time all year.
    #[default]
    None,
    /// European Union: from the last Sunday of March to the last Sunday of October, changing
    /// at 01:00 UTC (Directive 2000/84/EC).
    Eu,
    /// United States (since 2007): from the second Sunday of March, 02:00, to the first
    /// Sunday of November, 02:00 daylight time.
    Us,
}

/// Day of the week of a date, 0 for Sunday.
fn weekday(year: i32, month: u32, day: u32) -> u32 {
    ((sun::julian_day(year, month, day, 0.0) + 1.5).floor() as i64).rem_euclid(7) as u32
}

/// Day of the month of the `n`-th (1-based) Sunday of a month, or its last with `n = 0`.
fn sunday(year: i32, month: u32, n: u32) -> u32 {
    if n == 0 {
        let days = [31, 28, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31][month as usize - 1];
        let last =
            days + (month == 2 && year % 4 == 0 && (year % 100 != 0 || year % 400 == 0)) as u32;
        last - weekday(year, month, last)
    } else {
        1 + (7 - weekday(year, month, 1)) % 7 + 7 * (n - 1)
    }
}

impl DaylightSaving {
    /// Hours the clock is ahead of standard time at standard time `hours` on a date, at a
    /// site `time_zone_hours` ahead of UTC.
    pub fn offset(self, year: i32, month: u32, day: u32, hours: f64, time_zone_hours: f64) -> f64 {
        // Moments as (day of year, standard hours), compared as day + hours / 24.
        let at = |m: u32, d: u32, h: f64| sun::day_of_year(year, m, d) as f64 + h / 24.0;
        let now = at(month, day, hours);
        let (start, end) = match self {
            DaylightSaving::None => return 0.0,
            DaylightSaving::Eu => (
                at(3, sunday(year, 3, 0), 1.0 + time_zone_hours),
                at(10, sunday(year, 10, 0), 1.0 + time_zone_hours),
            ),
            DaylightSaving::Us => (
                at(3, sunday(year, 3, 2), 2.0),
                at(11, sunday(year, 11, 1), 1.0),
            ),
        };
        if (start..end).contains(&now) {
            1.0
        } else {
            0.0
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn daylight_saving_calendars() {
        // 2001: EU from 25 March to 28 October, US from 11 March to 4 November (weekdays from
        // the calendar: 1 January 2001 was a Monday).
        assert_eq!(weekday(2001, 1, 1), 1);
        assert_eq!((sunday(2001, 3, 0), sunday(2001, 10, 0)), (25, 28));
        assert_eq!((sunday(2001, 3, 2), sunday(2001, 11, 1)), (11, 4));
        assert_eq!((sunday(2024, 3, 0), sunday(2024, 10, 0)), (31, 27));
        let eu = |m, d, h| DaylightSaving::Eu.offset(2001, m, d, h, 1.0);
        // The change is at 01:00 UTC: 02:00 standard time in UTC+1.
        assert_eq!((eu(3, 25, 1.5), eu(3, 25, 2.5)), (0.0, 1.0));
        assert_eq!((eu(7, 1, 12.0), eu(12, 1, 12.0)), (1.0, 0.0));
        assert_eq!((eu(10, 28, 1.5), eu(10, 28, 2.5)), (1.0, 0.0));
        let us = |m, d, h| DaylightSaving::Us.offset(2001, m, d, h, -5.0);
        assert_eq!((us(3, 11, 1.5), us(3, 11, 2.5)), (0.0, 1.0));
        assert_eq!((us(11, 4, 0.5), us(11, 4, 1.5)), (1.0, 0.0));
        assert_eq!(DaylightSaving::None.offset(2001, 7, 1, 12.0, 1.0), 0.0);
    }
}
