//! EnergyPlus weather files (EPW): a site and its hourly records, for annual daylight studies.
//!
//! The format (EnergyPlus "Auxiliary Programs", Weather Converter, "EnergyPlus Weather File
//! (EPW) Data Dictionary"): eight header lines, the first `LOCATION,city,state,country,source,
//! WMO,latitude,longitude,time zone,elevation` (degrees north and east, hours ahead of UTC),
//! then one comma-separated record per hour: year, month, day, hour (1 to 24: the hour *ending*
//! at that clock time, local standard time), minute, a data-source flag, dry-bulb and dew-point
//! temperature (C), ..., global, direct normal and diffuse horizontal irradiance (W/m2, fields
//! 14 to 16, 1-based), ... Missing irradiance is 9999, a missing dew point 99.9.

use crate::daylight::weather::{Hour, Weather};
use crate::error::{Error, Result};
use std::path::Path;

/// Read an EPW file.
///
/// # Errors
/// A file that cannot be read, or is not an hourly EPW: the error names the line and field.
pub fn read(path: &Path) -> Result<Weather> {
    parse_epw(&super::read_text(path)?, path)
}

/// Parse EPW text (`path` names it in errors).
///
/// # Errors
/// See `read`.
pub fn parse_epw(text: &str, path: &Path) -> Result<Weather> {
    let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l));
    let (n, location) = lines.next().ok_or_else(|| {
        invalid(
            path,
            1,
            "empty file: an EPW file starts with a LOCATION line".into(),
        )
    })?;
    let mut weather = parse_location(path, n, location)?;
    for (n, line) in lines {
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if n <= 8 {
            // DATA PERIODS,count,records per hour,...: only hourly files are read.
            if fields[0].eq_ignore_ascii_case("DATA PERIODS") {
                let per_hour = number(path, n, &fields, 2, "records per hour")?;
                if per_hour != 1.0 {
                    return Err(invalid(
                        path,
                        n,
                        format!("{per_hour} records per hour: only hourly weather files are read"),
                    ));
                }
            }
            continue;
        }
        if line.trim().is_empty() {
            continue;
        }
        weather.hours.push(parse_record(path, n, &fields)?);
    }
    if weather.hours.is_empty() {
        return Err(invalid(
            path,
            9,
            "no hourly records after the eight header lines".into(),
        ));
    }
    Ok(weather)
}

fn invalid(path: &Path, line: usize, message: String) -> Error {
    Error::Invalid {
        path: path.to_path_buf(),
        place: format!("line {line}"),
        message,
    }
}

/// Field `k` (0-based) of line `line` as a finite number.
fn number(path: &Path, line: usize, fields: &[&str], k: usize, what: &str) -> Result<f64> {
    fields
        .get(k)
        .and_then(|s| s.parse::<f64>().ok())
        .filter(|v| v.is_finite())
        .ok_or_else(|| {
            invalid(
                path,
                line,
                format!(
                    "field {} ({what}) is {:?}, not a number",
                    k + 1,
                    fields.get(k).copied().unwrap_or("")
                ),
            )
        })
}

/// The site from the `LOCATION` line (`n`), with no hours yet.
fn parse_location(path: &Path, n: usize, location: &str) -> Result<Weather> {
    let loc: Vec<&str> = location.split(',').map(str::trim).collect();
    if !loc[0].eq_ignore_ascii_case("LOCATION") || loc.len() < 10 {
        return Err(invalid(
            path,
            n,
            "not an EPW file: the first line must be LOCATION,city,state,country,source,WMO,latitude,longitude,time zone,elevation".into(),
        ));
    }
    let latitude_deg = number(path, n, &loc, 6, "latitude")?;
    let longitude_deg = number(path, n, &loc, 7, "longitude")?;
    let time_zone_hours = number(path, n, &loc, 8, "time zone")?;
    if !(-90.0..=90.0).contains(&latitude_deg)
        || !(-180.0..=180.0).contains(&longitude_deg)
        || !(-12.0..=14.0).contains(&time_zone_hours)
    {
        return Err(invalid(
            path,
            n,
            format!("latitude {latitude_deg}, longitude {longitude_deg} or time zone {time_zone_hours} out of range"),
        ));
    }
    Ok(Weather {
        place: [loc[1], loc[2], loc[3]]
            .iter()
            .filter(|s| !s.is_empty() && **s != "-")
            .copied()
            .collect::<Vec<_>>()
            .join(", "),
        latitude_deg,
        longitude_deg,
        time_zone_hours,
        hours: Vec::with_capacity(8784),
    })
}

/// One hourly record (line `n`): its date and hour, dew point and irradiance.
// Long: one check per field of an EPW record, in the file's order, each with its own error.
fn parse_record(path: &Path, n: usize, fields: &[&str]) -> Result<Hour> {
    if fields.len() < 16 {
        return Err(invalid(
            path,
            n,
            format!(
                "{} fields; an EPW record has 35 (diffuse horizontal irradiance is field 16)",
                fields.len()
            ),
        ));
    }
    let year = number(path, n, fields, 0, "year")? as i32;
    let month = number(path, n, fields, 1, "month")?;
    let day = number(path, n, fields, 2, "day")?;
    let hour = number(path, n, fields, 3, "hour")?;
    if !(1.0..=12.0).contains(&month)
        || !(1.0..=31.0).contains(&day)
        || !(1.0..=24.0).contains(&hour)
    {
        return Err(invalid(
            path,
            n,
            format!("month {month}, day {day}, hour {hour}: month 1-12, day 1-31, hour 1-24"),
        ));
    }
    // February may have 29 days: weather files of actual years keep their leap day.
    const DAYS: [f64; 12] = [
        31.0, 29.0, 31.0, 30.0, 31.0, 30.0, 31.0, 31.0, 30.0, 31.0, 30.0, 31.0,
    ];
    if day > DAYS[month as usize - 1] || month.fract() != 0.0 || day.fract() != 0.0 {
        return Err(invalid(
            path,
            n,
            format!("month {month}, day {day}: no such date"),
        ));
    }
    let mut dew_point_c = number(path, n, fields, 7, "dew point")?;
    if dew_point_c >= 99.9 {
        // Missing: Radiance gendaylit's default (2 cm of precipitable water).
        dew_point_c = 10.97;
    }
    let mut radiation = [0.0; 3];
    for (k, what) in [
        (13, "global horizontal irradiance"),
        (14, "direct normal irradiance"),
        (15, "diffuse horizontal irradiance"),
    ] {
        let v = number(path, n, fields, k, what)?;
        if v >= 9999.0 {
            return Err(invalid(
                path,
                n,
                format!(
                    "field {} ({what}) is missing (9999): fill the gap before an annual study",
                    k + 1
                ),
            ));
        }
        if !(0.0..2000.0).contains(&v) {
            return Err(invalid(
                path,
                n,
                format!("field {} ({what}) is {v} W/m2: expected 0 to 2000", k + 1),
            ));
        }
        radiation[k - 13] = v;
    }
    Ok(Hour {
        year,
        month: month as u32,
        day: day as u32,
        hour: hour as u32,
        dew_point_c,
        global_horizontal: radiation[0],
        direct_normal: radiation[1],
        diffuse_horizontal: radiation[2],
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEADER: &str = "LOCATION,Testville,ST,XYZ,synthetic,000000,52.37,4.90,1.0,-2.0
DESIGN CONDITIONS,0
TYPICAL/EXTREME PERIODS,0
GROUND TEMPERATURES,0
HOLIDAYS/DAYLIGHT SAVINGS,No,0,0,0
COMMENTS 1,synthetic test file
COMMENTS 2,
DATA PERIODS,1,1,Data,Sunday, 1/ 1,12/31
";

    fn record(hour: u32, dni: f64, dhi: f64) -> String {
        format!("2001,6,21,{hour},60,?,15.0,9.5,70,101300,0,0,300,{},{dni},{dhi},0,0,0,0,180,2.0,5,5,20.0,77777,9,999999999,10,0.1,0,88,0.2,0.0,1.0\n", dni + dhi)
    }

    #[test]
    fn reads_site_and_hours() {
        let text = format!(
            "{HEADER}{}{}",
            record(12, 600.0, 120.0),
            record(13, 0.0, 80.0)
        );
        let w = parse_epw(&text, Path::new("t.epw")).unwrap();
        assert_eq!(w.place, "Testville, ST, XYZ");
        assert_eq!(
            (w.latitude_deg, w.longitude_deg, w.time_zone_hours),
            (52.37, 4.90, 1.0)
        );
        assert_eq!(w.hours.len(), 2);
        let h = w.hours[0];
        assert_eq!((h.month, h.day, h.hour), (6, 21, 12));
        assert_eq!(
            (h.direct_normal, h.diffuse_horizontal, h.dew_point_c),
            (600.0, 120.0, 9.5)
        );
        assert_eq!(h.mid_hours(), 11.5);
    }

    #[test]
    fn bad_files_name_the_line_and_field() {
        let err = |text: &str| parse_epw(text, Path::new("w.epw")).unwrap_err().to_string();
        assert!(err("").contains("LOCATION"));
        assert!(err("City,1,2\n").contains("line 1"));
        let e = err(&format!("{HEADER}{}", record(12, 9999.0, 100.0)));
        assert!(
            e.contains("line 9") && e.contains("field 14") && e.contains("missing"),
            "{e}"
        );
        let e = err(&format!("{HEADER}2001,6,21,25,60,?,15\n"));
        assert!(e.contains("line 9") && e.contains("fields"), "{e}");
        let short = record(30, 1.0, 1.0);
        let e = err(&format!("{HEADER}{short}"));
        assert!(e.contains("hour 30"), "{e}");
        let e = err(&HEADER.replace("DATA PERIODS,1,1", "DATA PERIODS,1,4"));
        assert!(e.contains("line 8") && e.contains("hourly"), "{e}");
        let e = err(HEADER);
        assert!(e.contains("no hourly records"), "{e}");
    }
}
