//! A sensor plugin (package `sous.edge`): a derived sensor stream of the knife edge's motion.
//!
//! `edge.knife_speed` publishes, at its own rate, the velocity of an arm's tool resolved in the
//! blade's frame and the tool's acceleration:
//!
//! | channel | meaning | unit |
//! |---|---|---|
//! | `along` | speed along the edge (the slicing stroke) | m/s |
//! | `across` | speed across the blade, horizontal | m/s |
//! | `down` | speed into the cut (positive downwards) | m/s |
//! | `accel` | magnitude of the tool's linear acceleration | m/s² |
//!
//! The edge direction is an axis of the tool frame (`edge_axis`, x by default), taken from the tool's
//! measured orientation each frame; the acceleration is the difference of consecutive twists over the
//! time between two frames. A monitor subscribes to the stream by name (`example.stream_peak` in the
//! `sous.example` plugin does), and the recorder writes it as `/sous/stream/NAME`.

use serde::Deserialize;
use sous_api::nalgebra::Vector3;
use sous_api::{
    BuildContext, BuildError, NodeError, Observation, Package, RegisterError, Registrar, Sensor,
    StreamInfo,
};
use sous_derive::NodeParams;

/// The `sous.edge` package.
#[derive(Debug, Clone, Copy, Default)]
pub struct EdgePackage;

impl Package for EdgePackage {
    fn id(&self) -> &str {
        "sous.edge"
    }

    fn version(&self) -> &str {
        env!("CARGO_PKG_VERSION")
    }

    fn register(&self, r: &mut dyn Registrar) -> Result<(), RegisterError> {
        r.sensor(
            "edge.knife_speed",
            "Publishes the tool's speed along and across its edge, into the cut, and its acceleration.",
            KnifeSpeed::new,
        )
    }
}

/// Parameters of `edge.knife_speed`.
#[derive(Debug, Deserialize, NodeParams)]
#[serde(deny_unknown_fields)]
pub struct KnifeSpeedParams {
    /// The arm whose tool is watched.
    #[param(arm, default = "knife")]
    arm: String,
    /// The name of the published stream.
    #[param(default = "knife_edge_speed")]
    stream: String,
    /// Frames per second (at most the control rate).
    #[param(default = 500.0, min = 1.0, max = 1000.0)]
    rate: f64,
    /// The axis of the tool frame along the edge.
    #[param(choice("x", "y", "z"), default = "x")]
    edge_axis: String,
}

/// The knife edge's speeds and acceleration.
#[derive(Debug)]
pub struct KnifeSpeed {
    arm: usize,
    info: StreamInfo,
    axis: Vector3<f64>,
    last: Option<(f64, Vector3<f64>)>,
}

impl KnifeSpeed {
    fn new(p: KnifeSpeedParams, ctx: &mut BuildContext<'_>) -> Result<Self, BuildError> {
        let arm = ctx.arm("arm", &p.arm)?;
        let rate = p.rate.min(1.0 / ctx.backend().control_period);
        let axis = match p.edge_axis.as_str() {
            "y" => Vector3::y(),
            "z" => Vector3::z(),
            _ => Vector3::x(),
        };
        Ok(KnifeSpeed {
            arm,
            info: StreamInfo {
                name: p.stream,
                rate,
                channels: ["along", "across", "down", "accel"]
                    .map(String::from)
                    .to_vec(),
            },
            axis,
            last: None,
        })
    }
}

impl Sensor for KnifeSpeed {
    fn stream(&self) -> StreamInfo {
        self.info.clone()
    }

    fn sample(&mut self, obs: &Observation, frame: &mut [f64]) -> Result<(), NodeError> {
        let arm = obs
            .arms
            .get(self.arm)
            .ok_or_else(|| NodeError::new("the arm is not observed"))?;
        let v = Vector3::new(arm.twist[0], arm.twist[1], arm.twist[2]);
        // The edge in the world, flattened onto the horizontal: slicing strokes are horizontal, and a
        // tilted knife must not turn its descent into "along" speed.
        let edge = arm.pose.rotation * self.axis;
        let along_dir = Vector3::new(edge.x, edge.y, 0.0);
        let along_dir = if along_dir.norm() > 1e-6 {
            along_dir.normalize()
        } else {
            Vector3::x()
        };
        let across_dir = Vector3::z().cross(&along_dir);
        let accel = match self.last {
            Some((t, last)) if obs.t > t => (v - last).norm() / (obs.t - t),
            _ => 0.0,
        };
        self.last = Some((obs.t, v));
        let values = [v.dot(&along_dir), v.dot(&across_dir), -v.z, accel];
        if frame.len() != values.len() {
            return Err(NodeError::new(format!(
                "asked for {} channels, publishes {}",
                frame.len(),
                values.len()
            )));
        }
        frame.copy_from_slice(&values);
        Ok(())
    }
}

sous_plugin_sdk::export_plugin!(EdgePackage);
