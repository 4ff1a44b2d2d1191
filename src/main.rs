//! The `lambert` command: parse the arguments and hand them to their command's module in
//! `cli/`; print an error as one line and exit 2 (0 on success). SIGINT, SIGTERM and SIGHUP
//! remove the run's temporary files before the process exits, so that an interrupted run
//! leaves every earlier output as it was.

mod cli;

use clap::Parser;
use cli::{Cli, Command};

fn main() {
    watch_signals();
    let code = {
        // Under `mpirun` (feature `mpi`) every rank runs the command; MPI is finalised at the
        // end of this block, before the exit.
        let _ranks = lambert::cluster::init();
        let result = match Cli::parse().command {
            Command::Bake(args) => cli::bake::run(args),
            Command::Render(args) => cli::render::run(args),
            Command::Study(args) => cli::study::run(args),
            Command::Glare(args) => cli::glare::run(args),
            Command::Relight(args) => cli::relight::run(args),
            Command::View(args) => cli::view::run(args),
        };
        // One outcome for every rank: a rank that failed fails them all, with its error.
        let code = match lambert::cluster::agree(result) {
            Ok(()) => 0,
            Err(e) => {
                // One write of the whole line: under mpirun the ranks' lines must not interleave
                // (a pipe keeps a write of under 4 KB whole).
                use std::io::Write;
                let line = format!("error: {}\n", lambert::cluster::one_line(&e));
                let _ = std::io::stderr().lock().write_all(line.as_bytes());
                2
            }
        };
        DONE.store(code, std::sync::atomic::Ordering::SeqCst);
        code
    };
    std::process::exit(code);
}

/// The exit code once the run has ended and said so (-1 before).
static DONE: std::sync::atomic::AtomicI32 = std::sync::atomic::AtomicI32::new(-1);

/// Block the termination signals in this thread before any other starts (threads inherit the
/// mask), and take them in one thread of their own with `sigwait`: no code runs in a signal
/// handler, so removing files and printing are safe there.
fn watch_signals() {
    // SAFETY: plain libc calls on a sigset_t owned here; pthread_sigmask changes only this
    // thread's mask, and sigwait blocks the watcher thread.
    unsafe {
        let mut set: libc::sigset_t = std::mem::zeroed();
        libc::sigemptyset(&mut set);
        for s in [libc::SIGINT, libc::SIGTERM, libc::SIGHUP] {
            libc::sigaddset(&mut set, s);
        }
        if libc::pthread_sigmask(libc::SIG_BLOCK, &set, std::ptr::null_mut()) != 0 {
            return;
        }
        let watched = set;
        std::thread::spawn(move || {
            let mut signal: libc::c_int = 0;
            if libc::sigwait(&watched, &mut signal) == 0 {
                lambert::io::remove_temporaries();
                // The run has said how it ended and is on its way out (mpirun stops the other
                // ranks as soon as one exits with an error): nothing more to say.
                let done = DONE.load(std::sync::atomic::Ordering::SeqCst);
                if done < 0 {
                    eprintln!(
                        "error: interrupted (signal {signal}); its temporary files are removed"
                    );
                    std::process::exit(128 + signal);
                }
                std::process::exit(done);
            }
        });
    }
}

#[cfg(test)]
mod tests {
    use super::Cli;
    use clap::CommandFactory;

    /// Every option of every command says what it does (`--help`).
    #[test]
    fn every_option_has_help() {
        let cli = Cli::command();
        let mut missing = Vec::new();
        for command in cli.get_subcommands() {
            for arg in command.get_arguments() {
                let id = arg.get_id().as_str();
                if arg.get_help().is_none() && id != "help" && id != "version" {
                    missing.push(format!("{} --{id}", command.get_name()));
                }
            }
        }
        assert!(missing.is_empty(), "options without help: {missing:?}");
    }
}
