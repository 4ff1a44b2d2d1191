//! The processes one run is spread over: one in the default build, or the ranks of an MPI job
//! (cargo feature `mpi`, `mpirun -n N lambert ...`, through the `mpi` crate over the system's
//! MPI library).
//!
//! Every rank runs the same command on the same inputs, so every rank takes the same path
//! through the code. Work that is independent per item (an element's sky coefficients, a
//! block of the annual sources, a sensor, an hour, a baked vertex) is split by `map_rows`:
//! each rank computes one contiguous share of the items, in parallel on its own threads, and
//! every rank then holds all the items in order (an all-gather). An item is computed from its
//! index alone (its seeds are keyed by it), so the result does not depend on how the items
//! were split: the outputs are bit-identical to one process's. Rank 0 alone writes files
//! (`io::Outputs` stages nothing on the others), and `agree` makes a failure on any rank the
//! failure of all, with the lowest failing rank's message.

use std::ops::Range;

/// Items that travel between ranks as they are in memory.
#[cfg(not(feature = "mpi"))]
pub trait Plain: Copy + Default + Send + Sync + 'static {}
#[cfg(feature = "mpi")]
pub trait Plain: Copy + Default + Send + Sync + 'static + mpi::datatype::Equivalence {}
impl Plain for f32 {}
impl Plain for f64 {}
impl Plain for u32 {}
impl Plain for u64 {}

/// This process's rank and the number of ranks (0 and 1 without MPI).
pub fn rank() -> usize {
    imp::rank()
}

pub fn size() -> usize {
    imp::size()
}

/// The rank that reads the outputs' places and writes them.
pub fn is_root() -> bool {
    rank() == 0
}

/// Rank `r`'s share of `n` items: a contiguous range, the same on every rank.
pub fn share_of(r: usize, ranks: usize, n: usize) -> Range<usize> {
    (n * r / ranks)..(n * (r + 1) / ranks)
}

/// `f(i, row)` for every item `i` of `0..n` (writing its `width` values into `row` and
/// returning the rays it cast), this rank's share on its threads; every rank gets all rows,
/// in order, and the rays of all.
pub fn map_rows<T, F>(n: usize, width: usize, f: F) -> (Vec<T>, u64)
where
    T: Plain,
    F: Fn(usize, &mut [T]) -> u64 + Sync,
{
    use rayon::prelude::*;
    let mine = share_of(rank(), size(), n);
    let mut local = vec![T::default(); mine.len() * width];
    let rays: u64 = if width == 0 {
        mine.clone().into_par_iter().map(|i| f(i, &mut [])).sum()
    } else {
        local
            .par_chunks_mut(width)
            .enumerate()
            .map(|(k, row)| f(mine.start + k, row))
            .sum()
    };
    let counts: Vec<usize> = (0..size())
        .map(|r| share_of(r, size(), n).len() * width)
        .collect();
    (imp::all_gather(local, &counts), imp::sum(rays))
}

/// Every rank's `local` items, one after the other in rank order, on every rank (each rank
/// may hold a different number).
pub fn all_gather_var<T: Plain>(local: Vec<T>) -> Vec<T> {
    if size() == 1 {
        return local;
    }
    let lengths = imp::all_gather(vec![local.len() as u64], &vec![1; size()]);
    let counts: Vec<usize> = lengths.iter().map(|&c| c as usize).collect();
    imp::all_gather(local, &counts)
}

/// The sum of every rank's `v`.
pub fn sum_u64(v: u64) -> u64 {
    imp::sum(v)
}

/// One outcome for all ranks, called by every rank at the same point: `Ok` if every rank's
/// `result` is, else the error of the lowest rank that failed (its message, on every rank).
///
/// # Errors
/// Some rank failed.
pub fn agree<T>(result: anyhow::Result<T>) -> anyhow::Result<T> {
    agree_with(result, one_line, |text| anyhow::anyhow!(text))
}

/// `agree` for any error type: `text` says an error on one line, `elsewhere` makes this
/// rank's error of another rank's text.
///
/// # Errors
/// Some rank failed.
pub fn agree_with<T, E>(
    result: Result<T, E>,
    text: impl Fn(&E) -> String,
    elsewhere: impl FnOnce(String) -> E,
) -> Result<T, E> {
    if size() == 1 {
        return result;
    }
    let message = result.as_ref().err().map(text);
    match (imp::first_failure(message), result) {
        (None, result) => result,
        (Some(_), Err(e)) => Err(e),
        (Some((_, text)), Ok(_)) => Err(elsewhere(text)),
    }
}

/// An error and its causes on one line, each cause once (an I/O error's text is often part of
/// the message that wraps it).
pub fn one_line(e: &anyhow::Error) -> String {
    let mut line = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        if line.contains(&text) {
            continue;
        }
        if !line.is_empty() {
            line.push_str(": ");
        }
        line.push_str(&text);
    }
    line
}

/// Worker threads for this rank when none are asked for: the machine's cores over the ranks
/// on it (Open MPI's `OMPI_COMM_WORLD_LOCAL_SIZE`), at least 1; 0 (all cores) when alone.
pub fn threads_per_rank() -> usize {
    let local = std::env::var("OMPI_COMM_WORLD_LOCAL_SIZE")
        .ok()
        .and_then(|v| v.parse::<usize>().ok())
        .unwrap_or(1);
    if size() == 1 || local <= 1 {
        return 0;
    }
    let cores = std::thread::available_parallelism().map_or(1, |c| c.get());
    (cores / local).max(1)
}

/// Start MPI when this process was launched as an MPI rank (`mpirun`, feature `mpi`); a plain
/// start runs alone. Keep the guard until the end: dropping it finalises MPI.
pub fn init() -> Guard {
    imp::init()
}

pub use imp::Guard;

#[cfg(not(feature = "mpi"))]
mod imp {
    pub struct Guard;

    pub fn init() -> Guard {
        Guard
    }

    pub fn rank() -> usize {
        0
    }

    pub fn size() -> usize {
        1
    }

    pub fn all_gather<T: Copy>(local: Vec<T>, _counts: &[usize]) -> Vec<T> {
        local
    }

    pub fn sum(v: u64) -> u64 {
        v
    }

    pub fn first_failure(message: Option<String>) -> Option<(usize, String)> {
        message.map(|m| (0, m))
    }
}

#[cfg(feature = "mpi")]
mod imp {
    use mpi::collective::SystemOperation;
    use mpi::datatype::PartitionMut;
    use mpi::topology::{Communicator, SimpleCommunicator};
    use mpi::traits::*;
    use std::sync::OnceLock;

    /// Rank and size, known once MPI started (or 0 and 1 when it did not).
    static WORLD: OnceLock<(usize, usize)> = OnceLock::new();

    /// Finalises MPI when dropped.
    pub struct Guard(#[allow(dead_code)] Option<mpi::environment::Universe>);

    /// Launched by an MPI launcher: Open MPI's and the PMI/PMIx variables.
    fn launched_as_rank() -> bool {
        ["OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK"]
            .iter()
            .any(|v| std::env::var_os(v).is_some())
    }

    pub fn init() -> Guard {
        if !launched_as_rank() {
            let _ = WORLD.set((0, 1));
            return Guard(None);
        }
        // Funneled: rayon's threads compute, only the main thread calls MPI.
        match mpi::initialize_with_threading(mpi::Threading::Funneled) {
            Some((universe, _)) => {
                let world = universe.world();
                let _ = WORLD.set((world.rank() as usize, world.size() as usize));
                Guard(Some(universe))
            }
            None => {
                let _ = WORLD.set((0, 1));
                Guard(None)
            }
        }
    }

    fn world() -> Option<SimpleCommunicator> {
        (size() > 1).then(SimpleCommunicator::world)
    }

    pub fn rank() -> usize {
        WORLD.get().map_or(0, |w| w.0)
    }

    pub fn size() -> usize {
        WORLD.get().map_or(1, |w| w.1)
    }

    pub fn all_gather<T: super::Plain>(local: Vec<T>, counts: &[usize]) -> Vec<T> {
        let Some(world) = world() else {
            return local;
        };
        let total: usize = counts.iter().sum();
        // MPI counts are C ints: a share over 2^31 items must be sent in parts (not needed
        // below 8 GB of f32 a gather).
        assert!(
            total < i32::MAX as usize,
            "a gather of {total} items is more than MPI counts"
        );
        let mut all = vec![T::default(); total];
        let counts_i: Vec<i32> = counts.iter().map(|&c| c as i32).collect();
        let displs: Vec<i32> = counts_i
            .iter()
            .scan(0i32, |acc, &c| {
                let d = *acc;
                *acc += c;
                Some(d)
            })
            .collect();
        {
            let mut partition = PartitionMut::new(&mut all[..], counts_i, &displs[..]);
            world.all_gather_varcount_into(&local[..], &mut partition);
        }
        all
    }

    pub fn sum(v: u64) -> u64 {
        let Some(world) = world() else { return v };
        let mut out = 0u64;
        world.all_reduce_into(&v, &mut out, SystemOperation::sum());
        out
    }

    pub fn first_failure(message: Option<String>) -> Option<(usize, String)> {
        let Some(world) = world() else {
            return message.map(|m| (0, m));
        };
        let me = if message.is_some() {
            rank() as u64
        } else {
            u64::MAX
        };
        let mut first = u64::MAX;
        world.all_reduce_into(&me, &mut first, SystemOperation::min());
        if first == u64::MAX {
            return None;
        }
        let root = world.process_at_rank(first as i32);
        let mut bytes = message.unwrap_or_default().into_bytes();
        let mut length = bytes.len() as u64;
        root.broadcast_into(&mut length);
        bytes.resize(length as usize, 0);
        root.broadcast_into(&mut bytes[..]);
        Some((first as usize, String::from_utf8_lossy(&bytes).into_owned()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shares_cover_the_items_once_in_order() {
        for ranks in 1..6 {
            for n in [0, 1, 2, 7, 100] {
                let mut next = 0;
                for r in 0..ranks {
                    let s = share_of(r, ranks, n);
                    assert_eq!(s.start, next);
                    next = s.end;
                }
                assert_eq!(next, n);
            }
        }
    }
}
