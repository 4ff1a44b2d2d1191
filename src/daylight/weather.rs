//! Hourly weather records for annual daylight studies: a site and its hours of direct normal
//! and diffuse horizontal irradiance (W/m2). `io::epw` reads them from EnergyPlus weather files.

/// One hourly record.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hour {
    pub year: i32,
    pub month: u32,
    pub day: u32,
    /// 1 to 24: the hour ending at this clock time.
    pub hour: u32,
    pub dew_point_c: f64,
    /// W/m2.
    pub global_horizontal: f64,
    pub direct_normal: f64,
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
    pub place: String,
    pub latitude_deg: f64,
    pub longitude_deg: f64,
    pub time_zone_hours: f64,
    pub hours: Vec<Hour>,
}
