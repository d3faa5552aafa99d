//! Robot kinematics from URDF: forward kinematics, geometric Jacobian, damped-least-squares inverse
//! kinematics.
//!
//! A [`RobotModel`] is read from a URDF file (urdf-rs); a [`Chain`] is the serial path from one link to
//! another (usually from the base to a flange or tool link). Fixed joints along the path are folded into
//! the origins of the movable joints, so evaluating a chain costs one rigid transform per movable joint.
//! Everything is plain nalgebra 0.35, so callers share one set of math types with `sous-api`.
//!
//! Conventions, those of URDF: a joint's origin `rpy` is `Rz(yaw)·Ry(pitch)·Rx(roll)`; a revolute joint
//! turns about its `axis` in the joint frame; the Jacobian is expressed in the chain's base frame, linear
//! rows first (`v = J_v q̇`, `ω = J_ω q̇`), with the linear part taken at the tip's origin.
//!
//! Errors that come from a file name the file and, where the offending element can be found in its text,
//! the line and column, so a command line can print `path:line:col: message`.

use nalgebra::{
    DVector, Isometry3, Matrix6, Matrix6xX, Translation3, Unit, UnitQuaternion, Vector3, Vector6,
};
use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};

/// Why a URDF could not be used or a kinematic query could not be answered.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum KinError {
    /// The file could not be read.
    #[error("{path}: cannot read: {message}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What the operating system said.
        message: String,
    },
    /// The file is not valid URDF (XML syntax or schema).
    #[error("{path}: not a valid URDF: {message}")]
    Parse {
        /// The file (or `<string>`).
        path: PathBuf,
        /// What the URDF parser said.
        message: String,
    },
    /// The URDF is well formed but describes something sous cannot use; located where possible.
    #[error("{path}:{line}:{col}: {message}")]
    Invalid {
        /// The file (or `<string>`).
        path: PathBuf,
        /// 1-based line of the offending element (0 when it could not be found).
        line: usize,
        /// 1-based column of the offending element (0 when it could not be found).
        col: usize,
        /// What is wrong.
        message: String,
    },
    /// No link of that name; the message lists the links there are.
    #[error("no link named `{name}`{hint}")]
    UnknownLink {
        /// The name asked for.
        name: String,
        /// A "did you mean" hint, or the list of links.
        hint: String,
    },
    /// A joint vector of the wrong length.
    #[error("expected {expected} joint values, got {got}")]
    DofMismatch {
        /// The chain's number of movable joints.
        expected: usize,
        /// The number given.
        got: usize,
    },
    /// A joint value that is not a finite number.
    #[error("joint value {index} is not finite ({value})")]
    NotFinite {
        /// Index of the joint.
        index: usize,
        /// The value.
        value: f64,
    },
}

/// How a movable joint moves.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointKind {
    /// Turns about its axis, within limits.
    Revolute,
    /// Turns about its axis without limits.
    Continuous,
    /// Slides along its axis.
    Prismatic,
}

/// Position, velocity and effort limits of one joint, from the URDF `<limit>` element.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointLimits {
    /// Lowest position (rad or m); `-inf` for a continuous joint.
    pub lower: f64,
    /// Highest position (rad or m); `+inf` for a continuous joint.
    pub upper: f64,
    /// Largest speed (rad/s or m/s).
    pub velocity: f64,
    /// Largest effort (Nm or N).
    pub effort: f64,
}

impl JointLimits {
    /// `q` moved into `[lower, upper]`.
    pub fn clamp(&self, q: f64) -> f64 {
        q.clamp(self.lower, self.upper)
    }
}

/// One movable joint of a chain, with every fixed transform before it folded into its origin.
#[derive(Debug, Clone, PartialEq)]
pub struct ChainJoint {
    /// The joint's name in the URDF.
    pub name: String,
    /// Transform from the previous movable joint's frame (or the chain base) to this joint's frame at q = 0.
    pub origin: Isometry3<f64>,
    /// Axis of motion in the joint frame.
    pub axis: Unit<Vector3<f64>>,
    /// Revolute, continuous or prismatic.
    pub kind: JointKind,
    /// Limits from the URDF.
    pub limits: JointLimits,
}

impl ChainJoint {
    /// `t` followed by this joint's motion at `q`. A revolute joint turns `t` without moving its
    /// origin, so only the rotations are composed: composing the whole transform would add the
    /// rotated zero offset, which changes nothing but the sign of a zero.
    fn apply_motion(&self, t: &mut Isometry3<f64>, q: f64) {
        match self.kind {
            JointKind::Revolute | JointKind::Continuous => {
                t.rotation *= UnitQuaternion::from_axis_angle(&self.axis, q);
            }
            JointKind::Prismatic => *t *= Translation3::from(self.axis.into_inner() * q),
        }
    }
}

#[derive(Debug, Clone)]
struct UrdfJoint {
    name: String,
    parent: String,
    child: String,
    origin: Isometry3<f64>,
    axis: Vector3<f64>,
    kind: Option<JointKind>,
    limits: JointLimits,
}

/// A robot read from URDF: its links and the joints between them.
#[derive(Debug, Clone)]
pub struct RobotModel {
    name: String,
    source: PathBuf,
    links: Vec<String>,
    joints: Vec<UrdfJoint>,
}

/// Finds `name="<value>"` in a URDF text, to give a located error (1-based line and column).
fn locate(text: &str, attr_value: &str) -> (usize, usize) {
    for quote in ['"', '\''] {
        let needle = format!("name={quote}{attr_value}{quote}");
        if let Some(pos) = text.find(&needle) {
            let before = &text[..pos];
            let line = before.matches('\n').count() + 1;
            let col = pos - before.rfind('\n').map_or(0, |p| p + 1) + 1;
            return (line, col);
        }
    }
    (0, 0)
}

fn pose_to_isometry(pose: &urdf_rs::Pose) -> Isometry3<f64> {
    let [x, y, z] = pose.xyz.0;
    let [r, p, yaw] = pose.rpy.0;
    Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_euler_angles(r, p, yaw),
    )
}

/// Levenshtein distance, for "did you mean" hints on link names.
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut cur = vec![i + 1; b.len() + 1];
        for (j, cb) in b.iter().enumerate() {
            let cost = usize::from(ca != *cb);
            cur[j + 1] = (prev[j] + cost).min(prev[j + 1] + 1).min(cur[j] + 1);
        }
        prev = cur;
    }
    prev[b.len()]
}

/// The most links (and so joints) a URDF may have: a bimanual robot with hands has about a hundred.
pub const MAX_LINKS: usize = 1000;
/// The most joints on the path from the root to any link.
pub const MAX_CHAIN: usize = 64;
/// The deepest XML element nesting read (a URDF nests about five levels).
pub const MAX_XML_DEPTH: usize = 64;
/// The most XML elements read (the Panda's URDF has about 150; a thousand links with visuals and
/// collisions about 10 000).
pub const MAX_XML_ELEMENTS: usize = 100_000;
/// The largest translation of a joint origin along any axis (m).
pub const MAX_OFFSET: f64 = 10.0;
/// The largest magnitude of a revolute joint limit (rad): two turns each way; a joint that turns
/// further is continuous.
pub const MAX_REVOLUTE: f64 = 4.0 * std::f64::consts::PI;
/// The largest magnitude of a prismatic joint limit (m).
pub const MAX_PRISMATIC: f64 = 10.0;
/// The largest velocity limit (rad/s or m/s), far above any manipulator's (the Panda's is 2.6 rad/s).
pub const MAX_VELOCITY: f64 = 1000.0;
/// The largest effort limit (Nm or N), far above any manipulator's (the Panda's is 87 Nm).
pub const MAX_EFFORT: f64 = 1.0e6;

/// How deep XML elements nest in `text` and how many there are, counted without parsing: the URDF
/// parser is recursive and slow on huge files, so a file of millions of (nested) elements must be
/// refused before it reaches it. Returns the byte offset of the first element beyond
/// [`MAX_XML_DEPTH`] or [`MAX_XML_ELEMENTS`], with what is wrong.
fn xml_beyond_limits(text: &str) -> Option<(usize, String)> {
    let b = text.as_bytes();
    let mut depth = 0usize;
    let mut elements = 0usize;
    let mut i = 0;
    while i < b.len() {
        if b[i] != b'<' {
            i += 1;
            continue;
        }
        let rest = &text[i..];
        let at = i;
        let skip_to = move |end: &str| rest.find(end).map_or(b.len(), |p| at + p + end.len());
        if rest.starts_with("<!--") {
            i = skip_to("-->");
        } else if rest.starts_with("<![CDATA[") {
            i = skip_to("]]>");
        } else if rest.starts_with("<?") {
            i = skip_to("?>");
        } else if rest.starts_with("<!") {
            i = skip_to(">");
        } else if rest.starts_with("</") {
            depth = depth.saturating_sub(1);
            i = skip_to(">");
        } else {
            // An opening tag: find its end outside quoted attribute values.
            let start = i;
            let mut quote = None;
            i += 1;
            while i < b.len() {
                match (quote, b[i]) {
                    (None, q @ (b'"' | b'\'')) => quote = Some(q),
                    (Some(q), c) if c == q => quote = None,
                    (None, b'>') => break,
                    _ => {}
                }
                i += 1;
            }
            elements += 1;
            if elements > MAX_XML_ELEMENTS {
                return Some((
                    start,
                    format!("the file has more than {MAX_XML_ELEMENTS} XML elements"),
                ));
            }
            let self_closing = i > 0 && i < b.len() && b[i - 1] == b'/';
            if !self_closing {
                depth += 1;
                if depth > MAX_XML_DEPTH {
                    return Some((
                        start,
                        format!("XML elements nest deeper than {MAX_XML_DEPTH} levels"),
                    ));
                }
            }
            i += 1;
        }
    }
    None
}

/// Line and column (1-based) of a byte offset.
fn line_col(text: &str, pos: usize) -> (usize, usize) {
    let pos = pos.min(text.len());
    let before = text.get(..pos).unwrap_or(text);
    let line = before.matches('\n').count() + 1;
    let col = before.len() - before.rfind('\n').map_or(0, |p| p + 1) + 1;
    (line, col)
}

fn finite3(v: &[f64; 3]) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// Checks one joint's numbers: origin, axis and limits (see `docs/inputs.md`).
fn check_joint_numbers(j: &urdf_rs::Joint, kind: Option<JointKind>) -> Result<(), String> {
    let name = &j.name;
    let (xyz, rpy) = (&j.origin.xyz.0, &j.origin.rpy.0);
    if !finite3(xyz) || !finite3(rpy) {
        return Err(format!(
            "joint `{name}` has a non-finite origin (xyz {xyz:?}, rpy {rpy:?})"
        ));
    }
    if xyz.iter().any(|v| v.abs() > MAX_OFFSET) {
        return Err(format!(
            "joint `{name}` has an origin {xyz:?} m farther than {MAX_OFFSET} m along an axis"
        ));
    }
    let axis = Vector3::from(j.axis.xyz.0);
    if !finite3(&j.axis.xyz.0) || (kind.is_some() && axis.norm() <= 1e-9) {
        return Err(format!("joint `{name}` has a zero or invalid axis"));
    }
    let l = &j.limit;
    for (what, v) in [
        ("lower", l.lower),
        ("upper", l.upper),
        ("velocity", l.velocity),
        ("effort", l.effort),
    ] {
        if !v.is_finite() {
            return Err(format!(
                "joint `{name}` has a non-finite {what} limit ({v})"
            ));
        }
    }
    let Some(kind) = kind else {
        return Ok(());
    };
    if kind != JointKind::Continuous {
        let max = if kind == JointKind::Prismatic {
            MAX_PRISMATIC
        } else {
            MAX_REVOLUTE
        };
        if l.lower > l.upper {
            return Err(format!(
                "joint `{name}` has limits lower = {}, upper = {}; lower must not exceed upper",
                l.lower, l.upper
            ));
        }
        if l.lower.abs() > max || l.upper.abs() > max {
            return Err(format!(
                "joint `{name}` has limits lower = {}, upper = {}; they must be within ±{max:.4}",
                l.lower, l.upper
            ));
        }
        for (what, v, max) in [
            ("velocity", l.velocity, MAX_VELOCITY),
            ("effort", l.effort, MAX_EFFORT),
        ] {
            if !(v > 0.0 && v <= max) {
                return Err(format!(
                    "joint `{name}` needs a positive {what} limit of at most {max}, got {v}"
                ));
            }
        }
    } else if !(l.velocity >= 0.0
        && l.velocity <= MAX_VELOCITY
        && l.effort >= 0.0
        && l.effort <= MAX_EFFORT)
    {
        return Err(format!(
            "joint `{name}` has velocity {} and effort {} limits; they must be within 0..={MAX_VELOCITY} and 0..={MAX_EFFORT}",
            l.velocity, l.effort
        ));
    }
    Ok(())
}

impl RobotModel {
    /// Reads a URDF file (at most [`sous_api::input::MAX_TEXT_BYTES`]).
    pub fn from_urdf_file(path: impl AsRef<Path>) -> Result<Self, KinError> {
        let path = path.as_ref();
        let text = sous_api::input::read_text(path).map_err(|e| KinError::Io {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        Self::from_urdf_str(&text, path)
    }

    /// Reads URDF text; `source` names it in error messages.
    ///
    /// Besides the URDF schema, it checks that the joints form one tree (one root link, every link
    /// named once, every joint between two defined links, no link the child of two joints, no
    /// cycle), at most [`MAX_LINKS`] links, at most [`MAX_CHAIN`] joints from the root to any link,
    /// and every number finite and in range (origins within [`MAX_OFFSET`], non-zero axes of movable
    /// joints, limits `lower <= upper`, positive velocity and effort): a model that loads can be
    /// walked without ever looping.
    pub fn from_urdf_str(text: &str, source: impl AsRef<Path>) -> Result<Self, KinError> {
        let source = source.as_ref().to_path_buf();
        if let Some((pos, message)) = xml_beyond_limits(text) {
            let (line, col) = line_col(text, pos);
            return Err(KinError::Invalid {
                path: source,
                line,
                col,
                message,
            });
        }
        let robot = urdf_rs::read_from_string(text).map_err(|e| KinError::Parse {
            path: source.clone(),
            message: e.to_string(),
        })?;
        let invalid = |name: &str, message: String| {
            let (line, col) = locate(text, name);
            KinError::Invalid {
                path: source.clone(),
                line,
                col,
                message,
            }
        };
        if robot.links.len() > MAX_LINKS || robot.joints.len() > MAX_LINKS {
            return Err(KinError::Invalid {
                path: source.clone(),
                line: 1,
                col: 1,
                message: format!(
                    "the URDF has {} links and {} joints; sous reads at most {MAX_LINKS} of each",
                    robot.links.len(),
                    robot.joints.len()
                ),
            });
        }
        if robot.links.is_empty() {
            return Err(KinError::Invalid {
                path: source.clone(),
                line: 1,
                col: 1,
                message: "the URDF has no links".into(),
            });
        }
        let links: Vec<String> = robot.links.iter().map(|l| l.name.clone()).collect();
        let mut link_index: HashMap<&str, usize> = HashMap::with_capacity(links.len());
        for (i, l) in links.iter().enumerate() {
            if link_index.insert(l.as_str(), i).is_some() {
                return Err(invalid(l, format!("two links are named `{l}`")));
            }
        }
        let mut joint_names: HashSet<&str> = HashSet::with_capacity(robot.joints.len());
        let mut parent_of: Vec<Option<usize>> = vec![None; links.len()];
        let mut children: Vec<Vec<usize>> = vec![Vec::new(); links.len()];
        let mut joints = Vec::with_capacity(robot.joints.len());
        for j in &robot.joints {
            if !joint_names.insert(j.name.as_str()) {
                return Err(invalid(
                    &j.name,
                    format!("two joints are named `{}`", j.name),
                ));
            }
            let mut ends = [0usize; 2];
            for (end, link) in ends.iter_mut().zip([&j.parent.link, &j.child.link]) {
                *end = *link_index.get(link.as_str()).ok_or_else(|| {
                    invalid(
                        &j.name,
                        format!(
                            "joint `{}` refers to link `{link}`, which is not defined",
                            j.name
                        ),
                    )
                })?;
            }
            let [parent, child] = ends;
            if parent == child {
                return Err(invalid(
                    &j.name,
                    format!(
                        "joint `{}` has link `{}` as both parent and child; a URDF must be a tree",
                        j.name, j.child.link
                    ),
                ));
            }
            if parent_of[child].is_some() {
                return Err(invalid(
                    &j.name,
                    format!(
                        "link `{}` has two parent joints; a URDF must be a tree",
                        j.child.link
                    ),
                ));
            }
            parent_of[child] = Some(parent);
            children[parent].push(child);
            let kind = match j.joint_type {
                urdf_rs::JointType::Fixed => None,
                urdf_rs::JointType::Revolute => Some(JointKind::Revolute),
                urdf_rs::JointType::Continuous => Some(JointKind::Continuous),
                urdf_rs::JointType::Prismatic => Some(JointKind::Prismatic),
                ref other => {
                    return Err(invalid(
                        &j.name,
                        format!(
                            "joint `{}` is of type {other:?}; sous supports revolute, continuous, prismatic and fixed joints",
                            j.name
                        ),
                    ));
                }
            };
            check_joint_numbers(j, kind).map_err(|m| invalid(&j.name, m))?;
            let axis = Vector3::from(j.axis.xyz.0);
            let origin = pose_to_isometry(&j.origin);
            let limits = match kind {
                Some(JointKind::Continuous) => JointLimits {
                    lower: f64::NEG_INFINITY,
                    upper: f64::INFINITY,
                    velocity: j.limit.velocity,
                    effort: j.limit.effort,
                },
                _ => JointLimits {
                    lower: j.limit.lower,
                    upper: j.limit.upper,
                    velocity: j.limit.velocity,
                    effort: j.limit.effort,
                },
            };
            joints.push(UrdfJoint {
                name: j.name.clone(),
                parent: j.parent.link.clone(),
                child: j.child.link.clone(),
                origin,
                axis,
                kind,
                limits,
            });
        }
        // One root, and every link reachable from it within MAX_CHAIN joints: then the joints form
        // a tree (each link has at most one parent, so a cycle would leave its links unreachable).
        let roots: Vec<usize> = (0..links.len())
            .filter(|&i| parent_of[i].is_none())
            .collect();
        let root = match roots.as_slice() {
            [r] => *r,
            [] => {
                return Err(KinError::Invalid {
                    path: source.clone(),
                    line: 1,
                    col: 1,
                    message: "the URDF has no root link: every link is a joint's child, so its joints form a cycle".into(),
                });
            }
            [_, second, ..] => {
                let names: Vec<&str> = roots.iter().take(5).map(|&i| links[i].as_str()).collect();
                return Err(invalid(
                    &links[*second],
                    format!(
                        "the URDF has {} root links ({}{}); its joints must connect all links into one tree",
                        roots.len(),
                        names.join(", "),
                        if roots.len() > 5 { ", …" } else { "" }
                    ),
                ));
            }
        };
        let mut depth: Vec<Option<usize>> = vec![None; links.len()];
        depth[root] = Some(0);
        let mut queue = std::collections::VecDeque::from([root]);
        while let Some(l) = queue.pop_front() {
            let d = depth[l].unwrap_or(0) + 1;
            for &c in &children[l] {
                if d > MAX_CHAIN {
                    return Err(invalid(
                        &links[c],
                        format!(
                            "link `{}` is more than {MAX_CHAIN} joints from the root link",
                            links[c]
                        ),
                    ));
                }
                depth[c] = Some(d);
                queue.push_back(c);
            }
        }
        if let Some(l) = (0..links.len()).find(|&i| depth[i].is_none()) {
            return Err(invalid(
                &links[l],
                format!(
                    "link `{}` cannot be reached from the root link `{}`: its joints form a cycle",
                    links[l], links[root]
                ),
            ));
        }
        Ok(RobotModel {
            name: robot.name,
            source,
            links,
            joints,
        })
    }

    /// The robot's name in the URDF.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Every link name, in file order.
    pub fn links(&self) -> &[String] {
        &self.links
    }

    /// The root link: the one link that is no joint's child.
    pub fn root(&self) -> Option<&str> {
        self.links
            .iter()
            .find(|l| !self.joints.iter().any(|j| &j.child == *l))
            .map(String::as_str)
    }

    fn unknown_link(&self, name: &str) -> KinError {
        let best = self
            .links
            .iter()
            .map(|l| (edit_distance(name, l), l))
            .min_by_key(|(d, _)| *d);
        let hint = match best {
            Some((d, l)) if d <= 3 => format!(" in {}; did you mean `{l}`?", self.source.display()),
            _ => format!(
                " in {}; links: {}",
                self.source.display(),
                self.links.join(", ")
            ),
        };
        KinError::UnknownLink {
            name: name.to_string(),
            hint,
        }
    }

    /// The serial chain from the root link to `tip`.
    pub fn chain_to(&self, tip: &str) -> Result<Chain, KinError> {
        let root = self.root().ok_or_else(|| KinError::Invalid {
            path: self.source.clone(),
            line: 0,
            col: 0,
            message: "the URDF has no root link (its joints form a cycle)".into(),
        })?;
        let root = root.to_string();
        self.chain(&root, tip)
    }

    /// The serial chain from link `base` to link `tip` (`tip` must descend from `base`).
    pub fn chain(&self, base: &str, tip: &str) -> Result<Chain, KinError> {
        for l in [base, tip] {
            if !self.links.iter().any(|x| x == l) {
                return Err(self.unknown_link(l));
            }
        }
        // Walk up from the tip to the base, then fold fixed joints on the way down.
        let mut path = Vec::new();
        let mut link = tip.to_string();
        while link != base {
            // A loaded model is a tree, so the walk reaches the root within the number of joints.
            let found = self.joints.iter().find(|j| j.child == link);
            let Some(j) = found.filter(|_| path.len() < self.joints.len()) else {
                return Err(KinError::UnknownLink {
                    name: tip.to_string(),
                    hint: format!(": `{tip}` does not descend from `{base}`"),
                });
            };
            path.push(j);
            link = j.parent.clone();
        }
        path.reverse();
        let mut joints = Vec::new();
        let mut pending = Isometry3::identity();
        for j in path {
            pending *= j.origin;
            if let Some(kind) = j.kind {
                joints.push(ChainJoint {
                    name: j.name.clone(),
                    origin: pending,
                    axis: Unit::new_normalize(j.axis),
                    kind,
                    limits: j.limits,
                });
                pending = Isometry3::identity();
            }
        }
        Ok(Chain {
            base: base.to_string(),
            tip: tip.to_string(),
            joints,
            tip_offset: pending,
        })
    }
}

/// A serial chain of movable joints from a base link to a tip link.
#[derive(Debug, Clone, PartialEq)]
pub struct Chain {
    base: String,
    tip: String,
    joints: Vec<ChainJoint>,
    tip_offset: Isometry3<f64>,
}

/// Options of [`Chain::ik`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkOptions {
    /// Largest number of iterations.
    pub max_iterations: usize,
    /// Position tolerance (m).
    pub position_tolerance: f64,
    /// Orientation tolerance (rad).
    pub rotation_tolerance: f64,
    /// Damping λ of the damped least squares step.
    pub damping: f64,
    /// Largest joint change per iteration (rad), which keeps the linearisation honest far from the goal.
    pub max_step: f64,
}

impl Default for IkOptions {
    fn default() -> Self {
        IkOptions {
            max_iterations: 200,
            position_tolerance: 1e-5,
            rotation_tolerance: 1e-4,
            damping: 0.05,
            max_step: 0.2,
        }
    }
}

/// The result of [`Chain::ik`]: the best joint vector found, whether or not it met the tolerances.
#[derive(Debug, Clone, PartialEq)]
pub struct IkSolution {
    /// Joint values, within the joint limits.
    pub q: Vec<f64>,
    /// Whether both tolerances were met.
    pub converged: bool,
    /// Iterations used.
    pub iterations: usize,
    /// Remaining position error (m).
    pub position_error: f64,
    /// Remaining orientation error (rad).
    pub rotation_error: f64,
}

/// The 6-vector pose error `target ⊖ current`: translation difference, then the rotation vector
/// (axis·angle) of `R_target·R_currentᵀ`, both in the base frame.
pub fn pose_error(current: &Isometry3<f64>, target: &Isometry3<f64>) -> Vector6<f64> {
    let dp = target.translation.vector - current.translation.vector;
    let dr = (target.rotation * current.rotation.inverse()).scaled_axis();
    Vector6::new(dp.x, dp.y, dp.z, dr.x, dr.y, dr.z)
}

/// [`dls_step`] written into `out` (one value per Jacobian column) without allocating.
pub fn dls_step_into(
    jacobian: &Matrix6xX<f64>,
    error: &Vector6<f64>,
    damping: f64,
    out: &mut [f64],
) {
    let mut jjt = Matrix6::identity() * (damping * damping);
    for c in jacobian.column_iter() {
        jjt += c * c.transpose();
    }
    let y = match jjt.cholesky() {
        Some(c) => c.solve(error),
        None => jjt
            .pseudo_inverse(1e-12)
            .map(|p| p * error)
            .unwrap_or_else(|_| Vector6::zeros()),
    };
    for (o, c) in out.iter_mut().zip(jacobian.column_iter()) {
        *o = c.dot(&y);
    }
}

/// One damped-least-squares step: `Jᵀ (J Jᵀ + λ² I)⁻¹ e`, the joint change that best produces the
/// twist or pose error `e` without blowing up near singularities.
pub fn dls_step(jacobian: &Matrix6xX<f64>, error: &Vector6<f64>, damping: f64) -> DVector<f64> {
    let jjt: Matrix6<f64> =
        jacobian * jacobian.transpose() + Matrix6::identity() * (damping * damping);
    let y = match jjt.cholesky() {
        Some(c) => c.solve(error),
        // J Jᵀ + λ² I is positive definite for λ > 0; with λ = 0 at a singularity fall back to
        // a pseudo-inverse through the SVD.
        None => jjt
            .pseudo_inverse(1e-12)
            .map(|p| p * error)
            .unwrap_or_else(|_| Vector6::zeros()),
    };
    jacobian.transpose() * y
}

impl Chain {
    /// Number of movable joints.
    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    /// The base link's name.
    pub fn base(&self) -> &str {
        &self.base
    }

    /// The tip link's name.
    pub fn tip(&self) -> &str {
        &self.tip
    }

    /// The movable joints, base to tip.
    pub fn joints(&self) -> &[ChainJoint] {
        &self.joints
    }

    /// The fixed transform from the last movable joint to the tip link.
    pub fn tip_offset(&self) -> &Isometry3<f64> {
        &self.tip_offset
    }

    /// The same chain with an extra fixed transform after the tip (a tool mounted on a flange).
    pub fn with_tool(mut self, tool: Isometry3<f64>, name: &str) -> Self {
        self.tip_offset *= tool;
        self.tip = name.to_string();
        self
    }

    /// Joint limits, base to tip.
    pub fn limits(&self) -> Vec<JointLimits> {
        self.joints.iter().map(|j| j.limits).collect()
    }

    fn check(&self, q: &[f64]) -> Result<(), KinError> {
        if q.len() != self.joints.len() {
            return Err(KinError::DofMismatch {
                expected: self.joints.len(),
                got: q.len(),
            });
        }
        if let Some((index, &value)) = q.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(KinError::NotFinite { index, value });
        }
        Ok(())
    }

    /// Pose of the tip link in the base frame.
    pub fn fk(&self, q: &[f64]) -> Result<Isometry3<f64>, KinError> {
        self.check(q)?;
        let mut t = Isometry3::identity();
        for (j, &qi) in self.joints.iter().zip(q) {
            t *= j.origin;
            j.apply_motion(&mut t, qi);
        }
        Ok(t * self.tip_offset)
    }

    /// Tip pose and geometric Jacobian (6 × dof, base frame, linear rows first, at the tip origin).
    pub fn fk_jacobian(&self, q: &[f64]) -> Result<(Isometry3<f64>, Matrix6xX<f64>), KinError> {
        let mut jac = Matrix6xX::zeros(self.joints.len());
        let tip = self.fk_jacobian_into(q, &mut jac)?;
        Ok((tip, jac))
    }

    /// Like [`fk_jacobian`](Chain::fk_jacobian) but writes the Jacobian into `jac` (resized to
    /// 6 × dof if needed) without allocating: for control loops that run it every millisecond.
    pub fn fk_jacobian_into(
        &self,
        q: &[f64],
        jac: &mut Matrix6xX<f64>,
    ) -> Result<Isometry3<f64>, KinError> {
        self.check(q)?;
        let n = self.joints.len();
        if jac.ncols() != n {
            *jac = Matrix6xX::zeros(n);
        }
        // One pass down the chain (one sine and cosine per joint): each column first holds its joint's
        // origin (linear rows) and axis (angular rows), and the linear rows become `z × (p − o)` once
        // the tip `p` is known. The products are those of `fk`, in the same order.
        let mut t = Isometry3::identity();
        for (i, (j, &qi)) in self.joints.iter().zip(q).enumerate() {
            t *= j.origin;
            let o = t.translation.vector;
            let z = t.rotation * j.axis.into_inner();
            jac.set_column(i, &Vector6::new(o.x, o.y, o.z, z.x, z.y, z.z));
            j.apply_motion(&mut t, qi);
        }
        let tip = t * self.tip_offset;
        let p = tip.translation.vector;
        for (j, mut col) in self.joints.iter().zip(jac.column_iter_mut()) {
            let o = Vector3::new(col[0], col[1], col[2]);
            let z = Vector3::new(col[3], col[4], col[5]);
            let lin = match j.kind {
                JointKind::Revolute | JointKind::Continuous => z.cross(&(p - o)),
                JointKind::Prismatic => {
                    col.fixed_rows_mut::<3>(3).fill(0.0);
                    z
                }
            };
            col.fixed_rows_mut::<3>(0).copy_from(&lin);
        }
        Ok(tip)
    }

    /// Geometric Jacobian (6 × dof, base frame, linear rows first, at the tip origin).
    pub fn jacobian(&self, q: &[f64]) -> Result<Matrix6xX<f64>, KinError> {
        self.fk_jacobian(q).map(|(_, j)| j)
    }

    /// Inverse kinematics by damped least squares from `q0`, clamping every iterate to the joint limits.
    ///
    /// Returns the best iterate even when it did not converge (an unreachable target gives the closest
    /// pose the limits allow); check [`IkSolution::converged`].
    pub fn ik(
        &self,
        target: &Isometry3<f64>,
        q0: &[f64],
        options: &IkOptions,
    ) -> Result<IkSolution, KinError> {
        self.check(q0)?;
        let mut q: Vec<f64> = self
            .joints
            .iter()
            .zip(q0)
            .map(|(j, &v)| j.limits.clamp(v))
            .collect();
        let mut best = (f64::INFINITY, q.clone(), 0.0, 0.0);
        for it in 0..=options.max_iterations {
            let (pose, jac) = self.fk_jacobian(&q)?;
            let e = pose_error(&pose, target);
            let pe = e.fixed_rows::<3>(0).norm();
            let re = e.fixed_rows::<3>(3).norm();
            let score = pe + 0.1 * re;
            if score < best.0 {
                best = (score, q.clone(), pe, re);
            }
            if pe <= options.position_tolerance && re <= options.rotation_tolerance {
                return Ok(IkSolution {
                    q,
                    converged: true,
                    iterations: it,
                    position_error: pe,
                    rotation_error: re,
                });
            }
            if it == options.max_iterations {
                break;
            }
            let dq = dls_step(&jac, &e, options.damping);
            let scale = (options.max_step / dq.amax().max(1e-300)).min(1.0);
            for ((qi, j), d) in q.iter_mut().zip(&self.joints).zip(dq.iter()) {
                *qi = j.limits.clamp(*qi + d * scale);
            }
        }
        let (_, q, pe, re) = best;
        Ok(IkSolution {
            q,
            converged: false,
            iterations: options.max_iterations,
            position_error: pe,
            rotation_error: re,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TWO_LINK: &str = r#"<robot name="two">
  <link name="a"/><link name="b"/><link name="c"/><link name="tip"/>
  <joint name="j1" type="revolute"><parent link="a"/><child link="b"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" velocity="1" effort="1"/></joint>
  <joint name="j2" type="revolute"><parent link="b"/><child link="c"/>
    <origin xyz="1 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" velocity="1" effort="1"/></joint>
  <joint name="jt" type="fixed"><parent link="c"/><child link="tip"/>
    <origin xyz="1 0 0" rpy="0 0 0"/></joint>
</robot>"#;

    #[test]
    fn planar_two_link_fk_and_jacobian() -> Result<(), KinError> {
        let model = RobotModel::from_urdf_str(TWO_LINK, "two.urdf")?;
        let chain = model.chain_to("tip")?;
        assert_eq!(chain.dof(), 2);
        let q = [0.3, 0.4];
        let p = chain.fk(&q)?.translation.vector;
        assert!((p.x - (0.3f64.cos() + 0.7f64.cos())).abs() < 1e-12);
        assert!((p.y - (0.3f64.sin() + 0.7f64.sin())).abs() < 1e-12);
        // Jacobian against finite differences.
        let jac = chain.jacobian(&q)?;
        for i in 0..2 {
            let mut qp = q;
            qp[i] += 1e-7;
            let dp = (chain.fk(&qp)?.translation.vector - p) / 1e-7;
            for r in 0..3 {
                assert!((jac[(r, i)] - dp[r]).abs() < 1e-6);
            }
        }
        Ok(())
    }

    #[test]
    fn bad_urdf_errors_are_located() {
        let bad = TWO_LINK.replace(r#"<child link="c"/>"#, r#"<child link="d"/>"#);
        match RobotModel::from_urdf_str(&bad, "two.urdf") {
            Err(KinError::Invalid { line, message, .. }) => {
                assert_eq!(line, 6);
                assert!(message.contains("`d`"));
            }
            other => panic!("expected a located error, got {other:?}"),
        }
        assert!(matches!(
            RobotModel::from_urdf_str("<robot", "x.urdf"),
            Err(KinError::Parse { .. })
        ));
    }

    /// Every structural or numeric fault of a URDF is a located `Invalid` error naming it, never a
    /// model that would loop when a chain is walked.
    #[test]
    fn hostile_urdfs_are_refused_with_located_errors() {
        let j2 = r#"<joint name="j2" type="revolute"><parent link="b"/><child link="c"/>"#;
        let cases: Vec<(String, &str)> = vec![
            // A cycle besides the root: a -> b, and c <-> tip.
            (
                TWO_LINK
                    .replace(j2, r#"<joint name="j2" type="revolute"><parent link="tip"/><child link="c"/>"#),
                "cannot be reached from the root link `a`",
            ),
            // Every link a child: no root at all.
            (
                TWO_LINK.replace(
                    "</robot>",
                    r#"<joint name="back" type="fixed"><parent link="tip"/><child link="a"/></joint></robot>"#,
                ),
                "no root link",
            ),
            (
                TWO_LINK.replace(j2, r#"<joint name="j2" type="revolute"><parent link="c"/><child link="c"/>"#),
                "both parent and child",
            ),
            (
                TWO_LINK.replace(r#"<link name="tip"/>"#, r#"<link name="tip"/><link name="tip"/>"#),
                "two links are named `tip`",
            ),
            (
                TWO_LINK.replace(r#"<link name="tip"/>"#, r#"<link name="tip"/><link name="lost"/>"#),
                "2 root links",
            ),
            (TWO_LINK.replace(r#"xyz="1 0 0" rpy"#, r#"xyz="NaN 0 0" rpy"#), "non-finite origin"),
            (TWO_LINK.replace(r#"xyz="1 0 0" rpy"#, r#"xyz="1e9 0 0" rpy"#), "farther than 10 m"),
            (TWO_LINK.replacen(r#"<axis xyz="0 0 1"/>"#, r#"<axis xyz="0 0 0"/>"#, 1), "zero or invalid axis"),
            (TWO_LINK.replacen(r#"lower="-3" upper="3""#, r#"lower="3" upper="-3""#, 1), "must not exceed upper"),
            (TWO_LINK.replacen(r#"lower="-3" upper="3""#, r#"lower="-inf" upper="3""#, 1), "non-finite lower"),
            (TWO_LINK.replacen(r#"lower="-3" upper="3""#, r#"lower="-300" upper="3""#, 1), "within ±12.5664"),
            (TWO_LINK.replacen(r#"velocity="1""#, r#"velocity="0""#, 1), "positive velocity"),
            (TWO_LINK.replacen(r#"effort="1""#, r#"effort="-5""#, 1), "positive effort"),
            (
                format!("<robot name=\"deep\">{}{}</robot>", "<a>".repeat(100), "</a>".repeat(100)),
                "nest deeper than 64",
            ),
        ];
        for (text, says) in cases {
            match RobotModel::from_urdf_str(&text, "bad.urdf") {
                Err(e @ KinError::Invalid { line, .. }) => {
                    let shown = e.to_string();
                    assert!(shown.contains(says), "expected `{says}`, got: {shown}");
                    assert!(shown.starts_with("bad.urdf:") && line > 0, "{shown}");
                }
                other => panic!("expected `{says}`, got {other:?}"),
            }
        }
        // A chain longer than MAX_CHAIN joints.
        let n = MAX_CHAIN + 2;
        let mut long = String::from("<robot name=\"long\">");
        for i in 0..n {
            long.push_str(&format!("<link name=\"l{i}\"/>"));
        }
        for i in 1..n {
            long.push_str(&format!(
                "<joint name=\"j{i}\" type=\"fixed\"><parent link=\"l{}\"/><child link=\"l{i}\"/></joint>",
                i - 1
            ));
        }
        long.push_str("</robot>");
        let e = RobotModel::from_urdf_str(&long, "long.urdf").expect_err("too long");
        assert!(e.to_string().contains("more than 64 joints"), "{e}");
        let many = format!(
            "<robot name=\"m\">{}</robot>",
            "<link name=\"x\"/>".repeat(MAX_XML_ELEMENTS)
        );
        let e = RobotModel::from_urdf_str(&many, "many.urdf").expect_err("too many");
        assert!(
            e.to_string().contains("more than 100000 XML elements"),
            "{e}"
        );
    }

    #[test]
    fn unknown_link_suggests_a_name() -> Result<(), KinError> {
        let model = RobotModel::from_urdf_str(TWO_LINK, "two.urdf")?;
        let err = model
            .chain_to("tipp")
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(err.contains("did you mean `tip`"), "{err}");
        Ok(())
    }
}
