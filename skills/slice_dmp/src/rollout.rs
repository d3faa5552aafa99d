//! Rolling a DMP out: one axis at a time, a whole trajectory, or stroke after stroke at the control rate.

use crate::basis::Basis;
use crate::csv::Trajectory;
use crate::dmp::{AxisDmp, AxisState, Dynamics, Phi, SliceDmp};
use crate::error::Error;

/// Rolls one axis out for `n` samples at step `dt` from `y0` at rest, phase 1; sample 0 is `y0`.
pub fn rollout_axis(
    axis: &AxisDmp,
    basis: &Basis,
    dynamics: &Dynamics,
    phi: &[f64],
    y0: f64,
    n: usize,
    dt: f64,
) -> Vec<f64> {
    let mut out = Vec::with_capacity(n);
    let mut f = vec![0.0; basis.len()];
    let mut s = AxisState { y0, y: y0, yd: 0.0 };
    let mut x = 1.0;
    if n == 0 {
        return out;
    }
    out.push(s.y);
    for _ in 1..n {
        basis.eval(x, &mut f);
        dynamics.step(&mut s, axis.forcing(&f, phi), dt);
        x = dynamics.step_phase(x, dt);
        out.push(s.y);
    }
    out
}

/// Rolls one axis out at step `dt` from `y0` at rest and returns its position at each of `times`
/// (seconds, increasing, counted from `times[0]`), interpolated linearly between integration steps.
pub fn rollout_axis_at(
    axis: &AxisDmp,
    basis: &Basis,
    dynamics: &Dynamics,
    phi: &[f64],
    y0: f64,
    times: &[f64],
    dt: f64,
) -> Vec<f64> {
    let mut out = Vec::with_capacity(times.len());
    let Some(&t0) = times.first() else {
        return out;
    };
    let mut f = vec![0.0; basis.len()];
    let mut s = AxisState { y0, y: y0, yd: 0.0 };
    let mut x = 1.0;
    let (mut k, mut y_prev) = (0u64, y0);
    for &tq in times {
        let tq = tq - t0;
        // Step counts rather than an accumulated time keep the grid exact over long rollouts.
        while (k as f64) * dt < tq {
            y_prev = s.y;
            basis.eval(x, &mut f);
            dynamics.step(&mut s, axis.forcing(&f, phi), dt);
            x = dynamics.step_phase(x, dt);
            k += 1;
        }
        let t_hi = k as f64 * dt;
        let value = if k == 0 {
            s.y
        } else {
            let a = (t_hi - tq) / dt;
            a * y_prev + (1.0 - a) * s.y
        };
        out.push(value);
    }
    out
}

/// One output of [`StrokeChain::step`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StrokeSample {
    /// Displacement from where the chain started, metres, knife frame `(x, y, z)`; y is always 0.
    pub offset: [f64; 3],
    /// Displacement from where the current stroke started, metres, knife frame; y is always 0.
    pub stroke_offset: [f64; 3],
    /// Velocity, m/s, knife frame; y is always 0.
    pub velocity: [f64; 3],
    /// Index of the stroke this sample belongs to, from 0.
    pub stroke: u32,
    /// Time since the start of this stroke, seconds.
    pub time_in_stroke: f64,
    /// True on the last sample of a stroke; the next step starts the next stroke from here.
    pub stroke_done: bool,
    /// True once the chain has run its last stroke (see [`StrokeChain::with_max_strokes`]); the
    /// displacement then holds still.
    pub finished: bool,
}

/// Slicing strokes one after another at a fixed step, for a skill driven at the control rate.
///
/// Each stroke starts from where the previous one ended, keeping its velocity (the paper's "we chain
/// multiple DMPs together"), with the phase reset to 1 and the attractor moved to the new start.
/// [`StrokeChain::step`] allocates nothing; the scratch space is allocated by the constructor.
///
/// New features given to [`StrokeChain::set_phi`] take effect at the start of the next stroke, because
/// changing them mid-stroke would make the forcing term, and so the commanded acceleration, jump.
#[derive(Debug, Clone)]
pub struct StrokeChain {
    dmp: SliceDmp,
    dynamics: Dynamics,
    dt: f64,
    steps_per_stroke: u64,
    max_strokes: Option<u32>,
    phi: Phi,
    pending_phi: Option<Phi>,
    features: Vec<f64>,
    x: AxisState,
    z: AxisState,
    phase: f64,
    step_in_stroke: u64,
    stroke: u32,
    finished: bool,
}

impl StrokeChain {
    /// A chain of strokes of `dmp` at features `phi`, stepped every `dt` seconds.
    ///
    /// Refuses an invalid DMP, non-finite features, or a `dt` outside [`limits::DT`](crate::dmp::limits::DT)
    /// or so large that the explicit phase update would overshoot (`τ·dt ≥ 1`).
    pub fn new(dmp: SliceDmp, phi: Phi, dt: f64) -> Result<Self, Error> {
        dmp.validate()?;
        phi.validate()?;
        let (lo, hi) = crate::dmp::limits::DT;
        if !(dt.is_finite() && dt >= lo && dt <= hi && dmp.tau * dt < 1.0) {
            return Err(Error::Invalid(format!(
                "dt must be within {lo}..={hi} s and below 1/tau = {:.3} s, got {dt}",
                1.0 / dmp.tau
            )));
        }
        let steps_per_stroke = ((dmp.duration() / dt).round() as u64).max(1);
        let features = vec![0.0; dmp.basis.len()];
        let dynamics = dmp.dynamics();
        Ok(Self {
            dmp,
            dynamics,
            dt,
            steps_per_stroke,
            max_strokes: None,
            phi,
            pending_phi: None,
            features,
            x: AxisState::default(),
            z: AxisState::default(),
            phase: 1.0,
            step_in_stroke: 0,
            stroke: 0,
            finished: false,
        })
    }

    /// Stops after `n` strokes (at least 1): the chain then holds its last displacement. Without a limit
    /// strokes follow each other until the caller stops stepping (in a tree: until a condition ends it).
    pub fn with_max_strokes(mut self, n: u32) -> Self {
        self.max_strokes = Some(n.max(1));
        self
    }

    /// The DMP being rolled out.
    pub fn dmp(&self) -> &SliceDmp {
        &self.dmp
    }

    /// The step, seconds.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Steps in one stroke: the stroke duration divided by the step, rounded.
    pub fn steps_per_stroke(&self) -> u64 {
        self.steps_per_stroke
    }

    /// The features of the current stroke.
    pub fn phi(&self) -> Phi {
        self.phi
    }

    /// Sets the features. Before the first step they apply at once; later, from the next stroke on.
    pub fn set_phi(&mut self, phi: Phi) -> Result<(), Error> {
        phi.validate()?;
        if self.stroke == 0 && self.step_in_stroke == 0 {
            self.phi = phi;
            self.pending_phi = None;
        } else {
            self.pending_phi = Some(phi);
        }
        Ok(())
    }

    /// True once the last allowed stroke has ended.
    pub fn finished(&self) -> bool {
        self.finished
    }

    /// Back to the start: displacement zero, at rest, stroke 0, features kept (a pending change applies).
    pub fn reset(&mut self) {
        if let Some(p) = self.pending_phi.take() {
            self.phi = p;
        }
        self.x = AxisState::default();
        self.z = AxisState::default();
        self.phase = 1.0;
        self.step_in_stroke = 0;
        self.stroke = 0;
        self.finished = false;
    }

    /// Advances one step and returns the displacement at the new time.
    pub fn step(&mut self) -> StrokeSample {
        if self.finished {
            self.x.yd = 0.0;
            self.z.yd = 0.0;
            return self.sample(false);
        }
        if self.step_in_stroke == self.steps_per_stroke {
            self.begin_next_stroke();
        }
        self.dmp.basis.eval(self.phase, &mut self.features);
        let fx = self.dmp.x.forcing(&self.features, &[1.0, self.phi.x]);
        let fz = self.dmp.z.forcing(&self.features, &[1.0, self.phi.z]);
        self.dynamics.step(&mut self.x, fx, self.dt);
        self.dynamics.step(&mut self.z, fz, self.dt);
        self.phase = self.dynamics.step_phase(self.phase, self.dt);
        self.step_in_stroke += 1;
        let done = self.step_in_stroke == self.steps_per_stroke;
        if done && self.max_strokes.is_some_and(|m| self.stroke + 1 >= m) {
            self.finished = true;
        }
        self.sample(done)
    }

    fn begin_next_stroke(&mut self) {
        self.stroke = self.stroke.saturating_add(1);
        self.step_in_stroke = 0;
        self.phase = 1.0;
        self.x.y0 = self.x.y;
        self.z.y0 = self.z.y;
        if let Some(p) = self.pending_phi.take() {
            self.phi = p;
        }
    }

    fn sample(&self, done: bool) -> StrokeSample {
        StrokeSample {
            offset: [self.x.y, 0.0, self.z.y],
            stroke_offset: [self.x.y - self.x.y0, 0.0, self.z.y - self.z.y0],
            velocity: [self.x.yd, 0.0, self.z.yd],
            stroke: self.stroke,
            time_in_stroke: self.step_in_stroke as f64 * self.dt,
            stroke_done: done,
            finished: self.finished,
        }
    }
}

/// Rolls the slicing DMP out for `strokes` chained strokes at step `dt`, from the DMP's recorded start
/// position at rest. Y is held at the start. Sample 0 is the start; the last is the end of the last stroke.
pub fn rollout(dmp: &SliceDmp, phi: Phi, dt: f64, strokes: u32) -> Result<Trajectory, Error> {
    if strokes == 0 {
        return Err(Error::Invalid("strokes must be at least 1".into()));
    }
    let mut chain = StrokeChain::new(dmp.clone(), phi, dt)?.with_max_strokes(strokes);
    // Bound the samples before allocating them.
    let max = crate::dmp::limits::MAX_ROLLOUT_SAMPLES;
    let n = chain
        .steps_per_stroke()
        .checked_mul(u64::from(strokes))
        .and_then(|n| n.checked_add(1))
        .filter(|&n| n <= max)
        .ok_or_else(|| {
            Error::Invalid(format!(
                "{strokes} stroke(s) of {} steps of {dt} s would be more than {max} samples",
                chain.steps_per_stroke()
            ))
        })? as usize;
    let [x0, y0, z0] = dmp.start;
    let mut traj = Trajectory::with_capacity(n);
    traj.push(0.0, x0, y0, z0);
    for k in 1..n {
        let s = chain.step();
        traj.push(k as f64 * dt, x0 + s.offset[0], y0, z0 + s.offset[2]);
    }
    Ok(traj)
}
