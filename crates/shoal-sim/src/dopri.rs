//! Adaptive Dormand–Prince 5(4) with FSAL, PI step-size control and 4th-order dense output
//! (the method of Dormand & Prince 1980 with the controller and continuous extension described
//! in Hairer, Nørsett & Wanner, *Solving ODEs I*, §II.4–II.6).

const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const A71: f64 = 35.0 / 384.0;
const A73: f64 = 500.0 / 1113.0;
const A74: f64 = 125.0 / 192.0;
const A75: f64 = -2187.0 / 6784.0;
const A76: f64 = 11.0 / 84.0;
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;
const D1: f64 = -12715105075.0 / 11282082432.0;
const D3: f64 = 87487479700.0 / 32700410799.0;
const D4: f64 = -10690763975.0 / 1880347072.0;
const D5: f64 = 701980252875.0 / 199316789632.0;
const D6: f64 = -1453857185.0 / 822651844.0;
const D7: f64 = 69997945.0 / 29380423.0;

/// Why a step could not be taken.
#[derive(Debug, Clone, PartialEq)]
pub enum StepError<E> {
    /// The right-hand side failed at the current state itself (not at a trial stage).
    Rhs(E),
    /// Trial stages kept failing or the error kept growing until the step fell below the
    /// smallest step representable at t; carries the last right-hand-side error if there was one.
    StepUnderflow {
        /// Time reached.
        t: f64,
        /// The last stage error, if the stages failed.
        last: Option<E>,
    },
}

/// An adaptive Dormand–Prince 5(4) stepper over a flat `f64` state.
#[derive(Debug, Clone)]
pub struct Dopri5 {
    rtol: f64,
    atol: f64,
    max_step: f64,
    t: f64,
    t_prev: f64,
    h: f64,
    facold: f64,
    y: Vec<f64>,
    k: [Vec<f64>; 7],
    ytmp: Vec<f64>,
    ynew: Vec<f64>,
    rcont: [Vec<f64>; 5],
    fsal: bool,
    /// Accepted steps so far.
    pub accepted: u64,
    /// Rejected steps so far.
    pub rejected: u64,
    /// Right-hand-side evaluations so far.
    pub evaluations: u64,
}

impl Dopri5 {
    /// A stepper for states of length `n`.
    pub fn new(n: usize, rtol: f64, atol: f64, max_step: f64) -> Self {
        let v = || vec![0.0; n];
        Self {
            rtol,
            atol,
            max_step,
            t: 0.0,
            t_prev: 0.0,
            h: 0.0,
            facold: 1e-4,
            y: v(),
            k: [v(), v(), v(), v(), v(), v(), v()],
            ytmp: v(),
            ynew: v(),
            rcont: [v(), v(), v(), v(), v()],
            fsal: false,
            accepted: 0,
            rejected: 0,
            evaluations: 0,
        }
    }

    /// Restarts from `(t, y)` (after an event or a discontinuity): the next step re-evaluates
    /// the right-hand side there. The last step size is kept as the first guess.
    pub fn reset(&mut self, t: f64, y: &[f64]) {
        self.t = t;
        self.t_prev = t;
        self.y.copy_from_slice(y);
        self.fsal = false;
    }

    /// Current time.
    pub fn t(&self) -> f64 {
        self.t
    }

    /// Start of the last accepted step (the dense output covers `[t_prev, t]`).
    pub fn t_prev(&self) -> f64 {
        self.t_prev
    }

    /// Current state.
    pub fn y(&self) -> &[f64] {
        &self.y
    }

    /// The derivative at the current state (valid after a step).
    pub fn dy(&self) -> &[f64] {
        &self.k[0]
    }

    /// The derivative at the start of the last accepted step.
    pub fn dy_prev(&self) -> &[f64] {
        &self.k[6]
    }

    fn sc(&self, a: f64, b: f64) -> f64 {
        self.atol + self.rtol * a.abs().max(b.abs())
    }

    fn rms(&self, v: &[f64], reference: &[f64]) -> f64 {
        let s: f64 = v.iter().zip(reference).map(|(x, r)| (x / self.sc(*r, *r)).powi(2)).sum();
        (s / v.len().max(1) as f64).sqrt()
    }

    /// Hairer's starting-step heuristic.
    fn initial_step<E, F>(&mut self, f: &mut F, span: f64) -> Result<f64, E>
    where
        F: FnMut(f64, &[f64], &mut [f64]) -> Result<(), E>,
    {
        let d0 = self.rms(&self.y, &self.y);
        let d1 = self.rms(&self.k[0], &self.y);
        let mut h0 = if d0 < 1e-5 || d1 < 1e-5 { 1e-6 } else { 0.01 * d0 / d1 };
        h0 = h0.min(span).min(self.max_step);
        for i in 0..self.y.len() {
            self.ytmp[i] = self.y[i] + h0 * self.k[0][i];
        }
        self.evaluations += 1;
        // A failure here only means the trial went too far: shrink and let the step retry.
        if f(self.t + h0, &self.ytmp, &mut self.k[1]).is_err() {
            return Ok(h0 * 0.01);
        }
        let diff: Vec<f64> = self.k[1].iter().zip(&self.k[0]).map(|(a, b)| (a - b) / h0).collect();
        let d2 = self.rms(&diff, &self.y);
        let dmax = d1.max(d2);
        let h1 = if dmax <= 1e-15 { (h0 * 1e-3).max(1e-6) } else { (0.01 / dmax).powf(0.2) };
        Ok((100.0 * h0).min(h1).min(span).min(self.max_step))
    }

    /// Takes one accepted step that ends at or before `t_limit` (> t).
    pub fn step<E, F>(&mut self, f: &mut F, t_limit: f64) -> Result<(), StepError<E>>
    where
        F: FnMut(f64, &[f64], &mut [f64]) -> Result<(), E>,
    {
        let n = self.y.len();
        if !self.fsal {
            self.evaluations += 1;
            f(self.t, &self.y, &mut self.k[0]).map_err(StepError::Rhs)?;
            self.fsal = true;
            if self.h <= 0.0 {
                self.h = self.initial_step(f, t_limit - self.t).map_err(StepError::Rhs)?;
            }
        }
        let mut last_err = None;
        let mut reject_streak = false;
        loop {
            let min_step = 16.0 * f64::EPSILON * self.t.abs().max(1.0);
            let mut h = self.h.min(self.max_step);
            let mut last = false;
            if self.t + h >= t_limit - min_step {
                h = t_limit - self.t;
                last = true;
            }
            if h < min_step {
                return Err(StepError::StepUnderflow { t: self.t, last: last_err });
            }
            match self.trial(f, h) {
                Err(e) => {
                    // A stage left the domain (a vehicle inside a collision zone): shrink hard.
                    last_err = Some(e);
                    self.rejected += 1;
                    self.h = h * 0.25;
                    reject_streak = true;
                    continue;
                }
                Ok(err) => {
                    let expo1 = 0.2 - 0.04 * 0.75;
                    let fac11 = err.powf(expo1);
                    if err <= 1.0 {
                        let mut fac = fac11 / self.facold.powf(0.04);
                        fac = (fac / 0.9).clamp(1.0 / 10.0, 1.0 / 0.2);
                        let mut hnew = h / fac;
                        if reject_streak {
                            hnew = hnew.min(h);
                        }
                        self.facold = err.max(1e-4);
                        self.accept(h, n);
                        if last {
                            // Land exactly on t_limit: t + (t_limit − t) can round one ulp short,
                            // and a discontinuity (an appear time) must not be missed by an ulp.
                            self.t = t_limit;
                        }
                        // A step clipped to t_limit says little about the step the
                        // problem allows: keep the larger guess.
                        self.h = if last { self.h.max(hnew) } else { hnew };
                        return Ok(());
                    }
                    self.rejected += 1;
                    reject_streak = true;
                    self.h = h / (1.0 / 0.2f64).min(fac11 / 0.9);
                }
            }
        }
    }

    /// Evaluates stages 2..7 for step h; returns the scaled error norm.
    fn trial<E, F>(&mut self, f: &mut F, h: f64) -> Result<f64, E>
    where
        F: FnMut(f64, &[f64], &mut [f64]) -> Result<(), E>,
    {
        let n = self.y.len();
        let t = self.t;
        let (y, k) = (&self.y, &mut self.k);
        macro_rules! stage {
            ($dst:expr, $c:expr, $($a:expr => $ki:expr),+) => {{
                for i in 0..n {
                    self.ytmp[i] = y[i] + h * (0.0 $(+ $a * k[$ki][i])+);
                }
                self.evaluations += 1;
                let (head, tail) = k.split_at_mut($dst);
                let _ = head;
                f(t + $c * h, &self.ytmp, &mut tail[0])?;
            }};
        }
        stage!(1, C2, A21 => 0);
        stage!(2, C3, A31 => 0, A32 => 1);
        stage!(3, C4, A41 => 0, A42 => 1, A43 => 2);
        stage!(4, C5, A51 => 0, A52 => 1, A53 => 2, A54 => 3);
        stage!(5, 1.0, A61 => 0, A62 => 1, A63 => 2, A64 => 3, A65 => 4);
        for i in 0..n {
            self.ynew[i] = y[i] + h * (A71 * k[0][i] + A73 * k[2][i] + A74 * k[3][i] + A75 * k[4][i] + A76 * k[5][i]);
        }
        self.evaluations += 1;
        f(t + h, &self.ynew, &mut k[6])?;
        let mut s = 0.0;
        for i in 0..n {
            let e = h * (E1 * k[0][i] + E3 * k[2][i] + E4 * k[3][i] + E5 * k[4][i] + E6 * k[5][i] + E7 * k[6][i]);
            let sc = self.atol + self.rtol * y[i].abs().max(self.ynew[i].abs());
            s += (e / sc).powi(2);
        }
        Ok((s / n.max(1) as f64).sqrt())
    }

    fn accept(&mut self, h: f64, n: usize) {
        let k = &self.k;
        for i in 0..n {
            let ydiff = self.ynew[i] - self.y[i];
            let bspl = h * k[0][i] - ydiff;
            self.rcont[0][i] = self.y[i];
            self.rcont[1][i] = ydiff;
            self.rcont[2][i] = bspl;
            self.rcont[3][i] = ydiff - h * k[6][i] - bspl;
            self.rcont[4][i] =
                h * (D1 * k[0][i] + D3 * k[2][i] + D4 * k[3][i] + D5 * k[4][i] + D6 * k[5][i] + D7 * k[6][i]);
        }
        self.t_prev = self.t;
        self.t += h;
        std::mem::swap(&mut self.y, &mut self.ynew);
        self.k.swap(0, 6);
        self.accepted += 1;
    }

    /// The dense-output state at `t` in `[t_prev, t]` of the last accepted step.
    pub fn dense(&self, t: f64, out: &mut [f64]) {
        let h = self.t - self.t_prev;
        if h <= 0.0 {
            out.copy_from_slice(&self.y);
            return;
        }
        let th = ((t - self.t_prev) / h).clamp(0.0, 1.0);
        let th1 = 1.0 - th;
        let r = &self.rcont;
        for i in 0..out.len() {
            out[i] = r[0][i] + th * (r[1][i] + th1 * (r[2][i] + th * (r[3][i] + th1 * r[4][i])));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exponential_decay_to_tolerance_with_accurate_dense_output() {
        let mut s = Dopri5::new(1, 1e-10, 1e-12, f64::INFINITY);
        s.reset(0.0, &[1.0]);
        let mut f = |_t: f64, y: &[f64], dy: &mut [f64]| -> Result<(), ()> {
            dy[0] = -y[0];
            Ok(())
        };
        let mut worst_dense: f64 = 0.0;
        while s.t() < 10.0 {
            s.step(&mut f, 10.0).unwrap();
            let mid = 0.5 * (s.t_prev() + s.t());
            let mut out = [0.0];
            s.dense(mid, &mut out);
            worst_dense = worst_dense.max((out[0] - (-mid).exp()).abs());
        }
        assert_eq!(s.t(), 10.0);
        assert!((s.y()[0] - (-10.0f64).exp()).abs() < 1e-10, "{}", s.y()[0]);
        assert!(worst_dense < 1e-8, "dense output error {worst_dense}");
        assert!(s.accepted < 400, "took {} steps", s.accepted);
    }

    #[test]
    fn a_step_clipped_to_the_limit_lands_exactly_on_it() {
        // 0.1 + 0.2 is 0.30000000000000004 in f64: the stepper must still stop at 0.3 exactly,
        // or a discontinuity placed there (an appear time) is missed by an ulp.
        let mut s = Dopri5::new(1, 1e-6, 1e-6, f64::INFINITY);
        s.reset(0.1, &[1.0]);
        let mut f = |_t: f64, _y: &[f64], dy: &mut [f64]| -> Result<(), ()> {
            dy[0] = 0.0;
            Ok(())
        };
        while s.t() < 0.3 {
            s.step(&mut f, 0.3).unwrap();
        }
        assert_eq!(s.t(), 0.3);
    }

    #[test]
    fn harmonic_oscillator_is_fifth_order_accurate() {
        // Error should fall by about 2^5 per halving of the step when forced by max_step.
        let run = |h: f64| {
            let mut s = Dopri5::new(2, 1.0, 1.0, h);
            s.reset(0.0, &[1.0, 0.0]);
            let mut f = |_t: f64, y: &[f64], dy: &mut [f64]| -> Result<(), ()> {
                dy[0] = y[1];
                dy[1] = -y[0];
                Ok(())
            };
            while s.t() < 2.0 {
                s.step(&mut f, 2.0).unwrap();
            }
            (s.y()[0] - 2.0f64.cos()).abs()
        };
        let (e1, e2) = (run(0.1), run(0.05));
        let order = (e1 / e2).log2();
        assert!(order > 4.5 && order < 6.5, "observed order {order} ({e1} -> {e2})");
    }

    #[test]
    fn failing_stages_shrink_the_step_instead_of_crashing() {
        // ẏ = 1, but the right-hand side refuses y > 1.5: a step that would cross it is shrunk.
        let mut s = Dopri5::new(1, 1e-8, 1e-8, f64::INFINITY);
        s.reset(0.0, &[0.0]);
        let mut f = |_t: f64, y: &[f64], dy: &mut [f64]| -> Result<(), &'static str> {
            if y[0] > 1.5 {
                return Err("outside");
            }
            dy[0] = 1.0;
            Ok(())
        };
        let mut result = Ok(());
        while s.t() < 3.0 && result.is_ok() {
            result = s.step(&mut f, 3.0);
        }
        assert!(matches!(
            result,
            Err(StepError::StepUnderflow { last: Some("outside"), .. }) | Err(StepError::Rhs("outside"))
        ));
        assert!(s.t() <= 1.5 && s.t() > 1.49, "stopped at {}", s.t());
    }
}
