//! Hourly weather records for annual daylight studies: a site and its hours of direct normal
//! and diffuse horizontal irradiance (W/m2). `io::epw` reads them from EnergyPlus weather files.

/// One hourly record.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hour {
    /// Calendar year.
    pub year: i32,
    /// Month, 1 to 12.
    pub month: u32,
    /// Day of the month.
    pub day: u32,
    /// 1 to 24: the hour ending at this clock time.
    pub hour: u32,
    /// Dew point, degrees Celsius.
    pub dew_point_c: f64,
    /// W/m2.
    pub global_horizontal: f64,
    /// Direct normal irradiance, W/m2.
    pub direct_normal: f64,
    /// Diffuse horizontal irradiance, W/m2.
    pub diffuse_horizontal: f64,
}

impl Hour {
    /// Local standard clock time at the middle of the hour, hours after midnight: the time the
    /// sun is placed at (the record is an average over the hour).
    pub fn mid_hours(&self) -> f64 {
        self.hour as f64 - 0.5
    }
}

/// A weather file's site and hours.
#[derive(Debug, Clone)]
pub struct Weather {
    /// The site's name.
    pub place: String,
    /// Latitude, degrees north.
    pub latitude_deg: f64,
    /// Longitude, degrees east.
    pub longitude_deg: f64,
    /// Time zone, hours from UTC.
    pub time_zone_hours: f64,
    /// The hourly records, in the file's order.
    pub hours: Vec<Hour>,
}
