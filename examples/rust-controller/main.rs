//! The paper's consensus law as an external controller: it connects to a running `shoal run
//! --controller external` by its run id, rebuilds the law from what the run publishes (graph,
//! weights, offsets, obstacles with the law's radii), and answers every state with velocity
//! commands for the vehicles it flies. Run as an observer (`--observe`) it only reads.
//!
//!     shoal run scenarios/fleet-5-bluerov2-hull-aware.toml --controller external --run-id demo &
//!     shoal-rust-controller --run-id demo
//!
//! `--echo` answers zero velocities without running the law (the round-trip benchmark).
//! `--fault KIND@TICK` misbehaves on purpose, for the bridge's fault tests: `hang` stops
//! answering (and sleeps), `nan` sends a NaN velocity once, `stale` stamps one answer with the
//! previous tick, `exit` leaves cleanly, `abort` dies without cleanup.

use std::process::ExitCode;
use std::time::Duration;

use shoal::core::Vec3;
use shoal::sim::external::Command;
use shoal_bridge::Client;

struct Args {
    run_id: String,
    wait: Duration,
    observe: bool,
    echo: bool,
    fault: Option<(String, u64)>,
    verbose: bool,
}

fn parse() -> Result<Args, String> {
    let mut a = Args {
        run_id: String::new(),
        wait: Duration::from_secs(30),
        observe: false,
        echo: false,
        fault: None,
        verbose: false,
    };
    let mut it = std::env::args().skip(1);
    while let Some(arg) = it.next() {
        match arg.as_str() {
            "--run-id" => a.run_id = it.next().ok_or("--run-id needs a value")?,
            "--wait-s" => {
                let s: f64 = it.next().and_then(|v| v.parse().ok()).ok_or("--wait-s needs seconds")?;
                a.wait = Duration::try_from_secs_f64(s).map_err(|e| format!("--wait-s: {e}"))?;
            }
            "--observe" => a.observe = true,
            "--echo" => a.echo = true,
            "--verbose" => a.verbose = true,
            "--fault" => {
                let f = it.next().ok_or("--fault needs KIND@TICK")?;
                let (k, t) = f.split_once('@').ok_or("--fault needs KIND@TICK")?;
                let t: u64 = t.parse().map_err(|_| format!("--fault {f}: bad tick"))?;
                if !["hang", "nan", "stale", "exit", "abort"].contains(&k) {
                    return Err(format!("--fault {f}: kinds are hang, nan, stale, exit, abort"));
                }
                a.fault = Some((k.to_string(), t));
            }
            "-h" | "--help" => {
                return Err(
                    "usage: shoal-rust-controller --run-id ID [--wait-s S] [--observe] [--echo] [--verbose] [--fault KIND@TICK]"
                        .into(),
                );
            }
            other => return Err(format!("unknown argument {other}")),
        }
    }
    if a.run_id.is_empty() {
        return Err("--run-id ID is required (shoal run prints it)".into());
    }
    Ok(a)
}

fn main() -> ExitCode {
    let args = match parse() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::from(2);
        }
    };
    match run(&args) {
        Ok(ticks) => {
            if args.verbose {
                eprintln!("run {} ended after {ticks} ticks", args.run_id);
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            // Each error says its cause in its own message (and keeps it as its source).
            eprintln!("shoal-rust-controller: {e}");
            ExitCode::from(1)
        }
    }
}

fn run(args: &Args) -> anyhow::Result<u64> {
    let mut client = Client::connect(&args.run_id, args.wait, args.observe)?;
    if args.verbose {
        // A caller can wait for this line to know that no state sent from now on is missed.
        println!("connected {}", if args.observe { "observer" } else { "controller" });
    }
    let law = client.setup.law()?;
    let n = client.setup.names.len();
    let mine: Vec<u32> =
        (0..n).filter(|&i| client.setup.external[i] && !client.setup.anchored[i]).map(|i| i as u32).collect();
    let (mut x, mut u) = (vec![Vec3::zeros(); n], vec![Vec3::zeros(); n]);
    let mut ticks = 0;
    // Between two ticks the run waits for this controller; a run that stops sending (it ended,
    // or it was killed) ends this loop after the wait.
    while let Some(state) = client.next_state(args.wait)? {
        ticks += 1;
        if args.verbose {
            println!("tick {}", state.tick);
        }
        if args.observe {
            continue;
        }
        let fault = args.fault.as_ref().filter(|f| f.1 == state.tick).map(|f| f.0.as_str());
        match fault {
            Some("hang") => loop {
                std::thread::sleep(Duration::from_secs(3600));
            },
            Some("exit") => return Ok(ticks),
            Some("abort") => std::process::abort(),
            _ => {}
        }
        if args.echo {
            // Transport only (for the round-trip benchmark): zero velocity, no law.
            let zeros: Vec<(u32, Command)> = mine.iter().map(|&i| (i, Command::Velocity(Vec3::zeros()))).collect();
            client.send(state.tick, &zeros)?;
            continue;
        }
        for (xi, v) in x.iter_mut().zip(&state.vehicles) {
            *xi = Vec3::from(v.position);
        }
        // The same function on the same numbers as the built-in law: the same bits.
        law.fleet_command(&x, &client.setup.field_at(state.t), &mut u)?;
        let mut commands: Vec<(u32, Command)> = mine.iter().map(|&i| (i, Command::Velocity(u[i as usize]))).collect();
        let mut stamp = state.tick;
        match fault {
            Some("nan") => commands[0].1 = Command::Velocity(Vec3::new(f64::NAN, 0.0, 0.0)),
            Some("stale") => stamp = state.tick.saturating_sub(1),
            _ => {}
        }
        client.send(stamp, &commands)?;
    }
    Ok(ticks)
}
