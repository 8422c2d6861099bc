//! Lockstep round trip per control tick over the bridge, for 5 and 1 000 vehicles: the sim's
//! `Server::tick` (state out, wait for the command stamped with this tick, back) against a
//! controller process that answers at once (`--echo`: zero velocities, no law) — in Rust and
//! in Python — beside a bare iceoryx2 ping-pong of the same payloads (state slice out, command
//! slice back, an event each way) between this process and a copy of itself.
//!
//! `cargo bench --bench bridge` — criterion's figure is the mean; the median and p99 of 20 000
//! single round trips are printed after each group. Numbers go in BENCHMARKS.md.

use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use criterion::Criterion;
use iceoryx2::prelude::*;
use shoal::core::{Quat, Vec3};
use shoal::sim::external::{External, TickState};
use shoal::{Scenario, scenario::BridgeMode};
use shoal_bridge::{Server, wire};

fn scenario(n: usize) -> Scenario {
    let mut t = String::from(
        "name = \"bench\"\nduration-s = 1.0\nplant = \"ideal\"\n[law]\nw-p = 0.8\nw-c = 4.0\n[graph]\ntopology = \"ring\"\n",
    );
    for i in 0..n {
        t += &format!("[[vehicles]]\nid = \"v{i}\"\nposition-m = [{}.0, {}.0, 0.0]\n", 10 * (i % 40), 10 * (i / 40));
    }
    t += "[bridge]\ntimeout-ms = 5000.0\n";
    let mut s = Scenario::from_toml_str(&t, "bench.toml".as_ref()).expect("bench scenario");
    s.bridge.mode = BridgeMode::Lockstep;
    s
}

fn run_id(tag: &str, n: usize) -> String {
    format!("b{}{tag}{n}", std::process::id())
}

fn percentiles(mut d: Vec<Duration>) -> (Duration, Duration) {
    d.sort();
    (d[d.len() / 2], d[(d.len() * 99) / 100])
}

/// Times `f` 20 000 times one by one: (median, p99).
fn spread(mut f: impl FnMut()) -> (Duration, Duration) {
    for _ in 0..2000 {
        f();
    }
    percentiles(
        (0..20_000)
            .map(|_| {
                let t0 = Instant::now();
                f();
                t0.elapsed()
            })
            .collect(),
    )
}

fn bridged(c: &mut Criterion, n: usize, who: &str, spawn: impl Fn(&str) -> Child) {
    let s = scenario(n);
    let id = run_id(who, n);
    let mut server = Server::new(&id, &s).expect("server");
    let mut child = spawn(&id);
    let external = vec![true; n];
    server.start(&s, &external).expect("the controller connects");
    let x: Vec<Vec3> = s.vehicles.iter().map(|v| v.position).collect();
    let (q, v) = (vec![Quat::identity(); n], vec![Vec3::zeros(); n]);
    let mut tick = 0u64;
    let mut one = || {
        let st = TickState { tick, t: tick as f64 * 0.1, position: &x, attitude: &q, velocity: &v, commanded: &v };
        let a = server.tick(&st).expect("answered");
        assert_eq!(a.commands.len(), n);
        tick += 1;
    };
    c.bench_function(&format!("bridge/lockstep-{who}/{n}"), |b| b.iter(&mut one));
    let (median, p99) = spread(&mut one);
    eprintln!("bridge/lockstep-{who}/{n}: median {median:?}, p99 {p99:?}");
    server.end(tick, tick as f64 * 0.1);
    let _ = child.wait();
    drop(server);
    shoal_bridge::remove_run_counter(&id);
}

const PING: &str = "bench/ping";
const PONG: &str = "bench/pong";

fn node(id: &str) -> Node<ipc::Service> {
    let mut config = Config::default();
    config.global.prefix = FileName::new(format!("shoalbench_{id}_").as_bytes()).expect("prefix");
    NodeBuilder::new()
        .config(&config)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .expect("node")
}

type Bare = (
    iceoryx2::service::port_factory::publish_subscribe::PortFactory<
        ipc::Service,
        [wire::VehicleState],
        wire::StateHeader,
    >,
    iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, [wire::Command], wire::CommandHeader>,
    iceoryx2::service::port_factory::event::PortFactory<ipc::Service>,
    iceoryx2::service::port_factory::event::PortFactory<ipc::Service>,
);

/// The bare ping-pong's services (state out, commands back, an event each way), for both ends.
fn bare_services(node: &Node<ipc::Service>) -> Bare {
    let open = |name: &str| ServiceName::new(name).expect("name");
    let ping = node
        .service_builder(&open(PING))
        .publish_subscribe::<[wire::VehicleState]>()
        .user_header::<wire::StateHeader>()
        .open_or_create()
        .expect("ping");
    let pong = node
        .service_builder(&open(PONG))
        .publish_subscribe::<[wire::Command]>()
        .user_header::<wire::CommandHeader>()
        .open_or_create()
        .expect("pong");
    let ev_ping = node.service_builder(&open("bench/ev-ping")).event().open_or_create().expect("event");
    let ev_pong = node.service_builder(&open("bench/ev-pong")).event().open_or_create().expect("event");
    (ping, pong, ev_ping, ev_pong)
}

/// The other end of the bare ping-pong (this binary, re-run with SHOAL_BENCH_PONG set).
fn bare_pong(id: &str, n: usize) {
    let node = node(id);
    let (ping, pong, ev_ping, ev_pong) = bare_services(&node);
    let (ev_in, ev_out) = (ev_ping, ev_pong);
    let sub = ping.subscriber_builder().create().expect("sub");
    let publ = pong.publisher_builder().initial_max_slice_len(n).create().expect("pub");
    let listen = ev_in.listener_builder().create().expect("listener");
    let notify = ev_out.notifier_builder().create().expect("notifier");
    let _ = notify.notify();
    loop {
        let mut quit = false;
        listen.timed_wait(|e| quit |= e.id.as_value() == 9, Duration::from_secs(10)).expect("wait");
        if quit {
            return;
        }
        while let Some(s) = sub.receive().expect("receive") {
            let tick = s.user_header().tick;
            let mut out = publ.loan_slice_uninit(s.payload().len()).expect("loan");
            *out.user_header_mut() = wire::CommandHeader { tick, count: n as u32, reserved: 0 };
            let out = out.write_from_fn(|i| wire::Command { vehicle: i as u32, kind: 0, value: [0.0; 6] });
            out.send().expect("send");
            notify.notify().expect("notify");
        }
    }
}

fn bare(c: &mut Criterion, n: usize) {
    let id = run_id("bare", n);
    let node = node(&id);
    let (ping, pong, ev_ping, ev_pong) = bare_services(&node);
    let (ev_out, ev_in) = (ev_ping, ev_pong);
    let publ = ping.publisher_builder().initial_max_slice_len(n).create().expect("pub");
    let sub = pong.subscriber_builder().create().expect("sub");
    let notify = ev_out.notifier_builder().create().expect("notifier");
    let listen = ev_in.listener_builder().create().expect("listener");
    let mut child = Command::new(std::env::current_exe().expect("exe"))
        .env("SHOAL_BENCH_PONG", format!("{id}:{n}"))
        .stdout(Stdio::null())
        .spawn()
        .expect("pong process");
    listen.timed_wait(|_| {}, Duration::from_secs(10)).expect("pong is up");
    let state = wire::VehicleState::default();
    let mut tick = 0u64;
    let mut one = || {
        let mut s = publ.loan_slice_uninit(n).expect("loan");
        *s.user_header_mut() = wire::StateHeader { tick, t: 0.0, vehicles: n as u32, flags: 0 };
        let s = s.write_from_fn(|_| state);
        s.send().expect("send");
        notify.notify().expect("notify");
        loop {
            if let Some(r) = sub.receive().expect("receive")
                && r.user_header().tick == tick
            {
                break;
            }
            listen.timed_wait(|_| {}, Duration::from_secs(5)).expect("wait");
        }
        tick += 1;
    };
    c.bench_function(&format!("bridge/bare-iceoryx2/{n}"), |b| b.iter(&mut one));
    let (median, p99) = spread(&mut one);
    eprintln!("bridge/bare-iceoryx2/{n}: median {median:?}, p99 {p99:?}");
    notify.notify_with_custom_event_id(EventId::new(9)).expect("quit");
    let _ = child.wait();
}

fn main() {
    if let Ok(arg) = std::env::var("SHOAL_BENCH_PONG") {
        let (id, n) = arg.split_once(':').expect("id:n");
        bare_pong(id, n.parse().expect("n"));
        return;
    }
    let mut c = Criterion::default().sample_size(20).configure_from_args();
    let python = std::env::var("SHOAL_PYTHON").unwrap_or_else(|_| "python3".into());
    let root = env!("CARGO_MANIFEST_DIR");
    for n in [5usize, 1000] {
        bare(&mut c, n);
        bridged(&mut c, n, "rust", |id| {
            Command::new(env!("CARGO_BIN_EXE_shoal-rust-controller"))
                .args(["--run-id", id, "--echo", "--wait-s", "30"])
                .spawn()
                .expect("rust controller")
        });
        bridged(&mut c, n, "python", |id| {
            Command::new(&python)
                .arg(format!("{root}/examples/python/controller.py"))
                .args(["--run-id", id, "--echo", "--wait-s", "30"])
                .spawn()
                .expect("python controller")
        });
    }
    c.final_summary();
}
