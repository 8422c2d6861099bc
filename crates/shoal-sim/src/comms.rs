//! Acoustic links in simulated time: every directed edge of the graph is a link from a sender to
//! a receiver with its own seeded stream. A sender broadcasts its position every period (at a
//! phase of its own); each copy is lost (independently or in bursts), lost beyond the range
//! limit, or delivered after range / sound speed + latency with a USBL-like fix error
//! (σ = σ₀ + k·range per axis). A receiver holds the newest fix of each neighbour; the law runs
//! from those, and their ages are recorded.

use std::collections::VecDeque;

use rand::RngExt;
use rand_distr::StandardNormal;
use rand_pcg::Pcg64Mcg;
use shoal_core::Vec3;
use shoal_law::Graph;
use shoal_scenario::{AcousticSpec, LossModel};

use crate::streams::stream;
use crate::summary::CommsSummary;

/// A fix on its way or held: the sender's position (with the fix error) as sent at `sent`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fix {
    /// Send time, s.
    pub sent: f64,
    /// Arrival time, s (range / sound speed + latency after `sent`).
    pub arrives: f64,
    /// The position received, m.
    pub position: Vec3,
}

/// What happened to one message (for tests and counters).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fate {
    /// Lost to the loss model.
    Lost,
    /// Farther than the range limit.
    OutOfRange,
    /// On its way.
    InFlight,
}

#[derive(Debug, Clone)]
struct Link {
    from: usize,
    weight: f64,
    rng: Pcg64Mcg,
    bad: bool,
    in_flight: VecDeque<Fix>,
    held: Fix,
}

/// Message counters over a run.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct CommsCounters {
    /// Copies sent (one per link per broadcast).
    pub sent: u64,
    /// Lost to the loss model.
    pub lost: u64,
    /// Lost beyond the range limit.
    pub out_of_range: u64,
    /// Delivered.
    pub delivered: u64,
    /// Largest propagation delay of a delivered fix, s.
    pub max_delay: f64,
    /// Largest age of a held fix the law used, s.
    pub max_age: f64,
    /// Sum and count of ages the law used (for the mean).
    pub age_sum: f64,
    /// Number of ages summed.
    pub age_count: u64,
}

/// The links of a fleet.
#[derive(Debug, Clone)]
pub struct Comms {
    spec: AcousticSpec,
    /// Links sorted by receiver, then by the graph's neighbour order.
    links: Vec<Link>,
    /// `links[start[i]..start[i + 1]]` are receiver i's.
    start: Vec<usize>,
    /// Per sender, its links (indices into `links`) with their receivers.
    outgoing: Vec<Vec<(usize, usize)>>,
    next_send: Vec<f64>,
    counters: CommsCounters,
    /// The fates of the last `advance`'s copies (reused: no allocation per broadcast).
    fates: Vec<(usize, usize, Fate)>,
}

impl Comms {
    /// The links of `graph` among vehicles `ids` at initial positions `x0` under `seed`. Every
    /// receiver starts holding its neighbours' exact initial positions (as if exchanged once at
    /// t = 0, which the sea trial did before moving), and every sender's first broadcast is at a
    /// phase drawn uniformly in [0, period) from its own stream.
    pub fn new(spec: AcousticSpec, graph: &Graph, ids: &[&str], seed: u64, x0: &[Vec3]) -> Self {
        let mut links = Vec::new();
        let mut start = vec![0];
        for (i, to) in ids.iter().enumerate() {
            for (j, weight) in graph.neighbours(i) {
                links.push(Link {
                    from: j,
                    weight,
                    rng: stream(seed, "link", &[ids[j], to]),
                    bad: false,
                    in_flight: VecDeque::new(),
                    held: Fix { sent: 0.0, arrives: 0.0, position: x0[j] },
                });
            }
            start.push(links.len());
        }
        let mut outgoing = vec![Vec::new(); ids.len()];
        for i in 0..ids.len() {
            for k in start[i]..start[i + 1] {
                outgoing[links[k].from].push((k, i));
            }
        }
        let next_send = ids.iter().map(|id| stream(seed, "phase", &[id]).random::<f64>() * spec.period).collect();
        Self { spec, links, start, outgoing, next_send, counters: CommsCounters::default(), fates: Vec::new() }
    }

    /// The fate of one copy from `x_from` to `x_to` on `link` (draws the same numbers whatever
    /// happens, so a link's later draws do not depend on earlier outcomes).
    fn transmit(spec: &AcousticSpec, link: &mut Link, t: f64, x_from: &Vec3, x_to: &Vec3) -> (Fate, Option<Fix>) {
        let (u_state, u_loss): (f64, f64) = (link.rng.random(), link.rng.random());
        let noise = Vec3::new(
            link.rng.sample(StandardNormal),
            link.rng.sample(StandardNormal),
            link.rng.sample(StandardNormal),
        );
        let p_loss = match spec.loss {
            LossModel::Bernoulli(p) => p,
            LossModel::GilbertElliott { p_good_to_bad, p_bad_to_good, loss_good, loss_bad } => {
                link.bad = if link.bad { u_state >= p_bad_to_good } else { u_state < p_good_to_bad };
                if link.bad { loss_bad } else { loss_good }
            }
        };
        let range = (x_from - x_to).norm();
        if range > spec.range {
            return (Fate::OutOfRange, None);
        }
        if u_loss < p_loss {
            return (Fate::Lost, None);
        }
        let sigma = spec.noise_sigma + spec.noise_per_m * range;
        let fix =
            Fix { sent: t, arrives: t + range / spec.sound_speed + spec.latency, position: x_from + sigma * noise };
        (Fate::InFlight, Some(fix))
    }

    /// Advances to time `t` with the fleet at `x`: every broadcast due by `t` is sent now (to the
    /// step), then every fix that has arrived by `t` is delivered. Returns the fates of the copies
    /// sent, as (sender, receiver, fate).
    pub fn advance(&mut self, t: f64, x: &[Vec3]) -> &[(usize, usize, Fate)] {
        self.fates.clear();
        let period = self.spec.period;
        for (j, next) in self.next_send.iter_mut().enumerate() {
            if *next > t {
                continue;
            }
            // Catch up without a burst if the loop's step is longer than the period.
            while *next <= t {
                *next += period;
            }
            for &(k, i) in &self.outgoing[j] {
                let link = &mut self.links[k];
                let (fate, fix) = Self::transmit(&self.spec, link, t, &x[j], &x[i]);
                self.counters.sent += 1;
                match fate {
                    Fate::Lost => self.counters.lost += 1,
                    Fate::OutOfRange => self.counters.out_of_range += 1,
                    Fate::InFlight => {}
                }
                link.in_flight.extend(fix);
                self.fates.push((j, i, fate));
            }
        }
        for link in &mut self.links {
            // In send order; with moving vehicles a later fix can arrive first, so keep the
            // newest sent, whatever the arrival order.
            let mut k = 0;
            while k < link.in_flight.len() {
                if link.in_flight[k].arrives <= t {
                    let fix = link.in_flight.remove(k).expect("index in range");
                    self.counters.delivered += 1;
                    self.counters.max_delay = self.counters.max_delay.max(fix.arrives - fix.sent);
                    if fix.sent >= link.held.sent {
                        link.held = fix;
                    }
                } else {
                    k += 1;
                }
            }
        }
        &self.fates
    }

    /// Receiver `i`'s neighbours as the law sees them at `t`: (weight, sender, held fix); the
    /// ages are recorded.
    pub fn view(&mut self, i: usize, t: f64) -> impl Iterator<Item = (f64, usize, Fix)> + '_ {
        let c = &mut self.counters;
        self.links[self.start[i]..self.start[i + 1]].iter().map(move |l| {
            let age = t - l.held.sent;
            c.max_age = c.max_age.max(age);
            c.age_sum += age;
            c.age_count += 1;
            (l.weight, l.from, l.held)
        })
    }

    /// What vehicle `i` holds of each neighbour now, (neighbour, fix), without counting it as
    /// read (the view a caller outside the loop looks at).
    pub fn held(&self, i: usize) -> impl Iterator<Item = (usize, Fix)> + '_ {
        self.links[self.start[i]..self.start[i + 1]].iter().map(|l| (l.from, l.held))
    }

    /// The counters so far.
    pub fn counters(&self) -> CommsCounters {
        self.counters
    }

    /// Number of directed links.
    pub fn links(&self) -> usize {
        self.links.len()
    }

    /// The link spec.
    pub fn spec(&self) -> &AcousticSpec {
        &self.spec
    }

    /// What the links did so far, as summary.json reports it.
    pub fn summary(&self) -> CommsSummary {
        let k = self.counters;
        CommsSummary {
            period_s: self.spec.period,
            links: self.links(),
            sent: k.sent,
            delivered: k.delivered,
            lost: k.lost,
            out_of_range: k.out_of_range,
            loss_fraction: k.lost as f64 / k.sent.max(1) as f64,
            max_delay_s: k.max_delay,
            max_age_s: k.max_age,
            mean_age_s: (k.age_count > 0).then(|| k.age_sum / k.age_count as f64),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(loss: LossModel) -> AcousticSpec {
        AcousticSpec {
            period: 1.0,
            latency: 0.05,
            sound_speed: 1500.0,
            range: f64::INFINITY,
            loss,
            noise_sigma: 0.0,
            noise_per_m: 0.0,
            nav_sigma: 0.0,
        }
    }

    #[test]
    fn a_fix_arrives_after_range_over_sound_speed_plus_latency_to_the_step() {
        let x = [Vec3::zeros(), Vec3::new(300.0, 0.0, 0.0)];
        let mut c = Comms::new(spec(LossModel::Bernoulli(0.0)), &Graph::line(2).unwrap(), &["a", "b"], 1, &x);
        let dt = 0.01;
        let mut seen = Vec::new();
        for k in 1..=500 {
            let t = k as f64 * dt;
            c.advance(t, &x);
            let held: Vec<Fix> = c.view(1, t).map(|v| v.2).collect();
            if held[0].sent > 0.0 && seen.last() != Some(&held[0].sent) {
                // Delivered at the first step at or after sent + 300/1500 + 0.05 = sent + 0.25.
                let fix = held[0];
                assert!((fix.arrives - fix.sent - 0.25).abs() < 1e-12, "{fix:?}");
                assert!(t >= fix.arrives - 1e-12 && t < fix.arrives + dt, "delivered at {t}, arrives {}", fix.arrives);
                assert_eq!(fix.position, x[0], "no noise configured");
                seen.push(fix.sent);
            }
        }
        // One broadcast a second from a: five in 5 s, each held in turn.
        assert!((4..=5).contains(&seen.len()), "{seen:?}");
        assert!(seen.windows(2).all(|w| (w[1] - w[0] - 1.0).abs() < dt + 1e-12), "{seen:?}");
    }

    #[test]
    fn the_measured_loss_is_p_within_a_binomial_bound_and_the_same_seed_drops_the_same() {
        let x = [Vec3::zeros(), Vec3::new(10.0, 0.0, 0.0)];
        let g = Graph::line(2).unwrap();
        let fates = |seed: u64, p: f64| -> Vec<Fate> {
            let mut c = Comms::new(spec(LossModel::Bernoulli(p)), &g, &["a", "b"], seed, &x);
            (1..=20_000).flat_map(|k| c.advance(k as f64 * 0.5, &x).to_vec()).map(|f| f.2).collect()
        };
        for p in [0.0, 0.1, 0.5] {
            let f = fates(3, p);
            let n = f.len() as f64;
            let lost = f.iter().filter(|f| **f == Fate::Lost).count() as f64;
            let bound = 4.0 * (p * (1.0 - p) / n).sqrt() + 1e-12;
            assert!(n >= 19_000.0 && (lost / n - p).abs() <= bound, "p = {p}: {} of {n}", lost);
        }
        assert_eq!(fates(3, 0.3), fates(3, 0.3));
        assert_ne!(fates(3, 0.3), fates(4, 0.3));
    }

    #[test]
    fn adding_a_vehicle_leaves_existing_links_draws_unchanged() {
        let x3 = [Vec3::zeros(), Vec3::new(10.0, 0.0, 0.0), Vec3::new(0.0, 10.0, 0.0)];
        let x4 = [x3[0], x3[1], x3[2], Vec3::new(5.0, 5.0, 5.0)];
        let s = AcousticSpec { noise_sigma: 0.3, ..spec(LossModel::Bernoulli(0.4)) };
        let history = |ids: &[&str], x: &[Vec3]| {
            let mut c = Comms::new(s, &Graph::complete(ids.len()).unwrap(), ids, 9, x);
            let mut out = Vec::new();
            for k in 1..=2000 {
                let t = k as f64 * 0.1;
                for &(j, i, fate) in c.advance(t, x) {
                    if (j, i) == (0, 1) {
                        out.push(fate);
                    }
                }
            }
            (out, c.view(1, 1e9).find(|v| v.1 == 0).map(|v| v.2))
        };
        let (a, held_a) = history(&["auv1", "auv2", "auv3"], &x3);
        let (b, held_b) = history(&["auv1", "auv2", "auv3", "auv4"], &x4);
        assert!(a.len() > 100 && a == b, "the link auv1 → auv2 draws the same fates");
        assert_eq!(held_a, held_b, "and the same fixes, noise included");
    }

    #[test]
    fn fixes_beyond_the_range_limit_are_lost_and_fix_noise_grows_with_range() {
        let s = AcousticSpec { range: 500.0, noise_sigma: 0.1, noise_per_m: 0.002, ..spec(LossModel::Bernoulli(0.0)) };
        let g = Graph::line(2).unwrap();
        for (range, sigma) in [(100.0, 0.3), (400.0, 0.9)] {
            let x = [Vec3::zeros(), Vec3::new(range, 0.0, 0.0)];
            let mut c = Comms::new(s, &g, &["a", "b"], 2, &x);
            let (mut err, mut last) = (Vec::new(), 0.0);
            for k in 1..=20_000 {
                let t = k as f64 * 0.5;
                c.advance(t, &x);
                let fix = c.view(1, t).next().expect("a neighbour").2;
                if fix.sent > last {
                    err.push(fix.position - x[0]);
                    last = fix.sent;
                }
            }
            let n = err.len() as f64;
            let sd = (err.iter().map(|e| e.norm_squared()).sum::<f64>() / (3.0 * n)).sqrt();
            // σ = 0.1 m + 0.2 % of the range, per axis.
            assert!((sd - sigma).abs() < 0.03 * sigma, "range {range}: σ {sd} vs {sigma}");
            assert_eq!(c.counters().out_of_range, 0);
        }
        let x = [Vec3::zeros(), Vec3::new(600.0, 0.0, 0.0)];
        let mut c = Comms::new(s, &g, &["a", "b"], 2, &x);
        let fates: Vec<Fate> = (1..=100).flat_map(|k| c.advance(k as f64, &x).to_vec()).map(|f| f.2).collect();
        assert!(!fates.is_empty() && fates.iter().all(|f| *f == Fate::OutOfRange), "{fates:?}");
        assert_eq!(c.view(1, 100.0).next().expect("held").2.sent, 0.0, "still the initial fix");
    }

    #[test]
    fn gilbert_elliott_losses_come_in_bursts_at_the_stationary_rate() {
        let x = [Vec3::zeros(), Vec3::new(10.0, 0.0, 0.0)];
        let ge = LossModel::GilbertElliott { p_good_to_bad: 0.05, p_bad_to_good: 0.25, loss_good: 0.0, loss_bad: 1.0 };
        let mut c = Comms::new(spec(ge), &Graph::line(2).unwrap(), &["a", "b"], 5, &x);
        // One link's messages, in order (the reverse link has its own stream and state).
        let f: Vec<bool> = (1..=40_000)
            .flat_map(|k| c.advance(k as f64 * 0.5, &x).to_vec())
            .filter(|f| (f.0, f.1) == (0, 1))
            .map(|f| f.2 == Fate::Lost)
            .collect();
        // Stationary bad-state share: 0.05 / (0.05 + 0.25) = 1/6; mean burst length 1 / 0.25 = 4.
        let rate = f.iter().filter(|l| **l).count() as f64 / f.len() as f64;
        let bursts = f.windows(2).filter(|w| w[1] && !w[0]).count() as f64;
        let mean_burst = f.iter().filter(|l| **l).count() as f64 / bursts;
        assert!((rate - 1.0 / 6.0).abs() < 0.02, "{rate}");
        assert!((mean_burst - 4.0).abs() < 0.4, "{mean_burst}");
    }
}
