//! Where the sun is: solar position from site and time, by the NOAA solar calculator's
//! algorithm (Meeus, *Astronomical Algorithms*, 2nd ed., ch. 25, low-accuracy solar
//! coordinates, and the equation of time of ch. 28), with atmospheric refraction by the
//! Bennett-type formula NREL's SPA uses (Reda and Andreas 2004, eq. 42).
//!
//! Stated accuracy of the series: about 0.01 degree in declination and right ascension between
//! 1950 and 2050; the tests check it against Meeus's worked example and NREL's SPA example.
//!
//! Angles out are the sun's apparent (refracted) altitude above the horizon and its azimuth
//! from north toward east, both in degrees; `model_direction` turns them into a model-space
//! direction given where north points in the model.

use crate::math::DVec3;

/// A place on Earth.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Site {
    /// Degrees north (negative south).
    pub latitude_deg: f64,
    /// Degrees east (negative west).
    pub longitude_deg: f64,
    /// Hours ahead of UTC of the local clock time given (for example +1 for CET, -7 for MST).
    pub time_zone_hours: f64,
}

/// A civil date and clock time at a site.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocalTime {
    /// Calendar year.
    pub year: i32,
    /// Month, 1 to 12.
    pub month: u32,
    /// Day of the month.
    pub day: u32,
    /// Clock time, hours (12.5 is 12:30).
    pub hours: f64,
}

impl LocalTime {
    /// Parse `YYYY-MM-DDTHH:MM[:SS]` (or with a space instead of `T`).
    ///
    /// # Errors
    /// Anything else, or a field out of range, with what was wrong.
    pub fn parse(s: &str) -> Result<LocalTime, String> {
        let bad = || format!("'{s}' is not a date and time YYYY-MM-DDTHH:MM[:SS]");
        let (date, time) = s.split_once(['T', ' ']).ok_or_else(bad)?;
        let d: Vec<&str> = date.split('-').collect();
        let t: Vec<&str> = time.split(':').collect();
        if d.len() != 3 || !(2..=3).contains(&t.len()) {
            return Err(bad());
        }
        let year: i32 = d[0].parse().map_err(|_| bad())?;
        let month: u32 = d[1].parse().map_err(|_| bad())?;
        let day: u32 = d[2].parse().map_err(|_| bad())?;
        let h: f64 = t[0].parse().map_err(|_| bad())?;
        let m: f64 = t[1].parse().map_err(|_| bad())?;
        let sec: f64 = if t.len() == 3 {
            t[2].parse().map_err(|_| bad())?
        } else {
            0.0
        };
        let days_in_month = match month {
            1 | 3 | 5 | 7 | 8 | 10 | 12 => 31,
            4 | 6 | 9 | 11 => 30,
            2 if (year % 4 == 0 && year % 100 != 0) || year % 400 == 0 => 29,
            2 => 28,
            _ => return Err(format!("'{s}': month {month} is not 1 to 12")),
        };
        if day == 0 || day > days_in_month {
            return Err(format!("'{s}': day {day} is not in month {month}"));
        }
        if !(0.0..24.0).contains(&h) || !(0.0..60.0).contains(&m) || !(0.0..61.0).contains(&sec) {
            return Err(format!("'{s}': time of day out of range"));
        }
        if !(1900..=2100).contains(&year) {
            return Err(format!(
                "'{s}': year {year} is outside 1900-2100, where the solar series holds"
            ));
        }
        Ok(LocalTime {
            year,
            month,
            day,
            hours: h + m / 60.0 + sec / 3600.0,
        })
    }
}

/// Julian day of a Gregorian calendar date at `hours` UT (Meeus eq. 7.1).
pub fn julian_day(year: i32, month: u32, day: u32, hours: f64) -> f64 {
    let (mut y, mut m) = (year as f64, month as f64);
    if m <= 2.0 {
        y -= 1.0;
        m += 12.0;
    }
    let a = (y / 100.0).floor();
    let b = 2.0 - a + (a / 4.0).floor();
    (365.25 * (y + 4716.0)).floor() + (30.6001 * (m + 1.0)).floor() + day as f64 + b - 1524.5
        + hours / 24.0
}

/// The sun's apparent geocentric coordinates and the equation of time at Julian day `jd`.
#[derive(Debug, Clone, Copy)]
pub struct SolarCoordinates {
    /// Apparent declination, degrees.
    pub declination_deg: f64,
    /// Apparent right ascension, degrees.
    pub right_ascension_deg: f64,
    /// Apparent solar time minus mean solar time, minutes.
    pub equation_of_time_min: f64,
}

/// Meeus ch. 25 (low accuracy) and ch. 28, as in NOAA's solar calculator.
pub fn solar_coordinates(jd: f64) -> SolarCoordinates {
    let t = (jd - 2_451_545.0) / 36_525.0;
    let l0 = (280.46646 + t * (36_000.769_83 + 0.000_303_2 * t)).rem_euclid(360.0);
    let m = 357.529_11 + t * (35_999.050_29 - 0.000_153_7 * t);
    let e = 0.016_708_634 - t * (0.000_042_037 + 0.000_000_126_7 * t);
    let mr = m.to_radians();
    // Equation of the centre.
    let c = mr.sin() * (1.914_602 - t * (0.004_817 + 0.000_014 * t))
        + (2.0 * mr).sin() * (0.019_993 - 0.000_101 * t)
        + (3.0 * mr).sin() * 0.000_289;
    let true_longitude = l0 + c;
    let omega = (125.04 - 1934.136 * t).to_radians();
    // Apparent longitude: aberration and nutation in longitude.
    let lambda = (true_longitude - 0.005_69 - 0.004_78 * omega.sin()).to_radians();
    let epsilon0 =
        23.0 + (26.0 + (21.448 - t * (46.815 + t * (0.000_59 - t * 0.001_813))) / 60.0) / 60.0;
    let epsilon = (epsilon0 + 0.002_56 * omega.cos()).to_radians();
    let declination = (epsilon.sin() * lambda.sin()).asin();
    let right_ascension = (epsilon.cos() * lambda.sin())
        .atan2(lambda.cos())
        .to_degrees()
        .rem_euclid(360.0);
    // Equation of time (Meeus eq. 28.3, Smart's series), radians then minutes.
    let y = (epsilon / 2.0).tan().powi(2);
    let l0r = l0.to_radians();
    let eot = y * (2.0 * l0r).sin() - 2.0 * e * mr.sin()
        + 4.0 * e * y * mr.sin() * (2.0 * l0r).cos()
        - 0.5 * y * y * (4.0 * l0r).sin()
        - 1.25 * e * e * (2.0 * mr).sin();
    SolarCoordinates {
        declination_deg: declination.to_degrees(),
        right_ascension_deg: right_ascension,
        equation_of_time_min: 4.0 * eot.to_degrees(),
    }
}

/// Where the sun stands seen from a site.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct SunPosition {
    /// Apparent altitude above the horizon, refraction included, degrees.
    pub altitude_deg: f64,
    /// Azimuth from north toward east, degrees in [0, 360).
    pub azimuth_deg: f64,
    /// Geometric altitude, without refraction, degrees.
    pub geometric_altitude_deg: f64,
    /// Solar declination, degrees.
    pub declination_deg: f64,
    /// Equation of time, minutes.
    pub equation_of_time_min: f64,
}

/// Air at the site, for refraction (the standard atmosphere by default).
#[derive(Debug, Clone, Copy)]
pub struct Atmosphere {
    /// Air pressure, mbar.
    pub pressure_mbar: f64,
    /// Air temperature, degrees Celsius.
    pub temperature_c: f64,
}

impl Default for Atmosphere {
    fn default() -> Atmosphere {
        Atmosphere {
            pressure_mbar: 1010.0,
            temperature_c: 10.0,
        }
    }
}

/// The sun's position at a site and local clock time.
pub fn position(site: &Site, time: &LocalTime, air: &Atmosphere) -> SunPosition {
    let ut_hours = time.hours - site.time_zone_hours;
    let jd = julian_day(time.year, time.month, time.day, ut_hours);
    let c = solar_coordinates(jd);
    // True solar time, minutes: clock time shifted by longitude and the equation of time.
    let true_solar_min =
        (ut_hours * 60.0 + c.equation_of_time_min + 4.0 * site.longitude_deg).rem_euclid(1440.0);
    let hour_angle = (true_solar_min / 4.0 - 180.0).to_radians();
    let (phi, delta) = (
        site.latitude_deg.to_radians(),
        c.declination_deg.to_radians(),
    );
    let sin_alt = phi.sin() * delta.sin() + phi.cos() * delta.cos() * hour_angle.cos();
    let altitude = sin_alt.clamp(-1.0, 1.0).asin();
    // Azimuth from north toward east (Meeus eq. 13.5, turned from south-based to north-based).
    let azimuth = (hour_angle.sin())
        .atan2(hour_angle.cos() * phi.sin() - delta.tan() * phi.cos())
        .to_degrees()
        + 180.0;
    let geometric = altitude.to_degrees();
    SunPosition {
        altitude_deg: geometric + refraction_deg(geometric, air),
        azimuth_deg: azimuth.rem_euclid(360.0),
        geometric_altitude_deg: geometric,
        declination_deg: c.declination_deg,
        equation_of_time_min: c.equation_of_time_min,
    }
}

/// Atmospheric refraction at geometric altitude `e0` degrees (SPA eq. 42; zero when the sun
/// is below the horizon by more than its radius plus the mean refraction there).
pub fn refraction_deg(e0: f64, air: &Atmosphere) -> f64 {
    if e0 < -(0.26667 + 0.5667) {
        return 0.0;
    }
    (air.pressure_mbar / 1010.0) * (283.0 / (273.0 + air.temperature_c)) * 1.02
        / (60.0 * (e0 + 10.3 / (e0 + 5.11)).to_radians().tan())
}

/// Unit model-space direction toward the sun at `altitude_deg` and `azimuth_deg` (from
/// north toward east), with +Y up and north at `north_deg` degrees from -Z toward +X (0: north
/// is -Z and east +X, the glTF convention of a plan seen from above with -Z up the page).
pub fn model_direction(altitude_deg: f64, azimuth_deg: f64, north_deg: f64) -> DVec3 {
    let (h, a) = (
        altitude_deg.to_radians(),
        (azimuth_deg + north_deg).to_radians(),
    );
    DVec3::new(a.sin() * h.cos(), h.sin(), -a.cos() * h.cos())
}

/// Day of the year, 1 on 1 January.
pub fn day_of_year(year: i32, month: u32, day: u32) -> u32 {
    (julian_day(year, month, day, 0.0) - julian_day(year, 1, 1, 0.0)).round() as u32 + 1
}

/// Angular radius of the sun's disk, degrees (mean; 0.2665 as Radiance's gendaylit uses).
pub const SUN_ANGULAR_RADIUS_DEG: f64 = 0.2665;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn meeus_example_25a() {
        // Meeus, Astronomical Algorithms, example 25.a: 1992 October 13.0 TD. The accurate
        // (VSOP87) apparent declination is -7.783871 deg and right ascension 198.378178 deg;
        // the low-accuracy series gives -7.78507 and 198.38083.
        let jd = julian_day(1992, 10, 13, 0.0);
        assert!((jd - 2_448_908.5).abs() < 1e-9);
        let c = solar_coordinates(jd);
        assert!((c.declination_deg + 7.783871).abs() < 0.01, "{c:?}");
        assert!((c.right_ascension_deg - 198.378178).abs() < 0.01, "{c:?}");
        assert!((c.declination_deg + 7.78507).abs() < 2e-4, "{c:?}");
    }

    #[test]
    fn nrel_spa_example() {
        // Reda and Andreas (2004), NREL/TP-560-34302, Table A4: 2003-10-17 12:30:30 at
        // UTC-7, 39.742476 N, 105.1786 W, 820 mbar, 11 C: topocentric zenith 50.11162 deg,
        // azimuth (from north, eastward) 194.34024 deg.
        let site = Site {
            latitude_deg: 39.742476,
            longitude_deg: -105.1786,
            time_zone_hours: -7.0,
        };
        let time = LocalTime::parse("2003-10-17T12:30:30").unwrap();
        let air = Atmosphere {
            pressure_mbar: 820.0,
            temperature_c: 11.0,
        };
        let p = position(&site, &time, &air);
        assert!((90.0 - p.altitude_deg - 50.11162).abs() < 0.01, "{p:?}");
        assert!((p.azimuth_deg - 194.34024).abs() < 0.01, "{p:?}");
    }

    #[test]
    fn parse_rejects_nonsense() {
        assert!(LocalTime::parse("2026-02-29T10:00").is_err());
        assert!(LocalTime::parse("2024-02-29T10:00").is_ok());
        assert!(LocalTime::parse("2026-13-01T10:00").is_err());
        assert!(LocalTime::parse("noon").is_err());
        assert!(LocalTime::parse("2026-06-21T24:00").is_err());
    }

    #[test]
    fn model_north() {
        let d = model_direction(0.0, 90.0, 0.0); // due east on the horizon: +X
        assert!((d - DVec3::X).length() < 1e-12);
        let d = model_direction(0.0, 0.0, 90.0); // north rotated to +X
        assert!((d - DVec3::X).length() < 1e-12);
        let d = model_direction(90.0, 123.0, 45.0);
        assert!((d - DVec3::Y).length() < 1e-12);
    }
}
