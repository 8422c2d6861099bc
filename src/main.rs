//! The `shoal` command line: the flags in `cli/args.rs`, one module per command under `cli/`.
//! Exit codes: 0 pass, 1 a violation or failed bound, 2 bad input, 130 interrupted.

use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use clap::Parser;

mod cli;

use cli::args::{Cli, Command};

/// Exit code of a process whose stdout was closed (`shoal check … | head`): 128 + SIGPIPE, what
/// a shell reports for a tool that SIGPIPE ended.
const EXIT_BROKEN_PIPE: i32 = 141;

fn main() -> ExitCode {
    // println! panics when its reader has gone; end quietly as a Unix tool does instead (what
    // the command wrote to files is complete by then: the printout comes last).
    let default_hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let payload = info.payload();
        let msg = payload.downcast_ref::<String>().map(String::as_str).or(payload.downcast_ref::<&str>().copied());
        if msg.is_some_and(|m| m.starts_with("failed printing to stdout") && m.contains("Broken pipe")) {
            std::process::exit(EXIT_BROKEN_PIPE);
        }
        default_hook(info);
    }));
    let args = Cli::parse();
    let interrupt = Arc::new(AtomicBool::new(false));
    {
        let flag = interrupt.clone();
        // The commands that watch the flag stop at their next step and still write what they
        // have; a second signal ends the process at once (the last summary checkpoint
        // remains). The others (validate, model, plot, compare, schema) end at the first.
        let watches = matches!(
            args.command,
            Command::Run(_) | Command::Render(_) | Command::Check(_) | Command::Sweep(_) | Command::SweepTask(_)
        );
        let _ = ctrlc::set_handler(move || {
            if !watches || flag.swap(true, Ordering::SeqCst) {
                std::process::exit(i32::from(cli::EXIT_INTERRUPTED));
            }
        });
    }
    let code = match args.command {
        Command::Run(a) => cli::run::run(a, interrupt),
        Command::Render(a) => cli::video::render(a, interrupt),
        Command::Check(a) => cli::check::check(a, interrupt),
        Command::Sweep(a) => cli::sweep::sweep(a, interrupt),
        Command::SweepTask(a) => cli::cluster::task(a, interrupt),
        Command::SweepCollect(a) => Ok(cli::cluster::collect(a)),
        Command::Plot(a) => Ok(cli::files::plot(a)),
        Command::Compare(a) => cli::compare::compare(a),
        Command::Validate(a) => Ok(cli::files::validate(a)),
        Command::Model(a) => Ok(cli::model::model(a)),
        Command::Maneuver(a) => Ok(cli::maneuver::maneuver(a)),
        Command::Schema(a) => Ok(cli::files::schema(a)),
    };
    match code {
        Ok(c) => ExitCode::from(c),
        Err(e) => {
            eprintln!("error: {}", cli::chain(&e));
            ExitCode::from(cli::EXIT_BAD_INPUT)
        }
    }
}
