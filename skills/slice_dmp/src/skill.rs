//! The `dmp.slice_dmp` skill: the knife arm slices, stroke after stroke, until the tree stops it.
//!
//! On start the skill captures the knife's measured pose; every tick it steps a [`StrokeChain`] and
//! commands that pose displaced by the chain's offset (X and Z; Y and the orientation are held).
//! It stays Running until a condition pre-empts it (`Until(Skill("slice_dmp", …), Condition("event",
//! (is: "hit_board")))`), or succeeds after `strokes` strokes when that parameter is positive.
//!
//! The features φ come, from weakest to strongest, from the DMP file's fitted values, from a food file
//! (`phi_from`), from the node's own `phi_x`/`phi_z`, and at run time from the blackboard key `phi_key`
//! (a vector `[phi_x, phi_z]`, where FoodNet writes them). A value that appears on the blackboard while
//! the skill runs takes effect at the next stroke.

use nalgebra::{Isometry3, Vector3};
use serde::Deserialize;
use sous_api::{
    ArmCommand, BuildContext, BuildError, Factory, KeyId, Literal, NodeError, NodeKind, NodeSpec,
    Package, ParamSpec, ParamType, RegisterError, Registrar, Skill, Status, TickContext, Value,
    ValueType,
};

use crate::dmp::{Phi, SliceDmp};
use crate::rollout::StrokeChain;

/// The registered name of the skill.
pub const NODE_NAME: &str = "dmp.slice_dmp";
/// The package trees `require` for it.
pub const PACKAGE_ID: &str = "sous.dmp";
/// The DMP the skill uses unless told otherwise.
pub const DEFAULT_DMP: &str = "skills/slice_dmp/stroke.dmp.ron";
/// The blackboard key the skill reads φ from unless told otherwise.
pub const DEFAULT_PHI_KEY: &str = "phi";

/// The node description: name, summary and parameters.
pub fn spec() -> NodeSpec {
    NodeSpec {
        name: NODE_NAME.into(),
        kind: NodeKind::Skill,
        summary: "Slice with the paper's DMP, stroke after stroke, adapted to the food by phi_x and phi_z."
            .into(),
        params: vec![
            ParamSpec::optional(
                "arm",
                ParamType::Arm,
                Literal::Text("knife".into()),
                "The arm holding the knife.",
            ),
            ParamSpec::optional(
                "dmp",
                ParamType::Path,
                Literal::Text(DEFAULT_DMP.into()),
                "The DMP file (RON) to roll out.",
            ),
            ParamSpec::optional(
                "phi_from",
                ParamType::Text,
                Literal::Text(String::new()),
                "A food file (RON) with numeric fields phi_x and phi_z, cm; empty to use the DMP's fitted values.",
            ),
            ParamSpec::omittable(
                "phi_x",
                ParamType::NUMBER,
                "Lateral amplitude phi_x, cm; overrides phi_from.",
            ),
            ParamSpec::omittable(
                "phi_z",
                ParamType::NUMBER,
                "Height displacement per stroke phi_z, cm; overrides phi_from.",
            ),
            ParamSpec::optional(
                "phi_key",
                ParamType::Key,
                Literal::Text(DEFAULT_PHI_KEY.into()),
                "Blackboard key of a vector [phi_x, phi_z] that overrides the configured values once written.",
            ),
            ParamSpec::optional(
                "strokes",
                ParamType::Integer { min: Some(0), max: None },
                Literal::Integer(0),
                "Succeed after this many strokes; 0 runs until the tree stops the skill.",
            ),
            ParamSpec::optional(
                "frame",
                ParamType::Choice(vec!["world".into(), "tool".into()]),
                Literal::Text("world".into()),
                "Axes of the displacement: world (X lateral, Z up) or the knife's start pose.",
            ),
        ],
    }
}

/// The parameters of the skill, as the framework hands them over (RON).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct Params {
    #[serde(default = "default_arm")]
    arm: String,
    #[serde(default = "default_dmp")]
    dmp: String,
    #[serde(default)]
    phi_from: String,
    #[serde(default)]
    phi_x: Option<f64>,
    #[serde(default)]
    phi_z: Option<f64>,
    #[serde(default = "default_phi_key")]
    phi_key: String,
    #[serde(default)]
    strokes: u32,
    #[serde(default = "default_frame")]
    frame: String,
}

fn default_arm() -> String {
    "knife".into()
}
fn default_dmp() -> String {
    DEFAULT_DMP.into()
}
fn default_phi_key() -> String {
    DEFAULT_PHI_KEY.into()
}
fn default_frame() -> String {
    "world".into()
}

/// Reads `phi_x` and `phi_z` from a food file: numeric fields of those names anywhere in the RON text,
/// outside comments, so that the food format can nest them as it likes.
pub fn phi_from_food_text(text: &str) -> Result<Phi, String> {
    let clean = strip_comments(text);
    let find = |name: &str| -> Result<f64, String> {
        let mut found = None;
        let bytes = clean.as_bytes();
        let mut from = 0;
        while let Some(pos) = clean[from..].find(name) {
            let at = from + pos;
            from = at + name.len();
            let before_ok = at == 0 || !is_ident(bytes[at - 1]);
            let after = clean[from..].trim_start();
            let after_ok =
                !clean[from..].starts_with(|c: char| c.is_ascii_alphanumeric() || c == '_');
            if !(before_ok && after_ok && after.starts_with(':')) {
                continue;
            }
            let value = after[1..].trim_start();
            let end = value
                .find(|c: char| !(c.is_ascii_digit() || "+-.eE".contains(c)))
                .unwrap_or(value.len());
            let number: f64 = value[..end].parse().map_err(|_| {
                let line = clean[..at].matches('\n').count() + 1;
                format!("line {line}: {name} is not a number")
            })?;
            if found.is_some() {
                return Err(format!("{name} appears more than once"));
            }
            found = Some(number);
        }
        found.ok_or_else(|| format!("no field {name}"))
    };
    let phi = Phi {
        x: find("phi_x")?,
        z: find("phi_z")?,
    };
    phi.validate().map_err(|e| e.to_string())?;
    Ok(phi)
}

fn is_ident(b: u8) -> bool {
    b.is_ascii_alphanumeric() || b == b'_'
}

/// Blanks out `//` and `/* */` comments, keeping line breaks so that line numbers stay right.
fn strip_comments(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut chars = text.chars().peekable();
    let mut in_string = false;
    while let Some(c) = chars.next() {
        if in_string {
            out.push(c);
            if c == '\\' {
                if let Some(n) = chars.next() {
                    out.push(n);
                }
            } else if c == '"' {
                in_string = false;
            }
            continue;
        }
        match (c, chars.peek()) {
            ('"', _) => {
                in_string = true;
                out.push(c);
            }
            ('/', Some('/')) => {
                for n in chars.by_ref() {
                    if n == '\n' {
                        out.push('\n');
                        break;
                    }
                }
            }
            ('/', Some('*')) => {
                chars.next();
                let mut prev = ' ';
                for n in chars.by_ref() {
                    if n == '\n' {
                        out.push('\n');
                    }
                    if prev == '*' && n == '/' {
                        break;
                    }
                    prev = n;
                }
            }
            _ => out.push(c),
        }
    }
    out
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
        })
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
        if (ctx.dt - self.chain.dt()).abs() > 1e-12 {
            // Rebuilding allocates, but only when the control period differs from the one at build.
            let dmp = self.chain.dmp().clone();
            self.chain = make_chain(dmp, self.configured_phi, ctx.dt, self.strokes)
                .map_err(|e| NodeError::new(e.to_string()))?;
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
        ctx.commands
            .set(arm, base.with_target(self.command(sample.offset)))?;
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

/// Builds the skill from its validated parameters (RON text).
pub fn build(params: &str, ctx: &mut BuildContext<'_>) -> Result<Box<dyn Skill>, BuildError> {
    let p: Params =
        ron::from_str(params).map_err(|e| BuildError::new(format!("slice_dmp parameters: {e}")))?;
    let arm = ctx.arm("arm", &p.arm)?;
    let dmp_path = ctx.path(&p.dmp);
    let dmp = SliceDmp::load(&dmp_path).map_err(|e| BuildError::param("dmp", e.to_string()))?;
    let mut phi = dmp.phi;
    if !p.phi_from.is_empty() {
        let path = ctx.path(&p.phi_from);
        let located = |e: String| BuildError::param("phi_from", format!("{}: {e}", path.display()));
        let text = std::fs::read_to_string(&path).map_err(|e| located(e.to_string()))?;
        phi = phi_from_food_text(&text).map_err(located)?;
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
    let key = ctx
        .blackboard
        .declare(&p.phi_key, ValueType::Vector)
        .map_err(|e| BuildError::param("phi_key", e.to_string()))?;
    let dt = ctx.backend.control_period;
    let skill = SliceDmpSkill::new(dmp, arm, phi, dt, key, p.strokes, frame_tool)
        .map_err(|e| BuildError::new(e.to_string()))?;
    Ok(Box::new(skill))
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
    registrar.register(spec(), Factory::Skill(Box::new(build)))
}
