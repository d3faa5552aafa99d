//! The `dmp.slice_dmp` skill: the knife arm slices, stroke after stroke, until the tree stops it.
//!
//! On start the skill captures the knife's measured pose; every tick it steps a [`StrokeChain`] and
//! commands that pose displaced by the chain's offset (X and Z; Y and the orientation are held).
//! It stays Running until a condition pre-empts it (`Until(Skill("slice_dmp", …), Condition("event",
//! (is: "hit_board")))`), or succeeds after `strokes` strokes when that parameter is positive.
//!
//! The features φ come, from weakest to strongest, from the DMP file's fitted values, from a food file
//! (`phi_from`, its `dmp.phi_x` and `dmp.phi_z`, read with `sous-food`), from the node's own
//! `phi_x`/`phi_z`, and at run time from the blackboard key `phi_key` (a vector `[phi_x, phi_z]`,
//! where FoodNet writes them). A value that appears on the blackboard while
//! the skill runs takes effect at the next stroke.
//!
//! With `floor_key` (a stored pose: the board) the target descends at most at `landing_speed` once
//! it is within `landing` of that height. A deep stroke that breaks through a food's round bottom
//! then carries the knife onto the board at that speed, not at the stroke's; above the zone the
//! stroke is left as it is.
//!
//! With `plane_gain` above 0 the skill holds the plane of the cut: the knife's position across its
//! blade (the DMP frame's y axis, which the strokes never move) is kept where the slicing started by
//! an integral correction of the target, up to `plane_limit`. A Cartesian impedance gives way to a
//! steady sideways force by force/stiffness: on the sloped top of a round food's end the skin pushes
//! the edge towards the end with up to ten newtons before it opens, 3 mm at the Panda's 3000 N/m,
//! and the crack, and so the slice, would open that much nearer the end than asked.

use nalgebra::{Isometry3, Vector3};
use serde::Deserialize;
use sous_api::{
    ArmCommand, BuildContext, BuildError, KeyId, NodeError, Package, RegisterError, Registrar,
    Skill, Status, TickContext, Value, ValueType,
};
use sous_derive::NodeParams;
use sous_food::FoodFile;

use crate::dmp::{Phi, SliceDmp};
use crate::rollout::StrokeChain;

/// The registered name of the skill.
pub const NODE_NAME: &str = "dmp.slice_dmp";
/// The package trees `require` for it.
pub const PACKAGE_ID: &str = "sous.dmp";
/// The one-line summary.
pub const SUMMARY: &str =
    "Slice with the paper's DMP, stroke after stroke, adapted to the food by phi_x and phi_z.";
/// The DMP the skill uses unless told otherwise.
pub const DEFAULT_DMP: &str = "skills/slice_dmp/stroke.dmp.ron";
/// The blackboard key the skill reads φ from unless told otherwise.
pub const DEFAULT_PHI_KEY: &str = "phi";

/// The parameters of the skill: its schema, and what the framework's validated RON text parses into.
#[derive(Debug, Clone, Deserialize, NodeParams)]
#[serde(deny_unknown_fields)]
pub struct Params {
    /// The arm holding the knife.
    #[param(arm, default = "knife")]
    pub arm: String,
    /// The DMP file (RON) to roll out.
    #[param(path, default = DEFAULT_DMP)]
    pub dmp: String,
    /// A food file (`foods/NAME.ron`) whose `dmp.phi_x` and `dmp.phi_z` (cm) are used; empty to use
    /// the DMP's fitted values.
    #[param(default = "")]
    pub phi_from: String,
    /// Lateral amplitude phi_x, cm; overrides phi_from.
    #[serde(default)]
    pub phi_x: Option<f64>,
    /// Height displacement per stroke phi_z, cm; overrides phi_from.
    #[serde(default)]
    pub phi_z: Option<f64>,
    /// Blackboard key of a vector [phi_x, phi_z] that overrides the configured values once written.
    #[param(key, default = DEFAULT_PHI_KEY)]
    pub phi_key: String,
    /// Succeed after this many strokes; 0 runs until the tree stops the skill.
    #[param(default = 0)]
    pub strokes: u32,
    /// Axes of the displacement: world (X lateral, Z up) or the knife's start pose.
    #[param(choice("world", "tool"), default = "world")]
    pub frame: String,
    /// Blackboard key of a stored pose (the board) over which the knife lands slowly: within
    /// `landing` of its height the target descends at most at `landing_speed`, so that a knife that
    /// breaks through a round food's bottom meets the board at that speed, not at a deep stroke's.
    #[param(key)]
    #[serde(default)]
    pub floor_key: Option<String>,
    /// Height (m) above the `floor_key` pose where the landing begins.
    #[param(default = 0.02, min = 0.0, max = 0.2)]
    pub landing: f64,
    /// Largest descent speed (m/s) of the target in the landing zone.
    #[param(default = 0.02, min = 0.001, max = 0.25)]
    pub landing_speed: f64,
    /// Gain (1/s) of the integral correction that holds the knife in the plane where the slicing
    /// started, against a steady sideways push; 0 leaves the impedance alone.
    #[param(default = 0.0, min = 0.0, max = 50.0)]
    pub plane_gain: f64,
    /// Largest correction (m) of the plane hold.
    #[param(default = 0.004, min = 0.0, max = 0.02)]
    pub plane_limit: f64,
}

/// The φ of a food file (`foods/*.ron`, read with `sous-food`): its `dmp.phi_x` and `dmp.phi_z`.
/// An error names the file, and a syntax error its line and column.
pub fn phi_from_food_file(path: &std::path::Path) -> Result<Phi, String> {
    let food = FoodFile::from_file(path).map_err(|e| e.to_string())?;
    let phi = Phi {
        x: food.dmp.phi_x,
        z: food.dmp.phi_z,
    };
    phi.validate()
        .map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(phi)
}

/// The slicing skill. Built by [`build`]; see the module documentation.
#[derive(Debug)]
pub struct SliceDmpSkill {
    arms: [usize; 1],
    chain: StrokeChain,
    strokes: u32,
    configured_phi: Phi,
    phi_key: KeyId,
    tool_frame: bool,
    start_pose: Isometry3<f64>,
    last_board_phi: Option<[f64; 2]>,
    landing: Option<Landing>,
    plane: Option<PlaneHold>,
}

/// The integral hold of the cut's plane.
#[derive(Debug, Clone, Copy)]
struct PlaneHold {
    gain: f64,
    limit: f64,
    /// The plane's normal (world), the DMP frame's y axis, found at start.
    normal: Vector3<f64>,
    /// The correction added to the target along the normal (m).
    correction: f64,
}

/// The slow descent of the target over a stored floor.
#[derive(Debug, Clone, Copy)]
struct Landing {
    key: KeyId,
    height: f64,
    speed: f64,
    /// Height of the zone's top (world z), found at start.
    top: f64,
    /// The last commanded target height.
    last_z: f64,
}

impl SliceDmpSkill {
    /// A skill rolling `dmp` out on arm `arm` at features `phi`, stepped every `dt` seconds.
    pub fn new(
        dmp: SliceDmp,
        arm: usize,
        phi: Phi,
        dt: f64,
        phi_key: KeyId,
        strokes: u32,
        tool_frame: bool,
    ) -> Result<Self, crate::Error> {
        Ok(Self {
            arms: [arm],
            chain: make_chain(dmp, phi, dt, strokes)?,
            strokes,
            configured_phi: phi,
            phi_key,
            tool_frame,
            start_pose: Isometry3::identity(),
            last_board_phi: None,
            landing: None,
            plane: None,
        })
    }

    /// Lands the knife slowly over the pose stored at `key`: within `height` (m) above it the target
    /// descends at most at `speed` (m/s).
    pub fn with_landing(mut self, key: KeyId, height: f64, speed: f64) -> Self {
        self.landing = Some(Landing {
            key,
            height,
            speed,
            top: f64::NEG_INFINITY,
            last_z: 0.0,
        });
        self
    }

    /// Holds the knife in the plane where the slicing started: an integral correction of gain
    /// `gain` (1/s) on the measured offset across the blade, at most `limit` (m).
    pub fn with_plane_hold(mut self, gain: f64, limit: f64) -> Self {
        self.plane = (gain > 0.0 && limit > 0.0).then_some(PlaneHold {
            gain,
            limit,
            normal: Vector3::y(),
            correction: 0.0,
        });
        self
    }

    /// The stroke chain being rolled out.
    pub fn chain(&self) -> &StrokeChain {
        &self.chain
    }

    /// The blackboard's φ, when it holds a usable one that differs from the last seen.
    fn board_phi(&mut self, ctx: &TickContext<'_>) -> Result<Option<Phi>, NodeError> {
        let Some(value) = ctx.blackboard.get(self.phi_key) else {
            return Ok(None);
        };
        let Value::Vector(v) = value else {
            return Err(NodeError::new(format!(
                "blackboard `{}` must be a vector [phi_x, phi_z]",
                ctx.blackboard.name(self.phi_key)
            )));
        };
        let &[x, z] = v.as_slice() else {
            return Err(NodeError::new(format!(
                "blackboard `{}` must hold 2 numbers [phi_x, phi_z], it holds {}",
                ctx.blackboard.name(self.phi_key),
                v.len()
            )));
        };
        if self.last_board_phi == Some([x, z]) {
            return Ok(None);
        }
        let phi = Phi { x, z };
        phi.validate().map_err(|e| NodeError::new(e.to_string()))?;
        self.last_board_phi = Some([x, z]);
        Ok(Some(phi))
    }

    fn command(&self, offset: [f64; 3]) -> Isometry3<f64> {
        let d = Vector3::new(offset[0], offset[1], offset[2]);
        let d = if self.tool_frame {
            self.start_pose.rotation * d
        } else {
            d
        };
        let mut target = self.start_pose;
        target.translation.vector += d;
        target
    }
}

impl Skill for SliceDmpSkill {
    fn start(&mut self, ctx: &mut TickContext<'_>) -> Result<(), NodeError> {
        let arm = self.arms[0];
        let state = ctx
            .obs
            .arms
            .get(arm)
            .ok_or_else(|| NodeError::new(format!("no arm with index {arm}")))?;
        self.start_pose = state.pose;
        if let Some(l) = self.landing.as_mut() {
            let Some(Value::Pose(floor)) = ctx.blackboard.get(l.key) else {
                return Err(NodeError::new(format!(
                    "blackboard `{}` holds no pose yet: the floor to land on has not been found",
                    ctx.blackboard.name(l.key)
                )));
            };
            l.top = floor.translation.vector.z + l.height;
            l.last_z = state.pose.translation.vector.z;
        }
        if (ctx.dt - self.chain.dt()).abs() > 1e-12 {
            // Rebuilding allocates, but only when the control period differs from the one at build.
            let dmp = self.chain.dmp().clone();
            self.chain = make_chain(dmp, self.configured_phi, ctx.dt, self.strokes)
                .map_err(|e| NodeError::new(e.to_string()))?;
        }
        if let Some(hold) = self.plane.as_mut() {
            hold.normal = if self.tool_frame {
                self.start_pose.rotation * Vector3::y()
            } else {
                Vector3::y()
            };
            hold.correction = 0.0;
        }
        self.chain.reset();
        self.last_board_phi = None;
        let phi = self.board_phi(ctx)?.unwrap_or(self.configured_phi);
        self.chain
            .set_phi(phi)
            .map_err(|e| NodeError::new(e.to_string()))?;
        Ok(())
    }

    fn tick(&mut self, ctx: &mut TickContext<'_>) -> Result<Status, NodeError> {
        if let Some(phi) = self.board_phi(ctx)? {
            self.chain
                .set_phi(phi)
                .map_err(|e| NodeError::new(e.to_string()))?;
        }
        let sample = self.chain.step();
        let arm = self.arms[0];
        let base = ctx
            .commands
            .get(arm)
            .copied()
            .unwrap_or_else(|| ArmCommand::hold(self.start_pose));
        let mut target = self.command(sample.offset);
        if let Some(l) = self.landing.as_mut() {
            let z = &mut target.translation.vector.z;
            if *z < l.top {
                // Down at most at the landing speed, and from above the zone only to its top.
                *z = z.max((l.last_z - l.speed * ctx.dt).min(l.top.max(*z)));
            }
            l.last_z = *z;
        }
        if let Some(hold) = self.plane.as_mut()
            && let Some(state) = ctx.obs.arms.get(arm)
        {
            // The strokes never move the target along the normal: its offset there is the plane's.
            let off = hold
                .normal
                .dot(&(target.translation.vector - state.pose.translation.vector));
            hold.correction =
                (hold.correction + hold.gain * off * ctx.dt).clamp(-hold.limit, hold.limit);
            target.translation.vector += hold.normal * hold.correction;
        }
        ctx.commands.set(arm, base.with_target(target))?;
        Ok(if sample.finished {
            Status::Success
        } else {
            Status::Running
        })
    }

    fn arms(&self) -> &[usize] {
        &self.arms
    }
}

fn make_chain(dmp: SliceDmp, phi: Phi, dt: f64, strokes: u32) -> Result<StrokeChain, crate::Error> {
    let chain = StrokeChain::new(dmp, phi, dt)?;
    Ok(if strokes > 0 {
        chain.with_max_strokes(strokes)
    } else {
        chain
    })
}

/// Builds the skill from its parameters.
pub fn build(p: Params, ctx: &mut BuildContext<'_>) -> Result<SliceDmpSkill, BuildError> {
    let arm = ctx.arm("arm", &p.arm)?;
    let dmp_path = ctx.path(&p.dmp);
    let dmp = SliceDmp::load(&dmp_path).map_err(|e| BuildError::param("dmp", e.to_string()))?;
    let mut phi = dmp.phi;
    if !p.phi_from.is_empty() {
        phi = phi_from_food_file(&ctx.path(&p.phi_from))
            .map_err(|e| BuildError::param("phi_from", e))?;
    }
    for (name, value, slot) in [
        ("phi_x", p.phi_x, &mut phi.x),
        ("phi_z", p.phi_z, &mut phi.z),
    ] {
        if let Some(value) = value {
            if !value.is_finite() {
                return Err(BuildError::param(name, format!("{name} must be finite")));
            }
            *slot = value;
        }
    }
    let frame_tool = match p.frame.as_str() {
        "world" => false,
        "tool" => true,
        other => {
            return Err(BuildError::param(
                "frame",
                format!("frame must be world or tool, not `{other}`"),
            ));
        }
    };
    // φ on the blackboard is an override: FoodNet (or the tree) may write it, and until something
    // does the configured φ holds, so nothing has to write it.
    let key = ctx.reads_if_set("phi_key", &p.phi_key, ValueType::Vector)?;
    let floor = match &p.floor_key {
        Some(k) => Some(ctx.reads("floor_key", k, ValueType::Pose)?),
        None => None,
    };
    let dt = ctx.backend().control_period;
    let skill = SliceDmpSkill::new(dmp, arm, phi, dt, key, p.strokes, frame_tool)
        .map_err(|e| BuildError::new(e.to_string()))?;
    let skill = skill.with_plane_hold(p.plane_gain, p.plane_limit);
    Ok(match floor {
        Some(key) => skill.with_landing(key, p.landing, p.landing_speed),
        None => skill,
    })
}

/// The `sous.dmp` package: registers `dmp.slice_dmp`.
#[derive(Debug, Clone, Copy, Default)]
pub struct DmpPackage;

impl Package for DmpPackage {
    fn id(&self) -> &str {
        PACKAGE_ID
    }

    fn version(&self) -> &str {
        env!("CARGO_PKG_VERSION")
    }

    fn register(&self, registrar: &mut dyn Registrar) -> Result<(), RegisterError> {
        register(registrar)
    }
}

/// Registers the node kinds of this crate.
pub fn register(registrar: &mut dyn Registrar) -> Result<(), RegisterError> {
    registrar.skill(NODE_NAME, SUMMARY, build)
}
