//! A study refused when it is read, before any bake: names, groups, museum limits, cases nothing
//! lights.

use super::case;
use super::case::CaseSetup;
use super::file::slug;
use super::file::StudyFile;
use super::grid::Grid;
use crate::error::{Error, Result};
use crate::scene::Scene;
use std::path::Path;

/// The study as a whole: something to compute, distinct case names, a north angle and a site
/// in range.
// Long: one check per rule of the study format, each with its own error.
pub(super) fn check_study(study: &StudyFile, path: &Path) -> Result<()> {
    let invalid = |place: &str, message: String| Error::Invalid {
        path: path.to_path_buf(),
        place: place.into(),
        message,
    };
    for (k, g) in study.glare.iter().enumerate() {
        let [eye, view, up] = [g.observer, g.view, g.up].map(crate::math::DVec3::from_array);
        let sideways =
            (up - view.normalize_or_zero() * up.dot(view.normalize_or_zero())).try_normalize();
        if !(eye.is_finite() && view.try_normalize().is_some() && sideways.is_some()) {
            return Err(invalid(
                &format!("glare[{k}] ('{}')", g.name),
                "observer must be finite, view a direction, and up not along it".into(),
            ));
        }
        if !(1..=1 << 24).contains(&g.rays) || g.limit.is_some_and(|l| !l.is_finite()) {
            return Err(invalid(
                &format!("glare[{k}] ('{}')", g.name),
                "rays must be in 1..=16777216 and limit a number".into(),
            ));
        }
    }
    if study.cases.is_empty() && study.annual.is_none() {
        return Err(invalid(
            "cases",
            "the study has no cases and no \"annual\" run: nothing to compute".into(),
        ));
    }
    let mut names = std::collections::HashSet::new();
    for c in &study.cases {
        if !names.insert(slug(&c.name)) {
            return Err(invalid(
                &format!("case '{}'", c.name),
                "two cases have this name (or the same file name)".into(),
            ));
        }
    }
    if !(study.north_deg.is_finite()) {
        return Err(invalid("north_deg", "must be a number of degrees".into()));
    }
    if !(study.emissive_scale.is_finite() && study.emissive_scale >= 0.0) {
        return Err(invalid(
            "emissive_scale",
            format!("must be a finite number >= 0, got {}", study.emissive_scale),
        ));
    }
    if let Some(a) = study.sensor_reuse {
        if !(a.is_finite() && (0.0..1.0).contains(&a)) {
            return Err(invalid(
                "sensor_reuse",
                format!("must be in [0, 1) (Ward's accuracy; 0: off), got {a}"),
            ));
        }
    }
    if let Some(d) = study.display_tolerance {
        if !(d.is_finite() && (0.0..1.0).contains(&d)) {
            return Err(invalid(
                "display_tolerance",
                format!("must be in [0, 1) (relative; 0: vertices read, not refined), got {d}"),
            ));
        }
    }
    if let Some(b) = study.vertex_budget {
        if !(b.is_finite() && (1.0..=100.0).contains(&b)) {
            return Err(invalid(
                "vertex_budget",
                format!("must be in [1, 100] times the element mesh's vertices, got {b}"),
            ));
        }
    }
    if let Some(site) = &study.site {
        if !((-90.0..=90.0).contains(&site.latitude)
            && (-180.0..=180.0).contains(&site.longitude)
            && (-14.0..=14.0).contains(&site.time_zone))
        {
            return Err(invalid(
                "site",
                format!("latitude {} must be in [-90, 90], longitude {} in [-180, 180], time_zone {} in [-14, 14] hours", site.latitude, site.longitude, site.time_zone),
            ));
        }
    }
    Ok(())
}

/// Each case's dimmed groups must name light groups of the scene (`radiosity::groups`: its
/// luminaire groups, other lights by name, emissive materials), with factors in [0, 1].
pub(super) fn check_groups(
    study: &StudyFile,
    scene: &crate::scene::Scene,
    path: &Path,
) -> Result<()> {
    let known: std::collections::BTreeSet<String> = crate::radiosity::groups::of(scene, false)
        .into_iter()
        .map(|g| g.name)
        .collect();
    for case in &study.cases {
        for (name, &f) in &case.groups {
            let place = format!("case '{}'.groups.{name}", case.name);
            if !known.contains(name.as_str()) {
                let names: Vec<&str> = known.iter().map(String::as_str).collect();
                return Err(Error::Invalid {
                    path: path.to_path_buf(),
                    place,
                    message: format!(
                        "no light or emissive material is in this group (the groups: {})",
                        if names.is_empty() {
                            "none".to_string()
                        } else {
                            names.join(", ")
                        }
                    ),
                });
            }
            if !(0.0..=1.0).contains(&f) {
                return Err(Error::Invalid {
                    path: path.to_path_buf(),
                    place,
                    message: format!("must be a factor in [0, 1] (0: off), got {f}"),
                });
            }
        }
    }
    Ok(())
}

/// Museum limits: positive, and naming grids that exist.
pub(super) fn check_museum_limits(study: &StudyFile, grids: &[Grid], path: &Path) -> Result<()> {
    let Some(museum) = &study.metrics.museum else {
        return Ok(());
    };
    for limit in &museum.limits {
        let invalid = |message: String| Error::Invalid {
            path: path.to_path_buf(),
            place: format!("museum limit '{}'", limit.category),
            message,
        };
        if !(limit.max_lux > 0.0 && limit.max_lux.is_finite()) {
            return Err(invalid(format!("max_lux {} must be > 0", limit.max_lux)));
        }
        if let Some(h) = limit.max_lux_hours_per_year {
            if !(h > 0.0 && h.is_finite()) {
                return Err(invalid(format!("max_lux_hours_per_year {h} must be > 0")));
            }
        }
        for g in limit.grids.iter().flatten() {
            if !grids.iter().any(|x| &x.name == g) {
                return Err(invalid(format!("no grid is called '{g}'")));
            }
        }
    }
    Ok(())
}

/// Every case has light: a sky, or a lamp or emissive material left on by its groups and its
/// `electric_light`. Checked here rather than when the case's bake starts, so that a dark last
/// case does not cost the bakes of the cases before it.
pub(super) fn check_lit(
    study: &StudyFile,
    setups: &[CaseSetup],
    scene: &Scene,
    path: &Path,
) -> Result<()> {
    for (case, setup) in study.cases.iter().zip(setups) {
        if setup.sky.is_none() && !case::case_scene(scene, setup).has_light() {
            return Err(Error::Invalid {
                path: path.to_path_buf(),
                place: format!("case '{}'", case.name),
                message: "no sky and no light in the model: nothing lights this case".into(),
            });
        }
    }
    Ok(())
}
