//! Food files (`foods/*.ron`) and the food instance an episode draws from them by seed.
//!
//! A food file holds the simulator material (each value a default and a range to draw from, with its
//! source), the shape and size, and the slicing DMP parameters φ₁ˣ, φ₁ᶻ. The instance fixes one draw;
//! its geometry is a prism along world x whose cross-section at each x is an ellipse or a rectangle
//! (optionally hollow), so that a cut-off slice leaves the food shorter and a slice near the end of a
//! round food is small.

use crate::setup::{SimError, read_ron};
use rand::Rng;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// A value with the range an episode draws it from: `(default, min, max)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Range(pub f64, pub f64, pub f64);

impl Range {
    /// A fixed value.
    pub fn fixed(v: f64) -> Range {
        Range(v, v, v)
    }

    /// Draws log-uniformly in `[min, max]` around the default (uniform when min ≤ 0).
    pub fn draw(&self, rng: &mut impl Rng) -> f64 {
        let Range(_, lo, hi) = *self;
        if hi <= lo {
            return self.0;
        }
        let u: f64 = rng.random();
        if lo > 0.0 {
            (lo.ln() + u * (hi.ln() - lo.ln())).exp()
        } else {
            lo + u * (hi - lo)
        }
    }

    fn valid(&self) -> bool {
        let Range(d, lo, hi) = *self;
        d.is_finite() && lo.is_finite() && hi.is_finite() && lo <= hi && d >= lo && d <= hi
    }
}

/// Shape and size of a food (mm), lying with its long axis along world x.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Shape {
    /// A cylinder lying on its side.
    Cylinder {
        /// Diameter (mm).
        diameter: Range,
        /// Length (mm).
        length: Range,
    },
    /// A cone lying on its side (carrot, jalapeño): diameter falls linearly from the left end (−x) to the
    /// cut end (+x).
    Cone {
        /// Diameter at the thick end (mm).
        base_diameter: Range,
        /// Diameter at the thin end (mm).
        tip_diameter: Range,
        /// Length (mm).
        length: Range,
    },
    /// An ellipsoid (sphere when all equal).
    Ellipsoid {
        /// Length along x (mm).
        length: Range,
        /// Width along y (mm).
        width: Range,
        /// Height (mm).
        height: Range,
    },
    /// A rectangular block (tofu, bread, cheese).
    Block {
        /// Length along x (mm).
        length: Range,
        /// Width along y (mm).
        width: Range,
        /// Height (mm).
        height: Range,
    },
}

/// The simulator material of a food, per `reference/cutting-physics.md` §2.3.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Material {
    /// Density (kg/m³).
    pub density: Range,
    /// Young's modulus of the flesh (MPa).
    pub youngs_mpa: Range,
    /// Poisson's ratio.
    pub poisson: f64,
    /// Flesh fracture toughness R (J/m²).
    pub toughness: Range,
    /// Skin or rind toughness R_s (J/m²), which sets the initiation force.
    pub skin_toughness: Range,
    /// Thickness of the skin or rind (mm); below it the flesh toughness applies.
    pub skin_thickness: Range,
    /// Toughness of the rind layer once the skin is broken (J/m²); the flesh toughness when `None`.
    #[serde(default)]
    pub rind_toughness: Option<Range>,
    /// Blade–flesh friction coefficient.
    pub friction: Range,
    /// Knife-on-skin friction coefficient.
    pub skin_friction: Range,
    /// Crispness 0–1 (fracture acoustic emission rate).
    pub crispness: f64,
    /// Loss factor η (contact damping, path attenuation).
    pub loss_factor: f64,
    /// Roughness gain of the skin under a scraping knife.
    pub skin_roughness: f64,
    /// Membrane tension of a taut skin (N/m), 0 when none.
    #[serde(default)]
    pub membrane_tension: f64,
    /// Wall thickness of a hollow food (mm); solid when `None`.
    #[serde(default)]
    pub hollow_wall: Option<Range>,
    /// Diameter of a rigid stone at the centre (mm), which no knife cuts.
    #[serde(default)]
    pub stone_diameter: Option<Range>,
    /// Young's modulus of a rind or crust that is much stiffer than the flesh (MPa): it sets the hit
    /// (sound and indentation) until the skin breaks; the flesh modulus when `None`.
    #[serde(default)]
    pub skin_youngs_mpa: Option<Range>,
    /// Whole-body stiffness under a knife (N/mm) where the modulus does not give it (a spongy peel);
    /// `0.05·E*·width` when `None`.
    #[serde(default)]
    pub body_stiffness: Option<Range>,
    /// Where the values come from (publications, or "estimate").
    pub sources: String,
}

/// The slicing DMP parameters of a food (the paper's φ₁ˣ, φ₁ᶻ, cm).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DmpParams {
    /// φ₁ˣ: lateral amplitude (cm).
    pub phi_x: f64,
    /// φ₁ᶻ: downward height displacement per stroke (cm).
    pub phi_z: f64,
    /// Where they come from.
    pub source: String,
}

/// One food file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename = "Food")]
pub struct FoodSpec {
    /// Class name (the file stem).
    pub name: String,
    /// Whether a kitchen knife under the arm's force budget can cut it.
    pub cuttable: bool,
    /// Novel classes are kept out of training (the paper's held-out foods).
    pub novel: bool,
    /// The fresh class this one is an aged or frozen variant of.
    #[serde(default)]
    pub variant_of: Option<String>,
    /// Shape and size.
    pub shape: Shape,
    /// Material.
    pub material: Material,
    /// Slicing DMP parameters.
    pub dmp: DmpParams,
    /// Free-form notes.
    #[serde(default)]
    pub notes: String,
}

impl FoodSpec {
    /// Reads and checks a food file.
    pub fn from_file(path: &Path) -> Result<FoodSpec, SimError> {
        let spec: FoodSpec = read_ron(path)?;
        spec.validate(path)?;
        Ok(spec)
    }

    /// Checks ranges.
    pub fn validate(&self, path: &Path) -> Result<(), SimError> {
        let bad = |message: String| SimError::Invalid {
            path: path.to_path_buf(),
            message,
        };
        let m = &self.material;
        let mut ranges = vec![
            ("density", m.density),
            ("youngs_mpa", m.youngs_mpa),
            ("toughness", m.toughness),
            ("skin_toughness", m.skin_toughness),
            ("skin_thickness", m.skin_thickness),
            ("friction", m.friction),
            ("skin_friction", m.skin_friction),
        ];
        if let Some(r) = m.rind_toughness {
            ranges.push(("rind_toughness", r));
        }
        if let Some(r) = m.hollow_wall {
            ranges.push(("hollow_wall", r));
        }
        if let Some(r) = m.stone_diameter {
            ranges.push(("stone_diameter", r));
        }
        if let Some(r) = m.skin_youngs_mpa {
            ranges.push(("skin_youngs_mpa", r));
        }
        if let Some(r) = m.body_stiffness {
            ranges.push(("body_stiffness", r));
        }
        match &self.shape {
            Shape::Cylinder { diameter, length } => {
                ranges.push(("diameter", *diameter));
                ranges.push(("length", *length));
            }
            Shape::Cone {
                base_diameter,
                tip_diameter,
                length,
            } => {
                ranges.push(("base_diameter", *base_diameter));
                ranges.push(("tip_diameter", *tip_diameter));
                ranges.push(("length", *length));
            }
            Shape::Ellipsoid {
                length,
                width,
                height,
            }
            | Shape::Block {
                length,
                width,
                height,
            } => {
                ranges.push(("length", *length));
                ranges.push(("width", *width));
                ranges.push(("height", *height));
            }
        }
        for (name, r) in ranges {
            if !r.valid() || r.1 < 0.0 {
                return Err(bad(format!(
                    "{name} = ({}, {}, {}) must be (default, min, max) with 0 <= min <= default <= max",
                    r.0, r.1, r.2
                )));
            }
        }
        if !(m.poisson >= 0.0 && m.poisson < 0.5) {
            return Err(bad(format!(
                "poisson must be in [0, 0.5), got {}",
                m.poisson
            )));
        }
        if !(0.0..=1.0).contains(&m.crispness)
            || m.loss_factor.is_nan()
            || m.loss_factor <= 0.0
            || m.loss_factor > 1.0
        {
            return Err(bad(
                "crispness must be in [0, 1] and loss_factor in (0, 1]".into()
            ));
        }
        if !(self.dmp.phi_x.is_finite() && self.dmp.phi_z.is_finite()) {
            return Err(bad("dmp.phi_x and dmp.phi_z must be finite".into()));
        }
        Ok(())
    }
}

fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut cur = vec![i + 1; b.len() + 1];
        for (j, cb) in b.iter().enumerate() {
            cur[j + 1] = (prev[j] + usize::from(ca != *cb))
                .min(prev[j + 1] + 1)
                .min(cur[j] + 1);
        }
        prev = cur;
    }
    prev[b.len()]
}

/// The food folder: finds food files by class name.
#[derive(Debug, Clone)]
pub struct FoodLibrary {
    dir: PathBuf,
}

impl FoodLibrary {
    /// The food folder at `dir`.
    pub fn new(dir: impl Into<PathBuf>) -> FoodLibrary {
        FoodLibrary { dir: dir.into() }
    }

    /// The folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Every class name there is, sorted.
    pub fn names(&self) -> Result<Vec<String>, SimError> {
        let rd = std::fs::read_dir(&self.dir).map_err(|e| SimError::Io {
            path: self.dir.clone(),
            message: e.to_string(),
        })?;
        let mut names: Vec<String> = rd
            .filter_map(|e| e.ok())
            .map(|e| e.path())
            .filter(|p| p.extension().is_some_and(|x| x == "ron"))
            .filter_map(|p| p.file_stem().map(|s| s.to_string_lossy().into_owned()))
            .collect();
        names.sort();
        Ok(names)
    }

    /// Loads the food called `name`.
    pub fn load(&self, name: &str) -> Result<FoodSpec, SimError> {
        let path = self.dir.join(format!("{name}.ron"));
        if !path.is_file() {
            let names = self.names().unwrap_or_default();
            let close = names
                .iter()
                .map(|n| (edit_distance(n, name), n))
                .filter(|(d, _)| *d <= 3)
                .min_by_key(|(d, _)| *d)
                .map(|(_, n)| n);
            let hint = match close {
                Some(n) => format!("; did you mean `{n}`?"),
                None => format!("; foods: {}", names.join(", ")),
            };
            return Err(SimError::UnknownFood {
                name: name.to_string(),
                dir: self.dir.clone(),
                hint,
            });
        }
        let spec = FoodSpec::from_file(&path)?;
        if spec.name != name {
            return Err(SimError::Invalid {
                path,
                message: format!("the file's name field is `{}`, not `{name}`", spec.name),
            });
        }
        Ok(spec)
    }
}

/// The cross-section of the food at one x: an ellipse or a rectangle, maybe hollow.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Section {
    /// Height of the centre above the board top (m).
    pub zc: f64,
    /// Half width (m).
    pub half_w: f64,
    /// Half height (m).
    pub half_h: f64,
    /// Rectangular (block) rather than elliptical.
    pub rect: bool,
    /// Wall thickness when hollow (m).
    pub wall: Option<f64>,
}

impl Section {
    /// Height of the top above the board (m).
    pub fn top(&self) -> f64 {
        self.zc + self.half_h
    }

    /// Full height of the section (m).
    pub fn height(&self) -> f64 {
        2.0 * self.half_h
    }

    fn chord_solid(half_w: f64, half_h: f64, rect: bool, depth: f64) -> f64 {
        if depth <= 0.0 || depth >= 2.0 * half_h || half_h <= 0.0 {
            return 0.0;
        }
        if rect {
            return 2.0 * half_w;
        }
        let u = (half_h - depth) / half_h;
        2.0 * half_w * (1.0 - u * u).max(0.0).sqrt()
    }

    /// Length of food under the edge at `depth` below the top (m): the chord, minus the cavity.
    pub fn chord(&self, depth: f64) -> f64 {
        let outer = Self::chord_solid(self.half_w, self.half_h, self.rect, depth);
        match self.wall {
            Some(w) if self.half_h > w && self.half_w > w => {
                outer - Self::chord_solid(self.half_w - w, self.half_h - w, self.rect, depth - w)
            }
            _ => outer,
        }
    }

    /// Largest width of the section (m).
    pub fn width(&self) -> f64 {
        2.0 * self.half_w
    }
}

/// One drawn food: its material numbers in SI units and its geometry on the board.
#[derive(Debug, Clone, PartialEq)]
pub struct FoodInstance {
    /// Class name.
    pub name: String,
    /// Whether the class is cuttable.
    pub cuttable: bool,
    /// Density (kg/m³).
    pub density: f64,
    /// Effective modulus E* = E/(1−ν²) (Pa).
    pub e_star: f64,
    /// Effective modulus of the skin or rind (Pa), which the knife meets first.
    pub e_star_skin: f64,
    /// Flesh toughness (J/m²).
    pub toughness: f64,
    /// Skin toughness (J/m²).
    pub skin_toughness: f64,
    /// Skin thickness (m).
    pub skin_thickness: f64,
    /// Rind toughness (J/m²).
    pub rind_toughness: f64,
    /// Blade–flesh friction.
    pub friction: f64,
    /// Knife-on-skin friction.
    pub skin_friction: f64,
    /// Crispness 0–1.
    pub crispness: f64,
    /// Loss factor.
    pub loss_factor: f64,
    /// Skin roughness gain.
    pub skin_roughness: f64,
    /// Membrane tension (N/m).
    pub membrane_tension: f64,
    /// Stone radius (m), if any.
    pub stone_radius: Option<f64>,
    /// Whole-body stiffness override (N/m).
    pub body_k: Option<f64>,
    /// The shape with sizes drawn (m).
    shape: DrawnShape,
    /// Wall thickness (m) when hollow.
    wall: Option<f64>,
    /// World y of the food's axis.
    pub y: f64,
    /// World x of the original centre.
    pub x_center: f64,
    /// Original length (m).
    pub length: f64,
    /// Current extent along world x: the left end stays, the right (cut) end moves left with each slice.
    pub x_min: f64,
    /// Current cut end (m).
    pub x_max: f64,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum DrawnShape {
    Cylinder { r: f64 },
    Cone { r0: f64, r1: f64 },
    Ellipsoid { a: f64, b: f64, c: f64 },
    Block { w: f64, h: f64 },
}

impl FoodInstance {
    /// Draws an instance of `spec` centred at world (x, y).
    pub fn draw(spec: &FoodSpec, center: [f64; 2], rng: &mut impl Rng) -> FoodInstance {
        let mm = 1e-3;
        let m = &spec.material;
        let (shape, length) = match &spec.shape {
            Shape::Cylinder { diameter, length } => (
                DrawnShape::Cylinder {
                    r: diameter.draw(rng) * mm / 2.0,
                },
                length.draw(rng) * mm,
            ),
            Shape::Cone {
                base_diameter,
                tip_diameter,
                length,
            } => {
                let r0 = base_diameter.draw(rng) * mm / 2.0;
                let r1 = (tip_diameter.draw(rng) * mm / 2.0).min(r0);
                (DrawnShape::Cone { r0, r1 }, length.draw(rng) * mm)
            }
            Shape::Ellipsoid {
                length,
                width,
                height,
            } => {
                let l = length.draw(rng) * mm;
                (
                    DrawnShape::Ellipsoid {
                        a: l / 2.0,
                        b: width.draw(rng) * mm / 2.0,
                        c: height.draw(rng) * mm / 2.0,
                    },
                    l,
                )
            }
            Shape::Block {
                length,
                width,
                height,
            } => (
                DrawnShape::Block {
                    w: width.draw(rng) * mm / 2.0,
                    h: height.draw(rng) * mm,
                },
                length.draw(rng) * mm,
            ),
        };
        let e = m.youngs_mpa.draw(rng) * 1e6;
        let toughness = m.toughness.draw(rng);
        FoodInstance {
            name: spec.name.clone(),
            cuttable: spec.cuttable,
            density: m.density.draw(rng),
            e_star: e / (1.0 - m.poisson * m.poisson),
            e_star_skin: m.skin_youngs_mpa.map_or(e, |r| r.draw(rng) * 1e6)
                / (1.0 - m.poisson * m.poisson),
            toughness,
            skin_toughness: m.skin_toughness.draw(rng),
            skin_thickness: m.skin_thickness.draw(rng) * mm,
            rind_toughness: m.rind_toughness.map_or(toughness, |r| r.draw(rng)),
            friction: m.friction.draw(rng),
            skin_friction: m.skin_friction.draw(rng),
            crispness: m.crispness,
            loss_factor: m.loss_factor,
            skin_roughness: m.skin_roughness,
            membrane_tension: m.membrane_tension,
            stone_radius: m.stone_diameter.map(|r| r.draw(rng) * mm / 2.0),
            body_k: m.body_stiffness.map(|r| r.draw(rng) * 1e3),
            shape,
            wall: m.hollow_wall.map(|r| r.draw(rng) * mm),
            y: center[1],
            x_center: center[0],
            length,
            x_min: center[0] - length / 2.0,
            x_max: center[0] + length / 2.0,
        }
    }

    /// The cross-section at world x, if x lies within the food's current extent.
    pub fn section(&self, x: f64) -> Option<Section> {
        if x < self.x_min || x > self.x_max {
            return None;
        }
        let u = x - self.x_center;
        let (zc, half_w, half_h, rect) = match self.shape {
            DrawnShape::Cylinder { r } => (r, r, r, false),
            DrawnShape::Cone { r0, r1 } => {
                let s = ((u + self.length / 2.0) / self.length).clamp(0.0, 1.0);
                let r = r0 + (r1 - r0) * s;
                (r, r, r, false)
            }
            DrawnShape::Ellipsoid { a, b, c } => {
                let f = (1.0 - (u / a).powi(2)).max(0.0).sqrt();
                (c, b * f, c * f, false)
            }
            DrawnShape::Block { w, h } => (h / 2.0, w, h / 2.0, true),
        };
        if half_h <= 1e-5 {
            return None;
        }
        Some(Section {
            zc,
            half_w,
            half_h,
            rect,
            wall: self.wall,
        })
    }

    /// Slope of the top along x at world x (dz/dx), by central difference.
    pub fn top_slope(&self, x: f64) -> f64 {
        let h = 5e-4;
        match (self.section(x - h), self.section(x + h)) {
            (Some(a), Some(b)) => (b.top() - a.top()) / (2.0 * h),
            (Some(a), None) => -a.top() / h,
            (None, Some(b)) => b.top() / h,
            (None, None) => 0.0,
        }
    }

    /// Largest height (m) anywhere along the food.
    pub fn max_height(&self) -> f64 {
        match self.shape {
            DrawnShape::Cylinder { r } => 2.0 * r,
            DrawnShape::Cone { r0, r1 } => 2.0 * r0.max(r1),
            DrawnShape::Ellipsoid { c, .. } => 2.0 * c,
            DrawnShape::Block { h, .. } => h,
        }
    }

    /// Body stiffness against a knife pressing down (N/m): the food squashing on the board under a
    /// line load across its width, in series with the edge's own indentation.
    pub fn body_stiffness(&self, sec: &Section) -> f64 {
        // [est] 0.05·E*·width gives the reference's hit ramps: about 0.2 N/mm for tofu, 1–2 N/mm for a
        // ripe tomato, 5–10 N/mm for a cucumber, tens of N/mm for hard foods; spongy peels override it.
        self.body_k
            .unwrap_or(0.05 * self.e_star_skin * sec.width().max(0.005))
    }

    /// Mass of what is left (kg), from the density and the drawn shape.
    pub fn mass(&self) -> f64 {
        use std::f64::consts::PI;
        let l = self.remaining();
        let full = match self.shape {
            DrawnShape::Cylinder { r } => PI * r * r * l,
            DrawnShape::Cone { r0, r1 } => PI * l * (r0 * r0 + r0 * r1 + r1 * r1) / 3.0,
            DrawnShape::Ellipsoid { a, b, c } => {
                4.0 / 3.0 * PI * a * b * c * (l / (2.0 * a)).min(1.0)
            }
            DrawnShape::Block { w, h } => l * 2.0 * w * h,
        };
        let hollow = match (
            self.wall,
            self.section(self.x_center.clamp(self.x_min, self.x_max)),
        ) {
            (Some(t), Some(sec)) => (2.0 * t / sec.half_w.max(t)).min(1.0),
            _ => 1.0,
        };
        self.density * full * hollow
    }

    /// Moves the whole food along x (it slid on the board).
    pub fn shift_x(&mut self, dx: f64) {
        self.x_min += dx;
        self.x_max += dx;
        self.x_center += dx;
    }

    /// Whether the food has any length left.
    pub fn remaining(&self) -> f64 {
        (self.x_max - self.x_min).max(0.0)
    }
}
