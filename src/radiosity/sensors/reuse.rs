//! Inter-reflected light shared between nearby sensors: irradiance caching (Ward, Rubinstein
//! and Clear 1988, "A ray tracing solution for diffuse interreflection", SIGGRAPH 88).
//!
//! Inter-reflected illuminance varies slowly, except near surfaces and bright spots. A sensor's
//! gather gives, besides its value, the harmonic mean `R_i` of its rays' distances. Another
//! sensor at `x` facing `n` may use that record while Ward's error estimate
//!
//! `eps_i(x, n) = |x - x_i| / R_i + sqrt(1 - n . n_i)`
//!
//! stays below the accuracy `a`, weighted by `1/eps_i - 1/a`, which is zero at the edge of a
//! record's reach so that readings do not jump where a record starts to count (Tabellion and
//! Lamorlette 2004, section 3.2). A record is used only from in front of its tangent plane and
//! when nothing blocks the segment between the two points: however far a record's rays
//! reached, its value never crosses a wall.
//!
//! The records a sensor uses are fitted by weighted least squares, a value and a gradient
//! about the sensor (`Records::fit`), and the fit must agree with them: where the light varies
//! faster than the geometry says (beside a desk lamp), the records disagree with any plane
//! through them, and the sensor gathers itself.
//!
//! Which sensors gather is chosen so that the answer does not depend on the thread count: in
//! rounds over a grid whose cells halve each round, the pending sensor nearest each cell's
//! centre gathers (one per facing: the dominant axis of its direction), and then every pending
//! sensor that the records cover (`Records::covers`) stops pending. After `MAX_ROUNDS` every
//! sensor still pending gathers. At the end every sensor that did not gather is fitted again
//! over all the records, and gathers if they no longer agree there. A sensor that gathers
//! reads exactly what it would read without sharing.

use super::gather::{Gathered, Sensor};
use crate::math::DVec3;
use crate::radiosity::visibility::Visibility;
use glam::DVec2;
use rayon::prelude::*;
use std::collections::HashMap;

/// Every sensor's inter-reflected light, and what it cost.
pub struct Shared {
    /// Per sensor: gathered or taken from records (then `harmonic_distance_m` is the least
    /// reach of the records).
    pub indirect: Vec<Gathered>,
    /// Sensors that cast their own gather.
    pub gathered: usize,
    /// Rays cast: the gathers' and the visibility tests between sensors and records.
    pub rays: u64,
}

/// Rounds of the halving grid before every pending sensor gathers: 2^-20 of the sensors'
/// extent is below any spacing a points file can mean.
const MAX_ROUNDS: u32 = 20;

/// A record's reach `R_i` is at most this share of the scene diagonal: a sensor whose rays
/// mostly escape (outdoors) would otherwise cover the whole site with one value.
const MAX_REACH_SHARE: f64 = 0.25;

/// A sensor is covered once a record's error estimate there is below this share of the
/// accuracy, while every record within the full accuracy takes part in its value: covered
/// sensors then lie among about ten records rather than at the edge of one or two, and the fit
/// through them has both less noise and less bias than the nearest record alone (measured on
/// 10,000 work-plane sensors in the simple room, docs/benchmarks.md).
const COVER_SHARE: f64 = 0.5;

/// Records that disagree with the fit through them by more than this share of its value
/// plus their standard error leave a sensor pending (and, at the end, make it gather): the
/// light varies there faster than the geometry says. Measured on 5,000 work-plane sensors in
/// the Radiance office, beside its desk lamps: indirect RMS 7.1% against a reference without
/// the test, 1.42% with twice the standard error allowed, 1.16% with once (each sensor's own
/// gather: 1.12%); on the simple room it changes nothing.
const RESIDUAL_SHARE: f64 = 0.02;

/// A fit whose variance exceeds the weighted mean's by more than this factor is an
/// extrapolation and is not taken (`Records::fit`).
const MAX_NOISE: f64 = 4.0;

/// Cell size of the records' finest grid level, metres; level `l` has `BASE_CELL_M * 2^l`.
const BASE_CELL_M: f64 = 1e-5;

/// Every sensor gathers its own (no reuse).
pub fn each(count: usize, gather: impl Fn(usize) -> (Gathered, u64) + Sync) -> Shared {
    let all: Vec<(Gathered, u64)> = (0..count).into_par_iter().map(&gather).collect();
    Shared {
        rays: all.iter().map(|g| g.1).sum(),
        indirect: all.into_iter().map(|g| g.0).collect(),
        gathered: count,
    }
}

/// Sensors share their inter-reflected light within Ward's `accuracy` (in (0, 1)); `gather(s)`
/// is sensor `s`'s own gather.
// Long: the rounds of gathers over a halving grid share the records, the pending set and the levels.
pub fn share(
    sensors: &[Sensor],
    accuracy: f64,
    vis: &Visibility,
    gather: impl Fn(usize) -> (Gathered, u64) + Sync,
) -> Shared {
    let n = sensors.len();
    if n == 0 {
        return each(0, gather);
    }
    let (lo, hi) = sensors.iter().fold(
        (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
        |(lo, hi), s| (lo.min(s.position), hi.max(s.position)),
    );
    let first_cell = ((hi - lo).max_element() / 4.0).max(BASE_CELL_M);
    let max_reach = MAX_REACH_SHARE * vis.diagonal();
    let mut own: Vec<Option<Gathered>> = vec![None; n];
    let mut records = Records::new(accuracy);
    let mut pending: Vec<u32> = (0..n as u32).collect();
    let mut rays = 0u64;
    for round in 0..MAX_ROUNDS {
        if pending.is_empty() {
            break;
        }
        let chosen = if round + 1 == MAX_ROUNDS {
            pending.clone()
        } else {
            nearest_centres(&pending, sensors, lo, first_cell / f64::from(1u32 << round))
        };
        let gathered: Vec<(Gathered, u64)> =
            chosen.par_iter().map(|&s| gather(s as usize)).collect();
        for (&s, (g, r)) in chosen.iter().zip(gathered) {
            rays += r;
            let sensor = &sensors[s as usize];
            records.insert(Record {
                position: sensor.position,
                direction: sensor.direction,
                origin: vis.offset(sensor.position, sensor.direction),
                reach_m: g.harmonic_distance_m.min(max_reach),
                value: g,
            });
            own[s as usize] = Some(g);
        }
        let kept: Vec<(u32, bool, u64)> = pending
            .par_iter()
            .filter(|&&s| own[s as usize].is_none())
            .map(|&s| {
                let (covered, r) = records.covers(&sensors[s as usize], vis);
                (s, covered, r)
            })
            .collect();
        rays += kept.iter().map(|k| k.2).sum::<u64>();
        pending = kept.into_iter().filter(|k| !k.1).map(|k| k.0).collect();
    }
    // Every record is in place now: a sensor covered in an early round is fitted again over
    // all of them, and where they no longer agree with the fit (a bright spot that later
    // rounds found) it gathers after all. Those gathers serve no other sensor.
    let finished: Vec<(Gathered, u64, bool)> = (0..n)
        .into_par_iter()
        .map(|s| match own[s] {
            Some(g) => (g, 0, true),
            None => match records.interpolate(&sensors[s], vis) {
                (Some(g), rays) => (g, rays, false),
                (None, rays) => {
                    let (g, more) = gather(s);
                    (g, rays + more, true)
                }
            },
        })
        .collect();
    rays += finished.iter().map(|g| g.1).sum::<u64>();
    Shared {
        gathered: finished.iter().filter(|g| g.2).count(),
        indirect: finished.into_iter().map(|g| g.0).collect(),
        rays,
    }
}

/// For each cell of side `cell` (from `lo`) and facing, the pending sensor nearest the cell's
/// centre (ties to the lower index), in index order.
fn nearest_centres(pending: &[u32], sensors: &[Sensor], lo: DVec3, cell: f64) -> Vec<u32> {
    let keyed: Vec<((i64, i64, i64, u8), f64)> = pending
        .par_iter()
        .map(|&s| {
            let sensor = &sensors[s as usize];
            let q = (sensor.position - lo) / cell;
            let c = q.floor();
            let d2 = (q - c - DVec3::splat(0.5)).length_squared();
            (
                (c.x as i64, c.y as i64, c.z as i64, facing(sensor.direction)),
                d2,
            )
        })
        .collect();
    let mut best: HashMap<(i64, i64, i64, u8), (f64, u32)> = HashMap::new();
    for (&s, &(key, d2)) in pending.iter().zip(&keyed) {
        best.entry(key)
            .and_modify(|b| {
                if (d2, s) < *b {
                    *b = (d2, s);
                }
            })
            .or_insert((d2, s));
    }
    let mut chosen: Vec<u32> = best.into_values().map(|b| b.1).collect();
    chosen.sort_unstable();
    chosen
}

/// The dominant axis of `d` and its sign, 0 to 5.
fn facing(d: DVec3) -> u8 {
    let a = d.abs();
    let axis = if a.x >= a.y && a.x >= a.z {
        0
    } else if a.y >= a.z {
        1
    } else {
        2
    };
    2 * axis + u8::from(d[axis as usize] < 0.0)
}

/// What the records covering a sensor say there.
struct Fit {
    value: Gathered,
    /// Whether the records agree with the fit: their weighted RMS about it (over the degrees
    /// of freedom left) within `RESIDUAL_SHARE` of the value plus their standard error.
    agrees: bool,
    /// The largest weight among them (the nearest record by Ward's estimate).
    nearest_weight: f64,
    /// Visibility rays cast.
    rays: u64,
}

/// A gathered sensor whose value others may take.
struct Record {
    position: DVec3,
    direction: DVec3,
    /// Where its rays left from (pushed off its surface).
    origin: DVec3,
    /// `R_i`, metres.
    reach_m: f64,
    value: Gathered,
}

/// The records, found by position: each is filed at the grid level whose cells are at least
/// its reach `a R_i`, in the (at most 8) cells that reach overlaps, so that one cell per level
/// holds every record that can cover a point.
struct Records {
    accuracy: f64,
    list: Vec<Record>,
    cells: HashMap<(u8, i64, i64, i64), Vec<u32>>,
    /// Levels in use, ascending.
    levels: Vec<u8>,
}

impl Records {
    fn new(accuracy: f64) -> Records {
        Records {
            accuracy,
            list: Vec::new(),
            cells: HashMap::new(),
            levels: Vec::new(),
        }
    }

    fn cell_size(level: u8) -> f64 {
        BASE_CELL_M * f64::from(level).exp2()
    }

    fn cell(p: DVec3, level: u8) -> (i64, i64, i64) {
        let q = (p / Self::cell_size(level)).floor();
        (q.x as i64, q.y as i64, q.z as i64)
    }

    fn insert(&mut self, record: Record) {
        let id = self.list.len() as u32;
        let radius = self.accuracy * record.reach_m;
        let level = (radius / BASE_CELL_M).log2().ceil().clamp(0.0, 63.0) as u8;
        let (lo, hi) = (
            Self::cell(record.position - DVec3::splat(radius), level),
            Self::cell(record.position + DVec3::splat(radius), level),
        );
        for x in lo.0..=hi.0 {
            for y in lo.1..=hi.1 {
                for z in lo.2..=hi.2 {
                    self.cells.entry((level, x, y, z)).or_default().push(id);
                }
            }
        }
        if let Err(at) = self.levels.binary_search(&level) {
            self.levels.insert(at, level);
        }
        self.list.push(record);
    }

    /// Records whose error estimate at `sensor` is below the accuracy and that it sees in
    /// front of them, with their weights, in filing order (not yet tested for visibility).
    fn valid<'a>(&'a self, sensor: &'a Sensor) -> impl Iterator<Item = (&'a Record, f64)> + 'a {
        self.levels.iter().flat_map(move |&level| {
            let (x, y, z) = Self::cell(sensor.position, level);
            let ids = self
                .cells
                .get(&(level, x, y, z))
                .map_or(&[][..], |v| v.as_slice());
            ids.iter().filter_map(move |&id| {
                let r = &self.list[id as usize];
                let offset = sensor.position - r.position;
                let distance = offset.length();
                // Behind the record's tangent plane (averaged with the sensor's) by more than
                // a tenth of the distance: a step or a fold between them.
                if offset.dot(r.direction + sensor.direction) < -0.2 * distance {
                    return None;
                }
                let turn = (1.0 - r.direction.dot(sensor.direction)).max(0.0).sqrt();
                let eps = distance / r.reach_m.max(f64::MIN_POSITIVE) + turn;
                (eps < self.accuracy).then(|| {
                    // A sensor on a record takes it alone (to 1e-12 of the rest).
                    (r, 1.0 / eps.max(1e-12) - 1.0 / self.accuracy)
                })
            })
        })
    }

    /// Whether the records cover `sensor`: one's error estimate there is under
    /// `COVER_SHARE` of the accuracy, and the records within the accuracy agree with the fit
    /// through them (`Fit::agrees`). The second
    /// test is what the light asks where the geometry does not: beside a desk lamp or under a
    /// sunlit patch, records a few centimetres apart differ by tens of per cent however far
    /// their rays reached, and sensors there keep gathering until the records agree. Also the
    /// visibility rays it took to know.
    fn covers(&self, sensor: &Sensor, vis: &Visibility) -> (bool, u64) {
        match self.fit(sensor, vis) {
            Some(f) => {
                let least = (1.0 / COVER_SHARE - 1.0) / self.accuracy;
                (f.nearest_weight > least && f.agrees, f.rays)
            }
            None => (false, 0),
        }
    }

    /// Inter-reflected light at `sensor` from the records covering it if they agree there,
    /// and the rays cast.
    fn interpolate(&self, sensor: &Sensor, vis: &Visibility) -> (Option<Gathered>, u64) {
        match self.fit(sensor, vis) {
            Some(f) => (f.agrees.then_some(f.value), f.rays),
            None => (None, 0),
        }
    }

    /// The records within the accuracy of `sensor` that it sees unblocked, fitted.
    ///
    /// Ward's weighted mean alone is off by the gradient times the offset of the records'
    /// centroid from the sensor, largest on the flanks of a bright patch and at the edge of a
    /// grid, where records lie more to one side; and a plane through them is off by the
    /// curvature, high wherever light falls off convexly (away from a window). Three nested
    /// weighted least-squares models about the sensor (moving least squares; Lancaster and
    /// Salkauskas 1981) are fitted at once: the mean, a value and gradient, and those with the
    /// curvature in the sensor's plane. Each is its records' values combined with effective
    /// weights `h_i`, and its noise is `sum h_i^2` times a record's variance. Per channel the
    /// richest model stands unless a simpler one differs from it by less than the noise it
    /// saves (the simpler model's bias, as the richer one sees it, against the richer one's
    /// extra variance).
    fn fit(&self, sensor: &Sensor, vis: &Visibility) -> Option<Fit> {
        let records = self.records_seen(sensor, vis)?;
        let models = models(&records);
        let richest = models.last()?;
        // Measured on 10,000 work-plane sensors against a reference of four more gathers each
        // (docs/benchmarks.md): sky light in the side office 0.94% RMS with the plane alone,
        // 0.55% with the curvature (one gather: 0.39%); the simple room's inter-reflected light
        // at draft 1.70% and 1.92% (one gather: 2.5%).
        let standard_error = records.error / records.weights;
        let chosen = chosen_models(&records, &models, richest, standard_error);
        let Nearby {
            used,
            weights,
            rays,
            nearest,
            reach,
            ..
        } = records;
        let count = used.len();
        let value_of = |c: usize, row: &[f64; BASIS]| {
            let m = &models[chosen[c]];
            dot(&m.beta[c], row, m.spec.size)
        };
        // Whether the records agree with what is shared (inter-reflected plus sky), over the
        // degrees of freedom left by the models taken: a fit through as many records as it
        // has parameters passes through them all and says nothing about how well it fits.
        let parameters = chosen
            .iter()
            .map(|&k| models[k].spec.parameters)
            .fold(1, usize::max);
        let residual = used
            .iter()
            .map(|(row, w, value)| {
                w * (value.x + value.y - value_of(0, row) - value_of(1, row)).powi(2)
            })
            .sum::<f64>()
            / weights
            * count as f64
            / (count as f64 - parameters as f64).max(0.0);
        let value = DVec2::new(value_of(0, &unit()), value_of(1, &unit()));
        let agrees = value.is_finite()
            && count > parameters
            && residual.sqrt()
                <= RESIDUAL_SHARE * value.element_sum().abs() + standard_error.length();
        Some(Fit {
            value: Gathered {
                indirect_lux: value.x,
                sky_lux: value.y,
                // The records' errors are not independent of one another's: their mean, not
                // its reduction by the count.
                standard_error_lux: standard_error.x,
                sky_standard_error_lux: standard_error.y,
                harmonic_distance_m: reach,
            },
            agrees,
            nearest_weight: nearest,
            rays,
        })
    }

    /// The records within the accuracy of `sensor` that it sees unblocked, with the normal
    /// equations of the richest model about it; `None` when none is seen.
    fn records_seen(&self, sensor: &Sensor, vis: &Visibility) -> Option<Nearby> {
        let origin = vis.offset(sensor.position, sensor.direction);
        let (t1, t2) = crate::math::tangent_frame(sensor.direction);
        // Per record: its basis row, weight, and values (inter-reflected, sky).
        let mut used: Vec<([f64; BASIS], f64, DVec2)> = Vec::new();
        let (mut weights, mut error, mut rays, mut nearest) = (0.0, DVec2::ZERO, 0u64, 0.0f64);
        let mut reach = f64::INFINITY;
        let mut normal = [[0.0; BASIS]; BASIS];
        let mut right = [[0.0; BASIS]; 2];
        for (r, w) in self.valid(sensor) {
            rays += 1;
            if vis.occluded(r.origin, origin) {
                continue;
            }
            let row = basis(r.position - sensor.position, t1, t2);
            let value = DVec2::new(r.value.indirect_lux, r.value.sky_lux);
            for i in 0..BASIS {
                for j in 0..BASIS {
                    normal[i][j] += w * row[i] * row[j];
                }
                right[0][i] += w * row[i] * value.x;
                right[1][i] += w * row[i] * value.y;
            }
            weights += w;
            error += w * DVec2::new(r.value.standard_error_lux, r.value.sky_standard_error_lux);
            nearest = nearest.max(w);
            reach = reach.min(r.reach_m);
            used.push((row, w, value));
        }
        if weights <= 0.0 {
            return None;
        }
        Some(Nearby {
            used,
            weights,
            error,
            rays,
            nearest,
            reach,
            normal,
            right,
        })
    }
}

/// The records a sensor sees, which its fit is made from, and their weighted normal
/// equations.
struct Nearby {
    /// Per record: its basis row, weight, and values (inter-reflected, sky).
    used: Vec<([f64; BASIS], f64, DVec2)>,
    /// Sum of the weights.
    weights: f64,
    /// Weighted sum of the records' standard errors (inter-reflected, sky).
    error: DVec2,
    /// Visibility rays cast.
    rays: u64,
    /// The largest weight.
    nearest: f64,
    /// The least reach of the records used, metres.
    reach: f64,
    normal: [[f64; BASIS]; BASIS],
    right: [[f64; BASIS]; 2],
}

/// The models the records can carry, simplest first: the quadratic one needs a few more
/// records than its six in-plane terms.
fn models(records: &Nearby) -> Vec<Model> {
    let mut normal = records.normal;
    // Records in a plane or on a line leave some terms undetermined (the gradient along the
    // normal of a work plane); a small ridge per block keeps the system definite and leaves
    // those terms zero, which a sensor in the same plane does not see.
    for block in [1..4, 4..BASIS] {
        let spread = block.clone().map(|k| normal[k][k]).sum::<f64>() / block.len() as f64;
        for k in block {
            normal[k][k] += 1e-6 * spread + 1e-300;
        }
    }
    let factor = Cholesky::new(&normal);
    let count = records.used.len();
    MODELS
        .iter()
        .filter(|m| m.size <= factor.rank && (m.size == 1 || count >= m.needs))
        .map(|m| {
            let u = factor.solve(m.size, &unit());
            let noise = records
                .used
                .iter()
                .map(|(row, w, _)| (w * dot(&u, row, m.size)).powi(2))
                .sum::<f64>();
            let beta = [0, 1].map(|c| factor.solve(m.size, &records.right[c]));
            Model {
                spec: *m,
                noise,
                beta,
            }
        })
        .collect()
}

/// Per channel, the model taken: the richest unless a simpler one differs from it by less
/// than the noise it saves.
fn chosen_models(
    records: &Nearby,
    models: &[Model],
    richest: &Model,
    standard_error: DVec2,
) -> [usize; 2] {
    let mut chosen = [models.len() - 1; 2];
    for (c, pick) in chosen.iter_mut().enumerate() {
        // A record's variance: the smaller of its standard error (which, computed as if the
        // rays were independent, overstates the error of their low-discrepancy sequence about
        // fourfold: 2.3% against 0.5% measured for the side office's sky light) and the
        // records' scatter about the richest model, which bounds it from the data.
        let scatter = scatter(
            &records.used,
            records.weights,
            |row| dot(&richest.beta[c], row, richest.spec.size),
            c,
            richest.spec.parameters,
        );
        let variance = standard_error[c].powi(2).min(scatter);
        for simpler in (0..*pick).rev() {
            let (rich, simple) = (&models[*pick], &models[simpler]);
            let saved = (rich.noise - simple.noise) * variance;
            // A model with over `MAX_NOISE` times the mean's variance extrapolates (a sensor
            // at a grid's corner, every record in one quadrant): it is not trusted whatever
            // its scatter says.
            let wild = rich.noise > MAX_NOISE * models[0].noise;
            if wild || (rich.beta[c][0] - simple.beta[c][0]).powi(2) <= saved {
                *pick = simpler;
            }
        }
    }
    chosen
}

/// Terms of the fits about a sensor, for a record at offset `d`: 1, the offset, and the
/// quadratic terms in the sensor's plane (`t1`, `t2`).
const BASIS: usize = 7;

fn basis(d: DVec3, t1: DVec3, t2: DVec3) -> [f64; BASIS] {
    let (u, v) = (d.dot(t1), d.dot(t2));
    [1.0, d.x, d.y, d.z, u * u, u * v, v * v]
}

fn unit() -> [f64; BASIS] {
    let mut e = [0.0; BASIS];
    e[0] = 1.0;
    e
}

fn dot(a: &[f64; BASIS], b: &[f64; BASIS], size: usize) -> f64 {
    (0..size).map(|k| a[k] * b[k]).sum()
}

/// One of the nested models: its leading basis terms, the terms a sensor in a plane sees,
/// and the records it needs.
#[derive(Clone, Copy)]
struct ModelSpec {
    size: usize,
    parameters: usize,
    needs: usize,
}

const MODELS: [ModelSpec; 3] = [
    ModelSpec {
        size: 1,
        parameters: 1,
        needs: 1,
    },
    ModelSpec {
        size: 4,
        parameters: 3,
        needs: 2,
    },
    ModelSpec {
        size: BASIS,
        parameters: 6,
        needs: 10,
    },
];

struct Model {
    spec: ModelSpec,
    /// `sum h_i^2`: the model's variance over a record's.
    noise: f64,
    /// Coefficients per channel.
    beta: [[f64; BASIS]; 2],
}

/// Weighted scatter of channel `c` about `model`, over the degrees of freedom left.
fn scatter(
    used: &[([f64; BASIS], f64, DVec2)],
    weights: f64,
    model: impl Fn(&[f64; BASIS]) -> f64,
    c: usize,
    parameters: usize,
) -> f64 {
    if used.len() <= parameters {
        return f64::INFINITY;
    }
    used.iter()
        .map(|(row, w, value)| w * (value[c] - model(row)).powi(2))
        .sum::<f64>()
        / weights
        * used.len() as f64
        / (used.len() - parameters) as f64
}

/// The Cholesky factor of a symmetric matrix; its leading `k x k` block is the factor of the
/// matrix's leading block, so one factor serves every nested model. `rank`: how many leading
/// pivots came out positive.
struct Cholesky {
    l: [[f64; BASIS]; BASIS],
    rank: usize,
}

impl Cholesky {
    fn new(a: &[[f64; BASIS]; BASIS]) -> Cholesky {
        let mut l = [[0.0; BASIS]; BASIS];
        for j in 0..BASIS {
            let d = a[j][j] - (0..j).map(|k| l[j][k] * l[j][k]).sum::<f64>();
            // Negated on purpose: NaN fails the comparison and is refused too (docs/decisions.md).
            #[allow(clippy::neg_cmp_op_on_partial_ord)]
            if !(d > 1e-12 * a[j][j].abs()) || !d.is_finite() {
                return Cholesky { l, rank: j };
            }
            l[j][j] = d.sqrt();
            for i in j + 1..BASIS {
                l[i][j] = (a[i][j] - (0..j).map(|k| l[i][k] * l[j][k]).sum::<f64>()) / l[j][j];
            }
        }
        Cholesky { l, rank: BASIS }
    }

    /// `x` with `A_size x = b` on the leading block (the rest 0).
    fn solve(&self, size: usize, b: &[f64; BASIS]) -> [f64; BASIS] {
        let mut y = [0.0; BASIS];
        for i in 0..size {
            y[i] = (b[i] - (0..i).map(|k| self.l[i][k] * y[k]).sum::<f64>()) / self.l[i][i];
        }
        let mut x = [0.0; BASIS];
        for i in (0..size).rev() {
            x[i] = (y[i] - (i + 1..size).map(|k| self.l[k][i] * x[k]).sum::<f64>()) / self.l[i][i];
        }
        x
    }
}
