//! The Franka-like external wrench estimate (`reference/panda.md` §6).
//!
//! `F_meas = LPF(F_contact + M_err·a + F_fric(q̇)) + b(q) + drift + w`, sampled at the wrench rate:
//! a pose-dependent bias (random low-order Fourier series in q, redrawn per episode), a slow random-walk
//! drift, an unmodelled payload mass, a Coulomb-like joint-friction residual that steps when the tool
//! reverses, and white noise that grows with tool speed. Sign: the force the environment exerts on the
//! tool, so pressing down on the board reads +z.

use crate::rng::Noise;
use crate::setup::WrenchSetup;
use nalgebra::{Vector3, Vector6};
use rand::Rng;
use sous_api::{ARM_JOINTS, Wrench};

/// One arm's wrench estimator.
#[derive(Debug, Clone)]
pub struct WrenchSensor {
    cfg: WrenchSetup,
    alpha: f64,
    filtered: Vector6<f64>,
    bias0: Vector6<f64>,
    bias_amp: [[f64; ARM_JOINTS]; 6],
    bias_phase: [[f64; ARM_JOINTS]; 6],
    drift: Vector6<f64>,
    payload_error: f64,
    rng: Noise,
    /// The latest sample.
    pub sample: Wrench,
    /// Its time.
    pub sample_t: f64,
    period: f64,
    next_t: f64,
}

impl WrenchSensor {
    /// A sensor drawing its bias and payload error from `rng`, its drift and white noise from `noise`;
    /// `dt` is the control period.
    pub fn new(cfg: &WrenchSetup, dt: f64, rng: &mut impl Rng, noise: Noise) -> WrenchSensor {
        let wc = 2.0 * std::f64::consts::PI * cfg.cutoff_hz;
        let alpha = 1.0 - (-wc * dt).exp();
        let mut bias0 = Vector6::zeros();
        let mut bias_amp = [[0.0; ARM_JOINTS]; 6];
        let mut bias_phase = [[0.0; ARM_JOINTS]; 6];
        for axis in 0..6 {
            let scale = if axis < 3 {
                cfg.bias_force
            } else {
                cfg.bias_torque
            };
            bias0[axis] = scale * (2.0 * rng.random::<f64>() - 1.0) * 0.7;
            for j in 0..ARM_JOINTS {
                bias_amp[axis][j] = scale * 0.3 / ARM_JOINTS as f64 * 2.0 * rng.random::<f64>();
                bias_phase[axis][j] = 2.0 * std::f64::consts::PI * rng.random::<f64>();
            }
        }
        let [lo, hi] = cfg.payload_error;
        let payload_error = lo + (hi - lo) * rng.random::<f64>();
        WrenchSensor {
            cfg: cfg.clone(),
            alpha,
            filtered: Vector6::zeros(),
            bias0,
            bias_amp,
            bias_phase,
            drift: Vector6::zeros(),
            payload_error,
            rng: noise,
            sample: Wrench::zeros(),
            sample_t: f64::NEG_INFINITY,
            period: 1.0 / cfg.rate,
            next_t: 0.0,
        }
    }

    /// The constant part of the bias (force N, torque N·m), without its pose-dependent terms.
    pub fn bias0(&self) -> [f64; 6] {
        self.bias0.into()
    }

    /// The unmodelled payload mass (kg).
    pub fn payload_error(&self) -> f64 {
        self.payload_error
    }

    /// Advances one control period at time `t` (after the step); returns true when a new sample was taken.
    #[allow(
        clippy::too_many_arguments,
        reason = "the estimate depends on each of these quantities"
    )]
    pub fn update(
        &mut self,
        t: f64,
        dt: f64,
        contact_force: Vector3<f64>,
        contact_torque: Vector3<f64>,
        accel: Vector3<f64>,
        velocity: Vector3<f64>,
        q: &[f64; ARM_JOINTS],
    ) -> bool {
        let mut raw = Vector6::zeros();
        let fric = self.cfg.friction_residual;
        for i in 0..3 {
            raw[i] = contact_force[i]
                - self.payload_error * accel[i]
                - fric * (velocity[i] / 0.003).tanh();
            raw[3 + i] = contact_torque[i];
        }
        self.filtered += (raw - self.filtered) * self.alpha;
        // A filter decaying towards zero would go subnormal (slow); far below the sensor's resolution.
        self.filtered.apply(|v| {
            if v.abs() < 1e-30 {
                *v = 0.0;
            }
        });
        let sd = self.cfg.drift * dt.sqrt();
        for i in 0..6 {
            self.drift[i] += sd * self.rng.normal() * if i < 3 { 1.0 } else { 0.1 };
        }
        if t + 1e-9 < self.next_t {
            return false;
        }
        self.next_t += self.period;
        let speed = velocity.norm();
        let sigma = self.cfg.noise_rest + self.cfg.noise_per_speed * speed;
        let mut out = Vector6::zeros();
        for axis in 0..6 {
            let mut b = self.bias0[axis];
            for (j, qj) in q.iter().enumerate() {
                b += self.bias_amp[axis][j] * (qj + self.bias_phase[axis][j]).sin();
            }
            let s = if axis < 3 { sigma } else { sigma * 0.05 };
            out[axis] = self.filtered[axis] + b + self.drift[axis] + s * self.rng.normal();
        }
        self.sample = Wrench {
            force: Vector3::new(out[0], out[1], out[2]),
            torque: Vector3::new(out[3], out[4], out[5]),
        };
        self.sample_t = t;
        true
    }
}
