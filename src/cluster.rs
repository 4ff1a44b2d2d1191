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
//!
//! Work that is independent as a whole (a study's cases) runs side by side: `in_parts` splits
//! the ranks into parts of consecutive ranks, and inside it "the ranks" of `rank`, `size`,
//! `map_rows` and `agree` are the part's. A part's results reach rank 0 with `send_to_root`.

use std::ops::Range;

/// Items that travel between ranks as they are in memory.
#[cfg(not(feature = "mpi"))]
pub trait Plain: Copy + Default + Send + Sync + 'static {}
/// Items that travel between ranks as they are in memory (MPI datatypes).
#[cfg(feature = "mpi")]
pub trait Plain: Copy + Default + Send + Sync + 'static + mpi::datatype::Equivalence {}
impl Plain for f32 {}
impl Plain for f64 {}
impl Plain for u32 {}
impl Plain for u64 {}
impl Plain for u8 {}

/// This process's rank among the ranks that share the work in hand, and their number (0 and
/// 1 without MPI). That is the whole run, or this rank's part inside `in_parts`.
pub fn rank() -> usize {
    imp::rank()
}

/// The number of ranks that share the work in hand (1 without MPI).
pub fn size() -> usize {
    imp::size()
}

/// The ranks of the whole run, also inside `in_parts` (1 without MPI).
pub fn run_size() -> usize {
    imp::world_size()
}

/// The rank that reads the outputs' places and writes them: rank 0 of the whole run, also
/// inside `in_parts`.
pub fn is_root() -> bool {
    imp::world_rank() == 0
}

/// The part of `parts` that rank `r` of `ranks` is in: part `j` holds the consecutive ranks
/// `share_of(j, parts, ranks)`.
pub fn part_of(r: usize, ranks: usize, parts: usize) -> usize {
    (0..parts)
        .find(|&j| share_of(j, parts, ranks).contains(&r))
        .unwrap_or(0)
}

/// Split the ranks in hand into `parts` parts of consecutive ranks (at most one a rank) and
/// run `f(part)` with this rank's part as the ranks in hand: inside, `rank`, `size`,
/// `map_rows` and `agree` span the part only, so the parts work side by side. Every rank in
/// hand calls it at the same point.
pub fn in_parts<R>(parts: usize, f: impl FnOnce(usize) -> R) -> R {
    let parts = parts.clamp(1, size());
    imp::in_part(part_of(rank(), size(), parts), parts, f)
}

/// Rank 0 of the ranks in hand runs `read` (an input file read whole); every rank gets the
/// bytes it read, or its error's text. Rank 0 alone reads the inputs: the other ranks need
/// neither the files nor the file system's time, and they all work on the very same bytes.
/// Every rank in hand calls it at the same point.
///
/// # Errors
/// `read` failed on rank 0: its text.
pub fn read_at_root(read: impl FnOnce() -> Result<Vec<u8>, String>) -> Result<Vec<u8>, String> {
    if size() == 1 {
        return read();
    }
    let mine = (rank() == 0).then(read);
    imp::broadcast_from_root(mine)
}

/// Send `bytes` to rank 0 of the ranks in hand, which takes them with `receive_at_root`
/// (point to point, in parts of at most 1 GiB, so that no count passes MPI's C int).
pub fn send_to_root(bytes: &[u8]) {
    imp::send_to_root(bytes);
}

/// The bytes rank `from` sends with `send_to_root`, in the order it sent them.
pub fn receive_at_root(from: usize) -> Vec<u8> {
    imp::receive_at_root(from)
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

/// The least of every rank's `v`.
pub fn min_u64(v: u64) -> u64 {
    imp::min(v)
}

/// One outcome for all ranks in hand, called by every one of them at the same point: `Ok` if
/// every rank's `result` is, else the error of the lowest rank that failed (its message, on
/// every rank).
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
    // Every rank says the first failure, also a rank that failed otherwise (a memory check
    // reads each rank's own resident memory): one line on all.
    match (imp::first_failure(message), result) {
        (None, result) => result,
        (Some((first, _)), Err(e)) if first == rank() => Err(e),
        (Some((_, text)), _) => Err(elsewhere(text)),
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
    /// Holds the process's part in the run for as long as it lives (nothing without MPI).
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

    pub fn world_rank() -> usize {
        0
    }

    pub fn world_size() -> usize {
        1
    }

    pub fn in_part<R>(part: usize, _parts: usize, f: impl FnOnce(usize) -> R) -> R {
        f(part)
    }

    pub fn send_to_root(_bytes: &[u8]) {
        unreachable!("one process is its own root: nothing is sent");
    }

    pub fn receive_at_root(_from: usize) -> Vec<u8> {
        unreachable!("one process is its own root: nothing is received");
    }

    pub fn broadcast_from_root(mine: Option<Result<Vec<u8>, String>>) -> Result<Vec<u8>, String> {
        mine.unwrap_or_else(|| Err("no rank read the input".into()))
    }

    pub fn all_gather<T: Copy>(local: Vec<T>, _counts: &[usize]) -> Vec<T> {
        local
    }

    pub fn sum(v: u64) -> u64 {
        v
    }

    pub fn min(v: u64) -> u64 {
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
    use mpi::topology::Color;
    use mpi::topology::{Communicator, SimpleCommunicator};
    use mpi::traits::*;
    use std::cell::RefCell;
    use std::sync::{Mutex, OnceLock};

    /// Rank and size, known once MPI started (or 0 and 1 when it did not).
    static WORLD: OnceLock<(usize, usize)> = OnceLock::new();

    /// Inside `in_part`: this rank's rank in its part and the part's size (read from any
    /// thread), and the part's communicator (used by the main thread alone, which alone calls
    /// MPI).
    static PART: Mutex<Option<(usize, usize)>> = Mutex::new(None);
    thread_local! {
        static COMM: RefCell<Option<SimpleCommunicator>> = const { RefCell::new(None) };
    }

    /// Messages of `send_to_root` carry at most this many bytes each.
    const PIECE: usize = 1 << 30;

    /// Finalises MPI when dropped.
    pub struct Guard(Option<mpi::environment::Universe>);

    impl Drop for Guard {
        /// Every rank has said how its run ended before any rank leaves: mpirun stops the
        /// whole job as soon as one rank exits non-zero, and a rank stopped while still on its
        /// way to its error line would not say it. (MPI_Finalize is collective, but the
        /// standard does not require it to wait for the other ranks the way a barrier does.)
        /// Not while a panic unwinds: the other ranks may be waiting in another collective,
        /// and the barrier would hang the run instead of letting the rank's exit stop it. The
        /// universe, dropped after this, finalises MPI.
        fn drop(&mut self) {
            if let Some(universe) = &self.0 {
                if !std::thread::panicking() {
                    universe.world().barrier();
                }
            }
        }
    }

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

    /// `f` on the communicator of the ranks in hand; `None` when this rank is alone.
    fn with_comm<R>(f: impl FnOnce(&SimpleCommunicator) -> R) -> Option<R> {
        if size() == 1 {
            return None;
        }
        COMM.with(|c| match &*c.borrow() {
            Some(part) => Some(f(part)),
            None => Some(f(&SimpleCommunicator::world())),
        })
    }

    fn in_hand() -> (usize, usize) {
        let part = *PART.lock().unwrap_or_else(|e| e.into_inner());
        part.unwrap_or_else(|| *WORLD.get().unwrap_or(&(0, 1)))
    }

    pub fn rank() -> usize {
        in_hand().0
    }

    pub fn size() -> usize {
        in_hand().1
    }

    pub fn world_rank() -> usize {
        WORLD.get().map_or(0, |w| w.0)
    }

    pub fn world_size() -> usize {
        WORLD.get().map_or(1, |w| w.1)
    }

    pub fn in_part<R>(part: usize, parts: usize, f: impl FnOnce(usize) -> R) -> R {
        let (r, n) = in_hand();
        let share = super::share_of(part, parts, n);
        // Collective over the ranks in hand; the key (0 for all) keeps their order.
        let comm = with_comm(|c| c.split_by_color(Color::with_value(part as i32))).flatten();
        let outer_comm = COMM.with(|c| c.replace(comm));
        let outer_part = PART
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .replace((r - share.start, share.len()));
        let out = f(part);
        *PART.lock().unwrap_or_else(|e| e.into_inner()) = outer_part;
        COMM.with(|c| c.replace(outer_comm));
        out
    }

    pub fn send_to_root(bytes: &[u8]) {
        with_comm(|c| {
            let root = c.process_at_rank(0);
            root.send(&(bytes.len() as u64));
            for piece in bytes.chunks(PIECE) {
                root.send(piece);
            }
        });
    }

    pub fn broadcast_from_root(mine: Option<Result<Vec<u8>, String>>) -> Result<Vec<u8>, String> {
        let out = with_comm(|c| {
            let root = c.process_at_rank(0);
            // [0 for bytes, 1 for an error's text; its length], then the payload in pieces.
            let (mut head, mut payload) = match mine {
                Some(Ok(bytes)) => ([0u64, bytes.len() as u64], bytes),
                Some(Err(text)) => ([1u64, text.len() as u64], text.into_bytes()),
                None => ([0u64; 2], Vec::new()),
            };
            root.broadcast_into(&mut head[..]);
            payload.resize(head[1] as usize, 0);
            for piece in payload.chunks_mut(PIECE) {
                root.broadcast_into(piece);
            }
            match head[0] {
                0 => Ok(payload),
                _ => Err(String::from_utf8_lossy(&payload).into_owned()),
            }
        });
        out.unwrap_or_else(|| Err("no rank read the input".into()))
    }

    pub fn receive_at_root(from: usize) -> Vec<u8> {
        with_comm(|c| {
            let source = c.process_at_rank(from as i32);
            let (length, _) = source.receive::<u64>();
            let mut bytes = vec![0u8; length as usize];
            for piece in bytes.chunks_mut(PIECE) {
                source.receive_into(piece);
            }
            bytes
        })
        .unwrap_or_default()
    }

    pub fn all_gather<T: super::Plain>(local: Vec<T>, counts: &[usize]) -> Vec<T> {
        if size() == 1 {
            return local;
        }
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
        with_comm(|c| {
            let mut partition = PartitionMut::new(&mut all[..], counts_i, &displs[..]);
            c.all_gather_varcount_into(&local[..], &mut partition);
        });
        all
    }

    pub fn sum(v: u64) -> u64 {
        reduce(v, SystemOperation::sum())
    }

    pub fn min(v: u64) -> u64 {
        reduce(v, SystemOperation::min())
    }

    fn reduce(v: u64, op: SystemOperation) -> u64 {
        with_comm(|c| {
            let mut out = 0u64;
            c.all_reduce_into(&v, &mut out, op);
            out
        })
        .unwrap_or(v)
    }

    pub fn first_failure(message: Option<String>) -> Option<(usize, String)> {
        with_comm(|c| failure_on(c, message.clone())).unwrap_or_else(|| message.map(|m| (0, m)))
    }

    fn failure_on(world: &SimpleCommunicator, message: Option<String>) -> Option<(usize, String)> {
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
